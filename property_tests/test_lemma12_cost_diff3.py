r"""Lemma 12 (``lemma:Cost_Diff3``): for ``L, L'`` in ``Omega`` and every ``x``,
with ``Delta = L' - L``, ``F = F_{K(L),L}`` and ``W_L`` of ``eq:define_wll``,

.. math::

    V_{L'}^*(x) - V_L^*(x) \ge 2\operatorname{tr}\Big[\sum_t x_t'^* x_t'^{*T} \Delta^T F\Big]
        - \operatorname{tr}\Big[\sum_t x_t'^* x_t'^{*T} \Delta^T W_L \Delta\Big]

with ``x'^*`` the trajectory of ``(K(L'), L')`` from ``x``, and

.. math::

    V_{L'}^*(x) - V_L^*(x) \le 2\operatorname{tr}\Big[\sum_t \tilde x_t \tilde x_t^T \Delta^T F\Big]
        - \operatorname{tr}\Big[\sum_t \tilde x_t \tilde x_t^T \Delta^T W_L \Delta\Big]

with ``x~`` the trajectory of ``(K~(L, L'), L')``,
``K~ = K(L) - (Ru + B^T P_L* B)^{-1} B^T P_L* C Delta``.

How it is checked.  Since ``sum_t x_t x_t^T = T_A(x x^T)`` for the closed loop
``A`` of the trajectory, ``tr[T_A(x x^T) G] = x^T S_A(G) x`` with ``S_A(G)`` the
solution of ``S = A^T S A + G``.  So each bound *for every x* is a Loewner
inequality between symmetric matrices:

* lower: ``P_{L'}* - P_L* - S_{A'}(Delta^T F + F^T Delta - Delta^T W_L Delta) >= 0``,
  ``A' = A - B K(L') - C L'``;
* upper: ``S_{A~}(Delta^T F + F^T Delta - Delta^T W_L Delta) - (P_{L'}* - P_L*) >= 0``,
  ``A~ = A - B K~ - C L'``, *when* ``(K~, L')`` *is stabilizing*.  When it is
  not, the sums on the right diverge; their stage cost is
  ``x^T (Q + K~^T Ru K~ - L'^T Rv L') x >= zeta |x|^2`` (``L'`` in ``Omega``),
  so the right-hand side is ``+inf`` and the bound holds trivially -- we check
  that stage-cost matrix is ``>= zeta I`` and record the instance as vacuous;
* expectation (as used in Lemma 14 and Theorem 1): the lower bound with
  ``x ~ Sigma0``, ``C~(L') - C~(L) >= 2 tr(Sigma_{L'}* Delta^T F) - tr(Sigma_{L'}* Delta^T W_L Delta)``.

A matrix inequality passes when its smallest eigenvalue is
``>= -RTOL (||P_{L'}*|| + ||P_L*|| + ||S(G)||)``, ``RTOL = 1e-10`` (Stein and
Riccati solutions at rounding level, conditioning ``<= 1e3``).
``L`` is drawn in ``Omega``, ``L' = L + s (L_1 - L)`` with ``L_1`` in ``Omega``
and ``s`` in ``[0, 1]`` (``Omega`` is convex, Lemma 5), so pairs range from
nearby to far apart.

Broken variant, rejected by the upper-bound check: the upper bound evaluated
along the trajectory of ``(K(L'), L')`` instead of ``(K~, L')`` -- the two
bounds would then coincide, which fails as soon as ``K(L') != K~``, since the
slack of the lower bound is ``S_{A'}((K(L') - K~)^T (Ru + B^T P_L* B)(K(L') - K~))``.

Not tested: initial states outside the matrix form (none: "for every x" is
exactly the Loewner order), ``L`` or ``L'`` outside ``Omega``.
"""

import numpy as np
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from lqverify._linalg import spectral_radius
from lqverify.riccati import solve_stein
from lqverify.policy import evaluate
from lqverify.projections import default_zeta
from lqverify.riccati import solve_inner
from lqverify.strategies import games, omega_members

from ._operators import n2
from ._record import record

RESULT, LABEL = "Lemma 12", "lemma:Cost_Diff3"

RTOL = 1e-10
BROKEN_SETTINGS = settings(max_examples=max(5, settings().max_examples // 3))



def sym(M):
    return (M + M.T) / 2.0


@st.composite
def instances(draw):
    game, sol = draw(games())
    zeta = default_zeta(game, solution=sol)
    L = draw(omega_members(game, zeta=zeta))
    L1 = draw(omega_members(game, zeta=zeta))
    s = draw(st.floats(0.0, 1.0))
    return game, zeta, L, L + s * (L1 - L), s


def _pieces(game, L, Lp):
    inn, inp = solve_inner(game, L), solve_inner(game, Lp)
    F = evaluate(game, inn.K, L).F
    D = Lp - L
    G = sym(D.T @ F + F.T @ D - D.T @ inn.W @ D)
    M = game.Ru + game.B.T @ inn.P @ game.B
    K_tilde = inn.K - np.linalg.solve(M, game.B.T @ inn.P @ game.C @ D)
    return inn, inp, F, D, G, K_tilde


def _psd_check(Y, *scales):
    """``Y >= 0`` up to ``RTOL`` times the scales: ``(passed, relative margin)``."""
    scale = sum(scales)
    lam = float(np.linalg.eigvalsh(sym(Y))[0])
    return lam >= -RTOL * scale, lam / scale if scale > 0 else 0.0


def _upper(game, inn, inp, G, K, Lp):
    """The upper-bound check along the trajectory of ``(K, L')``; ``None`` if
    that pair is not stabilizing (the bound is then ``+inf``)."""
    A_t = game.A - game.B @ K - game.C @ Lp
    if not spectral_radius(A_t) < 1.0:
        return None
    S = solve_stein(A_t.T, G)
    return _psd_check(S - (inp.P - inn.P), n2(inp.P), n2(inn.P), n2(S))


def _describe(game, s, D):
    return f"d={game.d} m1={game.m1} m2={game.m2} s={s:.3g} ||L'-L||={n2(D):.3g}"


@given(instances())
def test_lemma12_holds(inst):
    game, zeta, L, Lp, s = inst
    inn, inp, F, D, G, K_tilde = _pieces(game, L, Lp)
    where = _describe(game, s, D)
    A_p = game.A - game.B @ inp.K - game.C @ Lp
    S_low = solve_stein(A_p.T, G)
    low_ok, low_margin = _psd_check(inp.P - inn.P - S_low, n2(inp.P), n2(inn.P), n2(S_low))
    record(RESULT, LABEL, "lower bound for every x (Loewner form)", passed=low_ok,
           margin=low_margin, instance=where)
    # In expectation over x0 ~ Sigma0 (the form used by Lemma 14, Theorem 1).
    lhs = inp.cost - inn.cost
    rhs = float(np.sum(inp.Sigma * G))
    exp_scale = abs(inp.cost) + abs(inn.cost) + abs(rhs)
    exp_ok = lhs - rhs >= -RTOL * exp_scale
    record(RESULT, LABEL, "lower bound in expectation (Sigma_{L'}*)", passed=exp_ok,
           margin=(lhs - rhs) / exp_scale if exp_scale else 0.0, instance=where)
    up = _upper(game, inn, inp, G, K_tilde, Lp)
    if up is None:
        # RHS = +inf: its stage-cost matrix is >= zeta I because L' is in Omega.
        Q_t = game.Q + K_tilde.T @ game.Ru @ K_tilde - Lp.T @ game.Rv @ Lp
        up_ok, up_margin = _psd_check(Q_t - zeta * np.eye(game.d), n2(Q_t), zeta)
        check = "upper bound vacuous: (K~, L') not stabilizing, stage cost >= zeta I"
    else:
        up_ok, up_margin = up
        check = "upper bound for every x (Loewner form), (K~, L') stabilizing"
    record(RESULT, LABEL, check, passed=up_ok, margin=up_margin, instance=where)
    assert low_ok, low_margin
    assert exp_ok, (lhs, rhs)
    assert up_ok, up_margin


@BROKEN_SETTINGS
@given(instances())
def test_broken_trajectory_is_rejected(inst):
    game, zeta, L, Lp, s = inst
    inn, inp, F, D, G, K_tilde = _pieces(game, L, Lp)
    # The broken bound differs from the true one by the lower bound's slack;
    # it must be visible above rounding (it vanishes when K(L') = K~).
    A_p = game.A - game.B @ inp.K - game.C @ Lp
    S_low = solve_stein(A_p.T, G)
    slack = inp.P - inn.P - S_low
    assume(float(np.linalg.eigvalsh(sym(slack))[-1])
           > 1e3 * RTOL * (n2(inp.P) + n2(inn.P) + n2(S_low)))
    ok, margin = _upper(game, inn, inp, G, inp.K, Lp)
    record(RESULT, LABEL, "broken: upper bound along the (K(L'), L') trajectory", passed=ok,
           broken=True, margin=margin, instance=_describe(game, s, D))
    assert not ok
