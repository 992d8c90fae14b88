# A smooth right-moving simple wave in a periodic box (for convergence orders).
# Exact by characteristics until it breaks at t = 1 / (A c0 k (gamma + 1) / 2), ~133 here.
extends: defaults.yaml
scene:
  kind: smooth-wave
  name: smooth-wave
  amplitude: 1.0e-3
  domain: [0.0, 1.0]
  gamma: 1.4
  n: 256
  t_end: 1.0
