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
at ``L`` as in its proof (:func:`property_tests._perturbation.paper_constants`).

How it is checked, as for Proposition 2: along a drawn direction ``D``
(``||D||_2 = 1``) the quotients ``q(t) = ||K(L + tD) - K(L)||_2 / t``,
``t = r 10^-2, ..., r 10^-6`` with ``L + tD`` in ``Omega``, must

* stay bounded as ``t -> 0`` (local Lipschitz: at most twice the largest
  quotient at ``t >= t_ref = r 10^-4``, plus a rounding allowance; the
  replayed sign-change case :func:`property_tests._perturbation.sign_change_instance`
  is kept as an explicit example);
* respect ``B^K`` in the limit, read at ``t_ref``:
  ``q(t_ref) <= B^K (1 + 1e-6)`` plus twice the measured ``O(t)`` term plus
  rounding (``LIMIT_RTOL`` in ``_perturbation.py``);
* respect ``B^K`` at every ``t`` within the radius the proofs give at this
  ``L`` (``min{r_L, equ:lemma_L_bnd's second term}``, ``r_L >= B^L_Omega``:
  a pointwise check of the proof, stronger than the statement).  When no
  ``t`` of the profile lies within it, this is recorded as *not checked*
  (``checked=False``: counted as not checked, not as a pass).

Broken variants: (1) rejected by the first check: the perturbation scaled
wrongly (``sqrt(t r) D`` applied while dividing by ``t``) (at draws where that is decidable: derivative above rounding and
``f`` first-order linear up to ``h = r 1e-2``,
:func:`property_tests._perturbation.broken_scaling_decidable`); (2) rejected by
the limit check: ``B^K`` with the ``||C||`` terms (its own and ``B^P``'s)
dropped, at ``L = 0`` where it vanishes, for ``||C D|| >= 0.05`` and ``||B|| >= 0.05``
(``K`` then has a visible first-order term).

Not tested: ``B^L_Omega`` (an infimum over ``Omega``); the bound beyond the
pointwise radius.  When ``C = 0``: ``B^P``'s first term is ``0 / positive = 0``
and ``B^P = 16 ||Rv L|| / ell``; the second radius of ``equ:lemma_L_bnd`` is
``||B|| B^P phi / 0``, ``+inf`` when ``L != 0`` (then ``B^P > 0``) but
``0 / 0`` when also ``L = 0`` (then ``B^P = B^K = 0``).  The code reads
``0 / 0`` as ``0``, so at ``C = 0, L = 0`` no ``t`` lies within the radius and
the finite-``t`` check is not made: recorded as not checked.  (The limit check
is made there: ``K`` moves at second order, so ``B^K = 0`` is right in the limit.)
When ``B = 0`` (a valid game if ``A`` is stable) ``B^P = +inf`` (the proof
divides by ``g = ||B Ru^-1 B^T|| = 0``) and ``B^K = 0 * inf`` is undefined:
the constant checks are recorded as not checked (``K`` is then constant,
and the local Lipschitz check is still made).
"""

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

RESULT, LABEL = "Lemma 15", "lemma:K_L_Perturb"


def _K(game):
    return lambda X: solve_inner(game, X).K


@given(instances())
@example(sign_change_instance())
@example(zero_B_instance())
def test_lemma15_holds(inst):
    game, zeta, L, D = inst
    c = paper_constants(game, L)
    chk = lipschitz_check(RESULT, LABEL, _K(game), game, zeta, L, D,
                          quantity="||K(L+tD) - K(L)|| / t", const=c["B_K"],
                          radius=min(c["r_L"], c["r_K"]), constant_name="B^K of the proof")
    assert_lipschitz(chk, c)


@BROKEN_SETTINGS
@given(instances())
def test_broken_scaling_is_rejected(inst):
    game, zeta, L, D = inst
    check_broken_scaling(RESULT, LABEL, _K(game), game, zeta, L, D)


@BROKEN_SETTINGS
@given(instances())
def test_broken_constant_is_rejected(inst):
    game, zeta, _, D = inst
    # Only where the first-order term is sizable: at L = 0 the map moves,
    # to first order along D, only through A_L = A - C L, i.e. by -C D
    # (Q - L^T Rv L is stationary there); for ||C D|| small the broken
    # constant 0 is nearly right.
    assume(n2(game.C @ D) >= 0.05)
    # ... and only with a sizable B: K(L) = (Ru + B^T P B)^-1 B^T P A_L is 0
    # for every L when B = 0 (then the constant 0 is right).
    assume(n2(game.B) >= 0.05)
    check_broken_zero_constant(RESULT, LABEL, _K(game), game, zeta, D,
                               name="broken: B^K without the ||C|| terms (= 0 at L = 0), limit check")
