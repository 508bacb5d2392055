"""Update directions and stationarity measures shared by every algorithm.

Player 1 descends, player 2 ascends.  With ``E = E_{K,L}``, ``F = F_{K,L}``,
``Sigma = Sigma_{K,L}``, ``P = P_{K,L}``:

========  =================================  ===========================================
update    player 1 (``K -= alpha d``)        player 2 (``L += eta d``)
========  =================================  ===========================================
``pg``    ``grad_K C = 2 E Sigma``           ``grad_L C = 2 F Sigma``
``npg``   ``grad_K C Sigma^{-1} = 2 E``      ``grad_L C Sigma^{-1} = 2 F``
``gn``    ``2 (Ru + B^T P B)^{-1} E``        nested ``2 W_L^{-1} F``; AG, GDA
                                             ``2 (Rv - C^T P C)^{-1} F``
========  =================================  ===========================================

(``equ:inner_gd``, ``equ:inner_natural_gd``, ``equ:inner_gauss_newton``,
``equ:algorithm_nested_L``, ``equ:algorithm_natural_nested_L``,
``equ:algorithm_nested_precond_L``, ``alg:AG``, ``alg:GDA``.)
"""

from __future__ import annotations

import numpy as np

from ..errors import NotStabilizingError
from ..game import ZeroSumLQGame
from ..policy import PolicyEvaluation

UPDATES = ("pg", "npg", "gn")


def stationarity_K(game: ZeroSumLQGame, ev: PolicyEvaluation) -> float:
    """``||E|| / (||(Ru + B^T P B) K|| + ||B^T P (A - C L)||)``: scale-free
    distance of ``K`` from stationarity for the given ``L``."""
    B = game.B
    t1 = np.linalg.norm((game.Ru + B.T @ ev.P @ B) @ ev.K)
    t2 = np.linalg.norm(B.T @ ev.P @ (game.A - game.C @ ev.L))
    return _ratio(np.linalg.norm(ev.E), t1 + t2)


def stationarity_L(game: ZeroSumLQGame, ev: PolicyEvaluation) -> float:
    """``||F|| / (||(-Rv + C^T P C) L|| + ||C^T P (A - B K)||)``."""
    C = game.C
    t1 = np.linalg.norm((-game.Rv + C.T @ ev.P @ C) @ ev.L)
    t2 = np.linalg.norm(C.T @ ev.P @ (game.A - game.B @ ev.K))
    return _ratio(np.linalg.norm(ev.F), t1 + t2)


def _ratio(num: float | np.floating, den: float | np.floating) -> float:
    if den == 0.0:
        return 0.0 if num == 0.0 else float("inf")
    return float(num / den)


def K_direction(game: ZeroSumLQGame, ev: PolicyEvaluation, update: str) -> np.ndarray:
    """Player 1's descent direction (``K' = K - alpha * direction``)."""
    if update == "pg":
        return ev.grad_K
    if update == "npg":
        return 2.0 * ev.E
    return 2.0 * np.linalg.solve(game.Ru + game.B.T @ ev.P @ game.B, ev.E)


#: Eigenvalues of a safeguarded Gauss-Newton preconditioner are at least
#: this fraction of its largest (:func:`safeguarded`).
SAFEGUARD_RTOL = 1e-3


def safeguarded(M: np.ndarray) -> tuple[np.ndarray, bool]:
    """``M`` if it is positive definite, else its absolute value ``V |Lambda|
    V^T`` with eigenvalues raised to :data:`SAFEGUARD_RTOL` of the largest:
    positive definite, so the step it preconditions still ascends (or
    descends), and the pair can return to where ``M > 0`` (the region of the
    Gauss-Newton update) instead of the run stopping there.  Returns the
    matrix and whether it was changed."""
    S = (M + M.T) / 2
    lam, V = np.linalg.eigh(S)
    if lam.size == 0 or lam[0] > 0:
        return M, False
    top = max(float(np.max(np.abs(lam))), np.finfo(float).tiny)
    return (V * np.maximum(np.abs(lam), SAFEGUARD_RTOL * top)) @ V.T, True


def directions(game: ZeroSumLQGame, ev: PolicyEvaluation, update: str
               ) -> tuple[np.ndarray, np.ndarray, bool]:
    """Both players' directions for AG and GDA, ``(d_K, d_L, safeguarded)``:
    as :func:`K_direction` and :func:`L_direction`, with two safeguards (the
    flag says whether one acted):

    * where ``Rv - C^T P C`` is not positive definite, player 2's own
      problem at this ``K`` is not concave (its best response is unbounded:
      ascending there drives the cost to infinity), so player 2 holds
      (``d_L = 0``) while player 1 descends back into the region where it
      is (``P`` falls as ``K`` improves);
    * a Gauss-Newton ``Ru + B^T P B`` that is not positive definite is
      replaced by :func:`safeguarded`'s, so that player 1 still descends.
    """
    W_L = game.Rv - game.C.T @ ev.P @ game.C
    hold = not np.linalg.eigvalsh((W_L + W_L.T) / 2)[0] > 0 if W_L.size else False
    if update != "gn":
        dL = np.zeros_like(ev.F) if hold else L_direction(game, ev, update)
        return K_direction(game, ev, update), dL, hold
    pre_K, fixed_K = safeguarded(game.Ru + game.B.T @ ev.P @ game.B)
    dL = np.zeros_like(ev.F) if hold else 2.0 * np.linalg.solve(W_L, ev.F)
    return 2.0 * np.linalg.solve(pre_K, ev.E), dL, fixed_K or hold


def L_direction(
    game: ZeroSumLQGame, ev: PolicyEvaluation, update: str, *, W: np.ndarray | None = None
) -> np.ndarray:
    """Player 2's ascent direction (``L' = L + eta * direction``).

    For ``gn`` the preconditioner is ``W`` when given (``W_L`` of the nested
    method, ``eq:define_wll``) and ``Rv - C^T P C`` otherwise (AG, GDA).
    """
    if update == "pg":
        return ev.grad_L
    if update == "npg":
        return 2.0 * ev.F
    pre = game.Rv - game.C.T @ ev.P @ game.C if W is None else W
    if not np.linalg.eigvalsh((pre + pre.T) / 2)[0] > 0:
        raise NotStabilizingError(
            "the Gauss-Newton preconditioner of player 2 is not positive definite "
            "(Rv - C^T P C or W_L); the pair is outside the region where the update is defined"
        )
    return 2.0 * np.linalg.solve(pre, ev.F)
