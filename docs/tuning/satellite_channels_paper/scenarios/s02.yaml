# escvs-tune scenario 2: delay 14.04 ms, noise 0.041 % J0, inertia x[1.300, 0.776, 0.753], wheel_inertia x[0.805, 0.731, 1.124], damping x[0.934, 0.827, 1.190]
satellite_sim:
  ros__parameters:
    inertia:
    - 1.2997608516390753
    - 1.5524836287455428
    - 2.260248122919268
    wheel_inertia:
    - 0.004027418089568749
    - 0.0036564757863906407
    - 0.0056209758606876135
    damping:
    - 0.18678311629273675
    - 0.3307424431019828
    - 0.714131302602518
    duration_s: 200.0
delay_injector:
  ros__parameters:
    delay_s: 0.014036444506507775
noise_injector:
  ros__parameters:
    std: 0.00039868478867018965
    seed: 2
    distribution: uniform
