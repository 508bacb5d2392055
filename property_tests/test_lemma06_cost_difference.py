r"""Lemma 6 (``lemma:Cost_Diff``, cost difference): for stabilizing ``(K, L)``
and ``(K', L')`` and the trajectory ``x'_t`` of ``(K', L')`` from ``x'_0 = x``,

.. math::

    V_{K',L'}(x) - V_{K,L}(x) = \sum_{t\ge0} A_{K,L}(x'_t, -K'x'_t, -L'x'_t)
    \quad (equ:Cost\_Diff),

and the advantage ``A_{K,L}(x, u, v) = c(x, u, v) + V_{K,L}(Ax + Bu + Cv) -
V_{K,L}(x)`` at ``u = -K'x``, ``v = -L'x`` is ``x^T M x`` with
(``equ:Advantage_Diff``, ``dK = K' - K``, ``dL = L' - L``, ``P = P_{K,L}``)

.. math::

    M = 2\,\mathrm{sym}(dK^T E_{K,L}) + dK^T (R^u + B^T P B) dK
      + 2\,\mathrm{sym}(dL^T F_{K,L}) + dL^T (-R^v + C^T P C) dL
      + 2\,\mathrm{sym}(dL^T C^T P B\, dK).

How it is checked, with exact closed forms (``V_{K,L}(x) = x^T P_{K,L} x``):

* the advantage formula against its definition at random ``x``
  (relative to ``|c| + |V(x_next)| + |V(x)|``, ``<= ADV_RTOL``);
* ``equ:Cost_Diff`` for every ``x`` at once: the sum of ``x_t'^T M x_t'``
  along the trajectory is ``x^T Y x`` with ``Y = sum_t (A'^t)^T M A'^t``, the
  solution of ``Y = A'^T Y A' + M`` (``A' = A - B K' - C L'``), so the claim
  is ``P_{K',L'} - P_{K,L} = Y`` (relative ``<= DIFF_RTOL``);
* in expectation (``x ~ D``, ``E x x^T = Sigma0``):
  ``C(K', L') - C(K, L) = tr(Sigma_{K',L'} M)``, since
  ``E sum_t x'_t x'^T_t = Sigma_{K',L'}`` (relative to
  ``|C'| + |C| + ||Sigma'|| ||M||``, ``<= DIFF_RTOL``).

Pairs: ``(K, L)`` from :func:`stabilizing_pairs` around ``(K*, L*)`` and
``(K', L')`` from :func:`stabilizing_pairs` around ``(K, L)``.

Broken input, rejected by the same expectation check: the roles swapped,
``tr(Sigma_{K,L} M)`` (the state distribution of the *old* pair).  The
error it makes is ``tr((Sigma_{K,L} - Sigma_{K',L'}) M)``, second order in
the step (both sides agree to first order: that is Lemma 3), so the broken
test uses a step of relative size ~0.2 and discards the rare draws whose
predicted error is at rounding level.

Nothing of the "there exists a constant" kind here: the lemma is an identity.
"""

import numpy as np
import scipy.linalg
from hypothesis import assume, given
from hypothesis import strategies as st

from lqverify import evaluate
from lqverify.policy import closed_loop_spectral_radius
from lqverify.strategies import games, stabilizing_pairs, grid_arrays

from ._record import record

RESULT, LABEL = "Lemma 6", "lemma:Cost_Diff"



#: The advantage formula is polynomial algebra on P: rounding ~d eps
#: relative to the size of the terms; 1e-11 leaves headroom.
ADV_RTOL = 1e-11
#: Identities between Stein solutions with rho <= 0.999 (condition of the
#: Stein operator <= 1/(1 - rho^2) ~ 500): ~1e-12 relative; 1e-9 leaves headroom.
DIFF_RTOL = 1e-9


def _sym(X):
    return X + X.T


def advantage_matrix(game, ev, K2, L2):
    """``M`` of ``equ:Advantage_Diff`` for the base evaluation ``ev`` of
    ``(K, L)`` and the new pair ``(K2, L2)``."""
    P, B, C = ev.P, game.B, game.C
    dK, dL = K2 - ev.K, L2 - ev.L
    return (_sym(dK.T @ ev.E) + dK.T @ (game.Ru + B.T @ P @ B) @ dK
            + _sym(dL.T @ ev.F) + dL.T @ (-game.Rv + C.T @ P @ C) @ dL
            + _sym(dL.T @ C.T @ P @ B @ dK))


def advantage_by_definition(game, ev, K2, L2, x):
    u, v = -K2 @ x, -L2 @ x
    c = x @ game.Q @ x + u @ game.Ru @ u - v @ game.Rv @ v
    xn = game.A @ x + game.B @ u + game.C @ v
    Vn, V = xn @ ev.P @ xn, x @ ev.P @ x
    return c + Vn - V, abs(c) + abs(Vn) + abs(V)


def expectation_check(game, ev_old, ev_new, M, *, Sigma):
    """``C(K',L') - C(K,L) = tr(Sigma M)``: returns ``(passed, relative error)``
    for the state correlation ``Sigma`` supplied (the lemma says
    ``Sigma_{K',L'}``)."""
    lhs = ev_new.cost - ev_old.cost
    rhs = float(np.sum(Sigma * M))
    scale = abs(ev_new.cost) + abs(ev_old.cost) + np.linalg.norm(Sigma) * np.linalg.norm(M)
    err = abs(lhs - rhs) / scale
    return bool(err <= DIFF_RTOL), float(err)


@st.composite
def two_pairs(draw):
    game, sol = draw(games())
    K, L = draw(stabilizing_pairs(game, radius=0.5))
    K2, L2 = draw(stabilizing_pairs(game, center=(K, L), radius=0.5))
    return game, (K, L), (K2, L2)


def _desc(game):
    return f"d={game.d} m1={game.m1} m2={game.m2}"


@given(two_pairs(), st.data())
def test_advantage_formula_matches_definition(inst, data):
    game, (K, L), (K2, L2) = inst
    ev = evaluate(game, K, L)
    M = advantage_matrix(game, ev, K2, L2)
    x = data.draw(grid_arrays((game.d,)), label="x")
    a_def, scale = advantage_by_definition(game, ev, K2, L2, x)
    err = abs(a_def - x @ M @ x) / scale if scale > 0 else 0.0
    record(RESULT, LABEL, "advantage formula (equ:Advantage_Diff) = definition", passed=err <= ADV_RTOL,
           margin=ADV_RTOL - err, ratio=err, instance=_desc(game))
    assert err <= ADV_RTOL, err


@given(two_pairs())
def test_cost_difference_is_the_sum_of_advantages(inst):
    game, (K, L), (K2, L2) = inst
    ev, ev2 = evaluate(game, K, L), evaluate(game, K2, L2)
    M = advantage_matrix(game, ev, K2, L2)
    # Pointwise (every x): sum_t x'_t^T M x'_t = x^T Y x, Y = A'^T Y A' + M.
    Y = scipy.linalg.solve_discrete_lyapunov(ev2.A_cl.T, M)
    dP = ev2.P - ev.P
    err_P = float(np.linalg.norm(dP - Y) / (np.linalg.norm(ev2.P) + np.linalg.norm(ev.P)))
    # In expectation: C(K', L') - C(K, L) = tr(Sigma_{K',L'} M).
    ok, err_C = expectation_check(game, ev, ev2, M, Sigma=ev2.Sigma)
    passed = ok and err_P <= DIFF_RTOL
    record(RESULT, LABEL, "V' - V = sum of advantages (pointwise and in expectation)", passed=passed,
           margin=DIFF_RTOL - max(err_P, err_C), ratio=max(err_P, err_C), instance=_desc(game))
    assert err_P <= DIFF_RTOL, err_P
    assert ok, err_C


@given(games(), st.data())
def test_broken_old_state_distribution_is_rejected(pair, data):
    game, sol = pair
    K, L = data.draw(stabilizing_pairs(game, radius=0.5), label="K, L")
    DK = data.draw(grid_arrays(K.shape), label="DK")
    DL = data.draw(grid_arrays(L.shape), label="DL")
    if not np.sqrt(np.sum(DK**2) + np.sum(DL**2)) > 1e-6:  # (near) zero: fixed direction
        DK = np.ones_like(DK)
    n = float(np.sqrt(np.sum(DK**2) + np.sum(DL**2)))
    t = 0.2 * max(1.0, float(np.sqrt(np.sum(K**2) + np.sum(L**2)))) / n
    for _ in range(60):
        if closed_loop_spectral_radius(game, K + t * DK, L + t * DL) < 1:
            break
        t /= 2  # ends: (K, L) is stabilizing
    K2, L2 = K + t * DK, L + t * DL
    ev, ev2 = evaluate(game, K, L), evaluate(game, K2, L2)
    M = advantage_matrix(game, ev, K2, L2)
    scale = abs(ev2.cost) + abs(ev.cost) + np.linalg.norm(ev.Sigma) * np.linalg.norm(M)
    predicted = abs(float(np.sum((ev.Sigma - ev2.Sigma) * M))) / scale
    assume(predicted > 1e3 * DIFF_RTOL)  # a genuinely different distribution
    ok, err = expectation_check(game, ev, ev2, M, Sigma=ev.Sigma)
    record(RESULT, LABEL, "broken: tr(Sigma_{K,L} M) instead of tr(Sigma_{K',L'} M)", passed=ok,
           broken=True, ratio=err, instance=_desc(game))
    assert not ok, err
