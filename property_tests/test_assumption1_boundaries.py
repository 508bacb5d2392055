r"""Assumption 1 (``assum:invertibility``) at the boundaries the code decides:
the detectability of ``(Q, A)`` behind a game with a singular ``Q``, and the
margin of (ii) behind :func:`lqverify.projections.default_zeta`.

:meth:`ZeroSumLQGame.undetectable_modes` calls an eigenvalue ``lambda`` of
``A`` with ``|lambda| >= 1 - DETECT_RTOL`` undetectable when
``sigma_min([A - lambda I; Q]) <= DETECT_RTOL max(1, ||A||_2, ||Q||_2)``.
On ``A = [[a, 0], [t, 1/2]]``, ``Q = diag(0, q)`` the smallest singular
value for ``lambda = a`` is ``t q / sigma_max`` (the determinant of
``M^T M`` is ``t^2 q^2``), so ``t`` can be put a relative ``1e-5`` either
side of the threshold (the computed ``sigma_min`` is good to about
``1e-8`` of itself there): below it the mode is undetectable, above it
detectable -- for ``a`` on
both sides of ``1``, ``||A||_2`` or ``||Q||_2`` the largest (the scale is
the spectral norm, not Frobenius, and ``1`` when both are smaller), and
``|a| = 1 - DETECT_RTOL`` exactly (counted as on the circle).

:func:`~lqverify.projections.default_zeta` is ``fraction`` times the
margin of (ii) for ``fraction`` in the open interval ``(0, 1)``; a margin
of exactly ``0`` fails (ii).

Broken inputs, rejected: the mode seen by ``Q`` a hair above the threshold
is detectable; ``fraction`` at ``0``, ``1`` or outside, and a margin of
``0``, raise errors naming the problem.
"""

import dataclasses

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from lqverify import AssumptionError, InvalidOptionError, ZeroSumLQGame, paper_case
from lqverify.game import DETECT_RTOL
from lqverify.projections import default_zeta
from lqverify.riccati import solve_gare

from ._record import record

RESULT, LABEL = "Assumption 1", "assum:invertibility"


def _game(a, t, q):
    A = np.array([[a, 0.0], [t, 0.5]])
    return ZeroSumLQGame(A=A, B=np.ones((2, 1)), C=np.ones((2, 1)), Q=np.diag([0.0, q]),
                         Ru=1.0, Rv=10.0)


def _t_for(a, q, sigma):
    """The ``t`` at which ``sigma_min([A - a I; Q]) = sigma``: ``M^T M`` has
    determinant ``t^2 q^2``, so ``sigma_min = t q / sigma_max`` (no cancellation)."""
    t = 0.0
    for _ in range(3):  # sigma_max depends on t only at second order
        tr = t * t + (0.5 - a) ** 2 + q * q
        smax = np.sqrt(0.5 * (tr + np.sqrt(tr * tr - 4.0 * (t * q) ** 2)))
        t = sigma * smax / q
    return t


@given(st.one_of(st.floats(1.0 + 1e-6, 3.0), st.floats(1.0 - 0.5 * DETECT_RTOL, 1.0)),
       st.one_of(st.floats(0.05, 0.9), st.floats(1.1, 5.0)))
def test_undetectable_modes_decide_at_the_relative_threshold(a, q):
    # The decision is made a relative 1e-5 either side of the threshold: the
    # computed sigma_min (~1e-8 of sigma_max ~ 1) carries a relative error
    # of about eps sigma_max / sigma_min ~ 1e-8.
    for side, undetectable in ((1 - 1e-5, True), (1 + 1e-5, False)):
        t0 = _t_for(a, q, DETECT_RTOL * max(1.0, a, q) * side)
        A = _game(a, t0, q).A
        scale = max(1.0, float(np.linalg.norm(A, 2)), q)  # the spectral norms, not Frobenius
        t = _t_for(a, q, DETECT_RTOL * scale * side)
        modes = _game(a, t, q).undetectable_modes()
        assert (modes.size == 1) is undetectable, (a, q, t, modes)
        if undetectable:
            assert abs(modes[0] - a) <= 1e-12
    # |a| = 1 - DETECT_RTOL exactly counts as on the circle; a Q = 0 direction there
    g = _game(1.0 - DETECT_RTOL, 0.0, q)
    assert g.undetectable_modes().tolist() == [1.0 - DETECT_RTOL]
    assert _game(float(np.nextafter(1.0 - DETECT_RTOL, 0.0)), 0.0, q).undetectable_modes().size == 0
    record(RESULT, LABEL, "undetectable modes at the relative threshold", passed=True,
           instance=f"a={a:.6g} q={q:.3g}")


@given(st.floats(1e-3, 1.0 - 1e-3))
def test_default_zeta_is_the_fraction_of_the_margin_of_ii(fraction):
    game = paper_case(1)
    sol = solve_gare(game)
    margin = sol.assumption.Q_minus_LtRvL_min_eig
    assert default_zeta(game, solution=sol, fraction=fraction) == fraction * margin
    assert default_zeta(game, fraction=fraction) == fraction * margin
    # broken: fraction outside (0, 1), named
    for bad in (0.0, -0.5, 1.0, 1.5, float(np.nextafter(0.0, -1.0))):
        with pytest.raises(InvalidOptionError, match="fraction"):
            default_zeta(game, solution=sol, fraction=bad)
    # broken: a margin of exactly 0 fails (ii) (and a negative one)
    for m in (0.0, -1e-300):
        zero = dataclasses.replace(sol, assumption=dataclasses.replace(
            sol.assumption, Q_minus_LtRvL_min_eig=m))
        with pytest.raises(AssumptionError, match=r"Assumption 1 \(ii\) fails: lambda_min"):
            default_zeta(game, solution=zero, fraction=fraction)
    # the smallest positive margin is one
    tiny = dataclasses.replace(sol, assumption=dataclasses.replace(
        sol.assumption, Q_minus_LtRvL_min_eig=5e-324))
    assert default_zeta(game, solution=tiny, fraction=fraction) == fraction * 5e-324
    record(RESULT, LABEL, "default_zeta: the fraction of the margin of (ii)", passed=True,
           margin=margin, instance=f"fraction={fraction:.3g}")
