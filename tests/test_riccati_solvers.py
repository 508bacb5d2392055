"""The equation solvers of ``lqverify.riccati``: Stein, DARE (doubling and
its QZ fallback), both best responses.  Each is checked against the
equation it solves (residuals computed here from the definition), against
an independent solver (scipy), and with a deliberately broken input or
variant that the same check rejects."""

import numpy as np
import pytest
import scipy.linalg

from lqverify import ZeroSumLQGame, evaluate, paper_case, solve_gare
from lqverify._darex import CASES
from lqverify.errors import InvalidGameError, InvalidOptionError, NoStabilizingSolutionError
from lqverify.generators import random_game
from lqverify.gradcheck import check_gradient
from lqverify.riccati import (
    SteinSolver,
    best_response_K,
    best_response_L,
    dare,
    dare_residual,
    solve_dare,
)
from lqverify.riccati.dare import newton_polish

EPS = np.finfo(float).eps


def _stein_res(F, W, X):
    R = F @ X @ F.T + W - X
    return np.linalg.norm(R) / (np.linalg.norm(F @ X @ F.T) + np.linalg.norm(W) + np.linalg.norm(X))


@pytest.mark.parametrize("n", [1, 4, 9, 10, 40])
@pytest.mark.parametrize("radius", [0.5, 0.99, 1.7])
def test_stein_solver_both_equations(n, radius):
    rng = np.random.default_rng(n)
    F = rng.standard_normal((n, n))
    F *= radius / np.max(np.abs(np.linalg.eigvals(F)))
    W = rng.standard_normal((n, n))
    W = W @ W.T + np.eye(n)
    s = SteinSolver(F)
    assert s.method == ("kronecker" if n <= 9 else "cayley-schur")
    X, Y = s.solve(W), s.solve_transposed(W)
    # Tolerance: a backward-stable solve has residual ~ n eps; the Cayley
    # form of an unstable F loses up to cond(F + I) more.
    assert _stein_res(F, W, X) <= 1e3 * EPS
    assert _stein_res(F.T, W, Y) <= 1e3 * EPS
    np.testing.assert_allclose(X, scipy.linalg.solve_discrete_lyapunov(F, W), rtol=1e-9,
                               atol=1e-12 * np.linalg.norm(X))
    ev = np.linalg.eigvals(F)
    assert abs(s.spectral_radius - np.max(np.abs(ev))) <= 1e-10 * max(1.0, radius)
    # Every eigenvalue, not only the largest modulus (complex pairs from the
    # 2x2 blocks of the Schur form, each once with its conjugate).
    mine = np.sort_complex(np.round(s.eigenvalues, 8))
    np.testing.assert_allclose(mine, np.sort_complex(np.round(ev, 8)), rtol=0, atol=1e-7)
    if n >= 10:
        assert np.any(np.abs(ev.imag) > 1e-3)  # the draw has complex pairs to test
    if n > 1:
        # The two equations differ for a non-normal F: a solver that mixed
        # them up would fail the residual above; the check can tell them apart.
        assert _stein_res(F.T, W, X) > 1e-6


def test_stein_solver_rejects_singular_equation():
    # Eigenvalues 2 and 1/2 multiply to 1: X - F X F^T = W is singular.
    with pytest.raises(np.linalg.LinAlgError):
        SteinSolver(np.diag([2.0, 0.5]))
    with pytest.raises(np.linalg.LinAlgError):  # -1 in the Cayley form
        SteinSolver(np.diag([-1.0] + [0.1] * 10))


def _random_dare(rng, n, m, *, indefinite):
    A = rng.standard_normal((n, n))
    A *= 1.05 / np.max(np.abs(np.linalg.eigvals(A)))
    B = rng.standard_normal((n, m))
    Q = np.eye(n)
    R = np.eye(m)
    if indefinite:  # the game's R = diag(Ru, -Rv) with a small disturbance column
        B[:, -1] *= 0.05
        R[-1, -1] = -1.0
    return A, B, Q, R


@pytest.mark.parametrize("n, m", [(3, 2), (12, 3), (40, 5)])
@pytest.mark.parametrize("indefinite", [False, True])
def test_doubling_agrees_with_qz(n, m, indefinite):
    A, B, Q, R = _random_dare(np.random.default_rng(n + m), n, m, indefinite=indefinite)
    sda = solve_dare(A, B, Q, R, method="sda")
    qz = solve_dare(A, B, Q, R, method="qz")
    assert sda.method == "sda" and qz.method.startswith("qz")
    assert sda.converged and qz.converged
    assert dare_residual(A, B, Q, R, sda.P) <= 1e-13
    assert abs(sda.residual - dare_residual(A, B, Q, R, sda.P)) <= 1e-16
    np.testing.assert_allclose(sda.P, qz.P, rtol=1e-10, atol=1e-10 * np.linalg.norm(qz.P))
    np.testing.assert_allclose(sda.A_cl, A - B @ sda.F, rtol=0, atol=1e-14 * np.linalg.norm(A))
    assert sda.spectral_radius == pytest.approx(np.max(np.abs(np.linalg.eigvals(sda.A_cl))))
    # Broken input: the residual check rejects a perturbed solution.
    assert dare_residual(A, B, Q, R, sda.P * (1 + 1e-8)) > 1e-10


def test_fallbacks_are_named():
    A, B, Q, R = _random_dare(np.random.default_rng(0), 6, 2, indefinite=False)
    # R singular: doubling needs R^{-1}; QZ does not.
    sol = solve_dare(np.array([[2.0, -1.0], [1.0, 0.0]]), np.array([[1.0], [0.0]]),
                     np.array([[0.0, 0.0], [0.0, 1.0]]), np.array([[0.0]]))
    assert sol.method.startswith("qz") and "R is singular" in sol.message
    with pytest.raises(NoStabilizingSolutionError, match="R is singular"):
        solve_dare(np.eye(1) * 2, np.ones((1, 1)), np.eye(1), np.zeros((1, 1)), method="sda")
    with pytest.raises(InvalidOptionError, match="method"):
        solve_dare(A, B, Q, R, method="newton")


def test_fallback_when_doubling_stagnates(monkeypatch):
    A, B, Q, R = _random_dare(np.random.default_rng(1), 6, 2, indefinite=True)
    monkeypatch.setattr(dare, "SDA_MAX_ITER", 1)
    sol = solve_dare(A, B, Q, R)
    assert sol.method.startswith("qz") and "did not converge" in sol.message
    assert sol.residual <= 1e-13


def test_fallback_on_singular_I_plus_GH():
    # G = B Ru^-1 B^T - C Rv^-1 C^T = -1 and H0 = Q = 1: I + G H = 0.
    game = ZeroSumLQGame(A=[[0.5]], B=[[0.0]], C=[[1.0]], Q=[[1.0]], Ru=[[1.0]], Rv=[[1.0]])
    with pytest.raises(NoStabilizingSolutionError, match="singular"):
        solve_dare(game.A, np.hstack([game.B, game.C]), game.Q, np.diag([1.0, -1.0]),
                   method="sda")


def test_newton_polish_repairs_a_perturbed_solution():
    game, _ = random_game(2, d=8, m1=2, m2=1)
    A, B, Q = game.A, np.hstack([game.B, game.C]), game.Q
    R = scipy.linalg.block_diag(game.Ru, -game.Rv)
    P = solve_dare(A, B, Q, R).P
    P_bad = P + 1e-6 * np.linalg.norm(P) * np.eye(8)
    P_new, res, steps = newton_polish(A, B, Q, R, P_bad, max_iter=20)
    assert dare_residual(A, B, Q, R, P_bad) > 1e-8 and res <= 1e-14 and 1 <= steps <= 20
    np.testing.assert_allclose(P_new, P, rtol=1e-11, atol=1e-11 * np.linalg.norm(P))


def _disturbance(a, b, q, r):
    P = solve_dare(a, b, q, r).P
    c = np.ones((a.shape[0], 1))
    return c * (0.1 / np.sqrt((c.T @ P @ c).item()))


@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
def test_scipy_darex_cases(case):
    """scipy's own DARE test cases, including the ill-conditioned ones
    (darex 12-14) where scipy's test allows residuals of 2e-2, 2e-4, 1.5e-6:
    every one is solved to relative residual <= 1e-12 and stabilizing; as
    games (C = 0 and a small disturbance) where Q and R are positive
    definite, as the C = 0 game where Q is only semidefinite, otherwise by
    the DARE layer."""
    name, a, b, q, r, _ = case
    a, b, q, r = (np.asarray(x, dtype=float) for x in (a, b, q, r))
    sol = solve_dare(a, b, q, r)
    assert sol.converged and sol.residual <= 1e-12, (sol.method, sol.residual)
    assert dare_residual(a, b, q, r, sol.P) <= 1e-12
    try:  # a game only when the game's validator accepts Q (>= 0) and R (> 0)
        lqr = ZeroSumLQGame(A=a, B=b, C=np.zeros((a.shape[0], 1)), Q=q, Ru=r, Rv=np.eye(1))
    except InvalidGameError:
        return
    if not lqr.Q_positive_definite:
        # Singular Q (darex 1, 8, 11, 14): the game without disturbance is
        # the DARE; it is solved, and P* > 0 (Assumption 1 (i)) is decided
        # honestly from the solution, not assumed.
        gs = solve_gare(lqr)
        assert gs.riccati_residual <= 1e-12, gs.message
        np.testing.assert_allclose(gs.P, sol.P, rtol=1e-9, atol=1e-9 * np.linalg.norm(sol.P))
        assert (gs.status == "solved") == (gs.assumption.P_min_eig > 0), gs.message
        return
    for C in (np.zeros((a.shape[0], 1)), _disturbance(a, b, q, r)):
        game = ZeroSumLQGame(A=a, B=b, C=C, Q=q, Ru=r, Rv=np.eye(1), name=name)
        gs = solve_gare(game)
        assert gs.status == "solved" and gs.riccati_residual <= 1e-12, gs.message
        assert gs.method in ("sda", "sda+newton", "qz", "qz+newton")


def test_best_response_L_is_player_2s_best_response():
    game, sol = random_game(3, d=6, m1=2, m2=2)
    K = sol.K + 0.05 * np.random.default_rng(0).standard_normal(sol.K.shape)
    br = best_response_L(game, K)
    assert br.responder == 2 and br.method.startswith("sda")
    # P is P_{K, L(K)} by policy evaluation, and L(K) is the formula's.
    ev = evaluate(game, K, br.L)
    np.testing.assert_allclose(ev.P, br.P, rtol=1e-11, atol=0)
    W = game.Rv - game.C.T @ br.P @ game.C
    np.testing.assert_allclose(br.L, -np.linalg.solve(W, game.C.T @ br.P @ (game.A - game.B @ K)),
                               rtol=1e-10, atol=1e-12)
    # Stationary in L (grad_L C = 0) and a maximum: perturbations lower the cost.
    assert np.linalg.norm(ev.grad_L) <= 1e-9 * np.linalg.norm(ev.P)
    rng = np.random.default_rng(1)
    for _ in range(5):
        D = rng.standard_normal(br.L.shape)
        assert evaluate(game, K, br.L + 1e-3 * D).cost < br.cost
    # Broken input: a perturbed L is not stationary, and the check says so.
    assert np.linalg.norm(evaluate(game, K, br.L + 1e-3).grad_L) > 1e-6
    # At K* the best response is L* and the cost is the value.
    at_ne = best_response_L(game, sol.K)
    np.testing.assert_allclose(at_ne.L, sol.L, rtol=1e-9, atol=1e-11)
    assert at_ne.cost == pytest.approx(sol.value, rel=1e-12)


def test_best_response_L_gradient_is_the_nested_gradient_in_K():
    game, sol = random_game(4, d=4, m1=2, m2=1)
    K = sol.K + 0.1
    br = best_response_L(game, K)
    chk = check_gradient(lambda X: best_response_L(game, X).cost, K, br.grad, rtol=1e-6)
    assert chk.passed, chk.relative_error
    bad = check_gradient(lambda X: best_response_L(game, X).cost, K, br.grad * 1.01, rtol=1e-6)
    assert not bad.passed


def test_best_response_L_refuses_unbounded_player_2():
    g = paper_case(1)
    K = solve_gare(g).K
    with pytest.raises(NoStabilizingSolutionError):
        best_response_L(g.replace(Rv=1e-4 * g.Rv), K)


def test_best_response_K_lazy_parts_match_policy_evaluation():
    game, sol = random_game(5, d=12, m1=2, m2=2)
    L = 0.5 * sol.L
    br = best_response_K(game, L)
    assert br.responder == 1 and br.method.startswith("sda")
    np.testing.assert_allclose(br.Sigma, evaluate(game, br.K, L).Sigma, rtol=1e-11, atol=0)
    ev = evaluate(game, br.K, L)
    np.testing.assert_allclose(br.evaluation.P, ev.P, rtol=1e-11, atol=0)
    np.testing.assert_allclose(br.evaluation.grad_L, ev.grad_L, rtol=1e-9,
                               atol=1e-12 * np.linalg.norm(ev.grad_L))
    np.testing.assert_allclose(br.grad, ev.grad_L, rtol=1e-9,
                               atol=1e-12 * np.linalg.norm(ev.grad_L))
    qz = best_response_K(game, L, method="qz")
    assert qz.method.startswith("qz")
    np.testing.assert_allclose(qz.P, br.P, rtol=1e-10, atol=0)


def test_best_response_L_needs_a_stabilizing_K():
    """Against a K with rho(A - B K) >= 1, v = 0 already gives an infinite
    cost: no best response exists (the Riccati solution that stabilizes
    A - B K - C L is not the supremum), and the message says so."""
    game = paper_case(1)
    K = np.array([[5.0, 5.0, 5.0]])
    assert np.max(np.abs(np.linalg.eigvals(game.A - game.B @ K))) > 1
    with pytest.raises(NoStabilizingSolutionError, match=r"does not stabilize A - B K \(rho = 3.79"):
        best_response_L(game, K)
