# escvs-tune scenario batch of the satellite_robust region tuning (issue 17): 12 independent draws
# of config/regions/satellite.yaml's region (seed 5, not the verification's seed 0).
count: 12
method: random
seed: 5
include_nominal: false
delay_s: [0.0, 0.02]
noise_std_rel: [0.0, 0.001]
perturb: {inertia: 0.3, wheel_inertia: 0.3, damping: 0.3}
region:
  q0: {rotation: uniform}
  omega0: {ball: 0.05}
