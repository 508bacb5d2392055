"""Checking an analytic gradient against central finite differences.

Used by the tests of Lemma 3 (``lemma:policy_grad``) and available to
users who write their own cost or gradient code.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from .errors import InvalidOptionError

__all__ = ["central_difference_gradient", "GradientCheck", "check_gradient"]


def central_difference_gradient(
    f: Callable[[np.ndarray], float], X: np.ndarray, *, step: float | None = None
) -> np.ndarray:
    """The gradient of the scalar ``f`` at ``X`` by central differences.

    Parameters
    ----------
    f : callable
        ``f(X) -> float`` for arrays of ``X``'s shape.
    X : ndarray
    step : float, optional
        Absolute step; default ``eps**(1/3) * max(1, max|X|)``, which balances
        the ``O(h^2)`` truncation error against the ``O(eps/h)`` rounding
        error of a central difference.
    """
    X = np.asarray(X, dtype=float)
    h = float(np.finfo(float).eps ** (1.0 / 3.0) * max(1.0, np.max(np.abs(X)))) if step is None else step
    if not h > 0:
        raise InvalidOptionError(f"step must be > 0; got {step!r}")
    G = np.empty_like(X)
    for idx in np.ndindex(X.shape):
        Xp = X.copy()
        Xm = X.copy()
        Xp[idx] += h
        Xm[idx] -= h
        G[idx] = (f(Xp) - f(Xm)) / (2.0 * h)
    return G


@dataclass(frozen=True)
class GradientCheck:
    """Result of :func:`check_gradient`.

    Attributes
    ----------
    passed : bool
        ``relative_error <= rtol``.
    relative_error : float
        ``||G - G_fd||_F / max(||G||_F, ||G_fd||_F)``.
    rtol : float
    finite_difference : ndarray
    """

    passed: bool
    relative_error: float
    rtol: float
    finite_difference: np.ndarray


def check_gradient(
    f: Callable[[np.ndarray], float],
    X: np.ndarray,
    G: np.ndarray,
    *,
    rtol: float = 1e-6,
    step: float | None = None,
) -> GradientCheck:
    """Compare an analytic gradient ``G`` of ``f`` at ``X`` with central
    differences, in relative Frobenius norm.

    A gradient that is (numerically) zero gives ``relative_error = 0`` only
    when the finite difference is zero too; compare at points away from
    stationarity.
    """
    if not rtol > 0:
        raise InvalidOptionError(f"rtol must be > 0; got {rtol!r}")
    G = np.asarray(G, dtype=float)
    G_fd = central_difference_gradient(f, X, step=step)
    if G.shape != G_fd.shape:
        raise InvalidOptionError(f"G has shape {G.shape}; expected {G_fd.shape} (the shape of X)")
    scale = max(np.linalg.norm(G), np.linalg.norm(G_fd))
    err = 0.0 if scale == 0 else float(np.linalg.norm(G - G_fd) / scale)
    return GradientCheck(err <= rtol, err, rtol, G_fd)
