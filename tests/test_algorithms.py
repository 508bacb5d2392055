"""The policy-optimization algorithms on the paper's cases and random games."""

import numpy as np
import pytest

from lqverify import AlgorithmError, InvalidOptionError, solve_inner
from lqverify.algorithms import (
    alternating_gradient,
    gradient_descent_ascent,
    nested_gradient,
    run,
    run_inner,
)
from lqverify.generators import random_game, random_initial_pair

# A cost difference below ~100 ulps of the cost is rounding in tr(P Sigma0),
# not a decrease of the sequence.
ROUNDING = 100 * np.finfo(float).eps


@pytest.fixture(scope="module")
def nested_case1(case1, sol1):
    return {u: nested_gradient(case1, update=u, solution=sol1) for u in ("pg", "npg", "gn")}


def test_case1_nested_converge_to_ne(nested_case1):
    for update, r in nested_case1.items():
        assert r.converged, (update, r.message)
        assert r.relative_cost_error <= 1e-8 and r.distance_L <= 1e-6, update


def test_case1_nested_cost_increases_monotonically(nested_case1, sol1):
    """Figure 1 (a): C(K(L_t), L_t) increases monotonically to C(K*, L*)."""
    for update, r in nested_case1.items():
        c = np.asarray(r.history.cost)
        assert np.all(np.diff(c) >= -ROUNDING * sol1.value), update
        assert np.all(c <= sol1.value * (1 + ROUNDING)), update  # C~(L) <= C(K*, L*) (Lemma 7)
        assert c[-1] == pytest.approx(sol1.value, rel=1e-8)


def test_case1_lambda_min_stays_positive(nested_case1):
    """Figure 1 (c): lambda_min(Q - L_t^T Rv L_t) > 0 along every run."""
    for update, r in nested_case1.items():
        assert min(r.history.lambda_min_QL) > 0, update


def test_speed_ordering_gn_npg_pg(nested_case1):
    """Section 6: Gauss-Newton NG is fastest, natural NG sits between."""
    it = {u: r.iterations for u, r in nested_case1.items()}
    assert it["gn"] < it["npg"] < it["pg"], it


def test_monotonicity_check_rejects_a_non_monotone_run(case2, sol2):
    """The same check fails on a run whose cost does go down: GDA on Case 2."""
    r = gradient_descent_ascent(case2, update="pg", solution=sol2)
    c = np.asarray(r.history.cost)
    assert r.converged
    assert not np.all(np.diff(c) >= -ROUNDING * sol2.value)


def test_history_fields_are_complete(nested_case1):
    r = nested_case1["npg"]
    n = len(r.history)
    assert n == r.iterations + 1
    d = r.to_dict()
    for key in ("converged", "iterations", "K", "L", "history"):
        assert key in d
    for key, values in d["history"].items():
        assert len(values) == n, key
    assert d["history"]["grad_mapping_sq"][-1] < d["history"]["grad_mapping_sq"][0]
    assert all(e > 0 for e in d["history"]["elapsed"])


def test_same_seed_same_result(case1, sol1):
    a = gradient_descent_ascent(case1, update="npg", seed=5, solution=sol1)
    b = gradient_descent_ascent(case1, update="npg", seed=5, solution=sol1)
    c = gradient_descent_ascent(case1, update="npg", seed=6, solution=sol1)
    assert a.history.cost == b.history.cost and np.array_equal(a.K, b.K)
    assert a.history.cost[0] != c.history.cost[0]


@pytest.mark.parametrize("inner", ["pg", "npg", "gn"])
def test_nested_with_iterative_inner_loop(case1, sol1, inner):
    r = nested_gradient(case1, update="gn", inner=inner, solution=sol1)
    assert r.converged and r.distance_L <= 1e-6
    assert sum(r.history.inner_iterations) > 0


@pytest.mark.parametrize("update", ["pg", "npg", "gn"])
def test_inner_loop_converges_linearly(case1, update):
    """Proposition 1: the inner updates stay stabilizing and reach K(L)."""
    K0, L = random_initial_pair(case1, 3)
    res = run_inner(case1, L, K0=K0, update=update, tol=1e-10)
    exact = solve_inner(case1, L)
    assert res.converged
    assert np.linalg.norm(res.K - exact.K) <= 1e-6 * np.linalg.norm(exact.K)
    gaps = np.asarray(res.cost_history) - exact.cost
    assert np.all(gaps >= -ROUNDING * exact.cost)
    assert np.all(np.diff(res.cost_history) <= ROUNDING * exact.cost)  # monotone descent


# Plain PG is covered on the paper's cases (tests/test_reproduce.py); on a
# random game its rate is set by cond(Sigma) and can need 10^5 iterations.
@pytest.mark.parametrize("method", ["nested", "alternating", "gda"])
@pytest.mark.parametrize("update", ["npg", "gn"])
def test_variants_on_random_game(method, update):
    game, sol = random_game(21, d=4, m1=2, m2=2)
    r = run(game, method=method, update=update, seed=1, solution=sol, max_iter=50_000)
    assert r.converged, r.message
    assert r.distance_L <= 1e-6 and r.relative_cost_error <= 1e-8


def test_too_large_step_stops_with_status(case1, sol1):
    r = gradient_descent_ascent(case1, update="pg", eta=5.0, alpha=5.0, solution=sol1,
                                backtracking=False)
    assert r.status == "left_stabilizing_set" and not r.converged
    assert "left the stabilizing set" in r.message and r.failed_at is not None
    assert np.all(np.isfinite(r.history.cost))
    # the failing pair is the GDA step from the last iterate, which is not stabilizing
    from lqverify import is_stabilizing

    assert not is_stabilizing(case1, r.failed_at["K"], r.failed_at["L"])


def test_the_safe_adaptive_step_makes_default_gda_converge():
    # a random 3-state game satisfying Assumption 1 where GDA/GN's default
    # steps leave the stabilizing set at once (issue 11, group 6)
    game, sol = random_game(25, d=3, m1=1, m2=1)
    fixed = gradient_descent_ascent(game, update="gn", solution=sol, backtracking=False)
    assert fixed.status == "left_stabilizing_set"
    r = gradient_descent_ascent(game, update="gn", solution=sol)
    assert r.converged, r.message
    assert r.distance_L <= 1e-6
    k, g = r.options["halvings"], r.options["regrowths"]
    # halved k times, doubled back g times after REGROW_AFTER accepted steps
    assert k >= 1 and r.options["alpha_final"] == r.options["alpha"] / 2 ** (k - g)
    assert r.options["eta_final"] == r.options["eta"] / 2 ** (k - g)


@pytest.mark.parametrize("method", ["alternating", "gda"])
def test_the_safe_adaptive_step_does_not_touch_steps_that_stay_stabilizing(case1, sol1, method):
    f = gradient_descent_ascent if method == "gda" else alternating_gradient
    a = f(case1, update="gn", solution=sol1)
    b = f(case1, update="gn", solution=sol1, backtracking=False)
    assert a.options["halvings"] == 0 and np.array_equal(a.K, b.K) and a.iterations == b.iterations


def test_nested_without_projection_leaves_region(case1, sol1):
    """A huge eta without projection sends L where K(L) does not exist: the run
    stops with a clear status and keeps the iterate where it happened."""
    r = nested_gradient(case1, update="npg", eta=50.0, solution=sol1)
    assert r.status == "inner_problem_failed" and not r.converged
    assert r.failed_at is not None and np.all(np.isfinite(r.failed_at["L"]))
    assert np.all(np.isfinite(r.history.cost))


def test_backtracking_rescues_the_large_step(case1, sol1):
    r = nested_gradient(case1, update="npg", eta=50.0, backtracking=True, solution=sol1)
    assert r.converged and r.distance_L <= 1e-6
    assert min(r.history.eta) < 50.0
    c = np.asarray(r.history.cost)
    assert np.all(np.diff(c) >= -ROUNDING * sol1.value)


def test_option_errors(case1):
    with pytest.raises(InvalidOptionError, match="update must be one of 'pg', 'npg', 'gn'"):
        nested_gradient(case1, update="newton")
    with pytest.raises(InvalidOptionError, match="method must be one of"):
        run(case1, method="adam")
    with pytest.raises(InvalidOptionError, match=r"eta must be a finite number > 0; got -1.0"):
        nested_gradient(case1, eta=-1.0)
    with pytest.raises(InvalidOptionError, match="max_iter must be a positive integer"):
        alternating_gradient(case1, max_iter=0)
    with pytest.raises(AlgorithmError, match="not stabilizing"):
        gradient_descent_ascent(case1, K0=np.zeros((1, 3)), L0=np.zeros((1, 3)))
    with pytest.raises(AlgorithmError, match="no default zeta"):
        nested_gradient(__import__("lqverify").paper_case(2), projection=True)


@pytest.mark.parametrize("update", ["pg", "npg", "gn"])
def test_projection_keeps_aggressive_steps_in_omega(case1, sol1, update):
    """Theorem 1 (ii): with the projection on, iterates stay in Omega and
    (K(L_t), L_t) stabilizing for any eta -- here one that, unprojected,
    leaves the region where K(L) exists at the first step."""
    from lqverify.projections import omega_margin

    eta = {"pg": 500.0, "npg": 50.0, "gn": 50.0}[update]
    off = nested_gradient(case1, update=update, eta=eta, solution=sol1, max_iter=40)
    assert off.status == "inner_problem_failed", off.message
    zeta = 0.5 * sol1.assumption.Q_minus_LtRvL_min_eig
    on = nested_gradient(case1, update=update, eta=eta, projection=True, solution=sol1,
                         max_iter=40)
    assert on.status in ("converged", "max_iterations"), on.message
    assert any(on.history.projection_active)
    # Every iterate in Omega, exactly by the float test the projection
    # guarantees (one grouping of Q - L^T Rv L everywhere:
    # lqverify.validation.Q_L), and stabilizing: the inner problem was
    # solvable at each, else the run would have stopped.
    assert min(on.history.lambda_min_QL) >= zeta
    assert omega_margin(case1, on.L, zeta) >= 0.0
    assert len(on.history) == on.iterations + 1


def test_an_inner_loop_that_hits_its_cap_is_reported(case1, sol1, monkeypatch):
    # the documented status, emitted: the outer step would otherwise use a K
    # that is not K(L).  At L0 it is an error naming the cap ...
    with pytest.raises(AlgorithmError, match="inner_max_iter"):
        nested_gradient(case1, update="gn", inner="pg", inner_max_iter=3, solution=sol1)
    # ... later, a status: the inner loop is made to stop early from the 2nd solve on
    import lqverify.algorithms.nested as nested

    real, calls = nested.run_inner, []

    def capped(*args, **kwargs):
        calls.append(1)
        if len(calls) > 1:
            kwargs["max_iter"] = 1
        return real(*args, **kwargs)

    monkeypatch.setattr(nested, "run_inner", capped)
    r = nested_gradient(case1, update="gn", inner="npg", solution=sol1)
    assert r.status == "inner_not_converged" and not r.converged
    assert "inner_max_iter" in r.message and r.failed_at is not None and r.iterations == 0
