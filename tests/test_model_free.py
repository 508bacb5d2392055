"""The model-free (zeroth-order) algorithms of the paper's ``sec:append_alg``
(``alg:est_grad_corre``, ``alg:model_free_inner_NPG``,
``alg:model_free_outer_NPG``) on Case 1 of Section 6.

Every random quantity is drawn from a fixed seed, so each test is
deterministic; the tolerances are statistical bounds (a few standard errors,
estimated from the data or measured over many seeds) and each says where it
comes from.  The numbers quoted in the comments were measured with the
module's defaults; see docs/model_free.md.
"""

import inspect
import re
import warnings

import numpy as np
import pytest

from lqverify import InvalidOptionError, NotStabilizingError, cost, evaluate, solve_inner
from lqverify.algorithms import model_free as mf
from lqverify.algorithms import run_inner
from lqverify.algorithms.model_free import (
    estimate_gradient_K,
    estimate_nested_gradient_L,
    model_free_inner,
    model_free_nested,
    sample_initial_states,
    simulate,
)
from lqverify.algorithms.records import HISTORY_FIELDS
from lqverify.generators import random_game, random_initial_pair
from lqverify.policy import closed_loop, is_stabilizing

# A configuration small enough for tests of bookkeeping (seeding, options,
# projection), where accuracy is not the point.
SMALL = dict(iterations=2, n_samples=10, inner_n_samples=40, n_initial_states=5)


def _offset_K(sol):
    """A stabilizing K away from K* (rho(A - B K - C L*) = 0.91) with a
    gradient of norm 0.48, so relative errors are meaningful."""
    return sol.K + np.array([[0.0, 0.3, -0.2]])


# ---------------------------------------------------------------------------
# simulate
# ---------------------------------------------------------------------------


def _batch_means(game, K, L, horizon, n_batches, batch, seed):
    """Costs and Sigma estimates of independent batches (same seed stream)."""
    rng = np.random.default_rng(seed)
    out = [simulate(game, K, L, x0=sample_initial_states(game, batch, seed=rng), horizon=horizon)
           for _ in range(n_batches)]
    return np.array([c for c, _ in out]), np.array([S for _, S in out])


@pytest.mark.parametrize("horizon, batch", [(10, 250), (50, 500), (200, 1000)])
def test_simulate_is_unbiased_for_the_truncated_cost(case1, sol1, horizon, batch):
    """E[sum_{t<R} c_t] = tr((P - (A_cl^R)^T P A_cl^R) Sigma0) and
    E[sum_{t<R} x_t x_t^T] = Sigma - A_cl^R Sigma (A_cl^R)^T (simulate's
    docstring), for growing horizon and batch."""
    K, L = _offset_K(sol1), sol1.L
    ev = evaluate(case1, K, L)
    AR = np.linalg.matrix_power(ev.A_cl, horizon)
    expected_cost = float(np.trace((ev.P - AR.T @ ev.P @ AR) @ case1.Sigma0))
    expected_Sigma = ev.Sigma - AR @ ev.Sigma @ AR.T
    costs, Sigmas = _batch_means(case1, K, L, horizon, 40, batch, seed=horizon)
    # 40 independent batch means: their standard error is std / sqrt(40);
    # 4 standard errors bound a Gaussian deviation with probability 1 - 6e-5.
    se = costs.std(ddof=1) / np.sqrt(len(costs))
    assert abs(costs.mean() - expected_cost) <= 4 * se
    se_S = Sigmas.std(axis=0, ddof=1) / np.sqrt(len(Sigmas))
    assert np.all(np.abs(Sigmas.mean(axis=0) - expected_Sigma) <= 4 * se_S)


def test_simulate_converges_to_the_cost(case1, sol1):
    """As R grows the truncation bias tr((A_cl^R)^T P A_cl^R Sigma0) vanishes
    (like rho^{2R}, rho = 0.91) and as the batch grows the standard error
    does, so the estimate converges to C(K, L) = tr(P Sigma0)."""
    K, L = _offset_K(sol1), sol1.L
    ev = evaluate(case1, K, L)
    C = ev.cost
    errors, ses, biases = [], [], []
    for horizon, batch in [(10, 100), (30, 1000), (100, 10000)]:
        costs, _ = _batch_means(case1, K, L, horizon, 20, batch, seed=7)
        AR = np.linalg.matrix_power(ev.A_cl, horizon)
        errors.append(abs(costs.mean() - C))
        ses.append(costs.std(ddof=1) / np.sqrt(len(costs)))
        biases.append(float(np.trace(AR.T @ ev.P @ AR @ case1.Sigma0)))
        # 4 standard errors (Gaussian tail 6e-5) plus the exact bias.
        assert errors[-1] <= 4 * ses[-1] + biases[-1]
    assert biases[0] > 0.1 * C and biases[-1] < 1e-6 * C
    # 2 * 10^5 trajectories: per-trajectory relative spread ~1.5, so 4 standard
    # errors are ~1.4 % of C; the estimate is within 2 %.
    assert errors[-1] <= 4 * ses[-1] <= 0.02 * C
    # The batch grows 100x (standard error / 10) while the longer horizon
    # widens the per-trajectory spread (measured 2.8x): net below / 2.
    assert errors[-1] < errors[0] / 10 and ses[-1] < ses[0] / 2


def test_simulate_rejects_a_shifted_sum(case1, sol1):
    """The same check fails for the sum over t = 1 .. R (as the paper's Est
    writes it): it misses tr((Q + K^T Ru K - L^T Rv L) Sigma0), here 10 % of
    C, far beyond 4 standard errors."""
    K, L = _offset_K(sol1), sol1.L
    C = cost(case1, K, L)
    A_cl = closed_loop(case1, K, L)
    rng = np.random.default_rng(3)
    shifted = []
    for _ in range(20):
        x0 = sample_initial_states(case1, 2000, seed=rng)
        shifted.append(simulate(case1, K, L, x0=x0 @ A_cl.T, horizon=200)[0])
    shifted = np.array(shifted)
    se = shifted.std(ddof=1) / np.sqrt(len(shifted))
    assert abs(shifted.mean() - C) > 4 * se


def test_simulate_single_state_is_the_quadratic_form(case1, sol1):
    """For one x0 and a long horizon the sum is x0^T P x0 (deterministic
    dynamics): agreement to rho^{2R} ~ 1e-23 relative, checked at 1e-9."""
    x0 = np.array([0.1, -0.2, 0.3])
    c, S = simulate(case1, sol1.K, sol1.L, x0=x0, horizon=500)
    ev = evaluate(case1, sol1.K, sol1.L)
    assert c == pytest.approx(float(x0 @ ev.P @ x0), rel=1e-9)
    assert np.allclose(S, S.T) and np.all(np.linalg.eigvalsh(S) >= 0)


def test_initial_states_have_second_moment_sigma0(case1):
    """E[x0 x0^T] = Sigma0 = 0.03 I: the empirical moment of 10^5 Gaussian
    states has entrywise standard error 0.03 * sqrt(2 / 10^5) ~ 1.3e-4; 1e-3
    is 7 of them."""
    x0 = sample_initial_states(case1, 100_000, seed=0)
    assert x0.shape == (100_000, 3)
    assert np.max(np.abs(x0.T @ x0 / len(x0) - case1.Sigma0)) <= 1e-3


# ---------------------------------------------------------------------------
# The vectorized rollout against a per-trajectory loop
# ---------------------------------------------------------------------------


def _loop_rollout(game, K, L, x0, horizon, groups):
    """The definition ``_rollout`` vectorizes, one trajectory and one step at
    a time, with the stage cost written through the inputs ``u``, ``v``
    (not through ``Q + K^T Ru K - L^T Rv L``)."""
    N, d = x0.shape
    costs, S = np.zeros(N), np.zeros((N, d, d))
    for n in range(N):
        K_n = K[n] if K.ndim == 3 else K
        L_n = L[n] if L.ndim == 3 else L
        x = x0[n]
        for _ in range(horizon):
            u, v = -K_n @ x, -L_n @ x
            costs[n] += x @ game.Q @ x + u @ game.Ru @ u - v @ game.Rv @ v
            S[n] += np.outer(x, x)
            x = game.A @ x + game.B @ u + game.C @ v
    return costs, S.reshape(groups, N // groups, d, d).sum(axis=1)


def _perturbed_pairs(seed, *, d, m1, m2, N):
    """A random game (``m1 = d`` or ``m1 + m2 = d``, so that a transposed
    gain has the right shape and only its values are wrong) and ``N``
    independent perturbations of its Nash pair."""
    game, sol = random_game(seed, d=d, m1=m1, m2=m2)
    rng = np.random.default_rng(seed)
    K = sol.K + 0.1 * rng.standard_normal((N, m1, d))
    L = sol.L + 0.1 * rng.standard_normal((N, m2, d))
    x0 = rng.standard_normal((N, d))
    return game, K, L, x0


# Per-trajectory K only, L only, both, neither (the step is then one dense
# product with A - B K - C L); groups > 1 and chunks of trajectories that
# hold several groups, split a group, or hold one trajectory, and time
# blocks that do not divide the horizon.
_SHAPES = [(3, 3, 1), (4, 2, 2)]
_GAINS = ["K", "L", "KL", "shared"]
_CHUNKS = [None, 8, 2, 1]  # trajectories per chunk (None: the default, one chunk)


@pytest.mark.parametrize("shape", _SHAPES, ids=lambda s: "d=%d,m1=%d,m2=%d" % s)
@pytest.mark.parametrize("gains", _GAINS)
@pytest.mark.parametrize("chunk", _CHUNKS, ids=lambda c: f"chunk={c}")
def test_rollout_matches_the_per_trajectory_loop(monkeypatch, shape, gains, chunk):
    """Costs and grouped ``sum x x^T`` agree with the loop.  Both add the
    same 13 stage terms (the perturbed pairs are stabilizing, rho <= 0.83,
    so no term dwarfs the sum) in a different order: they agree to a few
    ulps of the largest entry (measured 6e-16); 1e-12 leaves a factor 1000."""
    d, m1, m2 = shape
    N, groups, horizon = 12, 3, 13
    game, K, L, x0 = _perturbed_pairs(1, d=d, m1=m1, m2=m2, N=N)
    K = K if "K" in gains else K[0]
    L = L if "L" in gains else L[0]
    m = (m1 if K.ndim == 3 else 0) + (m2 if L.ndim == 3 else 0)
    if chunk is not None:
        monkeypatch.setattr(mf, "_CHUNK_FLOATS", 2 * (d + m) * chunk)
    # Blocks of 5 time steps (5, 5, 3) in chunks of ``chunk`` trajectories
    # (of 10 and 3 in the last chunk of 4 when chunk = 8).
    monkeypatch.setattr(mf, "_BLOCK_FLOATS", 5 * (d + m) * (chunk or N))
    costs, S = mf._rollout(game, K, L, x0, horizon, groups=groups)
    ref_costs, ref_S = _loop_rollout(game, K, L, x0, horizon, groups)
    assert costs.shape == (N,) and S.shape == (groups, d, d)
    assert np.max(np.abs(costs - ref_costs)) <= 1e-12 * np.max(np.abs(ref_costs))
    assert np.max(np.abs(S - ref_S)) <= 1e-12 * np.max(np.abs(ref_S))


@pytest.mark.parametrize("shape", _SHAPES, ids=lambda s: "d=%d,m1=%d,m2=%d" % s)
def test_rollout_check_rejects_a_transposed_gain(shape):
    """The comparison above can fail: with each per-trajectory gain
    transposed (``K_n^T`` for ``m1 = d``; for ``m1 + m2 = d`` the square
    stack ``[K_n; L_n]`` transposed and split again), as a wrong index order
    in the vectorized step would apply it, costs and sums differ from the
    loop's by more than 1e-3, nine orders of magnitude above the tolerance."""
    d, m1, m2 = shape
    game, K, L, x0 = _perturbed_pairs(1, d=d, m1=m1, m2=m2, N=12)
    ref_costs, ref_S = _loop_rollout(game, K, L, x0, 13, 3)
    if m1 == d:
        K_bad, L_bad = K.transpose(0, 2, 1), L
    else:
        KL_T = np.concatenate([K, L], axis=1).transpose(0, 2, 1)
        K_bad, L_bad = KL_T[:, :m1], KL_T[:, m1:]
    costs, S = mf._rollout(game, K_bad, L_bad, x0, 13, groups=3)
    assert np.max(np.abs(costs - ref_costs)) > 1e-3 * np.max(np.abs(ref_costs))
    assert np.max(np.abs(S - ref_S)) > 1e-3 * np.max(np.abs(ref_S))


def test_rollout_overflow_is_silent_and_non_finite(case1, sol1):
    """An unstable perturbed policy over a long horizon overflows; the costs
    of its trajectories (only) are non-finite, and no warning is raised (the
    callers detect it)."""
    K = np.stack([sol1.K, sol1.K + 50.0])
    x0 = np.ones((2, 3))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        costs, S = mf._rollout(case1, K, sol1.L, x0, 400, groups=2)
    assert np.isfinite(costs[0]) and np.all(np.isfinite(S[0]))
    assert not np.isfinite(costs[1]) and not np.all(np.isfinite(S[1]))


# ---------------------------------------------------------------------------
# Est(K; L): the gradient estimates
# ---------------------------------------------------------------------------


def _relative_error(G, exact):
    return float(np.linalg.norm(G - exact) / np.linalg.norm(exact))


def test_two_point_estimate_is_close_to_the_exact_gradient(case1, sol1):
    """With 10^4 two-point samples the relative error is about
    1.5 sqrt(d~ / n) ~ 0.026 (measured mean 0.026, max 0.045 over 10 seeds);
    0.1 is four times that.  The same check rejects the wrong scaling
    d~ / r (instead of d~ / r^2) and the wrong sign."""
    K, L = _offset_K(sol1), sol1.L
    ev = evaluate(case1, K, L)
    est = estimate_gradient_K(case1, K, L, seed=1, n_samples=10_000, radius=0.05,
                              estimator="two-point")
    assert est.estimator == "two-point" and est.rollouts == 20_000
    assert _relative_error(est.grad, ev.grad_K) <= 0.1
    # Sigma_hat from 2 * 10^4 trajectories: relative error ~ 1e-2.
    assert _relative_error(est.Sigma, ev.Sigma) <= 0.05
    wrong_scaling = est.grad * est.radius  # (d~ / r) C U instead of (d~ / r^2) C U
    assert _relative_error(wrong_scaling, ev.grad_K) > 0.1
    assert _relative_error(-est.grad, ev.grad_K) > 0.1


def test_one_point_estimate_is_unbiased(case1, sol1):
    """The paper's one-point estimate, averaged over 20 seeds of 2 * 10^4
    samples: each entry of the mean lies within 4 standard errors (estimated
    from the spread of the 20 estimates) of nabla_K C.  Its target is the
    smoothed gradient nabla C_r, which at r = 0.1 differs from nabla C by
    < 0.006 per entry (ball average of exact gradients), a tenth of a
    standard error (~0.05); the truncation bias at R = 100 is ~ rho^200 ~ 1e-8.
    The same check rejects the wrong scaling (|z| ~ 6) and sign (|z| ~ 14)."""
    K, L = _offset_K(sol1), sol1.L
    exact = evaluate(case1, K, L).grad_K[0]
    G = np.array([estimate_gradient_K(case1, K, L, seed=seed, n_samples=20_000, radius=0.1,
                                      estimator="paper").grad[0] for seed in range(20)])
    mean = G.mean(axis=0)
    se = G.std(axis=0, ddof=1) / np.sqrt(len(G))

    def within(g):
        return bool(np.all(np.abs(g - exact) <= 4 * se))

    assert within(mean)
    assert not within(mean * 0.1)  # wrong scaling d~ / r
    assert not within(-mean)       # wrong sign


def test_nested_gradient_estimate(case1):
    """Two-point nested estimate at L0 with the inner loops warm-started at
    K(L0): 200 directions give a relative error ~ sqrt(d~ / 200) ~ 0.12 plus
    initial-state and inner-loop noise (measured 0.04 .. 0.23 over 8 seeds);
    0.35 is three times the typical error.  Wrong scaling and sign fail it."""
    _, L0 = random_initial_pair(case1, 0)
    inner = solve_inner(case1, L0)
    est = estimate_nested_gradient_L(case1, L0, K0=inner.K, seed=2, n_samples=200,
                                     estimator="two-point", n_initial_states=20)
    assert _relative_error(est.grad, inner.grad) <= 0.35
    assert _relative_error(est.grad * est.radius, inner.grad) > 0.35
    assert _relative_error(-est.grad, inner.grad) > 0.35
    # Sigma_hat estimates Sigma_{K(L0), L0} (8000 final trajectories).
    assert _relative_error(est.Sigma, inner.Sigma) <= 0.1
    assert est.rollouts > 200 * 2 * 20  # the inner loops are counted too


def test_nested_estimate_needs_stabilizing_warm_start(case1):
    _, L0 = random_initial_pair(case1, 0)
    with pytest.raises(NotStabilizingError, match="not stabilized by the warm-start K"):
        estimate_nested_gradient_L(case1, L0, K0=np.zeros((1, 3)), seed=0, n_samples=5,
                                   inner_iterations=1, inner_n_samples=5)


def test_batched_safety_check_matches_is_stabilizing(case1, sol1):
    """The vectorized check is the test of lqverify.policy.is_stabilizing."""
    rng = np.random.default_rng(0)
    K = sol1.K + 0.6 * rng.standard_normal((200, 1, 3))
    L = np.repeat(sol1.L[None], 200, axis=0)
    batch = mf._stabilizing(case1, K, L)
    assert 0 < batch.sum() < 200  # both outcomes occur
    assert batch.tolist() == [is_stabilizing(case1, k, l) for k, l in zip(K, L)]


# ---------------------------------------------------------------------------
# Inner-NG(L)
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_inner_loop_moves_K_towards_K_of_L(case1, seed):
    """Algorithm 2 with the defaults (10 iterations, 80 two-point samples).
    npg: the exact natural step would contract ||K - K(L)|| to ~0.01; the
    sampling noise leaves ~0.03-0.07 (max 0.14 over 40 random starts), so
    <= 0.25.  pg: it tracks the exact-gradient loop with the same step
    (ratios 0.35-0.6 after 10 steps, set by cond(Sigma)) to within 0.1."""
    K0, L = random_initial_pair(case1, seed)
    target = solve_inner(case1, L)
    d0 = np.linalg.norm(K0 - target.K)
    npg = model_free_inner(case1, L, K0=K0, update="npg", seed=seed)
    assert npg.status == "max_iterations" and not npg.converged and npg.iterations == 10
    assert np.linalg.norm(npg.K - target.K) <= 0.25 * d0
    assert cost(case1, npg.K, L) - target.cost <= 0.01 * (cost(case1, K0, L) - target.cost)
    pg = model_free_inner(case1, L, K0=K0, update="pg", seed=seed)
    exact = run_inner(case1, L, K0=K0, update="pg", alpha=pg.alpha, max_iter=10, tol=1e-300)
    ratio_exact = np.linalg.norm(exact.K - target.K) / d0
    assert np.linalg.norm(pg.K - target.K) / d0 <= ratio_exact + 0.1
    assert len(npg.K_history) == 11 and npg.rollouts == 10 * 2 * 80


def test_inner_loop_with_a_wrong_sign_fails_the_check(case1, monkeypatch):
    """A deliberately broken estimator (sign flipped) makes the same check
    fail: K moves away from K(L) or leaves the stabilizing set."""
    K0, L = random_initial_pair(case1, 0)
    target = solve_inner(case1, L)
    good = mf._zeroth_order
    monkeypatch.setattr(mf, "_zeroth_order", lambda *a: -good(*a))
    run = model_free_inner(case1, L, K0=K0, update="npg", seed=0)
    d0 = np.linalg.norm(K0 - target.K)
    assert run.status == "left_stabilizing_set" or np.linalg.norm(run.K - target.K) > 0.25 * d0


def test_inner_loop_stops_when_leaving_the_stabilizing_set(case1):
    K0, L = random_initial_pair(case1, 0)
    run = model_free_inner(case1, L, K0=K0, update="npg", alpha=50.0, seed=0)
    assert run.status == "left_stabilizing_set" and not run.converged
    assert "left the stabilizing set" in run.message
    assert run.iterations == 0 and np.array_equal(run.K, K0)  # the last good K
    with pytest.raises(NotStabilizingError):
        model_free_inner(case1, L, K0=np.zeros((1, 3)) + 5.0)


# ---------------------------------------------------------------------------
# Outer-NG
# ---------------------------------------------------------------------------


@pytest.fixture(scope="module")
def nested_default(case1, sol1):
    return model_free_nested(case1, update="npg", seed=0, solution=sol1)


def test_model_free_nested_approaches_the_nash_equilibrium(case1, sol1, nested_default):
    """Defaults on Case 1 (about 2 s of CPU): the requirement is a relative
    cost error <= 1e-2 and ||L - L*|| reduced >= 5x from L0.  Measured over 40
    seeds: cost error <= 7e-6 and reduction >= 47x, so both bounds have
    wide margins."""
    r = nested_default
    _, L0 = random_initial_pair(case1, 0)
    assert r.method == "model_free_nested" and r.status == "max_iterations", r.message
    assert not r.converged and r.iterations == 10
    assert r.relative_cost_error <= 1e-2
    assert r.distance_L <= np.linalg.norm(L0 - sol1.L) / 5
    assert r.options["rollouts"] > 0 and r.options["estimator"] == "two-point"


def test_model_free_nested_history(nested_default):
    r = nested_default
    d = r.to_dict()["history"]
    assert set(d) == set(HISTORY_FIELDS)
    for key in HISTORY_FIELDS:
        assert len(d[key]) == r.iterations + 1, key
    assert np.all(np.isfinite(r.history.cost)) and np.all(np.isfinite(r.history.grad_K_sq))
    assert np.isnan(r.history.grad_mapping_sq[-1])  # no step from the last iterate
    assert np.all(np.isfinite(r.history.grad_mapping_sq[:-1]))
    assert min(r.history.lambda_min_QL) > 0
    # The recorded cost is the exact C(K_t, L_t) of the final iterate.
    assert r.history.cost[-1] == pytest.approx(r.cost, rel=1e-12)


def test_model_free_nested_never_uses_the_diagnostics(case1, sol1, monkeypatch):
    """The history columns come from the model, but the iterates do not
    depend on them: with the exact inner solver and cost broken, the run is
    the same."""
    ref = model_free_nested(case1, seed=4, solution=sol1, **SMALL)

    def broken(*args, **kwargs):
        from lqverify.errors import InnerProblemError
        raise InnerProblemError("disabled for this test")

    monkeypatch.setattr(mf, "solve_inner", broken)
    monkeypatch.setattr(mf, "exact_cost", lambda *a, **k: 0.0)
    run = model_free_nested(case1, seed=4, solution=sol1, **SMALL)
    assert np.array_equal(run.L, ref.L) and np.array_equal(run.K, ref.K)
    assert all(np.isnan(run.history.nested_grad_sq)) and set(run.history.cost) == {0.0}


def test_projection_keeps_iterates_in_omega(case1, sol1):
    """A step far too large leaves the stabilizing set at once; with the
    projection P^NG (Sigma = Sigma_hat) every iterate stays in Omega."""
    off = model_free_nested(case1, eta=50.0, seed=0, solution=sol1, **SMALL)
    assert off.status == "left_stabilizing_set" and off.failed_at is not None
    assert np.all(np.isfinite(off.failed_at["L"]))
    zeta = 0.5 * sol1.assumption.Q_minus_LtRvL_min_eig
    on = model_free_nested(case1, eta=50.0, projection=True, seed=0, solution=sol1, **SMALL)
    assert on.status == "max_iterations", on.message
    assert any(on.history.projection_active)
    # Projected iterates lie in Omega, exactly by the float test the
    # projection guarantees (lqverify.validation.omega_margin >= 0).
    assert min(on.history.lambda_min_QL) >= zeta


def test_same_seed_same_result(case1, sol1):
    a = model_free_nested(case1, seed=5, solution=sol1, **SMALL)
    b = model_free_nested(case1, seed=5, solution=sol1, **SMALL)
    c = model_free_nested(case1, seed=6, solution=sol1, **SMALL)
    assert np.array_equal(a.L, b.L) and np.array_equal(a.K, b.K)
    assert a.history.cost == b.history.cost and a.options == b.options
    assert not np.array_equal(a.L, c.L)
    K, L = random_initial_pair(case1, 0)
    e1 = estimate_gradient_K(case1, K, L, seed=3, n_samples=50)
    e2 = estimate_gradient_K(case1, K, L, seed=np.random.default_rng(3), n_samples=50)
    assert np.array_equal(e1.grad, e2.grad) and np.array_equal(e1.Sigma, e2.Sigma)
    i1 = model_free_inner(case1, L, K0=K, seed=9, iterations=3)
    i2 = model_free_inner(case1, L, K0=K, seed=9, iterations=3)
    assert np.array_equal(i1.K, i2.K)


def test_default_initial_pair_matches_the_exact_method(case1, sol1):
    """With an int seed the drawn (K0, L0) is that of nested_gradient."""
    r = model_free_nested(case1, seed=3, solution=sol1, **SMALL)
    K0, L0 = random_initial_pair(case1, 3)
    assert np.array_equal(np.array(r.options["L0"]), L0)
    assert np.array_equal(np.array(r.options["K0"]), K0)


# ---------------------------------------------------------------------------
# Options
# ---------------------------------------------------------------------------

_K = np.array([[-0.9, -0.94, 0.06]])
_L = np.array([[-0.28, -0.22, 0.0]])

BAD_CALLS = [
    ("horizon", lambda g: simulate(g, _K, _L, x0=np.zeros(3), horizon=0)),
    ("x0", lambda g: simulate(g, _K, _L, x0=np.zeros(4), horizon=5)),
    ("x0", lambda g: simulate(g, _K, _L, x0=[[np.nan, 0, 0]], horizon=5)),
    ("n", lambda g: sample_initial_states(g, 0, seed=0)),
    ("seed", lambda g: sample_initial_states(g, 3, seed="seed")),
    ("n_samples", lambda g: estimate_gradient_K(g, _K, _L, seed=0, n_samples=0)),
    ("horizon", lambda g: estimate_gradient_K(g, _K, _L, seed=0, horizon=2.5)),
    ("radius", lambda g: estimate_gradient_K(g, _K, _L, seed=0, radius=-0.1)),
    ("estimator", lambda g: estimate_gradient_K(g, _K, _L, seed=0, estimator="three-point")),
    ("seed", lambda g: estimate_gradient_K(g, _K, _L, seed=1.5)),
    ("update", lambda g: model_free_inner(g, _L, K0=_K, update="gn")),
    ("alpha", lambda g: model_free_inner(g, _L, K0=_K, alpha=0.0)),
    ("iterations", lambda g: model_free_inner(g, _L, K0=_K, iterations=0)),
    ("n_samples", lambda g: model_free_inner(g, _L, K0=_K, n_samples=-3)),
    ("seed", lambda g: model_free_inner(g, _L, K0=_K, seed="zero")),
    ("inner_update", lambda g: estimate_nested_gradient_L(g, _L, K0=_K, seed=0, inner_update="gn")),
    ("inner_alpha", lambda g: estimate_nested_gradient_L(g, _L, K0=_K, seed=0, inner_alpha=-1.0)),
    ("inner_n_samples",
     lambda g: estimate_nested_gradient_L(g, _L, K0=_K, seed=0, inner_n_samples=0)),
    ("n_initial_states",
     lambda g: estimate_nested_gradient_L(g, _L, K0=_K, seed=0, n_initial_states=0)),
    ("update", lambda g: model_free_nested(g, update="gn")),
    ("eta", lambda g: model_free_nested(g, eta=-1.0)),
    ("iterations", lambda g: model_free_nested(g, iterations=0)),
    ("inner_iterations", lambda g: model_free_nested(g, inner_iterations=0)),
    ("inner_n_samples", lambda g: model_free_nested(g, inner_n_samples=1.5)),
    ("inner_radius", lambda g: model_free_nested(g, inner_radius=0.0)),
    ("n_initial_states", lambda g: model_free_nested(g, n_initial_states=0)),
    ("inner_alpha", lambda g: model_free_nested(g, inner_alpha=float("inf"))),
    ("zeta", lambda g: model_free_nested(g, zeta=-0.1)),
    ("projection", lambda g: model_free_nested(g, projection="yes")),
    ("estimator", lambda g: model_free_nested(g, estimator="antithetic")),
    ("seed", lambda g: model_free_nested(g, seed=[1, 2])),
]


@pytest.mark.parametrize("option, call", BAD_CALLS, ids=[f"{o}-{i}" for i, (o, _) in
                                                         enumerate(BAD_CALLS)])
def test_bad_options_raise_naming_the_option(case1, option, call):
    with pytest.raises(InvalidOptionError, match=rf"^{re.escape(option)}\b"):
        call(case1)


PUBLIC = [getattr(mf, name) for name in mf.__all__ if inspect.isfunction(getattr(mf, name))]


@pytest.mark.parametrize("func", PUBLIC, ids=[f.__name__ for f in PUBLIC])
def test_docstrings_document_every_parameter(func):
    doc = inspect.getdoc(func)
    section = doc.split("Parameters\n----------\n", 1)[1].split("\n\n", 1)[0] \
        if "Parameters\n----------\n" in doc else ""
    documented = set()
    for line in section.splitlines():
        m = re.match(r"^(\w+(?:, \w+)*)(?: :|$)", line)
        if m:
            documented.update(m.group(1).split(", "))
    params = set(inspect.signature(func).parameters)
    assert params <= documented, f"{func.__name__} does not document {params - documented}"


def test_model_free_nested_projection_needs_L0_in_omega(case1, sol1):
    # The same Omega-start check as the exact nested runs (algorithms._runner.omega_start).
    from lqverify.errors import AlgorithmError
    from lqverify.projections import default_zeta

    zeta = default_zeta(case1, solution=sol1)
    L_out = 10.0 * np.ones((case1.m2, case1.d))
    with pytest.raises(AlgorithmError, match="L0 is not in Omega"):
        model_free_nested(case1, projection=True, zeta=zeta, K0=sol1.K, L0=L_out, iterations=1,
                          seed=0, solution=sol1)
