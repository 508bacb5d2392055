"""Checking an analytic gradient against central finite differences.

Used by the tests of Lemma 3 (``lemma:policy_grad``) and available to
users who write their own cost or gradient code.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .errors import InvalidOptionError

__all__ = ["central_difference_gradient", "GradientCheck", "check_gradient"]


def _stencil(f: Callable[[np.ndarray], float], X: np.ndarray, h: float, order: int) -> np.ndarray:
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


#: Steps of the adaptive rule: ``eps^(1/5) max(1, max|X|) 4^-k``, ``k = 0..ADAPTIVE_STEPS - 1``.
ADAPTIVE_STEPS = 6


def central_difference_gradient(
    f: Callable[[np.ndarray], float], X: np.ndarray, *, step: float | str | None = None,
    order: int = 2,
) -> np.ndarray:
    """The gradient of the scalar ``f`` at ``X`` by central differences.

    Parameters
    ----------
    f : callable
        ``f(X) -> float`` for arrays of ``X``'s shape.
    X : ndarray
        The point (any shape; converted to float).
    step : float, "adaptive" or None, default None
        Absolute step.  ``None``: ``eps**(1/(order+1)) * max(1, max|X|)``,
        which balances the ``O(h^order)`` truncation error against the
        ``O(noise/h)`` rounding error for ``f`` accurate to ``eps``
        (``eps^(1/3) ~ 6e-6``, ``eps^(1/5) ~ 7e-4``).  ``"adaptive"`` (with
        ``order=4``): the five-point stencil at the steps
        ``eps^(1/5) max(1, max|X|) 4^-k``, ``k = 0, ..., 5``, and the
        estimate at the step ``h_k`` whose difference from the next,
        ``||G_k - G_{k+1}||``, is smallest (that difference bounds the error
        of ``G_k`` up to a factor near 1 whichever of truncation or noise
        dominates); steps whose stencil leaves ``f``'s domain (``f``
        raises :class:`ArithmeticError` or :class:`ValueError`, or returns a
        non-finite value) are skipped.  For functions computed to less than
        full precision *and* steep: an LQ cost from a Stein solve is
        accurate to ~1e-12 relative with a gradient that can be small beside
        ``|f| / |X|`` (wants a large step), and near the boundary of the
        stabilizing set it is steep (wants a small one).
    order : {2, 4}, default 2
        Order of the stencil: ``(f(X + h) - f(X - h)) / 2h`` (truncation
        error ``h^2 f^(3) / 6``), or the five-point
        ``(8 [f(X + h) - f(X - h)] - [f(X + 2h) - f(X - 2h)]) / 12h``
        (truncation ``h^4 f^(5) / 30``; ``X +- 2h`` must lie in ``f``'s
        domain).

    Returns
    -------
    ndarray
        The estimate of ``nabla f(X)``, of ``X``'s shape.

    Raises
    ------
    InvalidOptionError
        ``order`` is not 2 or 4; ``step`` is not positive, or is a string
        other than ``"adaptive"``, or ``"adaptive"`` without ``order=4``;
        or every adaptive step left ``f``'s domain.
    """
    X = np.asarray(X, dtype=float)
    if order not in (2, 4):
        raise InvalidOptionError(f"order must be 2 or 4; got {order!r}")
    scale = max(1.0, float(np.max(np.abs(X)))) if X.size else 1.0
    if isinstance(step, str):
        if step != "adaptive" or order != 4:
            raise InvalidOptionError(f"step must be a number > 0, None, or 'adaptive' (with "
                                     f"order=4); got {step!r} with order={order!r}")
        return _adaptive(f, X, float(np.finfo(float).eps ** 0.2 * scale))
    h = float(np.finfo(float).eps ** (1.0 / (order + 1)) * scale) if step is None else step
    if not h > 0:
        raise InvalidOptionError(f"step must be > 0; got {step!r}")
    return _stencil(f, X, h, order)


def _adaptive(f: Callable[[np.ndarray], float], X: np.ndarray, h0: float) -> np.ndarray:
    estimates = []
    for k in range(ADAPTIVE_STEPS):
        try:
            G = _stencil(f, X, h0 * 4.0**-k, 4)
        except (ArithmeticError, ValueError):
            G = None
        estimates.append(G if G is not None and np.all(np.isfinite(G)) else None)
    pairs = [(float(np.linalg.norm(a - b)), k)
             for k, (a, b) in enumerate(itertools.pairwise(estimates))
             if a is not None and b is not None]
    if not pairs:
        last = estimates[-1]
        if last is None:
            raise InvalidOptionError("every adaptive step left f's domain; give a smaller step")
        return last
    best = estimates[min(pairs)[1]]
    assert best is not None             # pairs holds only the k with estimates[k] set
    return best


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
        The tolerance the check used.
    finite_difference : ndarray
        The central-difference estimate ``G_fd``, of ``X``'s shape.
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
    step: float | str | None = None,
    order: int = 2,
) -> GradientCheck:
    """Compare an analytic gradient ``G`` of ``f`` at ``X`` with central
    differences (:func:`central_difference_gradient` with ``step`` and
    ``order``), in relative Frobenius norm.

    A gradient that is (numerically) zero gives ``relative_error = 0`` only
    when the finite difference is zero too; compare at points away from
    stationarity.

    Parameters
    ----------
    f : callable
        ``f(X) -> float`` for arrays of ``X``'s shape.
    X : ndarray
        The point.
    G : array_like
        The analytic gradient at ``X``, of ``X``'s shape.
    rtol : float, default 1e-6
        The largest relative error that passes, ``> 0``.
    step : float, "adaptive" or None, default None
        As for :func:`central_difference_gradient`.
    order : {2, 4}, default 2
        As for :func:`central_difference_gradient`.

    Returns
    -------
    GradientCheck
        Whether ``||G - G_fd||_F / max(||G||_F, ||G_fd||_F) <= rtol``,
        the error and ``G_fd``.

    Raises
    ------
    InvalidOptionError
        ``rtol <= 0``, ``G`` does not have ``X``'s shape, or ``step`` or
        ``order`` is invalid (see :func:`central_difference_gradient`).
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
