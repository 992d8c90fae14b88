# Numerics and output defaults shared by every case (not a case by itself: no scene).
# A case file says `extends: defaults.yaml` and overrides what it needs.
numerics:
  method: lp             # lp (Lagrangian particles) | sph (the SPH baseline, 1D cases; docs/sph.md)
  scheme: conservative   # conservative (shock-correct) | pressure (the published LP form)
  order: 2               # 2 (limited second order) | 1 (first-order upwind)
  cfl: 0.5               # Courant number, in (0, 1]
  limiter: extremum      # extremum | vanleer | none
  precision: float64     # float64 | float32
  chunk: 256             # time steps per compiled lax.scan
  sph:                   # used only with method: sph
    kernel: m4           # m4 | quintic | wendland_c2 | wendland_c4
    momentum: symmetric  # symmetric | pair_sum | difference
    eta: null            # h = eta (m / rho); null: the kernel's default
    alpha: 1.0           # Monaghan artificial viscosity
    beta: 2.0
    switch: none         # none | balsara
    integrator: heun     # a diffrax Runge-Kutta solver (lpjax.sph.integrate.SOLVERS)
output:
  dir: runs              # run directories are made under this directory
  name: null             # run directory name; null: <scene.name>-<date>-<time>
  snapshots: 10          # equally spaced output times after t = 0 (t_end is the last)
  plot: true             # write profiles.png (with the exact solution where known)
  progress: true         # progress bar on stderr
