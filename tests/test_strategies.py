"""The guarantees of lqverify.strategies, each tested, and their option checks."""

import numpy as np
import pytest
from hypothesis import Phase, find, given, settings
from hypothesis import strategies as st

from lqverify import InvalidOptionError, is_stabilizing, paper_case
from lqverify.projections import omega_margin
from lqverify.strategies import _assumption_1_game  # the fallback, tested on its own
from lqverify.strategies import (
    games,
    games_failing_ii,
    grid_arrays,
    omega_members,
    omega_underline_members,
    spd_matrices,
    stabilizing_pairs,
)

FAST = settings(max_examples=15, deadline=None)


@FAST
@given(spd_matrices(4, cond=50.0, scale=3.0))
def test_spd_condition_bound(M):
    w = np.linalg.eigvalsh(M)
    assert np.array_equal(M, M.T)
    assert w[0] >= 3.0 / 50.0 * (1 - 1e-12) and w[-1] <= 3.0 * (1 + 1e-12)


@FAST
@given(grid_arrays((3, 2), bound=0.5))
def test_grid_arrays_are_on_the_grid(X):
    assert X.shape == (3, 2) and np.all(np.abs(X) <= 0.5)
    k = X / 0.5 * 2.0**20
    assert np.array_equal(k, np.round(k))                  # multiples of bound 2^-20
    nonzero = np.abs(X[X != 0])
    assert np.all(nonzero >= 0.5 * 2.0**-20)                # so no subnormals


def test_barely_stabilizable_draw_is_rescaled_to_bound_P():
    # Found by the thorough profile (Proposition 1): an unstable mode that B
    # hardly reaches gives ||P*|| = 5.8e11; the strategy rescales A instead.
    A, B, C, I = np.diag([0.0, 1.125]), np.array([[1.0], [-2.0**-20]]), np.zeros((2, 1)), np.eye(2)
    raw = (A, B, C, I, np.eye(1), np.eye(1), I, 0.1, 0.1)
    _, sol = _assumption_1_game(*raw, np.inf)
    assert np.linalg.norm(sol.P, 2) > 1e11
    game, sol = _assumption_1_game(*raw, 1e4)
    assert np.linalg.norm(sol.P, 2) <= 1e4 and np.linalg.norm(game.A, 2) <= 0.9 + 1e-15
    assert sol.assumption.i and sol.assumption.ii


@FAST
@given(games(margin_i=0.2, margin_ii=0.3))
def test_games_satisfy_assumption_1_with_margins(pair):
    game, sol = pair
    rep = sol.assumption
    assert rep.i and rep.ii and sol.status == "solved"
    assert rep.Rv_minus_CtPC_min_eig >= 0.2 * np.linalg.eigvalsh(game.Rv)[0] * (1 - 1e-12)
    assert rep.Q_minus_LtRvL_min_eig >= 0.3 * np.linalg.eigvalsh(game.Q)[0] * (1 - 1e-12)
    assert np.linalg.norm(sol.P, 2) <= 1e4 * np.linalg.norm(game.Q, 2)


@settings(max_examples=8, deadline=None)
@given(games_failing_ii(max_P_norm=1e3))
def test_games_failing_ii(pair):
    game, sol = pair
    assert sol.assumption.i and not sol.assumption.ii
    assert sol.assumption.Rv_minus_CtPC_min_eig >= 0.05 * np.linalg.eigvalsh(game.Rv)[0]
    assert np.linalg.norm(sol.P, 2) <= 1e3


def test_games_failing_ii_strengthens_the_adversary_of_a_C_zero_draw():
    """The draw with every raw entry 0 has C = 0 (then L* = 0 and (ii) holds
    for every Q): C is lifted and doubled, so (ii) fails without falling
    back to the paper's Case 2."""
    # Hypothesis tries the simplest draw (every choice at its minimum) first;
    # generating it alone, without shrinking, takes 0.5 s instead of 20 s.
    game, sol = find(games_failing_ii(d=1, m1=1, m2=1), lambda pair: True,
                     settings=settings(database=None, max_examples=1, phases=[Phase.generate]))
    # the lifted C = 2^-10 I, doubled k times: a power of two (a drawn C is not)
    assert game.name == "random" and game.C.shape == (1, 1)
    k = np.log2(game.C[0, 0] * 2.0**10)
    assert k == round(k) and 0 <= k <= 12
    assert sol.assumption.i and not sol.assumption.ii


@FAST
@given(st.data())
def test_pairs_and_omega_members(data):
    game, sol = data.draw(games())
    K, L = data.draw(stabilizing_pairs(game, radius=1.0, max_rho=0.99))
    assert is_stabilizing(game, K, L)
    zeta = 0.5 * sol.assumption.Q_minus_LtRvL_min_eig
    L = data.draw(omega_members(game, zeta=zeta))
    lam = np.linalg.eigvalsh(game.Q - L.T @ game.Rv @ L)[0]
    assert lam >= zeta - 1e-12 * np.linalg.norm(game.Q)
    # On the boundary (max_fill = 1) too, by the very float test the
    # algorithms apply (rounding once put such an L 1e-16 outside).
    L = data.draw(omega_members(game, zeta=zeta, max_fill=1.0))
    assert omega_margin(game, L, zeta) >= 0
    L = data.draw(omega_underline_members(game))
    assert np.linalg.eigvalsh(game.Q - L.T @ game.Rv @ L)[0] > 0


@pytest.mark.parametrize("call, message", [
    (lambda: spd_matrices(0), "n must be a positive integer"),
    (lambda: grid_arrays((2, -1)), "shape must be"),
    (lambda: grid_arrays(2, bound=float("inf")), "bound must be"),
    (lambda: spd_matrices(2, cond=0.5), r"cond must be a finite number >= 1; got 0.5"),
    (lambda: games(margin_i=1.5), r"margin_i must be a finite number >= 0 and < 1; got 1.5"),
    (lambda: games(d=0), "d must be an integer in"),
    (lambda: games(open_loop_radius=(2.0, 1.0)), "open_loop_radius"),
    (lambda: games(max_P_norm=1.0), "max_P_norm must be"),
    (lambda: games_failing_ii(max_halvings=0), "max_halvings"),
    (lambda: games_failing_ii(max_P_norm=float("nan")), "max_P_norm must be"),
    (lambda: omega_members(paper_case(1), zeta=1.0), r"zeta \(lambda_min\(Q\) = 1\) must be"),
    (lambda: omega_members(paper_case(1), zeta=0.1, max_fill=True), "max_fill must be"),
    (lambda: stabilizing_pairs(paper_case(1), max_rho=1.0), "max_rho must be .* < 1"),
])
def test_bad_options(call, message):
    with pytest.raises(InvalidOptionError, match=message):
        call()


def test_omega_option_checks(case1):
    with pytest.raises(InvalidOptionError, match="zeta .* must be"):
        omega_members(case1, zeta=2.0)
    with pytest.raises(InvalidOptionError, match="max_fill"):
        omega_underline_members(case1, max_fill=1.0)
    with pytest.raises(InvalidOptionError, match="radius"):
        stabilizing_pairs(case1, radius=-1.0)
