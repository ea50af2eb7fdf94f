# Search space for the satellite CHANNELS law (escvs-tune config/satellite_channels.yaml --space):
# the same reasoning as docs/tuning/satellite_hpf_space.yaml (small k with a large A, the
# high-pass filter on, the leak on), centred on config/satellite_channels.yaml. The channel
# structure (channels, channel_ratios) is the config's; omega scales every channel's frequency.
# A is a factor of the config's A.
params:
  k:          {low: 0.05, high: 2.0, log: true}
  omega:      {low: 20.0, high: 150.0, log: true}
  A:          {low: 0.2, high: 5.0, log: true}
  e:          {low: 0.3, high: 10.0, log: true}
  kp:         {low: 1.0, high: 20.0, log: true, "off": 0.0}
  lpf_cutoff: {low: 0.2, high: 3.0, log: true}
  lpf_stages: {choices: [2, 3, 4]}
  leak:       {low: 0.02, high: 1.0, log: true}
