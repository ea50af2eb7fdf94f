# Unicycle verification region (issue 17's target): start 0.5-10 m from the target (uniform in
# area), any heading, forward/backward speed up to 0.5 m/s, +-30 % dissipation d_v and d_omega,
# measurement delay 0-20 ms, noise std up to 0.1 % of each run's J0. Pass: within 0.1 m of the
# target (J = squared distance < 0.01 m^2) by 300 s and staying there; the target is every run
# (report.md also gives the pass rate from beyond 5 m: the issue asks >= 95 % there).
#   escvs-verify config/unicycle_robust.yaml --region config/regions/unicycle.yaml --count 200 --jobs 2 --out DIR
# Also a scenario file for escvs-tune --scenarios (the criteria keys are ignored there).
count: 200
method: random          # independent draws: the binomial confidence interval holds
seed: 0
include_nominal: false
delay_s: [0.0, 0.02]
noise_std_rel: [0.0, 0.001]
perturb: {d_v: 0.3, d_omega: 0.3}
region:
  position0: {annulus: [0.5, 10.0], about: target}   # [m]
  heading0: {range: [-3.141592653589793, 3.141592653589793]}
  v0: {range: [-0.5, 0.5]}                            # [m/s]
duration_s: 300.0
criteria: {below_abs: 0.01, within_s: 300.0, stay_to_end: true}
target_pass_rate: 1.0
