r"""Lemma 8 (``lemma:proj_prop``): the thresholds inside the projection's
certificate and feasibility step, each at its boundary.

* The candidate multipliers (``_fit_multipliers``) solve the least squares
  of stationarity over symmetric ``G`` with the singular values of
  ``Y = Rv L X_k`` at or below ``eps * max(m2 k, k (k + 1) / 2) * s_max``
  counted as 0 (``numpy.linalg.lstsq``'s convention: "less than or equal
  to" the cutoff is zero), minimum norm, clipped to PSD.  Checked with
  ``Y`` built to have a singular value exactly at the cutoff, just above
  it, and at half and twice it, against ``lstsq`` on the plain system.
* ``Q - zeta I`` has kernel eigenvalues "up to ``KERNEL_ULPS`` ulps of
  ``||Q||_2`` (times ``d``)": an eigenvalue exactly at that floor is in the
  kernel ``V0``, the next float above it is not.
* When ``zeta = lambda_min(Q)`` the certificate is that of the problem with
  ``L V0 = 0`` explicit (``ProjectionCertificate``, Notes): a point with
  ``L V0 != 0`` that passes ``in_omega`` by rounding is infeasible for it,
  so its KKT residual is positive, and ``_into_omega`` maps a point along
  ``V0`` alone to 0.
* The KKT residual is relative: each of its terms is at most 1 (triangle
  inequality and ``||C Lam||_F <= ||C||_F ||Lam||_F``), so it is in [0, 1]
  for every input, however large ``L``.
* Off the sphere, ``_into_omega`` reduces an infeasible factor by
  ``1 - 2^j eps`` (``j = 0, 1, ...``) until the computed margin is
  non-negative, then bisects: the sequence of points it evaluates is that
  recurrence, recomputed here.

Broken inputs, rejected: the least squares without the cutoff differs from
the candidate at a singular value on the cutoff; an eigenvalue two floors
above zero is not in the kernel; the point off the range has the twin on
the range with residual 0; the unnormalized kernel term exceeds 1; the
ladder of factor 4 (the sphere's) is not the sequence evaluated.
"""

from unittest import mock

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

import lqverify.projections as proj
from lqverify import ZeroSumLQGame
from lqverify.projections import in_omega, kkt_residual, omega_margin

from ._record import record
from .test_lemma08_proj_multipliers import _lstsq_fit, _psd_part
from .test_lemma08_proj_paths import _prob
from .test_lemma08_proj_solvers import projection_problems

RESULT, LABEL = "Lemma 8", "lemma:proj_prop"
EPS = float(np.finfo(float).eps)


def _game(Q, Rv):
    d, m2 = Q.shape[0], Rv.shape[0]
    return ZeroSumLQGame(A=0.5 * np.eye(d), B=np.ones((d, 1)), C=np.ones((d, m2)), Q=Q,
                         Ru=np.eye(1), Rv=Rv)


def _expected_candidate(Y, C, Xk, cut):
    """The documented fit: singular values of Y <= cut count as 0."""
    U, s, Vt = np.linalg.svd(Y, full_matrices=False)
    s_eff = np.where(s > cut, s, 0.0)
    Y_eff = (U * s_eff) @ Vt
    kept = s_eff[s_eff > 0]
    # the system's nonzero singular values are >= min(kept) / sqrt(2): a
    # relative cutoff far below them and far above rounding of exact zeros
    rcond = 1e-3 * kept.min() / (2.0 * kept.max()) if kept.size else None
    return (Xk @ _psd_part(_lstsq_fit(Y_eff, C, rcond)) @ Xk.T,
            Xk @ _psd_part(_lstsq_fit(Y, C, 1e-30)) @ Xk.T)


@given(st.sampled_from([2, 3]), st.sampled_from([2.0, 0.5, 1.0]),
       st.sampled_from([1.0, 0.5, 2.0, "next"]))
def test_the_multiplier_fit_counts_singular_values_at_the_cutoff_as_zero(m2, s0, where):
    d = m2
    game = _game(np.diag(np.arange(3.0, 3.0 + d)), np.eye(m2))
    cut2 = EPS * max(m2 * 2, 3) * s0  # the cutoff for k = 2, largest singular value s0
    s1 = float(np.nextafter(cut2, 1.0)) if where == "next" else where * cut2
    L = np.zeros((m2, d))
    L[0, 0], L[1, 1] = s0, s1
    # L~ - L: the stationarity right-hand side, with a (1, 1) entry of the size
    # s1 so that keeping s1 changes the fit by O(1)
    B = np.full((m2, d), 0.2)
    B[0, 0], B[1, 1] = 0.3, 0.5 * s1
    L_tilde = L + B
    prob = proj._problem(game, L_tilde, 1.0, np.eye(m2), np.eye(d))
    cands = proj._fit_multipliers(prob, L)
    Cm = prob.V1.T @ (prob.Qz - L.T @ L) @ prob.V1
    _, X1 = np.linalg.eigh((Cm + Cm.T) / 2)
    X = prob.V1 @ X1
    broken_rejected = False
    for k in range(1, m2 + 1):
        Xk = X[:, :k]
        Y, C = L @ Xk, -((L - L_tilde) @ Xk)
        s = np.linalg.svd(Y, compute_uv=False)
        cut = EPS * max(m2 * k, k * (k + 1) // 2) * s[0]
        if k == 2:  # the constructed case: s = (s0, s1) exactly
            assert s[0] == s0 and s[1] == s1 and (s1 > cut) == (where in (2.0, "next"))
        expect, uncut = _expected_candidate(Y, C, Xk, cut)
        tol = 1e-9 * max(1.0, float(np.abs(expect).max()))
        assert np.abs(cands[k] - expect).max() <= tol, (k, cands[k], expect)
        if k == 2 and where in (1.0, 0.5):  # broken: without the cutoff
            assert np.abs(cands[k] - uncut).max() > 0.1
            broken_rejected = True
    record(RESULT, LABEL, "the multiplier fit counts singular values at the cutoff as zero",
           passed=True, instance=f"m2={m2} s0={s0} s1={where} x cutoff"
           + (" (uncut fit rejected)" if broken_rejected else ""))


@given(st.integers(2, 4), st.sampled_from(["at", "next above", "half", "twice"]))
def test_the_kernel_of_q_minus_zeta_is_its_eigenvalues_up_to_the_floor(d, where):
    # Q = diag(1 + x, 2, ..., 2), zeta = 1: Q - zeta I = diag(x, 1, ..., 1)
    # exactly, ||Q||_2 = 2, floor = KERNEL_ULPS * d * spacing(2)
    floor = proj.KERNEL_ULPS * d * float(np.spacing(2.0))
    x = {"at": floor, "next above": floor + EPS, "half": 0.5 * floor, "twice": 2.0 * floor}[where]
    Q = np.diag([1.0 + x] + [2.0] * (d - 1))
    assert Q[0, 0] - 1.0 == x
    game = _game(Q, np.eye(1))
    prob = proj._problem(game, np.ones((1, d)), 1.0, np.eye(1), np.eye(d))
    q = np.linalg.eigvalsh(Q - np.eye(d))
    assert q[0] == x and prob.Q_norm2 == 2.0
    in_kernel = x <= floor  # "up to" the floor: inclusive
    assert prob.nullity == (1 if in_kernel else 0), (where, prob.nullity)
    assert prob.q1.size == d - prob.nullity
    if where == "twice":  # broken: two floors above zero is not rounding of zero
        assert prob.nullity == 0
    record(RESULT, LABEL, "the kernel of Q - zeta I is its eigenvalues up to the floor",
           passed=True, instance=f"d={d} eigenvalue {where} the floor")


@given(st.integers(2, 3), st.integers(1, 2), st.sampled_from([1e-8, 3e-8]))
def test_a_point_off_the_range_at_lambda_min_is_not_certified(d, m2, delta):
    # Q - zeta I = diag(32 eps, 1, ...): the first eigenvalue is rounding of
    # zero (below the floor 32 d eps), so V0 = e_1; L = delta e_1^T passes
    # in_omega by rounding (delta^2 < 32 eps), but L V0 != 0
    Q = np.diag([1.0 + 32 * EPS] + [2.0] * (d - 1))
    game = _game(Q, np.eye(m2))
    prob = proj._problem(game, np.ones((m2, d)), 1.0, np.eye(m2), np.eye(d))
    assert prob.nullity == 1
    off = np.zeros((m2, d))
    off[0, 0] = delta
    on = np.zeros((m2, d))
    on[0, 1] = delta  # broken (the twin): on the range, feasible and stationary
    assert in_omega(game, off, 1.0) and in_omega(game, on, 1.0)
    zero = np.zeros((d, d))
    r_off = kkt_residual(game, off, off, zero, zeta=1.0)
    r_on = kkt_residual(game, on, on, zero, zeta=1.0)
    assert r_off > 0.0 and r_on == 0.0, (r_off, r_on)
    # _into_omega: a point outside Omega along V0 alone has only t = 0
    far = 1e5 * off
    assert not in_omega(game, far, 1.0)
    out, m = proj._into_omega(prob, far)
    assert not out.any() and m == omega_margin(game, out, 1.0)
    record(RESULT, LABEL, "a point off the range at lambda_min(Q) is not certified",
           passed=True, instance=f"d={d} m2={m2} delta={delta:g} residual {r_off:.3g}")


@settings(max_examples=30)
@given(st.integers(2, 3), st.integers(1, 2), st.integers(0, 2**32 - 1),
       st.sampled_from(["inside", "lambda_min"]), st.sampled_from([1e-3, 1.0, 1e3]),
       st.sampled_from(["gd", "ng", "gn"]))
def test_the_kkt_residual_is_relative(d, m2, seed, where, size, kind):
    rng = np.random.default_rng(seed)
    H = rng.standard_normal((d, d))
    Q = H @ H.T + np.eye(d)
    if where == "lambda_min":  # a kernel: zeta = lambda_min(Q) = 1 exactly
        Q = np.diag(np.r_[1.0, 2.0 + rng.random(d - 1)])
    lam_min = float(np.linalg.eigvalsh(Q)[0])
    zeta = lam_min if where == "lambda_min" else 0.5 * lam_min
    Hr = rng.standard_normal((m2, m2))
    game = _game(Q, Hr @ Hr.T + np.eye(m2))
    Hs, Hw = rng.standard_normal((d, d)), rng.standard_normal((m2, m2))
    Sigma, W = Hs @ Hs.T + np.eye(d), Hw @ Hw.T + np.eye(m2)
    kw = dict(kind=kind, Sigma=None if kind == "gd" else Sigma, W=W if kind == "gn" else None)
    L, L_tilde = size * rng.standard_normal((m2, d)), rng.standard_normal((m2, d))
    Hl = rng.standard_normal((d, d))
    for Lam in (np.zeros((d, d)), Hl + Hl.T, Hl @ Hl.T):
        res = kkt_residual(game, L_tilde, L, Lam, zeta=zeta, **kw)
        assert 0.0 <= res <= 1.0 + 1e-12, (res, size, where)
    prob = _prob(game, zeta, L_tilde, kw)
    if prob.nullity and size > 1.0:  # broken: the kernel term unnormalized
        assert np.linalg.norm(L @ prob.V0) * np.linalg.norm(L) > 1.0
    record(RESULT, LABEL, "the KKT residual is relative", passed=True,
           instance=f"d={d} m2={m2} {where} ||L|| ~ {size:g} {kind}")


@settings(max_examples=10)
@given(projection_problems())
def test_off_the_sphere_the_ladder_is_its_recurrence(p):
    game, zeta, L_tilde, kw = p
    prob = _prob(game, zeta, L_tilde, kw)
    L = L_tilde
    real_N, real_margin = proj._to_N, proj._margin
    seen = []

    def margin(Q, Rv, X, z):
        seen.append(X.copy())
        return real_margin(Q, Rv, X, z)
    # the factor 1/||N||_2 overestimated by 10% (||N|| computed 0.9 times too
    # small), so it is infeasible and the ladder runs
    with mock.patch.object(proj, "_to_N", lambda prob, L: 0.9 * real_N(prob, L)), \
            mock.patch.object(proj, "_margin", margin):
        out, m = proj._into_omega(prob, L)

    def feasible(t):
        return omega_margin(game, t * L, zeta) >= 0.0

    def sequence(factor):
        hi = 1.0 / float(np.linalg.norm(0.9 * real_N(prob, L), 2))
        ts, delta = [1.0, hi], EPS
        assert not feasible(1.0) and not feasible(hi)
        lo = None
        while delta < 1.0:
            t = hi * (1.0 - delta)
            ts.append(t)
            if feasible(t):
                lo = t
                break
            hi, delta = t, factor * delta
        assert lo is not None
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            if mid <= lo or mid >= hi:
                break
            ts.append(mid)
            if feasible(mid):
                lo = mid
            else:
                hi = mid
        return ts, lo
    ts, lo = sequence(2.0)
    assert len(seen) == len(ts) and all(np.array_equal(X, t * L) for X, t in zip(seen, ts))
    assert np.array_equal(out, lo * L) and m == omega_margin(game, out, zeta) >= 0.0
    ts4, _ = sequence(4.0)  # broken: the sphere's ladder is not what ran here
    assert len(ts4) != len(ts) or not all(np.array_equal(X, t * L) for X, t in zip(seen, ts4))
    record(RESULT, LABEL, "off the sphere the ladder is its recurrence", passed=True,
           instance=f"d={game.d} m2={game.m2} {len(ts)} margins")
