r"""Lemma 8 (``lemma:proj_prop``): a point outside ``Omega`` is pulled back
along its ray to (nearly) the largest multiple in ``Omega``.

``Omega = {L : Q - L^T Rv L >= zeta I}`` (``equ:def_Omega``) is convex and
contains 0, so ``{t >= 0 : t L in Omega}`` is an interval ``[0, t*]`` with
``t* = 1 / ||Rv^{1/2} L V1 D^{-1/2}||_2`` (``Q - zeta I = V1 D V1^T`` on its
range; ``t* = 0`` when ``L`` has a part along the kernel ``V0``).  The
projections' feasibility step ``_into_omega`` returns ``(t L, margin)``:

- ``L`` itself when it is in ``Omega``, with one margin computed;
- otherwise the exact factor ``1 / ||N||_2`` when its point is in ``Omega``
  as computed: two margins (at 1 and there), also when that margin is
  exactly 0 (the boundary belongs to ``Omega``);
- otherwise the factor shrunk by ``1 - 2^j eps`` until feasible, then
  bisected: the ``t`` returned is in ``Omega`` and the next float above it
  is not (the bisection between adjacent floats), after at most 54
  bisection margins (the bracket is ``2^j eps`` of ``t``, ``j <= 51``);
- on the sphere (``on_sphere=True``: ``||N||_2 = 1`` already, the factor
  skipped), the first point of the ladder ``prod_i (1 - 4^i eps)`` that is
  in ``Omega``, no bisection;
- ``t = 0`` (margin ``lambda_min(Q) - zeta``) when no ``t > 0`` is feasible.

Each ``t`` is checked against ``t*`` computed here from an eigendecomposition
of ``Q - zeta I`` and each margin against
:func:`~lqverify.projections.omega_margin` of the point returned.

Broken inputs, rejected: a factor overestimated by 10% (``||N||_2``
computed 0.9 times too small) is infeasible, and the search still ends at
the largest feasible float; a point along the kernel ``V0`` has only
``t = 0``.
"""

from unittest import mock

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

import lqverify.projections as proj
from lqverify.projections import omega_margin

from ._record import record
from .test_lemma08_proj_paths import _prob
from .test_lemma08_proj_solvers import _game, projection_problems

RESULT, LABEL = "Lemma 8", "lemma:proj_prop"
_EPS = float(np.finfo(float).eps)


def _t_star(game, zeta, L):
    """The largest ``t`` with ``t L`` in ``Omega``, from ``Q - zeta I`` (exact
    arithmetic's answer, here in floating point)."""
    w, U = np.linalg.eigh(game.Q - zeta * np.eye(game.d))
    Rh = np.linalg.cholesky(game.Rv).T
    return 1.0 / np.linalg.norm(Rh @ L @ ((U / np.sqrt(w)) @ U.T), 2)


def _counted(fn):
    """``fn()`` with the margins it computes counted."""
    real, n = proj._margin, [0]

    def margin(*a, **k):
        n[0] += 1
        return real(*a, **k)
    with mock.patch.object(proj, "_margin", margin):
        out = fn()
    return out, n[0]


def _factor(out, L):
    """The largest float ``t`` with ``t * L == out`` exactly (the factor the
    search returned: the next float above it gives another point)."""
    t0 = float(np.sum(out * L) / np.sum(L * L))
    ts = [t for t in (t0 + k * np.spacing(t0) for k in range(-8, 9)) if np.array_equal(t * L, out)]
    assert ts, (out, L, t0)
    return max(ts)


@given(projection_problems())
def test_a_point_outside_omega_is_pulled_back_to_the_largest_multiple(p):
    game, zeta, L_tilde, kw = p  # L~ is 1.5 or 3 times a boundary point
    prob = _prob(game, zeta, L_tilde, kw)
    L = L_tilde
    (out, m), calls = _counted(lambda: proj._into_omega(prob, L))
    t, t_star = _factor(out, L), _t_star(game, zeta, L)
    assert m == omega_margin(game, out, zeta) and m >= 0.0
    assert abs(t - t_star) <= 1e-12 * t_star, (t, t_star)
    hi = 1.0 / float(np.linalg.norm(proj._to_N(prob, L), 2))
    if omega_margin(game, hi * L, zeta) >= 0.0:  # the exact factor, as computed, is feasible
        assert np.array_equal(out, hi * L) and calls == 2, (calls, t, hi)
    else:  # rounding: shrunk by ulps below it
        assert not np.array_equal(out, hi * L) and calls >= 3
    # a point in Omega is returned as it is, after one margin
    (inside, m_in), calls = _counted(lambda: proj._into_omega(prob, out))
    assert inside is out and m_in == m and calls == 1
    record(RESULT, LABEL, "a point outside Omega is pulled back to the largest multiple",
           passed=True, ratio=abs(t - t_star) / t_star, instance=f"d={game.d} m2={game.m2}")


def test_the_boundary_is_in_omega_at_a_zero_margin():
    # Q - zeta I = 1, Rv = 1, L = 2: the factor 1/2 puts L on the boundary,
    # margin 1 - 1 = 0 exactly, which is in Omega
    game = _game(np.array([[2.0]]), np.array([[1.0]]))
    prob = proj._problem(game, np.array([[2.0]]), 1.0, np.eye(1), np.eye(1))
    (out, m), calls = _counted(lambda: proj._into_omega(prob, np.array([[2.0]])))
    assert out.tolist() == [[1.0]] and m == 0.0 and calls == 2
    record(RESULT, LABEL, "the boundary is in Omega at a zero margin", passed=True)


@given(projection_problems())
def test_an_overestimated_factor_is_shrunk_to_the_largest_feasible_float(p):
    game, zeta, L_tilde, kw = p
    prob = _prob(game, zeta, L_tilde, kw)
    L = L_tilde
    real = proj._to_N
    # broken: ||N||_2 computed 0.9 times too small, so 1/||N|| is outside Omega
    with mock.patch.object(proj, "_to_N", lambda prob, L: 0.9 * real(prob, L)):
        (out, m), calls = _counted(lambda: proj._into_omega(prob, L))
    t = _factor(out, L)
    assert m == omega_margin(game, out, zeta) and m >= 0.0
    assert omega_margin(game, np.nextafter(t, 2.0) * L, zeta) < 0.0  # the largest feasible float
    assert abs(t - _t_star(game, zeta, L)) <= 1e-12 * t
    # 1 (at 1) + 1 (the factor) + the ladder (2^j eps reaches 10% at j = 49) + bisection
    assert calls <= 2 + 50 + 54, calls
    record(RESULT, LABEL, "an overestimated factor is shrunk to the largest feasible float",
           passed=True, instance=f"d={game.d} m2={game.m2} {calls} margins")


@given(projection_problems(), st.integers(1, 40))
def test_on_the_sphere_the_ladder_of_four_alone(p, k):
    game, zeta, L_tilde, kw = p
    prob = _prob(game, zeta, L_tilde, kw)
    # k ulps past the boundary point of the ray, as a Newton point put on the sphere
    L = (1.0 + k * _EPS) * _t_star(game, zeta, L_tilde) * L_tilde
    out, m = proj._into_omega(prob, L, on_sphere=True)
    t, j = 1.0, 0
    expect = L
    while omega_margin(game, expect, zeta) < 0.0:  # the ladder, from its definition
        t *= 1.0 - 4.0 ** j * _EPS
        j += 1
        expect = t * L
    assert np.array_equal(out, expect) and m == omega_margin(game, out, zeta) >= 0.0, (t, j)
    record(RESULT, LABEL, "on the sphere: the ladder of four alone", passed=True,
           instance=f"d={game.d} m2={game.m2} {k} ulps out, {j} rungs")


@given(projection_problems())
def test_a_point_along_the_kernel_has_only_zero(p):
    game, _, L_tilde, kw = p
    d = game.d
    # Q = diag(1..d), zeta = 1: e_1 spans the kernel of Q - zeta I, and any L
    # with L e_1 != 0 has t L outside Omega for every t > 0
    game = _game(np.diag(np.arange(1.0, d + 1.0)), game.Rv)
    L = np.hstack([np.full((game.m2, 1), 1e-3), 1e-3 * L_tilde[:, 1:]])
    prob = _prob(game, 1.0, L, kw)
    assert prob.nullity == 1
    for on_sphere in (False, True):
        out, m = proj._into_omega(prob, L, on_sphere=on_sphere)
        assert not out.any() and m == omega_margin(game, out, 1.0) == 0.0
    # Q = zeta I: Omega = {0}, no range at all
    flat = _game(2.0 * np.eye(d), game.Rv)
    prob = _prob(flat, 2.0, L, kw)
    assert prob.q1.size == 0
    out, m = proj._into_omega(prob, L)
    assert not out.any() and m == 0.0
    record(RESULT, LABEL, "a point along the kernel has only zero", passed=True,
           instance=f"d={d} m2={game.m2}")
