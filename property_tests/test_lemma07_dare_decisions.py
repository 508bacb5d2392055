r"""Lemma 7 (``lemma:optim_of_KL``), the DARE solver's decisions at their
boundaries and its step accounting.

:func:`lqverify.riccati.dare.solve_dare` polishes with Newton when the
relative residual is above ``RESIDUAL_TARGET`` (not at it), keeps the
polish only if it lowered the residual, and reports as ``iterations`` the
doubling steps plus the Newton steps attempted; with ``method="auto"`` it
accepts doubling's solution only when ``rho(A - B F) < 1`` (not ``= 1``)
and the residual is at most ``NON_SOLUTION_RESIDUAL``, else it solves by QZ
(with the same Newton budget) and says why; a solution is ``converged``
exactly when ``rho < 1``.  Each is checked here at the threshold (the
threshold set to the value the draw produces, or the spectral radius
replaced by exactly 1) and one step past it, and the counts against
:func:`~lqverify.riccati.dare.newton_polish` and the doubling of
``test_lemma07_dare`` (the SDA recurrence, stopping rule included), with
``A = 0`` too (then doubling stops at its first step: ``P = Q``).

Broken inputs, rejected: ``rho`` exactly 1 is not stabilizing; a residual
at the target is not polished, one ulp above it is.
"""

from unittest import mock

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from lqverify.riccati import dare

from ._record import record
from .test_lemma07_dare import _scipy, _sda_by_definition, dare_data

RESULT, LABEL = "Lemma 7", "lemma:optim_of_KL"


def _doubling(A, B, Q, R):
    return dare._sda(A, dare.symmetrize(B @ np.linalg.solve(R, B.T)), Q)


@given(dare_data(), st.sampled_from([0, 1, 2, 50]))
def test_the_dare_solution_counts_doubling_and_newton_steps(data, max_newton):
    A, B, Q, R = data
    _scipy(A, B, Q, R)  # (only draws with a computable stabilizing solution)
    P_sda, k = _doubling(A, B, Q, R)
    H, k_ref = _sda_by_definition(A, B @ np.linalg.solve(R, B.T), Q)
    assert k == k_ref
    res0 = dare.dare_residual(A, B, Q, R, P_sda)
    # the target at the residual itself: no polish (<= target); one ulp below: polished
    with mock.patch.object(dare, "RESIDUAL_TARGET", res0):
        at = dare.solve_dare(A, B, Q, R, method="sda", max_newton=max_newton)
    assert at.method == "sda" and at.iterations == k and np.array_equal(at.P, P_sda)
    assert at.residual == res0
    with mock.patch.object(dare, "RESIDUAL_TARGET", float(np.nextafter(res0, 0.0))):
        sol = dare.solve_dare(A, B, Q, R, method="sda", max_newton=max_newton)
    if max_newton == 0 or res0 == 0.0:
        assert sol.method == "sda" and sol.iterations == k and np.array_equal(sol.P, P_sda)
    else:
        P_new, res_new, steps = dare.newton_polish(A, B, Q, R, P_sda, max_iter=max_newton)
        assert 1 <= steps <= max_newton and sol.iterations == k + steps, (sol.iterations, k, steps)
        if res_new < res0:  # kept only if it lowered the residual
            assert sol.method == "sda+newton" and np.array_equal(sol.P, P_new)
            assert sol.residual == res_new
        else:
            assert sol.method == "sda" and np.array_equal(sol.P, P_sda) and sol.residual == res0
    assert sol.converged is True and sol.status == "converged"
    record(RESULT, LABEL, "solve_dare counts doubling and Newton steps", passed=True,
           ratio=sol.iterations, instance=f"d={A.shape[0]} max_newton={max_newton}")


@given(dare_data())
def test_the_stabilizing_decisions_at_rho_one(data):
    A, B, Q, R = data
    _scipy(A, B, Q, R)
    ref = dare.solve_dare(A, B, Q, R, method="sda")
    assert ref.spectral_radius < 1.0 and ref.converged is True
    # broken: the spectral radius exactly 1 -- not stabilizing, whichever method
    with mock.patch.object(dare, "spectral_radius", lambda X: 1.0):
        for method in ("sda", "qz"):
            one = dare.solve_dare(A, B, Q, R, method=method, max_newton=0)
            assert one.converged is False and one.status == "not_stabilizing", method
            assert one.method == method and one.spectral_radius == 1.0
        auto = dare.solve_dare(A, B, Q, R, max_newton=0)
    # auto does not accept doubling's solution there: QZ (no Newton: the budget is passed on)
    assert auto.method == "qz" and auto.iterations == 0 and auto.converged is False
    assert auto.message == (f"doubling gave rho = 1, relative residual {ref.residual:.3g}; "
                            "QZ used")
    # the residual at NON_SOLUTION_RESIDUAL: accepted; one ulp below it: QZ
    for limit, used in ((ref.residual, "sda"), (float(np.nextafter(ref.residual, 0.0)), "qz")):
        with mock.patch.object(dare, "NON_SOLUTION_RESIDUAL", limit):
            got = dare.solve_dare(A, B, Q, R, max_newton=0)
        if ref.residual > 0.0 or used == "sda":
            assert got.method == used, (limit, got.method, got.message)
    # QZ after doubling gets the same Newton budget: with the target at 0 it polishes
    with mock.patch.object(dare, "spectral_radius", lambda X: 1.0), \
            mock.patch.object(dare, "RESIDUAL_TARGET", 0.0):
        qz = dare.solve_dare(A, B, Q, R, method="qz", max_newton=2)
        again = dare.solve_dare(A, B, Q, R, max_newton=2)
    assert again.iterations == qz.iterations and again.method == qz.method
    record(RESULT, LABEL, "solve_dare at rho = 1", passed=True, instance=f"d={A.shape[0]}")


@given(dare_data())
def test_doubling_with_a_zero_state_matrix_stops_at_once(data):
    _, B, Q, R = data
    A = np.zeros_like(Q)
    sol = dare.solve_dare(A, B, Q, R, method="sda")
    # A = 0: P = Q solves the DARE; the first doubling step changes nothing after it
    H, k = _sda_by_definition(A, B @ np.linalg.solve(R, B.T), Q)
    assert k == 1 and sol.iterations == 1 and sol.method == "sda"
    assert np.array_equal(sol.P, dare.symmetrize(Q)) and sol.spectral_radius == 0.0
    record(RESULT, LABEL, "doubling with A = 0 stops at once", passed=True,
           instance=f"d={A.shape[0]}")
