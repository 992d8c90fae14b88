# Toro's test 2 ("123 problem"): two strong rarefactions, a near-vacuum centre.
# Transmissive (outflow) ends as in Toro; walls would reflect shocks that meet the fans
# before t_end.
extends: defaults.yaml
scene:
  kind: riemann
  name: toro-123
  left: [1.0, -2.0, 0.4]
  right: [1.0, 2.0, 0.4]
  x0: 0.5
  domain: [0.0, 1.0]
  boundary: [outflow, outflow]
  gamma: 1.4
  n: 400
  t_end: 0.15
