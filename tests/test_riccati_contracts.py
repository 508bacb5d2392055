"""The Riccati layer's code contracts (lqverify.riccati.dare, .stein): the
input types converted, the n = 0 case, errors that say why, warnings not
leaked, the options passed on to the fallback, and the doubling's step cap
and stopping rule at its boundaries (issue 14: mutants no test killed)."""

import warnings
from fractions import Fraction

import numpy as np
import pytest

from lqverify.errors import NoStabilizingSolutionError
from lqverify.riccati import dare
from lqverify.riccati.dare import dare_residual, newton_polish, solve_dare
from lqverify.stein import SteinSolver

# The docstring example of solve_dare.
A2 = np.array([[1.0, 1.0], [0.0, 1.0]])
B2 = np.array([[0.0], [1.0]])


def _fractions(M):
    return np.array([[Fraction(x) for x in row] for row in np.asarray(M)], dtype=object)


# -- input types -----------------------------------------------------------------


@pytest.mark.parametrize("kind", ["fraction ndarray", "int nested list"])
def test_solve_dare_converts_Q_and_R_to_float(kind):
    """solve_dare takes Q and R through np.asarray(., dtype=float): an
    object array of Fractions (the certificates' exact numbers) or an
    integer nested list is the float problem, bit for bit."""
    Q, R = np.array([[2.0, 1.0], [1.0, 3.0]]), np.array([[2.0]])
    if kind == "fraction ndarray":
        Qx, Rx = _fractions(Q), _fractions(R)
    else:
        Qx, Rx = [[2, 1], [1, 3]], [[2]]
    ref = solve_dare(A2, B2, Q, R)
    for Qi, Ri in ((Qx, R), (Q, Rx)):
        sol = solve_dare(A2, B2, Qi, Ri)
        assert sol.P.dtype == np.float64 and sol.F.dtype == np.float64
        assert np.array_equal(sol.P, ref.P) and np.array_equal(sol.F, ref.F)
        assert sol.residual == ref.residual and sol.method == ref.method


@pytest.mark.parametrize("n", [2, 10])  # the Kronecker and the Cayley-Schur forms
def test_stein_solver_converts_F_and_W_to_float(n):
    """F and W given as object arrays of Fractions (or nested lists) are the
    float equations: float64 solutions equal to the float ones, and the
    same eigenvalues."""
    rng = np.random.default_rng(n)
    F = np.round(rng.standard_normal((n, n)) * 8) / 16  # dyadic: Fraction(x) is x
    F *= 0.8 / max(abs(np.linalg.eigvals(F)))
    W = np.eye(n) + 0.25 * np.ones((n, n))
    ref = SteinSolver(F)
    X, Y = ref.solve(W), ref.solve_transposed(W)
    for Fi in (_fractions(F), F.tolist()):
        s = SteinSolver(Fi)
        assert s.F.dtype == np.float64 and s.method == ref.method
        assert np.array_equal(s.eigenvalues, ref.eigenvalues)
        for Wi in (W, _fractions(W), W.tolist()):
            Xi, Yi = s.solve(Wi), s.solve_transposed(Wi)
            assert Xi.dtype == np.float64 and Yi.dtype == np.float64
            assert np.array_equal(Xi, X) and np.array_equal(Yi, Y)


def test_empty_problems():
    """n = 0: a 0 x 0 solution, no eigenvalues, spectral radius 0."""
    s = SteinSolver(np.zeros((0, 0)))
    assert s.solve(np.zeros((0, 0))).shape == (0, 0)
    assert s.solve_transposed(np.zeros((0, 0))).shape == (0, 0)
    assert s.eigenvalues.shape == (0,) and s.spectral_radius == 0.0
    sol = solve_dare(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((0, 0)), np.eye(1))
    assert sol.P.shape == (0, 0) and sol.F.shape == (1, 0) and sol.converged


# -- failures say why, and leak no warning ----------------------------------------


@pytest.mark.parametrize("case", ["0 * inf", "H overflows, A finite"])
def test_doubling_that_overflows_fails_at_that_step_without_warnings(case):
    """B = 0, so G_k = 0 and H_1 = Q + A^T Q A.  "0 * inf": A = diag(1e200,
    1), Q = 1e200 I, H_1[0, 0] = 1e200 + 1e600 overflows (and the product
    A^T (Q A) meets 0 * inf); "H overflows, A finite": A = 2 I, Q = 6e307 I,
    H_1 = 5 * 6e307 I overflows while A_1 = 4 I is finite.  Either way the
    iterate of step 1 is not finite: doubling stops there, says so, and
    its ignored floating-point errors are not leaked as RuntimeWarnings."""
    if case == "0 * inf":
        A, Q = np.diag([1e200, 1.0]), 1e200 * np.eye(2)
    else:
        A, Q = 2.0 * np.eye(2), 6e307 * np.eye(2)
    B, R = np.zeros((2, 1)), np.eye(1)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(NoStabilizingSolutionError,
                           match="doubling failed: non-finite iterate at doubling step 1$"):
            solve_dare(A, B, Q, R, method="sda")


def test_qz_non_finite_solution_is_named():
    """a = 0.99, b = 1e-100, q = 8e307, r = 1e100: P = q / (1 - a^2) + O(b^2 / r)
    ~ 4e309 is beyond the float range; QZ returns non-finite entries and
    the error says so."""
    A, B, Q, R = (np.array([[x]]) for x in (0.99, 1e-100, 8e307, 1e100))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # (the residual of the overflowing input)
        with pytest.raises(NoStabilizingSolutionError, match="QZ returned non-finite entries"):
            solve_dare(A, B, Q, R, method="qz")


def test_newton_polish_emits_no_warning():
    """A polish on ordinary data (the docstring example, from 1e-3 off the
    solution) emits no warning of any kind."""
    Q, R = np.eye(2), np.eye(1)
    P = solve_dare(A2, B2, Q, R).P
    P0 = P * (1 + 1e-3)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        P_new, res, steps = newton_polish(A2, B2, Q, R, P0, max_iter=50)
    assert steps >= 1 and res < dare_residual(A2, B2, Q, R, P0)


def test_newton_polish_stops_at_a_non_finite_closed_loop_of_large_order():
    """n = 10 (the Cayley-Schur Stein form): from P0 with P0[0, 0] = 1e-3 and
    P0[0, j] = 1.7e308, F = (R + B^T P0 B)^{-1} B^T P0 A overflows (R =
    1e-3, B = e_1, A = I), so A - B F is not finite and the Newton step is
    undefined: the polish stops there and keeps P0 (newton_polish's
    docstring), it does not raise."""
    n = 10
    A, Q, R = np.eye(n), np.eye(n), np.array([[1e-3]])
    B = np.zeros((n, 1))
    B[0, 0] = 1.0
    P0 = np.eye(n)
    P0[0, 0] = 1e-3
    P0[0, 1:] = P0[1:, 0] = 1.7e308
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # (the overflow is this input's point)
        P, res, steps = newton_polish(A, B, Q, R, P0, max_iter=5, residual=1.0)
    assert P is P0 and res == 1.0 and steps == 1


# -- options reach the fallback ----------------------------------------------------


def _rejected_by_doubling(seed):
    """A drawn DARE whose doubling answer "auto" rejects (seed 72 of this
    draw: the answer has a relative residual of 5e-5 with max_newton=0)."""
    rng = np.random.default_rng(seed)
    n, m = int(rng.integers(1, 5)), int(rng.integers(1, 3))
    A = rng.standard_normal((n, n))
    A /= max(abs(np.linalg.eigvals(A)))
    A *= rng.choice([1.0, 1.0 + 1e-9, 1.5, 3.0])
    B = rng.standard_normal((n, m)) * rng.choice([1e-8, 1e-4, 1.0])
    Q, R = np.eye(n) * rng.choice([1e-12, 1e-6, 1.0]), np.eye(m)
    if rng.random() < 0.5:
        R[-1, -1] = -rng.choice([1e-3, 1.0, 1e3])
    return A, B, Q, R


def test_max_newton_reaches_the_qz_fallback():
    """When "auto" rejects the doubling answer it runs QZ with the caller's
    options: max_newton = 0 means no Newton step there either, and the
    answer is method="qz"'s with the same max_newton."""
    A, B, Q, R = _rejected_by_doubling(72)
    qz = solve_dare(A, B, Q, R, method="qz", max_newton=0)
    # preconditions: QZ's answer is above the polishing target, so a polish
    # would run if allowed, and would change it
    assert qz.residual > dare.RESIDUAL_TARGET and qz.method == "qz" and qz.iterations == 0
    assert solve_dare(A, B, Q, R, method="qz").method == "qz+newton"
    sol = solve_dare(A, B, Q, R, max_newton=0)
    assert sol.message.startswith("doubling gave")
    assert sol.method == "qz" and sol.iterations == 0
    assert np.array_equal(sol.P, qz.P) and sol.residual == qz.residual


# -- the doubling's step cap and stopping rule -------------------------------------


def _block(alpha, h):
    """n = 5, B = 0 (so G_k = 0): A = diag(alpha I_4, 0), Q = diag(I_4, h).
    By the recurrence A_1 = A^2, H_1 = Q + A^T Q A = diag((1 + alpha^2) I_4, h);
    for alpha, h powers of two every norm below is exact."""
    A = np.zeros((5, 5))
    A[:4, :4] = alpha * np.eye(4)
    Q = np.diag([1.0, 1.0, 1.0, 1.0, h])
    return A, np.zeros((5, 1)), Q, np.eye(1)


@pytest.mark.parametrize("alpha, h, which", [(2.0, 2.0**53, "change"), (0.5, 2.0**47, "predicted")])
def test_doubling_stops_at_its_tolerance(alpha, h, which):
    """The doubling stops at the first step whose relative change
    ||H_k - H_{k-1}||_F / ||H_k||_F is at most SDA_TOL, or whose predicted
    next change (change * (||A_k||_F / ||A_{k-1}||_F)^2) is: "at most", as
    property_tests/test_lemma07_dare.py's reference doubling states it.
    Exact instances where the quantity equals SDA_TOL = 2^-50:
    alpha = 2, h = 2^53: ||dH|| = ||4 I_4|| = 8, ||H_1|| = 2^53 (25 * 4 is
    below its rounding), change = 2^-50; ratio = ||4 I_4|| / ||2 I_4|| = 2.
    alpha = 1/2, h = 2^47: change = (1/2) / 2^47 = 2^-48 > SDA_TOL, ratio
    = 1/2, predicted = 2^-50.  So one step, and P = H_1."""
    A, B, Q, R = _block(alpha, h)
    H1 = Q + A.T @ Q @ A
    change = np.linalg.norm(H1 - Q) / np.linalg.norm(H1)
    ratio = np.linalg.norm(A @ A) / np.linalg.norm(A)
    if which == "change":
        assert change == dare.SDA_TOL and change * ratio**2 > dare.SDA_TOL
    else:
        assert change > dare.SDA_TOL and change * ratio**2 == dare.SDA_TOL
    sol = solve_dare(A, B, Q, R, method="sda", max_newton=0)
    assert sol.method == "sda" and sol.iterations == 1
    assert np.array_equal(sol.P, H1)


@pytest.mark.parametrize("indefinite", [False, True])
def test_doubling_takes_at_most_SDA_MAX_ITER_steps(monkeypatch, indefinite):
    """SDA_MAX_ITER is the number of doubling steps tried: a DARE that
    doubling solves in k steps is solved with the cap at k (the same P),
    and not with the cap at k - 1 (the message names the cap)."""
    rng = np.random.default_rng(3)
    A = rng.standard_normal((3, 3))
    A *= 1.05 / max(abs(np.linalg.eigvals(A)))
    B, Q, R = rng.standard_normal((3, 2)), np.eye(3), np.eye(2)
    if indefinite:
        B[:, -1] *= 0.05
        R[-1, -1] = -1.0
    ref = solve_dare(A, B, Q, R, method="sda", max_newton=0)
    k = ref.iterations
    assert ref.method == "sda" and k >= 2
    monkeypatch.setattr(dare, "SDA_MAX_ITER", k)
    sol = solve_dare(A, B, Q, R, method="sda", max_newton=0)
    assert sol.iterations == k and np.array_equal(sol.P, ref.P)
    monkeypatch.setattr(dare, "SDA_MAX_ITER", k - 1)
    with pytest.raises(NoStabilizingSolutionError, match=f"did not converge in {k - 1} steps"):
        solve_dare(A, B, Q, R, method="sda", max_newton=0)
    # the boundary case k = 1 (test_doubling_stops_at_its_tolerance's instance)
    A, B, Q, R = _block(0.5, 2.0**47)
    monkeypatch.setattr(dare, "SDA_MAX_ITER", 1)
    assert solve_dare(A, B, Q, R, method="sda", max_newton=0).iterations == 1
    monkeypatch.setattr(dare, "SDA_MAX_ITER", 0)
    with pytest.raises(NoStabilizingSolutionError, match="did not converge in 0 steps"):
        solve_dare(A, B, Q, R, method="sda", max_newton=0)


# -- the Newton polish's change rule -------------------------------------------------


def test_newton_polish_stops_when_a_step_no_longer_changes_P():
    """B = 0: F = 0 whatever P is, so every Newton step returns the same
    Stein solution S.  From P0 = 2 S the polish keeps S at step 1 (its
    residual is lower); at step 2 the step returns S again, a relative
    change of 0, and the polish stops (newton_polish's docstring) -- unless
    step 1 already reached a residual of at most eps.  So 2 steps exactly
    when dare_residual(S) > eps (seeds 5 and 10 of these twelve draws), 1
    otherwise, and P = S."""
    eps = float(np.finfo(float).eps)
    seen = set()
    for seed in range(12):
        rng = np.random.default_rng(seed)
        A = rng.standard_normal((3, 3))
        A *= 0.95 / max(abs(np.linalg.eigvals(A)))
        M = rng.standard_normal((3, 3))
        Q, B, R = M @ M.T + np.eye(3), np.zeros((3, 1)), np.eye(1)
        S = dare.newton_step(A, B, Q, R, Q)[0]
        assert np.array_equal(dare.newton_step(A, B, Q, R, 2.0 * S)[0], S)  # P-independent
        res_S = dare_residual(A, B, Q, R, S)
        P, res, steps = newton_polish(A, B, Q, R, 2.0 * S, max_iter=50)
        assert np.array_equal(P, S) and res == res_S
        assert steps == (2 if res_S > eps else 1), (seed, res_S / eps, steps)
        seen.add(steps)
    assert seen == {1, 2}  # both branches are met in these draws
