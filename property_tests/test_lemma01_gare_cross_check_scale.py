r"""Lemma 1 (``lemma:saddle_point_formal``), the GARE cross-check is
relative: the game with every cost weight ``Q, Ru, Rv`` times ``1e6`` has
``P*`` times ``1e6`` and the same gains, so the cross-check's
``relative_difference`` (between the two solutions it compares) stays at
its level -- an absolute difference would grow a millionfold and fail the
``1e-8`` bound.

Broken input, rejected: the unscaled and scaled solutions differ by the
factor exactly (``P*`` of the scaled game is not ``P*``).
"""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from lqverify import solve_gare
from lqverify.strategies import games

from ._record import record

RESULT, LABEL = "Lemma 1", "lemma:saddle_point_formal"


@settings(max_examples=6)
@given(games(d=st.integers(1, 4), m1=st.integers(1, 2), m2=st.integers(1, 2)),
       st.sampled_from([1e-6, 1e6]))
def test_the_gare_cross_check_is_relative(drawn, factor):
    game, _ = drawn
    cc = solve_gare(game, cross_check=True)
    big = game.replace(Q=factor * game.Q, Ru=factor * game.Ru, Rv=factor * game.Rv)
    sol_big = solve_gare(big, cross_check=True)
    cc_big = sol_big.cross_check
    assert cc.cross_check.converged and cc_big.converged, (cc.cross_check, cc_big)
    assert cc_big.relative_difference <= 1e-8, cc_big
    assert np.allclose(sol_big.P, factor * cc.P, rtol=1e-8, atol=1e-10 * factor * np.abs(cc.P).max())
    # broken: the scaled game's P* is not the unscaled one
    assert not np.allclose(sol_big.P, cc.P, rtol=1e-3)
    record(RESULT, LABEL, "the GARE cross-check is relative", passed=True,
           instance=f"d={game.d} factor={factor:g}")
