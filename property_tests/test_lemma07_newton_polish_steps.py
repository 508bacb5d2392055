r"""Lemma 7 (``lemma:optim_of_KL``): the Newton polish of the Riccati
solution is its docstring's iteration, step by step.

The inner problem's ``P_K`` solves a DARE; :func:`~lqverify.riccati.dare.newton_polish`
refines a solution by Newton (Hewer-Kleinman) steps
(:func:`~lqverify.riccati.dare.newton_step`) while they lower the residual
(:func:`~lqverify.riccati.dare.dare_residual`): it stops at the first step
that raises the residual (not kept), changes ``P`` by at most
``NEWTON_STOP`` relatively (``||P_new - P||_F / ||P_new||_F``), or reaches
a residual of at most machine epsilon, and reports the steps attempted.

Here the polish is run with ``max_iter = j`` for each ``j`` up to the
steps it took, from a perturbed solution ``P* (1 + s E)``: the ``j``-th
result is the recurrence ``P_j = newton_step(P_{j-1})`` computed here
(kept only when its residual is not larger), the stopping rule holds at the
last step and at no earlier one, and the steps reported are ``j``.  The
Riccati data are also scaled by ``10^6`` (the rule is relative).  (In these
draws the polish stops on a residual that no longer falls or reaches
``eps``; the change criterion has not been seen to decide alone.)

Broken inputs, rejected: a start far from the solution (``s = 10^-2``)
needs more than one step, and one step short has not met the rule.
"""

import numpy as np
from hypothesis import assume, event, given
from hypothesis import strategies as st

from lqverify.errors import NoStabilizingSolutionError
from lqverify.riccati import dare
from lqverify.riccati.dare import dare_residual, newton_polish, newton_step, solve_dare

from ._record import record
from .test_lemma07_dare import dare_data

RESULT, LABEL = "Lemma 7", "lemma:optim_of_KL"
_EPS = float(np.finfo(float).eps)


def _recurrence(A, B, Q, R, P0, j_max):
    """The docstring's iteration: per step (P kept, residual kept, stop)."""
    P, res = P0, dare_residual(A, B, Q, R, P0)
    out = []
    for _ in range(j_max):
        try:
            P_new = newton_step(A, B, Q, R, P)[0]
        except np.linalg.LinAlgError:  # undefined: stop, nothing kept
            P_new = None
        if P_new is None or not np.all(np.isfinite(P_new)):
            out.append((P, res, True))
            break
        res_new = dare_residual(A, B, Q, R, P_new)
        change = np.linalg.norm(P_new - P) / np.linalg.norm(P_new)
        improved = res_new <= res
        if improved:
            P, res = P_new, res_new
        out.append((P, res, change <= dare.NEWTON_STOP or not improved or res <= _EPS))
        if out[-1][2]:
            break
    return out


@given(dare_data(), st.sampled_from([1e-10, 1e-6, 1e-2]), st.sampled_from([1.0, 1e6]),
       st.integers(0, 2**32 - 1))
def test_the_newton_polish_is_its_iteration_step_by_step(data, s, scale, seed):
    A, B, Q, R = data
    Q, R = scale * Q, scale * R
    try:
        sol = solve_dare(A, B, Q, R)
    except NoStabilizingSolutionError:  # (A, B) not stabilizable: no solution to polish
        event("no stabilizing solution")
        assume(False)
    E = np.random.default_rng(seed).standard_normal(Q.shape)
    P0 = sol.P * (1.0 + s * (E + E.T) / 2)
    P, res, steps = newton_polish(A, B, Q, R, P0, max_iter=50)  # solve_dare's max_newton
    path = _recurrence(A, B, Q, R, P0, steps)
    assert len(path) == steps and path[-1][2], (steps, [p[2] for p in path])
    assert not any(stop for _, _, stop in path[:-1])
    for j, (P_j, res_j, _) in enumerate(path, start=1):
        got_P, got_res, got_steps = newton_polish(A, B, Q, R, P0, max_iter=j)
        assert got_steps == j and got_res == res_j, (j, got_res, res_j)
        assert np.array_equal(got_P, P_j), j
    assert np.array_equal(P, path[-1][0]) and res == path[-1][1]
    assert res <= max(1e-12, dare_residual(A, B, Q, R, P0))
    # broken: far from the solution one step is not enough
    if s == 1e-2:
        assert steps >= 2 and not path[0][2]
    record(RESULT, LABEL, "the Newton polish is its iteration, step by step", passed=True,
           instance=f"n={A.shape[0]} m={B.shape[1]} s={s:g} scale={scale:g} {steps} steps")
