# Quadcopter verification region (issue 17's target): the whole Euler chart away from its
# singularity, body rates up to 0.5 rad/s, +-30 % inertia and rotational drag, measurement
# delay 0-20 ms, noise std up to 0.1 % of each run's J0. Pass: J below 1 % of J0 within 5 s and
# staying below to the end of the 60 s run; the target is 95 % of the runs.
#   escvs-verify config/quad_robust.yaml --region config/regions/quad.yaml --count 200 --jobs 2 --out DIR
# Also a scenario file for escvs-tune --scenarios (the criteria keys are ignored there).
count: 200
method: random          # independent draws: the binomial confidence interval holds
seed: 0
include_nominal: false
delay_s: [0.0, 0.02]
noise_std_rel: [0.0, 0.001]
perturb: {inertia: 0.3, k_r: 0.3}
region:
  euler0:               # [psi (yaw), theta (pitch), phi (roll)]: +-150 deg, +-75 deg, +-150 deg
    range: [[-2.6179938779914944, 2.6179938779914944], [-1.3089969389957472, 1.3089969389957472],
            [-2.6179938779914944, 2.6179938779914944]]
  omega0: {ball: 0.5}   # [rad/s]
duration_s: 60.0
criteria: {below: 0.01, within_s: 5.0, stay_to_end: true}
target_pass_rate: 0.95
