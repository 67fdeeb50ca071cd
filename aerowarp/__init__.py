"""aerowarp: the unsteady vortex-lattice method on NVIDIA Warp, float64, CPU and GPU."""

from ._device import blas_threads, cpu_threads
from .influence import (Wake, bound_aic, induced_velocity, normalwash_matrix, velocity_matrix,
                        wake_aic)
from .gusts import (FrozenTurbulence, Gust, HarmonicGust, OneMinusCosineGust, SharpEdgedGust,
                    von_karman_psd, von_karman_turbulence)
from .lattice import Lattice
from .linear import LinearSystem, LinearUVLM, NormalwashDerivatives, normalwash_derivatives
from .steady import SteadyCache, SteadySolution, free_stream, solve_steady
from .unsteady import UnsteadyFlow, UnsteadyForces, UnsteadySnapshot, UnsteadyState, step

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
    "UnsteadySnapshot",
    "UnsteadyState",
    "SteadyCache",
    "SteadySolution",
    "Wake",
    "blas_threads",
    "bound_aic",
    "cpu_threads",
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
