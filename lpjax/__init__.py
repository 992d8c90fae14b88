"""lpjax: a differentiable Lagrangian particle (LP) solver for compressible flows, in JAX.

The LP method of Samulyak et al. (J. Comput. Phys. 362 (2018) 1-19): each particle is a
Lagrangian cell; derivatives from generalised finite differences on one-sided stencils;
a particle-based upwind scheme, first and second order, with a limiter and no artificial
viscosity. Importing lpjax changes no JAX setting: call :func:`set_precision`.
"""
from .boundary import Boundary
from .caches import clear_caches
from .eos import PolytropicGas, StiffenedGas
from .errors import NonFiniteStateError, NonPhysicalStateError
from .precision import set_precision
from .problems import Problem, acoustic_wave, riemann_problem, vacuum_column
from .solver import Result, rollout, run
from .state import Particles, totals

__version__ = "0.1.0"

__all__ = [
    "Boundary", "clear_caches", "PolytropicGas", "StiffenedGas", "NonFiniteStateError", "NonPhysicalStateError",
    "set_precision", "Problem", "acoustic_wave", "riemann_problem", "vacuum_column", "Result",
    "rollout", "run", "Particles", "totals",
]
