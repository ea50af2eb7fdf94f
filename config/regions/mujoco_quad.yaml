# MuJoCo quadcopter verification region around the paper's start (issue 18, the composed
# example's controller set offline): each quaternion component of qpos0 within +-0.02 of the
# paper's euler0 (the plant normalises it), measurement delay 2-5 ms (the objective node's DDS
# hop), noise std up to 0.05 % of each run's J0. Pass: J below 1 % of J0 within 10 s and staying
# below to the end of the 20 s run.
#   escvs-verify config/mujoco_quad.yaml docs/tuning/quad_channels_paper/best.yaml \
#       --region config/regions/mujoco_quad.yaml --out DIR
count: 16
method: random
seed: 0
include_nominal: true
delay_s: [0.002, 0.005]
noise_std_rel: [0.0, 0.0005]
region:
  qpos0:                # free joint: x, y, z (fixed), then the quaternion w, x, y, z
    range: [[0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.9634536400693527, 1.0034536400693527],
            [0.07190887949298547, 0.11190887949298547], [0.11834685985111964, 0.15834685985111964],
            [0.05233147360602107, 0.09233147360602107]]
duration_s: 20.0
criteria: {below: 0.01, within_s: 10.0, stay_to_end: true}
target_pass_rate: 0.95
