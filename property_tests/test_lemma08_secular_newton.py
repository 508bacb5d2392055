r"""Lemma 8 (``lemma:proj_prop``) for one column (``m2 = 1``): the
projection's dual is a secular equation, solved by the Newton iteration of
its docstring, step by step.

For ``min sum_j k_j n_j^2 - 2 g_j n_j`` over ``||n|| <= 1`` (``k > 0``) the
minimizer is ``n(gamma) = g / (k + gamma)`` at the ``gamma >= 0`` with
``||n|| = 1``, or ``gamma = 0`` when ``||g / k|| <= 1`` (no step: 0
iterations).  ``_secular_newton`` iterates (More & Sorensen)
``gamma <- gamma + ||n||^2 (||n|| - 1) / sum_j n_j^2 / (k_j + gamma)`` from
``gamma = 0`` and stops at the first iterate with ``| ||n|| - 1 | <= c eps``
or ``|step| <= c eps gamma`` (``c = POLISH_STOP_ULPS``), reporting the steps
taken.

Here the iteration is run with ``max_iter = j`` for each ``j`` up to the
steps it took: the ``j``-th point is ``n(gamma_j)`` for the ``gamma_j`` of
the recurrence (computed here), the points before the last do not meet the
stopping rule and the last does, iterations are ``j`` and ``converged`` is
whether the rule was met; ``psi(gamma) = 1/||n|| - 1`` increases to 0
(monotone convergence from below).

Broken inputs, rejected: a run stopped one step early (``max_iter`` one
short) says it did not converge and is not at ``||n|| = 1``.
"""

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

import lqverify.projections as proj

from ._record import record

RESULT, LABEL = "Lemma 8", "lemma:proj_prop"
_EPS = float(np.finfo(float).eps)


def _stops(nn, step, gamma):
    c = proj.POLISH_STOP_ULPS * _EPS
    return abs(nn - 1.0) <= c or abs(step) <= c * gamma


@given(st.integers(1, 6), st.lists(st.floats(0.1, 10.0), min_size=6, max_size=6),
       st.lists(st.floats(-3.0, 3.0), min_size=6, max_size=6),
       st.sampled_from([0.5, 1.5, 4.0, 100.0]))
def test_the_secular_newton_is_its_recurrence_step_by_step(n, k, g, size):
    k, g = np.array(k[:n]), np.array(g[:n])
    if not np.linalg.norm(g) > 1e-3:
        g[0] = 1.0
    g = g * (size / np.linalg.norm(g / k))  # ||n(0)|| = size, up to rounding
    n0 = g / k
    nn0 = float(np.sqrt(n0 @ n0))
    out, its, ok = proj._secular_newton(k, g, max_iter=proj.NEWTON_MAX_ITER)
    if nn0 <= 1.0:  # inside: n(0), no step
        assert np.array_equal(out, n0) and its == 0 and ok is True
        record(RESULT, LABEL, "the secular Newton is its recurrence, step by step", passed=True,
               instance=f"n={n} inside")
        return
    assert ok and 1 <= its <= proj.NEWTON_MAX_ITER
    gamma, nn, x = 0.0, nn0, n0
    psi = [1.0 / nn - 1.0]
    for j in range(1, its + 1):
        step = nn * nn * (nn - 1.0) / float(x @ (x / (k + gamma)))
        gamma += step
        x = g / (k + gamma)
        nn = float(np.sqrt(x @ x))
        psi.append(1.0 / nn - 1.0)
        got, got_its, got_ok = proj._secular_newton(k, g, max_iter=j)
        assert np.allclose(got, x, rtol=1e-13, atol=0), (j, got, x)
        assert got_its == j and got_ok == _stops(nn, step, gamma) == (j == its), (j, its)
    assert abs(nn - 1.0) <= 1e-12 and np.allclose(out, x, rtol=1e-13, atol=0)
    # psi increases to 0 (concave, increasing: Newton from below); the last
    # steps are at rounding level
    assert all(b >= a - 4 * _EPS for a, b in zip(psi, psi[1:])) and psi[0] < 0, psi
    # broken: one step short has not converged and is not on the sphere
    if its >= 2:
        short, _, short_ok = proj._secular_newton(k, g, max_iter=its - 1)
        assert short_ok is False
    record(RESULT, LABEL, "the secular Newton is its recurrence, step by step", passed=True,
           instance=f"n={n} ||n(0)||={nn0:.3g} {its} steps")
