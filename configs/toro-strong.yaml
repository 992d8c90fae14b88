# Toro's test 3: left half of the Woodward-Colella blast wave (pressure ratio 1e5).
# Transmissive (outflow) ends as in Toro.
extends: defaults.yaml
scene:
  kind: riemann
  name: toro-strong
  left: [1.0, 0.0, 1000.0]
  right: [1.0, 0.0, 0.01]
  x0: 0.5
  domain: [0.0, 1.0]
  boundary: [outflow, outflow]
  gamma: 1.4
  n: 400
  t_end: 0.012
