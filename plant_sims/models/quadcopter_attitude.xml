<!--
  Quadcopter attitude body (the paper's section 3.2, Table 2), for the escvs_ros `mujoco_sim`
  plant node (config/mujoco_quad.yaml).

  A free body (no gravity, no contacts) with the paper's inertia diag(0.0075, 0.0075, 0.013)
  kg m^2 and linear rotational drag -k_r W (k_r = diag(0.1, 0.1, 0.15) N m s/rad) on the body
  rates: I W' = -W x I W - k_r W + tau (plant_sims/quadcopter.py).

  Inputs (actuators tau_x, tau_y, tau_z): body-frame torques [N m] through a site
  transmission at the centre of mass, so that the torque turns with the body inside every RK4
  stage (like plant_sims, which holds the body-frame torque over a step).
  Drag: three passive actuators (force = -k_r * body rate about each axis, biastype affine;
  their ctrl is unused).
-->
<mujoco model="escvs_quadcopter_attitude">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="RK4" gravity="0 0 0">
    <flag contact="disable"/>
  </option>
  <worldbody>
    <body name="quadcopter">
      <freejoint name="root"/>
      <inertial pos="0 0 0" mass="0.5" diaginertia="0.0075 0.0075 0.013"/>
      <site name="body_frame" pos="0 0 0"/>
      <site name="nose" pos="0.2 0 0"/>
    </body>
  </worldbody>
  <actuator>
    <motor name="tau_x" site="body_frame" gear="0 0 0 1 0 0"/>
    <motor name="tau_y" site="body_frame" gear="0 0 0 0 1 0"/>
    <motor name="tau_z" site="body_frame" gear="0 0 0 0 0 1"/>
    <general name="drag_x" site="body_frame" gear="0 0 0 1 0 0" gainprm="0" biastype="affine" biasprm="0 0 -0.1"/>
    <general name="drag_y" site="body_frame" gear="0 0 0 0 1 0" gainprm="0" biastype="affine" biasprm="0 0 -0.1"/>
    <general name="drag_z" site="body_frame" gear="0 0 0 0 0 1" gainprm="0" biastype="affine" biasprm="0 0 -0.15"/>
  </actuator>
</mujoco>
