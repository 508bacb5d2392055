r"""Theorems 1 and 2 are about the updates of Section 4; each direction is a
formula of ``E = E_{K,L}``, ``F = F_{K,L}``, ``Sigma = Sigma_{K,L}``,
``P = P_{K,L}`` (``equ:inner_gd``, ``equ:inner_natural_gd``,
``equ:inner_gauss_newton``, ``equ:algorithm_nested_L``,
``equ:algorithm_natural_nested_L``, ``equ:algorithm_nested_precond_L``):

===========  ==============================  ===========================================
update       player 1 (``K -= alpha d``)      player 2 (``L += eta d``)
===========  ==============================  ===========================================
``pg``       ``grad_K C = 2 E Sigma``         ``grad_L C = 2 F Sigma``
``npg``      ``grad_K C Sigma^{-1} = 2 E``    ``grad_L C Sigma^{-1} = 2 F``
``gn``       ``2 (Ru + B^T P B)^{-1} E``      ``2 W^{-1} F`` (``W`` given) or ``2 (Rv - C^T P C)^{-1} F``
===========  ==============================  ===========================================

Checked on drawn stabilizing pairs of drawn games, each direction against
its formula computed here from the evaluation (the natural ones also as
the gradient times ``Sigma^{-1}``), and the stationarity measures against
their definitions.  (``test_thm1_full_grad_conv`` checks the step of each
algorithm against these and the theorems' convergence.)  Broken inputs: a
Gauss-Newton preconditioner that is not positive definite (``-I``, or one
with the eigenvalue 0) is refused, naming it.
"""

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

from lqverify.algorithms._steps import (K_direction, L_direction, _ratio, stationarity_K,
                                        stationarity_L)
from lqverify.errors import NotStabilizingError
from lqverify.policy import evaluate
from lqverify.strategies import spd_matrices

from ._record import record
from .test_lemma03_policy_evaluation import games_and_pairs

RESULT, LABEL = "Theorem 1", "thm:full_grad_conv"


def _close(X, Y):
    return np.allclose(X, Y, rtol=1e-10, atol=1e-12 * (1.0 + np.abs(Y).max()))


@given(games_and_pairs(), st.data())
def test_each_direction_is_its_formula(data, draw):
    game, K, L = data
    A_cl = game.A - game.B @ K - game.C @ L
    assume(max(abs(np.linalg.eigvals(A_cl))) < 0.999)
    ev = evaluate(game, K, L)
    E, F, S, P = ev.E, ev.F, ev.Sigma, ev.P
    B, C = game.B, game.C
    S_inv = np.linalg.inv(S)
    assert _close(K_direction(game, ev, "pg"), 2 * E @ S)
    assert _close(L_direction(game, ev, "pg"), 2 * F @ S)
    assert _close(K_direction(game, ev, "npg"), 2 * E) and _close(ev.grad_K @ S_inv, 2 * E)
    assert _close(L_direction(game, ev, "npg"), 2 * F) and _close(ev.grad_L @ S_inv, 2 * F)
    assert _close(K_direction(game, ev, "gn"), 2 * np.linalg.solve(game.Ru + B.T @ P @ B, E))
    pre = game.Rv - C.T @ P @ C
    if np.linalg.eigvalsh(pre)[0] > 1e-9 * np.linalg.norm(pre):
        assert _close(L_direction(game, ev, "gn"), 2 * np.linalg.solve(pre, F))
    W = draw.draw(spd_matrices(game.m2, cond=10.0), label="W")
    assert _close(L_direction(game, ev, "gn", W=W), 2 * np.linalg.solve(W, F))
    # broken: preconditioners that are not positive definite
    for bad in (-np.eye(game.m2), np.diag(np.r_[0.0, np.ones(game.m2 - 1)])):
        with pytest.raises(NotStabilizingError) as info:
            L_direction(game, ev, "gn", W=bad)
        assert str(info.value) == (
            "the Gauss-Newton preconditioner of player 2 is not positive definite "
            "(Rv - C^T P C or W_L); the pair is outside the region where the update is defined")
    # the stationarity measures
    t1 = np.linalg.norm((game.Ru + B.T @ P @ B) @ K) + np.linalg.norm(B.T @ P @ (game.A - C @ L))
    t2 = np.linalg.norm((-game.Rv + C.T @ P @ C) @ L) + np.linalg.norm(C.T @ P @ (game.A - B @ K))
    assert stationarity_K(game, ev) == pytest.approx(_ratio(np.linalg.norm(E), t1), rel=1e-12)
    assert stationarity_L(game, ev) == pytest.approx(_ratio(np.linalg.norm(F), t2), rel=1e-12)
    assert _ratio(0.0, 0.0) == 0.0 and _ratio(1.0, 0.0) == float("inf") and _ratio(1.0, 4.0) == 0.25
    record(RESULT, LABEL, "each update direction is its formula", passed=True,
           instance=f"d={game.d} m1={game.m1} m2={game.m2}")
