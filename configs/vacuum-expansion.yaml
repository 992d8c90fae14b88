# A gas column against a wall expanding into vacuum (Toro sec. 4.6.1).
# One rarefaction; its front moves at u + 2c/(gamma - 1).
extends: defaults.yaml
scene:
  kind: vacuum-column
  name: vacuum-expansion
  left: [1.0, 0.0, 1.0]      # rho, u, P of the gas column
  domain: [0.0, 0.5]         # wall at 0, free surface at 0.5 (length 0.5)
  gamma: 1.4
  n: 200
  t_end: 0.1
