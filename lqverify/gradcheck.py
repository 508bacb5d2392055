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
    f: Callable[[np.ndarray], float], X: np.ndarray, *, step: float | None = None,
    order: int = 2,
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
    order : {2, 4}, default 2
        Order of the stencil: ``(f(X + h) - f(X - h)) / 2h`` (truncation
        error ``h^2 f^(3) / 6``), or the five-point
        ``(8 [f(X + h) - f(X - h)] - [f(X + 2h) - f(X - 2h)]) / 12h``
        (truncation ``h^4 f^(5) / 30``), for functions steep enough that the
        second-order truncation error shows (costs near the boundary of the
        stabilizing set).  The default step is the same for both, so the
        stencil stays close to ``X`` (``X +- 2h`` must be in ``f``'s domain).
    """
    X = np.asarray(X, dtype=float)
    h = float(np.finfo(float).eps ** (1.0 / 3.0) * max(1.0, np.max(np.abs(X)))) if step is None else step
    if not h > 0:
        raise InvalidOptionError(f"step must be > 0; got {step!r}")
    if order not in (2, 4):
        raise InvalidOptionError(f"order must be 2 or 4; got {order!r}")
    G = np.empty_like(X)
    for idx in np.ndindex(X.shape):
        Xp = X.copy()
        Xm = X.copy()
        Xp[idx] += h
        Xm[idx] -= h
        d1 = f(Xp) - f(Xm)
        if order == 2:
            G[idx] = d1 / (2.0 * h)
            continue
        Xp[idx] += h
        Xm[idx] -= h
        G[idx] = (8.0 * d1 - (f(Xp) - f(Xm))) / (12.0 * h)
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
    order: int = 2,
) -> GradientCheck:
    """Compare an analytic gradient ``G`` of ``f`` at ``X`` with central
    differences (:func:`central_difference_gradient` with ``step`` and
    ``order``), in relative Frobenius norm.

    A gradient that is (numerically) zero gives ``relative_error = 0`` only
    when the finite difference is zero too; compare at points away from
    stationarity.
    """
    if not rtol > 0:
        raise InvalidOptionError(f"rtol must be > 0; got {rtol!r}")
    G = np.asarray(G, dtype=float)
    G_fd = central_difference_gradient(f, X, step=step, order=order)
    if G.shape != G_fd.shape:
        raise InvalidOptionError(f"G has shape {G.shape}; expected {G_fd.shape} (the shape of X)")
    scale = max(np.linalg.norm(G), np.linalg.norm(G_fd))
    err = 0.0 if scale == 0 else float(np.linalg.norm(G - G_fd) / scale)
    return GradientCheck(err <= rtol, err, rtol, G_fd)
