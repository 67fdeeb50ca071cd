"""structures: a geometrically exact beam library (displacements and CRV rotations, CasADi tangents).

Stands alone: it never imports ``aerowarp`` or ``stability``.
"""

from .assembly import Assembled, Assembler, assembler
from .beam import Beam, shape_functions
from .dynamic import GeneralizedAlpha, mechanical_energy
from .exceptions import ConvergenceError, EvaluationError, LargeStrainWarning, ShapeError, SingularMatrixError
from .kinematics import rotated_jacobian, rotated_work_hessian, rotation_derivative
from .loads import Loads
from .modal import Modes, classify, eigenmodes, linear_matrices, mac, modes, track
from .rotation import crv_coefficients, crv_compose, crv_rescale, crv_to_matrix, matrix_to_crv, skew
from .sections import (NASTRAN_TO_B, SLOTS_4X4, SLOTS_6X6, LumpedMass, Section, lumped_mass_from_frame,
                       section_mass, section_stiffness)
from .state import BeamState
from .pazy import pazy_beam
from .static import solve_static
from .strains import INTERNAL_LOADS, STRAIN_LIMIT, check_strains, internal_loads, section_strains

__all__ = [
    "Assembled", "Assembler", "assembler",
    "Beam", "BeamState", "GeneralizedAlpha", "mechanical_energy", "Loads", "LumpedMass",
    "ConvergenceError", "EvaluationError", "LargeStrainWarning", "ShapeError", "SingularMatrixError",
    "STRAIN_LIMIT", "check_strains", "section_strains", "INTERNAL_LOADS", "internal_loads",
    "Modes", "classify", "eigenmodes", "linear_matrices", "mac", "modes", "track", "pazy_beam",
    "section_mass", "section_stiffness", "Section", "lumped_mass_from_frame", "NASTRAN_TO_B", "SLOTS_4X4",
    "SLOTS_6X6", "solve_static", "shape_functions",
    "skew", "crv_coefficients", "crv_to_matrix", "matrix_to_crv", "crv_rescale", "crv_compose",
    "rotated_jacobian", "rotated_work_hessian", "rotation_derivative",
]
