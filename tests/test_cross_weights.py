"""The cross weight ``N`` of the stage cost ``x'Qx + 2 x'N u + u'Ru u - v'Rv v``:
validation, the change of variables that removes it, the performance output
``z = C1 x + D12 u``, game files, the GARE with ``N`` and the guard of the
computations that do not model it."""

import json

import control
import numpy as np
import pytest

from lqverify import InvalidGameError, ZeroSumLQGame, load_game, paper_case, save_game
from lqverify.game import MATRIX_KEYS, game_from_dict, game_to_dict, require_no_cross_term


def _random_cross_game(seed=0, d=3, m1=2, m2=1, fill=0.5):
    """A game with a cross weight: ``[C1 D12]`` random, scaled so that the
    joint weight is positive definite (``fill < 1`` of the largest ``N``
    that keeps ``Q - N Ru^-1 N' >= 0``)."""
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((d, d))
    A *= 0.9 / max(abs(np.linalg.eigvals(A)))
    B = rng.standard_normal((d, m1))
    C = 0.2 * rng.standard_normal((d, m2))
    M = rng.standard_normal((d, d))
    Q = M @ M.T + 0.5 * np.eye(d)
    Ru = np.eye(m1) * 2.0
    N0 = rng.standard_normal((d, m1))
    # Q - t^2 N0 Ru^-1 N0' >= 0  iff  t^2 <= 1 / lambda_max(Q^-1/2 N0 Ru^-1 N0' Q^-1/2).
    Qih = np.linalg.inv(np.linalg.cholesky(Q))
    lam = np.linalg.eigvalsh(Qih @ N0 @ np.linalg.solve(Ru, N0.T) @ Qih.T)[-1]
    N = fill / np.sqrt(lam) * N0
    return ZeroSumLQGame(A=A, B=B, C=C, Q=Q, Ru=Ru, Rv=20.0 * np.eye(m2), N=N, name="cross")


# -- validation -------------------------------------------------------------

CASE1 = paper_case(1)  # d = 3, m1 = 1, Q = I, Ru = 1

#: (id, N, expected message part): one table of bad cross weights.
BAD_N = [
    ("wrong-shape", np.ones((2, 1)), "Incompatible dimensions of N matrix; expected (3, 1) but found (2, 1)"),
    ("transposed", np.ones((1, 3)), "Incompatible dimensions of N matrix; expected (3, 1) but found (1, 3)"),
    ("flat", np.ones(3), "N must be a 2-D matrix"),
    ("nan", [[np.nan], [0.0], [0.0]], "N has a non-finite entry: N[0, 0] = nan"),
    ("inf", [[0.0], [np.inf], [0.0]], "N has a non-finite entry: N[1, 0] = inf"),
    ("non-numeric", [["x"], [0.0], [0.0]], "N has non-numeric or ragged entries"),
    # Q - N N' = I - diag(1.21, 0, 0): lambda_min = -0.21.
    ("joint-weight-indefinite", [[1.1], [0.0], [0.0]],
     "joint weight [[Q, N], [N^T, Ru]] must be positive semidefinite"),
]


@pytest.mark.parametrize("N, message", [row[1:] for row in BAD_N], ids=[row[0] for row in BAD_N])
def test_bad_cross_weights_are_refused(N, message):
    with pytest.raises(InvalidGameError) as info:
        CASE1.replace(N=N)
    assert message in str(info.value)


def test_joint_weight_message_gives_the_margin():
    with pytest.raises(InvalidGameError, match=r"lambda_min\(Q - N Ru\^-1 N\^T\) = -0.21"):
        CASE1.replace(N=[[1.1], [0.0], [0.0]])


def test_joint_weight_boundary_is_relative():
    # Q - N Ru^-1 N' = 0 exactly in exact arithmetic (D12 square and
    # invertible): accepted at every scale, as the PSD check of Q is.
    rng = np.random.default_rng(1)
    C1, D12 = rng.standard_normal((3, 3)), rng.standard_normal((3, 3))
    for scale in (1e-150, 1.0, 1e150):
        Q, N, Ru = C1.T @ C1 * scale, C1.T @ D12 * scale, D12.T @ D12 * scale
        Q = (Q + Q.T) / 2
        Ru = (Ru + Ru.T) / 2
        g = ZeroSumLQGame(A=0.5 * np.eye(3), B=np.eye(3), C=np.ones((3, 1)), Q=Q, Ru=Ru,
                          Rv=1e3 * scale, N=N)
        assert g.has_cross_term
        # A relative 1e-6 violation is not rounding: refused at every scale.
        with pytest.raises(InvalidGameError, match="joint weight"):
            g.replace(Q=Q - 1e-6 * np.linalg.norm(Q, 2) * np.eye(3))


def test_no_N_is_kept_as_none():
    g = CASE1
    assert g.N is None and not g.has_cross_term
    assert tuple(g.matrices()) == MATRIX_KEYS  # the seven, as before
    assert repr(g) == "<ZeroSumLQGame 'case1' d=3 m1=1 m2=1>"
    assert g.without_cross_term() is g
    assert np.array_equal(g.K_offset, np.zeros((1, 3)))
    with pytest.raises(ValueError):
        g.K_offset[0, 0] = 1.0  # read-only


def test_cross_weight_is_held_and_compared():
    N = [[0.3], [-0.2], [0.1]]
    g = CASE1.replace(N=N)
    assert g.N.shape == (3, 1) and not g.N.flags.writeable
    assert tuple(g.matrices()) == (*MATRIX_KEYS, "N")
    assert "with cross weight N" in repr(g)
    assert g != CASE1 and g == CASE1.replace(N=np.array(N))
    assert g.replace(N=None) == CASE1 and g.replace(N=None).N is None
    assert ZeroSumLQGame(**g.matrices()) == g  # matrices() carries N
    # A zero N is the same game as no N, and no cross term.
    z = CASE1.replace(N=np.zeros((3, 1)))
    assert z == CASE1 and not z.has_cross_term and z.without_cross_term().N is None
    assert z.without_cross_term() == CASE1


# -- the change of variables --------------------------------------------------


def test_without_cross_term_is_the_change_of_variables():
    g = _random_cross_game(0)
    r = g.without_cross_term()
    assert r.N is None and r.name == g.name
    for key in ("B", "C", "Ru", "Rv", "Sigma0"):
        assert np.array_equal(getattr(r, key), getattr(g, key)), key
    assert g.K_offset.shape == (g.m1, g.d)
    assert np.allclose(g.Ru @ g.K_offset, g.N.T, rtol=0, atol=1e-14 * np.linalg.norm(g.N))
    rng = np.random.default_rng(5)
    for _ in range(5):
        x, u, v = rng.standard_normal(g.d), rng.standard_normal(g.m1), rng.standard_normal(g.m2)
        u_t = u + g.K_offset @ x  # u = u~ - Ru^-1 N' x
        stage = x @ g.Q @ x + 2 * x @ g.N @ u + u @ g.Ru @ u - v @ g.Rv @ v
        stage_t = x @ r.Q @ x + u_t @ r.Ru @ u_t - v @ r.Rv @ v
        assert stage == pytest.approx(stage_t, rel=1e-12)
        assert np.allclose(g.A @ x + g.B @ u + g.C @ v, r.A @ x + r.B @ u_t + r.C @ v,
                           rtol=1e-12, atol=1e-12)
        # The broken twin: the opposite sign of the offset does not remove N.
        u_w = u - g.K_offset @ x
        assert abs(x @ r.Q @ x + u_w @ r.Ru @ u_w - v @ r.Rv @ v - stage) > 1e-6 * abs(stage)
    # A gain maps as K = K~ + Ru^-1 N': the same closed loop.
    K_t = rng.standard_normal((g.m1, g.d))
    assert np.allclose(r.A - r.B @ K_t, g.A - g.B @ (K_t + g.K_offset), rtol=0, atol=1e-13)


def test_without_cross_term_clips_rounding_of_a_zero_schur_complement():
    # z = C1 x + D12 u with D12 square: Q~ = 0 in exact arithmetic, and
    # rounding may leave it a hair indefinite; the reduced game validates.
    rng = np.random.default_rng(2)
    sys = control.ss(0.5 * np.eye(3), np.hstack([np.eye(3), np.ones((3, 1))]), np.eye(3), 0,
                     dt=True)
    refused = 0
    for seed in range(20):
        rng = np.random.default_rng(seed)
        g = ZeroSumLQGame.from_statespace(sys, m1=3, C1=rng.standard_normal((3, 3)),
                                          D12=rng.standard_normal((3, 3)), Rv=100.0)
        r = g.without_cross_term()
        # Q~ = 0 up to its rounding, a few eps * cond(Ru) of ||Q||.
        eps = np.finfo(float).eps
        assert np.linalg.norm(r.Q, 2) <= 10 * eps * np.linalg.cond(g.Ru) * np.linalg.norm(g.Q, 2)
        # Unclipped, the difference is often a hair indefinite: refused as Q.
        naive = g.Q - g.N @ np.linalg.solve(g.Ru, g.N.T)
        try:
            r.replace(Q=(naive + naive.T) / 2)
        except InvalidGameError:
            refused += 1
    assert refused > 0  # so the clipping was needed


# -- from_statespace with a performance output --------------------------------

_SYS = control.ss(0.9 * np.eye(2), np.array([[1.0, 0.0, 0.2], [0.0, 1.0, 0.1]]), np.eye(2), 0,
                  dt=True)


def test_from_statespace_performance_output():
    C1 = np.array([[1.0, 0.5], [0.0, 2.0], [0.0, 0.0], [0.0, 0.0]])
    D12 = np.array([[0.0, 0.0], [0.3, 0.0], [1.0, 0.0], [0.0, 2.0]])
    g = ZeroSumLQGame.from_statespace(_SYS, m1=2, C1=C1, D12=D12, Rv=10.0, name="z")
    assert np.array_equal(g.Q, C1.T @ C1)
    assert np.array_equal(g.N, C1.T @ D12)
    assert np.array_equal(g.Ru, D12.T @ D12)
    assert g.name == "z" and g.has_cross_term
    # |z|^2 is the stage cost.
    x, u = np.array([0.7, -1.3]), np.array([0.4, 2.0])
    z = C1 @ x + D12 @ u
    assert z @ z == pytest.approx(x @ g.Q @ x + 2 * x @ g.N @ u + u @ g.Ru @ u, rel=1e-14)
    # Q, N, Ru given directly build the same game.
    h = ZeroSumLQGame.from_statespace(_SYS, m1=2, Q=g.Q, Ru=g.Ru, N=g.N, Rv=10.0)
    assert h == g
    # Without N or C1, D12 nothing changes: N stays None.
    assert ZeroSumLQGame.from_statespace(_SYS, m1=2, Q=np.eye(2), Ru=np.eye(2), Rv=10.0).N is None


#: (id, keyword arguments besides sys, m1=2, Rv=10, expected message part)
_C1 = np.eye(2)
_D12 = np.eye(2)
BAD_STATESPACE = [
    ("C1-without-D12", dict(C1=_C1), "C1 is given without D12"),
    ("D12-without-C1", dict(D12=_D12), "D12 is given without C1"),
    ("Q-with-C1", dict(C1=_C1, D12=_D12, Q=np.eye(2)), "not both (got Q with C1, D12)"),
    ("N-with-C1", dict(C1=_C1, D12=_D12, N=np.zeros((2, 2))), "not both (got N with C1, D12)"),
    ("Ru-with-C1", dict(C1=_C1, D12=_D12, Ru=np.eye(2)), "not both (got Ru with C1, D12)"),
    ("D12-rank", dict(C1=_C1, D12=[[1.0, 1.0], [1.0, 1.0]]), "D12 must have full column rank (2)"),
    ("D12-rows", dict(C1=_C1, D12=np.eye(3)[:, :2]),
     "Incompatible dimensions of D12 matrix; expected (2, 2) but found (3, 2)"),
    ("C1-cols", dict(C1=np.eye(3), D12=np.eye(3)[:, :2]),
     "Incompatible dimensions of C1 matrix; expected (3, 2) but found (3, 3)"),
    ("C1-nan", dict(C1=[[np.nan, 0.0], [0.0, 1.0]], D12=_D12), "C1 has a non-finite entry"),
    ("no-cost", dict(), "from_statespace needs Q and Ru"),
    ("no-Ru", dict(Q=np.eye(2)), "from_statespace needs Ru"),
]


@pytest.mark.parametrize("kwargs, message", [row[1:] for row in BAD_STATESPACE],
                         ids=[row[0] for row in BAD_STATESPACE])
def test_from_statespace_refusals(kwargs, message):
    with pytest.raises(InvalidGameError) as info:
        ZeroSumLQGame.from_statespace(_SYS, m1=2, Rv=10.0, **kwargs)
    assert message in str(info.value)


# -- game files -----------------------------------------------------------------

#: The file of a game without N: the seven matrices (one row per line, since
#: issue 27) and the name, no "N" key.
_TINY = dict(A=0.5, B=1.0, C=0.25, Q=1.0, Ru=2.0, Rv=10.0, name="tiny")
_TINY_FILE = ('{\n "A": [[0.5]],\n "B": [[1.0]],\n "C": [[0.25]],\n "Q": [[1.0]],\n'
              ' "Ru": [[2.0]],\n "Rv": [[10.0]],\n "Sigma0": [[1.0]],\n "name": "tiny"\n}\n')


def test_file_without_N_is_unchanged(tmp_path):
    path = save_game(ZeroSumLQGame(**_TINY), tmp_path / "tiny.json")
    assert path.read_bytes() == _TINY_FILE.encode()
    again = save_game(load_game(path), tmp_path / "again.json")
    assert again.read_bytes() == path.read_bytes()
    assert "N" not in game_to_dict(paper_case(1))


def test_file_with_N_round_trips_bit_for_bit(tmp_path):
    g = _random_cross_game(3)
    path = save_game(g, tmp_path / "g.json")
    data = json.loads(path.read_text())
    assert list(data) == [*MATRIX_KEYS, "N", "name"]
    h = load_game(path)
    assert h.N is not None and np.array_equal(h.N, g.N) and h == g
    # A file's N is validated like the constructor's.
    data["N"] = [[1e3] * g.m1] * g.d
    with pytest.raises(InvalidGameError, match="joint weight"):
        game_from_dict(data)
    data["N"] = [[0.0]]
    with pytest.raises(InvalidGameError, match="Incompatible dimensions of N matrix"):
        game_from_dict(data)


def test_guard_passes_a_zero_N_and_refuses_a_cross_term():
    require_no_cross_term(CASE1, "x")
    require_no_cross_term(CASE1.replace(N=np.zeros((3, 1))), "x")
    with pytest.raises(InvalidGameError) as info:
        require_no_cross_term(_random_cross_game(0), "the thing")
    assert str(info.value) == (
        "the thing needs a game without cross term N; solve game.without_cross_term() instead "
        "(gains map back by K = K~ + Ru^-1 N')")


# -- the GARE with a cross weight ----------------------------------------------


def _original_gare(g, P):
    """The GARE in the game's own coordinates, written out independently of
    lqverify's reduction: with ``G = [B C]``, ``R = diag(Ru, -Rv)`` and
    ``S = [N 0]``,

        P = Q + A'PA - (A'PG + S)(R + G'PG)^-1 (G'PA + S'),

    and ``[K; L] = (R + G'PG)^-1 (G'PA + S')``.  Returns the relative
    residual (Frobenius, over the sum of the terms' norms) and ``(K, L)``."""
    A, B, C, Q, N = g.A, g.B, g.C, g.Q, g.N
    G = np.hstack([B, C])
    R = np.block([[g.Ru, np.zeros((g.m1, g.m2))], [np.zeros((g.m2, g.m1)), -g.Rv]])
    S = np.hstack([N, np.zeros((g.d, g.m2))])
    H = R + G.T @ P @ G
    T = A.T @ P @ G + S
    F = np.linalg.solve(H, T.T)
    APA, TF = A.T @ P @ A, T @ F
    res = np.linalg.norm(Q + APA - TF - P) / sum(map(np.linalg.norm, (Q, APA, TF, P)))
    return float(res), F[: g.m1], F[g.m1:]


@pytest.mark.parametrize("seed", range(6))
def test_solve_gare_solves_the_original_coordinate_gare(seed):
    from lqverify import solve_gare

    g = _random_cross_game(seed, d=3 + seed % 2, m1=1 + seed % 2, m2=1 + seed % 3 // 2)
    sol = solve_gare(g)
    assert sol.status == "solved" and "cross term N removed" in sol.message
    res, K, L = _original_gare(g, sol.P)
    # The reduction is exact, so the residual is rounding of the solve: the
    # doubling solver reaches ~1e-16 on these well-conditioned games.
    assert res <= 1e-12
    scale = np.linalg.norm(np.vstack([K, L]))
    assert np.linalg.norm(sol.K - K) <= 1e-10 * scale
    assert np.linalg.norm(sol.L - L) <= 1e-10 * scale
    # Broken twins: the gain of the reduced game (not mapped back) and the
    # GARE with N dropped do not fit.
    assert np.linalg.norm(sol.K - g.K_offset - K) > 1e-3 * scale
    assert _original_gare(g.replace(N=np.zeros_like(g.N)), sol.P)[0] > 1e-4


def test_solve_gare_with_N_is_the_reduced_game_mapped_back():
    from lqverify import solve_gare
    from lqverify._linalg import min_eig
    from lqverify.riccati import gare_gains, gare_residual

    g = _random_cross_game(1)
    r = g.without_cross_term()
    sol, sol_r = solve_gare(g, cross_check=True), solve_gare(r)
    assert np.array_equal(sol.P, sol_r.P) and np.array_equal(sol.L, sol_r.L)
    assert np.array_equal(sol.K, sol_r.K + g.K_offset)
    assert sol.value == sol_r.value and sol.riccati_residual == sol_r.riccati_residual
    assert sol.cross_check.converged and sol.cross_check.relative_difference < 1e-10
    # Assumption 1 (ii) is that of the reduced game: Q~ - L*' Rv L* > 0.
    margin = min_eig(r.Q - sol.L.T @ g.Rv @ sol.L)
    assert sol.assumption.Q_minus_LtRvL_min_eig == pytest.approx(margin, rel=1e-12)
    assert abs(min_eig(g.Q - sol.L.T @ g.Rv @ sol.L) - margin) > 1e-3  # (ii) of Q differs
    # The helpers take the same game.
    K, L = gare_gains(g, sol.P)
    assert np.allclose(K, sol.K, rtol=1e-10, atol=0) and np.allclose(L, sol.L, rtol=1e-10, atol=0)
    assert gare_residual(g, sol.P) == sol.riccati_residual


def test_zero_N_solves_as_no_N(case1, sol1):
    from lqverify import solve_gare

    sol = solve_gare(case1.replace(N=np.zeros((3, 1))))
    assert np.array_equal(sol.P, sol1.P) and np.array_equal(sol.K, sol1.K)
    assert sol.message == sol1.message


def test_lqr_limit_matches_scipy_cross_term():
    # Player 2 all but absent (C = 1e-7, Rv = 1): the GARE is the DARE of
    # (A, B, Q, Ru) with cross term N, which scipy solves with s=N.  The
    # difference is O(||C||^2 ||P|| / Rv) = 1e-14 relative, below the
    # agreement of the two solvers here (2e-13 in P and K when written).
    import scipy.linalg

    from lqverify import solve_gare

    g0 = _random_cross_game(4, d=4, m1=2)
    g = g0.replace(C=1e-7 * np.ones((4, 1)), Rv=1.0)
    sol = solve_gare(g)
    X = scipy.linalg.solve_discrete_are(g.A, g.B, g.Q, g.Ru, s=g.N)
    K_lqr = np.linalg.solve(g.Ru + g.B.T @ X @ g.B, g.B.T @ X @ g.A + g.N.T)
    assert np.linalg.norm(sol.P - X) <= 1e-10 * np.linalg.norm(X)
    assert np.linalg.norm(sol.K - K_lqr) <= 1e-10 * np.linalg.norm(K_lqr)
    # Broken twin: scipy without the cross term is another solution.
    X0 = scipy.linalg.solve_discrete_are(g.A, g.B, g.Q, g.Ru)
    assert np.linalg.norm(sol.P - X0) > 1e-3 * np.linalg.norm(X0)


def test_detectability_is_that_of_the_reduced_game():
    from lqverify import AssumptionError, solve_gare

    # Q~ = 1 - 1 * 1 * 1 = 0 and A~ = 2.5 - 1 = 1.5: unstable and unseen.
    g = ZeroSumLQGame(A=2.5, B=1.0, C=0.1, Q=1.0, Ru=1.0, Rv=10.0, N=1.0)
    assert np.array_equal(g.without_cross_term().Q, [[0.0]])
    with pytest.raises(AssumptionError, match="the pair of the game without its cross term"):
        solve_gare(g)
    # With A = 1.8, A~ = 0.8 is stable: solvable though Q~ = 0.
    h = g.replace(A=1.8)
    sol = solve_gare(h)
    res, K, L = _original_gare(h, sol.P)
    assert res <= 1e-12 and sol.spectral_radius < 1


# -- the guard of the computations that do not model N --------------------------

#: Public functions taking a game that refuse one with a cross term, by module.
GUARDED = {
    "lqverify.policy": ["evaluate", "cost", "W_matrix", "evaluation_from_solutions"],
    "lqverify.projections": ["in_omega", "default_zeta", "projection_objective",
                             "dual_objective", "kkt_residual", "certify", "project"],
    "lqverify.algorithms": ["run_inner", "nested_gradient", "alternating_gradient",
                            "gradient_descent_ascent", "model_free_inner", "model_free_nested"],
    "lqverify.algorithms.model_free": ["simulate", "estimate_gradient_K",
                                       "estimate_nested_gradient_L"],
    "lqverify.riccati.best_response": ["inner_riccati_residual", "best_response_K",
                                       "solve_inner", "best_response_L"],
}
#: Public functions taking a game that accept one with a cross term, and why.
NOT_GUARDED = {
    "validate_policy": "shapes only", "closed_loop": "A - B K - C L has no N",
    "closed_loop_spectral_radius": "no N", "is_stabilizing": "no N",
    "sample_initial_states": "Sigma0 only",
    "default_alpha": "takes a PolicyEvaluation, which only the guarded evaluate() makes",
    "default_eta_game": "likewise", "run": "delegates to a guarded runner",
    # Known gap: lqverify/validation.py (not edited with this change).
    "omega_margin": "validation.omega_margin, re-exported; still reads Q, not Q - N Ru^-1 N'",
}


def _guard_calls():
    import importlib

    for module, names in GUARDED.items():
        mod = importlib.import_module(module)
        for name in names:
            yield pytest.param(getattr(mod, name), name, id=f"{module}.{name}")


@pytest.mark.parametrize("func, name", list(_guard_calls()))
def test_guard_fires_at_each_entry_point(func, name):
    import inspect

    g = _random_cross_game(0)
    d, m1, m2 = g.d, g.m1, g.m2
    values = dict(K=np.zeros((m1, d)), K0=np.zeros((m1, d)), L=np.zeros((m2, d)),
                  L_tilde=np.zeros((m2, d)), P=np.eye(d), Sigma=np.eye(d), Z=np.eye(d + m2),
                  Lam=np.eye(d), zeta=0.1, x0=np.zeros(d), horizon=5, seed=0)
    params = list(inspect.signature(func).parameters.values())[1:]
    kwargs = {p.name: values[p.name] for p in params if p.default is inspect.Parameter.empty}
    with pytest.raises(InvalidGameError) as info:
        func(g, **kwargs)
    assert str(info.value).startswith(f"{name}() needs a game without cross term N; solve "
                                      "game.without_cross_term() instead")


def test_every_entry_point_taking_a_game_is_guarded_or_listed():
    import importlib
    import inspect

    seen = set()
    for module in ("lqverify.policy", "lqverify.projections", "lqverify.algorithms",
                   "lqverify.algorithms.model_free", "lqverify.riccati.best_response"):
        mod = importlib.import_module(module)
        for name in mod.__all__:
            obj = getattr(mod, name)
            if inspect.isfunction(obj) and next(iter(inspect.signature(obj).parameters), "") == "game":
                seen.add(name)
    guarded = {n for names in GUARDED.values() for n in names}
    assert seen - guarded - set(NOT_GUARDED) == set()


def test_guard_through_run_and_the_reduced_game_passes(case1):
    from lqverify import algorithms, solve_gare
    from lqverify.policy import closed_loop, cost, evaluate

    g = _random_cross_game(2)
    with pytest.raises(InvalidGameError, match=r"^nested_gradient\(\) needs a game without"):
        algorithms.run(g, method="nested", max_iter=1)
    # The way the message gives: solve the reduced game, map K back.
    sol = solve_gare(g)
    r = g.without_cross_term()
    K_t = sol.K - g.K_offset
    assert cost(r, K_t, sol.L) == pytest.approx(sol.value, rel=1e-10)
    ev = evaluate(r, K_t, sol.L)
    assert np.linalg.norm(ev.grad_K) <= 1e-10 * np.linalg.norm(ev.P)  # K~* is stationary
    # The closed loop involves no N: accepted, the same in both coordinates.
    assert np.allclose(closed_loop(g, sol.K, sol.L), closed_loop(r, K_t, sol.L), rtol=0, atol=1e-13)
