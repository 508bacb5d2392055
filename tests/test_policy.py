"""Policy evaluation: Lyapunov solutions, cost, Lemma 3 gradients."""

import numpy as np
import pytest

from lqverify import InvalidOptionError, InvalidPolicyError, NotStabilizingError, cost, evaluate, is_stabilizing
from lqverify.generators import random_game, random_stabilizing_pair
from lqverify.gradcheck import check_gradient
from lqverify.policy import W_matrix, closed_loop

# Lemma 3 (lemma:policy_grad) is checked against central differences of C(K, L).
# With step eps^(1/3) the difference error is ~eps^(2/3) ~ 4e-11 relative to the
# cost's curvature scale; 1e-6 (the bound) leaves wide room for
# conditioning while a wrong formula misses it by orders of magnitude.
GRAD_RTOL = 1e-6


def _lemma3_errors(game, K, L):
    ev = evaluate(game, K, L)
    ck = check_gradient(lambda X: cost(game, X, L), K, ev.grad_K, rtol=GRAD_RTOL)
    cl = check_gradient(lambda X: cost(game, K, X), L, ev.grad_L, rtol=GRAD_RTOL)
    return ck, cl


def _pairs_for(game, seed, n=3):
    rng = np.random.default_rng(seed)
    return [random_stabilizing_pair(game, rng, radius=0.3) for _ in range(n)]


@pytest.mark.parametrize("which", ["case1", "case2"])
def test_lemma3_gradients_on_paper_cases(request, which):
    game = request.getfixturevalue(which)
    for K, L in _pairs_for(game, seed=7):
        ck, cl = _lemma3_errors(game, K, L)
        assert ck.passed and cl.passed, (ck.relative_error, cl.relative_error)


@pytest.mark.parametrize("seed, d, m1, m2", [(0, 2, 1, 1), (1, 4, 2, 1), (2, 5, 2, 3), (3, 8, 3, 2)])
def test_lemma3_gradients_on_random_games(seed, d, m1, m2):
    game, _ = random_game(seed, d=d, m1=m1, m2=m2)
    for K, L in _pairs_for(game, seed=seed + 100, n=2):
        ck, cl = _lemma3_errors(game, K, L)
        assert ck.passed and cl.passed, (ck.relative_error, cl.relative_error)


def test_wrong_gradients_are_rejected(case1):
    """The same helper must reject a gradient with a wrong sign, a missing
    Sigma factor, or player 1's formula with A in place of A - C L."""
    K, L = _pairs_for(case1, seed=3, n=1)[0]
    ev = evaluate(case1, K, L)
    f_K = lambda X: cost(case1, X, L)  # noqa: E731
    f_L = lambda X: cost(case1, K, X)  # noqa: E731
    wrong = {
        "sign of grad_L": (f_L, L, -ev.grad_L),
        "no Sigma factor": (f_K, K, 2 * ev.E),
        "factor 1 not 2": (f_K, K, ev.E @ ev.Sigma),
        "A instead of A - CL": (
            f_K, K,
            2 * ((case1.Ru + case1.B.T @ ev.P @ case1.B) @ K - case1.B.T @ ev.P @ case1.A) @ ev.Sigma,
        ),
    }
    for name, (f, X, G) in wrong.items():
        res = check_gradient(f, X, G, rtol=GRAD_RTOL)
        assert not res.passed, name
        assert res.relative_error > 1e3 * GRAD_RTOL, name


def test_lyapunov_solutions_and_cost(case1, sol1):
    K, L = _pairs_for(case1, seed=5, n=1)[0]
    ev = evaluate(case1, K, L)
    A_cl = closed_loop(case1, K, L)
    Q_KL = case1.Q + K.T @ case1.Ru @ K - L.T @ case1.Rv @ L
    np.testing.assert_allclose(ev.P, Q_KL + A_cl.T @ ev.P @ A_cl, rtol=0, atol=1e-13 * np.linalg.norm(ev.P))
    np.testing.assert_allclose(ev.Sigma, case1.Sigma0 + A_cl @ ev.Sigma @ A_cl.T, rtol=0,
                               atol=1e-13 * np.linalg.norm(ev.Sigma))
    # tr(P Sigma0) = tr(Q_KL Sigma): the two Lyapunov solutions are dual.
    assert ev.cost == pytest.approx(np.trace(Q_KL @ ev.Sigma), rel=1e-12)
    # The truncated series sum_t x_t^T Q_KL x_t converges to C(K, L).
    S, M = np.zeros((3, 3)), case1.Sigma0.copy()
    for _ in range(4000):
        S += M
        M = A_cl @ M @ A_cl.T
    assert np.trace(Q_KL @ S) == pytest.approx(ev.cost, rel=1e-9)
    assert cost(case1, K, L) == pytest.approx(ev.cost, rel=1e-14)
    assert ev.residual < 1e-14
    # At the NE: P_{K*,L*} = P*, C(K*, L*) = value, gradients vanish.
    ev_star = evaluate(case1, sol1.K, sol1.L)
    np.testing.assert_allclose(ev_star.P, sol1.P, rtol=1e-12)
    assert np.linalg.norm(ev_star.grad_K) < 1e-12 and np.linalg.norm(ev_star.grad_L) < 1e-12


def test_large_game_lyapunov_residual():
    game, sol = random_game(11, d=30, m1=3, m2=2)
    K, L = random_stabilizing_pair(game, 12, radius=0.05)
    assert evaluate(game, K, L).residual < 1e-13


def test_not_stabilizing_is_an_error(case1):
    K = np.zeros((1, 3))
    L = np.array([[-40.0, 0.0, 0.0]])
    assert not is_stabilizing(case1, K, L)
    with pytest.raises(NotStabilizingError, match=r"not stabilizing: rho\(A - B K - C L\) = ") as info:
        evaluate(case1, K, L)
    assert info.value.spectral_radius >= 1
    with pytest.raises(ArithmeticError):
        cost(case1, K, L)
    assert cost(case1, K, L, unstable="inf") == float("inf")


def test_policy_validation(case1, sol1):
    with pytest.raises(InvalidPolicyError, match=r"Incompatible dimensions of K matrix; expected \(1, 3\) but found \(3, 1\)"):
        evaluate(case1, np.zeros((3, 1)), np.zeros((1, 3)))
    with pytest.raises(InvalidPolicyError, match=r"L has a non-finite entry: L\[0, 2\] = nan"):
        evaluate(case1, np.zeros((1, 3)), [[0.0, 0.0, np.nan]])
    with pytest.raises(ValueError, match="non-numeric"):
        evaluate(case1, [["a", 0, 0]], np.zeros((1, 3)))
    # A flat vector is accepted when m = 1.
    assert evaluate(case1, sol1.K.ravel(), sol1.L.ravel()).K.shape == (1, 3)


def test_W_matrix_matches_definition(case1, sol1):
    W = W_matrix(case1, sol1.P)
    P, B, C = sol1.P, case1.B, case1.C
    expected = case1.Rv - C.T @ (P - P @ B @ np.linalg.inv(case1.Ru + B.T @ P @ B) @ B.T @ P) @ C
    np.testing.assert_allclose(W, expected, rtol=1e-14)


def test_five_point_stencil_where_the_three_point_one_is_too_coarse():
    # f = exp(a x): at a = 50 the three-point stencil's truncation error
    # a^2 h^2 / 6 ~ 1e-8 relative; the five-point one's a^4 h^4 / 30 is
    # ~1e-16 at the same step, and the adaptive rule finds such a step.
    f = lambda X: float(np.exp(50.0 * X[0, 0]))
    X = np.array([[0.1]])
    G = np.array([[50.0 * np.exp(5.0)]])
    h = float(np.finfo(float).eps ** (1 / 3))
    e2 = check_gradient(f, X, G, order=2).relative_error
    e4 = check_gradient(f, X, G, order=4, step=h).relative_error
    ea = check_gradient(f, X, G, order=4, step="adaptive").relative_error
    assert 1e-9 < e2 < 1e-7 and e4 < 1e-10 and ea < 1e-10, (e2, e4, ea)
    with pytest.raises(InvalidOptionError, match="order must be 2 or 4"):
        check_gradient(f, X, G, order=3)
    with pytest.raises(InvalidOptionError, match="'adaptive'"):
        check_gradient(f, X, G, order=2, step="adaptive")


def test_adaptive_step_handles_noise_and_a_small_domain():
    # A function computed to ~1e-12 relative (like a cost from a Stein
    # solve) with a small gradient: the noise over a 6e-6 step swamps it,
    # the adaptive rule picks a larger step.  And a domain |x| < 1e-3 that
    # the largest adaptive steps leave: those are skipped.
    rng = np.random.default_rng(0)
    noisy = lambda X: 1e3 + 0.01 * X[0, 0] ** 2 + 1e-9 * rng.uniform(-1, 1)
    X, G = np.array([[1.0]]), np.array([[0.02]])
    assert check_gradient(noisy, X, G, order=2, rtol=1e-3).relative_error > 1e-3
    assert check_gradient(noisy, X, G, order=4, step="adaptive", rtol=1e-3).passed

    def small_domain(X):
        if abs(X[0, 0]) >= 1e-3:
            raise ValueError("outside the domain")
        return float(np.sin(X[0, 0]))
    chk = check_gradient(small_domain, np.zeros((1, 1)), np.ones((1, 1)), order=4, step="adaptive")
    assert chk.relative_error < 1e-10, chk.relative_error


def _near_minus_one_loop(d, seed, *, gap=1e-13, coupling=3.0):
    """A stable closed loop with one eigenvalue ``-1 + gap`` and the rest in
    ``(-0.9, 0.9)``: upper triangular (its eigenvalues are its diagonal,
    exactly) and far from normal (off-diagonal entries of size ``coupling /
    sqrt(d)``); its Stein equation has condition number above 1e10 (issue 27)."""
    rng = np.random.default_rng(seed)
    A = np.triu(coupling * rng.standard_normal((d, d)) / np.sqrt(d), 1)
    A[np.diag_indices(d)] = np.r_[-1.0 + gap, rng.uniform(-0.9, 0.9, d - 1)]
    return A


def _relative(R, *terms):
    return np.linalg.norm(R) / sum(np.linalg.norm(t) for t in terms)


@pytest.mark.parametrize("d, seed", [(10, 2), (12, 0), (16, 1), (20, 2), (30, 0), (30, 4)])
def test_evaluate_where_the_stein_route_fails(d, seed):
    """Eigenvalue within 1e-12 of -1 and condition >= 1e10: the Cayley transform
    ``(F + I)^-1`` of the primary route misses by far there (a residual of
    1e-4 to 0.9, checked below); evaluate() returns P and Sigma whose
    residuals, recomputed here from their definitions, are at rounding."""
    from lqverify import ZeroSumLQGame
    from lqverify.stein import SteinSolver

    A = _near_minus_one_loop(d, seed)
    assert max(abs(np.linalg.eigvals(A))) < 1
    game = ZeroSumLQGame(A=A, B=np.ones((d, 1)), C=0.1 * np.ones((d, 1)), Q=np.eye(d), Ru=1.0,
                         Rv=10.0)
    ev = evaluate(game, np.zeros((1, d)), np.zeros((1, d)))
    P, S, I = ev.P, ev.Sigma, np.eye(d)
    res_P = _relative(A.T @ P @ A + I - P, A.T @ P @ A, I, P)
    res_S = _relative(A @ S @ A.T + I - S, A @ S @ A.T, I, S)
    assert res_P <= 1e-12 and res_S <= 1e-12, (res_P, res_S)
    assert ev.cost == pytest.approx(np.trace(P)) and np.isfinite(ev.cost)
    # ||P|| >= 1e10 ||Q||: the Stein operator's inverse has norm >= 1e10 (its
    # own norm is 1 + ||A||^2), so its condition number is >= 1e10; P >= Q = I
    # up to rounding relative to ||P||
    lam = np.linalg.eigvalsh(P)
    assert lam[-1] >= 1e10 and lam[0] >= -1e-12 * lam[-1]
    # Broken twin: the primary route alone raises or misses by far on these loops.
    try:
        X = SteinSolver(A).solve_transposed(I)
        bad = _relative(A.T @ X @ A + I - X, A.T @ X @ A, I, X)
    except np.linalg.LinAlgError:
        bad = np.inf
    assert bad > 1e-8 or not np.isfinite(bad), bad


def test_evaluate_when_the_stein_solver_raises_on_a_stable_loop(monkeypatch, case1, sol1):
    """The crash of issue 27 (LinAlgError from the Stein solver on a stable
    closed loop, then ``assert stein is not None``): now the Smith iteration."""
    import lqverify.policy as policy

    expected = evaluate(case1, sol1.K, sol1.L)

    def broken(F):
        raise np.linalg.LinAlgError("the Stein equation is singular")

    monkeypatch.setattr(policy, "SteinSolver", broken)
    ev = evaluate(case1, sol1.K, sol1.L)
    assert np.allclose(ev.P, expected.P, rtol=1e-12) and ev.residual <= 1e-13
    assert ev.cost == pytest.approx(expected.cost, rel=1e-13)


def test_evaluate_refuses_a_loop_stable_only_to_rounding():
    from lqverify import ZeroSumLQGame

    A = np.array([[-1.0 + 1e-17, 0.0], [0.0, 0.5]])   # rounds to -1: not stable
    game = ZeroSumLQGame(A=A, B=np.ones((2, 1)), C=np.ones((2, 1)), Q=np.eye(2), Ru=1.0,
                         Rv=10.0)
    with pytest.raises(NotStabilizingError):
        evaluate(game, np.zeros((1, 2)), np.zeros((1, 2)))
