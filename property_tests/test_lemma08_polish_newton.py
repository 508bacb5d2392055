r"""Lemma 8 (``lemma:proj_prop``): the polish's semismooth Newton stops at a
fixed point of projected gradient, and counts its steps.

The projection in the coordinates ``N`` of the ball is
``min <N, A N B> - 2 <N, G>`` over ``||N||_2 <= 1``, a strongly convex
problem whose minimizer is the fixed point of projected gradient,
``N = ball(N - t (A N B - G))`` for any ``t > 0``.  ``_newton`` solves that
equation (``t = 1 / (lambda_max(A) lambda_max(B))``) and returns the last
projected point, its steps and whether the residual reached rounding
level.  Here: the point returned is the fixed point up to rounding
(the residual recomputed from its definition, with the ball computed by an
SVD here), it is inside the ball, and runs cut at ``max_iter = j`` report
``j`` steps, not converged, for every ``j`` below the steps the full run
took, and the full run's answer at ``j`` equal to them.

Broken inputs, rejected: the start ``N0 = 0`` is not a fixed point
(``G != 0``), and a run cut one step short says it has not converged.
"""

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

import lqverify.projections as proj

from ._record import record
from .test_lemma08_proj_paths import _prob
from .test_lemma08_proj_solvers import projection_problems

RESULT, LABEL = "Lemma 8", "lemma:proj_prop"


def _ball(Y):
    U, s, Vt = np.linalg.svd(Y, full_matrices=False)
    return (U * np.minimum(s, 1.0)) @ Vt


def _fixed_point_residual(A, B, G, N):
    t = 1.0 / (np.linalg.eigvalsh(A)[-1] * np.linalg.eigvalsh(B)[-1])
    return float(np.linalg.norm(N - _ball(N - t * (A @ N @ B - G))))


@given(projection_problems(), st.sampled_from(["zero", "unconstrained"]))
def test_the_polish_newton_stops_at_the_fixed_point_and_counts_its_steps(p, start):
    game, zeta, L_tilde, kw = p
    prob = _prob(game, zeta, L_tilde, kw)
    A, B, G = proj._quadratic(prob)
    N0 = np.zeros_like(G) if start == "zero" else np.linalg.solve(A, G) @ np.linalg.inv(B)
    N, its, ok = proj._newton(A, B, G, N0, max_iter=proj.NEWTON_MAX_ITER)
    scale = 1.0 + float(np.linalg.norm(G))
    assert ok is True and 0 <= its <= proj.NEWTON_MAX_ITER
    assert np.linalg.norm(N, 2) <= 1.0 + 1e-12
    assert _fixed_point_residual(A, B, G, N) <= 1e-10 * scale
    if start == "zero":  # broken: 0 is not the answer (G != 0), so at least one step
        assert _fixed_point_residual(A, B, G, N0) > 1e-6 * scale and its >= 1
    for j in range(its):
        N_j, its_j, ok_j = proj._newton(A, B, G, N0, max_iter=j)
        assert its_j == j and ok_j is False, (j, its, its_j, ok_j)
    N_all, its_all, ok_all = proj._newton(A, B, G, N0, max_iter=its)
    assert its_all == its and ok_all is True and np.array_equal(N_all, N)
    record(RESULT, LABEL, "the polish Newton stops at the fixed point and counts its steps",
           passed=True, instance=f"d={game.d} m2={game.m2} {kw['kind']} {start} {its} steps")
