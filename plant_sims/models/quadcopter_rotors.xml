<!--
  Quadcopter with its four rotors as actuators (X configuration), for the escvs_ros `mujoco_sim`
  plant node (docs/tuning/mujoco_quad_rotors.yaml). Not one of the paper's plants: the paper's
  quadcopter (plant_sims/quadcopter.py, plant_sims/models/quadcopter_attitude.xml) takes the
  body torque directly.

  A free body under gravity (no contacts) with the paper's mass-less attitude values: inertia
  diag(0.0075, 0.0075, 0.013) kg m^2, rotational drag -k_r W (k_r = diag(0.1, 0.1, 0.15)
  N m s/rad, passive actuators drag_*), mass 0.5 kg.

  Rotors rotor_fl, rotor_fr, rotor_rl, rotor_rr at (+-a, +-a, 0), a = 0.125 m (arm 0.177 m):
  each is a site actuator whose force is the rotor thrust f along the body z axis plus the
  reaction torque s k_m f about it (k_m = 1/64 m, spin s = +1 for fl and rr, -1 for fr and rl),
  with a first-order motor lag (dyntype filter, tau_m = 20 ms: act is the thrust, f' = (ctrl -
  f)/tau_m) and a thrust range 0 .. 4 N (ctrlrange; a rotor cannot pull).
  The body wrench of the thrusts f = (f_fl, f_fr, f_rl, f_rr):
      T = sum f,  tau_x = a (f_fl - f_fr + f_rl - f_rr),  tau_y = a (-f_fl - f_fr + f_rl + f_rr),
      tau_z = k_m (f_fl - f_fr - f_rl + f_rr)
  and its inverse, the mixer of the config (thrust T = m g = 4.905 N held at hover):
      f = T/4 + [ 2 -2 16; -2 -2 -16; 2 2 -16; -2 2 16 ] (tau_x, tau_y, tau_z)
  (1/(4a) = 2 /m, 1/(4 k_m) = 16 /m). So the commanded torque reaches the body through four
  bounded, lagged thrusts, and the body translates (falls when tilted): dynamics that the
  paper's ODEs do not cover.
  Keyframe hover: thrusts at m g / 4 = 1.22625 N each (the act states), level attitude.
-->
<mujoco model="escvs_quadcopter_rotors">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="RK4" gravity="0 0 -9.81">
    <flag contact="disable"/>
  </option>
  <worldbody>
    <body name="quadcopter" pos="0 0 1">
      <freejoint name="root"/>
      <inertial pos="0 0 0" mass="0.5" diaginertia="0.0075 0.0075 0.013"/>
      <site name="body_frame" pos="0 0 0"/>
      <site name="rotor_fl" pos="0.125 0.125 0"/>
      <site name="rotor_fr" pos="0.125 -0.125 0"/>
      <site name="rotor_rl" pos="-0.125 0.125 0"/>
      <site name="rotor_rr" pos="-0.125 -0.125 0"/>
    </body>
  </worldbody>
  <actuator>
    <general name="rotor_fl" site="rotor_fl" gear="0 0 1 0 0 0.015625" dyntype="filter" dynprm="0.02" ctrlrange="0 4"/>
    <general name="rotor_fr" site="rotor_fr" gear="0 0 1 0 0 -0.015625" dyntype="filter" dynprm="0.02" ctrlrange="0 4"/>
    <general name="rotor_rl" site="rotor_rl" gear="0 0 1 0 0 -0.015625" dyntype="filter" dynprm="0.02" ctrlrange="0 4"/>
    <general name="rotor_rr" site="rotor_rr" gear="0 0 1 0 0 0.015625" dyntype="filter" dynprm="0.02" ctrlrange="0 4"/>
    <general name="drag_x" site="body_frame" gear="0 0 0 1 0 0" gainprm="0" biastype="affine" biasprm="0 0 -0.1"/>
    <general name="drag_y" site="body_frame" gear="0 0 0 0 1 0" gainprm="0" biastype="affine" biasprm="0 0 -0.1"/>
    <general name="drag_z" site="body_frame" gear="0 0 0 0 0 1" gainprm="0" biastype="affine" biasprm="0 0 -0.15"/>
  </actuator>
  <keyframe>
    <key name="hover" qpos="0 0 1 1 0 0 0" act="1.22625 1.22625 1.22625 1.22625"/>
  </keyframe>
</mujoco>
