# Search space for the satellite robust law (escvs-tune config/satellite_robust.yaml --space),
# narrowed by the averaged-system analysis (README "Why the satellite's averaged loop was marginal"):
# - the slow pair is the scalar loop s^2 (s + d) + g (1 + kp s) with d = D/I = 0.2 1/s on every
#   axis; it is damped only if kp > 1/d = 5 s (filter lag permitting) or with a leak of at least
#   ~0.01 1/s, so the leak is always on here and kp spans both sides of 5 s;
# - the ripple of uhat (amplitude k J) moves the body far more than the dither itself (its
#   rate ~ k J c / omega against A), so small k with large A and omega is searched (g ~ k A C).
# A is a factor of the config's A. demod_phase stays off.
params:
  k:          {low: 0.1, high: 10.0, log: true}
  omega:      {low: 20.0, high: 150.0, log: true}
  A:          {low: 0.5, high: 10.0, log: true}
  e:          {low: -5.0, high: 25.0, zero_below: 0.001}
  kp:         {low: 0.3, high: 30.0, log: true, "off": 0.0}
  lpf_cutoff: {low: 0.2, high: 5.0, log: true}
  lpf_stages: {choices: [2, 3, 4]}
  leak:       {low: 0.005, high: 0.5, log: true}
