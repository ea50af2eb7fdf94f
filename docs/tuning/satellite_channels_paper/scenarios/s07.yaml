# escvs-tune scenario 7: delay 5.19 ms, noise 0.002 % J0, inertia x[0.733, 0.922, 1.204], wheel_inertia x[1.093, 0.953, 1.024], damping x[1.213, 1.003, 0.963]
satellite_sim:
  ros__parameters:
    inertia:
    - 0.7333361220553517
    - 1.8447371480342336
    - 3.611095945065609
    wheel_inertia:
    - 0.005462999593994365
    - 0.004766253068724601
    - 0.005122479586020203
    damping:
    - 0.24253477211542301
    - 0.40133489397561783
    - 0.5776842426886667
    duration_s: 200.0
delay_injector:
  ros__parameters:
    delay_s: 0.005188153011775806
noise_injector:
  ros__parameters:
    std: 1.7305887326734202e-05
    seed: 7
    distribution: uniform
