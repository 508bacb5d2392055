r"""Lemma 10 (``lemma:conti_Sigma``): for any stabilizing pair ``(K, L)``
(``rho(A - B K - C L) < 1``) the correlation matrix ``Sigma_{K,L}``
(``equ:cont_Sigma_trash_1``) and the solution ``P_{K,L}`` of the Lyapunov
equation ``equ:P_KL_Sol`` are continuous in ``(K, L)``.

How it is checked, as for Lemma 9 (see ``test_lemma09_conti_PLs``): the
proof (implicit function theorem: ``(A_cl (x) A_cl) - I`` is invertible for
a stabilizing pair) gives continuous differentiability, and we check

* *bounded difference quotients*: along a drawn direction ``(D_K, D_L)``
  (``||[D_K; D_L]||_2 = 1``) the quotients
  ``||X(K + t D_K, L + t D_L) - X(K, L)||_2 / t`` for ``X = Sigma, P`` and
  ``t = r 10^-2, ..., r 10^-6`` grow by at most a factor 2 below
  ``t = r 10^-4`` (plus a rounding allowance), so the differences vanish
  linearly.  ``r`` is halved from ``(1 - rho) / (2 (||B|| + ||C||))`` until
  every perturbed pair has ``rho <= (1 + rho(K, L)) / 2``;
* *the derivative of the proof*: with ``dA = -(B D_K + C D_L)`` the
  directional derivatives solve ``dSigma = A_cl dSigma A_cl^T + dA Sigma A_cl^T
  + A_cl Sigma dA^T`` and ``dP = A_cl^T dP A_cl + dQ_KL + dA^T P A_cl +
  A_cl^T P dA`` (``dQ_KL = D_K^T Ru K + K^T Ru D_K - D_L^T Rv L - L^T Rv D_L``);
  central differences at ``t = r 10^-3`` must match to ``1e-4`` relative.

Pairs come from :func:`lqverify.strategies.stabilizing_pairs` around the
Nash pair, with ``rho <= 0.999``.  Rounding allowance ``NOISE_REL = 1e-11``
relative per evaluation (the Stein solves have relative residuals at
rounding level and condition numbers ``~ 1 / (1 - rho^2) <= 1e3``).

Broken variants, rejected by the same checks: a perturbation that never
shrinks (a jump of fixed size), and the derivative of ``Sigma`` with the
``A_cl Sigma dA^T`` term dropped (a non-symmetric, wrong linearization).

Not tested: behaviour as ``rho -> 1`` (the lemma is local to stabilizing
pairs), uniformity, directions other than the drawn ones.
"""

import numpy as np
import scipy.linalg
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from lqverify.riccati import solve_stein
from lqverify.policy import closed_loop_spectral_radius, evaluate
from lqverify.strategies import games, stabilizing_pairs, grid_arrays

from ._perturbation import NOISE_REL, T_FRACTIONS, Profile, bounded, central_difference_allowance
from ._record import record

RESULT, LABEL = "Lemma 10", "lemma:conti_Sigma"

# T_FRACTIONS, NOISE_REL, the local reading `bounded` (with REF, t = r 1e-4,
# and GROWTH) and the central-difference allowance are those of the
# perturbation results (property_tests/_perturbation.py).

#: The broken variants need fewer examples than the property (a third of
#: the profile's, at least 5).
BROKEN_SETTINGS = settings(max_examples=max(5, settings().max_examples // 3))


def _direction(rawK, rawL):
    if not (np.any(rawK) or np.any(rawL)):
        rawK = np.zeros_like(rawK)
        rawK[0, 0] = 1.0
    n = np.linalg.norm(np.vstack([rawK, rawL]), 2)
    return rawK / n, rawL / n


def _radius(game, K, L, DK, DL):
    rho = closed_loop_spectral_radius(game, K, L)
    cap = (1.0 + rho) / 2.0
    r = min(1.0, (1.0 - rho) / (2.0 * (np.linalg.norm(game.B, 2) + np.linalg.norm(game.C, 2))))
    for _ in range(60):
        if all(closed_loop_spectral_radius(game, K + s * r * DK, L + s * r * DL) <= cap
               for s in (-1.0, 1.0)):
            break
        r /= 2.0
    return r, rho


def _evaluations(game, K, L, DK, DL, r, *, jump=False):
    ts = r * np.array(T_FRACTIONS)
    ev0 = evaluate(game, K, L)
    evs = [evaluate(game, K + (ts[0] if jump else t) * DK, L + (ts[0] if jump else t) * DL)
           for t in ts]
    return ts, ev0, evs


def _bounded(ts, q, scale):
    """:func:`bounded` of ``property_tests/_perturbation.py`` on these quotients."""
    return bounded(Profile(ts, q, scale, 0.0))


def _quotient_checks(ts, ev0, evs):
    out = {}
    for name in ("Sigma", "P"):
        X0 = getattr(ev0, name)
        q = np.array([np.linalg.norm(getattr(e, name) - X0, 2) / t for e, t in zip(evs, ts)])
        out[name] = (q, ts) + _bounded(ts, q, float(np.linalg.norm(X0, 2)))
    return out


def _derivatives(game, ev, DK, DL, *, full_sigma=True):
    A_cl, Sigma, P, K, L = ev.A_cl, ev.Sigma, ev.P, ev.K, ev.L
    dA = -(game.B @ DK + game.C @ DL)
    GS = dA @ Sigma @ A_cl.T + (A_cl @ Sigma @ dA.T if full_sigma else 0.0)
    dQ = DK.T @ game.Ru @ K + K.T @ game.Ru @ DK - DL.T @ game.Rv @ L - L.T @ game.Rv @ DL
    GP = dQ + dA.T @ P @ A_cl + A_cl.T @ P @ dA
    # The broken G_S is not symmetric: solve its Stein equation as it stands.
    dS = (solve_stein(A_cl, (GS + GS.T) / 2.0) if full_sigma
          else scipy.linalg.solve_discrete_lyapunov(A_cl, GS))
    return {"Sigma": dS, "P": solve_stein(A_cl.T, (GP + GP.T) / 2.0)}


def _derivative_checks(game, ev0, DK, DL, r, *, full_sigma=True):
    t = r * 1e-3
    K, L = ev0.K, ev0.L
    ep, em = evaluate(game, K + t * DK, L + t * DL), evaluate(game, K - t * DK, L - t * DL)
    an = _derivatives(game, ev0, DK, DL, full_sigma=full_sigma)
    out = {}
    for name in ("Sigma", "P"):
        fd = (getattr(ep, name) - getattr(em, name)) / (2.0 * t)
        err = float(np.linalg.norm(fd - an[name], 2))
        allow = central_difference_allowance(an[name], float(np.linalg.norm(getattr(ev0, name), 2)), t, r)
        out[name] = (err <= allow, (allow - err) / allow, err, allow)
    return out


@st.composite
def instances(draw):
    game, sol = draw(games())
    K, L = draw(stabilizing_pairs(game))
    DK, DL = _direction(draw(grid_arrays(K.shape)),
                        draw(grid_arrays(L.shape)))
    return game, K, L, DK, DL


def _describe(game, rho, r):
    return f"d={game.d} m1={game.m1} m2={game.m2} rho={rho:.3f} r={r:.2e}"


@given(instances())
def test_lemma10_holds(inst):
    game, K, L, DK, DL = inst
    r, rho = _radius(game, K, L, DK, DL)
    where = _describe(game, rho, r)
    ts, ev0, evs = _evaluations(game, K, L, DK, DL, r)
    quot = _quotient_checks(ts, ev0, evs)
    der = _derivative_checks(game, ev0, DK, DL, r)
    for name in ("Sigma", "P"):
        q, _, ok, margin, growth = quot[name]
        record(RESULT, LABEL, f"||{name}_(K+tDK,L+tDL) - {name}_(K,L)|| / t bounded as t -> 0",
               passed=ok, margin=margin, ratio=growth, instance=where)
        ok_d, margin_d, err, _ = der[name]
        record(RESULT, LABEL, f"central difference of {name} = implicit-function derivative",
               passed=ok_d, margin=margin_d, ratio=err, instance=where)
    for name in ("Sigma", "P"):
        assert quot[name][2], (name, quot[name][0])
        assert der[name][0], (name, der[name][2], der[name][3])


@BROKEN_SETTINGS
@given(instances())
def test_broken_variants_are_rejected(inst):
    game, K, L, DK, DL = inst
    r, rho = _radius(game, K, L, DK, DL)
    where = _describe(game, rho, r)
    ts, ev0, evs = _evaluations(game, K, L, DK, DL, r, jump=True)
    quot = _quotient_checks(ts, ev0, evs)
    nS = float(np.linalg.norm(ev0.Sigma, 2))
    jump_counts = quot["Sigma"][0][0] * ts[0] > 1e3 * NOISE_REL * nS
    full = _derivatives(game, ev0, DK, DL)["Sigma"]
    part = _derivatives(game, ev0, DK, DL, full_sigma=False)["Sigma"]
    drop_counts = np.linalg.norm(full - part, 2) > 10.0 * central_difference_allowance(full, nS, r * 1e-3, r)
    assume(jump_counts or drop_counts)
    if jump_counts:
        _, _, ok, margin, growth = quot["Sigma"]
        record(RESULT, LABEL, "broken: perturbation never shrinks (a jump), Sigma", passed=ok,
               broken=True, margin=margin, ratio=growth, instance=where)
        assert not ok
    if drop_counts:
        ok, margin, err, _ = _derivative_checks(game, ev0, DK, DL, r, full_sigma=False)["Sigma"]
        record(RESULT, LABEL, "broken: dSigma without the A_cl Sigma dA^T term", passed=ok,
               broken=True, margin=margin, ratio=err, instance=where)
        assert not ok
