r"""Lemma 4 (``lemma:stationary_point``): for a stabilizing pair ``(K, L)``
with ``Sigma_{K,L}`` full rank and ``-Rv + C^T P_{K,L} C`` invertible, if
``nabla_K C(K, L) = nabla_L C(K, L) = 0`` and ``P_{K,L} > 0`` then ``(K, L)``
is the Nash equilibrium ``(K*, L*)``.

How it is checked (games of :func:`lqverify.strategies.games`, so
Assumption 1 holds and ``(K*, L*)`` is the NE by Lemma 1).

* At ``(K*, L*)``: both gradients vanish, measured scale-free as
  ``||E|| / (||(Ru + B^T P B) K|| + ||B^T P (A - C L)||)`` and likewise for
  ``F``, and ``P_{K*,L*}`` (a Lyapunov solve) is positive definite and
  equals the GARE solution ``P*`` (relative), both to the rounding level
  ``1e3 eps (cond(R + G^T P G) + cond(I - A_cl^T (x) A_cl^T))`` of the
  computation (see :func:`rounding_level`).
* Converse, by two independent methods: (a) the nested Gauss-Newton method
  (``nested_gradient(update="gn")``, exact inner solve) from ``L0`` in
  ``Omega_``; (b) a generic root finder (``scipy.optimize.root``, Powell
  hybrid) on the stationarity equations ``E_{K,L} = F_{K,L} = 0``, started
  at a random stabilizing pair, with ``P_{K,L}`` from the Lyapunov equation
  (no stability imposed).  Whenever the point reached is stationary (to
  ``COMPUTED_STAT = 1e-10``, the accuracy the methods stop at) and
  satisfies the lemma's hypotheses (stabilizing, ``P > 0``, ``Sigma`` full
  rank, ``-Rv + C^T P C`` invertible) it must be ``(K*, L*)`` (relative
  distance ``<= NE_RTOL``).  Stationary points that violate a hypothesis
  (the root finder does find non-stabilizing ones) are recorded, not
  counted as instances of the lemma.

Broken input, rejected by the same check: ``(K* + Delta, L*)`` with
``Delta != 0``: ``E != 0`` because the inner problem at ``L*`` (in
``Omega_``, Lemma 7) has the unique stationary point ``K(L*) = K*``.
(Draws so ill-conditioned that the rounding level exceeds 1e-3 are
skipped there: the check cannot resolve a step of relative size 0.1.)

Not tested: the lemma for games where Assumption 1 fails (it relies on the
uniqueness of the stabilizing GARE solution, which needs it).
"""

import numpy as np
import scipy.linalg
import scipy.optimize
from hypothesis import event, given, reject
from hypothesis import strategies as st

from lqverify import evaluate
from lqverify.algorithms import nested_gradient
from lqverify.policy import closed_loop_spectral_radius
from lqverify.riccati import solve_inner
from lqverify.strategies import games, omega_underline_members, stabilizing_pairs, grid_arrays

from ._record import record

RESULT, LABEL = "Lemma 4", "lemma:stationary_point"



EPS = float(np.finfo(float).eps)
#: Rounding level of the computed (K*, L*) and P_{K,L}, in units of
#: eps (cond(H) + kappa_S): H = R + G^T P G is the matrix solved for the
#: gains (equ:K_GARE/L_GARE) and kappa_S = cond(I - A_cl^T (x) A_cl^T) that of
#: the Stein operator giving P_{K,L}.  Over 600 draws of games() the
#: stationarity and the P discrepancy at (K*, L*) were <= 37 of these units
#: (hypothesis finds games with cond(H) ~ 1e15, where the check is weak, but
#: only as weak as the data allow); 1e3 leaves headroom.
ROUNDING_UNITS = 1e3
#: Distance of a converged stationary point to (K*, L*), relative to
#: max(1, ||(K*, L*)||), on top of the rounding level: nested GN stops at
#: relative stationarity 1e-11 and the stationarity map is well conditioned
#: at the NE of these games; 1e-7 covers a condition number up to 1e4.
NE_RTOL = 1e-7
#: Stationarity accepted for points *computed* by an iterative method (the
#: converse tests): nested GN stops at relative stationarity 1e-11 of L and
#: the root finder at a relative step 1e-14; 1e-10 accepts both, and a
#: stationarity of 1e-10 moves the point by ~1e-10 x the condition of the
#: stationarity map, well inside NE_RTOL.
COMPUTED_STAT = 1e-10


def rounding_level(game, K, L, P):
    """``ROUNDING_UNITS * eps * (cond(H) + kappa_S)`` at ``(K, L)``."""
    G = np.hstack([game.B, game.C])
    R = scipy.linalg.block_diag(game.Ru, -game.Rv)
    H = R + G.T @ P @ G
    A_cl = game.A - game.B @ K - game.C @ L
    kappa_S = np.linalg.cond(np.eye(game.d**2) - np.kron(A_cl.T, A_cl.T))
    return float(ROUNDING_UNITS * EPS * (np.linalg.cond(H) + kappa_S))


def _E_F(game, K, L, P):
    A, B, C = game.A, game.B, game.C
    E = (game.Ru + B.T @ P @ B) @ K - B.T @ P @ (A - C @ L)
    F = (-game.Rv + C.T @ P @ C) @ L - C.T @ P @ (A - B @ K)
    sK = np.linalg.norm((game.Ru + B.T @ P @ B) @ K) + np.linalg.norm(B.T @ P @ (A - C @ L))
    sL = np.linalg.norm((-game.Rv + C.T @ P @ C) @ L) + np.linalg.norm(C.T @ P @ (A - B @ K))
    tiny = np.finfo(float).tiny
    return E, F, float(np.linalg.norm(E) / max(sK, tiny)), float(np.linalg.norm(F) / max(sL, tiny))


def stationary_check(game, sol, K, L, *, computed=False):
    """Lemma 4's hypotheses and conclusion at ``(K, L)``.  Returns a dict with
    ``stationary`` (both relative stationarities ``<=`` :func:`rounding_level`,
    or ``<= COMPUTED_STAT`` for a point computed by an iterative method),
    ``hypotheses`` (stabilizing, ``P > 0``, ``Sigma`` full rank,
    ``-Rv + C^T P C`` invertible), ``is_nash`` (distance to ``(K*, L*)``
    ``<= NE_RTOL`` + rounding level) and the numbers."""
    ev = evaluate(game, K, L)
    _, _, sK, sL = _E_F(game, K, L, ev.P)
    P_min = float(np.linalg.eigvalsh(ev.P)[0])
    Mv = -game.Rv + game.C.T @ ev.P @ game.C
    hyp = (P_min > 0 and float(np.linalg.eigvalsh(ev.Sigma)[0]) > 0
           and np.linalg.cond(Mv) < 1 / np.finfo(float).eps)
    scale = max(1.0, float(np.sqrt(np.sum(sol.K**2) + np.sum(sol.L**2))))
    dist = float(np.sqrt(np.sum((K - sol.K) ** 2) + np.sum((L - sol.L) ** 2))) / scale
    tol = rounding_level(game, K, L, ev.P)
    stat_tol = max(tol, COMPUTED_STAT) if computed else tol
    return {"stationary": max(sK, sL) <= stat_tol, "stat": max(sK, sL), "tol": tol,
            "hypotheses": bool(hyp), "P_min": P_min, "P": ev.P, "distance": dist,
            "is_nash": dist <= NE_RTOL + tol}



#: The relative stationarity ||E|| / (||a|| + ||b||) is at most 1 by
#: construction, so a rounding level near 1 (cond(H) ~ 1e15, which
#: hypothesis can find) would make the check unable to fail.
VACUOUS_TOL = 1e-3


def _require_meaningful(out):
    """Reject the draw (stating why) when its rounding level makes the
    stationarity and distance checks unable to fail."""
    if not out["tol"] < VACUOUS_TOL:
        event(f"rejected: rounding level {out['tol']:.2g} would make the check vacuous")
        reject()


def _desc(game):
    return f"d={game.d} m1={game.m1} m2={game.m2}"


@given(games())
def test_nash_pair_is_stationary_with_P_equal_to_gare(pair):
    game, sol = pair
    out = stationary_check(game, sol, sol.K, sol.L)
    _require_meaningful(out)
    p_err = float(np.linalg.norm(out["P"] - sol.P) / np.linalg.norm(sol.P))
    passed = out["stationary"] and out["hypotheses"] and p_err <= out["tol"]
    record(RESULT, LABEL, "(K*,L*): gradients vanish, P_{K*,L*} = P* > 0", passed=passed,
           margin=1 - max(out["stat"], p_err) / out["tol"], ratio=max(out["stat"], p_err),
           instance=_desc(game) + f" rounding level {out['tol']:.2g}")
    assert out["stationary"], (out["stat"], out["tol"])
    assert out["hypotheses"], out["P_min"]
    assert p_err <= out["tol"], (p_err, out["tol"])


@given(games(), st.data())
def test_nested_gauss_newton_stationary_point_is_nash(pair, data):
    game, sol = pair
    L0 = data.draw(omega_underline_members(game, max_fill=0.9), label="L0")
    inn0 = solve_inner(game, L0)
    run = nested_gradient(game, update="gn", K0=inn0.K, L0=L0, max_iter=200, solution=sol)
    assert run.converged, run.message  # Theorem 1/2 territory; GN takes <= 6 steps here
    out = stationary_check(game, sol, run.K, run.L, computed=True)
    _require_meaningful(out)
    passed = out["stationary"] and out["hypotheses"] and out["is_nash"]
    record(RESULT, LABEL, "stationary point of nested GN is (K*,L*)", passed=passed,
           margin=NE_RTOL - out["distance"], ratio=out["distance"], instance=_desc(game))
    assert out["stationary"] and out["hypotheses"], out
    assert out["is_nash"], out["distance"]


def _stationarity_residual(game, x):
    n1 = game.m1 * game.d
    K, L = x[:n1].reshape(game.m1, game.d), x[n1:].reshape(game.m2, game.d)
    A_cl = game.A - game.B @ K - game.C @ L
    P = scipy.linalg.solve_discrete_lyapunov(A_cl.T, game.Q + K.T @ game.Ru @ K - L.T @ game.Rv @ L)
    E, F, _, _ = _E_F(game, K, L, (P + P.T) / 2)
    return np.concatenate([E.ravel(), F.ravel()])


@given(games(), st.data())
def test_root_finder_stationary_points_with_hypotheses_are_nash(pair, data):
    game, sol = pair
    K0, L0 = data.draw(stabilizing_pairs(game, radius=1.0), label="start")
    x0 = np.concatenate([K0.ravel(), L0.ravel()])
    with np.errstate(all="ignore"):
        root = scipy.optimize.root(lambda x: _stationarity_residual(game, x), x0, method="hybr",
                                   options={"xtol": 1e-14})
    n1 = game.m1 * game.d
    K, L = root.x[:n1].reshape(game.m1, game.d), root.x[n1:].reshape(game.m2, game.d)
    if not (np.all(np.isfinite(root.x)) and closed_loop_spectral_radius(game, K, L) < 1):
        rho = closed_loop_spectral_radius(game, K, L) if np.all(np.isfinite(root.x)) else np.inf
        event(f"no claim: root finder ended at a non-stabilizing point (rho {rho:.2g})")
        return
    out = stationary_check(game, sol, K, L, computed=True)
    _require_meaningful(out)
    if not (out["stationary"] and out["hypotheses"]):
        event("no claim: root finder ended outside the lemma's hypotheses")
        return
    record(RESULT, LABEL, "stabilizing stationary point with P > 0 (root finder) is (K*,L*)",
           passed=out["is_nash"], margin=NE_RTOL - out["distance"], ratio=out["distance"],
           instance=_desc(game))
    assert out["is_nash"], out


@given(games(), st.data())
def test_broken_non_stationary_pair_is_rejected(pair, data):
    game, sol = pair
    D = data.draw(grid_arrays(sol.K.shape), label="D")
    if not np.linalg.norm(D) > 1e-6:  # (near) zero draw: a fixed direction
        D = np.ones_like(D)
    D = D / np.linalg.norm(D)
    rho_star = closed_loop_spectral_radius(game, sol.K, sol.L)
    t = 0.1 * max(1.0, float(np.linalg.norm(sol.K)))
    while closed_loop_spectral_radius(game, sol.K + t * D, sol.L) > (1 + rho_star) / 2:
        t /= 2  # ends: (K*, L*) is stabilizing
    out = stationary_check(game, sol, sol.K + t * D, sol.L)
    _require_meaningful(out)
    passed = out["stationary"] and out["hypotheses"]  # would Lemma 4 be applicable?
    record(RESULT, LABEL, "broken: (K* + Delta, L*) is neither stationary nor the NE",
           passed=passed or out["is_nash"], broken=True, ratio=out["stat"], instance=_desc(game))
    assert not out["stationary"], out["stat"]
    assert not out["is_nash"]


@given(games(d=st.integers(1, 4), m1=st.integers(1, 2), m2=st.integers(1, 2)), st.data())
def test_the_runs_stationarity_measures_are_their_definitions(pair, data):
    """What every run reports as its residual and stops on (the inner loop
    on player 1's, the nested outer loop on player 2's, AG/GDA on the larger)
    is the scale-free stationarity of Lemma 4's gradients, computed here from
    its definition with scipy's Lyapunov solver: ``||E|| / (||(Ru + B'PB) K||
    + ||B'P (A - C L)||)`` and ``||F|| / (||(-Rv + C'PC) L|| + ||C'P (A -
    B K)||)`` at a drawn stabilizing pair (not stationary, so a measure with
    a wrong term, sign or norm differs), and 0 (to rounding) at the NE."""
    from lqverify.algorithms._steps import stationarity_K, stationarity_L

    game, sol = pair
    K, L = data.draw(stabilizing_pairs(game, radius=0.5), label="(K, L)")
    A_cl = game.A - game.B @ K - game.C @ L
    P = scipy.linalg.solve_discrete_lyapunov(A_cl.T, game.Q + K.T @ game.Ru @ K
                                             - L.T @ game.Rv @ L)
    _, _, sK, sL = _E_F(game, K, L, P)
    ev = evaluate(game, K, L)
    tol = max(1e-9, rounding_level(game, K, L, P))
    if not tol < VACUOUS_TOL:  # as in _require_meaningful: the comparison could not fail
        event(f"rejected: rounding level {tol:.2g} would make the check vacuous")
        reject()
    assert abs(stationarity_K(game, ev) - sK) <= tol * max(1.0, sK), (stationarity_K(game, ev), sK)
    assert abs(stationarity_L(game, ev) - sL) <= tol * max(1.0, sL), (stationarity_L(game, ev), sL)
    ev_star = evaluate(game, sol.K, sol.L)
    level = rounding_level(game, sol.K, sol.L, ev_star.P)
    if not level < VACUOUS_TOL:
        event(f"rejected: rounding level {level:.2g} at the NE would make the check vacuous")
        reject()
    assert stationarity_K(game, ev_star) <= level and stationarity_L(game, ev_star) <= level
    record(RESULT, LABEL, "the runs' stationarity measures are their definitions", passed=True,
           ratio=max(sK, sL), instance=_desc(game))
