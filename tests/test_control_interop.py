"""python-control interop and the scalar / 1-D conveniences (issue 11, group 7)."""

import json

import control
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from lqverify import InvalidGameError, ZeroSumLQGame, load_game, solve_gare
from lqverify.strategies import games


def test_statespace_round_trip():
    rng = np.random.default_rng(0)
    A = 0.5 * rng.standard_normal((3, 3))
    BC = rng.standard_normal((3, 3))
    sys = control.ss(A, BC, np.eye(3), 0, dt=True)
    g = ZeroSumLQGame.from_statespace(sys, m1=2, Q=np.eye(3), Ru=np.eye(2), Rv=5.0)
    assert (g.d, g.m1, g.m2) == (3, 2, 1)
    assert np.array_equal(g.B, BC[:, :2]) and np.array_equal(g.C, BC[:, 2:])
    back = g.to_statespace()
    assert back.isdtime() and np.array_equal(back.A, A) and np.array_equal(back.B, BC)
    again = ZeroSumLQGame.from_statespace(back, m1=g.m1, Q=g.Q, Ru=g.Ru, Rv=g.Rv, Sigma0=g.Sigma0)
    assert again == g


def test_statespace_refusals():
    sys_c = control.ss(-np.eye(2), np.eye(2), np.eye(2), 0)  # continuous time
    with pytest.raises(InvalidGameError, match="continuous-time"):
        ZeroSumLQGame.from_statespace(sys_c, m1=1, Q=np.eye(2), Ru=1.0, Rv=1.0)
    sys = control.ss(0.5 * np.eye(2), np.eye(2), np.eye(2), 0, dt=True)
    with pytest.raises(InvalidGameError, match="1 <= m1 < 2"):
        ZeroSumLQGame.from_statespace(sys, m1=2, Q=np.eye(2), Ru=np.eye(2), Rv=1.0)
    with pytest.raises(InvalidGameError, match="from_statespace"):
        ZeroSumLQGame(A=sys, B=np.eye(2), C=np.ones(2), Q=np.eye(2), Ru=np.eye(2), Rv=1.0)


def test_scalars_and_1d_inputs():
    g = ZeroSumLQGame(A=0.9, B=1.0, C=0.5, Q=1.0, Ru=1.0, Rv=4.0)
    assert (g.d, g.m1, g.m2) == (1, 1, 1)
    g2 = ZeroSumLQGame(A=0.9 * np.eye(3), B=np.ones(3), C=[0.1, 0.0, 0.2], Q=np.eye(3), Ru=[1.0],
                       Rv=10.0)
    assert g2.B.shape == (3, 1) and g2.C.shape == (3, 1) and g2.Ru.shape == (1, 1)
    with pytest.raises(InvalidGameError, match="accepted only for B and C"):
        ZeroSumLQGame(A=np.ones(3), B=np.ones(3), C=np.ones(3), Q=np.eye(3), Ru=1.0, Rv=1.0)


def test_game_file_scalars(tmp_path):
    path = tmp_path / "g.json"
    path.write_text(json.dumps({"A": [[0.9, 0.1], [0.0, 0.8]], "B": [1.0, 0.0], "C": [0.0, 0.3],
                                "Q": [[1, 0], [0, 1]], "Ru": 1.0, "Rv": [2.0]}))
    g = load_game(path)
    assert g.B.shape == (2, 1) and g.Ru.shape == (1, 1) and g.Rv[0, 0] == 2.0


def _control_dare(game):
    G = np.hstack([game.B, game.C])
    R = np.block([[game.Ru, np.zeros((game.m1, game.m2))], [np.zeros((game.m2, game.m1)), -game.Rv]])
    X, _, F = control.dare(game.A, G, game.Q, R)
    return np.asarray(X), np.asarray(F)


@settings(max_examples=20, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(games(d=st.integers(1, 6)))
def test_solve_gare_agrees_with_control_dare(drawn):
    game, _ = drawn
    sol = solve_gare(game)
    X, F = _control_dare(game)
    scale = max(1.0, np.linalg.norm(X, 2))
    assert np.linalg.norm(sol.P - X, 2) <= 1e-10 * scale
    KL = np.vstack([sol.K, sol.L])
    assert np.linalg.norm(KL - F, 2) <= 1e-9 * max(1.0, np.linalg.norm(F, 2))


def test_binary_game_files_are_named_as_not_json(tmp_path):
    from lqverify import GameFileError

    path = tmp_path / "g.npz"
    np.savez(path, A=np.eye(2))
    with pytest.raises(GameFileError, match="reads only JSON game files"):
        load_game(path)
