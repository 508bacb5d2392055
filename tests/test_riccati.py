"""The exact solution: GARE (equ:P_GARE, equ:K_GARE, equ:L_GARE), Assumption 1,
and the inner problem (equ:Inner_Riccati, equ:KL_def)."""

import numpy as np
import pytest

from lqverify import (
    InnerProblemError,
    NoStabilizingSolutionError,
    ZeroSumLQGame,
    evaluate,
    solve_gare,
    solve_inner,
)
from lqverify.errors import AssumptionError
from lqverify.game import paper_case
from lqverify.generators import random_game, random_stabilizing_pair
from lqverify.gradcheck import check_gradient
from lqverify.riccati import gare_gains, gare_residual

# Section 6 of the paper prints P* to 4 decimals ("By direct calculation").
PAPER_P = {
    1: [[23.7658, 16.8959, 0.0937], [16.8959, 18.4645, 0.1014], [0.0937, 0.1014, 1.0107]],
    2: [[6.0173, 5.6702, -0.0071], [5.6702, 5.4213, -0.0067], [-0.0071, -0.0067, 0.0102]],
}
PAPER_LAMBDA_II = {1: 0.8739, 2: -0.0011}

#: The issue's bound for the relative GARE residual.
RESIDUAL_BOUND = 1e-12


@pytest.mark.parametrize("n", [1, 2])
def test_paper_P_star_and_assumption(n, request):
    sol = request.getfixturevalue(f"sol{n}")
    np.testing.assert_array_equal(np.round(sol.P, 4), PAPER_P[n])
    assert round(sol.assumption.Q_minus_LtRvL_min_eig, 4) == PAPER_LAMBDA_II[n]
    # "one can easily check that Rv - C^T P* C > 0 is satisfied for both".
    assert sol.assumption.i and sol.status == "solved"
    assert sol.assumption.ii is (n == 1)
    assert sol.riccati_residual <= RESIDUAL_BOUND and sol.converged
    assert sol.cross_check is None  # opt-in: the real checks above run on every solve
    cc = solve_gare(paper_case(n), cross_check=True).cross_check
    assert cc.converged and cc.relative_difference < 1e-12


def test_case2_message_names_failed_ii(sol2):
    assert "Assumption 1 (ii) fails" in sol2.message and "-0.0011" in sol2.message
    sol2.require_assumption()  # (i) holds: no error
    with pytest.raises(AssumptionError, match=r"\(ii\) fails"):
        sol2.require_assumption(ii=True)


@pytest.mark.parametrize("seed, d, m1, m2", [(0, 2, 1, 1), (1, 5, 2, 2), (2, 10, 3, 2),
                                             (3, 20, 4, 3), (4, 30, 5, 5), (5, 30, 1, 1)])
def test_residual_and_cross_check_on_random_games(seed, d, m1, m2):
    game, _ = random_game(seed, d=d, m1=m1, m2=m2)
    sol = solve_gare(game, cross_check=True)
    assert sol.status == "solved" and sol.assumption.i and sol.assumption.ii
    assert sol.riccati_residual <= RESIDUAL_BOUND
    # An independent Newton run from the LQR start lands on the same P*; both
    # are at rounding level, so they can differ by about cond * eps.
    assert sol.cross_check.converged
    assert sol.cross_check.relative_difference <= 1e-10
    assert sol.cross_check.residual <= RESIDUAL_BOUND
    # P* = P_{K*,L*}: the NE pair evaluates back to the Riccati solution.
    np.testing.assert_allclose(evaluate(game, sol.K, sol.L).P, sol.P, rtol=1e-10, atol=0)


def test_residual_detects_a_wrong_P(case1, sol1):
    wrong = sol1.P * (1 + 1e-6)
    assert gare_residual(case1, wrong) > 1e3 * RESIDUAL_BOUND


def test_paper_gain_formulas_match_stacked_solve(case1, case2, sol1, sol2):
    for game, sol in ((case1, sol1), (case2, sol2)):
        K, L = gare_gains(game, sol.P)
        np.testing.assert_allclose(K, sol.K, rtol=1e-12)
        np.testing.assert_allclose(L, sol.L, rtol=1e-12)


def test_value_is_trace(case1, sol1):
    assert sol1.value == pytest.approx(np.trace(sol1.P @ case1.Sigma0), rel=1e-15)


def test_small_Rv_is_assumption_i_failure_not_solved(case1):
    # scipy's DARE returns a stabilizing, positive definite P here, with no
    # error, yet Rv - C^T P C < 0: the game has no value in the paper's sense.
    game = case1.replace(Rv=[[1e-5]])
    sol = solve_gare(game)
    assert sol.assumption.stabilizing and sol.assumption.P_min_eig > 0
    assert sol.assumption.Rv_minus_CtPC_min_eig < 0
    assert sol.status == "assumption_i_fails" and not sol.assumption.i
    assert "Rv - C^T P* C is not positive definite" in sol.message
    with pytest.raises(AssumptionError, match="Rv - C"):
        sol.require_assumption()


def test_indefinite_P_is_assumption_i_failure():
    # Scalar GARE P = Q + a^2 P / (1 + s P), s = b^2/Ru - c^2/Rv = -1:
    # P^2 + 2.5 P + 0.5 = 0, whose stabilizing root is P = -2.2808 < 0.
    game = ZeroSumLQGame(A=[[2.0]], B=[[1.0]], C=[[1.0]], Q=[[0.5]], Ru=[[1.0]], Rv=[[0.5]])
    sol = solve_gare(game)
    assert sol.status == "assumption_i_fails" and "P* is not positive definite" in sol.message
    assert sol.P[0, 0] == pytest.approx((-2.5 - np.sqrt(4.25)) / 2, rel=1e-12)


#: Scalar games whose GARE P = Q + a^2 P / (1 + s P) has no real solution
#: (negative discriminant).  The first used to be this file's example of an
#: indefinite P*; the second was found by hypothesis in the games() strategy
#: (status "solved"!), the third in a broken variant of the Assumption 1
#: property test.  scipy returns a P with relative residual ~0.3 on each.
NO_REAL_SOLUTION = [
    dict(A=[[1.0]], B=[[1.0]], C=[[1.0]], Q=[[1.0]], Ru=[[1.0]], Rv=[[0.5]]),
    dict(A=[[0.8125]], B=[[1.0]], C=[[0.453125, 0.34375]], Q=[[0.31622777]],
         Ru=[[0.45315836]], Rv=np.diag([0.1154782, 0.13335214])),
    dict(A=[[1.0]], B=[[1.0]], C=[[0.1]], Q=[[1.0]], Ru=[[1.0]], Rv=[[0.005]]),
]


@pytest.mark.parametrize("data", NO_REAL_SOLUTION, ids=["s=-1", "games()-find", "Rv-scaled"])
def test_no_real_GARE_solution_raises(data):
    game = ZeroSumLQGame(**data)
    a, b, q, ru = game.A[0, 0], game.B[0, 0], game.Q[0, 0], game.Ru[0, 0]
    s = b * b / ru - float((game.C @ np.linalg.solve(game.Rv, game.C.T))[0, 0])
    # s P^2 + (1 - q s - a^2) P - q = 0 has no real root:
    assert (1 - q * s - a * a) ** 2 + 4 * s * q < 0
    with pytest.raises(NoStabilizingSolutionError, match="found no solution"):
        solve_gare(game)


#: Badly scaled games (found by hypothesis before the strategies drew on a
#: grid) on which scipy's DARE is wrong or gives up for the inner LQR at
#: L = 0, while the LQR has a solution: solve_inner used to return relative
#: residuals 3e-3, 5e-5, 7e-3 without complaint, or to raise.
BADLY_SCALED = [
    dict(A=[[1.0, 0, 0, 1.0], [0, 0, 0, 0], [0, 0, 0, 2.0**-126], [0, 0, 1.0, 0]],
         B=[[1.0], [0], [0], [0]], C=np.zeros((4, 1)), Q=np.eye(4), Ru=[[1.0]], Rv=[[1.0]]),
    dict(A=[[-6.57621048e-001, -3.28360877e-001, -2.48403756e-001],
            [-1.40641528e-001, -3.91972690e-008, -2.54802095e-002],
            [3.88571650e-218, 3.88571650e-218, 5.91858943e-001]],
         B=[[1.0], [0], [0]], C=[[0.0], [0], [0.39433506]], Q=np.eye(3), Ru=[[1.0]], Rv=[[1.0]]),
    dict(A=[[0.9, 0.9], [0, 0.9]], B=[[1.0], [8.4e-45]], C=np.zeros((2, 1)), Q=np.eye(2),
         Ru=[[1.0]], Rv=[[1.0]]),
    dict(A=[[0.5, 0], [2.5e10, 0.5]], B=[[1.0], [0]], C=[[1e-12], [0]], Q=np.eye(2),
         Ru=[[1.0]], Rv=[[1.0]]),
]


@pytest.mark.filterwarnings("ignore::scipy.linalg.LinAlgWarning")
@pytest.mark.parametrize("data", BADLY_SCALED, ids=["A~2^-126", "A~4e-218", "B~1e-45", "A~2.5e10"])
def test_inner_problem_on_badly_scaled_games_is_solved(data):
    game = ZeroSumLQGame(**data)
    inner = solve_inner(game, np.zeros((game.m2, game.d)))
    assert inner.residual <= 1e-13
    assert inner.spectral_radius < 1


def test_inner_refuses_a_non_solution():
    # L far outside Omega_: the inner problem is unbounded, and it says so.
    game = ZeroSumLQGame(A=[[1.0]], B=[[1.0]], C=[[1.0]], Q=[[1.0]], Ru=[[1.0]], Rv=[[1.0]])
    with pytest.raises(InnerProblemError):
        solve_inner(game, [[5.0]])


def test_non_stabilizable_game_raises():
    game = ZeroSumLQGame(A=np.diag([2.0, 0.5]), B=[[0.0], [1.0]], C=[[0.0], [1.0]],
                         Q=np.eye(2), Ru=[[1.0]], Rv=[[1.0]])
    with pytest.raises(NoStabilizingSolutionError, match="no stabilizing solution"):
        solve_gare(game)


# --- inner problem -------------------------------------------------------------


def test_inner_at_L_star_is_the_NE(case1, sol1):
    inner = solve_inner(case1, sol1.L)
    np.testing.assert_allclose(inner.P, sol1.P, rtol=1e-11)
    np.testing.assert_allclose(inner.K, sol1.K, rtol=1e-10)
    assert np.linalg.norm(inner.grad) < 1e-12 * np.linalg.norm(sol1.L)


@pytest.mark.parametrize("which", ["case1", "case2"])
def test_inner_solution_properties(request, which):
    game = request.getfixturevalue(which)
    sol = solve_gare(game)
    rng = np.random.default_rng(4)
    for _ in range(3):
        _, L = random_stabilizing_pair(game, rng, radius=0.2)
        inner = solve_inner(game, L)
        ev = evaluate(game, inner.K, L)
        assert inner.residual < 1e-14
        # Stationarity of K(L) (equ:KL_def): E_{K(L),L} = (Ru + B^T P B) K - B^T P A_L
        # vanishes, relative to the size of either of its two terms.
        term = np.linalg.norm((game.Ru + game.B.T @ ev.P @ game.B) @ inner.K)
        assert np.linalg.norm(ev.E) <= 1e-12 * term
        # P_L* = P_{K(L),L} and the paper's closed form of the nested gradient
        # equals Lemma 3's grad_L at (K(L), L).
        np.testing.assert_allclose(inner.P, ev.P, rtol=1e-11)
        np.testing.assert_allclose(inner.grad, ev.grad_L, rtol=1e-9, atol=1e-13)
        # Envelope theorem: the nested gradient is the gradient of C~(L).
        chk = check_gradient(lambda X: solve_inner(game, X).cost, L, inner.grad, rtol=1e-6)
        assert chk.passed, chk.relative_error
        # K(L) minimizes C(., L): any stabilizing perturbation costs more.
        K2, _ = random_stabilizing_pair(game, rng, center=(inner.K, L), radius=0.05)
        assert evaluate(game, K2, L).cost >= inner.cost
    assert sol.status == "solved"


def test_inner_wrong_nested_gradient_rejected(case1):
    _, L = random_stabilizing_pair(case1, 9, radius=0.2)
    inner = solve_inner(case1, L)
    bad = check_gradient(lambda X: solve_inner(case1, X).cost, L, inner.grad @ np.linalg.inv(inner.Sigma))
    assert not bad.passed


def test_inner_problem_without_stabilizing_solution(case1):
    with pytest.raises(InnerProblemError, match="no stabilizing solution"):
        solve_inner(case1, [[3.0, 0.0, 0.0]])
    with pytest.raises(InnerProblemError, match="Ru \\+ B\\^T P_L B is not positive definite"):
        solve_inner(case1, [[10.0, 10.0, 10.0]])


def test_singular_gain_matrix_is_a_clear_error(monkeypatch):
    """Regression (found by hypothesis through lqverify.strategies.games): a
    DARE solution at which R + G^T P G is singular must give
    NoStabilizingSolutionError (our message), not numpy's raw LinAlgError."""
    import scipy.linalg

    game = ZeroSumLQGame(A=[[0.5]], B=[[0.0]], C=[[1.0]], Q=[[1.0]], Ru=[[1.0]], Rv=[[1.0]])
    # At P = 1: R + G^T P G = [[1, 0], [0, -1 + 1]] is singular.
    monkeypatch.setattr(scipy.linalg, "solve_discrete_are", lambda *a, **k: np.array([[1.0]]))
    with pytest.raises(NoStabilizingSolutionError, match="singular"):
        solve_gare(game)


def test_no_stabilizing_solution_is_a_linalg_error_as_in_scipy_and_control(case1):
    """Code written against scipy.linalg.solve_discrete_are / control.dare
    catches numpy.linalg.LinAlgError; ours is one (and still an
    ArithmeticError, which the CLI reports as exit 1, not as bad input)."""
    from lqverify.cli import _exit_code

    game = ZeroSumLQGame(A=[[1.5]], B=[[0.0]], C=[[0.0]], Q=[[1.0]], Ru=[[1.0]], Rv=[[1.0]])
    with pytest.raises(np.linalg.LinAlgError) as info:
        solve_gare(game)  # (A, B) not stabilizable
    assert isinstance(info.value, NoStabilizingSolutionError)
    assert isinstance(info.value, ArithmeticError) and _exit_code(info.value) == 1
    with pytest.raises(np.linalg.LinAlgError):
        solve_inner(case1, [[3.0, 0.0, 0.0]])


# --- The cross-check's own contract -------------------------------------------
#
# ``cross_check.converged`` means "a stabilizing fixed point": residual at
# most NON_SOLUTION_RESIDUAL (inclusive), finite, and rho(A - G K) < 1
# (strict).  Its failure branches are reached by replacing the solver it
# calls; the verdict is then decided on the replaced numbers alone.

def test_cross_check_reports_what_it_ran():
    from lqverify.riccati import gare as gare_mod

    game = paper_case(1)
    sol = solve_gare(game, cross_check=True, max_newton=40)
    cc = sol.cross_check
    assert cc.method == "Newton on the GARE from the LQR solution of (A, B, Q, Ru)"
    # The LQR start is not P*, so Newton takes steps, within its cap.
    assert isinstance(cc.iterations, int) and 1 <= cc.iterations <= 40
    assert cc.converged and cc.residual <= gare_mod.NON_SOLUTION_RESIDUAL
    assert np.isfinite(cc.relative_difference)


def test_cross_check_failure_branches(monkeypatch):
    import scipy.linalg

    from lqverify.riccati import gare as gare_mod

    game = paper_case(1)
    P = solve_gare(game).P
    method = "Newton on the GARE from the LQR solution of (A, B, Q, Ru)"

    def raising(*args, **kwargs):
        raise np.linalg.LinAlgError("no LQR solution")

    with monkeypatch.context() as m:
        m.setattr(scipy.linalg, "solve_discrete_are", raising)
        cc = gare_mod._cross_check(game, P, max_iter=10)
    assert (cc.method, cc.converged, cc.iterations) == (method, False, 0)
    assert cc.residual == float("inf") and cc.relative_difference == float("inf")

    calls = []

    def polish(returned_res):
        def fake(A, G, Q, R, P0, *, max_iter, residual):
            calls.append((max_iter, residual))
            return P, returned_res, 7
        return fake

    bound = gare_mod.NON_SOLUTION_RESIDUAL
    for res, rho, ok in [(bound, 0.5, True), (bound * 1.01, 0.5, False),
                         (float("inf"), 0.5, False), (float("nan"), 0.5, False),
                         (0.0, 1.0, False), (0.0, 1.0 - 1e-12, True)]:
        with monkeypatch.context() as m:
            m.setattr(gare_mod, "newton_polish", polish(res))
            m.setattr(gare_mod, "_spectral_radius", lambda M, rho=rho: rho)
            cc = gare_mod._cross_check(game, P, max_iter=10)
        assert cc.converged is ok, (res, rho)
        assert cc.iterations == 7 and cc.method == method
        assert cc.relative_difference == 0.0
    # The start's residual is not known, so Newton must not stop on it.
    assert calls and all(c == (10, float("inf")) for c in calls)
