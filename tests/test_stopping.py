"""The outer algorithms' stopping rule (issue 27, item 1): a run at the NE to
rounding stops as converged and says at what level; a run that makes no
progress stops early as stalled; converged is never reported away from the
NE."""

import numpy as np
import pytest

from lqverify import paper_case, solve_gare
from lqverify.algorithms import _stopping, alternating_gradient, gradient_descent_ascent, nested_gradient
from lqverify.algorithms._stopping import Monitor, rounding_floor

CASE1 = paper_case(1)
SOL1 = solve_gare(CASE1)
CASE2 = paper_case(2)
SOL2 = solve_gare(CASE2)


@pytest.mark.parametrize("run, update", [(nested_gradient, "npg"), (alternating_gradient, "gn"),
                                         (gradient_descent_ascent, "gn"),
                                         (gradient_descent_ascent, "npg")])
def test_a_tol_below_rounding_stops_at_the_floor_as_converged(run, update):
    """tol = 1e-18 is below what rounding allows on Case 2 (the stationarity
    stops near 1e-16): the run stops as converged within ~70 iterations,
    saying at what level, instead of running to max_iter."""
    r = run(CASE2, update=update, tol=1e-18, solution=SOL2)
    assert r.status == "converged" and r.converged, r.message
    assert "at the rounding floor" in r.message and "tol = 1e-18 is below it" in r.message
    assert r.iterations < 100
    assert np.linalg.norm(r.L - SOL2.L) <= 1e-9 * np.linalg.norm(SOL2.L)


def test_without_the_floor_the_same_run_goes_to_max_iter(monkeypatch):
    """The broken twin: the rule as it was (no floor) runs on and on."""
    monkeypatch.setattr(_stopping, "FLOOR_WINDOW", 10**9)
    monkeypatch.setattr(_stopping, "STALL_WINDOW", 10**9)
    r = nested_gradient(CASE2, update="npg", tol=1e-18, solution=SOL2, max_iter=300)
    assert r.status == "max_iterations" and not r.converged


def test_no_progress_stops_early_as_stalled():
    """Explicit steps 1e-12 (not rescaled): the pair sits still."""
    r = gradient_descent_ascent(CASE1, update="npg", alpha=1e-12, eta=1e-12, solution=SOL1)
    assert r.status == "stalled" and not r.converged
    assert r.iterations <= _stopping.STALL_WINDOW + 1 < 20_000
    assert "has not fallen by 1%" in r.message


def test_converged_is_checked_against_the_solution():
    """A solution that is not this game's (case 2's): the stationary pair is
    not at it, so the run does not say converged."""
    other = solve_gare(paper_case(2))
    import dataclasses

    wrong = dataclasses.replace(other, K=SOL1.K, L=2 * SOL1.L)
    r = nested_gradient(CASE1, update="gn", solution=wrong)
    assert r.status == "not_at_solution" and not r.converged
    assert "from the GARE solution" in r.message
    assert nested_gradient(CASE1, update="gn", solution=SOL1).converged


def test_monitor_rule():
    P = np.diag([1.0, 1e8])          # cond 1e8: floor 10 eps 1e8 = 2.2e-7
    assert rounding_floor(P) == pytest.approx(10 * np.finfo(float).eps * 1e8)
    assert rounding_floor(np.diag([1.0, 1e30])) == _stopping.FLOOR_MAX
    m = Monitor(1e-11)
    assert m(0, 1e-12, P)[0] == "converged"
    m = Monitor(1e-11)
    stops = [m(t, 1e-7 * (1 + 0.001 * (t % 3)), P) for t in range(30)]
    first = next(i for i, s in enumerate(stops) if s is not None)
    assert stops[first][0] == "converged" and first == _stopping.FLOOR_WINDOW
    m = Monitor(1e-11)                 # stuck far above the floor: stalled
    stops = [m(t, 0.5, P) for t in range(_stopping.STALL_WINDOW + 1)]
    assert stops[-1][0] == "stalled" and all(s is None for s in stops[:-1])
    m = Monitor(1e-11)                 # steady 2% per iteration: never stopped
    assert all(m(t, 0.98 ** t, P) is None for t in range(1000))
