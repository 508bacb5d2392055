r"""Lemma 11 (``lemma:bound_P_L_Sigma_L``): for any ``L`` in
``Omega = {L : Q - L^T Rv L >= zeta I}`` (``equ:def_Omega``) and any ``K``
with ``(K, L)`` stabilizing,

.. math::

    \|P_{K,L}\| \le \mathcal C(K,L)/\mu, \qquad \|\Sigma_{K,L}\| \le \mathcal C(K,L)/\zeta,

    0 < R^v - C^T P^* C \le W_{L^*} \le W_L
      \le R^v - C^T[\xi^{-1} I + B (R^u)^{-1} B^T]^{-1} C \le R^v,

with ``mu = sigma_min(Sigma0)`` (``equ:def_E_F_mu_3``) and ``W_L`` of
``eq:define_wll``.  The paper leaves ``xi`` undefined; its proof uses
"``xi I <= P_L*`` by Lemma 7", and Lemma 7 gives ``P_L* >= Q - L^T Rv L >= zeta I``
on ``Omega``, so we test with ``xi = zeta`` (the weakest admissible choice
given the data; any ``xi <= lambda_min(P_L*)`` makes the chain hold) and check
the premise ``zeta I <= P_L*`` as a link of the chain.

How it is checked.  ``L`` is drawn in ``Omega`` (boundary included) for
``zeta = lambda_min(Q - L*^T Rv L*) / 2`` (:func:`lqverify.projections.default_zeta`);
``K`` is drawn around ``K(L)`` among the gains stabilizing ``A - C L``
(:func:`lqverify.strategies.stabilizing_pairs` on the game with ``A - C L``
and ``C = 0``, which has exactly those gains).  The norm bounds are checked
as ratios ``||P|| mu / C(K, L) <= 1`` and ``||Sigma|| zeta / C(K, L) <= 1``; each
Loewner inequality ``X <= Y`` as ``lambda_min(Y - X) >= -RTOL (||X|| + ||Y||)``.
``RTOL = 1e-10``: ``P``, ``Sigma`` come from Stein solves with relative
residuals near ``1e-16`` and conditioning ``1 / (1 - rho^2) <= 1e3``.

Broken variants, rejected by the same checks: the norm bounds with the
constants replaced by the largest instead of the smallest eigenvalues and a
factor ``2 d`` -- ``C / (2 d lambda_max(Sigma0))`` and
``C / (2 d lambda_max(Q + K^T Ru K - L^T Rv L))`` -- which lie below the lower
bounds ``||P|| >= C / (d lambda_max(Sigma0))``, ``||Sigma|| >= C / (d
lambda_max(Q_KL))`` that hold for every stabilizing pair; and the ``W`` chain
with ``W_{L*} <= W_L`` reversed (at ``L`` with ``W_L != W_{L*}``).

Not tested: ``(K, L)`` far from ``(K(L), L)`` (pairs come from a bounded
neighbourhood), ``L`` outside ``Omega`` (not claimed).
"""

import numpy as np
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from lqverify.policy import W_matrix, evaluate
from lqverify.projections import default_zeta
from lqverify.riccati import solve_inner
from lqverify.strategies import games, omega_members, stabilizing_pairs

from ._operators import n2
from ._record import record

RESULT, LABEL = "Lemma 11", "lemma:bound_P_L_Sigma_L"

RTOL = 1e-10
BROKEN_SETTINGS = settings(max_examples=max(5, settings().max_examples // 3))



@st.composite
def instances(draw):
    game, sol = draw(games())
    zeta = default_zeta(game, solution=sol)
    L = draw(omega_members(game, zeta=zeta))
    inn = solve_inner(game, L)
    # The gains K with rho(A - C L - B K) < 1 are the stabilizing gains of the
    # game with A - C L in place of A and no player 2.
    shifted = game.replace(A=game.A - game.C @ L, C=np.zeros_like(game.C))
    K, _ = draw(stabilizing_pairs(shifted, center=(inn.K, np.zeros_like(L)), radius=1.0))
    return game, sol, zeta, L, inn, K


def _norm_bounds(game, zeta, ev, *, broken=False):
    """``{name: (ratio, passed)}`` with ratio = ||X|| / bound."""
    c = ev.cost
    if broken:
        Q_KL = game.Q + ev.K.T @ game.Ru @ ev.K - ev.L.T @ game.Rv @ ev.L
        d = game.d
        bP = c / (2 * d * float(np.linalg.eigvalsh(game.Sigma0)[-1]))
        bS = c / (2 * d * float(np.linalg.eigvalsh(Q_KL)[-1]))
    else:
        bP = c / float(np.linalg.eigvalsh(game.Sigma0)[0])
        bS = c / zeta
    out = {}
    for name, X, b in (("P", ev.P, bP), ("Sigma", ev.Sigma, bS)):
        ratio = n2(X) / b
        out[name] = (ratio, ratio <= 1.0 + RTOL)
    return out


def _loewner(X, Y):
    """``X <= Y``: ``(passed, relative margin)``."""
    scale = n2(X) + n2(Y)
    lam = float(np.linalg.eigvalsh((Y - X + (Y - X).T) / 2)[0])
    return lam >= -RTOL * scale, lam / scale if scale > 0 else 0.0


def _chain(game, sol, zeta, inn, *, reversed_middle=False):
    B, C = game.B, game.C
    R_P = game.Rv - C.T @ sol.P @ C
    W_star = W_matrix(game, sol.P)
    W_L = inn.W
    U = game.Rv - C.T @ np.linalg.inv(np.eye(game.d) / zeta + B @ np.linalg.solve(game.Ru, B.T)) @ C
    links = {
        "0 < Rv - C^T P* C": (np.zeros_like(R_P), R_P),
        "Rv - C^T P* C <= W_{L*}": (R_P, W_star),
        "W_{L*} <= W_L": (W_L, W_star) if reversed_middle else (W_star, W_L),
        "W_L <= Rv - C^T[zeta^-1 I + B Ru^-1 B^T]^-1 C": (W_L, U),
        "Rv - C^T[...]^-1 C <= Rv": (U, game.Rv),
        "xi I = zeta I <= P_L* (premise)": (zeta * np.eye(game.d), inn.P),
    }
    out = {name: _loewner(X, Y) for name, (X, Y) in links.items()}
    # The first link is strict: Rv - C^T P* C must be positive definite.
    lam = float(np.linalg.eigvalsh(R_P)[0])
    out["0 < Rv - C^T P* C"] = (lam > 0, lam / n2(R_P))
    return out


def _describe(game, zeta, ev):
    return (f"d={game.d} m1={game.m1} m2={game.m2} zeta={zeta:.3g} "
            f"rho={ev.spectral_radius:.3f} C={ev.cost:.4g}")


@given(instances())
def test_lemma11_holds(inst):
    game, sol, zeta, L, inn, K = inst
    ev = evaluate(game, K, L)
    where = _describe(game, zeta, ev)
    bounds = _norm_bounds(game, zeta, ev)
    record(RESULT, LABEL, "||P_{K,L}|| <= C(K,L)/mu", passed=bounds["P"][1],
           margin=1.0 - bounds["P"][0], ratio=bounds["P"][0], instance=where)
    record(RESULT, LABEL, "||Sigma_{K,L}|| <= C(K,L)/zeta", passed=bounds["Sigma"][1],
           margin=1.0 - bounds["Sigma"][0], ratio=bounds["Sigma"][0], instance=where)
    chain = _chain(game, sol, zeta, inn)
    for name, (ok, margin) in chain.items():
        record(RESULT, LABEL, name, passed=ok, margin=margin, instance=where)
    assert bounds["P"][1], bounds
    assert bounds["Sigma"][1], bounds
    assert all(ok for ok, _ in chain.values()), chain


@BROKEN_SETTINGS
@given(instances())
def test_broken_constants_are_rejected(inst):
    game, sol, zeta, L, inn, K = inst
    ev = evaluate(game, K, L)
    where = _describe(game, zeta, ev)
    bounds = _norm_bounds(game, zeta, ev, broken=True)
    for name, (ratio, ok) in bounds.items():
        record(RESULT, LABEL, f"broken: ||{name}|| bound with lambda_max constants / (2d)",
               passed=ok, broken=True, margin=1.0 - ratio, ratio=ratio, instance=where)
    assert not bounds["P"][1], bounds
    assert not bounds["Sigma"][1], bounds


@BROKEN_SETTINGS
@given(instances())
def test_broken_reversed_W_order_is_rejected(inst):
    game, sol, zeta, L, inn, K = inst
    diff = inn.W - W_matrix(game, sol.P)
    # W_L - W_{L*} >= 0 always; the reversed order fails iff it is not ~0.
    assume(float(np.linalg.eigvalsh(diff)[-1]) > 1e3 * RTOL * 2 * n2(inn.W))
    ok, margin = _chain(game, sol, zeta, inn, reversed_middle=True)["W_{L*} <= W_L"]
    record(RESULT, LABEL, "broken: W_L <= W_{L*} (order reversed)", passed=ok, broken=True,
           margin=margin, instance=f"d={game.d} m1={game.m1} m2={game.m2} zeta={zeta:.3g}")
    assert not ok
