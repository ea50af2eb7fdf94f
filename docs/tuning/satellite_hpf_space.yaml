# Search space for the satellite robust law under delay and noise (escvs-tune
# config/satellite_robust.yaml --space), narrowed by the analysis in the README ("Satellite: what
# limits the worst case"):
# - the uhat ripple (amplitude k J, fed back through C, which is ~1e5 times A) moves the body
#   10-1e4 times more than the dither; a delay tau turns a fraction omega*tau of it into a false
#   gradient, so the high-pass filter is always on (it removes J's DC from the ripple: e 0.3-5
#   1/s, well below omega) and k is small with A large (g ~ k A C keeps the loop's speed);
# - the noise enters uhat as k omega n: small k again;
# - the slow pair needs kp > 1/d = 5 s or a leak: the leak is always on, kp on or off.
# A is a factor of the config's A (config/satellite_robust.yaml: Table 1 x 0.8).
params:
  k:          {low: 0.03, high: 2.0, log: true}
  omega:      {low: 20.0, high: 150.0, log: true}
  A:          {low: 3.0, high: 60.0, log: true}
  e:          {low: 0.3, high: 5.0, log: true}
  kp:         {low: 1.0, high: 20.0, log: true, "off": 0.0}
  lpf_cutoff: {low: 0.2, high: 3.0, log: true}
  lpf_stages: {choices: [2, 3, 4]}
  leak:       {low: 0.005, high: 0.3, log: true}
