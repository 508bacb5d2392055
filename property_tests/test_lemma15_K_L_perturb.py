r"""Lemma 15 (``lemma:K_L_Perturb``): for ``L, L'`` in ``Omega``, if

.. math:: \|L' - L\| \le \min\Big\{\mathcal B^L_\Omega,
          \frac{\|B\| (\mathcal B^P_\Omega \|\tilde A_L - B K(L)\| + \|P_L^*\| \|C\|)}
               {\mathcal B^P_\Omega \|B\| \|C\|}\Big\}
          \quad(\text{equ:lemma\_L\_bnd})

then

.. math:: \|K(L') - K(L)\| \le \mathcal B^K \|L' - L\|, \qquad
          \mathcal B^K = \frac{2 \|B\| (\mathcal B^P_\Omega \|\tilde A_L - B K(L)\| + \|P_L^*\| \|C\|)}
                              {\sigma_{\min}(R^u)},

with ``B^P`` the constant of Proposition 2 (``prop:P_L_Perturb``), computed
at ``L`` as in its proof (:func:`test_prop2_P_L_perturb.paper_constants`).

How it is checked, as for Proposition 2: along a drawn direction ``D``
(``||D||_2 = 1``) the quotients ``q(t) = ||K(L + tD) - K(L)||_2 / t``,
``t = r 10^-2, ..., r 10^-6`` with ``L + tD`` in ``Omega``, must

* stay bounded as ``t -> 0`` (local Lipschitz: at most twice the quotient at
  ``t = r 10^-4``, plus a rounding allowance);
* respect ``B^K`` in the limit (``q(r 10^-6) <= B^K (1 + 1e-3)``: the bound is
  claimed for all small enough ``t`` and the quotients have converged);
* respect ``B^K`` at every ``t`` within the radius the proofs give at this
  ``L`` (``min{r_L, equ:lemma_L_bnd's second term}``, ``r_L >= B^L_Omega``:
  a pointwise check of the proof, stronger than the statement).

Broken variant, rejected by the first check: the perturbation scaled wrongly
(``sqrt(t r) D`` applied while dividing by ``t``).

Not tested: ``B^L_Omega`` (an infimum over ``Omega``); the bound beyond the
pointwise radius.  When ``C = 0`` both ``B^K``'s second radius and ``B^P``'s
first term involve ``0 / 0``; they are treated as ``+inf`` and ``0``.
"""

import numpy as np
from hypothesis import assume, given

from lqverify.riccati import solve_inner

from ._record import record
from .test_prop2_P_L_perturb import (
    BROKEN_SETTINGS,
    NOISE_REL,
    REF,
    against_constant,
    bounded,
    describe,
    instances,
    lipschitz_profile,
    omega_radius,
    paper_constants,
)

RESULT, LABEL = "Lemma 15", "lemma:K_L_Perturb"


def _K(game):
    return lambda X: solve_inner(game, X).K


@given(instances())
def test_lemma15_holds(inst):
    game, zeta, L, D = inst
    c = paper_constants(game, L)
    r = omega_radius(game, L, zeta)
    radius = min(c["r_L"], c["r_K"])
    where = describe(game, L, r, c["B_K"], radius)
    ts, q, scale = lipschitz_profile(_K(game), L, D, r)
    ok, margin, growth = bounded(ts, q, scale)
    record(RESULT, LABEL, "||K(L+tD) - K(L)|| / t bounded as t -> 0", passed=ok, margin=margin,
           ratio=growth, instance=where)
    lim_ok, lim_margin, fin_ok, fin_margin, used = against_constant(ts, q, scale, c["B_K"], radius)
    record(RESULT, LABEL, "limit quotient <= B^K of the proof", passed=lim_ok, margin=lim_margin,
           ratio=used, instance=where)
    if fin_margin is not None:
        record(RESULT, LABEL, "quotient <= B^K within the proof's radius at L", passed=fin_ok,
               margin=fin_margin, ratio=used, instance=where)
    assert ok, (q, ts)
    assert lim_ok, (q[-1], c)
    assert fin_ok, (q, ts, c)


@BROKEN_SETTINGS
@given(instances())
def test_broken_scaling_is_rejected(inst):
    game, zeta, L, D = inst
    r = omega_radius(game, L, zeta)
    ts, q, scale = lipschitz_profile(_K(game), L, D, r)
    # Only where K's derivative along D is visible above rounding.
    assume(q[REF] * ts[REF] > 1e3 * NOISE_REL * scale)
    ts, q, scale = lipschitz_profile(_K(game), L, D, r, wrong_scale=True)
    ok, margin, growth = bounded(ts, q, scale)
    record(RESULT, LABEL, "broken: perturbation sqrt(t r) D divided by t", passed=ok,
           broken=True, margin=margin, ratio=growth,
           instance=f"d={game.d} m1={game.m1} m2={game.m2} r={r:.2e}")
    assert not ok
