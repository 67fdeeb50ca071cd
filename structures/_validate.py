"""Input checks shared by the structures package: shapes, finiteness, symmetry."""

from __future__ import annotations

import numpy as np

from .exceptions import ShapeError


def as_array(value, shape: tuple, name: str) -> np.ndarray:
    """float64 copy of ``value`` with exactly ``shape`` (``-1`` matches any length)."""
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError) as err:
        raise TypeError(f"{name} must be an array of numbers, got {value!r} ({err})") from None
    ok = arr.ndim == len(shape) and all(s == -1 or s == a for s, a in zip(shape, arr.shape))
    if not ok:
        want = str(tuple("n" if s == -1 else s for s in shape)).replace("'", "")
        raise ShapeError(f"{name} must have shape {want}, got {arr.shape}")
    check_finite(arr, name)
    return arr


def check_finite(arr: np.ndarray, name: str) -> None:
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains NaN or inf")


def check_symmetric(mat: np.ndarray, name: str, rtol: float = 1e-8) -> None:
    scale = max(np.abs(mat).max(), 1e-300)
    if np.abs(mat - np.swapaxes(mat, -1, -2)).max() > rtol * scale:
        raise ValueError(f"{name} must be symmetric")


def check_number(value, name: str, minimum: float = 0.0, strict: bool = True,
                 maximum: float | None = None) -> float:
    """``value`` as a float, finite and above ``minimum`` (``strict``) or at least it, and at most
    ``maximum``; a TypeError for what is not a real number, a ValueError naming ``name`` else."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise TypeError(f"{name} must be a real number, got {value!r}")
    value = float(value)
    low = value > minimum if strict else value >= minimum
    if not (np.isfinite(value) and low and (maximum is None or value <= maximum)):
        if maximum is not None:
            bound = f"in {'(' if strict else '['}{minimum:g}, {maximum:g}]"
        elif minimum == 0:
            bound = "positive and finite" if strict else "finite and >= 0"
        else:
            bound = f"finite and {'>' if strict else '>='} {minimum:g}"
        raise ValueError(f"{name} must be {bound}, got {value!r}")
    return value


def check_count(value, name: str, minimum: int = 1) -> int:
    """``value`` as an int, an integer at least ``minimum``, naming ``name`` when not."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise TypeError(f"{name} must be an integer, got {value!r}")
    if not (np.isfinite(value) and int(value) == value and value >= minimum):
        want = "a positive integer" if minimum == 1 else f"an integer >= {minimum}"
        raise ValueError(f"{name} must be {want}, got {value!r}")
    return int(value)


def check_bool(value, name: str) -> bool:
    """``value`` as a bool; a TypeError naming ``name`` for anything but True or False."""
    if not isinstance(value, (bool, np.bool_)):
        raise TypeError(f"{name} must be True or False, got {value!r}")
    return bool(value)
