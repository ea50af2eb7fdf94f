# Screening region for config/quad_robust.yaml candidates (issue 17): config/regions/quad.yaml with
# 100 draws on seed 3 (tuning uses seed 1, the certification seed 0), so a candidate is chosen on
# draws that neither tuned it nor certify it.
#   escvs-verify CANDIDATE.yaml --region docs/tuning/quad_region_screen.yaml --out DIR
# Also a scenario file for escvs-tune --scenarios (the criteria keys are ignored there).
count: 100
method: random          # independent draws: the binomial confidence interval holds
seed: 3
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
