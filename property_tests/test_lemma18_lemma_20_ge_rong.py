r"""Lemma 18 (``lemma:lemma_20_ge_rong``, after Lemma 20 of Fazel, Ge, Kakade &
Mesbahi 2018): if ``(K(L), L)`` and ``(K(L'), L')`` are stabilizing and
``||T_L*|| ||F_{L'}* - F_L*|| <= 1/2``, then for symmetric ``Sigma``

.. math::

    \|(\mathcal T_{L'}^* - \mathcal T_L^*)(\Sigma)\|
      \le 2\|\mathcal T_L^*\| \|\mathcal F_{L'}^* - \mathcal F_L^*\| \|\mathcal T_L^*(\Sigma)\|
      \le 2\|\mathcal T_L^*\|^2 \|\mathcal F_{L'}^* - \mathcal F_L^*\| \|\Sigma\|,

with ``T_L*`` of Lemma 16 and ``F_L*(X) = A_cl X A_cl^T`` of Lemma 17.

How it is checked.  Operator norms are computed as in the tests of Lemma 16
(``||T|| = ||T(I)||``, exact for the positive map ``T``) and Lemma 17
(``||F' - F||`` by maximization over the unit sphere, the larger of the
maximized value and the value attained by an explicit ``X``, both lower
bounds: :func:`F_diff_lower`).  ``L`` and ``L_1`` are drawn in ``Omega``
(``L_1`` replaced by a boundary point of ``Omega`` if the draws coincide, so
that ``L' != L``), and ``L' = L + s (L_1 - L)`` with ``s`` halved from 1 until
the hypothesis holds even for the rigorous upper bound
``N^+ = 2 ||A_cl|| ||E|| + ||E||^2 >= ||F' - F||`` (``E = B dK + C Delta``),
so the lemma applies.  A draw where 60 halvings do not reach the hypothesis
is rejected with that reason (no pair to test; it would otherwise leave
``L' = L``, where every check passes trivially).  Checks:

* the identity behind the lemma, ``T' - T = T' (F' - F) T``:
  ``(T_{L'}* - T_L*)(Sigma) = T_{L'}*((F_{L'}* - F_L*)(T_L*(Sigma)))`` to ``1e-9``
  relative.  The Stein solutions are at rounding level; ``1e-9`` leaves room
  for their conditioning (``||T_L*||``, recorded with each instance, was seen
  up to about ``1e3`` in the draws, with observed errors below ``1e-14``);
* the step ``||T_{L'}*|| <= 2 ||T_L*||`` the hypothesis buys
  (``T' = T (I - (F' - F) T)^{-1}``, a Neumann series);
* both inequalities of the lemma, with the computed ``||F' - F||`` (a lower
  bound of the true norm, so this is at least as strict as the lemma), to
  ``1e-9`` relative; ``Sigma`` is ``Sigma0`` and a drawn symmetric matrix
  (positive definite or not).

Broken variant, rejected by the identity check: ``T_L*`` in place of the
outer ``T_{L'}*`` (``T' - T = T (F' - F) T``, a first-order mistake), at pairs
where the dropped second-order term ``(T' - T)(F' - F)T(Sigma0)`` is above
``1e3`` times the identity's tolerance (below it no check at that tolerance
can see the mistake; such draws are rejected with that reason).

Not tested: pairs violating the hypothesis (the lemma says nothing there).
"""

import numpy as np
from hypothesis import assume, event, given, reject, settings
from hypothesis import strategies as st

from lqverify.projections import default_zeta
from lqverify.riccati import solve_inner
from lqverify.strategies import games, omega_members, grid_arrays

from ._record import record
from ._operators import F_diff_lower, T_apply, T_norm, distinct_second_member, n2

RESULT, LABEL = "Lemma 18", "lemma:lemma_20_ge_rong"

RTOL = 1e-9
BROKEN_SETTINGS = settings(max_examples=max(5, settings().max_examples // 3))


@st.composite
def instances(draw):
    game, sol = draw(games())
    zeta = default_zeta(game, solution=sol)
    L = draw(omega_members(game, zeta=zeta))
    L1 = distinct_second_member(game, zeta, L, draw(omega_members(game, zeta=zeta)))
    raw = draw(grid_arrays((game.d, game.d)))
    shift = draw(st.floats(-1.0, 1.0))
    S = (raw + raw.T) / 2.0 + shift * np.eye(game.d)
    if not np.any(S):
        S = np.eye(game.d)
    return game, L, L1, S


def _pair(game, L, L1):
    """``(A_cl, A_cl', s)`` with ``L' = L + s (L1 - L)`` satisfying the hypothesis,
    or ``None`` if 60 halvings of ``s`` do not reach it."""
    inn = solve_inner(game, L)
    A = game.A - game.B @ inn.K - game.C @ L
    nT = T_norm(A)
    s = 1.0
    for _ in range(60):
        Lp = L + s * (L1 - L)
        inp = solve_inner(game, Lp)
        Ap = game.A - game.B @ inp.K - game.C @ Lp
        E = A - Ap
        if nT * (2 * n2(A) * n2(E) + n2(E) ** 2) <= 0.5:
            return A, Ap, s
        s /= 2.0
    return None


def _pair_or_reject(game, L, L1):
    pair = _pair(game, L, L1)
    if pair is None:
        # No L' with the lemma's hypothesis along this segment (within 2^-60
        # of L): there is nothing to test, and L' = L would pass trivially.
        event("rejected: 60 halvings of s did not reach the lemma's hypothesis")
        reject()
    return pair


def _identity(A, Ap, Sigma, *, outer_new=True):
    lhs = T_apply(Ap, Sigma) - T_apply(A, Sigma)
    TS = T_apply(A, Sigma)
    inner = Ap @ TS @ Ap.T - A @ TS @ A.T
    rhs = T_apply(Ap if outer_new else A, inner)
    scale = n2(T_apply(Ap, Sigma)) + n2(TS)
    err = n2(lhs - rhs) / scale
    return err <= RTOL, err


@given(instances())
def test_lemma18_holds(inst):
    game, L, L1, S = inst
    A, Ap, s = _pair_or_reject(game, L, L1)
    nT, nTp = T_norm(A), T_norm(Ap)
    nF = F_diff_lower(Ap, A, diff=Ap - A)[0]
    where = (f"d={game.d} m1={game.m1} m2={game.m2} s={s:.3g} ||T||={nT:.4g} "
             f"||T||*||F'-F||={nT * nF:.3g}")
    checks = {}
    for tag, Sigma in (("Sigma0", game.Sigma0), ("drawn", S)):
        ok, err = _identity(A, Ap, Sigma)
        checks[f"identity T'-T = T'(F'-F)T ({tag})"] = (ok, RTOL - err, err)
        lhs = n2(T_apply(Ap, Sigma) - T_apply(A, Sigma))
        mid = 2.0 * nT * nF * n2(T_apply(A, Sigma))
        right = 2.0 * nT**2 * nF * n2(Sigma)
        tiny = np.finfo(float).tiny
        checks[f"||(T'-T)(S)|| <= 2||T|| ||F'-F|| ||T(S)|| ({tag})"] = (
            lhs <= mid * (1 + RTOL) + RTOL * n2(T_apply(A, Sigma)), (mid - lhs) / max(mid, tiny),
            lhs / mid if mid > 0 else None)
        checks[f"2||T|| ||F'-F|| ||T(S)|| <= 2||T||^2 ||F'-F|| ||S|| ({tag})"] = (
            mid <= right * (1 + RTOL), (right - mid) / max(right, tiny),
            mid / right if right > 0 else None)
    checks["||T_{L'}*|| <= 2||T_L*|| (from the hypothesis)"] = (
        nTp <= 2.0 * nT * (1 + RTOL), 1.0 - nTp / (2.0 * nT), nTp / (2.0 * nT))
    for name, (ok, margin, ratio) in checks.items():
        record(RESULT, LABEL, name, passed=ok, margin=margin, ratio=ratio, instance=where)
    assert all(ok for ok, _, _ in checks.values()), checks


@BROKEN_SETTINGS
@given(instances())
def test_broken_identity_is_rejected(inst):
    game, L, L1, S = inst
    A, Ap, s = _pair_or_reject(game, L, L1)
    # The broken right-hand side differs from the true one by the second-order
    # term (T' - T)((F' - F)(T(Sigma))); it is visible to the identity check
    # only when that term is well above RTOL relative to the check's scale.
    TS = T_apply(A, game.Sigma0)
    dropped = T_apply(Ap, Ap @ TS @ Ap.T - A @ TS @ A.T) - T_apply(A, Ap @ TS @ Ap.T - A @ TS @ A.T)
    assume(n2(dropped) > 1e3 * RTOL * (n2(T_apply(Ap, game.Sigma0)) + n2(TS)))
    ok, err = _identity(A, Ap, game.Sigma0, outer_new=False)
    record(RESULT, LABEL, "broken: T'-T = T(F'-F)T (outer T' replaced by T)", passed=ok,
           broken=True, margin=RTOL - err, ratio=err,
           instance=f"d={game.d} m1={game.m1} m2={game.m2} s={s:.3g}")
    assert not ok
