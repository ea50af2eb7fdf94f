# Third stage of the satellite study (escvs-tune docs/tuning/satellite_hpf/best.yaml --space): the
# stage-2 space narrowed again around the best sets of both stages, with the demodulation phase
# free (the batch's delays of 0-20 ms lag the dither by 0-0.7 rad at omega 35 rad/s). A
# refinement, reported as such. A is a factor of the starting file's A.
params:
  k:           {low: 0.3, high: 1.0, log: true}
  omega:       {low: 28.0, high: 50.0, log: true}
  A:           {low: 0.5, high: 1.6, log: true}
  e:           {low: 1.5, high: 6.0, log: true}
  kp:          {low: 1.0, high: 10.0, log: true, "off": 0.0}
  lpf_cutoff:  {low: 0.2, high: 1.0, log: true}
  lpf_stages:  {choices: [2, 3]}
  leak:        {low: 0.1, high: 0.45, log: true}
  demod_phase: {low: -0.6, high: 0.6, "off": 0.0}
