"""Small dense linear-algebra helpers shared by the numerical modules.

Tolerances here are relative, in the style of ``scipy.linalg._solvers``:
a matrix is symmetric when ``||M - M^T||_1 <= 100 * spacing(||M||_1)``.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "symmetrize",
    "min_eig",
    "spectral_radius",
    "relative_residual",
]

#: Multiples of machine spacing allowed in the symmetry test (scipy uses 100).
SYMMETRY_ULPS = 100.0


def symmetrize(M: np.ndarray) -> np.ndarray:
    """Return ``(M + M^T) / 2``.

    Parameters
    ----------
    M : ndarray, shape (n, n)
        A square matrix.

    Returns
    -------
    ndarray, shape (n, n)
        The symmetric part of ``M``.
    """
    return (M + M.T) / 2.0


def symmetry_defect(M: np.ndarray) -> tuple[float, float]:
    """Return ``(||M - M^T||_1, allowed)`` for the relative symmetry test."""
    scale = float(np.linalg.norm(M, 1))
    return float(np.linalg.norm(M - M.T, 1)), SYMMETRY_ULPS * float(np.spacing(scale))


def min_eig(M: np.ndarray) -> float:
    """Smallest eigenvalue of the symmetric part of ``M``.

    Parameters
    ----------
    M : ndarray, shape (n, n)
        A square matrix; only ``(M + M^T) / 2`` is used.

    Returns
    -------
    float
        ``lambda_min((M + M^T) / 2)``.
    """
    return float(np.linalg.eigvalsh(symmetrize(M))[0])


def spectral_radius(M: np.ndarray) -> float:
    """Largest modulus of an eigenvalue of the square matrix ``M``.

    Parameters
    ----------
    M : ndarray, shape (n, n)
        A square matrix (``n = 0`` is allowed).

    Returns
    -------
    float
        ``rho(M) = max |lambda_i(M)|``; ``0.0`` for an empty matrix.
    """
    if M.size == 0:
        return 0.0
    return float(np.max(np.abs(np.linalg.eigvals(M))))


def relative_residual(residual: np.ndarray, *terms: np.ndarray) -> float:
    r"""``||residual||_F / sum_i ||terms_i||_F`` (0 when all terms vanish).

    Normalizing by the sum of the norms of the terms that make up an
    equation gives a backward-error-like measure, independent of scaling.

    Parameters
    ----------
    residual : ndarray
        The residual of the equation (left side minus right side).
    *terms : ndarray
        The terms that make up the equation, whose Frobenius norms are
        summed for the scale.

    Returns
    -------
    float
        The relative residual; ``0.0`` when the residual and all terms
        vanish, ``inf`` when only the terms do.
    """
    scale = sum(float(np.linalg.norm(t)) for t in terms)
    num = float(np.linalg.norm(residual))
    if scale == 0.0:
        return 0.0 if num == 0.0 else float("inf")
    return num / scale
