r"""Lemma 13 (``lemma:perturb_Sigma_L``): under Assumption 1, for ``L, L'`` in
``Omega`` there are ``B^L_Omega, B^P_Omega, B^K_Omega > 0`` such that if
``||L' - L||`` is below the minimum ``equ:pert_Sigma_cond_bnd`` then

.. math:: \|\Sigma_{L'}^* - \Sigma_L^*\| \le
          4 (\|\tilde A_L - B K(L)\| + 1)(\mathcal B^K_\Omega \|B\| + \|C\|) \, \|L' - L\|,

i.e. ``Sigma_L* = Sigma_{K(L),L}`` is locally Lipschitz in ``L``.  ``B^P`` and
``B^K`` are the constants of Proposition 2 and Lemma 15 as their proofs
define them at ``L`` (:func:`test_prop2_P_L_perturb.paper_constants`); so the
Lipschitz constant ``B^Sigma = 4 (phi + 1)(B^K ||B|| + ||C||)`` is computable.

How it is checked, as for Proposition 2: along a drawn direction ``D``
(``||D||_2 = 1``) the quotients ``q(t) = ||Sigma_{L+tD}* - Sigma_L*||_2 / t``,
``t = r 10^-2, ..., r 10^-6`` with ``L + tD`` in ``Omega``, must

* stay bounded as ``t`` shrinks (at most twice the quotient at
  ``t = r 10^-4``, plus a rounding allowance): the local Lipschitz estimate;
* respect ``B^Sigma`` in the limit (``q(r 10^-6) <= B^Sigma (1 + 1e-3)``);
* respect ``B^Sigma`` at every ``t`` within the radius the proofs give at
  this ``L`` (the minimum of ``r_L``, the second term of ``equ:lemma_L_bnd``
  and the third term of ``equ:pert_Sigma_cond_bnd``): a pointwise check of
  the proof, stronger than the statement (whose ``B^L_Omega`` is an
  infimum over ``Omega``).

Broken variant, rejected by the first check: the perturbation scaled wrongly
(``sqrt(t r) D`` applied while dividing by ``t``), quotients growing like
``t^{-1/2}``.

Not tested: ``B^L_Omega`` itself; the bound beyond the pointwise radius.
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

RESULT, LABEL = "Lemma 13", "lemma:perturb_Sigma_L"


def _Sigma(game):
    return lambda X: solve_inner(game, X).Sigma


@given(instances())
def test_lemma13_holds(inst):
    game, zeta, L, D = inst
    c = paper_constants(game, L)
    r = omega_radius(game, L, zeta)
    radius = min(c["r_L"], c["r_K"], c["r_Sigma"])
    where = describe(game, L, r, c["B_Sigma"], radius)
    ts, q, scale = lipschitz_profile(_Sigma(game), L, D, r)
    ok, margin, growth = bounded(ts, q, scale)
    record(RESULT, LABEL, "||Sigma_{L+tD}* - Sigma_L*|| / t bounded as t -> 0", passed=ok,
           margin=margin, ratio=growth, instance=where)
    lim_ok, lim_margin, fin_ok, fin_margin, used = against_constant(
        ts, q, scale, c["B_Sigma"], radius)
    record(RESULT, LABEL, "limit quotient <= 4(phi+1)(B^K||B||+||C||)", passed=lim_ok,
           margin=lim_margin, ratio=used, instance=where)
    if fin_margin is not None:
        record(RESULT, LABEL, "quotient <= 4(phi+1)(B^K||B||+||C||) within the proof's radius",
               passed=fin_ok, margin=fin_margin, ratio=used, instance=where)
    assert ok, (q, ts)
    assert lim_ok, (q[-1], c)
    assert fin_ok, (q, ts, c)


@BROKEN_SETTINGS
@given(instances())
def test_broken_scaling_is_rejected(inst):
    game, zeta, L, D = inst
    r = omega_radius(game, L, zeta)
    ts, q, scale = lipschitz_profile(_Sigma(game), L, D, r)
    # Only where Sigma_L*'s derivative along D is visible above rounding.
    assume(q[REF] * ts[REF] > 1e3 * NOISE_REL * scale)
    ts, q, scale = lipschitz_profile(_Sigma(game), L, D, r, wrong_scale=True)
    ok, margin, growth = bounded(ts, q, scale)
    record(RESULT, LABEL, "broken: perturbation sqrt(t r) D divided by t", passed=ok,
           broken=True, margin=margin, ratio=growth,
           instance=f"d={game.d} m1={game.m1} m2={game.m2} r={r:.2e}")
    assert not ok
