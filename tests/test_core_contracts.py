"""Contracts of the core modules at their edges: error messages that name the
problem, input conversion, the options a wrapper forwards, and the strict
inequalities the code decides, constructed exactly at the boundary where
floating point allows it (game.py, policy.py, validation.py,
riccati/best_response.py, algorithms/_steps.py; the doubling's are in
test_riccati_contracts.py)."""

from fractions import Fraction

import numpy as np
import pytest

from lqverify import InvalidGameError, InvalidOptionError, ZeroSumLQGame, paper_case
from lqverify.algorithms._steps import L_direction
from lqverify.errors import NotStabilizingError
from lqverify.game import DETECT_RTOL
from lqverify.policy import cost, evaluate
from lqverify.riccati import best_response as br
from lqverify.validation import (
    PD_ULPS,
    check_bool,
    check_spd,
    is_positive_definite,
    margin_of,
    omega_margin,
)

_REST = dict(B=np.ones((2, 1)), C=np.ones((2, 1)), Ru=1.0, Rv=10.0)


# -- game._as_matrix / validate_game -----------------------------------------

class _ArrayWithDt:
    """An array-like (``__array__``) that happens to carry a ``dt`` attribute;
    only python-control systems (by type name) are refused as matrices."""

    dt = 0.1

    def __init__(self, data):
        self._data = np.asarray(data, dtype=float)

    def __array__(self, dtype=None, copy=None):
        return self._data if dtype is None else self._data.astype(dtype)


def test_an_array_like_with_a_dt_attribute_is_a_matrix():
    A = _ArrayWithDt([[0.5, 0.0], [0.0, 0.4]])
    g = ZeroSumLQGame(A=A, Q=np.eye(2), **_REST)
    assert np.array_equal(g.A, np.diag([0.5, 0.4]))


@pytest.mark.parametrize("bad", [np.array([["a", "b"], ["c", "d"]]),
                                 np.array([["x", 0.0], [0.0, 1.0]], dtype=object)])
def test_a_non_numeric_ndarray_raises_a_game_error_naming_the_matrix(bad):
    # The docstring: "Convert value to a read-only 2-D float array or raise
    # naming name" -- also for an ndarray whose dtype is not numeric.
    with pytest.raises(InvalidGameError, match="^A has non-numeric or ragged entries"):
        ZeroSumLQGame(A=bad, Q=np.eye(2), **_REST)


def test_an_empty_A_is_refused_with_the_message_for_its_shape():
    # No rows: the state dimension is 0.  Rows but no columns: not square.
    with pytest.raises(InvalidGameError, match=r"A must have at least one row"):
        ZeroSumLQGame(A=np.zeros((0, 2)), Q=np.eye(2), **_REST)
    with pytest.raises(InvalidGameError,
                       match=r"expected a square matrix but found \(2, 0\)"):
        ZeroSumLQGame(A=np.zeros((2, 0)), Q=np.eye(2), **_REST)


# -- ZeroSumLQGame.undetectable_modes: the documented PBH decision -----------
#
# "lambda is undetectable when sigma_min([A - lambda I; Q]) <= DETECT_RTOL *
# max(1, ||A||_2, ||Q||_2)".  With A and Q diagonal, the columns of the PBH
# matrix are orthogonal, so its singular values are their norms: sigma_min is
# an entry of Q known exactly, and the threshold is known from the norms.

def _pbh_sigma_min(A, Q, lam):
    M = np.vstack([A - lam * np.eye(A.shape[0]), Q.astype(complex)])
    return float(np.linalg.svd(M, compute_uv=False)[-1])


def test_detectability_exactly_at_the_threshold_counts_as_undetectable():
    A = np.diag([1.0, 0.0])  # ||A||_2 = 1, so the threshold is DETECT_RTOL * 1
    at = np.diag([DETECT_RTOL, 0.0])
    above = np.diag([float(np.nextafter(DETECT_RTOL, 1.0)), 0.0])
    # The boundary is hit exactly in floating point (precondition of the test).
    assert _pbh_sigma_min(A, at, 1.0) == DETECT_RTOL
    assert _pbh_sigma_min(A, above, 1.0) > DETECT_RTOL
    assert ZeroSumLQGame(A=A, Q=at, **_REST).undetectable_modes().tolist() == [1.0]
    assert ZeroSumLQGame(A=A, Q=above, **_REST).undetectable_modes().size == 0


def test_detectability_threshold_uses_at_least_one_as_scale():
    # ||A||_2 and ||Q||_2 both below 1: the scale is 1, not ||A||_2.  The mode
    # a is within DETECT_RTOL of the unit circle, so it is tested.
    a = 1.0 - 0.9 * DETECT_RTOL
    A = np.diag([a, 0.0])
    gap = DETECT_RTOL * (1.0 - a)  # DETECT_RTOL * 1 - DETECT_RTOL * ||A||_2
    q = DETECT_RTOL - gap / 2.0    # between the two candidate thresholds
    Q = np.diag([q, 0.0])
    assert _pbh_sigma_min(A, Q, a) == pytest.approx(q, rel=1e-14, abs=0.0)
    assert DETECT_RTOL * a < q < DETECT_RTOL
    g = ZeroSumLQGame(A=A, Q=Q, **_REST)
    assert not g.Q_positive_definite
    assert g.undetectable_modes().tolist() == [a]


def test_detectability_threshold_uses_the_spectral_norm_of_Q():
    # Q = diag(s, 1, 1, 0): ||Q||_2 = 1 but ||Q||_F = sqrt(2 + s^2); the
    # threshold is DETECT_RTOL * max(1, 1, 1) = DETECT_RTOL.
    A = np.diag([1.0, 0.0, 0.0, 0.0])
    rest = dict(B=np.ones((4, 1)), C=np.ones((4, 1)), Ru=1.0, Rv=10.0)
    for s, undetectable in ((1.2 * DETECT_RTOL, False), (0.8 * DETECT_RTOL, True)):
        Q = np.diag([s, 1.0, 1.0, 0.0])
        assert _pbh_sigma_min(A, Q, 1.0) == pytest.approx(s, rel=1e-14, abs=0.0)
        g = ZeroSumLQGame(A=A, Q=Q, **rest)
        assert g.undetectable_modes().tolist() == ([1.0] if undetectable else [])


# -- policy -------------------------------------------------------------------

def test_cost_names_the_bad_unstable_option():
    g = paper_case(1)
    with pytest.raises(InvalidOptionError,
                       match=r"unstable must be 'raise' or 'inf'; got 'nan'"):
        cost(g, np.zeros((1, 3)), np.zeros((1, 3)), unstable="nan")


# -- riccati.best_response ----------------------------------------------------

@pytest.mark.parametrize("fn", [br.best_response_K, br.best_response_L, br.solve_inner])
def test_best_response_options_are_checked_by_name(fn):
    g = paper_case(1)
    Z = np.zeros((1, 3))
    with pytest.raises(InvalidOptionError, match="^max_newton must be a positive integer; got 0"):
        fn(g, Z, max_newton=0)
    with pytest.raises(InvalidOptionError, match="^method must be one of 'auto', 'sda', 'qz'"):
        fn(g, Z, method="newton")


def test_solve_inner_forwards_its_options_and_documented_defaults(monkeypatch):
    # "The same as best_response_K": method and max_newton are passed on,
    # with the defaults of its docstring (method "auto", max_newton 50).
    calls = []
    monkeypatch.setattr(br, "best_response_K",
                        lambda game, L, **kw: calls.append(kw) or "result")
    g = paper_case(1)
    assert br.solve_inner(g, np.zeros((1, 3))) == "result"
    assert br.solve_inner(g, np.zeros((1, 3)), max_newton=3, method="qz") == "result"
    assert calls == [{"method": "auto", "max_newton": 50}, {"method": "qz", "max_newton": 3}]


# -- validation ---------------------------------------------------------------

def test_semidefinite_exactly_at_minus_the_floor():
    # floor = PD_ULPS * n * spacing(||M||_2); psd accepts lambda_min >= -floor.
    # A diagonal matrix's eigenvalues are its entries exactly.
    floor = PD_ULPS * 2 * float(np.spacing(1.0))
    at = np.diag([-floor, 1.0])
    below = np.diag([float(np.nextafter(-floor, -1.0)), 1.0])
    assert np.linalg.eigvalsh(at)[0] == -floor  # precondition
    assert is_positive_definite(at, psd=True)
    assert not is_positive_definite(below, psd=True)
    assert np.array_equal(check_spd("M", at, psd=True), at)
    with pytest.raises(InvalidOptionError, match="^M must be positive semidefinite"):
        check_spd("M", below, psd=True)
    # The game's Q goes through the same test.
    ZeroSumLQGame(A=0.5 * np.eye(2), Q=at, **_REST)
    with pytest.raises(InvalidGameError, match="^Q must be positive semidefinite"):
        ZeroSumLQGame(A=0.5 * np.eye(2), Q=below, **_REST)


def test_is_positive_definite_tests_the_symmetric_part_of_the_float_matrix():
    # The symmetric part of [[1, 1], [0, 1]] is [[1, 1/2], [1/2, 1]] > 0, also
    # when the matrix comes as booleans (0/1 entries) ...
    M = [[1, 1], [0, 1]]
    assert is_positive_definite(np.array(M, dtype=bool))
    assert is_positive_definite(np.array(M))
    # ... or as exact fractions; [[1, 2], [0, 1]] has symmetric part
    # [[1, 1], [1, 1]], singular: semidefinite, not definite.
    F = [[Fraction(1), Fraction(1, 3)], [Fraction(1, 3), Fraction(1, 2)]]
    assert is_positive_definite(F)
    assert is_positive_definite(np.array(F, dtype=object))
    assert not is_positive_definite(np.array([[True, True], [True, False]]))
    S = np.array([[Fraction(1), Fraction(2)], [Fraction(0), Fraction(1)]], dtype=object)
    assert not is_positive_definite(S) and is_positive_definite(S, psd=True)


def test_check_bool_returns_the_flag():
    assert check_bool("polish", True) is True
    assert check_bool("polish", np.True_) is True
    assert check_bool("polish", False) is False


def test_margin_of_default_zeta_is_zero():
    # margin_of(Q, Rv, L) is omega_margin's lambda_min(Q - L^T Rv L) - 0.
    g = paper_case(1)  # Q = I, Rv = 1
    L = np.array([[0.6, 0.0, 0.0]])
    expected = float(np.linalg.eigvalsh(g.Q - L.T @ g.Rv @ L)[0])  # 1 - 0.36
    assert margin_of(g.Q, g.Rv, L) == pytest.approx(expected, abs=1e-15)
    assert margin_of(g.Q, g.Rv, L) == omega_margin(g, L)


# -- algorithms._steps.L_direction --------------------------------------------

def _two_input_evaluation():
    g = ZeroSumLQGame(A=0.5 * np.eye(2), B=np.eye(2), C=np.eye(2), Q=np.eye(2),
                      Ru=np.eye(2), Rv=10.0 * np.eye(2))
    return g, evaluate(g, np.zeros((2, 2)), np.zeros((2, 2)))


@pytest.mark.parametrize("s", [5e-324, 1e-300, 1.0, 1e300, 3e307])
def test_gauss_newton_preconditioner_definiteness_does_not_depend_on_its_scale(s):
    # W = s [[2, 1], [1, 2]] (eigenvalues s and 3 s) is positive definite for
    # every s > 0 whose entries are floats: at s = 5e-324 the entries are
    # the subnormals 2 s and s, at s = 3e307 they are below the largest float
    # by a factor of 3 (so W + W^T is finite).  -W is not.
    g, ev = _two_input_evaluation()
    W = s * np.array([[2.0, 1.0], [1.0, 2.0]])
    assert W[0, 0] == 2 * s and W[0, 1] == s  # exactly representable
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        d = L_direction(g, ev, "gn", W=W)
        np.testing.assert_array_equal(d, 2.0 * np.linalg.solve(W, ev.F))
    with pytest.raises(NotStabilizingError, match="preconditioner of player 2 is not positive"):
        L_direction(g, ev, "gn", W=-W)
