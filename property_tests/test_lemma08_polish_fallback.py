r"""Lemma 8 (``lemma:proj_prop``): the polish of a projection falls back
from Newton to accelerated projected gradient, and says what it did.

The polish (``_polish``) refines a point in the coordinates ``N`` of the
spectral-norm ball: semismooth Newton (``_newton``) first and, only when
Newton does not reach rounding level, FISTA (``_fista``) from Newton's last
point; it returns ``L = L(N)``, the iterations of both together and
whether the last method converged.  Newton is replaced here by a stand-in
that fails after 7 iterations at a chosen point, so the fallback's answer
is checked against FISTA run directly from that point, and against the
projection itself; with a Newton that succeeds, FISTA is not run.

And FISTA's own count: cut at ``max_iter = j`` below what it needs it
reports ``j`` iterations, not converged; with enough it reports fewer than
its budget, converged, at the projection.

Broken inputs, rejected: a Newton that failed is not taken as the answer
(the stand-in's point is not the projection, and is not returned).
"""

from unittest import mock

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

import lqverify.projections as proj
from lqverify.projections import project

from ._record import record
from .test_lemma08_proj_paths import _prob
from .test_lemma08_proj_solvers import projection_problems

RESULT, LABEL = "Lemma 8", "lemma:proj_prop"


@given(projection_problems(), st.sampled_from([0.0, 0.5, 0.9]))
def test_the_polish_falls_back_to_fista_and_counts_both(p, w):
    game, zeta, L_tilde, kw = p
    prob = _prob(game, zeta, L_tilde, kw)
    L_star = project(game, L_tilde, zeta=zeta, **kw).L
    A, B, G = proj._quadratic(prob)
    # where Newton "stopped": a point of the ball that is not the projection
    N_bad = proj._into_ball(w * proj._to_N(prob, L_star))
    calls = []

    def failed_newton(A_, B_, G_, N0, *, max_iter):
        calls.append(max_iter)
        return N_bad.copy(), 7, False
    with mock.patch.object(proj, "_newton", failed_newton):
        L, its, ok = proj._polish(prob, L_tilde)
    assert calls == [proj.NEWTON_MAX_ITER]
    N_f, more, ok_f = proj._fista(A, B, G, N_bad, max_iter=proj.POLISH_MAX_ITER)
    assert np.array_equal(L, proj._to_L(prob, N_f)) and its == 7 + more and ok is ok_f
    assert ok_f and more >= 1
    scale = max(1.0, float(np.linalg.norm(L_star)))
    assert np.linalg.norm(L - L_star) <= 1e-6 * scale, (L, L_star)
    # broken: the failed Newton's point is not what is returned
    if w < 0.9:
        assert not np.allclose(proj._to_L(prob, N_bad), L, rtol=1e-3, atol=1e-6 * scale)
    # a Newton that converged is the answer, and FISTA is not run
    N_ok = proj._to_N(prob, L_star)
    with mock.patch.object(proj, "_newton", lambda *a, **k: (N_ok, 3, True)), \
            mock.patch.object(proj, "_fista", side_effect=AssertionError("FISTA run")):
        L2, its2, ok2 = proj._polish(prob, L_tilde)
    assert np.array_equal(L2, proj._to_L(prob, N_ok)) and its2 == 3 and ok2 is True
    record(RESULT, LABEL, "the polish falls back to FISTA and counts both", passed=True,
           instance=f"d={game.d} m2={game.m2} {kw['kind']} {more} FISTA steps")


@given(projection_problems())
def test_fista_counts_its_iterations(p):
    game, zeta, L_tilde, kw = p
    prob = _prob(game, zeta, L_tilde, kw)
    A, B, G = proj._quadratic(prob)
    N0 = np.zeros_like(G)
    N, its, ok = proj._fista(A, B, G, N0, max_iter=proj.POLISH_MAX_ITER)
    assert ok and 1 <= its < proj.POLISH_MAX_ITER
    for j in sorted({1, its // 2, its - 1} & set(range(1, its))):
        _, its_j, ok_j = proj._fista(A, B, G, N0, max_iter=j)
        assert its_j == j and ok_j is False, (j, its_j, ok_j)
    N_again, its_again, _ = proj._fista(A, B, G, N0, max_iter=its)
    assert its_again == its and np.array_equal(N_again, N)
    L_star = project(game, L_tilde, zeta=zeta, **kw).L
    scale = max(1.0, float(np.linalg.norm(L_star)))
    assert np.linalg.norm(proj._to_L(prob, N) - L_star) <= 1e-6 * scale
    record(RESULT, LABEL, "FISTA counts its iterations", passed=True,
           instance=f"d={game.d} m2={game.m2} {kw['kind']} {its} steps")
