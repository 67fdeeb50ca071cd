"""aerowarp: the unsteady vortex-lattice method on NVIDIA Warp, float64, CPU and GPU."""

from .influence import (Wake, bound_aic, induced_velocity, normalwash_matrix, velocity_matrix,
                        wake_aic)
from .gusts import (FrozenTurbulence, Gust, HarmonicGust, OneMinusCosineGust, SharpEdgedGust,
                    von_karman_psd, von_karman_turbulence)
from .lattice import Lattice
from .linear import LinearSystem, LinearUVLM, NormalwashDerivatives, normalwash_derivatives
from .steady import SteadyCache, SteadySolution, free_stream, solve_steady
from .unsteady import UnsteadyFlow, UnsteadyForces, UnsteadyState, step

__all__ = [
    "FrozenTurbulence",
    "Gust",
    "HarmonicGust",
    "Lattice",
    "LinearSystem",
    "LinearUVLM",
    "NormalwashDerivatives",
    "OneMinusCosineGust",
    "SharpEdgedGust",
    "UnsteadyFlow",
    "UnsteadyForces",
    "UnsteadyState",
    "SteadyCache",
    "SteadySolution",
    "Wake",
    "bound_aic",
    "free_stream",
    "induced_velocity",
    "normalwash_derivatives",
    "normalwash_matrix",
    "solve_steady",
    "step",
    "velocity_matrix",
    "von_karman_psd",
    "von_karman_turbulence",
    "wake_aic",
]
