"""aerowarp: the unsteady vortex-lattice method on NVIDIA Warp, float64, CPU and GPU."""

from ._device import blas_threads, cpu_threads, cuda_device
from ._far_wake import check_far_wake
from .exceptions import ConvergenceError, SymmetryPlaneError
from .influence import (Wake, bound_aic, induced_velocity, normalwash_matrix, velocity_matrix,
                        wake_aic)
from .gusts import (FrozenTurbulence, Gust, HarmonicGust, OneMinusCosineGust, SharpEdgedGust,
                    von_karman_psd, von_karman_turbulence)
from .lattice import Lattice, collocation_vertex_map, ring_vertex_map
from .linear import LinearSystem, LinearUVLM
from .normalwash import NormalwashDerivatives, normalwash_derivatives
from .steady import MAX_INCIDENCE_DEG, SteadyCache, SteadySolution, free_stream, solve_steady
from .unsteady import UnsteadyFlow, UnsteadyForces, UnsteadySnapshot, UnsteadyState, step

__all__ = [
    "MAX_INCIDENCE_DEG",
    "ConvergenceError",
    "FrozenTurbulence",
    "Gust",
    "HarmonicGust",
    "Lattice",
    "LinearSystem",
    "LinearUVLM",
    "NormalwashDerivatives",
    "OneMinusCosineGust",
    "SharpEdgedGust",
    "SymmetryPlaneError",
    "UnsteadyFlow",
    "UnsteadyForces",
    "UnsteadySnapshot",
    "UnsteadyState",
    "SteadyCache",
    "SteadySolution",
    "Wake",
    "blas_threads",
    "bound_aic",
    "check_far_wake",
    "collocation_vertex_map",
    "cpu_threads",
    "cuda_device",
    "free_stream",
    "induced_velocity",
    "normalwash_derivatives",
    "normalwash_matrix",
    "ring_vertex_map",
    "solve_steady",
    "step",
    "velocity_matrix",
    "von_karman_psd",
    "von_karman_turbulence",
    "wake_aic",
]
