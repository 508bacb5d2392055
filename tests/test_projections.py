"""The projections onto Omega (equ:def_Omega; equ:def_proj_GD, _NG, _GN).

Every property has a deliberately wrong input it must reject (STYLE rule 10):
the closed form is checked against the SVD formula, optimality against an
independently recomputed KKT residual and duality gap, which a wrong answer
(the Frobenius projection used for a weighted metric, the projection onto
the wrong zeta) fails by orders of magnitude.
"""

import numpy as np
import pytest
import scipy.linalg

from lqverify import _projection_sdp, paper_case, projections, solve_gare, solve_inner
from lqverify.errors import (
    AssumptionError,
    InvalidOptionError,
    InvalidPolicyError,
    ProjectionError,
)
from lqverify.game import ZeroSumLQGame
from lqverify.generators import random_game, random_spd
from lqverify.projections import (
    GAP_RTOL,
    KINDS,
    NEWTON_KKT_RTOL,
    ProjectionResult,
    certify,
    default_zeta,
    dual_objective,
    in_omega,
    kkt_residual,
    omega_margin,
    project,
    projection_objective,
)

# Tolerances.  A polished projection has a relative duality gap and a KKT
# residual of 1e-16 to 1e-13 on these well-conditioned data (measured); the
# SDP solution alone has a KKT residual of about 1e-6 and an error in L of
# 1e-6 to 1e-5.  OPT_TOL = 1e-8 is thus far above rounding (robust across
# platforms and BLAS) yet far below what an unpolished or wrong answer gives.
OPT_TOL = 1e-8
# A wrong answer must miss by at least this much; the wrong answers below
# give KKT residuals of 0.1 to 0.3 and relative gaps of 0.07 to infinity.
WRONG = 1e-3


def make_game(d, m2, *, Q=None, Rv=None):
    """A game whose projection data are Q and Rv; A, B, C do not enter."""
    return ZeroSumLQGame(
        A=0.5 * np.eye(d),
        B=np.ones((d, 1)),
        C=np.ones((d, m2)),
        Q=np.eye(d) if Q is None else Q,
        Ru=np.eye(1),
        Rv=np.eye(m2) if Rv is None else Rv,
    )


def random_problem(rng, d, m2, cond=10.0):
    """A game with general Q, Rv, a zeta inside (0, lambda_min(Q)), SPD
    weights, and a point far enough out to be outside Omega."""
    game = make_game(d, m2, Q=random_spd(rng, d, cond=cond), Rv=random_spd(rng, m2, cond=cond))
    zeta = rng.uniform(0.1, 0.9) * np.linalg.eigvalsh(game.Q)[0]
    Sigma = random_spd(rng, d, cond=cond, scale=rng.uniform(0.5, 5.0))
    W = random_spd(rng, m2, cond=cond, scale=rng.uniform(0.5, 5.0))
    L_tilde = rng.uniform(1.0, 4.0) * rng.standard_normal((m2, d))
    if in_omega(game, L_tilde, zeta):  # pragma: no cover - depends on the draw
        L_tilde = 10.0 * L_tilde
    return game, zeta, Sigma, W, L_tilde


def weights(kind, Sigma, W, d, m2):
    """(M, S) of the metric of kind, computed here independently of the module."""
    return {
        "gd": (np.eye(m2), np.eye(d)),
        "ng": (np.eye(m2), Sigma),
        "gn": (W, Sigma),
    }[kind]


def inner(M, S, X, Y):
    """<X, Y> = tr(M X S Y^T)."""
    return float(np.trace(M @ X @ S @ Y.T))


def random_feasible(rng, game, zeta):
    """A random point of Omega: a random direction scaled to a random
    fraction of its largest feasible multiple (generalized eigenvalue of
    (L^T Rv L, Q - zeta I))."""
    L = rng.standard_normal((game.m2, game.d))
    lam_max = scipy.linalg.eigh(L.T @ game.Rv @ L, game.Q - zeta * np.eye(game.d), eigvals_only=True)[-1]
    return rng.uniform(0.0, 0.999) / np.sqrt(lam_max) * L


def svd_projection(L_tilde, zeta):
    """Closed form for Q = I, Rv = I: clip the singular values at sqrt(1 - zeta)."""
    U, s, Vt = np.linalg.svd(L_tilde, full_matrices=False)
    return (U * np.minimum(s, np.sqrt(1.0 - zeta))) @ Vt


# ---------------------------------------------------------------------------
# 1. Closed form
# ---------------------------------------------------------------------------

CLOSED_FORM_SHAPES = [(1, 2), (1, 5), (2, 3), (2, 4), (2, 6), (3, 3), (3, 5), (3, 6), (1, 3), (2, 2)]


@pytest.mark.parametrize("case", range(len(CLOSED_FORM_SHAPES)))
def test_frobenius_projection_matches_svd_closed_form(case):
    m2, d = CLOSED_FORM_SHAPES[case]
    rng = np.random.default_rng(100 + case)
    game = make_game(d, m2)
    zeta = rng.uniform(0.05, 0.95)
    # Omega = {||L||_2 <= sqrt(1 - zeta)}; make the largest singular value exceed it.
    L_tilde = rng.standard_normal((m2, d))
    L_tilde *= rng.uniform(1.2, 3.0) * np.sqrt(1.0 - zeta) / np.linalg.norm(L_tilde, 2)
    assert not in_omega(game, L_tilde, zeta)
    # Both paths: the dual Newton (the default; no solver runs) and the SDP
    # with its polish.  1e-7 is below the SDP's own accuracy (1e-6 to
    # 1e-5), so the SDP path passes only with a working polish; the
    # polished error and the Newton path's are about 1e-16.
    for method in ("auto", "sdp"):
        res = project(game, L_tilde, zeta=zeta, kind="gd", method=method)
        assert np.max(np.abs(res.L - svd_projection(L_tilde, zeta))) <= 1e-7
        assert res.active and res.polished and res.converged and res.status == "optimal"
        assert omega_margin(game, res.L, zeta) >= 0.0
        if method == "auto":
            assert res.method == "newton" and res.solver == "" and res.solve_time == 0.0
        else:
            assert res.method == "sdp+newton"
            assert res.solver.startswith("CLARABEL") and res.solve_time > 0


def test_omega_is_a_point_when_zeta_is_lambda_min_of_scaled_identity():
    # Q = 2 I, zeta = 2: Omega = {0}, so the projection of anything is 0.
    game = make_game(3, 2, Q=2.0 * np.eye(3))
    res = project(game, np.ones((2, 3)), zeta=2.0)
    assert np.array_equal(res.L, np.zeros((2, 3)))
    # The dual (with the multiplier of L V0 = 0) is exact: gap at rounding level.
    assert res.relative_gap <= OPT_TOL and res.converged


# ---------------------------------------------------------------------------
# 2. Weighted projections: feasibility, first-order optimality, sanity
# ---------------------------------------------------------------------------

WEIGHTED_CASES = [(seed, kind) for seed in range(6) for kind in ("ng", "gn")]


@pytest.mark.parametrize("seed, kind", WEIGHTED_CASES)
def test_weighted_projection_is_optimal(seed, kind):
    rng = np.random.default_rng(seed)
    d, m2 = 2 + seed % 5, 1 + seed % 3
    game, zeta, Sigma, W, L_tilde = random_problem(rng, d, m2)
    res = project(game, L_tilde, zeta=zeta, kind=kind, Sigma=Sigma, W=W)
    assert res.kind == kind and res.active and res.converged
    assert omega_margin(game, res.L, zeta) >= 0.0
    # The residual is recomputed by the public function from (L, Lam) alone.
    assert res.residual == res.kkt_residual
    again = kkt_residual(game, L_tilde, res.L, res.Lam, zeta=zeta, kind=kind, Sigma=Sigma, W=W)
    assert again <= OPT_TOL and res.kkt_residual <= OPT_TOL
    assert res.relative_gap <= OPT_TOL
    # Sanity: no feasible point does better, including the Frobenius projection.
    M, S = weights(kind, Sigma, W, d, m2)
    f_opt = inner(M, S, res.L - L_tilde, res.L - L_tilde)
    assert f_opt == pytest.approx(res.objective, rel=1e-12)
    competitors = [random_feasible(rng, game, zeta) for _ in range(5)]
    competitors.append(project(game, L_tilde, zeta=zeta, kind="gd").L)
    competitors.append(np.zeros((m2, d)))
    for L in competitors:
        assert in_omega(game, L, zeta)
        assert f_opt <= inner(M, S, L - L_tilde, L - L_tilde) * (1 + 1e-12)


# ---------------------------------------------------------------------------
# 3. A point already in Omega is returned unchanged
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("kind", KINDS)
def test_point_in_omega_is_returned_unchanged(kind, monkeypatch):
    rng = np.random.default_rng(7)
    game, zeta, Sigma, W, _ = random_problem(rng, 4, 2)
    L_in = random_feasible(rng, game, zeta)

    def no_sdp(*args, **kwargs):
        raise AssertionError("no SDP may be solved for a point in Omega")

    monkeypatch.setattr(_projection_sdp, "solve_projection_sdp", no_sdp)
    res = project(game, L_in, zeta=zeta, kind=kind, Sigma=Sigma, W=W)
    assert isinstance(res, ProjectionResult)
    assert np.array_equal(res.L, L_in)
    assert not res.active and res.status == "inactive" and not res.polished
    assert res.gap == 0.0 and res.relative_gap == 0.0 and res.objective == 0.0
    assert res.Z is None and res.Lam is None and res.converged
    assert res.method == "" and res.solver == "" and res.polish_iterations == 0
    # The Nash gain of the paper's Case 1 lies inside Omega for the default zeta.
    case1 = paper_case(1)
    sol = solve_gare(case1)
    zeta1 = default_zeta(case1, solution=sol)
    assert np.array_equal(project(case1, sol.L, zeta=zeta1).L, sol.L)


# ---------------------------------------------------------------------------
# 4. Duality gap, recomputed
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("kind", KINDS)
def test_reported_gap_is_small_and_reproducible(kind, seed):
    rng = np.random.default_rng(50 + seed)
    d, m2 = 3 + seed, 1 + seed % 3
    game, zeta, Sigma, W, L_tilde = random_problem(rng, d, m2)
    res = project(game, L_tilde, zeta=zeta, kind=kind, Sigma=Sigma, W=W)
    assert res.relative_gap <= OPT_TOL and res.relative_gap <= GAP_RTOL
    # The dual matrix is positive semidefinite (to rounding) and its dual
    # value, recomputed by the public function, is the reported bound.
    Z = res.Z
    assert np.linalg.eigvalsh(Z)[0] >= -1e-12 * np.linalg.norm(Z, 2)
    g = dual_objective(game, L_tilde, Z, zeta=zeta, kind=kind, Sigma=Sigma, W=W)
    f = projection_objective(game, L_tilde, res.L, kind=kind, Sigma=Sigma, W=W)
    assert g == pytest.approx(res.dual_bound, rel=1e-12, abs=1e-14 * f)
    assert f == pytest.approx(res.objective, rel=1e-14)
    # Weak duality with rounding: g <= f.  The relative gap is gap / f(0).
    assert g <= f * (1 + 1e-12)
    f0 = projection_objective(game, L_tilde, np.zeros_like(L_tilde), kind=kind, Sigma=Sigma, W=W)
    assert res.relative_gap == pytest.approx(max(f - g, 0.0) / f0, abs=1e-15)


def test_unpolished_sdp_solution_is_certified_but_less_accurate():
    rng = np.random.default_rng(11)
    game, zeta, Sigma, W, L_tilde = random_problem(rng, 5, 2)
    raw = project(game, L_tilde, zeta=zeta, kind="gn", Sigma=Sigma, W=W, polish=False)
    pol = project(game, L_tilde, zeta=zeta, kind="gn", Sigma=Sigma, W=W)
    assert not raw.polished and pol.polished
    assert raw.method == "sdp" and pol.method == "newton"  # polish=False asks for the SDP's point
    assert omega_margin(game, raw.L, zeta) >= 0.0
    # The polish can only improve the objective (up to its rounding).
    assert pol.objective <= raw.objective * (1 + 1e-12)
    assert pol.kkt_residual <= raw.kkt_residual


# ---------------------------------------------------------------------------
# 5. Wrong answers are rejected by the same check
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("m2, d", [(1, 3), (2, 4), (3, 5)])
def test_frobenius_answer_fails_the_weighted_check(m2, d):
    rng = np.random.default_rng(20 + d)
    game = make_game(d, m2)
    zeta = 0.4
    Sigma = random_spd(rng, d, cond=10)
    L_tilde = 2.0 * rng.standard_normal((m2, d))
    # The exact Frobenius projection, pulled 1e-12 inside so it is feasible.
    L_gd = svd_projection(L_tilde, zeta) * (1 - 1e-12)
    assert in_omega(game, L_gd, zeta)
    right = certify(game, L_tilde, project(game, L_tilde, zeta=zeta, kind="ng", Sigma=Sigma).L,
                    zeta=zeta, kind="ng", Sigma=Sigma)
    wrong = certify(game, L_tilde, L_gd, zeta=zeta, kind="ng", Sigma=Sigma)
    assert right.kkt_residual <= OPT_TOL and right.relative_gap <= OPT_TOL
    assert wrong.kkt_residual >= WRONG and wrong.relative_gap >= WRONG
    # ... while it passes its own (Frobenius) check.
    own = certify(game, L_tilde, L_gd, zeta=zeta, kind="gd")
    assert own.kkt_residual <= OPT_TOL and own.relative_gap <= OPT_TOL


@pytest.mark.parametrize("wrong_zeta", [0.2, 0.6])
def test_projection_onto_the_wrong_zeta_fails_the_check(wrong_zeta):
    rng = np.random.default_rng(31)
    game, _, Sigma, W, L_tilde = random_problem(rng, 4, 2)
    lam_q = np.linalg.eigvalsh(game.Q)[0]
    zeta = 0.4 * lam_q
    L_wrong = project(game, L_tilde, zeta=wrong_zeta * lam_q, kind="gn", Sigma=Sigma, W=W).L
    cert = certify(game, L_tilde, L_wrong, zeta=zeta, kind="gn", Sigma=Sigma, W=W)
    # A smaller zeta gives a point outside Omega (no certificate: gap inf),
    # a larger one a point strictly inside, far from optimal.
    assert cert.kkt_residual >= WRONG and cert.relative_gap >= WRONG
    assert (cert.margin < 0) == (wrong_zeta < 0.4)


def test_project_rejects_a_solver_answer_that_fails_the_check(monkeypatch):
    """An 'optimal' status with a wrong point (here 0, feasible) and no
    polish must raise rather than be returned."""
    game = make_game(3, 1)

    def bogus(q, V1, Rv_inv, M_half, S_half, L_tilde, *, scale):
        return _projection_sdp.SDPSolution(np.zeros_like(L_tilde), None, "optimal", "fake", 0.0)

    monkeypatch.setattr(_projection_sdp, "solve_projection_sdp", bogus)
    with pytest.raises(ProjectionError, match="optimality check"):
        project(game, [[2.0, 0.0, 0.0]], zeta=0.5, polish=False)
    # With the polish on, the same wrong start is repaired and certified.
    res = project(game, [[2.0, 0.0, 0.0]], zeta=0.5, method="sdp")
    assert np.max(np.abs(res.L - [[np.sqrt(0.5), 0.0, 0.0]])) <= 1e-12 and res.converged


# ---------------------------------------------------------------------------
# 6. Errors
# ---------------------------------------------------------------------------

_G = make_game(3, 2, Q=np.diag([1.0, 2.0, 3.0]))
_L = 3.0 * np.ones((2, 3))
_S = np.eye(3)
_W = np.eye(2)

BAD_OPTIONS = [
    (dict(zeta=0.5, kind="newton"), "kind must be one of 'gd', 'ng', 'gn'"),
    (dict(zeta=0.5, kind="GD"), "kind must be one of"),
    (dict(zeta=0.5, kind="ng"), "requires Sigma"),
    (dict(zeta=0.5, kind="gn", Sigma=_S), "requires W"),
    (dict(zeta=0.5, kind="gn", W=_W), "requires Sigma"),
    (dict(zeta=0.5, kind="ng", Sigma=np.eye(2)), "Sigma matrix; expected (3, 3)"),
    (dict(zeta=0.5, kind="ng", Sigma=-np.eye(3)), "Sigma must be positive definite"),
    (dict(zeta=0.5, kind="ng", Sigma=np.triu(np.ones((3, 3)))), "Sigma is not symmetric"),
    (dict(zeta=0.5, kind="gn", Sigma=_S, W=np.diag([1.0, 0.0])), "W must be positive definite"),
    (dict(zeta=0.0), "zeta must be positive"),
    (dict(zeta=-1.0), "zeta must be positive"),
    (dict(zeta=float("nan")), "zeta must be positive"),
    (dict(zeta=1.5), "Omega would be empty"),
    (dict(zeta=True), "zeta must be a real number"),
    (dict(zeta="0.5"), "zeta must be a real number"),
    (dict(zeta=0.5, polish="yes"), "polish must be True or False"),
    (dict(zeta=0.5, method="newton"), "method must be one of 'auto', 'sdp'"),
    (dict(zeta=0.5, method=None), "method must be one of"),
]


@pytest.mark.parametrize("options, message", BAD_OPTIONS, ids=[m for _, m in BAD_OPTIONS])
def test_bad_options_raise_invalid_option_error(options, message):
    with pytest.raises(InvalidOptionError, match=message.replace("(", r"\(").replace(")", r"\)")):
        project(_G, _L, **options)
    assert issubclass(InvalidOptionError, ValueError)


def test_bad_point_raises_invalid_policy_error():
    with pytest.raises(InvalidPolicyError, match=r"expected \(2, 3\) but found \(3, 2\)"):
        project(_G, np.ones((3, 2)), zeta=0.5)
    with pytest.raises(InvalidPolicyError, match="non-finite"):
        project(_G, [[np.inf, 0, 0], [0, 0, 0]], zeta=0.5)


@pytest.mark.parametrize("status", ["optimal_inaccurate", "infeasible", "user_limit", "solver_error"])
def test_non_optimal_solver_status_raises_projection_error(status, monkeypatch):
    def inaccurate(q, V1, Rv_inv, M_half, S_half, L_tilde, *, scale):
        # Even with a plausible point attached, the status alone must refuse it.
        return _projection_sdp.SDPSolution(
            svd_projection(L_tilde, 0.5), np.zeros((5, 5)), status, "fake 0.0", 0.01
        )

    monkeypatch.setattr(_projection_sdp, "solve_projection_sdp", inaccurate)
    with pytest.raises(ProjectionError, match=status):
        project(make_game(3, 2), _L, zeta=0.5, method="sdp")
    assert issubclass(ProjectionError, ArithmeticError)


def test_default_zeta_and_assumption_ii():
    case1 = paper_case(1)
    margin = solve_gare(case1).assumption.Q_minus_LtRvL_min_eig
    assert default_zeta(case1) == pytest.approx(0.5 * margin, rel=1e-14)
    assert default_zeta(case1, fraction=0.25) == pytest.approx(0.25 * margin, rel=1e-14)
    with pytest.raises(AssumptionError, match=r"Assumption 1 \(ii\) fails"):
        default_zeta(paper_case(2))
    with pytest.raises(InvalidOptionError, match="fraction"):
        default_zeta(case1, fraction=1.0)


# ---------------------------------------------------------------------------
# 7. Firm non-expansiveness in the metric (Lemma 8)
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("seed", range(3))
def test_projection_is_firmly_nonexpansive_in_its_metric(kind, seed):
    rng = np.random.default_rng(70 + seed)
    d, m2 = 3 + seed, 1 + seed
    game, zeta, Sigma, W, L1 = random_problem(rng, d, m2)
    M, S = weights(kind, Sigma, W, d, m2)
    others = [
        L1 + 0.3 * rng.standard_normal((m2, d)),  # nearby, also outside
        2.0 * rng.standard_normal((m2, d)),  # elsewhere
        random_feasible(rng, game, zeta),  # inside Omega, returned unchanged
    ]
    P1 = project(game, L1, zeta=zeta, kind=kind, Sigma=Sigma, W=W).L
    for L2 in others:
        P2 = project(game, L2, zeta=zeta, kind=kind, Sigma=Sigma, W=W).L
        dP, dL = P1 - P2, L1 - L2
        lhs, rhs = inner(M, S, dP, dL), inner(M, S, dP, dP)
        # Each projection is exact to ~1e-14 relative; 1e-10 of the scale
        # ||L1 - L2||^2 absorbs that and the rounding of the inner products,
        # while a violation of the lemma would be of the order of rhs.
        slack = 1e-10 * inner(M, S, dL, dL)
        assert lhs >= rhs - slack
        assert rhs <= inner(M, S, dL, dL) + slack  # hence non-expansive


# ---------------------------------------------------------------------------
# 8. The dual Newton path, the SDP path, and the fallback between them
# ---------------------------------------------------------------------------

# The default path (dual Newton, no SDP) and method="sdp" (SDP, then the
# polish) are certified separately, each to a relative gap <= GAP_RTOL; on
# these data they agree to 1e-13 relative (measured: the Newton point has
# a KKT residual of about 1e-15, the polished SDP point 1e-15 to 1e-14).
# PATH_TOL = 1e-9 is far above that rounding and far below the 1e-6 of an
# unpolished SDP point, so a path that stopped early fails it.
PATH_TOL = 1e-9


def game_problem(seed, d, m2):
    """An active projection as the algorithms make one: a random game
    (Assumption 1 holds), its Nash gain pushed out of Omega, and the NG/GN
    weights Sigma_{K(L),L}, W_L at the Nash gain."""
    game, sol = random_game(seed, d=d, m1=max(1, m2 // 2), m2=m2)
    zeta = default_zeta(game, solution=sol)
    inner = solve_inner(game, sol.L)
    rng = np.random.default_rng(seed)
    D = rng.standard_normal((m2, d))
    # D / sqrt(lam) is on the boundary of Omega; three times that from L*
    # (inside) is outside, by convexity.
    lam = scipy.linalg.eigh(D.T @ game.Rv @ D, game.Q - zeta * np.eye(d), eigvals_only=True)[-1]
    return game, zeta, inner.Sigma, inner.W, sol.L + 3.0 / np.sqrt(lam) * D


# (source, seed, d, m2): m2 = 1 (the secular equation), m2 < d, m2 = d and
# m2 > d (the dual is then solved in the transposed orientation).
PATH_CASES = [("random", 0, 3, 1), ("random", 1, 4, 2), ("random", 2, 6, 3), ("random", 3, 4, 4),
              ("random", 4, 2, 3), ("game", 0, 4, 2), ("game", 1, 6, 3), ("game", 2, 5, 1)]


def path_problem(source, seed, d, m2):
    if source == "game":
        return game_problem(seed, d, m2)
    return random_problem(np.random.default_rng(200 + seed), d, m2)


def metric_distance(kind, Sigma, W, L1, L2, L_tilde):
    """||L1 - L2|| in the metric of kind, relative to ||L~||."""
    M, S = weights(kind, Sigma, W, L1.shape[1], L1.shape[0])
    return np.sqrt(inner(M, S, L1 - L2, L1 - L2) / inner(M, S, L_tilde, L_tilde))


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("case", PATH_CASES, ids=["-".join(map(str, c)) for c in PATH_CASES])
def test_newton_and_sdp_paths_give_the_same_projection(case, kind):
    game, zeta, Sigma, W, L_tilde = path_problem(*case)
    assert not in_omega(game, L_tilde, zeta)
    fast = project(game, L_tilde, zeta=zeta, kind=kind, Sigma=Sigma, W=W)
    slow = project(game, L_tilde, zeta=zeta, kind=kind, Sigma=Sigma, W=W, method="sdp")
    assert fast.method == "newton" and fast.solver == "" and fast.solve_time == 0.0
    assert fast.status == "optimal" and fast.message == "" and fast.polished
    assert slow.method == "sdp+newton" and slow.solver.startswith("CLARABEL")
    for res in (fast, slow):
        assert res.active and res.converged and omega_margin(game, res.L, zeta) >= 0.0
        assert res.relative_gap <= GAP_RTOL and res.kkt_residual <= OPT_TOL
    assert fast.kkt_residual <= NEWTON_KKT_RTOL
    assert metric_distance(kind, Sigma, W, fast.L, slow.L, L_tilde) <= PATH_TOL
    assert np.max(np.abs(fast.L - slow.L)) <= PATH_TOL * np.max(np.abs(slow.L))
    # The certificate carried by the fast result is the one certify()
    # recomputes from (L~, L) alone, and its Z, Lam are filled as for the SDP.
    again = certify(game, L_tilde, fast.L, zeta=zeta, kind=kind, Sigma=Sigma, W=W)
    assert again.relative_gap == fast.relative_gap and again.kkt_residual == fast.kkt_residual
    assert fast.Z.shape == slow.Z.shape == (game.d + game.m2,) * 2
    assert fast.Lam.shape == slow.Lam.shape == (game.d, game.d)


def _bad_points(N):
    """Dual Newton outputs that must not be returned: the feasible but
    wrong 0, a point twice as far out (pulled back onto the boundary of
    Omega, but in the wrong place for a weighted metric, and for "gd" not
    on the ray of the projection), and NaN."""
    return {"zero": np.zeros_like(N), "outside": 2.0 * N + 0.5 * np.roll(N, 1, axis=1),
            "nan": np.full_like(N, np.nan)}


@pytest.mark.parametrize("bad", ["zero", "outside", "nan"])
@pytest.mark.parametrize("kind", KINDS)
def test_uncertified_newton_point_falls_back_to_the_sdp(kind, bad, monkeypatch):
    game, zeta, Sigma, W, L_tilde = path_problem("random", 2, 6, 3)
    good = project(game, L_tilde, zeta=zeta, kind=kind, Sigma=Sigma, W=W)
    true_newton = projections._dual_newton

    def broken(A, B, G, *, max_iter):
        N, its, ok = true_newton(A, B, G, max_iter=max_iter)
        return _bad_points(N)[bad], its, True  # and claims convergence

    monkeypatch.setattr(projections, "_dual_newton", broken)
    res = project(game, L_tilde, zeta=zeta, kind=kind, Sigma=Sigma, W=W)
    assert res.method == "sdp+newton" and res.solver.startswith("CLARABEL")
    assert "the SDP was solved" in res.message
    assert ("not finite" if bad == "nan" else "failed its certificate") in res.message
    assert res.converged and res.relative_gap <= GAP_RTOL and res.kkt_residual <= OPT_TOL
    assert metric_distance(kind, Sigma, W, res.L, good.L, L_tilde) <= PATH_TOL


@pytest.mark.parametrize("kind", KINDS)
def test_near_miss_of_the_newton_point_is_polished_not_sent_to_the_sdp(kind, monkeypatch):
    """A point 1e-7 inside the projection fails the Newton acceptance (its
    relative gap is about 1e-7 > GAP_RTOL) but is close enough
    (<= REFINE_RTOL) for the primal polish; no SDP may be solved."""
    game, zeta, Sigma, W, L_tilde = path_problem("game", 1, 6, 3)
    good = project(game, L_tilde, zeta=zeta, kind=kind, Sigma=Sigma, W=W)
    true_newton = projections._dual_newton

    def shy(A, B, G, *, max_iter):
        N, its, ok = true_newton(A, B, G, max_iter=max_iter)
        return (1.0 - 1e-7) * N, its, ok

    def no_sdp(*args, **kwargs):
        raise AssertionError("the near miss must be polished, not solved again")

    monkeypatch.setattr(projections, "_dual_newton", shy)
    monkeypatch.setattr(_projection_sdp, "solve_projection_sdp", no_sdp)
    res = project(game, L_tilde, zeta=zeta, kind=kind, Sigma=Sigma, W=W)
    assert res.method == "newton" and res.solver == "" and "polished" in res.message
    assert res.converged and res.relative_gap <= GAP_RTOL and res.kkt_residual <= OPT_TOL
    assert metric_distance(kind, Sigma, W, res.L, good.L, L_tilde) <= PATH_TOL
    # A point shrunk that way is rejected by the same certificate.
    shrunk = certify(game, L_tilde, (1.0 - 1e-6) * good.L, zeta=zeta, kind=kind, Sigma=Sigma, W=W)
    assert shrunk.relative_gap > GAP_RTOL


@pytest.mark.parametrize("kind", KINDS)
def test_barrier_phase_of_the_dual_newton_converges(kind, monkeypatch):
    """With the first Newton run disabled, the barrier phase alone must
    bring the dual close enough for the last Newton steps (ill-conditioned
    weights, condition numbers 100 of Q, Rv, Sigma, W)."""
    rng = np.random.default_rng(5)
    game, zeta, Sigma, W, L_tilde = random_problem(rng, 8, 4, cond=100.0)
    slow = project(game, L_tilde, zeta=zeta, kind=kind, Sigma=Sigma, W=W, method="sdp")
    monkeypatch.setattr(projections, "NATURAL_FIRST_ITER", 0)
    res = project(game, L_tilde, zeta=zeta, kind=kind, Sigma=Sigma, W=W)
    assert res.method == "newton" and res.message == ""
    assert res.relative_gap <= GAP_RTOL and res.kkt_residual <= NEWTON_KKT_RTOL
    assert metric_distance(kind, Sigma, W, res.L, slow.L, L_tilde) <= PATH_TOL


def test_the_dual_newton_is_a_newton_method():
    """The dual Newton's contract (issue 14: a Jacobian mutated so that the
    iteration still converges, only linearly, leaves every check of the
    result passing; the semismooth Jacobian's PSD part halved is caught here,
    checked by hand): on 24 random games x 3 metrics, every active
    projection is certified by the dual Newton alone (``method ==
    "newton"``, no SDP) in at most 15 iterations (mean 5.9 when written),
    with KKT residual <= 1e-10."""
    from lqverify.generators import random_game

    its = []
    for seed in range(24):
        g, _ = random_game(seed, d=3 + seed % 4, m2=1 + seed % 2)
        s = solve_gare(g)
        zeta = 0.5 * float(np.linalg.eigvalsh(g.Q)[0])
        rng = np.random.default_rng(seed)
        for kind in ("gd", "ng", "gn"):
            M = rng.standard_normal((g.d, g.d))
            S = None if kind == "gd" else M @ M.T + np.eye(g.d)
            N = rng.standard_normal((g.m2, g.m2))
            W = N @ N.T + np.eye(g.m2) if kind == "gn" else None
            res = project(g, 3 * (s.L + rng.standard_normal(s.L.shape)), zeta=zeta, kind=kind,
                          Sigma=S, W=W)
            if res.active:
                assert res.method == "newton" and res.solver == "", (seed, kind, res.message)
                assert res.kkt_residual <= 1e-10 and res.converged, (seed, kind)
                its.append(res.polish_iterations)
    assert len(its) >= 60 and max(its) <= 15 and np.mean(its) <= 8, (max(its), np.mean(its))


# --- The polish's building blocks, each against its definition -----------------
#
# The polish minimizes f(N) = <N, A N B> - 2 <N, G> over the spectral-norm
# ball; these are reached only after the SDP, so they get direct tests: the
# ball's Jacobian against central differences of the ball, and Newton and
# the FISTA fallback against an independent cvxpy solve, with FISTA's
# iteration count within its documented linear rate.

def _spd_with_condition(rng, n, kappa):
    Q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    return (Q * np.geomspace(1.0, kappa, n)) @ Q.T


@pytest.mark.parametrize("seed", range(6))
def test_ball_jacobian_is_the_derivative_of_the_ball(seed):
    rng = np.random.default_rng(seed)
    m, r = [(2, 3), (3, 3), (1, 4), (3, 2), (2, 2), (1, 1)][seed]
    U, _ = np.linalg.qr(rng.standard_normal((m, m)))
    V, _ = np.linalg.qr(rng.standard_normal((r, r)))
    k = min(m, r)
    # singular values away from the kink at 1: some clipped, some not
    s = np.array([1.7, 0.4, 2.5, 0.2][:k]) if seed % 2 else np.array([0.6, 1.3, 0.3, 3.0][:k])
    Y = U[:, :k] @ np.diag(s) @ V[:k, :]
    J = projections._ball_jacobian(Y)
    h = 1e-6
    for trial in range(3):
        E = rng.standard_normal((m, r))
        fd = (projections._ball(Y + h * E) - projections._ball(Y - h * E)) / (2 * h)
        got = (J @ E.ravel()).reshape(m, r)  # row-major vec
        assert np.linalg.norm(got - fd) <= 1e-7 * max(1.0, np.linalg.norm(fd)), trial
    # tau > 0 changes nothing when no singular value is in [1 - tau, 1)
    assert np.allclose(projections._ball_jacobian(Y, 0.05), J, rtol=0, atol=1e-14)
    # Inside the ball the ball is the identity.
    assert np.allclose(projections._ball_jacobian(Y / (2 * s.max())), np.eye(m * r), atol=1e-14)


def test_ball_jacobian_treats_near_active_singular_values_as_on_the_sphere():
    # A singular value 1 - tau/2 (inactive) is treated as active with tau:
    # for a row y, Daleckii-Krein with h(1) = 1 and h'(1+) = -1/2 gives
    # D[e] = e - (y . e) y, which at |y| = 1 is the sphere's derivative.
    y = np.array([[0.6, 0.8]]) * (1 - 0.01)
    J0 = projections._ball_jacobian(y)
    Jt = projections._ball_jacobian(y, 0.02)
    assert np.allclose(J0, np.eye(2), rtol=0, atol=1e-14)
    assert np.allclose(Jt, np.eye(2) - np.outer(y, y), rtol=0, atol=1e-14)
    # Just outside, tau changes nothing: the derivative of y / |y|.
    z = np.array([[0.6, 0.8]]) * 1.25
    u = z.ravel() / np.linalg.norm(z)
    sphere = (np.eye(2) - np.outer(u, u)) / np.linalg.norm(z)
    for tau in (0.0, 0.02):
        assert np.allclose(projections._ball_jacobian(z, tau), sphere, rtol=0, atol=1e-14)


def _cvxpy_ball_minimizer(A, B, G):
    import cvxpy as cp

    m, r = G.shape
    N = cp.Variable((m, r))
    S = np.linalg.cholesky(A).T  # A = S^T S
    T = np.linalg.cholesky(B)    # B = T T^T
    obj = cp.sum_squares(S @ N @ T) - 2 * cp.sum(cp.multiply(G, N))
    cp.Problem(cp.Minimize(obj), [cp.sigma_max(N) <= 1]).solve(solver="CLARABEL")
    return N.value


@pytest.mark.parametrize("seed, kappa, active", [(0, 10.0, True), (1, 300.0, True),
                                                  (2, 50.0, False), (3, 1e3, True)])
def test_newton_and_fista_minimize_the_polish_objective(seed, kappa, active):
    rng = np.random.default_rng(seed)
    m, r = 2, 3
    A = _spd_with_condition(rng, m, np.sqrt(kappa))
    B = _spd_with_condition(rng, r, np.sqrt(kappa))
    G = rng.standard_normal((m, r)) * (20.0 if active else 0.02)
    ref = _cvxpy_ball_minimizer(A, B, G)
    if not active:  # the unconstrained minimizer A N B = G lies inside the ball
        inside = np.linalg.solve(A, np.linalg.solve(B.T, G.T).T)
        assert np.linalg.norm(inside, 2) < 1
        ref = inside
    N0 = np.zeros((m, r))
    Nn, its_n, ok_n = projections._newton(A, B, G, N0, max_iter=50)
    Nf, its_f, ok_f = projections._fista(A, B, G, N0, max_iter=200000)
    assert ok_n and ok_f
    kap = float(np.linalg.cond(A) * np.linalg.cond(B))
    # rate about 1 - 1/sqrt(kappa): from 0 to rounding level (~37 e-folds)
    assert 1 <= its_f <= 5 * np.sqrt(kap) * 37, (its_f, kap)
    assert its_n <= 30
    for N in (Nn, Nf):
        assert np.linalg.norm(N, 2) <= 1 + 1e-12
        # (Clarabel's interior point is accurate to about 1e-5 here)
        assert np.linalg.norm(N - ref) <= 1e-4 * max(1.0, np.linalg.norm(ref))
        # Optimality to rounding level: N is a fixed point of projected
        # gradient for any step (here a third of the methods' own).
        t = 1.0 / (3 * np.linalg.eigvalsh(A)[-1] * np.linalg.eigvalsh(B)[-1])
        fp = projections._ball(N - t * (A @ N @ B - G))
        assert np.linalg.norm(fp - N) <= 1e-12 * max(1.0, np.linalg.norm(N))
    assert np.linalg.norm(Nn - Nf) <= 1e-9
    # a capped FISTA says it did not converge
    _, its_cap, ok_cap = projections._fista(A, B, G, N0, max_iter=3)
    assert (its_cap, ok_cap) == (3, False)


@pytest.mark.parametrize("point, status, attempts", [
    ("nan", "optimal", ("optimal",)), ("none", "optimal", None),
    ("zeros", "optimal_inaccurate", ("infeasible", "optimal_inaccurate")),
    ("zeros", "infeasible", None)])
def test_the_sdp_path_accepts_only_an_optimal_finite_point(point, status, attempts, monkeypatch):
    game = make_game(3, 1)
    L_tilde = np.array([[2.0, 0.0, 0.0]])

    def fake(q, V1, Rv_inv, M_half, S_half, L_tilde, *, scale):
        L = {"nan": np.full_like(L_tilde, np.nan), "none": None,
             "zeros": np.zeros_like(L_tilde)}[point]
        return _projection_sdp.SDPSolution(L, None, status, "fake", 0.0, attempts or ())

    monkeypatch.setattr(_projection_sdp, "solve_projection_sdp", fake)
    tried = ", ".join(map(repr, attempts or (status,)))
    with pytest.raises(ProjectionError, match=rf"not solved reliably: fake returned status "
                                              rf"'{status}' \(attempts: {tried}; only 'optimal'"):
        project(game, L_tilde, zeta=0.5, method="sdp")


def test_the_sdp_path_without_polish_reports_no_polish_iterations(monkeypatch):
    rng = np.random.default_rng(11)
    game, zeta, Sigma, W, L_tilde = random_problem(rng, 4, 2)
    raw = project(game, L_tilde, zeta=zeta, kind="gn", Sigma=Sigma, W=W, polish=False,
                  method="sdp")
    assert raw.method == "sdp" and not raw.polished and raw.polish_iterations == 0
    assert raw.kind == "gn" and raw.converged == (raw.relative_gap <= projections.GAP_RTOL)
    pol = project(game, L_tilde, zeta=zeta, kind="gn", Sigma=Sigma, W=W, method="sdp")
    assert pol.method == "sdp+newton" and pol.polished and pol.polish_iterations >= 1
    assert pol.kind == "gn" and pol.converged
    # An SDP that returns the projection itself needs no polish to converge:
    # "converged" is the gap test alone when polish=False.
    def exact(q, V1, Rv_inv, M_half, S_half, L_t, *, scale):
        return _projection_sdp.SDPSolution(pol.L.copy(), None, "optimal", "fake", 0.0)

    monkeypatch.setattr(_projection_sdp, "solve_projection_sdp", exact)
    again = project(game, L_tilde, zeta=zeta, kind="gn", Sigma=Sigma, W=W, polish=False,
                    method="sdp")
    assert again.relative_gap <= projections.GAP_RTOL and again.converged
    assert again.method == "sdp" and again.polish_iterations == 0 and again.kind == "gn"


@pytest.mark.parametrize("kind", ["gd", "ng", "gn"])
def test_a_direction_already_inside_gives_no_warning(kind):
    """With m2 = 2 and L~ = [[50, 0], [0, 0]] the dual Newton's start has a
    direction with nothing to project (g_i = 0); its secular step was 0 / 0,
    a RuntimeWarning that leaked out of project().  The projection is the
    boundary point L = [[sqrt(1/8), 0], [0, 0]] (Q - zeta I - L^T Rv L =
    diag(0.5 - 4/8, 0.5)) in every metric of this diagonal problem."""
    import warnings

    game = ZeroSumLQGame(A=0.5 * np.eye(2), B=np.eye(2), C=np.eye(2), Q=np.eye(2), Ru=np.eye(2),
                         Rv=4.0 * np.eye(2), Sigma0=np.eye(2))
    L_tilde = np.array([[50.0, 0.0], [0.0, 0.0]])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        res = project(game, L_tilde, zeta=0.5, kind=kind, Sigma=np.diag([1.0, 2.0]),
                      W=np.diag([1.0, 3.0]))
    assert res.converged and res.active and res.method == "newton"
    np.testing.assert_allclose(res.L, [[np.sqrt(0.125), 0.0], [0.0, 0.0]], rtol=1e-12, atol=1e-15)


def test_the_dual_newton_does_not_stop_on_the_first_steps_tiny_weight():
    """The first step of Newton on the natural map weighs the gradient by
    1/||H(0)||, here about 2e-16 (A and B of norm 0.1 and 0.01, a multiplier
    of norm about 10): the stopping test then saw rounding only, passed, and
    the line search's failure returned converged=True at a point with
    ||N||_2 = 1.05.  Now a converged point is the fixed point of projected
    gradient, ``N = ball(N - t (A N B - G))``."""
    from lqverify.projections import _dual_newton

    def m(rows):
        return np.array([[float.fromhex(v) for v in r] for r in rows])

    A = m([["0x1.0e3f1731ac07dp-4", "-0x1.2033b5067a0ccp-4"],
           ["-0x1.2033b5067a0ccp-4", "0x1.538cdcdcd58a1p-4"]])
    B = m([["0x1.5acaff28a1b34p-8", "-0x1.adb8a3881ad98p-9"],
           ["-0x1.adb8a3881ad98p-9", "0x1.1424ff80cffd6p-8"]])
    G = m([["0x1.bb51574dcf226p-1", "-0x1.69118b9a48578p+0"],
           ["0x1.c70f5d0fc5f46p+0", "0x1.a832c908f5596p-2"]])
    N, its, ok = _dual_newton(A, B, G, max_iter=50)
    t = 1.0 / (np.linalg.eigvalsh(A)[-1] * np.linalg.eigvalsh(B)[-1])
    U, s, Vt = np.linalg.svd(N - t * (A @ N @ B - G))
    fixed = (U * np.minimum(s, 1.0)) @ Vt
    assert ok and its > 1
    assert np.linalg.norm(N, 2) <= 1.0 + 1e-12
    assert np.linalg.norm(N - fixed) <= 1e-12
