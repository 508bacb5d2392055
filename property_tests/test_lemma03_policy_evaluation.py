r"""Lemma 3 (``lemma:policy_grad``) is stated in terms of ``P_{K,L}`` and
``Sigma_{K,L}``, the solutions of the two Stein (discrete Lyapunov)
equations of a stabilizing pair (``equ:P_KL_Sol``):

.. math::

    P = A_{cl}^T P A_{cl} + Q + K^T R^u K - L^T R^v L, \qquad
    \Sigma = A_{cl} \Sigma A_{cl}^T + \Sigma_0, \qquad
    A_{cl} = A - B K - C L,

and the gradients ``2 E Sigma``, ``2 F Sigma``.  (``test_lemma03_policy_grad``
checks the lemma against finite differences; here the evaluation's parts
against their definitions.)  Checked:

* :class:`lqverify.stein.SteinSolver` solves ``X = F X F^T + W``
  and ``X = F^T X F + W`` (residual at rounding, and scipy's
  ``solve_discrete_lyapunov``) by both of its methods (Kronecker for
  ``n <= KRONECKER_MAX``, the Cayley-Schur form above), with the
  eigenvalues of ``F``; it refines a solution whose residual is above
  ``STEIN_REFINE``; it refuses the singular cases, naming them;
* ``evaluation_from_solutions`` returns each field as its definition
  (``A_cl``, ``rho``, the cost, ``E``, ``F``, the gradients, the residual
  of the two equations at the ``P`` and ``Sigma`` given -- a wrong ``P``
  shows in it), and takes ``A_cl`` and ``rho`` as given when they are;
* the stabilizing gate is ``rho < 1`` exactly: ``rho = 1`` is refused (with
  the number), ``rho`` within ``1e-8`` below 1 accepted.

Broken inputs: ``P + 1e-3 I`` has a residual far above rounding; a Stein
"solution" with noise added is refined back to rounding.
"""

from unittest import mock

import numpy as np
import pytest
import scipy.linalg
from hypothesis import given
from hypothesis import strategies as st

from lqverify import ZeroSumLQGame
from lqverify.errors import NotStabilizingError
from lqverify.policy import _stable_solver, evaluate, evaluation_from_solutions
from lqverify import stein as stein_mod
from lqverify.stein import KRONECKER_MAX, STEIN_REFINE, SteinSolver
from lqverify.strategies import grid_arrays, spd_matrices

from ._record import record

RESULT, LABEL = "Lemma 3", "lemma:policy_grad"


def _rel(res, *terms):
    den = sum(np.linalg.norm(t) for t in terms)
    return float(np.linalg.norm(res) / den) if den else 0.0


@st.composite
def stable_matrices(draw):
    n = draw(st.sampled_from([1, 2, 3, KRONECKER_MAX, KRONECKER_MAX + 1, KRONECKER_MAX + 3]))
    F = draw(grid_arrays((n, n)))
    r = max(abs(np.linalg.eigvals(F))) if n else 0.0
    rho = draw(st.sampled_from([0.3, 0.9, 0.99]))
    F = F * (rho / r) if r > 1e-3 else rho * np.eye(n)
    W = draw(spd_matrices(n, cond=10.0))
    return F, W


@given(stable_matrices())
def test_the_stein_solver_solves_both_equations_by_either_method(data):
    F, W = data
    n = F.shape[0]
    s = SteinSolver(F)
    assert s.n == n and s.method == ("kronecker" if n <= KRONECKER_MAX else "cayley-schur")
    X, Y = s.solve(W), s.solve_transposed(W)
    assert np.array_equal(X, X.T) and np.array_equal(Y, Y.T)
    assert _rel(F @ X @ F.T + W - X, F @ X @ F.T, W, X) <= 1e-13
    assert _rel(F.T @ Y @ F + W - Y, F.T @ Y @ F, W, Y) <= 1e-13
    ref = scipy.linalg.solve_discrete_lyapunov(F, W)
    assert np.allclose(X, ref, rtol=1e-9, atol=1e-11 * np.linalg.norm(ref))
    assert np.allclose(Y, scipy.linalg.solve_discrete_lyapunov(F.T, W), rtol=1e-9,
                       atol=1e-11 * np.linalg.norm(ref))
    ev = np.sort_complex(s.eigenvalues)
    assert np.allclose(ev, np.sort_complex(np.linalg.eigvals(F)), atol=1e-9)
    assert abs(s.spectral_radius - max(abs(np.linalg.eigvals(F)))) <= 1e-9
    # a first solve with noise is refined (once) back to rounding
    real = s._solve
    calls = []

    def noisy(Wr, transposed):
        out = real(Wr, transposed)
        calls.append(transposed)
        return out + (1e-6 * np.linalg.norm(out) if len(calls) == 1 else 0.0) * np.eye(n)

    with mock.patch.object(s, "_solve", noisy):
        Xn = s.solve(W)
    assert len(calls) == 2 and calls == [False, False], calls
    assert _rel(F @ Xn @ F.T + W - Xn, F @ Xn @ F.T, W, Xn) <= 1e-12
    assert np.allclose(Xn, X, rtol=1e-9, atol=1e-12 * np.linalg.norm(X))
    calls.clear()
    with mock.patch.object(s, "_solve", noisy):
        Yn = s.solve_transposed(W)
    assert calls == [True, True] and np.allclose(Yn, Y, rtol=1e-9, atol=1e-12 * np.linalg.norm(Y))
    # without noise, a second solve exactly when the first's residual is
    # above STEIN_REFINE
    calls.clear()
    with mock.patch.object(s, "_solve", lambda Wr, t: (calls.append(t), real(Wr, t))[1]):
        s.solve(W)
    X0 = real(W, False)
    X0 = (X0 + X0.T) / 2
    r0 = _rel(F @ X0 @ F.T + W - X0, F @ X0 @ F.T, W, X0)
    if abs(r0 - STEIN_REFINE) > 0.1 * STEIN_REFINE:  # (not a tie decided by rounding)
        assert len(calls) == (2 if r0 > STEIN_REFINE else 1), (calls, r0)
    record(RESULT, LABEL, "the Stein solver solves both equations", passed=True,
           instance=f"n={n} method={s.method}")


def test_the_stein_solver_refuses_its_singular_cases():
    with pytest.raises(np.linalg.LinAlgError) as info:
        SteinSolver(np.diag([2.0, 0.5]))  # 2 * 0.5 = 1: I - F kron F singular
    assert str(info.value) == "the Stein equation is singular: two eigenvalues of F multiply to 1"
    n = KRONECKER_MAX + 1
    with pytest.raises(np.linalg.LinAlgError) as info:
        SteinSolver(np.diag(np.r_[-1.0, np.full(n - 1, 0.5)]))
    assert str(info.value) == "F has the eigenvalue -1 (Cayley transform undefined)"
    e = SteinSolver(np.zeros((0, 0)))
    assert e.solve(np.zeros((0, 0))).shape == (0, 0) and e.spectral_radius == 0.0


@st.composite
def games_and_pairs(draw):
    d, m1, m2 = draw(st.integers(1, 3)), draw(st.integers(1, 2)), draw(st.integers(1, 2))
    A = draw(grid_arrays((d, d)))
    r = max(abs(np.linalg.eigvals(A)))
    A = A * (0.8 / r) if r > 1e-3 else 0.8 * np.eye(d)
    game = ZeroSumLQGame(A=A, B=draw(grid_arrays((d, m1))),
                         C=draw(grid_arrays((d, m2))),
                         Q=draw(spd_matrices(d)), Ru=draw(spd_matrices(m1)),
                         Rv=draw(spd_matrices(m2)),
                         Sigma0=draw(spd_matrices(d)))
    K = 0.1 * draw(grid_arrays((m1, d)))
    L = 0.1 * draw(grid_arrays((m2, d)))
    return game, K, L


@given(games_and_pairs())
def test_each_field_of_a_policy_evaluation_is_its_definition(data):
    game, K, L = data
    A_cl = game.A - game.B @ K - game.C @ L
    if not max(abs(np.linalg.eigvals(A_cl))) < 0.999:
        return
    ev = evaluate(game, K, L)
    Q_KL = game.Q + K.T @ game.Ru @ K - L.T @ game.Rv @ L
    for P, Sigma, wrong in ((ev.P, ev.Sigma, False), (ev.P + 1e-3 * np.eye(game.d), ev.Sigma, True),
                            (ev.P, ev.Sigma + 1e-3 * np.eye(game.d), True)):
        out = evaluation_from_solutions(game, K, L, P, Sigma)
        assert np.allclose(out.A_cl, A_cl, rtol=0, atol=1e-15) and out.P is P and out.Sigma is Sigma
        assert abs(out.spectral_radius - max(abs(np.linalg.eigvals(A_cl)))) <= 1e-12
        res_P = _rel(A_cl.T @ P @ A_cl + Q_KL - P, A_cl.T @ P @ A_cl, Q_KL, P)
        res_S = _rel(A_cl @ Sigma @ A_cl.T + game.Sigma0 - Sigma, A_cl @ Sigma @ A_cl.T,
                     game.Sigma0, Sigma)
        want = max(res_P, res_S)
        assert abs(out.residual - want) <= 1e-9 * want + 1e-15, (out.residual, want)
        assert (out.residual > 1e-8) is wrong  # a wrong P or Sigma shows
        E = (game.Ru + game.B.T @ P @ game.B) @ K - game.B.T @ P @ (game.A - game.C @ L)
        Fm = (-game.Rv + game.C.T @ P @ game.C) @ L - game.C.T @ P @ (game.A - game.B @ K)
        assert np.allclose(out.E, E, rtol=1e-12, atol=1e-14) and np.allclose(out.F, Fm, rtol=1e-12,
                                                                             atol=1e-14)
        assert np.allclose(out.grad_K, 2 * E @ Sigma, rtol=1e-12, atol=1e-14)
        assert np.allclose(out.grad_L, 2 * Fm @ Sigma, rtol=1e-12, atol=1e-14)
        assert out.cost == pytest.approx(float(np.trace(P @ game.Sigma0)), rel=1e-14)
    # the residual at the solution is rounding; evaluate() reports the same
    assert ev.residual <= 1e-12 and abs(ev.residual - evaluation_from_solutions(
        game, K, L, ev.P, ev.Sigma).residual) <= 1e-15
    # A_cl and rho given are taken as given
    given_ = evaluation_from_solutions(game, K, L, ev.P, ev.Sigma, A_cl=A_cl, spectral_radius=0.5)
    assert given_.A_cl is A_cl and given_.spectral_radius == 0.5
    with pytest.raises(NotStabilizingError) as info:
        evaluation_from_solutions(game, K, L, ev.P, ev.Sigma, spectral_radius=1.0)
    assert info.value.spectral_radius == 1.0
    assert str(info.value) == "the pair (K, L) is not stabilizing: rho(A - B K - C L) = 1 >= 1"
    record(RESULT, LABEL, "a policy evaluation's fields are their definitions", passed=True,
           instance=f"d={game.d}")


@given(st.integers(1, 4), st.sampled_from([1.0, 1.0 - 1e-9, 1.0 + 1e-9, 0.5, -1.0]))
def test_the_stabilizing_gate_is_rho_below_one_exactly(n, top):
    A_cl = np.diag(np.r_[top, np.full(n - 1, 0.25)])
    if abs(top) < 1.0:
        stein, rho = _stable_solver(A_cl)
        assert rho == pytest.approx(abs(top), abs=1e-15) and isinstance(stein, SteinSolver)
    else:
        with pytest.raises(NotStabilizingError) as info:
            _stable_solver(A_cl)
        assert info.value.spectral_radius == pytest.approx(abs(top), abs=1e-15)
        assert str(info.value) == (f"the pair (K, L) is not stabilizing: rho(A - B K - C L) = "
                                   f"{abs(top):.6g} >= 1")
    # near the boundary the radius is recomputed from the eigenvalues (not
    # the Cayley form's): a factorization reporting 1.0 for 1 - 1e-9 passes
    if top == 1.0 - 1e-9:
        with mock.patch.object(stein_mod.SteinSolver, "spectral_radius",
                               new_callable=mock.PropertyMock, return_value=1.0):
            _, rho = _stable_solver(A_cl)
        assert rho == pytest.approx(top, abs=1e-15)
