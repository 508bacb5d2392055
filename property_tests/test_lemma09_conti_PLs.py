r"""Lemma 9 (``lemma:conti_PLs``): for ``L`` in ``Omega_ = {L : Q - L^T Rv L > 0}``
(``equ:def_Omega_underline``) the solution ``P_L* > 0`` of the inner Riccati
equation (``equ:Inner_Riccati``) is a continuous function of ``L``.

How it is checked.  Continuity is not observable at one floating-point
point, so we check what the proof (the implicit function theorem applied to
``equ:Inner_Riccati_Bellman_way``) actually delivers, which implies it:

* *bounded difference quotients*: along a drawn direction ``D``
  (``||D||_2 = 1``) the quotients ``q(t) = ||P_{L+tD}* - P_L*||_2 / t`` for
  ``t = r 10^-2, ..., r 10^-6`` stay bounded as ``t`` shrinks -- every
  ``q(t)`` with ``t <= r 10^-4`` is at most twice ``q(r 10^-4)`` (plus the
  rounding allowance below) -- so ``||P_{L+tD}* - P_L*|| <= 2 q t -> 0``.
  ``r`` keeps ``L + tD`` in ``Omega_`` with at least half of ``L``'s margin
  ``lambda_min(Q - L^T Rv L)``;
* *the derivative of the proof*: ``P_L*`` is continuously differentiable and
  its derivative along ``D`` solves the Lyapunov equation the implicit
  function theorem gives (``K(L)`` is optimal, so the ``dK`` terms cancel):
  ``dP = A_cl^T dP A_cl + dQ + dA^T P A_cl + A_cl^T P dA`` with
  ``dA = -C D``, ``dQ = -(D^T Rv L + L^T Rv D)``, ``A_cl = A - B K(L) - C L``.
  The central difference at ``t = r 10^-3`` must match it to ``1e-4``
  relative (truncation ``O(t^2)``, rounding ``O(eps / t)``).

Rounding allowance: ``P_L*`` from :func:`lqverify.riccati.solve_inner` is
accurate to about ``1e-14`` relative on these instances (Riccati residual at
rounding level, conditioning ``<= 1e2``); we allow ``NOISE_REL = 1e-11``
relative per evaluation, i.e. ``2 NOISE_REL ||P_L*|| / t`` in a quotient.

Broken variants, rejected by the same checks: a perturbation that does not
shrink (``L + r 10^-2 D`` used for every ``t``, i.e. a jump of fixed size, as
a bug that never applies ``t`` would produce), whose quotients grow like
``1/t``; and the derivative with the ``dA`` terms dropped (``P_L*``'s
dependence on ``L`` through ``A - C L`` forgotten).

Not tested: continuity on the boundary of ``Omega_`` (not claimed), any
uniformity in ``L``, directions other than the drawn ones.
"""

import numpy as np
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from lqverify.riccati import solve_stein
from lqverify.riccati import solve_inner
from lqverify.strategies import games, omega_underline_members, grid_arrays

from ._perturbation import (NOISE_REL, T_FRACTIONS, Profile, bounded, central_difference_allowance,
                            direction)
from ._record import record

RESULT, LABEL = "Lemma 9", "lemma:conti_PLs"

# The perturbation sizes T_FRACTIONS (fractions of the admissible radius r),
# the rounding allowance NOISE_REL, the local reading `bounded` (with its
# reference index REF and GROWTH) and the central-difference allowance are
# those of the perturbation results (property_tests/_perturbation.py).

#: The broken variants need fewer examples than the property (a third of
#: the profile's, at least 5).
BROKEN_SETTINGS = settings(max_examples=max(5, settings().max_examples // 3))

def _radius(game, L, fraction=0.5):
    """Largest ``t <= 1`` with ``lambda_min(Q - (L+tD)^T Rv (L+tD)) >= (1 - fraction) m``
    for every ``||D||_2 = 1`` (``m`` = margin of ``L``), from
    ``||Rv|| (2 ||L|| t + t^2) <= fraction m``."""
    m = float(np.linalg.eigvalsh(game.Q - L.T @ game.Rv @ L)[0])
    nL, nR = np.linalg.norm(L, 2), np.linalg.norm(game.Rv, 2)
    return min(1.0, -nL + np.sqrt(nL**2 + fraction * m / nR)), m


def _quotients(f, L, D, r, *, jump=False):
    """``||f(L + h D) - f(L)||_2 / t`` over ``t = r T_FRACTIONS`` with ``h = t``
    (or ``h = r T_FRACTIONS[0]`` for every ``t`` when ``jump``)."""
    f0 = f(L)
    ts = r * np.array(T_FRACTIONS)
    q = np.array([np.linalg.norm(f(L + ((ts[0] if jump else t) * D)) - f0, 2) / t for t in ts])
    return ts, q, float(np.linalg.norm(f0, 2))


def _bounded(ts, q, scale):
    """:func:`bounded` of ``property_tests/_perturbation.py`` on these quotients:
    ``(passed, worst margin, q(t_min) / reference)``."""
    return bounded(Profile(ts, q, scale, 0.0))


def _dP(game, L, inn, D, *, with_dA=True):
    """Directional derivative of ``P_L*`` along ``D`` (implicit function theorem)."""
    P = inn.P
    A_cl = game.A - game.B @ inn.K - game.C @ L
    dQ = -(D.T @ game.Rv @ L + L.T @ game.Rv @ D)
    G = dQ
    if with_dA:
        dA = -game.C @ D
        G = G + dA.T @ P @ A_cl + A_cl.T @ P @ dA
    return solve_stein(A_cl.T, (G + G.T) / 2.0)


def _derivative_check(game, L, inn, D, r, *, with_dA=True):
    t = r * 1e-3
    fd = (solve_inner(game, L + t * D).P - solve_inner(game, L - t * D).P) / (2.0 * t)
    dP = _dP(game, L, inn, D, with_dA=with_dA)
    err = float(np.linalg.norm(fd - dP, 2))
    allow = central_difference_allowance(dP, float(np.linalg.norm(inn.P, 2)), t, r)
    return err <= allow, (allow - err) / allow, err


@st.composite
def instances(draw):
    game, sol = draw(games())
    L = draw(omega_underline_members(game, max_fill=0.95))
    D = direction(draw(grid_arrays(L.shape)))
    return game, L, D


def _describe(game, L, m):
    return f"d={game.d} m1={game.m1} m2={game.m2} ||L||={np.linalg.norm(L, 2):.3g} margin={m:.3g}"


@given(instances())
def test_lemma9_holds(inst):
    game, L, D = inst
    r, m = _radius(game, L)
    where = _describe(game, L, m)
    ts, q, scale = _quotients(lambda X: solve_inner(game, X).P, L, D, r)
    ok_q, margin_q, growth = _bounded(ts, q, scale)
    record(RESULT, LABEL, "||P_{L+tD}* - P_L*|| / t bounded as t -> 0", passed=ok_q,
           margin=margin_q, ratio=growth, instance=where)
    inn = solve_inner(game, L)
    ok_d, margin_d, err = _derivative_check(game, L, inn, D, r)
    record(RESULT, LABEL, "central difference = implicit-function derivative", passed=ok_d,
           margin=margin_d, ratio=err, instance=where)
    assert ok_q, (q, ts)
    assert ok_d, err


@BROKEN_SETTINGS
@given(instances())
def test_broken_variants_are_rejected(inst):
    game, L, D = inst
    r, m = _radius(game, L)
    where = _describe(game, L, m)
    inn = solve_inner(game, L)
    ts, q, scale = _quotients(lambda X: solve_inner(game, X).P, L, D, r, jump=True)
    # A jump must be above rounding to be one (it is unless P_L* is locally
    # constant along D, e.g. C = 0 and L = 0 where dP = 0); the dropped dA
    # term must matter (it vanishes when C D = 0).
    jump_counts = q[0] * ts[0] > 1e3 * NOISE_REL * scale
    full, part = _dP(game, L, inn, D), _dP(game, L, inn, D, with_dA=False)
    dA_counts = (np.linalg.norm(full - part, 2)
                 > 10.0 * central_difference_allowance(full, np.linalg.norm(inn.P, 2), r * 1e-3, r))
    assume(jump_counts or dA_counts)
    if jump_counts:
        passed, margin, growth = _bounded(ts, q, scale)
        record(RESULT, LABEL, "broken: perturbation never shrinks (a jump)", passed=passed,
               broken=True, margin=margin, ratio=growth, instance=where)
        assert not passed
    if dA_counts:
        passed, margin, err = _derivative_check(game, L, inn, D, r, with_dA=False)
        record(RESULT, LABEL, "broken: derivative without the dA = -C D terms", passed=passed,
               broken=True, margin=margin, ratio=err, instance=where)
        assert not passed
