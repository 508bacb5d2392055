r"""Lemma 8 (``lemma:proj_prop``): the KKT residual of the projection counts
infeasibility, the third of its docstring's four residuals.

:func:`~lqverify.projections.kkt_residual` is the largest of a relative
stationarity residual, a complementarity residual, the infeasibility
``max(0, -omega_margin) / (||Q||_2 + ||L^T Rv L||_2 + zeta)`` and the
negative part of ``Lam``.  At ``L~ = L`` with ``Lam = 0`` the first,
second and fourth vanish, so the residual *is* the infeasibility: checked
against the formula for ``L = c L~`` (``L~`` is 1.5 or 3 times a boundary
point of ``Omega``, so ``c = 1/3`` is inside or on the boundary, where it
is 0, and ``c = 1, 2`` outside), in every metric.

Broken inputs, rejected: a point outside ``Omega`` has a positive residual
although it is stationary for itself.
"""

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from lqverify.projections import kkt_residual, omega_margin

from ._record import record
from .test_lemma08_proj_solvers import projection_problems

RESULT, LABEL = "Lemma 8", "lemma:proj_prop"


@given(projection_problems(), st.sampled_from([1 / 3, 2 / 3, 1.0, 2.0]))
def test_the_kkt_residual_of_a_stationary_point_is_its_infeasibility(p, c):
    game, zeta, L_tilde, kw = p  # L~ is 1.5 or 3 times a boundary point
    L = c * L_tilde
    zero = np.zeros((game.d, game.d))
    res = kkt_residual(game, L, L, zero, zeta=zeta, **kw)
    margin = omega_margin(game, L, zeta)
    LRL = L.T @ game.Rv @ L
    expect = max(0.0, -margin) / (np.linalg.norm(game.Q, 2) + np.linalg.norm(LRL, 2) + zeta)
    assert abs(res - expect) <= 1e-12 * max(expect, 1e-300) + 1e-15, (res, expect, c)
    if margin < -1e-9 * np.linalg.norm(game.Q, 2):  # outside (broken): positive
        assert res > 0
    record(RESULT, LABEL, "the KKT residual of a stationary point is its infeasibility",
           passed=True, instance=f"d={game.d} m2={game.m2} {kw['kind']} c={c:.3g}")
