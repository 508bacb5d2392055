r"""Lemma 7 (``lemma:optim_of_KL``): under Assumption 1, for every ``L`` in
``Omega_ = {L : Q - L^T Rv L > 0}`` the inner Riccati equation
``equ:Inner_Riccati`` has a solution ``P_L* > 0``, ``(K(L), L)`` is
stabilizing, ``K(L)`` is optimal (``C(K(L), L) <= C(K, L)`` for every ``K``),
and

.. math::  Q - L^T R^v L \;\preceq\; P_L^* \;\preceq\; P^*,

so that ``C(K(L), L) <= C(K*, L*)``.

How it is checked.  Games from :func:`lqverify.strategies.games`, ``L``
from :func:`lqverify.strategies.omega_underline_members`, ``P_L*`` and
``K(L)`` from :func:`lqverify.riccati.solve_inner`.

* ``P_L* > 0`` and ``rho(A - B K(L) - C L) < 1``;
* optimality at random ``K`` with ``(K, L)`` stabilizing (drawn by
  :func:`stabilizing_pairs` on the auxiliary game with ``A - C L`` for
  ``A`` and ``C = 0``, so only ``K`` moves): ``C(K, L) - C(K(L), L) >= 0``
  up to ``COST_RTOL`` relative;
* the ordering by eigenvalue margins: ``lambda_min(P_L* - Q_L) >= 0`` and
  ``lambda_min(P* - P_L*) >= 0`` up to ``PSD_RTOL ||P*||``, and
  ``C(K(L), L) <= C(K*, L*)``.

Broken inputs, rejected by the same check: the reversed lower bound
``P_L* <= Q - L^T Rv L`` (``P_L* - Q_L = K^T Ru K + A_cl^T P_L* A_cl`` is
nonzero), and two deterministic ``L`` just outside ``Omega_`` in the
paper's Case 1, where the conclusion does fail: ``L = 2 L*/||L*||`` (the
inner problem is solvable but ``P_L* <= P*`` fails, ``(K*, L)`` not being
stabilizing) and ``L = 1.1 e_3^T`` (``P_L*`` is indefinite).  Outside
``Omega_`` the conclusion can also survive, so random ``L`` outside it
are not a deterministic broken input.

Nothing of the "there exists a constant" kind here.
"""

import copy

import numpy as np
import pytest
from hypothesis import event, given, reject
from hypothesis import strategies as st

from lqverify.certificates import verify
from lqverify import cost, paper_case, solve_gare
from lqverify.errors import InnerProblemError
from lqverify.riccati import solve_inner
from lqverify.strategies import games, omega_underline_members, stabilizing_pairs

from ._certs import assert_checks_named, failed_checks, to_float, to_hex
from ._record import record

RESULT, LABEL = "Lemma 7", "lemma:optim_of_KL"



#: Costs are Stein solutions with rho <= 0.999 (condition <= ~500): right to
#: ~1e-12 relative; 1e-9 leaves headroom.
COST_RTOL = 1e-9
#: P_L* (DARE + Newton polish) and P* (GARE + Newton) are each right to
#: ~1e-13 relative here; the margins are differences of them, and vanish
#: at L = L* (P_L* = P*), so the tolerance is relative to ||P*||.
PSD_RTOL = 1e-9


def _min_eig(M):
    return float(np.linalg.eigvalsh((M + M.T) / 2)[0])


def lemma7_check(game, sol, L, *, reverse_lower=False):
    """Lemma 7's conclusion at ``L`` except optimality: returns
    ``(passed, margins)`` with the margins relative to ``||P*||``.
    ``reverse_lower`` checks the (wrong) claim ``P_L* <= Q_L`` instead of
    ``Q_L <= P_L*``."""
    try:
        inn = solve_inner(game, L)
    except InnerProblemError as exc:
        return False, {"inner": str(exc)}
    scale = float(np.linalg.norm(sol.P, 2))
    Q_L = game.Q - L.T @ game.Rv @ L
    lower = Q_L - inn.P if reverse_lower else inn.P - Q_L
    m = {
        "P_L_pd": _min_eig(inn.P) / scale,
        "stability": 1.0 - inn.spectral_radius,
        "lower": _min_eig(lower) / scale,
        "upper": _min_eig(sol.P - inn.P) / scale,
        "value": (sol.value - inn.cost) / abs(sol.value),
    }
    passed = (m["P_L_pd"] > 0 and m["stability"] > 0 and m["lower"] >= -PSD_RTOL
              and m["upper"] >= -PSD_RTOL and m["value"] >= -COST_RTOL)
    return bool(passed), m


def _K_only(game, L):
    return game.replace(A=game.A - game.C @ L, C=np.zeros_like(game.C))


@st.composite
def instances(draw):
    game, sol = draw(games())
    L = draw(omega_underline_members(game))
    return game, sol, L


def _desc(game, L):
    lam = _min_eig(game.Q - L.T @ game.Rv @ L) / _min_eig(game.Q)
    return f"d={game.d} m1={game.m1} m2={game.m2} lambda_min(Q_L)/lambda_min(Q)={lam:.3g}"


@given(instances())
def test_inner_solution_is_bounded_between_Q_L_and_P_star(inst):
    game, sol, L = inst
    passed, m = lemma7_check(game, sol, L)
    record(RESULT, LABEL, "P_L* > 0, (K(L),L) stabilizing, Q_L <= P_L* <= P*, C~(L) <= C*",
           passed=passed, margin=min(m.values()) if "inner" not in m else None,
           instance=_desc(game, L))
    assert passed, m


@given(instances(), st.data())
def test_K_of_L_is_optimal(inst, data):
    game, sol, L = inst
    inn = solve_inner(game, L)
    K, _ = data.draw(stabilizing_pairs(_K_only(game, L), center=(inn.K, L)), label="K")
    c = cost(game, K, L)
    margin = (c - inn.cost) / max(abs(c), abs(inn.cost))
    record(RESULT, LABEL, "C(K, L) >= C(K(L), L) for stabilizing K", passed=margin >= -COST_RTOL,
           margin=margin, instance=_desc(game, L))
    assert margin >= -COST_RTOL, margin


@given(instances())
def test_broken_reversed_lower_bound_is_rejected(inst):
    game, sol, L = inst
    passed, m = lemma7_check(game, sol, L, reverse_lower=True)
    record(RESULT, LABEL, "broken: claim P_L* <= Q - L^T Rv L", passed=passed, broken=True,
           margin=m.get("lower"), instance=_desc(game, L))
    assert not passed, m


def _case1_outside(which):
    game = paper_case(1)
    sol = solve_gare(game)
    if which == "2 L*/||L*||":
        return game, sol, 2.0 * sol.L / np.linalg.norm(sol.L)
    return game, sol, np.array([[0.0, 0.0, 1.1]])


@pytest.mark.parametrize("which", ["2 L*/||L*||", "1.1 e_3^T"])
def test_broken_L_outside_omega_underline_is_rejected(which):
    game, sol, L = _case1_outside(which)
    assert _min_eig(game.Q - L.T @ game.Rv @ L) < 0  # outside Omega_
    passed, m = lemma7_check(game, sol, L)
    record(RESULT, LABEL, f"broken: Case 1 at L = {which} outside Omega_", passed=passed,
           broken=True, margin=min(m.values()) if "inner" not in m else None,
           instance=f"case1 L={which}")
    assert not passed, m


# --- the checker's inner-bound claim (issue 14) -----------------------------------
# Q_L <= P_L_lower <= P_L* <= P_hat <= P_star_lower <= P* certified at drawn L
# in Omega_underline verifies; P_L_lower above P_L* (P_hat + I) must fail its
# LMI (M_lower(P) >= 0 implies P <= P_L*) and P_hat above P_star_lower the
# ordering.  Twins are re-sealed, so only the mathematics rejects them.

@given(games(d=st.integers(1, 3), m1=st.integers(1, 2), m2=st.integers(1, 2)), st.data())
def test_inner_bound_certificates_verify_and_broken_orderings_fail(drawn, data):
    from lqverify.certificates.producer import certify_inner_bound

    game, sol = drawn
    L = data.draw(omega_underline_members(game, max_fill=0.8), label="L")
    gap = float(np.linalg.eigvalsh(sol.P - solve_inner(game, L).P)[0])
    if not gap > 1e-9 * float(np.abs(sol.P).max()):
        # P_L* = P* in a direction (e.g. L = L* = 0 with C = 0): the order
        # P_hat <= P_star_lower then leaves no slack for an irrational P*, and
        # the producer says so (NotCertifiedError) rather than certifying.
        event("P_L* = P* in some direction: no certificate with a margin")
        reject()
    res = certify_inner_bound(game, L, solution=sol)
    report = verify(res.certificate)
    assert report.valid
    assert_checks_named(report)
    w = res.certificate["witness"]
    P_hat, P_star_lower = to_float(w["P_hat"]), to_float(w["P_star_lower"])
    I = np.eye(game.d)
    for field, M, check in (("P_L_lower", P_hat + I, "P_L_lower_lmi"),
                            ("P_hat", P_star_lower + I, "P_star_lower_above_P_hat")):
        broken = copy.deepcopy(res.certificate)
        broken["witness"][field] = to_hex(M)
        failed = failed_checks(broken)
        assert check in failed, (field, failed)
    # The claim's checks, by name and in order (docs/certificates.md), and a
    # twin per inequality whose sign matters: P_L_lower := -Q_L / 2 is not
    # above Q_L (though -Q_L/2 + Q_L would be >= 0); nash_L := L* + t I far
    # outside Omega_underline; P_hat := 0 breaks its Lyapunov inequality
    # (0 - A^T 0 A - Q_KL = -Q_KL, and Q_KL = Q + K^T Ru K - L^T Rv L > 0).
    assert [c.name for c in report.checks] == INNER_BOUND_CHECKS
    Q_L = game.Q - L.T @ game.Rv @ L
    nash_L = to_float(w["nash_L"])
    t = 2.0 * np.sqrt(np.linalg.norm(game.Q, 2) / np.linalg.eigvalsh(game.Rv)[0])
    for field, M, check in (("P_L_lower", -0.5 * Q_L, "P_L_lower_above_Q_L"),
                            ("nash_L", nash_L + t * np.eye(*nash_L.shape), "nash_L_in_Omega_underline"),
                            ("P_hat", np.zeros_like(P_hat), "P_hat_lyapunov")):
        broken = copy.deepcopy(res.certificate)
        broken["witness"][field] = to_hex(M)
        failed = failed_checks(broken)
        assert check in failed, (field, failed)
    record(RESULT, LABEL, "inner-bound: valid, broken orderings fail", passed=True,
           instance=f"d={game.d}")


#: The checks of an inner-bound certificate, in order (docs/certificates.md).
INNER_BOUND_CHECKS = [
    "game_Ru_pd", "L_in_Omega_underline", "X_symmetric", "X_pd", "stein_X", "P_hat_symmetric",
    "P_hat_lyapunov", "P_L_lower_symmetric", "P_L_lower_lmi", "P_L_lower_above_Q_L",
    "nash_L_in_Omega_underline", "P_star_lower_symmetric", "P_star_lower_lmi",
    "P_star_lower_above_P_hat"]


def _true_distance(game, L_tilde, zeta, M, S):
    """``min ||L - L_tilde||_{M,S}^2`` over ``Omega(zeta)``, solved by cvxpy."""
    from .test_lemma08_proj_prop import _sdp_projection

    return _sdp_projection(game, L_tilde, zeta, M, S)


def _inner_riccati_terms(game, L, P):
    """The terms of ``equ:Inner_Riccati`` at ``P``, written out from the paper."""
    A_L = game.A - game.C @ L
    Q_L = game.Q - L.T @ game.Rv @ L
    APA = A_L.T @ P @ A_L
    BPA = game.B.T @ P @ A_L
    corr = BPA.T @ np.linalg.solve(game.Ru + game.B.T @ P @ game.B, BPA)
    return APA, Q_L, corr, APA + Q_L - corr - P


@given(instances(), st.floats(0.5, 2.0))
def test_P_L_solves_the_inner_riccati_equation_and_its_residual_is_its_definition(inst, scale):
    from lqverify.riccati import inner_riccati_residual

    game, sol, L = inst
    inn = solve_inner(game, L)
    APA, Q_L, corr, res = _inner_riccati_terms(game, L, inn.P)
    size = sum(np.linalg.norm(X) for X in (APA, Q_L, corr, inn.P))
    assert np.linalg.norm(res) <= 1e-10 * size
    assert inner_riccati_residual(game, L, inn.P) <= 1e-10
    # Off the solution, the function is the equation's relative residual.
    P = scale * inn.P
    APA, Q_L, corr, res = _inner_riccati_terms(game, L, P)
    direct = np.linalg.norm(res) / sum(np.linalg.norm(X) for X in (APA, Q_L, corr, P))
    got = inner_riccati_residual(game, L, P)
    ok = abs(got - direct) <= 1e-9 * direct + 1e-15
    record(RESULT, LABEL, "P_L* solves equ:Inner_Riccati; residual = its definition",
           passed=ok, instance=_desc(game, L))
    assert ok, (got, direct)
    if abs(scale - 1) > 0.05:
        assert got > 1e-6  # a scaled solution is not a solution (P_L* != 0)
