r"""Lemma 8 (``lemma:proj_prop``): the projection certificate ranks its
candidate multipliers by their dual bound, the number of ``dual_objective``.

:func:`lqverify.projections.certify` fits candidate multipliers ``Lam``
(one per kernel dimension) and ranks them by ``g(Z)`` evaluated block by
block, all at once, without assembling each ``Z = [I; -Rv L] Lam [I; -Rv
L]^T`` (at ``zeta = lambda_min(Q)`` with the multiplier of ``L V0 = 0``
folded into ``Z21``); only the chosen one is assembled.  The fitted
candidates of a projection are usually ranked the same way by any
reasonable score (the last is far the best), so here the candidates are
*given*: positive semidefinite matrices of unrelated scales and
directions, and multiples of one of them on a 2% grid about the best
multiple (near-ties, which any score off by a term linear in ``Lam`` ranks
differently), whose true bounds -- :func:`~lqverify.projections.dual_objective`
of each assembled and folded ``Z`` -- are close and in any order.  The
certificate must report the largest of them (the first of the largest),
its ``Lam`` and ``Z``; a candidate whose bound is NaN is never chosen.

And the relative gap is the gap over ``f(0) = ||L~||^2`` (in the metric):
at ``L~ = 0`` (so ``f(0) = 0``) it is ``0`` for ``L = 0`` and ``inf`` for
any other ``L`` in ``Omega`` (a positive gap over a zero scale).

Broken inputs, rejected: a candidate list whose best is moved is still
found (the argmax is not positional); a NaN candidate put first is skipped;
an ``L != 0`` at ``L~ = 0`` has an infinite relative gap.
"""

from unittest import mock

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import lqverify.projections as proj
from lqverify.projections import certify, dual_objective, project

from ._record import record
from .test_lemma08_proj_paths import _prob
from .test_lemma08_proj_solvers import _game, projection_problems

RESULT, LABEL = "Lemma 8", "lemma:proj_prop"


def _bound(game, zeta, L_tilde, kw, prob, L, Lam):
    """``g`` of the candidate by the public definition (assembled, folded)."""
    Z = proj._fold(prob, L, proj._Z_from_Lam(prob, L, Lam))
    return dual_objective(game, L_tilde, Z, zeta=zeta, **kw), Z


def _at_lambda_min(game, L_tilde):
    """The same sizes with ``Q = diag(1..d)`` and ``zeta = 1 = lambda_min(Q)``:
    ``Q - zeta I`` has an exact zero eigenvalue (``Omega`` without interior)."""
    d = game.d
    return _game(np.diag(np.arange(1.0, d + 1.0)), game.Rv), 1.0, \
        np.hstack([np.full((game.m2, 1), 3.0), L_tilde[:, 1:]])


@pytest.mark.parametrize("where", ["interior", "lambda_min(Q)"])
@given(p=projection_problems(),
       draws=st.lists(st.tuples(st.integers(0, 10_000), st.sampled_from([1e-3, 1e-2, 0.1, 1.0])),
                      min_size=3, max_size=5),
       t=st.sampled_from([1.0, 0.5, 0.0]))
def test_the_certificate_chooses_the_candidate_with_the_largest_dual_bound(where, p, draws, t):
    game, zeta, L_tilde, kw = p
    if where == "lambda_min(Q)" and game.d >= 2:
        game, zeta, L_tilde = _at_lambda_min(game, L_tilde)
        # the fold's part of the score is the same for every candidate when
        # S = I and L = 0: here a metric Sigma != I and L != 0
        t = t or 1.0
        if kw["kind"] == "gd":
            G = np.random.default_rng(draws[0][0]).standard_normal((game.d, game.d))
            kw = dict(kind="ng", Sigma=G @ G.T + np.eye(game.d), W=None)
    prob = _prob(game, zeta, L_tilde, kw)
    assert prob.nullity == (where == "lambda_min(Q)" and game.d >= 2)
    L = t * project(game, L_tilde, zeta=zeta, **kw).L  # in Omega (star-shaped about 0)
    d = game.d
    cands = []
    for seed, scale in draws:  # PSD of rank 1..d, unrelated directions and scales
        G = np.random.default_rng(seed).standard_normal((d, 1 + seed % d))
        cands.append(scale * (G @ G.T))
    # and near-ties: multiples c Lam0 on a 2% grid about the maximizer of the
    # concave quadratic c -> g(c Lam0) (fitted exactly from c = 0, 1, 2), where a
    # score that is off by any linear term in Lam ranks them differently
    g0, g1, g2 = (_bound(game, zeta, L_tilde, kw, prob, L, c * cands[0])[0] for c in (0, 1, 2))
    gamma = (g2 - 2 * g1 + g0) / 2
    if gamma < 0 and g1 - g0 - gamma > 0:
        c_star = -(g1 - g0 - gamma) / (2 * gamma)
        cands += [c_star * (1 + 0.02 * j) * cands[0] for j in range(-5, 6)]
    bounds = [_bound(game, zeta, L_tilde, kw, prob, L, Lam) for Lam in cands]
    g = [b for b, _ in bounds]
    n = len(cands)
    for order in (list(range(n)), list(range(n))[::-1]):  # broken: the best moved elsewhere
        with mock.patch.object(proj, "_fit_multipliers",
                               lambda prob, L, o=order: [cands[k] for k in o]):
            cert = proj._certify(prob, L)
        gs = [g[k] for k in order]
        tol = 1e-12 * (max(abs(x) for x in gs) + prob.f0)
        # ties within rounding may be ranked either way: the bound is the largest
        assert abs(cert.dual_bound - max(gs)) <= tol, (cert.dual_bound, gs)
        chosen = [k for k in order if np.array_equal(cert.Lam, cands[k])]
        assert chosen and abs(g[chosen[0]] - max(gs)) <= tol, (chosen, gs)
        assert any(np.array_equal(cert.Z, bounds[k][1]) for k in chosen)
        assert cert.dual_bound == dual_objective(game, L_tilde, cert.Z, zeta=zeta, **kw)
    # broken: a candidate whose bound is NaN, put first, is never the one chosen
    nan = np.full((d, d), np.nan)
    with mock.patch.object(proj, "_fit_multipliers", lambda prob, L: [nan, *cands]):
        cert = proj._certify(prob, L)
    assert np.isfinite(cert.dual_bound) and not np.isnan(cert.Lam).any()
    assert abs(cert.dual_bound - max(g)) <= 1e-12 * (max(abs(x) for x in g) + prob.f0)
    record(RESULT, LABEL, "the certificate chooses the candidate with the largest dual bound",
           passed=True, instance=f"d={d} m2={game.m2} {where} {len(cands)} candidates t={t}")


@given(projection_problems(), st.sampled_from([0.5, 1.0]))
def test_the_relative_gap_at_a_zero_point_is_zero_or_infinite(p, s):
    game, zeta, L_tilde, kw = p
    zero = np.zeros_like(L_tilde)
    at_zero = certify(game, zero, zero, zeta=zeta, **kw)
    assert at_zero.objective == 0.0 and at_zero.gap == 0.0 and at_zero.relative_gap == 0.0
    # broken: L != 0 in Omega is not the projection of 0; its gap over f(0) = 0 is inf
    L = s * project(game, L_tilde, zeta=zeta, **kw).L
    wrong = certify(game, zero, L, zeta=zeta, **kw)
    assert wrong.margin >= 0 and wrong.gap > 0 and wrong.relative_gap == float("inf"), wrong
    record(RESULT, LABEL, "the relative gap at a zero point is zero or infinite", passed=True,
           instance=f"d={game.d} m2={game.m2} {kw['kind']} s={s}")
