r"""Lemma 8 (``lemma:proj_prop``), the decisions of
:func:`lqverify.projections.project` and of its certificate, each at its
boundary.

``project`` decides, in this order: ``L~`` in ``Omega`` (nothing to do);
``Omega = {0}``; for ``method="auto"`` with ``polish``, the dual Newton
point accepted on its certificate (``relative_gap <= GAP_RTOL`` *and* KKT
residual ``<= NEWTON_KKT_RTOL``), else polished when ``relative_gap <=
REFINE_RTOL`` and kept when the polish converged *and* its certificate has
``relative_gap <= GAP_RTOL``, else the SDP.  Here each inequality is put
at equality and just past it (the certificate replaced by the real one with
its gap or residual set to the value), and each result's fields are checked
against what the path did: ``polish_iterations`` is the dual Newton's
iterations plus the polish's, recomputed; the message says what failed and
what was done; the SDP path receives the message (the SDP itself is
replaced by a recorder here: ``test_lemma08_proj_solvers`` solves it).

The certificate (:func:`lqverify.projections.certify`) keeps the *largest*
dual bound among the fitted multipliers (the first of the largest) and,
when given one, the solver's multiplier clipped to PSD, each evaluated by
:func:`~lqverify.projections.dual_objective`; checked against those
numbers, including at ``zeta = lambda_min(Q)`` where ``Omega`` has no
interior and the bound needs the multiplier of ``L V0 = 0``.

The dual Newton (``_dual_newton``) reports as its iterations the Newton
systems it solved (counted here), in its first run and after its barrier
phase; the barrier phase alone ends strictly inside the ball at a point
whose objective is within the barrier's duality gap ``p mu`` of the
optimum; from an exact start (``A``, ``B`` multiples of ``I``) it takes the
confirming step and at most one more.

Broken inputs, rejected: a certificate one ulp past each threshold takes
the next path; an options value of the wrong type names the option; a
worse extra multiplier is not kept, and a non-finite one is ignored.
"""

import dataclasses
from unittest import mock

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import lqverify.projections as proj
from lqverify import InvalidOptionError, ZeroSumLQGame
from lqverify.projections import dual_objective, project, projection_objective

from ._record import record
from .test_lemma08_proj_prop import _metric
from .test_lemma08_proj_solvers import _pi, projection_problems, quadratics

RESULT, LABEL = "Lemma 8", "lemma:proj_prop"


class _SDP:
    """Stands in for ``_project_sdp``: records its arguments."""

    def __init__(self):
        self.calls = []

    def __call__(self, prob, kind, polish, message):
        self.calls.append((kind, polish, message))
        return "sdp"


def _prob(game, zeta, L_tilde, kw):
    return proj._problem(game, L_tilde, zeta, *_metric(kw["kind"], kw["Sigma"], kw["W"], game))


def _newton_point(prob, factor=1.0):
    """The dual Newton point as ``project`` computes it (``N`` times ``factor``)."""
    N, its, _ = proj._dual_newton(*proj._quadratic(prob), max_iter=proj.NEWTON_MAX_ITER)
    L, _ = proj._into_omega(prob, proj._to_L(prob, proj._into_ball(factor * N)), on_sphere=True)
    return L, its


def _certified(value_of):
    """``_certify`` with the fields of ``value_of(call number)`` replaced."""
    real, calls = proj._certify, []

    def certify(prob, L, extra_Z=None, margin=None):
        cert = real(prob, L, extra_Z, margin)
        calls.append(L)
        return dataclasses.replace(cert, **value_of(len(calls)))
    return certify, calls


@settings(max_examples=8)
@given(projection_problems())
def test_each_decision_of_project_at_its_threshold(p):
    game, zeta, L_tilde, kw = p
    prob = _prob(game, zeta, L_tilde, kw)
    L_dn, its = _newton_point(prob)
    gap, kkt, refine = proj.GAP_RTOL, proj.NEWTON_KKT_RTOL, proj.REFINE_RTOL
    after = {x: float(np.nextafter(x, 1.0)) for x in (gap, kkt, refine)}

    def run(*values):
        certify, calls = _certified(lambda i: values[min(i, len(values)) - 1])
        sdp = _SDP()
        with mock.patch.object(proj, "_certify", certify), \
                mock.patch.object(proj, "_project_sdp", sdp):
            return project(game, L_tilde, zeta=zeta, **kw), calls, sdp.calls

    # at both thresholds: the dual Newton point, accepted as it is
    res, calls, sdp = run(dict(relative_gap=gap, kkt_residual=kkt))
    assert res.method == "newton" and res.message == "" and np.array_equal(res.L, L_dn)
    assert res.polish_iterations == its and len(calls) == 1 and not sdp
    assert res.polished is True and res.converged is True and res.solve_time == 0.0
    # one ulp past either (the other at its threshold): not accepted, polished
    L_raw, more, ok = proj._polish(prob, L_dn)
    L_pol, _ = proj._into_omega(prob, L_raw)
    for first in (dict(relative_gap=after[gap], kkt_residual=kkt),
                  dict(relative_gap=gap, kkt_residual=after[kkt])):
        res, calls, sdp = run(first, dict(relative_gap=gap))
        assert len(calls) == 2 and not sdp, (first, res)
        assert np.array_equal(calls[0], L_dn) and np.array_equal(res.L, L_pol)
        assert res.method == "newton" and res.polished is True and res.solver == ""
        assert res.status == "optimal" and res.kind == kw["kind"] and res.solve_time == 0.0
        assert res.polish_iterations == its + more and res.converged is ok
        assert res.message == (
            f"the dual Newton point failed its certificate (relative gap "
            f"{first['relative_gap']:.3g}, KKT residual {first['kkt_residual']:.3g} after "
            f"{its} iterations); polished")
    # the polish's certificate one ulp past GAP_RTOL: the SDP, told why
    res, calls, sdp = run(dict(relative_gap=refine), dict(relative_gap=after[gap]))
    assert res == "sdp" and len(calls) == 2, calls
    assert sdp == [(kw["kind"], True, (
        f"the dual Newton point failed its certificate (relative gap {refine:.3g}, KKT "
        f"residual {proj._certify(prob, L_dn).kkt_residual:.3g} after {its} iterations); "
        f"its polish did not certify either (relative gap {after[gap]:.3g}); "
        f"the SDP was solved"))]
    # relative gap one ulp past REFINE_RTOL: no polish, the SDP
    res, calls, sdp = run(dict(relative_gap=after[refine]))
    assert res == "sdp" and len(calls) == 1 and len(sdp) == 1
    assert sdp[0][2].endswith(f"after {its} iterations); the SDP was solved"), sdp
    # the polish not converged: the SDP, whatever its certificate says
    with mock.patch.object(proj, "_polish", lambda prob, L: (L, 3, False)):
        res, calls, sdp = run(dict(relative_gap=refine), dict(relative_gap=0.0))
    assert res == "sdp" and len(calls) == 2 and "its polish did not certify" in sdp[0][2]
    record(RESULT, LABEL, "project: each decision at its threshold", passed=True,
           ratio=its, instance=f"d={game.d} m2={game.m2} kind={kw['kind']}")


@settings(max_examples=8)
@given(projection_problems())
def test_project_without_the_dual_newton_hands_the_sdp_what_it_asked(p):
    game, zeta, L_tilde, kw = p

    def fails(*args, **kwargs):
        raise AssertionError("the dual Newton ran")

    for options in (dict(method="sdp"), dict(polish=False), dict(method="sdp", polish=False)):
        sdp = _SDP()
        with mock.patch.object(proj, "_project_sdp", sdp), \
                mock.patch.object(proj, "_dual_newton", fails):
            assert project(game, L_tilde, zeta=zeta, **kw, **options) == "sdp"
        assert sdp.calls == [(kw["kind"], options.get("polish", True), "")], options
    # a point that is not finite: the SDP, told so
    sdp = _SDP()
    with mock.patch.object(proj, "_project_sdp", sdp), \
            mock.patch.object(proj, "_dual_newton", lambda A, B, G, max_iter: (
                np.full((A.shape[0], B.shape[0]), np.nan), 1, False)):
        assert project(game, L_tilde, zeta=zeta, **kw) == "sdp"
    assert sdp.calls == [(kw["kind"], True, "the dual Newton point is not finite; "
                                             "the SDP was solved")]
    # inactive: L~ itself, with its kind
    inside = project(game, 0.5 * project(game, L_tilde, zeta=zeta, **kw).L, zeta=zeta, **kw)
    assert inside.active is False and inside.kind == kw["kind"]
    # broken: options of the wrong type, named
    for bad, name in ((dict(polish="yes"), "polish"), (dict(method="newton"), "method")):
        with pytest.raises(InvalidOptionError, match=name):
            project(game, L_tilde, zeta=zeta, **kw, **bad)
    record(RESULT, LABEL, "project: the SDP paths get what was asked", passed=True,
           instance=f"d={game.d} m2={game.m2} kind={kw['kind']}")


def _candidates_best(prob, L):
    """The dual bounds of the fitted multipliers, by dual_objective."""
    return [proj._g(prob, proj._fold(prob, L, proj._Z_from_Lam(prob, L, Lam)))
            for Lam in proj._fit_multipliers(prob, L)]


def _game(Q, Rv):
    d, m2 = Q.shape[0], Rv.shape[0]
    return ZeroSumLQGame(A=0.5 * np.eye(d), B=np.ones((d, 1)), C=np.ones((d, m2)), Q=Q,
                         Ru=np.eye(1), Rv=Rv)


@settings(max_examples=10)
@given(projection_problems(), st.sampled_from(["interior", "lambda_min(Q)"]),
       st.floats(0.0, 1.0))
def test_the_certificate_keeps_the_largest_dual_bound(p, where, mix):
    game, zeta, L_tilde, kw = p
    null = where == "lambda_min(Q)" and game.d >= 2  # (d = 1: Omega = {0})
    if null:  # Omega without interior: L V0 = 0 for its members
        d = game.d
        game = _game(np.diag(np.arange(1.0, d + 1.0)), game.Rv)
        zeta = 1.0
        L_tilde = np.hstack([np.full((game.m2, 1), 3.0), L_tilde[:, 1:]])
    res = project(game, L_tilde, zeta=zeta, **kw)
    prob = _prob(game, zeta, L_tilde, kw)
    assert prob.nullity == null
    L = res.L
    cert = proj._certify(prob, L)
    g = _candidates_best(prob, L)
    # the largest (candidates tied up to rounding may be ranked either way)
    tol = 1e-12 * (abs(max(g)) + prob.f0)
    assert abs(cert.dual_bound - max(g)) <= tol, (cert.dual_bound, g)
    assert any(abs(gk - cert.dual_bound) <= tol and np.array_equal(cert.Lam, Lam)
               for gk, Lam in zip(g, proj._fit_multipliers(prob, L)))
    assert cert.dual_bound == dual_objective(game, L_tilde, cert.Z, zeta=zeta, **kw)
    f = projection_objective(game, L_tilde, L, **kw)
    assert cert.gap == max(f - cert.dual_bound, 0.0) and cert.relative_gap <= 1e-10, cert
    # an extra multiplier (the SDP's): kept exactly when its bound is larger
    Z_best = cert.Z
    T = np.vstack([np.eye(game.d), -game.Rv @ L])

    def check(got, base, extra):
        Zx = proj._fold(prob, L, proj._psd_part(extra))
        gx = dual_objective(game, L_tilde, Zx, zeta=zeta, **kw)
        if gx > base.dual_bound:
            assert got.dual_bound == gx and np.array_equal(got.Z, Zx)
            assert np.array_equal(got.Lam, proj.symmetrize(Zx[:game.d, :game.d]))
        else:  # broken: a worse multiplier is not kept
            assert got.dual_bound == base.dual_bound and np.array_equal(got.Z, base.Z)
            assert np.array_equal(got.Lam, base.Lam)
        return gx > base.dual_bound

    for extra in (T @ (mix * cert.Lam) @ T.T, Z_best, Z_best + 1e-3 * np.eye(Z_best.shape[0])):
        check(proj._certify(prob, L, extra), cert, extra)
    # only the zero multiplier fitted: the good extra one is kept where it is PSD
    with mock.patch.object(proj, "_fit_multipliers", lambda prob, L: [np.zeros((prob.d,) * 2)]):
        alone = proj._certify(prob, L)
        kept = proj._certify(prob, L, Z_best)
    kept_it = check(kept, alone, Z_best)
    if not null:  # (at lambda_min(Q) the fold of the zero multiplier may already be better)
        assert kept_it and kept.relative_gap <= 1e-9 < alone.relative_gap, (kept, alone)
    # a non-finite extra multiplier: ignored
    nan = proj._certify(prob, L, np.full_like(Z_best, np.nan))
    assert nan.dual_bound == cert.dual_bound and np.array_equal(nan.Z, Z_best)
    record(RESULT, LABEL, "the certificate keeps the largest dual bound", passed=True,
           ratio=cert.relative_gap, instance=f"d={game.d} m2={game.m2} {where}")


def _count_solves(fn):
    real, n = np.linalg.solve, [0]

    def solve(*a, **k):
        n[0] += 1
        return real(*a, **k)
    with mock.patch.object(np.linalg, "solve", solve):
        out = fn()
    return out, n[0]


@settings(max_examples=30)
@given(quadratics())
def test_the_dual_newton_counts_its_newton_steps(q):
    A, B, G, s, cond = q
    m, r = G.shape
    if min(m, r) == 1:  # the secular equation, no Newton systems
        A, B = np.kron(np.eye(2), A) if m == 1 else A, np.kron(np.eye(2), B) if r == 1 else B
        G = np.kron(np.ones((2, 2)), G) / 2.0 if m == 1 and r == 1 else (
            np.vstack([G, G]) / 2.0 if m == 1 else np.hstack([G, G]) / 2.0)
        m, r = G.shape
    (N, its, ok), n = _count_solves(lambda: proj._dual_newton(A, B, G, max_iter=50))
    assert ok and its == n, (its, n)
    with mock.patch.object(proj, "NATURAL_FIRST_ITER", 0):
        (Nb, its_b, ok_b), n_b = _count_solves(lambda: proj._dual_newton(A, B, G, max_iter=50))
        # the barrier phase alone (no Newton on the natural map after it)
        (Nc, its_c, ok_c), n_c = _count_solves(lambda: proj._dual_newton(A, B, G, max_iter=0))
    assert ok_b and its_b == n_b and np.linalg.norm(Nb - N) <= 1e-8 * (1 + np.linalg.norm(N))
    assert ok_c is False and its_c == n_c <= BARRIER_ITS, (its_c, n_c)
    assert its_b - its_c <= 4, (its_b, its_c)  # the barrier ends close: Newton is quadratic
    # the barrier's point: strictly inside the ball, within its duality gap p mu_end
    p = min(m, r)
    At, Bt, Gt = (A, B, G) if m <= r else (B, A, G.T)
    Nct = Nc if m <= r else Nc.T
    Ns = N if m <= r else N.T
    assert np.linalg.norm(Nct, 2) < 1.0
    b, UB = np.linalg.eigh(Bt)
    N0 = np.linalg.solve(At, Gt @ UB) / b[None, :]
    Gam0 = proj._dual_start(At, b, Gt @ UB, N0)
    g0 = proj._sym_norm2(Gam0)
    mu_end = proj.BARRIER_END * proj.BARRIER_MU0 * 1.01 * g0

    def f(X):
        return float(np.sum(X * (At @ X @ Bt)) - 2.0 * np.sum(X * Gt))
    excess = f(Nct) - f(Ns)
    if s > 1.0:  # active: the barrier's point is off the optimum by its gap
        # (<= p mu at the centre, mu <= mu_end at the end -- or 10 mu_end when the
        # last line search stalls at rounding, seen in 300 draws: 10.0 p mu_end)
        assert 0.0 < excess <= 20.0 * p * mu_end, (excess, p * mu_end)
        assert excess >= 0.01 * p * mu_end, (excess, p * mu_end)  # and not far past mu_end
    record(RESULT, LABEL, "the dual Newton counts its steps; the barrier ends inside",
           passed=True, ratio=its_c, instance=f"m={m} r={r} s={s} cond={cond:g}")


#: Most barrier steps seen (original code, 300 draws of the thorough profile) times ~1.5.
BARRIER_ITS = 60


@given(st.integers(2, 3), st.integers(2, 4), st.floats(0.1, 10.0), st.floats(0.1, 10.0),
       st.floats(1.5, 4.0))
def test_the_dual_newton_from_an_exact_start_takes_at_most_two_steps(m, r, a, b, s):
    A, B = a * np.eye(m), b * np.eye(r)
    D = np.arange(1.0, m * r + 1.0).reshape(m, r) % 3 + np.eye(m, r)
    G = A @ (s * D / np.linalg.norm(D, 2)) @ B
    (N, its, ok), n = _count_solves(lambda: proj._dual_newton(A, B, G, max_iter=50))
    # _dual_start is the exact multiplier up to its 1e-3 stopping test on the
    # secular roots (quadratic: usually at rounding already): the confirming
    # step, and at most one more (m = r = 3, a = 2.5, b = 3, s = 3.875: 2)
    assert ok and its == n and 1 <= its <= 2, (its, n)
    t = 1.0 / (a * b)
    assert np.linalg.norm(N - _pi(N - t * (A @ N @ B - G))) <= 1e-12 * (1 + np.linalg.norm(N))
    # broken: started elsewhere (no exact start), it needs more steps
    with mock.patch.object(proj, "_dual_start", lambda A, b, Gt, N0: np.zeros((A.shape[0],) * 2)):
        (_, its2, ok2), _ = _count_solves(lambda: proj._dual_newton(A, B, G, max_iter=50))
    assert its2 > its
    # the polish from the exact point: nothing to do
    Pn, its_n, ok_n = proj._newton(A, B, G, N, max_iter=50)
    N1 = proj._ball(N)
    assert ok_n and its_n == 0 and np.array_equal(Pn, proj._ball(N1 - t * (A @ N1 @ B - G)))
    record(RESULT, LABEL, "the dual Newton from an exact start takes <= 2 steps", passed=True,
           instance=f"m={m} r={r}")
