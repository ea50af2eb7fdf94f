# escvs-tune scenario 5: delay 15.84 ms, noise 0.077 % J0, inertia x[1.013, 0.835, 1.110], wheel_inertia x[0.717, 1.122, 0.743], damping x[1.216, 1.208, 1.087]
satellite_sim:
  ros__parameters:
    inertia:
    - 1.0128965093943842
    - 1.6694051138393875
    - 3.330968136211376
    wheel_inertia:
    - 0.0035850770190753952
    - 0.005611637665600515
    - 0.0037131811552089796
    damping:
    - 0.24310925094226343
    - 0.4830924626211475
    - 0.6520847343391926
    duration_s: 200.0
delay_injector:
  ros__parameters:
    delay_s: 0.01583892854704407
noise_injector:
  ros__parameters:
    std: 0.0007550848086829874
    seed: 5
    distribution: uniform
