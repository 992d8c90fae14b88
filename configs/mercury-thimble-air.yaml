# The mercury thimble closed by a lid 5 mm above the pool, the gap filled with air at
# 1 bar: two materials (mercury with its cavitation model, air an ideal gas), density
# ratio 1.1e4, the pool's surface an interface instead of a free surface
# (docs/applications.md). Everything else is the quick thimble's.
extends: mercury-thimble.yaml
scene:
  name: mercury-thimble-air
  gas_gap: 0.005         # m between the pool's surface and the lid
gas:                     # air at rest
  rho: 1.2               # kg/m^3
  pressure: 1.0e5        # Pa
  gamma: 1.4
