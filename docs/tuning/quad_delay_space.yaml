# Search space for the quadcopter robust law over the default batch (delays 0-20 ms): the robust
# options plus the demodulation phase (a 10 ms mean delay lags a 25 rad/s dither by 0.25 rad),
# dither down to 8 rad/s (smaller phase lag per ms). A is a factor of the starting config's A.
params:
  k:           {low: 0.2, high: 20.0, log: true}
  omega:       {low: 8.0, high: 120.0, log: true}
  A:           {low: 0.3, high: 6.0, log: true}
  e:           {low: -2.0, high: 16.0, zero_below: 0.001}
  kp:          {low: 1.0, high: 60.0, log: true, "off": 0.0}
  lpf_cutoff:  {low: 0.2, high: 8.0, log: true}
  lpf_stages:  {choices: [1, 2, 3, 4]}
  leak:        {low: 0.001, high: 0.5, log: true, "off": 0.0}
  demod_phase: {low: -1.0, high: 1.0, "off": 0.0}
