r"""Lemma 7 (``lemma:optim_of_KL``): the Newton step of the inner DARE is
defined exactly on stabilizing gains, and the polish's stopping rule is
relative.

``P_F`` of ``equ:P_KL_Sol`` (:func:`~lqverify.riccati.dare.newton_step`,
``P_F = (A - B F)^T P_F (A - B F) + Q + F^T R F``) is the cost of the gain
``F`` only when ``A - B F`` is Schur stable, ``rho < 1`` strictly: the step
returns ``None`` at ``rho = 1`` (a rotation, whose computed spectral radius
is exactly 1.0) and at ``rho = 1.5``; broken input, rejected by the
``None`` check: ``rho = 1 - 2^-20``, where ``P_F`` exists and solves the
Stein equation.

:func:`~lqverify.riccati.dare.newton_polish` measures the change of ``P``
relatively (``||P_new - P||_F / ||P_new||_F``) and the residual relatively,
so scaling ``(Q, R, P0)`` by a power of two ``c`` (every operation then
scales exactly) scales the iterates by ``c`` bit for bit and keeps the
residuals and the steps; at ``c = 2^-60`` and ``c = 2^60`` the polish is
also the docstring's iteration step by step (as in
``test_lemma07_newton_polish_steps``).  Broken rule, rejected: the change
measured absolutely (``||P_new - P||_F``) at a scale ``c <= 2^-60`` that puts
``||c P0||_F`` below ``2^-60`` stops after one step, where the relative rule
has not yet been met.
"""

import math

import numpy as np
import pytest
from hypothesis import assume, event, given
from hypothesis import strategies as st

from lqverify.errors import NoStabilizingSolutionError
from lqverify.riccati import dare
from lqverify.riccati.dare import dare_residual, newton_polish, newton_step, solve_dare

from ._record import record
from .test_lemma07_dare import dare_data
from .test_lemma07_newton_polish_steps import _recurrence

RESULT, LABEL = "Lemma 7", "lemma:optim_of_KL"


def _rotation(theta, radius=1.0):
    c, s = np.cos(theta), np.sin(theta)
    return radius * np.array([[c, -s], [s, c]])


@pytest.mark.parametrize("A, what", [(_rotation(0.03), "rho = 1"),
                                     (np.array([[1.5]]), "rho = 1.5"),
                                     (_rotation(0.03, 1.0 - 2.0**-20), "rho = 1 - 2^-20 (broken)")])
def test_newton_step_is_defined_exactly_on_stabilizing_gains(A, what):
    n = A.shape[0]
    B, Q, R, P = np.zeros((n, 1)), np.eye(n), np.eye(1), np.eye(n)  # B = 0: F = 0, A_cl = A
    rho_def = float(np.max(np.abs(np.linalg.eigvals(A))))
    P_F, F, A_cl, rho = newton_step(A, B, Q, R, P)
    assert np.array_equal(F, np.zeros((1, n))) and np.array_equal(A_cl, A) and rho == rho_def
    if what == "rho = 1":
        assert rho_def == 1.0  # the boundary itself, not a neighbour of it
    if rho_def >= 1.0:
        assert P_F is None, what
    else:  # broken: a stabilizing gain has its P_F, the Stein solution
        assert P_F is not None
        stein = np.linalg.norm(A.T @ P_F @ A + Q - P_F) / np.linalg.norm(P_F)
        assert stein <= 1e-9, stein
    record(RESULT, LABEL, "the Newton step is defined exactly where rho(A - B F) < 1",
           passed=P_F is None, broken=rho_def < 1.0, instance=f"{what}: rho = {rho_def!r}")


def _absolute_rule_steps(A, B, Q, R, P0, max_iter):
    """The broken rule: the step-by-step iteration with ||P_new - P||_F <=
    NEWTON_STOP (not relative); steps until it stops."""
    P, res = P0, dare_residual(A, B, Q, R, P0)
    for j in range(1, max_iter + 1):
        P_new = newton_step(A, B, Q, R, P)[0]
        if P_new is None or not np.all(np.isfinite(P_new)):
            return j
        res_new = dare_residual(A, B, Q, R, P_new)
        change = np.linalg.norm(P_new - P)
        improved = res_new <= res
        if improved:
            P, res = P_new, res_new
        if change <= dare.NEWTON_STOP or not improved or res <= dare._EPS:
            return j
    return max_iter


@given(dare_data(), st.integers(0, 2**32 - 1))
def test_the_newton_polish_stopping_rule_is_relative(data, seed):
    A, B, Q, R = data
    try:
        sol = solve_dare(A, B, Q, R)
    except NoStabilizingSolutionError:  # (A, B) not stabilizable: nothing to polish
        event("no stabilizing solution")
        assume(False)
    E = np.random.default_rng(seed).standard_normal(Q.shape)
    P0 = sol.P * (1.0 + 1e-2 * (E + E.T) / 2)  # far enough for several steps
    P, res, steps = newton_polish(A, B, Q, R, P0, max_iter=50)
    for c in (2.0**-60, 2.0**60):
        Qc, Rc, P0c = c * Q, c * R, c * P0
        Pc, resc, stepsc = newton_polish(A, B, Qc, Rc, P0c, max_iter=50)
        assert stepsc == steps and resc == res and np.array_equal(Pc, c * P), (c, steps, stepsc)
        path = _recurrence(A, B, Qc, Rc, P0c, stepsc)
        assert len(path) == stepsc and path[-1][2] and not any(s for _, _, s in path[:-1])
        for j, (P_j, res_j, _) in enumerate(path, start=1):
            got_P, got_res, got_steps = newton_polish(A, B, Qc, Rc, P0c, max_iter=j)
            assert got_steps == j and got_res == res_j and np.array_equal(got_P, P_j), (c, j)
    # broken: an absolute change rule stops at once at a scale c <= 2^-60
    # that puts ||c P0||_F below 2^-60 (its first change is then below 8 eps)
    if steps >= 2:
        c = 2.0 ** (-60 - max(0, math.ceil(math.log2(float(np.linalg.norm(P0))))))
        assert _absolute_rule_steps(A, B, c * Q, c * R, c * P0, 50) == 1 < steps
    record(RESULT, LABEL, "the Newton polish's stopping rule is relative", passed=True,
           instance=f"n={A.shape[0]} m={B.shape[1]} {steps} steps")
