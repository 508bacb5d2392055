"""The SDP casting of the value bounds of a nash certificate (cvxpy + Clarabel).

``max tr(P Sigma0)`` subject to the lower dissipation LMI against a fixed
``L`` and ``min tr(P Sigma0)`` subject to the upper one against a fixed
``K`` (and ``P >= 0``).  The producer uses the optima as an independent
confirmation of the Riccati-based witnesses; a non-optimal solver status
is an error, never a certificate.
"""

from __future__ import annotations

import time

import numpy as np

from ..errors import NotCertifiedError
from ..game import ZeroSumLQGame
from ..validation import Q_L, check_choice

__all__ = ["value_bound_sdp"]


def _sym(X):
    return (X + X.T) / 2


def value_bound_sdp(game: ZeroSumLQGame, gain: np.ndarray, *, side: str) -> dict:
    """Solve the lower (``side="lower"``, fixed ``L = gain``) or upper
    (``side="upper"``, fixed ``K = gain``) value-bound SDP.

    Parameters
    ----------
    game : ZeroSumLQGame
        The game.
    gain : ndarray
        The fixed gain: ``L``, shape (m2, d), for ``"lower"``; ``K``,
        shape (m1, d), for ``"upper"``.
    side : {"lower", "upper"}
        Which bound (keyword-only, required; any value other than
        ``"lower"`` is treated as ``"upper"``).

    Returns
    -------
    dict
        ``{"P", "objective", "status", "solver", "time"}``: the optimal
        ``P`` (symmetrized), ``tr(P Sigma0)`` at it, the cvxpy status
        (``"optimal"``), ``"CLARABEL <version>"`` and the solve's seconds.

    Raises
    ------
    NotCertifiedError
        The solver failed or ended with a status other than optimal.
    InvalidOptionError
        ``side`` is neither ``"lower"`` nor ``"upper"``.
    """
    import cvxpy as cp

    check_choice("side", side, ("lower", "upper"))
    d = game.d
    P = cp.Variable((d, d), symmetric=True)
    if side == "lower":
        L = gain
        A_L = game.A - game.C @ L
        B = game.B
        M = cp.bmat([
            [A_L.T @ P @ A_L - P + Q_L(game, L), A_L.T @ P @ B],
            [B.T @ P @ A_L, game.Ru + B.T @ P @ B],
        ])
        cons = [_sym(M) >> 0]
        prob = cp.Problem(cp.Maximize(cp.trace(P @ game.Sigma0)), cons)
    else:
        K = gain
        A_K = game.A - game.B @ K
        C = game.C
        M = cp.bmat([
            [A_K.T @ P @ A_K - P + game.Q + K.T @ game.Ru @ K, A_K.T @ P @ C],
            [C.T @ P @ A_K, C.T @ P @ C - game.Rv],
        ])
        cons = [_sym(M) << 0, P >> 0]
        prob = cp.Problem(cp.Minimize(cp.trace(P @ game.Sigma0)), cons)
    start = time.perf_counter()
    try:
        prob.solve(solver=cp.CLARABEL, tol_gap_abs=1e-10, tol_gap_rel=1e-10, tol_feas=1e-10,
                   max_iter=500)
    except cp.error.SolverError as exc:
        raise NotCertifiedError(f"the {side} value-bound SDP failed: {exc}") from None
    elapsed = time.perf_counter() - start
    if prob.status != cp.OPTIMAL or P.value is None:
        raise NotCertifiedError(
            f"the {side} value-bound SDP ended with status {prob.status!r}, not 'optimal'; "
            "no certificate is produced from an inaccurate solve"
        )
    import clarabel

    return {"P": _sym(np.asarray(P.value)), "objective": float(prob.value),
            "status": prob.status, "solver": f"CLARABEL {clarabel.__version__}",
            "time": elapsed}
