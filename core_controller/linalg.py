"""Small dense solves straight through LAPACK: on a 3x3 or 6x6 matrix numpy.linalg's wrappers cost
several times the solve itself, and a control tick makes several."""

from __future__ import annotations

import numpy as np
from scipy.linalg import lapack

_IDENTITY = {n: np.eye(n) for n in range(1, 13)}  # built once: np.eye costs more than a copy


def spd_inverse(S: np.ndarray) -> np.ndarray:
    """Inverse of a symmetric positive-definite matrix."""
    n = S.shape[0]
    _, inverse, info = lapack.dposv(S, _IDENTITY[n] if n in _IDENTITY else np.eye(n))
    if info != 0:
        raise np.linalg.LinAlgError(f"matrix is not positive definite (LAPACK dposv info={info})")
    return inverse


def solve(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """x with A x = b for a square, invertible A."""
    _, _, x, info = lapack.dgesv(A, b)
    if info != 0:
        raise np.linalg.LinAlgError(f"singular matrix (LAPACK dgesv info={info})")
    return x
