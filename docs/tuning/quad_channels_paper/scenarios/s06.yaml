# escvs-tune scenario 6: delay 2.67 ms, noise 0.086 % J0, inertia x[0.845, 1.156, 0.892], k_r x[0.879, 0.823, 1.260]
quadcopter_sim:
  ros__parameters:
    inertia:
    - 0.0063354300410813184
    - 0.008671201751405962
    - 0.011595297379335004
    k_r:
    - 0.08792074039102105
    - 0.08234608989756387
    - 0.1889482992025299
    duration_s: 60.0
delay_injector:
  ros__parameters:
    delay_s: 0.0026716354965364807
noise_injector:
  ros__parameters:
    std: 0.00012301031727701784
    seed: 6
    distribution: uniform
