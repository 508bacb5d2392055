"""Update directions and stationarity measures shared by every algorithm.

Player 1 descends, player 2 ascends.  With ``E = E_{K,L}``, ``F = F_{K,L}``,
``Sigma = Sigma_{K,L}``, ``P = P_{K,L}``:

===========  ======================================  ==============================================
update       player 1 direction (``K -= alpha d``)   player 2 direction (``L += eta d``)
===========  ======================================  ==============================================
``pg``       ``grad_K C = 2 E Sigma``                ``grad_L C = 2 F Sigma``
``npg``      ``grad_K C Sigma^{-1} = 2 E``           ``grad_L C Sigma^{-1} = 2 F``
``gn``       ``2 (Ru + B^T P B)^{-1} E``             nested: ``2 W_L^{-1} F``; AG/GDA: ``2 (Rv - C^T P C)^{-1} F``
===========  ======================================  ==============================================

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


def _ratio(num: float, den: float) -> float:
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
