r"""Proposition 1 (``prop:inner_full_grad_conv``): under Assumption 1 and
``Sigma0 > 0``, for every ``L`` in ``Omega_`` (``equ:def_Omega_underline``)
i) the inner LQR has a solution with ``P_{K(L),L} > 0`` and ``(K(L), L)``
stabilizing; ii) for each of the inner updates ``equ:inner_gd`` (pg),
``equ:inner_natural_gd`` (npg), ``equ:inner_gauss_newton`` (gn) there is a
constant step size ``alpha > 0`` for which every ``(K_tau, L)`` is
stabilizing; iii) ``C(K_tau, L) -> C(K(L), L)`` at a linear rate.

How it is checked.  Games from :func:`lqverify.strategies.games`, ``L``
from :func:`lqverify.strategies.omega_underline_members`, the update drawn
from the three, started at ``K0 = K(L) + Delta`` (``Delta != 0`` of drawn
relative size in ``[0.05, 0.5]``, halved until ``rho <= 0.99``: ``K0`` must
differ from ``K(L)`` for a rate to be measurable) and run with the
library's default step (:func:`lqverify.algorithms.inner.default_alpha`:
``1/2`` for gn, ``1/(2 ||Ru + B^T P_0 B||)`` for npg, that over
``||Sigma_0||`` for pg) for at most ``MAX_ITER`` steps; if that run fails the
check, the default halved, up to ``MAX_HALVINGS = 10`` times (the claim is
for *some* constant step; the number of halvings is recorded).  The check on a run:
(i) ``P_L* > 0`` and ``rho(A - B K(L) - C L) < 1``; (ii) the run never left
the stabilizing set; (iii) the gap ``g_tau = C(K_tau, L) - C(K(L), L)``
never increases (beyond rounding) and the rate fitted by least squares to
``log g_tau`` (over the ``g_tau`` above the rounding floor ``GAP_FLOOR``
relative) is ``< 1``.  The fitted rate is recorded.

Broken input, rejected by the same per-run check (:func:`inner_convergence_check`):
100 times the default step, run once, without halvings (the claim is that
*small* steps work; halving 100 x the default would walk back into the range
the property tries), which (in 200 of 200 trial draws) leaves the
stabilizing set at once.

Not tested: the existence claim in ii) and iii) is for *some* small enough
constant step; the paper gives no value, so the test tries the library's
default and ``2^-10`` times it -- a failure would mean no step in that
range works, not that none exists (none was observed).  The thorough
profile once found a game on which inner pg at the default step left the
stabilizing set (the default is a heuristic, not the paper's constant):
``A = diag(0, 1.125)``, ``B = [1, -2^-20]^T``, ``C = 0``, identity weights,
``L = 0``, ``K0 = [0, -185685.3]`` (``||P|| = 5.8e11``: ``B`` barely reaches
the unstable mode); one halving of the step passed there (fitted rate
0.99985).  :func:`lqverify.strategies.games` now bounds ``||P*||`` and no
longer draws such games.  The rate constant itself (from Fazel et al., Theorem 7) is not
compared with the fitted rate.
"""

import numpy as np
from hypothesis import given, reject
from hypothesis import strategies as st

from lqverify.algorithms import run_inner
from lqverify.algorithms.inner import default_alpha
from lqverify.policy import closed_loop_spectral_radius, evaluate
from lqverify.riccati import solve_inner
from lqverify.strategies import games, omega_underline_members, grid_arrays

from ._record import record

RESULT, LABEL = "Proposition 1", "prop:inner_full_grad_conv"

#: Costs along the run are Stein solutions (rho <= 0.99 at the start and
#: decreasing cost after), right to ~1e-13 relative; gaps below 1e-10
#: relative to C(K(L), L) are rounding and are not fitted.
GAP_FLOOR = 1e-10
#: Enough for the slowest default-step pg run seen (rate ~0.96) to show its
#: rate; gn and npg stop after a few to ~100 steps.
MAX_ITER = 300
#: Halvings of the default step tried before the check fails (the
#: proposition claims *some* constant step works; 2^-10 of the default).
MAX_HALVINGS = 10
#: The broken variant's step multiplier.
BROKEN_FACTOR = 100.0




@st.composite
def inner_instances(draw):
    game, sol = draw(games())
    L = draw(omega_underline_members(game))
    inn = solve_inner(game, L)
    D = draw(grid_arrays(inn.K.shape))
    if not np.linalg.norm(D) > 1e-6:  # (near) zero draw: a fixed direction
        D = np.ones_like(D)
    D = D / np.linalg.norm(D)
    t = draw(st.floats(0.05, 0.5)) * max(1.0, float(np.linalg.norm(inn.K)))
    for _ in range(60):
        if closed_loop_spectral_radius(game, inn.K + t * D, L) <= 0.99:
            break
        t /= 2
    else:
        reject()  # (K(L), L) itself has rho > 0.99: no room for a start
    update = draw(st.sampled_from(["pg", "npg", "gn"]))
    return game, L, inn, inn.K + t * D, update


def fitted_rate(gaps, floor):
    """Least-squares rate ``exp(slope)`` of ``log g_tau`` over the gaps above
    ``floor`` (with fewer than two such gaps, the one-step ratio with the
    next gap clipped at ``floor``)."""
    idx = np.nonzero(gaps > floor)[0]
    if len(idx) >= 2:
        return float(np.exp(np.polyfit(idx, np.log(gaps[idx]), 1)[0]))
    if len(gaps) >= 2:
        return float(max(gaps[1], floor) / max(gaps[0], floor))
    return 0.0


def inner_convergence_check(game, L, inn, K0, update, alpha):
    """Run the inner loop and check (i)-(iii).  Returns ``(passed, info)``."""
    run = run_inner(game, L, K0=K0, update=update, alpha=alpha, max_iter=MAX_ITER, tol=1e-13)
    floor = GAP_FLOOR * abs(inn.cost)
    gaps = np.asarray(run.cost_history) - inn.cost
    rate = fitted_rate(gaps, floor)
    rises = np.diff(gaps)
    monotone = bool(np.all(rises <= floor))
    part_i = float(np.linalg.eigvalsh(inn.P)[0]) > 0 and inn.spectral_radius < 1
    stayed = run.status != "left_stabilizing_set"
    passed = part_i and stayed and monotone and rate < 1
    return bool(passed), {"status": run.status, "iterations": run.iterations, "rate": rate,
                          "monotone": monotone, "max_rise": float(rises.max(initial=0.0)) / abs(inn.cost),
                          "alpha": run.alpha, "gap0": float(gaps[0]) / abs(inn.cost)}


def _desc(game, update, info):
    return (f"d={game.d} m1={game.m1} m2={game.m2} update={update} alpha={info['alpha']:.3g} "
            f"iterations={info['iterations']} status={info['status']}")


def constant_step_search(game, L, inn, K0, update):
    """Proposition 1 ii)-iii) for the constant steps ``alpha_0 2^-j``,
    ``j = 0..MAX_HALVINGS`` (``alpha_0`` the library default), smallest ``j``
    first: ``(passed, info, j)`` for the first step that passes, or the last
    one tried."""
    alpha0 = default_alpha(game, evaluate(game, K0, L), update)
    for j in range(MAX_HALVINGS + 1):
        passed, info = inner_convergence_check(game, L, inn, K0, update, alpha0 * 2.0**-j)
        if passed:
            break
    return passed, info, j


@given(inner_instances())
def test_inner_updates_stay_stabilizing_and_converge_linearly(inst):
    game, L, inn, K0, update = inst
    passed, info, halvings = constant_step_search(game, L, inn, K0, update)
    record(RESULT, LABEL, f"inner {update}: a constant step keeps it stabilizing, monotone, "
           "fitted rate < 1", passed=passed, margin=1 - info["rate"], rate=info["rate"],
           ratio=info["max_rise"], instance=f"{_desc(game, update, info)} halvings={halvings}")
    assert passed, info


@given(inner_instances())
def test_broken_too_large_step_is_rejected(inst):
    game, L, inn, K0, update = inst
    alpha = BROKEN_FACTOR * default_alpha(game, evaluate(game, K0, L), update)
    passed, info = inner_convergence_check(game, L, inn, K0, update, alpha)
    record(RESULT, LABEL, f"broken: inner {update} with {BROKEN_FACTOR:g} x the default step",
           passed=passed, broken=True, rate=info["rate"], instance=_desc(game, update, info))
    assert not passed, info
