<!--
  Satellite attitude with three body-axis reaction wheels (the paper's section 3.1, Table 1),
  for the escvs_ros `mujoco_sim` plant node (config/mujoco_satellite.yaml).

  Multibody model: a free body (no gravity, no contacts) carrying three axisymmetric wheels on
  hinge joints along its x, y and z axes, all at its centre of mass. The equations of motion
  are those of plant_sims/satellite.py,
      I W' = -W x (I W + J W_RW) - D W + tau_RW,     J W_RW' = -tau_RW,
  with W_RW = W_axis + (wheel hinge rate), the wheel's inertial spin rate, J = 0.005 kg m^2 the
  wheels' spin inertia and I = (inertia of bus + wheels) - diag(J).

  The paper's I = diag(1, 2, 3) kg m^2 cannot be met exactly: it lies on the triangle
  inequality (Ixx + Iyy = Izz, a flat plate), and with any real wheel (an axisymmetric wheel has
  a transverse inertia Jt >= J/2) the bus alone would violate it (Ixx + Iyy - Izz = -2 Jt for
  the bus), which MuJoCo rejects. Here the bus has exactly diag(1, 2, 3) and the wheels are
  thin discs (Jt = J/2 = 0.0025 kg m^2), so each axis carries two transverse wheel inertias:
  I = diag(1.005, 2.005, 3.005) kg m^2 (+0.5 %, +0.25 %, +0.17 %). The cross-check against
  plant_sims uses these values (test/test_mujoco_plant.py).

  Inputs (actuators rw_x, rw_y, rw_z): ctrl = tau_RW [N m], the torque the wheels exert on the
  body (the paper's command); the motor torque on a wheel is -tau_RW (gear -1).
  Damping D W (D = diag(0.2, 0.4, 0.6) N m s/rad) on the body rates: three passive actuators
  (force = -d * body rate about each axis, biastype affine; their ctrl is unused).
-->
<mujoco model="escvs_satellite_rw">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="RK4" gravity="0 0 0">
    <flag contact="disable"/>
  </option>
  <worldbody>
    <body name="satellite">
      <freejoint name="root"/>
      <inertial pos="0 0 0" mass="100" diaginertia="1 2 3"/>
      <site name="body_frame" pos="0 0 0"/>
      <site name="tip" pos="1 0 0"/>
      <body name="wheel_x">
        <joint name="wheel_x" type="hinge" axis="1 0 0"/>
        <inertial pos="0 0 0" mass="1" diaginertia="0.005 0.0025 0.0025"/>
      </body>
      <body name="wheel_y">
        <joint name="wheel_y" type="hinge" axis="0 1 0"/>
        <inertial pos="0 0 0" mass="1" diaginertia="0.0025 0.005 0.0025"/>
      </body>
      <body name="wheel_z">
        <joint name="wheel_z" type="hinge" axis="0 0 1"/>
        <inertial pos="0 0 0" mass="1" diaginertia="0.0025 0.0025 0.005"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="rw_x" joint="wheel_x" gear="-1"/>
    <motor name="rw_y" joint="wheel_y" gear="-1"/>
    <motor name="rw_z" joint="wheel_z" gear="-1"/>
    <general name="damping_x" site="body_frame" gear="0 0 0 1 0 0" gainprm="0" biastype="affine" biasprm="0 0 -0.2"/>
    <general name="damping_y" site="body_frame" gear="0 0 0 0 1 0" gainprm="0" biastype="affine" biasprm="0 0 -0.4"/>
    <general name="damping_z" site="body_frame" gear="0 0 0 0 0 1" gainprm="0" biastype="affine" biasprm="0 0 -0.6"/>
  </actuator>
</mujoco>
