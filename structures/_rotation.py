"""Deprecated alias of :mod:`structures.rotation`, kept until its last importers move."""

from .rotation import crv_compose, crv_rescale, crv_to_matrix, matrix_to_crv, skew  # noqa: F401

__all__ = ["skew", "crv_to_matrix", "matrix_to_crv", "crv_rescale", "crv_compose"]
