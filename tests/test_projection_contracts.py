"""The contracts of the projection module's helpers and public checks: the
input types, shapes and error messages of ``kkt_residual``,
``dual_objective`` and the ``Sigma``/``W`` options; the documented choices
of the small linear-algebra helpers (``_gram_norm2`` from the smaller Gram
matrix, ``_eigh``'s dispatch and ``subset``); finite answers for finite
input near the ends of the float range; and the two decisions of the SDP
path (the polished point replaces the SDP point unless worse by more than
``OBJECTIVE_ULPS`` ulps per entry; the solver's multiplier is kept when its
bound is better) and ``REJECT_RTOL`` at its boundary.
"""

import dataclasses
import warnings
from fractions import Fraction
from unittest import mock

import numpy as np
import pytest
import scipy.linalg

import lqverify.projections as proj
from lqverify import _projection_sdp
from lqverify.errors import InvalidOptionError, ProjectionError
from lqverify.game import ZeroSumLQGame
from lqverify.projections import (OBJECTIVE_ULPS, REJECT_RTOL, certify, dual_objective,
                                  kkt_residual, omega_margin, project, projection_objective)

EPS = float(np.finfo(float).eps)


def _game(Q, Rv):
    Q, Rv = np.asarray(Q, dtype=float), np.asarray(Rv, dtype=float)
    d, m2 = Q.shape[0], Rv.shape[0]
    return ZeroSumLQGame(A=0.5 * np.eye(d), B=np.ones((d, 1)), C=np.ones((d, m2)), Q=Q,
                         Ru=np.eye(1), Rv=Rv)


def _small_game():
    return _game([[3.0, 1.0], [1.0, 2.0]], [[2.0, 0.5], [0.5, 1.0]])


# ---------------------------------------------------------------------------
# Sigma / W: accepted types and the messages naming the option
# ---------------------------------------------------------------------------

SIGMA = [[2.0, 0.5], [0.5, 1.0]]
W = [[1.5, -0.25], [-0.25, 1.0]]


@pytest.mark.parametrize("as_type", [Fraction, int])
def test_sigma_and_w_of_exact_numbers_are_their_float_values(as_type):
    game = _small_game()
    Lt, L = np.array([[1.0, 2.0], [-1.0, 0.5]]), np.array([[0.25, 0.5], [0.0, -0.25]])
    if as_type is int:  # integer-valued matrices (symmetric positive definite)
        S, Wm = [[2, 1], [1, 3]], [[3, -1], [-1, 2]]
    else:  # exact rationals, e.g. Fraction(1, 3), which has no float equal
        S = [[Fraction(2), Fraction(1, 3)], [Fraction(1, 3), Fraction(1)]]
        Wm = [[Fraction(3, 2), Fraction(-1, 7)], [Fraction(-1, 7), Fraction(1)]]
    Sf = np.array([[float(x) for x in row] for row in S])
    Wf = np.array([[float(x) for x in row] for row in Wm])
    got = projection_objective(game, Lt, L, kind="gn", Sigma=S, W=Wm)
    E = L - Lt
    assert got == pytest.approx(float(np.trace(Wf @ E @ Sf @ E.T)), rel=1e-14)
    assert got == projection_objective(game, Lt, L, kind="gn", Sigma=Sf, W=Wf)


def test_ragged_or_non_finite_sigma_and_w_are_named_in_the_message():
    game = _small_game()
    Lt = np.ones((2, 2))
    with pytest.raises(InvalidOptionError, match=r"Sigma has non-numeric or ragged entries"):
        projection_objective(game, Lt, Lt, kind="ng", Sigma=[[1.0, 0.0], [0.0]])
    with pytest.raises(InvalidOptionError, match=r"W has non-numeric or ragged entries"):
        projection_objective(game, Lt, Lt, kind="gn", Sigma=SIGMA, W=[[1.0], [0.0, 1.0]])
    with pytest.raises(InvalidOptionError, match=r"^Sigma has a non-finite entry$"):
        projection_objective(game, Lt, Lt, kind="ng", Sigma=[[1.0, 0.0], [0.0, np.inf]])
    with pytest.raises(InvalidOptionError, match=r"^W has a non-finite entry$"):
        projection_objective(game, Lt, Lt, kind="gn", Sigma=SIGMA, W=[[np.nan, 0.0], [0.0, 1.0]])


@pytest.mark.parametrize("kind", ["ng", "gn"])
def test_a_missing_option_names_the_kind_that_needs_it(kind):
    game = _small_game()
    Lt = np.ones((2, 2))
    with pytest.raises(InvalidOptionError, match=rf"kind='{kind}' requires Sigma"):
        projection_objective(game, Lt, Lt, kind=kind, W=W)
    if kind == "gn":
        with pytest.raises(InvalidOptionError, match=r"kind='gn' requires W"):
            projection_objective(game, Lt, Lt, kind=kind, Sigma=SIGMA)


# ---------------------------------------------------------------------------
# kkt_residual and dual_objective: shapes, input types, edge cases
# ---------------------------------------------------------------------------


def test_wrong_shapes_of_lam_and_z_are_named_in_the_message():
    game = _small_game()
    Lt = np.ones((2, 2))
    with pytest.raises(InvalidOptionError,
                       match=r"Incompatible dimensions of Lam matrix; expected \(2, 2\) but "
                             r"found \(3, 3\)"):
        kkt_residual(game, Lt, Lt, np.eye(3), zeta=0.5)
    with pytest.raises(InvalidOptionError,
                       match=r"Incompatible dimensions of Z matrix; expected \(4, 4\) but "
                             r"found \(2, 2\)"):
        dual_objective(game, Lt, np.eye(2), zeta=0.5)


def _kkt_by_docstring(game, zeta, L_tilde, L, Lam):
    """kkt_residual's docstring, for kind="gd" (M = S = I), in floats."""
    Qz = game.Q - zeta * np.eye(game.d)
    Lam = (Lam + Lam.T) / 2
    a, b, c = L, L_tilde, game.Rv @ L @ Lam
    terms = sum(np.linalg.norm(t) for t in (a, b, c))
    stat = np.linalg.norm(a - b + c) / terms if terms else 0.0
    LRL = L.T @ game.Rv @ L
    scale = np.linalg.norm(Qz) + np.linalg.norm(LRL)
    CL = np.linalg.norm((Qz - LRL) @ Lam)
    comp = CL / (scale * np.linalg.norm(Lam)) if CL else 0.0  # C Lam = 0: satisfied
    primal = max(0.0, -omega_margin(game, L, zeta)) / (
        np.linalg.norm(game.Q, 2) + np.linalg.norm(LRL, 2) + zeta)
    lam = np.linalg.eigvalsh(Lam)
    spec = max(abs(lam[0]), abs(lam[-1]))
    dual = max(0.0, -lam[0]) / spec if spec else 0.0
    return max(stat, comp, primal, dual)


def test_lam_of_exact_rationals_or_large_integers_is_its_float_value():
    game = _small_game()
    zeta = 0.5
    Lt, L = np.array([[1.0, 2.0], [-1.0, 0.5]]), np.array([[0.25, 0.5], [0.0, -0.25]])
    Lam_q = [[Fraction(1, 3), Fraction(-1, 5)], [Fraction(-1, 5), Fraction(2, 7)]]
    Lam_f = np.array([[float(x) for x in r] for r in Lam_q])
    got = kkt_residual(game, Lt, L, Lam_q, zeta=zeta)
    assert got == kkt_residual(game, Lt, L, Lam_f, zeta=zeta)
    assert got == pytest.approx(_kkt_by_docstring(game, zeta, Lt, L, Lam_f), rel=1e-12)
    # Python integers of 2^62 (exact in int64 and in floats): Lam = 2^62 (1 1^T)
    # is positive semidefinite, so its dual residual is 0
    big = [[2**62, 2**62], [2**62, 2**62]]
    got = kkt_residual(game, Lt, L, big, zeta=zeta)
    expect = _kkt_by_docstring(game, zeta, Lt, L, np.array(big, dtype=float))
    assert got == pytest.approx(expect, rel=1e-12)


def _g_by_docstring(game, zeta, L_tilde, Z):
    d = game.d
    Z = (Z + Z.T) / 2
    Z11, Z21, Z22 = Z[:d, :d], Z[d:, :d], Z[d:, d:]
    return float(-np.trace(Z21 @ Z21.T) - 2 * np.sum(Z21 * L_tilde)
                 - np.trace(Z11 @ (game.Q - zeta * np.eye(d)))
                 - np.trace(Z22 @ np.linalg.inv(game.Rv)))


def test_z_of_large_integers_is_its_float_value():
    game = _small_game()
    Lt = np.array([[1.0, 2.0], [-1.0, 0.5]])
    # Z = blkdiag(2^62 (1 1^T), 2^62 (1 1^T)), Python integers (exact in int64
    # and in floats): g is linear in them
    big = [[2**62 if (i < 2) == (j < 2) else 0 for j in range(4)] for i in range(4)]
    got = dual_objective(game, Lt, big, zeta=0.5)
    expect = _g_by_docstring(game, 0.5, Lt, np.array(big, dtype=float))
    assert got == pytest.approx(expect, rel=1e-12)
    Zq = [[Fraction(i + j, 7) for j in range(4)] for i in range(4)]
    Zf = np.array([[float(x) for x in r] for r in Zq])
    assert dual_objective(game, Lt, Zq, zeta=0.5) == pytest.approx(
        _g_by_docstring(game, 0.5, Lt, Zf), rel=1e-12)


def test_the_kkt_residual_where_omega_is_a_point():
    # Q = zeta I: Q - zeta I = 0 and Omega = {0}; at L = L~ = 0 every
    # condition holds for any Lam >= 0 (C Lam = 0 Lam = 0), and a negative
    # Lam has dual residual 1
    game = _game(2.0 * np.eye(2), [[1.0]])
    zero = np.zeros((1, 2))
    assert kkt_residual(game, zero, zero, np.eye(2), zeta=2.0) == 0.0
    assert kkt_residual(game, zero, zero, -np.eye(2), zeta=2.0) == 1.0


@pytest.mark.parametrize("zeta", [0.5, 1.0])
def test_the_kkt_residual_of_zero_gives_no_warning(zeta):
    # zeta = 1 = lambda_min(Q): Q - zeta I has a kernel (L V0 = 0 holds at 0)
    game = _game(np.diag([1.0, 2.0]), [[2.0, 0.5], [0.5, 1.0]])
    zero = np.zeros((2, 2))
    Lt = np.array([[1.0, 2.0], [-1.0, 0.5]])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        got = kkt_residual(game, Lt, zero, np.eye(2), zeta=zeta)
    if zeta == 0.5:
        assert got == pytest.approx(_kkt_by_docstring(game, zeta, Lt, zero, np.eye(2)), rel=1e-14)
    else:  # stationarity on the range only (the V0 columns have their own multiplier)
        assert got == pytest.approx(1.0, rel=1e-14)


def test_the_dual_objective_at_a_tiny_rv_is_its_formula():
    # Rv = 1e-308 (accepted; 1/Rv = 1e308 is still finite): the formula's
    # tr(Z22 Rv^-1) is finite, and 0 for Z22 = 0
    x = 1e-308
    game = _game([[2.0]], [[x]])
    Lt = np.array([[0.5]])
    for Z22 in (0.0, 0.5):
        Z = np.array([[1.0, 0.0], [0.0, Z22]])
        got = dual_objective(game, Lt, Z, zeta=1.0)
        assert got == -1.0 * (2.0 - 1.0) - Z22 * (1.0 / x), (Z22, got)


# ---------------------------------------------------------------------------
# finite input near overflow: a certificate, not an exception
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("m2", [1, 24])
def test_certify_a_huge_finite_gain_outside_omega(m2):
    # d = 24 (the eigenproblems go to scipy); L = c 1 1^T with ||L^T Rv L||
    # about 1.2e308: finite data, but some intermediate products overflow.
    # L is far outside Omega, so the certificate's gap is inf (the
    # docstring), and nothing is raised
    d = 24
    game = _game(2.0 * np.eye(d) + np.ones((d, d)) / d, np.eye(m2))
    L = np.sqrt(5e306 / m2) * np.ones((m2, d))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        cert = certify(game, np.ones((m2, d)), L, zeta=1.0)
    assert cert.gap == np.inf and cert.relative_gap == np.inf and cert.margin < 0


# ---------------------------------------------------------------------------
# the linear-algebra helpers
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("shape", [(1, 5), (5, 1), (1, 1), (2, 5), (5, 2), (3, 3), (2, 0), (0, 3)])
def test_gram_norm2_is_the_squared_spectral_norm_from_the_smaller_gram(shape):
    rng = np.random.default_rng(sum(shape))
    X = rng.standard_normal(shape)
    got = proj._gram_norm2(X)
    assert got == pytest.approx(np.linalg.norm(X, 2) ** 2 if X.size else 0.0, rel=1e-13)
    if X.size and min(shape) == 1:  # the smaller Gram matrix is 1 x 1: its entry
        small = X @ X.T if shape[0] == 1 else X.T @ X
        assert got == float(small[0, 0])


def test_gram_norm2_of_a_single_row_or_column_is_its_dot_product():
    for x in ([0.1, 0.2, 0.3, 0.7], [1.0 / 3, 2.0 / 7, 5.0 / 11]):
        row = np.array([x])
        assert proj._gram_norm2(row) == float((row @ row.T)[0, 0])
        assert proj._gram_norm2(row.T) == float((row @ row.T)[0, 0])


@pytest.mark.parametrize("w", [[-3.0, 1.0], [-1.0, 3.0], [-5.0, -2.0, 1.0], [-1.0, -0.5, 0.25],
                               [2.0], [-2.0], [-4.0, -3.0, -1.0, 3.5]])
def test_sym_norm2_is_the_spectral_norm(w):
    rng = np.random.default_rng(len(w))
    U = np.linalg.qr(rng.standard_normal((len(w), len(w))))[0]
    X = (U * np.array(w)) @ U.T
    X = (X + X.T) / 2
    assert proj._sym_norm2(X) == pytest.approx(np.linalg.norm(X, 2), rel=1e-13)
    assert proj._sym_norm2(X) == pytest.approx(max(abs(v) for v in w), rel=1e-13)


def _check_eigh(X, w, U, k):
    we, Ue = np.linalg.eigh(X)
    assert w.shape == (k,) and U.shape == (X.shape[0], k)
    assert np.all(np.diff(w) >= 0)
    assert np.allclose(w, we[:k], rtol=0, atol=1e-12 * np.abs(we).max())
    assert np.allclose(U.T @ U, np.eye(k), atol=1e-12)
    assert np.allclose(X @ U, U * w, atol=1e-11 * np.abs(we).max())


@pytest.mark.parametrize("n", [1, 3, 23, 24, 26])
def test_eigh_is_the_symmetric_eigendecomposition_and_its_dispatch(n):
    rng = np.random.default_rng(n)
    H = rng.standard_normal((n, n))
    X = H + H.T
    calls = []
    real = scipy.linalg.eigh

    def spy(*a, **k):
        calls.append(k)
        return real(*a, **k)
    with mock.patch.object(scipy.linalg, "eigh", spy):
        for subset in (None, 1, max(n - 1, 1), n):
            w, U = proj._eigh(X, subset=subset)
            _check_eigh(X, w, U, n if subset is None else subset)
    # _SCIPY_EIGH_MIN: from this order on, scipy; below it, numpy
    assert bool(calls) == (n >= proj._SCIPY_EIGH_MIN), (n, calls)
    # subset = n is not fewer than all: the same decomposition as subset=None
    full, same = proj._eigh(X), proj._eigh(X, subset=n)
    assert np.array_equal(full[0], same[0]) and np.array_equal(full[1], same[1])


def test_eigh_eigenspaces_of_repeated_eigenvalues():
    rng = np.random.default_rng(7)
    for n in (4, 24):
        Uo = np.linalg.qr(rng.standard_normal((n, n)))[0]
        lam = np.repeat([-1.0, 2.0], [2, n - 2])
        X = (Uo * lam) @ Uo.T
        X = (X + X.T) / 2
        w, U = proj._eigh(X, subset=2)
        assert np.allclose(w, [-1.0, -1.0], atol=1e-12)
        P = Uo[:, :2] @ Uo[:, :2].T  # the projector onto the -1 eigenspace
        assert np.allclose(U @ U.T, P, atol=1e-12)


# ---------------------------------------------------------------------------
# the decisions of the SDP path
# ---------------------------------------------------------------------------


def test_reject_rtol_is_the_largest_relative_gap_accepted():
    game = _small_game()
    Lt = np.array([[3.0, 1.0], [0.0, 2.0]])
    prob = proj._problem(game, Lt, 0.5, np.eye(2), np.eye(2))
    L = project(game, Lt, zeta=0.5).L
    cert = proj._certify(prob, L)
    kw = dict(status="optimal", solver="", solve_time=0.0, polished=True, its=0,
              polish_ok=True, method="newton")
    at = dataclasses.replace(cert, relative_gap=REJECT_RTOL)
    assert proj._result("gd", L, at, **kw).relative_gap == REJECT_RTOL
    above = dataclasses.replace(cert, relative_gap=float(np.nextafter(REJECT_RTOL, 1.0)))
    with pytest.raises(ProjectionError, match="fails its optimality check"):
        proj._result("gd", L, above, **kw)


def _sdp_returning(L):
    def solve(*a, **k):
        return _projection_sdp.SDPSolution(np.array(L, dtype=float), None, _projection_sdp.OPTIMAL,
                                           "mock", 0.0, (_projection_sdp.OPTIMAL,))
    return solve


def test_the_polished_point_is_kept_unless_worse_by_more_than_objective_ulps():
    # d = m2 = 1, Q = 1.25 + 1e-14, Rv = 1, zeta = 1: Omega = {|L| <= 0.5 + 1e-14},
    # L~ = 3, f(L) = (L - 3)^2.  The SDP's point (mocked) is 0.5 + 20 ulps,
    # f = 6.25 (1 - 2^-48); the polish returns the candidates below.  The
    # docstring's rule: kept when f_pol - f_sdp <= OBJECTIVE_ULPS * size * eps * max(f)
    game = _game([[1.25 + 1e-14]], [[1.0]])
    Lt = np.array([[3.0]])
    L_sdp = np.array([[3.0 - 2.4999999999999956]])
    f_sdp = projection_objective(game, Lt, L_sdp)
    assert f_sdp == 6.25 * (1.0 - 2.0**-48) and omega_margin(game, L_sdp, 1.0) >= 0.0
    seen = set()
    for L_pol in (0.5, 0.5 - 2.0**-53, 0.5 - 4 * 2.0**-53, 0.5 + 2.0**-53, 0.5 - 1e-14, 0.0,
                  float(L_sdp[0, 0]) + 2.0**-52):
        L_pol = np.array([[L_pol]])
        f_pol = projection_objective(game, Lt, L_pol)
        assert omega_margin(game, L_pol, 1.0) >= 0.0
        keep = f_pol - f_sdp <= OBJECTIVE_ULPS * L_pol.size * EPS * max(f_pol, f_sdp)
        if L_pol[0, 0] == 0.5:  # the boundary case: exactly at the allowance
            assert f_pol - f_sdp == OBJECTIVE_ULPS * EPS * f_pol and keep
        seen.add(keep)
        with mock.patch.object(_projection_sdp, "solve_projection_sdp", _sdp_returning(L_sdp)), \
                mock.patch.object(proj, "_polish", lambda prob, L, Lp=L_pol: (Lp, 3, True)):
            res = project(game, Lt, zeta=1.0, method="sdp")
        expect = L_pol if keep else L_sdp
        assert np.array_equal(res.L, expect), (L_pol, f_pol - f_sdp, res.L)
        assert res.method == ("sdp+newton" if keep else "sdp") and res.polished == keep
    assert seen == {True, False}


def test_the_solvers_multiplier_is_kept_when_its_bound_is_better():
    # with only the zero multiplier fitted, the certificate's bound at the SDP
    # path's point is the SDP's own Z (clipped to PSD), as the docs state
    # ("project keeps the better of this Z and the solver's multiplier")
    game = _small_game()
    Lt = np.array([[3.0, 1.0], [0.0, 2.0]])
    real, got = _projection_sdp.solve_projection_sdp, []

    def spy(*a, **k):
        got.append(real(*a, **k))
        return got[-1]
    only_zero = lambda prob, L: [np.zeros((prob.d, prob.d))]  # noqa: E731
    with mock.patch.object(_projection_sdp, "solve_projection_sdp", spy), \
            mock.patch.object(proj, "_fit_multipliers", only_zero):
        res = project(game, Lt, zeta=0.5, method="sdp")
    Zs = got[0].Z
    w, U = np.linalg.eigh((Zs + Zs.T) / 2)
    Zp = (U * np.maximum(w, 0.0)) @ U.T
    g_sdp = dual_objective(game, Lt, Zp, zeta=0.5)
    T = np.vstack([np.eye(2), -game.Rv @ res.L])
    g_zero = dual_objective(game, Lt, T @ np.zeros((2, 2)) @ T.T, zeta=0.5)
    assert g_sdp > g_zero
    assert res.dual_bound == pytest.approx(g_sdp, rel=1e-13, abs=1e-13)
    assert res.relative_gap <= REJECT_RTOL
