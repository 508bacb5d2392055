r"""Proposition 2 (``prop:P_L_Perturb``): for ``L, L'`` in ``Omega``
(``equ:def_Omega``) there are constants ``B^L_Omega, B^P_Omega > 0`` with

.. math:: \|L' - L\| \le \mathcal B^L_\Omega \implies
          \|P_{L'}^* - P_L^*\| \le \mathcal B^P_\Omega \|L' - L\|,

where the proof (after Sun 1998, Thm 4.1) gives the explicit constant
(``equ:P_L_pert_final_trash``)

.. math:: \mathcal B^P = \frac{\|C\|}{(\phi + \theta) g} + \frac{16 \|R^v L\|}{\ell} + 8 p \|C\|

with ``f, g, phi, theta, psi, ell, p`` as defined there (computed here by
:func:`property_tests._perturbation.paper_constants`, at ``L``), and
``B^L_Omega`` the infimum over ``Omega`` of the minimum of the radii
``equ:P_pert_final_trash_1_final``, ``equ:P_pert_final_trash_2_final``,
``equ:P_pert_final_trash_3_and_4_final``.

How it is checked.  Along a drawn direction ``D`` (``||D||_2 = 1``; spectral
norms throughout, as in the paper) the quotients
``q(t) = ||P_{L+tD}* - P_L*||_2 / t`` for ``t = r 10^-2, ..., r 10^-6`` (``r``
keeps ``L + tD`` in ``Omega``):

* *local Lipschitz*: every ``q(t)`` with ``t <= t_ref = r 10^-4`` is at most
  twice the largest quotient at ``t >= t_ref`` (plus a rounding allowance
  ``2 NOISE_REL ||P_L*|| / t``).  The largest, not ``q(t_ref)`` alone: ``q`` of
  a smooth map can dip near zero at ``t_ref`` where first- and second-order
  terms cancel (kept as an explicit example, the replayed database case of
  :func:`property_tests._perturbation.sign_change_instance`);
* *the paper's constant, in the limit*: ``q(t_ref) <= B^P (1 + 1e-6)`` plus
  twice the ``O(t)`` term of ``q(t_ref)``, estimated from the profile, plus
  rounding (see ``LIMIT_RTOL`` in ``_perturbation.py``).  The bound is
  claimed for ``t <= B^L_Omega > 0``, so it must hold for the limit of ``q``;
* *the paper's constant at finite t*: ``q(t) <= B^P (1 + 1e-9)`` for every
  ``t`` within the radius ``r_L`` the proof derives *at this L*
  (``r_L >= B^L_Omega``, so this checks the proof's pointwise claim, which is
  stronger than the statement).  When no ``t`` of the profile lies within
  ``r_L`` this is recorded as *not checked* (``checked=False``: counted as not checked, not as a pass).

Broken variants: (1) rejected by the first check: the perturbation scaled
wrongly (``h(t) = sqrt(t r)`` applied while dividing by ``t``), whose
quotients grow like ``t^{-1/2}`` (a factor 10 over two decades) (at draws where that is decidable: derivative above rounding and
``f`` first-order linear up to ``h = r 1e-2``,
:func:`property_tests._perturbation.broken_scaling_decidable`); (2) rejected
by the limit check: ``B^P`` with its ``||C||`` terms dropped, at ``L = 0``
(where what remains, ``16 ||Rv L|| / ell``, vanishes) and ``||C D|| >= 0.05``
(so that ``P_L*`` has a visible first-order term there).

Not tested: ``B^L_Omega`` itself (an infimum over ``Omega``, not computable);
the bound for perturbations beyond ``r_L``.  Noted, not a counterexample:
when ``C = 0`` and ``L = 0`` the pointwise ``B^P`` is ``0`` (and ``P`` moves at
second order, so ``0`` is right in the limit) and the radius
``equ:P_pert_final_trash_3_and_4_final`` is ``0`` (its numerator
``2 ||Rv L|| + (p + 1) ell ||C||`` vanishes; the proof assumes ``||C|| > 0``),
so the finite-``t`` check is not made there (recorded as not checked).
When ``B = 0`` (a valid game if ``A`` is stable) ``g = ||B Ru^-1 B^T|| = 0``
and ``B^P`` is ``+inf`` (the proof divides by ``g``): the constant checks are
then recorded as not checked; the local Lipschitz check is still made.

:func:`paper_constants` and :func:`lipschitz_profile` (in
``property_tests/_perturbation.py``) are shared with the tests of Lemma 13
and Lemma 15, whose constants are built from ``B^P``.
"""

from __future__ import annotations

from hypothesis import assume, example, given

from lqverify.riccati import solve_inner

from ._perturbation import (
    BROKEN_SETTINGS,
    assert_lipschitz,
    check_broken_scaling,
    check_broken_zero_constant,
    instances,
    lipschitz_check,
    n2,
    paper_constants,
    sign_change_instance,
    zero_B_instance,
)

RESULT, LABEL = "Proposition 2", "prop:P_L_Perturb"


def _P(game):
    return lambda X: solve_inner(game, X).P


@given(instances())
@example(sign_change_instance())
@example(zero_B_instance())
def test_prop2_holds(inst):
    game, zeta, L, D = inst
    c = paper_constants(game, L)
    chk = lipschitz_check(RESULT, LABEL, _P(game), game, zeta, L, D,
                          quantity="||P_{L+tD}* - P_L*|| / t", const=c["B_P"], radius=c["r_L"],
                          constant_name="B^P of the proof")
    assert_lipschitz(chk, c)


@BROKEN_SETTINGS
@given(instances())
def test_broken_scaling_is_rejected(inst):
    game, zeta, L, D = inst
    check_broken_scaling(RESULT, LABEL, _P(game), game, zeta, L, D)


@BROKEN_SETTINGS
@given(instances())
def test_broken_constant_is_rejected(inst):
    game, zeta, _, D = inst
    # Only where the first-order term is sizable: at L = 0 the map moves,
    # to first order along D, only through A_L = A - C L, i.e. by -C D
    # (Q - L^T Rv L is stationary there); for ||C D|| small the broken
    # constant 0 is nearly right.
    assume(n2(game.C @ D) >= 0.05)
    check_broken_zero_constant(RESULT, LABEL, _P(game), game, zeta, D,
                               name="broken: B^P without its ||C|| terms (= 0 at L = 0), limit check")
