# Satellite verification region (issue 17's target): attitude uniform over all rotations, body
# rates up to 0.05 rad/s, +-30 % inertia, wheel inertia and damping, measurement delay 0-20 ms,
# noise std up to 0.1 % of each run's J0. Pass: J below 1 % of J0 by the end of the 300 s run
# (and from its settling time on), wheels <= 600 rad/s throughout; target 95 % of the runs.
#   escvs-verify docs/tuning/satellite_channels_paper/best.yaml --region config/regions/satellite.yaml \
#     --count 50 --jobs 2 --out DIR
# Also a scenario file for escvs-tune --scenarios (the criteria keys are ignored there).
count: 200
method: random          # independent draws: the binomial confidence interval holds
seed: 0
include_nominal: false
delay_s: [0.0, 0.02]
noise_std_rel: [0.0, 0.001]
perturb: {inertia: 0.3, wheel_inertia: 0.3, damping: 0.3}
region:
  q0: {rotation: uniform}     # unit quaternion uniform on the sphere (Haar on SO(3))
  omega0: {ball: 0.05}        # [rad/s]
duration_s: 300.0
criteria: {below: 0.01, within_s: 300.0, stay_to_end: true, max_wheel_speed: 600.0}
target_pass_rate: 0.95
