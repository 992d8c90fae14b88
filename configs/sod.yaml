# Sod's shock tube between walls (Sod 1978; Toro's test 1).
extends: defaults.yaml
scene:
  kind: riemann
  name: sod
  left: [1.0, 0.0, 1.0]      # rho, u, P for x < x0
  right: [0.125, 0.0, 0.1]   # rho, u, P for x > x0
  x0: 0.5
  domain: [0.0, 1.0]
  boundary: [wall, wall]
  gamma: 1.4
  n: 400
  layout: uniform
  t_end: 0.2
