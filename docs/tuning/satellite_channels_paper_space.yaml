# Search space for the channels law from the paper's satellite config (escvs-tune
# config/satellite.yaml docs/tuning/satellite_channels_overlay.yaml --space THIS_FILE). The same
# reasoning as docs/tuning/satellite_hpf_space.yaml: small k with a large A (a small uhat ripple),
# the high-pass filter and the leak on. A is a factor of the paper's A (Table 1): wide, x3-x1000.
params:
  k:          {low: 0.05, high: 5.0, log: true}
  omega:      {low: 20.0, high: 150.0, log: true}
  A:          {low: 3.0, high: 1000.0, log: true}
  e:          {low: 0.3, high: 20.0, log: true}
  kp:         {low: 1.0, high: 20.0, log: true, "off": 0.0}
  lpf_cutoff: {low: 0.2, high: 3.0, log: true}
  lpf_stages: {choices: [2, 3, 4]}
  leak:       {low: 0.02, high: 1.0, log: true}
