# Search space for the quadcopter CHANNELS law (escvs-tune docs/tuning/quad_channels.yaml --space): one
# estimate and one dither frequency per body axis. The channels' beat frequencies
# omega * |r_g - r_h| (0.18 omega and more with the ratios [1, 1.18, 1.73]) must stay well above
# the loop's bandwidth, so omega reaches the sampling limit (362 rad/s at 1 kHz for the top
# channel); A is a factor of the config's A (Table 2), up to x300 (a dither A / omega of at most 1 deg).
params:
  k:          {low: 0.01, high: 10.0, log: true}
  omega:      {low: 20.0, high: 362.0, log: true}
  A:          {low: 0.3, high: 300.0, log: true}
  e:          {low: -5.0, high: 20.0, zero_below: 0.001}
  kp:         {low: 0.01, high: 30.0, log: true, "off": 0.0}
  lpf_cutoff: {low: 0.05, high: 10.0, log: true}
  lpf_stages: {choices: [1, 2, 3, 4]}
  leak:       {low: 0.001, high: 3.0, log: true, "off": 0.0}
