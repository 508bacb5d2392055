"""Small dense linear-algebra helpers shared by the numerical modules.

Tolerances here are relative, in the style of ``scipy.linalg._solvers``:
a matrix is symmetric when ``||M - M^T||_1 <= 100 * spacing(||M||_1)``.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "symmetrize",
    "is_symmetric",
    "min_eig",
    "spectral_radius",
    "relative_residual",
]

#: Multiples of machine spacing allowed in the symmetry test (scipy uses 100).
SYMMETRY_ULPS = 100.0


def symmetrize(M: np.ndarray) -> np.ndarray:
    """Return ``(M + M^T) / 2``."""
    return (M + M.T) / 2.0


def symmetry_defect(M: np.ndarray) -> tuple[float, float]:
    """Return ``(||M - M^T||_1, allowed)`` for the relative symmetry test."""
    scale = float(np.linalg.norm(M, 1))
    return float(np.linalg.norm(M - M.T, 1)), SYMMETRY_ULPS * float(np.spacing(scale))


def is_symmetric(M: np.ndarray) -> bool:
    """Relative symmetry test: ``||M - M^T||_1 <= 100 * spacing(||M||_1)``."""
    defect, allowed = symmetry_defect(M)
    return defect <= allowed


def min_eig(M: np.ndarray) -> float:
    """Smallest eigenvalue of the symmetric part of ``M``."""
    return float(np.linalg.eigvalsh(symmetrize(M))[0])


def spectral_radius(M: np.ndarray) -> float:
    """Largest modulus of an eigenvalue of the square matrix ``M``."""
    if M.size == 0:
        return 0.0
    return float(np.max(np.abs(np.linalg.eigvals(M))))


def relative_residual(residual: np.ndarray, *terms: np.ndarray) -> float:
    r"""``||residual||_F / sum_i ||terms_i||_F`` (0 when all terms vanish).

    Normalizing by the sum of the norms of the terms that make up an
    equation gives a backward-error-like measure, independent of scaling.
    """
    scale = sum(float(np.linalg.norm(t)) for t in terms)
    num = float(np.linalg.norm(residual))
    if scale == 0.0:
        return 0.0 if num == 0.0 else float("inf")
    return num / scale
