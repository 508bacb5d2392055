r"""Lemma 7 (``lemma:optim_of_KL``) rests on the inner problem's DARE: for a
fixed ``L`` player 1's best response is ``K(L) = (Ru + B^T P B)^{-1} B^T P A_L``
with ``P`` the stabilizing solution of

.. math::

    P = A^T P A + Q - A^T P B (R + B^T P B)^{-1} B^T P A .

(``test_lemma07_optim_of_KL`` checks the lemma; here the solver,
:func:`lqverify.riccati.dare.solve_dare`, against that definition.)
Checked on drawn ``(A, B, Q, R)`` (``d <= 4``, ``m <= 2``, ``Q``, ``R``
positive definite, so a stabilizing solution exists whenever ``(A, B)``
is stabilizable, which the draws are almost surely):

* each field of the result is its definition: ``P`` solves the DARE (a
  relative residual below 1e-12, the formula written out here) and
  agrees with scipy's QZ, ``F`` and ``A_cl`` are the gain and closed loop,
  ``spectral_radius`` is ``rho(A_cl) < 1``, ``residual`` is
  :func:`dare_residual` at ``P`` (itself the formula, checked at a
  non-solution), the method and iteration count say what ran;
* the doubling iteration is the SDA recurrence (written out here, with the
  same stopping rule: the same number of steps and the same limit);
* Newton polishing from ``1e-4`` away converges quadratically (``||P|| <=
  1e3 max(1, ||Q||)``, so not nearly unstabilizable; at most 8 steps:
  three to rounding, and a few that change ``P`` by rounding) and never
  keeps a step that raises the residual;
* the fallbacks say so: a singular ``R`` (QZ), doubling that returns the
  anti-stabilizing solution (QZ for ``"auto"``, ``"not_stabilizing"`` for
  ``"sda"``), no stabilizing solution at all (an error).

Broken inputs: the residual check rejects ``P + 1e-6 I``; the
anti-stabilizing solution is a solution (residual at rounding) that the
status check rejects.
"""

from unittest import mock

import numpy as np
import pytest
import scipy.linalg
from hypothesis import assume, event, given
from hypothesis import strategies as st

import lqverify.riccati.dare as dare
from lqverify.errors import InvalidOptionError, NoStabilizingSolutionError
from lqverify.strategies import grid_arrays, spd_matrices

from ._record import record

RESULT, LABEL = "Lemma 7", "lemma:optim_of_KL"


def _terms(A, B, Q, R, P):
    H = R + B.T @ P @ B
    corr = A.T @ P @ B @ np.linalg.solve(H, B.T @ P @ A)
    return A.T @ P @ A, Q, corr, P


def _scipy(A, B, Q, R):
    """scipy's QZ solution, the reference; a draw it cannot reorder (too
    ill-conditioned for QZ) is not one to compare with."""
    try:
        P = scipy.linalg.solve_discrete_are(A, B, Q, R)
    except (ValueError, np.linalg.LinAlgError):
        event("scipy's QZ refused the draw")
        assume(False)
    P = (P + P.T) / 2
    # Nearly unstabilizable draws (A = I, B = [1, 2^-20]^T: a mode on the
    # unit circle that B barely reaches) have no computable stabilizing
    # solution: QZ returns an indefinite P with rho(A - B F) = 1, which
    # solve_dare reports as "not_stabilizing".  They are not this test's.
    F = np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
    if not (max(abs(np.linalg.eigvals(A - B @ F))) < 1 - 1e-6 and np.linalg.eigvalsh(P)[0] > 0):
        event("no computable stabilizing solution")
        assume(False)
    return P


def _residual(A, B, Q, R, P):
    AtPA, Q_, corr, P_ = _terms(A, B, Q, R, P)
    den = sum(np.linalg.norm(t) for t in (AtPA, Q_, corr, P_))
    return float(np.linalg.norm(AtPA + Q_ - corr - P_) / den) if den else 0.0


@st.composite
def dare_data(draw):
    d, m = draw(st.integers(1, 4)), draw(st.integers(1, 2))
    radius = draw(st.sampled_from([0.5, 1.0, 1.5]))
    A = draw(grid_arrays((d, d)))
    r = max(abs(np.linalg.eigvals(A)))
    A = A * (radius / r) if r > 1e-3 else radius * np.eye(d)
    B = draw(grid_arrays((d, m))) + np.eye(d, m)
    Q = draw(spd_matrices(d, cond=10.0))
    R = draw(spd_matrices(m, cond=10.0))
    return A, B, Q, R


def _sda_by_definition(A, G, H):
    """SDA (Chu, Fan, Lin 2005): A+ = A W^-1 A, G+ = G + A W^-1 G A^T,
    H+ = H + A^T H W^-1 A, W = I + G H; stopped as the library documents."""
    n = A.shape[0]
    norm_A = np.linalg.norm(A)
    for k in range(1, dare.SDA_MAX_ITER + 1):
        W = np.eye(n) + G @ H
        WA, WG = np.linalg.solve(W, A), np.linalg.solve(W, G)
        dH = A.T @ H @ WA
        H = (H + dH + (H + dH).T) / 2
        A_next = A @ WA
        change = np.linalg.norm(dH) / np.linalg.norm(H)
        ratio = np.linalg.norm(A_next) / norm_A if norm_A > 0 else 0.0
        if change <= dare.SDA_TOL or change * ratio**2 <= dare.SDA_TOL:
            return H, k
        G = G + A @ WG @ A.T
        G = (G + G.T) / 2
        A, norm_A = A_next, np.linalg.norm(A_next)
    raise AssertionError("the reference doubling did not converge")


@given(dare_data())
def test_each_field_of_the_dare_solution_is_its_definition(data):
    A, B, Q, R = data
    d = A.shape[0]
    ref = _scipy(A, B, Q, R)
    # scipy's QZ is the less accurate of the two on ill-conditioned draws
    # (A = 1, B = 3e-6: 1.6e-9 off the root 1/b + q/2 that doubling gets to
    # rounding): the agreement asked for grows with ||P|| / ||Q||
    rtol = 1e-10 * max(1.0, np.linalg.norm(ref, 2) / np.linalg.norm(Q, 2))
    for method in ("auto", "sda", "qz"):
        sol = dare.solve_dare(A, B, Q, R, method=method)
        P = sol.P
        assert np.array_equal(P, P.T)
        assert _residual(A, B, Q, R, P) <= 1e-12, (method, _residual(A, B, Q, R, P))
        assert np.allclose(P, ref, rtol=rtol, atol=rtol * np.linalg.norm(ref)), method
        F = np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
        assert np.allclose(sol.F, F, rtol=1e-10, atol=1e-13 * (1 + np.abs(F).max()))
        assert np.allclose(sol.A_cl, A - B @ sol.F, rtol=0, atol=1e-14 * (1 + np.abs(A).max()))
        rho = max(abs(np.linalg.eigvals(sol.A_cl)))
        assert abs(sol.spectral_radius - rho) <= 1e-12 and rho < 1.0
        assert sol.residual == dare.dare_residual(A, B, Q, R, P) <= dare.RESIDUAL_TARGET * 10
        assert sol.converged is True and sol.status == "converged" and sol.message == ""
        base = "qz" if method == "qz" else "sda"
        assert sol.method in (base, base + "+newton"), (method, sol.method)
        assert isinstance(sol.iterations, int)
        if base == "sda":
            H, k = _sda_by_definition(A, B @ np.linalg.solve(R, B.T), Q)
            assert np.allclose(H, ref, rtol=rtol, atol=rtol * np.linalg.norm(ref))
            if sol.method == "sda":
                assert sol.iterations == k, (sol.iterations, k)
                assert np.allclose(P, H, rtol=1e-12, atol=1e-14 * np.linalg.norm(H))
            else:
                assert sol.iterations > k
        elif sol.method == "qz":
            assert sol.iterations == 0
    # dare_residual is the formula, at a non-solution too; broken: P + 1e-6 I
    # (the residual check of the solution, <= 1e-13, rejects it)
    size = np.linalg.norm(ref, 2)
    for X in (ref + 1e-3 * size * np.eye(d), ref + 1e-6 * size * np.eye(d)):
        mine = _residual(A, B, Q, R, X)
        assert abs(dare.dare_residual(A, B, Q, R, X) - mine) <= 1e-6 * mine  # (cancellation)
        assert mine > 1e-13
    assert np.allclose(dare.dare_gains(A, B, R, ref),
                       np.linalg.solve(R + B.T @ ref @ B, B.T @ ref @ A), rtol=1e-10, atol=1e-14)
    record(RESULT, LABEL, "the DARE solution is its definition", passed=True,
           instance=f"d={d} m={B.shape[1]}")


@given(dare_data(), st.data())
def test_newton_polish_converges_quadratically_and_keeps_only_improvements(data, draw):
    A, B, Q, R = data
    ref = _scipy(A, B, Q, R)
    # (a nearly unstabilizable draw -- an unstable mode that B barely reaches
    # -- has a huge P and a basin of quadratic convergence far below 1e-4;
    # seen: ||P|| ~ 1e5 and a first Newton step that raised the residual)
    assume(np.linalg.norm(ref, 2) <= 1e3 * max(1.0, np.linalg.norm(Q, 2)))
    E = draw.draw(grid_arrays(A.shape), label="E")
    E = (E + E.T) / 2 + 2.0 * np.eye(A.shape[0])  # (never 0: entries are at most 1)
    P0 = ref + 1e-4 * np.linalg.norm(ref) * E / np.linalg.norm(E)
    res0 = dare.dare_residual(A, B, Q, R, P0)
    P, res, steps = dare.newton_polish(A, B, Q, R, P0, max_iter=20)
    # 1e-4 -> 1e-8 -> 1e-16, then steps that change P by rounding (seen: 7 in all)
    assert 1 <= steps <= 8 and res <= 1e-14, (steps, res)
    assert res == dare.dare_residual(A, B, Q, R, P) and res <= res0
    assert np.allclose(P, ref, rtol=1e-10, atol=1e-13 * np.linalg.norm(ref))
    # no steps asked: P0 and its residual
    P_, res_, steps_ = dare.newton_polish(A, B, Q, R, P0, max_iter=0)
    assert P_ is P0 and res_ == res0 and steps_ == 0
    # the residual given is the one compared with: claiming 0 keeps P0 (one
    # step tried, not an improvement)
    P_, res_, steps_ = dare.newton_polish(A, B, Q, R, P0, max_iter=20, residual=0.0)
    step = dare.newton_step(A, B, Q, R, P0)[0]
    if dare.dare_residual(A, B, Q, R, step) > 0.0:  # (a step can land exactly)
        assert P_ is P0 and res_ == 0.0 and steps_ == 1
    # one step at a time is the same path
    P1, r1, s1 = dare.newton_polish(A, B, Q, R, P0, max_iter=1)
    assert s1 == 1 and np.array_equal(P1, step) and r1 == dare.dare_residual(A, B, Q, R, step)


def test_the_fallbacks_of_solve_dare_say_so():
    A = np.array([[1.2]])
    B, Q, R = np.array([[1.0]]), np.array([[1.0]]), np.array([[1.0]])
    # the scalar DARE p = a^2 p + q - a^2 b^2 p^2 / (r + b^2 p) has two roots;
    # the negative one is the anti-stabilizing solution
    a, q = 1.2, 1.0
    # (r + p) p = (a^2 p + q)(r + p) - a^2 p^2  =>  p^2 + (1 - a^2 - q) p - q = 0
    c1 = 1 - a * a - q
    roots = np.roots([1.0, c1, -q])
    p_bad = float(min(roots))
    assert dare.dare_residual(A, B, Q, R, np.array([[p_bad]])) <= 1e-15
    fake = mock.patch.object(dare, "_sda", lambda A_, G_, H_: (np.array([[p_bad]]), 3))
    with fake:
        sda = dare.solve_dare(A, B, Q, R, method="sda")
        auto = dare.solve_dare(A, B, Q, R)
    assert sda.converged is False and sda.status == "not_stabilizing"
    assert sda.spectral_radius >= 1.0 and sda.method == "sda" and sda.iterations == 3
    assert auto.converged is True and auto.method.startswith("qz")
    assert auto.message == (f"doubling gave rho = {sda.spectral_radius:.6g}, relative residual "
                            f"{sda.residual:.3g}; QZ used")
    assert auto.P[0, 0] == pytest.approx(float(max(roots)), rel=1e-12)
    # a singular R: doubling cannot start
    R0 = np.zeros((1, 1))
    with pytest.raises(NoStabilizingSolutionError) as info:
        dare.solve_dare(A, B, Q, R0, method="sda")
    assert str(info.value) == "doubling failed: R is singular"
    # no stabilizing solution: an unstable mode B does not reach
    A2, B2 = np.diag([1.5, 0.5]), np.array([[0.0], [1.0]])
    for method in ("auto", "qz"):
        with pytest.raises(NoStabilizingSolutionError) as info:
            dare.solve_dare(A2, B2, np.eye(2), np.eye(1), method=method)
        assert "no stabilizing solution" in str(info.value) or "not" in str(info.value)
    with pytest.raises(InvalidOptionError) as info:
        dare.solve_dare(A, B, Q, R, method="schur")
    assert str(info.value) == "method must be one of ('auto', 'sda', 'qz'); got 'schur'"
    # doubling that fails falls back to QZ with the reason
    def failing(A_, G_, H_):
        raise dare._SDAFailure("non-finite iterate at doubling step 2")
    with mock.patch.object(dare, "_sda", failing):
        fb = dare.solve_dare(A, B, Q, R)
    assert fb.method.startswith("qz") and fb.converged
    assert fb.message == "doubling failed (non-finite iterate at doubling step 2); QZ used"
