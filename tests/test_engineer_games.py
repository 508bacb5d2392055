"""engineer_game: the games control engineers meet.  Each family has the
property it promises, the same seed gives the same game, and bad options
are refused; a broken twin of each check shows it can fail."""

import numpy as np
import pytest

from lqverify import InvalidOptionError, NoStabilizingSolutionError
from lqverify import engineer_games as G
from lqverify.engineer_games import ENGINEER_FAMILIES, engineer_game
from lqverify.robust import has_value, stabilizable_modes

SEEDS = range(6)


def _families(d):
    return [f for f in ENGINEER_FAMILIES if not (f == "low-rank-q" and d < 2)]


# --- what every family promises ------------------------------------------------

@pytest.mark.parametrize("d", [1, 2, 4])
@pytest.mark.parametrize("family", ENGINEER_FAMILIES)
def test_every_family_is_a_solvable_hinf_problem(family, d):
    if family not in _families(d):
        pytest.skip("low-rank-q needs d >= 2")
    for seed in SEEDS:
        g = engineer_game(seed, family=family, d=d)
        assert g.name == f"{family}-{seed}" and g.d == d
        np.testing.assert_array_equal(g.Sigma0, np.eye(d))
        for R in (g.Ru, g.Rv):
            assert np.linalg.eigvalsh(R)[0] > 0
        # A finite gamma*: the game has a value for a large enough gamma.
        assert has_value(g, G.ENGINEER_GAMMA_MAX)
        if family != "badly-scaled":  # (see the badly-scaled test)
            assert stabilizable_modes(g).size == 0


@pytest.mark.parametrize("family", ENGINEER_FAMILIES)
def test_same_seed_same_game(family):
    a, b = engineer_game(7, family=family), engineer_game(7, family=family)
    assert a == b and a.name == b.name == f"{family}-7"
    assert engineer_game(8, family=family) != a
    # A Generator is used as is (and the name has no seed).
    g = engineer_game(np.random.default_rng(7), family=family)
    assert g == a and g.name == family


# --- each family's own property ---------------------------------------------------

def test_low_rank_q_has_a_singular_q_and_is_detectable():
    ranks = set()
    for d in (2, 3, 5):
        for seed in SEEDS:
            g = engineer_game(seed, family="low-rank-q", d=d)
            eig = np.linalg.eigvalsh(g.Q)
            r = int(np.sum(eig > 1e-10 * eig[-1]))
            assert 1 <= r <= d - 1 and not g.Q_positive_definite
            assert g.undetectable_modes().size == 0
            ranks.add((d, r))
    assert {r for d, r in ranks if d == 5} >= {1, 2, 3}  # the rank varies


def test_the_observability_check_rejects_an_unobservable_unstable_mode():
    """The broken twin: a C1 blind to the unstable mode 1.2 is rejected."""
    A = np.diag([1.2, 0.5])
    assert not G._observable(A, np.array([[0.0, 1.0]]))
    assert G._observable(A, np.array([[1.0, 1.0]]))


def test_badly_scaled_games_span_six_decades_of_coordinates():
    for seed in SEEDS:
        g = engineer_game(seed, family="badly-scaled", d=4)
        q = np.diag(g.Q)
        # Q~ = T Q T with cond(T) = 1e6 and Q's diagonal in [0.1, 1].
        assert q.max() / q.min() >= 1e11
        assert np.linalg.cond(g.Q) >= 1e11
        for R in (g.Ru, g.Rv):
            eig = np.linalg.eigvalsh(R)
            assert 1e-5 <= eig[0] and eig[-1] <= 1e4
        # Stabilizable: the GARE (at a large gamma) has a stabilizing solution.
        assert has_value(g, 1e6)


def test_badly_scaled_weights_are_scaled_by_many_decades():
    scales = [np.linalg.eigvalsh(engineer_game(s, family="badly-scaled", d=2).Ru)[-1]
              for s in range(12)]
    assert min(scales) < 1e-1 and max(scales) > 1e1


def test_marginal_eigenvalues_lie_on_the_unit_circle():
    for d in (1, 2, 3, 4, 7):
        for seed in SEEDS:
            g = engineer_game(seed, family="marginal", d=d)
            mod = np.abs(np.linalg.eigvals(g.A))
            # 1e-6 by construction; the computed eigenvalue of a double
            # integrator's Jordan block is off by about sqrt(eps) = 1.5e-8.
            assert np.max(np.abs(mod - 1.0)) <= 1e-6 + 1e-7, (d, seed, mod)
    # Broken twin: a generic game's A is not marginal.
    mod = np.abs(np.linalg.eigvals(engineer_game(0, family="tiny-c").A))
    assert np.max(np.abs(mod - 1.0)) > 1e-6


def test_marginal_with_many_inputs_has_repeated_unit_modes():
    """With m1 inputs up to m1 blocks sit at lambda = 1 (a double integrator
    each), still stabilizable."""
    counts = []
    for seed in SEEDS:
        g = engineer_game(seed, family="marginal", d=6, m1=3)
        counts.append(int(np.sum(np.abs(np.linalg.eigvals(g.A) - 1.0) < 1e-6)))
        assert stabilizable_modes(g).size == 0
    assert max(counts) >= 4


def test_tiny_c_has_a_tiny_disturbance_and_a_tiny_gamma_star():
    for seed in SEEDS:
        g = engineer_game(seed, family="tiny-c", d=4)
        assert np.linalg.norm(g.C, 2) <= 1e-3
        assert has_value(g, 1e-2)   # gamma* <= 1e-2 (seen up to 2.5e-4)
    assert not has_value(engineer_game(0, family="marginal"), 1e-2)  # broken twin


def test_near_boundary_sits_just_above_the_value_boundary():
    """Rv = (gamma* (1 + delta))^2 Rv0 with delta in [1e-6, 1e-2]: the game as
    given has a value, at gamma = 1 - 1e-7 too (1 / (1 + 1e-6) < 1 - 1e-7),
    and none at 0.99 < 1 / 1.01."""
    for d in (1, 4):
        for seed in SEEDS:
            g = engineer_game(seed, family="near-boundary", d=d)
            assert has_value(g, 1.0) and has_value(g, 1.0 - 1e-7)
            assert not has_value(g, 0.99)
    # Broken twin: a generic game is not near its boundary.
    g = engineer_game(0, family="wide-input", d=4)
    assert not (has_value(g, 1.0) and not has_value(g, 0.99))


def test_gamma_star_bisection_brackets_to_its_tolerance():
    g = engineer_game(2, family="tiny-c", d=3)
    lo, hi = G._gamma_star(g, rtol=1e-8)
    assert 0 < lo < hi <= lo * (1 + 1e-8)
    assert has_value(g, hi) and not has_value(g, lo)


def test_wide_input_has_more_inputs_than_states():
    patterns = set()
    for seed in range(12):
        g = engineer_game(seed, family="wide-input", d=3)
        assert g.m1 > 3 or g.m2 > 3
        patterns.add((g.m1 > 3, g.m2 > 3))
    assert patterns == {(True, False), (False, True), (True, True)}
    # Sizes that are already wide are used as given.
    g = engineer_game(0, family="wide-input", d=3, m1=5, m2=2)
    assert (g.m1, g.m2) == (5, 2)


# --- bad options ----------------------------------------------------------------

@pytest.mark.parametrize("kwargs, fragment", [
    ({"family": "nope"}, "family must be one of 'low-rank-q', 'badly-scaled'"),
    ({"family": "marginal", "d": 0}, "d must be a positive integer"),
    ({"family": "marginal", "d": 2.0}, "d must be"),
    ({"family": "marginal", "d": True}, "d must be"),
    ({"family": "tiny-c", "m1": 0}, "m1 must be a positive integer"),
    ({"family": "tiny-c", "m2": -1}, "m2 must be a positive integer"),
    ({"family": "low-rank-q", "d": 1}, "needs d >= 2"),
])
def test_bad_options_are_refused(kwargs, fragment):
    with pytest.raises(InvalidOptionError, match=fragment.replace("(", r"\(")):
        engineer_game(0, **kwargs)


def test_a_bad_seed_is_refused():
    with pytest.raises(InvalidOptionError, match="seed"):
        engineer_game("0", family="marginal")


def test_draws_without_a_value_end_in_an_error(monkeypatch):
    import lqverify.robust

    monkeypatch.setattr(lqverify.robust, "has_value", lambda game, gamma: False)
    with pytest.raises(NoStabilizingSolutionError, match="in 100 draws"):
        engineer_game(0, family="tiny-c")


def _exactly_psd(M):
    """Every principal minor >= 0, in exact rational arithmetic."""
    from fractions import Fraction
    from itertools import combinations

    n = M.shape[0]
    for k in range(1, n + 1):
        for idx in combinations(range(n), k):
            a = [[Fraction(float(M[i, j])) for j in idx] for i in idx]
            det = Fraction(1)
            for c in range(k):  # Gaussian elimination with exact pivots
                p = next((r for r in range(c, k) if a[r][c] != 0), None)
                if p is None:
                    det = Fraction(0)
                    break
                if p != c:
                    a[c], a[p] = a[p], a[c]
                    det = -det
                det *= a[c][c]
                for r in range(c + 1, k):
                    f = a[r][c] / a[c][c]
                    a[r] = [x - f * y for x, y in zip(a[r], a[c])]
            if det < 0:
                return False
    return True


def test_low_rank_q_is_exactly_psd():
    """Q = C1^T C1 is computed without rounding (C1 on a dyadic grid), so the
    exact checker sees a PSD Q; a rounded Gaussian C1^T C1 is often
    indefinite in exact arithmetic (the broken twin)."""
    for seed in SEEDS:
        g = engineer_game(seed, family="low-rank-q", d=4)
        assert np.array_equal(g.Q, g.Q.T) and _exactly_psd(g.Q)
    rng = np.random.default_rng(0)
    rounded = [rng.standard_normal((2, 4)) for _ in range(8)]
    assert not all(_exactly_psd(C1.T @ C1) for C1 in rounded)
