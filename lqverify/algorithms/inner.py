r"""The inner loop: policy optimization of player 1's ``K`` for a fixed ``L``.

Updates (``equ:inner_gd``, ``equ:inner_natural_gd``,
``equ:inner_gauss_newton``), from a stabilizing ``K0``:

.. math::

    K' = K - \alpha\,\nabla_K C(K, L)                       \quad (pg),\qquad
    K' = K - \alpha\,\nabla_K C(K, L)\,\Sigma_{K,L}^{-1}     \quad (npg),\qquad
    K' = K - \alpha\,(R^u + B^T P_{K,L} B)^{-1}\nabla_K C(K, L)\,\Sigma_{K,L}^{-1} \quad (gn).

Proposition 1 (``prop:inner_full_grad_conv``): for ``L`` in ``Omega_``
each stays stabilizing for a small enough constant ``alpha`` and the cost
converges linearly.  ``gn`` with ``alpha = 1/2`` is Hewer's policy
iteration, which converges quadratically.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .._threads import limit_blas_by_size
from ..errors import NotStabilizingError
from ..game import ZeroSumLQGame, require_no_cross_term
from ..policy import PolicyEvaluation, evaluate, validate_policy
from ..validation import check_choice, check_int, check_real
from ._steps import UPDATES, K_direction, stationarity_K

__all__ = ["InnerRun", "run_inner", "default_alpha"]


@dataclass(frozen=True, eq=False)
class InnerRun:
    """Result of :func:`run_inner`.

    Attributes
    ----------
    K : ndarray, shape (m1, d)
        The last stabilizing iterate.
    evaluation : PolicyEvaluation
        Policy evaluation at ``(K, L)`` (reused by the outer loop).
    converged : bool
        Whether the stationarity tolerance was met.
    status : str
        ``"converged"``, ``"max_iterations"`` or ``"left_stabilizing_set"``.
    message : str
        A sentence explaining the status.
    iterations : int
        Inner iterations taken (steps accepted).
    residual : float
        Relative stationarity ``||E|| / (||(Ru+B^T P B) K|| + ||B^T P A_L||)``.
    alpha : float
        The step size used.
    cost_history : list of float
        ``C(K_tau, L)`` for ``tau = 0 .. iterations``.
    """

    K: np.ndarray
    evaluation: PolicyEvaluation
    converged: bool
    status: str
    message: str
    iterations: int
    residual: float
    alpha: float
    cost_history: list[float]


def default_alpha(game: ZeroSumLQGame, ev: PolicyEvaluation, update: str) -> float:
    """The default inner step size.

    ``gn``: ``1/2`` (policy iteration).  ``npg``: ``1 / (2 ||Ru + B^T P_0 B||)``,
    the natural-gradient step that equals the Gauss-Newton step when
    ``Ru + B^T P B`` is a multiple of the identity.  ``pg``: that divided by
    ``||Sigma_0||`` (``Sigma`` of the initial pair), the scaling that makes a
    gradient step comparable to a natural one.

    Parameters
    ----------
    game : ZeroSumLQGame
        The game.
    ev : PolicyEvaluation
        Policy evaluation at the initial pair ``(K0, L)``.
    update : {"pg", "npg", "gn"}
        The inner update.

    Returns
    -------
    float
        The step size ``alpha``.

    Raises
    ------
    InvalidOptionError
        ``update`` is not one of ``"pg"``, ``"npg"``, ``"gn"``.
    """
    check_choice("update", update, UPDATES)
    if update == "gn":
        return 0.5
    M = game.Ru + game.B.T @ ev.P @ game.B
    a = 1.0 / (2.0 * np.linalg.norm(M, 2))
    return a if update == "npg" else a / np.linalg.norm(ev.Sigma, 2)


@limit_blas_by_size
def run_inner(
    game: ZeroSumLQGame,
    L: Any,
    *,
    K0: Any,
    update: str = "gn",
    alpha: float | None = None,
    tol: float = 1e-12,
    max_iter: int = 10_000,
    evaluation: PolicyEvaluation | None = None,
) -> InnerRun:
    """Run the inner policy-optimization loop for a fixed ``L``.

    Parameters
    ----------
    game : ZeroSumLQGame
        The game.
    L : array_like, shape (m2, d)
        Player 2's fixed gain.
    K0 : array_like, shape (m1, d), keyword-only
        Stabilizing together with ``L``.
    update : {"pg", "npg", "gn"}, default "gn"
        The inner update (``equ:inner_gd``, ``equ:inner_natural_gd``,
        ``equ:inner_gauss_newton``).
    alpha : float or None, default None
        Step size, positive; ``None`` uses :func:`default_alpha`.
    tol : float, default 1e-12
        Stop when the relative stationarity of ``K`` is ``<= tol``.
    max_iter : int, default 10000
        The most inner iterations.
    evaluation : PolicyEvaluation or None, default None
        Policy evaluation at ``(K0, L)`` if the caller has it (saves the
        two Lyapunov solves; it is trusted, not recomputed).

    Returns
    -------
    InnerRun
        The last stabilizing ``K`` and its evaluation; a step that leaves
        the stabilizing set ends the run with
        ``status="left_stabilizing_set"`` rather than raising.

    Raises
    ------
    InvalidGameError
        The game has a cross weight ``N``
        (:func:`~lqverify.game.require_no_cross_term`).
    InvalidOptionError
        Unknown ``update``, or ``alpha``, ``tol`` or ``max_iter`` not
        positive.
    InvalidPolicyError
        ``K0`` or ``L`` has the wrong shape or a non-finite entry.
    NotStabilizingError
        If ``(K0, L)`` is not stabilizing (checked only when
        ``evaluation`` is not given).
    """
    require_no_cross_term(game, "run_inner()")
    check_choice("update", update, UPDATES)
    check_real("alpha", alpha, gt=0.0, allow_none=True)
    check_real("tol", tol, gt=0.0)
    check_int("max_iter", max_iter)
    K, L = validate_policy(game, K0, L)
    ev = evaluation if evaluation is not None else evaluate(game, K, L)
    a = default_alpha(game, ev, update) if alpha is None else float(alpha)
    costs = [ev.cost]
    for it in range(max_iter + 1):
        res = stationarity_K(game, ev)
        if res <= tol:
            return InnerRun(K, ev, True, "converged",
                            f"inner loop converged in {it} iterations", it, res, a, costs)
        if it == max_iter:
            break
        K_new = K - a * K_direction(game, ev, update)
        try:
            ev_new = evaluate(game, K_new, L)
        except NotStabilizingError as exc:
            return InnerRun(K, ev, False, "left_stabilizing_set",
                            f"inner step {it + 1} left the stabilizing set ({exc}); "
                            "use a smaller alpha", it, res, a, costs)
        K, ev = K_new, ev_new
        costs.append(ev.cost)
    return InnerRun(K, ev, False, "max_iterations",
                    f"inner loop did not reach tol = {tol:g} in {max_iter} iterations "
                    f"(relative stationarity {res:.3g})", max_iter, res, a, costs)
