r"""Lemma 13 (``lemma:perturb_Sigma_L``): under Assumption 1, for ``L, L'`` in
``Omega`` there are ``B^L_Omega, B^P_Omega, B^K_Omega > 0`` such that if
``||L' - L||`` is below the minimum ``equ:pert_Sigma_cond_bnd`` then

.. math:: \|\Sigma_{L'}^* - \Sigma_L^*\| \le
          4 (\|\tilde A_L - B K(L)\| + 1)(\mathcal B^K_\Omega \|B\| + \|C\|) \, \|L' - L\|,

i.e. ``Sigma_L* = Sigma_{K(L),L}`` is locally Lipschitz in ``L``.  ``B^P`` and
``B^K`` are the constants of Proposition 2 and Lemma 15 as their proofs
define them at ``L`` (:func:`property_tests._perturbation.paper_constants`),
so ``B^Sigma = 4 (phi + 1)(B^K ||B|| + ||C||)`` (``phi = ||A - B K(L) - C L||``)
is computable.

**The statement is false as written.**  ``B^Sigma`` does not depend on
``Sigma0``, while ``Sigma_L* = T_L*(Sigma0)`` is linear in ``Sigma0``
(``P_L*``, ``K(L)``, ``Omega`` are not): scaling ``Sigma0`` by ``s`` scales the
left side by ``s`` and leaves the right side alone.  The proof (tex
~l.2310-2328) ends at ``||F_{L'}* - F_L*|| <= B^Sigma ||L' - L||`` and never
applies Lemma 18 (``lemma:lemma_20_ge_rong``), which the text before it
announces (``||Sigma_{L'}* - Sigma_L*|| = ||(T_{L'}* - T_L*)(Sigma0)||``).
Explicit counterexample (:func:`test_lemma13_paper_constant_counterexample`):
``d = 1``, ``A = 0.9``, ``B = 1``, ``C = 0.3``, ``Q = Ru = Rv = 1``,
``Sigma0 = 1e4``, ``L = 0.3`` (in ``Omega``, ``zeta = 0.485``), ``D = 1``: the
quotient is ``225.7`` (limit) vs ``B^Sigma = 37.76``, at every ``t`` of the
profile, all within the proof's radius ``0.043``; with ``Sigma0 = 1`` the same
instance satisfies it (quotient ``0.0226``).

**Corrected constant** (what is checked).  Completing the proof with Lemma 18:
if in addition ``||L' - L|| <= 1 / (2 ||T_L*|| B^Sigma)``, then
``||T_L*|| ||F_{L'}* - F_L*|| <= 1/2``, both pairs are stabilizing (``L, L'`` in
``Omega``), and Lemma 18 with ``Sigma = Sigma0`` (``T_L*(Sigma0) = Sigma_L*``) gives

.. math:: \|\Sigma_{L'}^* - \Sigma_L^*\| \le 2 \|\mathcal T_L^*\| \|\mathcal F_{L'}^* - \mathcal F_L^*\|
          \|\Sigma_L^*\| \le 2 \|\mathcal T_L^*\| \|\Sigma_L^*\| \mathcal B^\Sigma \|L' - L\|,

with ``||T_L*|| = ||T_L*(I)||_2`` (``T_L*`` is a positive map; computed by
:func:`property_tests.test_lemma16_T_L_norm_bnd.T_norm`).  A uniform version
follows from Lemmas 16 and 11 (``||T_L*|| <= C~(L) / (mu zeta)``,
``||Sigma_L*|| <= C~(L) / zeta``), both linear in ``Sigma0``'s scale: not tested.

How it is checked, as for Proposition 2: ``Sigma0`` is rescaled by
``s = 10^u``, ``u`` uniform in ``[-2, 4]`` (so the property sees
``Sigma0``-dependence); along a drawn direction ``D`` (``||D||_2 = 1``) the
quotients ``q(t) = ||Sigma_{L+tD}* - Sigma_L*||_2 / t``,
``t = r 10^-2, ..., r 10^-6`` with ``L + tD`` in ``Omega``, must

* stay bounded as ``t`` shrinks (at most twice the largest quotient at
  ``t >= t_ref = r 10^-4``, plus a rounding allowance): the local Lipschitz
  estimate; the replayed sign-change case
  (:func:`property_tests._perturbation.sign_change_instance`), where ``q``
  dips at ``t_ref``, is an explicit example;
* respect the corrected constant ``2 ||T_L*|| ||Sigma_L*|| B^Sigma`` in the
  limit (read at ``t_ref``: ``(1 + 1e-6)`` plus twice the measured ``O(t)``
  term plus rounding, ``LIMIT_RTOL`` in ``_perturbation.py``) and at every
  ``t`` within the corrected radius (``r_L``, the second term of
  ``equ:lemma_L_bnd``, the third of ``equ:pert_Sigma_cond_bnd`` and
  ``1 / (2 ||T_L*|| B^Sigma)``, all at this ``L``: a pointwise check of the
  completed proof).  No ``t`` within the radius is recorded as *not checked*
  (``checked=False``: counted as not checked, not as a pass; e.g. ``C = 0, L = 0``, radius ``0/0``).
  When ``B = 0`` (valid if ``A`` is stable) ``B^P = +inf`` (the proof divides
  by ``g = ||B Ru^-1 B^T|| = 0``), ``B^K = 0 * inf`` and hence ``B^Sigma`` are
  undefined: both constant checks are recorded as not checked.

Also recorded per instance, not asserted: the check "paper's constant as
stated (counterexamples expected: Sigma0-dependence)", ``B^Sigma`` itself
(limit and within the paper's radius); its failures are recorded as
counterexamples to the paper's statement.

Broken inputs: the perturbation scaled wrongly (``sqrt(t r) D`` applied while
dividing by ``t``, quotients growing like ``t^{-1/2}``), rejected by the
local Lipschitz check (at draws where it is decidable:
:func:`property_tests._perturbation.broken_scaling_decidable`); the paper's constant ``B^Sigma`` at the counterexample,
rejected by the same constant check (``against_constant``) that the corrected
constant passes there.

Not tested: ``B^L_Omega`` itself; the bounds beyond the pointwise radii; the
uniform (``Omega``-wide) form of the corrected constant.
"""

import numpy as np
from hypothesis import example, given

from lqverify.game import ZeroSumLQGame
from lqverify.projections import default_zeta
from lqverify.riccati import solve_inner

from ._perturbation import (
    BROKEN_SETTINGS,
    REF,
    against_constant,
    assert_lipschitz,
    check_broken_scaling,
    constant_not_finite_reason,
    describe,
    instances,
    lipschitz_check,
    lipschitz_profile,
    n2,
    omega_radius,
    paper_constants,
    sign_change_instance,
    zero_B_instance,
)
from ._record import record
from ._operators import T_norm

RESULT, LABEL = "Lemma 13", "lemma:perturb_Sigma_L"
PAPER = "paper's constant as stated (counterexamples expected: Sigma0-dependence)"
CORRECTED = "2||T_L*|| ||Sigma_L*|| B^Sigma (corrected, via Lemma 18)"


def _Sigma(game):
    return lambda X: solve_inner(game, X).Sigma


def counterexample_instance(sigma0=1e4):
    """The reviewer's counterexample (``Sigma0 = 1e4``; ``sigma0 = 1`` satisfies the bound)."""
    M = lambda x: np.array([[float(x)]])  # noqa: E731
    game = ZeroSumLQGame(A=M(0.9), B=M(1.0), C=M(0.3), Q=M(1.0), Ru=M(1.0), Rv=M(1.0),
                         Sigma0=M(sigma0), name="Lemma 13 counterexample")
    return game, default_zeta(game), M(0.3), M(1.0)


def _constants(game, L):
    """Paper constants plus the corrected ``B^Sigma`` and its radius at ``L``."""
    inn = solve_inner(game, L)
    c = paper_constants(game, L, inn)
    nT = T_norm(game.A - game.B @ inn.K - game.C @ L)
    c["T"], c["Sigma"] = nT, n2(inn.Sigma)
    c["radius"] = min(c["r_L"], c["r_K"], c["r_Sigma"])
    c["B_corr"] = 2.0 * nT * c["Sigma"] * c["B_Sigma"]
    lemma18 = 1.0 / (2.0 * nT * c["B_Sigma"]) if c["B_Sigma"] > 0 else np.inf
    c["radius_corr"] = min(c["radius"], lemma18)
    return c


@given(instances(sigma0_scale=True))
@example(sign_change_instance())
@example(zero_B_instance())
@example(counterexample_instance())
def test_lemma13_holds(inst):
    game, zeta, L, D = inst
    c = _constants(game, L)
    chk = lipschitz_check(RESULT, LABEL, _Sigma(game), game, zeta, L, D,
                          quantity="||Sigma_{L+tD}* - Sigma_L*|| / t", const=c["B_corr"],
                          radius=c["radius_corr"], constant_name=CORRECTED)
    prof, r = chk.prof, chk.r
    # The paper's constant as stated: recorded, not asserted (it is false).
    paper = against_constant(prof, c["B_Sigma"], c["radius"])
    paper_where = describe(game, L, r, c["B_Sigma"], c["radius"])
    if paper.limit_ok is None:
        record(RESULT, LABEL, f"{PAPER}: not checked "
               f"({constant_not_finite_reason(game, c['B_Sigma'])})", passed=False, checked=False,
               instance=paper_where)
    else:
        held = paper.limit_ok and paper.finite_ok is not False
        margins = [m for m in (paper.limit_margin, paper.finite_margin) if m is not None]
        record(RESULT, LABEL, PAPER, passed=held, margin=min(margins), ratio=paper.ratio,
               counterexample=not held,
               instance=paper_where + ("" if paper.finite_ok is not None
                                       else " (finite-t part not checked)"))
    assert_lipschitz(chk, c)


def test_lemma13_paper_constant_counterexample():
    """Counterexample to the paper's statement: the stated constant fails,
    in the limit and within the paper's radius, at ``Sigma0 = 1e4``; the
    corrected constant holds there; at ``Sigma0 = 1`` the stated one holds."""
    game, zeta, L, D = counterexample_instance()
    c = _constants(game, L)
    r = omega_radius(game, L, zeta)
    prof = lipschitz_profile(_Sigma(game), L, D, r)
    paper = against_constant(prof, c["B_Sigma"], c["radius"])
    where = describe(game, L, r, c["B_Sigma"], c["radius"]) + f" q(t_ref)={prof.q[REF]:.4g}"
    for name, ok, m in (("limit", paper.limit_ok, paper.limit_margin),
                        ("within the paper's radius", paper.finite_ok, paper.finite_margin)):
        record(RESULT, LABEL, f"counterexample to the paper's statement: quotient <= "
               f"4(phi+1)(B^K||B||+||C||), {name}", passed=bool(ok), margin=m,
               ratio=paper.ratio, counterexample=True, instance=where)
    # The paper's inequality FAILS here, at every t of the profile (all within its radius).
    assert np.all(prof.ts <= c["radius"])
    assert not paper.limit_ok and paper.finite_ok is False, (prof, c)
    assert prof.q[REF] > 5.0 * c["B_Sigma"]
    # ... while the corrected constant holds, by a wide margin.
    corr = against_constant(prof, c["B_corr"], c["radius_corr"])
    assert corr.limit_ok and corr.finite_ok, (prof, c)
    # Sigma0-dependence: the same instance with Sigma0 = 1 satisfies the stated
    # bound (the quotient scales with Sigma0, B^Sigma does not).
    game1, zeta1, L1, D1 = counterexample_instance(1.0)
    prof1 = lipschitz_profile(_Sigma(game1), L1, D1, omega_radius(game1, L1, zeta1))
    c1 = _constants(game1, L1)
    assert np.isclose(c1["B_Sigma"], c["B_Sigma"], rtol=1e-12)
    assert np.isclose(prof.q[REF], 1e4 * prof1.q[REF], rtol=1e-8)
    ok1 = against_constant(prof1, c1["B_Sigma"], c1["radius"])
    assert ok1.limit_ok and ok1.finite_ok


@BROKEN_SETTINGS
@given(instances(sigma0_scale=True))
def test_broken_scaling_is_rejected(inst):
    game, zeta, L, D = inst
    check_broken_scaling(RESULT, LABEL, _Sigma(game), game, zeta, L, D)
