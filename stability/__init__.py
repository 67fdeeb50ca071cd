"""stability: coupled aeroelastic analysis of flexible wings (joins ``structures`` and ``aerowarp``).

Wing models and cases; the coupled model (:class:`AeroelasticModel`, built once per wing, root
angle and device) and the flight condition (:class:`FlightCondition`); the beam-lattice mapping,
static aeroelastic equilibrium, the linear aeroelastic model about it (modal structure, linear
UVLM, Krylov ROM, coupled state space) and flutter sweeps; nonlinear time-domain gust response;
structural studies of wing beams; results as data (``to_xarray``, ``save``, :func:`load`). The
command line (``aerowarp``) is in ``stability.cli``.
"""

from . import cases
from .aeroelastic import LinearModel, linear_model, linear_system
from .controls import ControlSurface
from .convergence import ConvergenceStudy, convergence_study
from .exceptions import Interrupted
from .flutter import FlutterEvent, FlutterResult, StructuralModeError, flutter_sweep
from .fullorder import FullOrderModes, RomError, full_order_eigenvalues
from .mapping import StripMap
from .maps import FlutterMap, GustBatch, StaticMap, flutter_map, gust_batch, open_map, static_map
from .model import AeroelasticModel, FlightCondition, ModelMismatchError
from .results import FrequencyResponse, load
from .settings import CouplingSettings, LinearSettings, StaticSettings
from .static import (AeroelasticConvergenceError, StaticEquilibrium, StaticSweep, section_incidence_deg,
                     solve_equilibrium, static_equilibrium, static_sweep)
from .structural import BendingTest, DeformedModes, TorsionTest, bending_test, deformed_modes, torsion_test
from .timedomain import (AeroelasticStepper, Checkpoint, CheckpointError, StepResult, TimeHistory,
                         gust_response)
from .wing import WingModel

__all__ = [
    "AeroelasticConvergenceError", "AeroelasticModel", "AeroelasticStepper", "BendingTest", "Checkpoint",
    "CheckpointError", "ControlSurface", "ConvergenceStudy", "CouplingSettings", "DeformedModes",
    "FlightCondition", "FlutterEvent", "FlutterMap", "FlutterResult", "FrequencyResponse", "FullOrderModes",
    "GustBatch", "Interrupted", "LinearModel", "LinearSettings", "ModelMismatchError", "RomError",
    "StaticEquilibrium", "StaticMap", "StaticSettings", "StaticSweep", "StepResult", "StripMap",
    "StructuralModeError", "TimeHistory", "TorsionTest", "WingModel", "bending_test", "cases",
    "convergence_study", "deformed_modes", "flutter_map", "flutter_sweep", "full_order_eigenvalues", "gust_batch",
    "gust_response", "linear_model", "linear_system", "load", "open_map", "section_incidence_deg",
    "solve_equilibrium", "static_equilibrium", "static_map", "static_sweep", "torsion_test"
]
