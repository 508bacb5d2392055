r"""Lemma 3 (``lemma:policy_grad``): the policy gradients of ``C(K, L)`` are

.. math::

    \nabla_K C = 2[(R^u + B^T P_{K,L} B) K - B^T P_{K,L}(A - C L)]\Sigma_{K,L},\\
    \nabla_L C = 2[(-R^v + C^T P_{K,L} C) L - C^T P_{K,L}(A - B K)]\Sigma_{K,L}.

Checked against finite differences of ``C(K, L)`` at random stabilizing
pairs of random games satisfying Assumption 1 (:mod:`lqverify.generators`,
drawn by seed), relative error ``<= 1e-6``, with the five-point stencil at an
adaptive step (``order=4, step="adaptive"`` of
:func:`lqverify.gradcheck.check_gradient`).  A fixed step fails on some
draws for a reason that is not the lemma's: pairs near the boundary of the
stabilizing set make the cost steep (seed 97152022, ``d = 2``,
``rho = 0.9935``: the three-point stencil at ``h = eps^(1/3)`` has
truncation error ``1.3e-6``), and elsewhere the cost, from a Stein solve
accurate to ~1e-12 relative, has a gradient small beside ``C / ||X||``
(seed 80728098: rounding error ``1.9e-6`` at that step, ``9e-9`` at
``h = 7e-4``).  The adaptive rule picks, per draw, the step whose
estimate agrees best with the next smaller one.  The broken
variant (the sign of ``nabla_L`` flipped, as a descent-for-both bug would
have it) must fail the same check.
"""

import copy

import numpy as np
import pytest
from hypothesis import event, reject
from hypothesis import assume, example, given
from hypothesis import strategies as st

from lqverify.certificates import verify
from lqverify.policy import closed_loop_spectral_radius
from lqverify.strategies import games, grid_arrays, stabilizing_pairs
from lqverify import cost, evaluate
from lqverify.generators import random_game, random_stabilizing_pair
from lqverify.gradcheck import check_gradient

from ._certs import assert_checks_named, failed_checks, to_hex
from ._record import record

RESULT, LABEL = "Lemma 3", "lemma:policy_grad"

RTOL = 1e-6

instances = st.builds(
    lambda seed, d, m1, m2, radius: (seed, d, m1, m2, radius),
    st.integers(0, 2**32 - 1),
    st.integers(1, 6),
    st.integers(1, 3),
    st.integers(1, 3),
    st.floats(0.01, 0.5),
)


def _instance(args):
    seed, d, m1, m2, radius = args
    game, _ = random_game(seed, d=d, m1=m1, m2=m2)
    K, L = random_stabilizing_pair(game, seed + 1, radius=radius)
    return game, K, L, evaluate(game, K, L)


@given(instances)
@example((97152022, 2, 1, 1, 0.5))       # steep: a fixed three-point step fails here
@example((80728098, 2, 1, 2, 0.0625))    # small gradient: a fixed small step fails here
def test_lemma3_gradients_match_finite_differences(args):
    game, K, L, ev = _instance(args)
    ck = check_gradient(lambda X: cost(game, X, L), K, ev.grad_K, rtol=RTOL, order=4, step="adaptive")
    cl = check_gradient(lambda X: cost(game, K, X), L, ev.grad_L, rtol=RTOL, order=4, step="adaptive")
    err = max(ck.relative_error, cl.relative_error)
    record(RESULT, LABEL, "gradients = central differences", passed=ck.passed and cl.passed,
           margin=RTOL - err, ratio=err, instance=f"d={game.d} m1={game.m1} m2={game.m2}")
    assert ck.passed, ck.relative_error
    assert cl.passed, cl.relative_error


@given(instances)
def test_broken_variant_is_rejected(args):
    game, K, L, ev = _instance(args)
    assume(np.linalg.norm(ev.grad_L) > 0)  # a random pair is not stationary a.s.
    bad = check_gradient(lambda X: cost(game, K, X), L, -ev.grad_L, rtol=RTOL, order=4, step="adaptive")
    record(RESULT, LABEL, "broken: sign of grad_L flipped", passed=bad.passed, broken=True,
           ratio=bad.relative_error)
    assert not bad.passed


# --- The domain of the lemma: stabilizing pairs, decided at the boundary ----
#
# The gradients (and the cost) exist exactly for rho(A - B K - C L) < 1.  A
# closed loop that is triangular has its eigenvalues on its diagonal, and
# LAPACK returns them exactly, so a pair can be put *on* the boundary:
# rho = 1 exactly must be refused (evaluate raises, cost is +inf, the gate
# says "not stabilizing"), and the float just inside must be accepted.  A
# gate that accepted rho <= 1 (a one-character change) fails here.

@st.composite
def _boundary_loops(draw):
    d = draw(st.integers(1, 4))
    k = draw(st.integers(0, d - 1))
    sign = draw(st.sampled_from([1.0, -1.0]))
    diag = np.array(draw(st.lists(st.floats(-0.9, 0.9), min_size=d, max_size=d)))
    upper = np.triu(np.array(draw(st.lists(st.lists(st.floats(-2, 2), min_size=d, max_size=d),
                                           min_size=d, max_size=d))), 1)
    return d, k, sign, diag, upper


@given(_boundary_loops())
def test_the_stabilizing_gate_refuses_rho_exactly_one(args):
    from lqverify import NotStabilizingError, ZeroSumLQGame, is_stabilizing

    d, k, sign, diag, upper = args

    def game_with(entry):
        dg = diag.copy()
        dg[k] = entry
        A = np.diag(dg) + upper  # K = L = 0: the closed loop is A itself
        return ZeroSumLQGame(A=A, B=np.ones((d, 1)), C=np.ones((d, 1)), Q=np.eye(d),
                             Ru=1.0, Rv=1.0)

    zero = (np.zeros((1, d)), np.zeros((1, d)))
    on = game_with(sign)
    inside = game_with(sign * np.nextafter(1.0, 0.0))
    assert not is_stabilizing(on, *zero)
    assert cost(on, *zero, unstable="inf") == np.inf
    try:
        evaluate(on, *zero)
        raise AssertionError("evaluate accepted rho = 1")
    except NotStabilizingError:
        pass
    assert is_stabilizing(inside, *zero)
    assert np.isfinite(cost(inside, *zero, unstable="inf"))
    record(RESULT, LABEL, "the stabilizing gate at rho = 1 exactly", passed=True,
           instance=f"d={d}, eigenvalue {sign:+g} at position {k}")


# --- the checker's stabilizing claim (issue 14) ----------------------------------
# A certificate of X > 0, X - Acl X Acl^T > 0 at drawn stabilizing pairs
# verifies; the same witness for the pair moved along a drawn direction until
# rho(Acl) >= 1 must fail stein_X (no X can certify an unstable loop).

@given(games(d=st.integers(1, 3), m1=st.integers(1, 2), m2=st.integers(1, 2)), st.data())
def test_stabilizing_certificates_verify_and_an_unstable_twin_fails(drawn, data):
    from lqverify.certificates.producer import certify_stabilizing

    game, _ = drawn
    K, L = data.draw(stabilizing_pairs(game, radius=0.5), label="(K, L)")
    res = certify_stabilizing(game, K, L)
    report = verify(res.certificate)
    assert report.valid
    assert_checks_named(report)
    assert [c.name for c in report.checks] == ["X_symmetric", "X_pd", "stein_X"]
    # the pair moved along a drawn direction until it is not stabilizing
    D = data.draw(grid_arrays(K.shape), label="D")
    if not np.linalg.norm(D) > 1e-6:
        D = np.ones_like(K)
    t = 1.0
    while closed_loop_spectral_radius(game, K + t * D, L) < 1.0:
        t *= 2.0
        if t > 1e12:  # the direction does not destabilize (e.g. B = 0 on it)
            event("no destabilizing direction")
            reject()
    broken = copy.deepcopy(res.certificate)
    broken["parameters"]["K"] = to_hex(K + t * D)
    failed = failed_checks(broken)
    assert "stein_X" in failed, failed
    record(RESULT, LABEL, "stabilizing: valid, and the unstable twin fails", passed=True,
           instance=f"d={game.d}")


# --- evaluate()'s gradients are Lemma 3's formulas ----------------------------
#
# grad_K = 2 E_{K,L} Sigma_{K,L} and grad_L = 2 F_{K,L} Sigma_{K,L}
# (equ:def_E_F_mu_1), with P_{K,L} and Sigma_{K,L} solved here by scipy's
# Lyapunov solver, a route independent of lqverify's Stein solvers; and each
# gradient is the derivative of `cost` (central differences).

@given(instances)
def test_evaluated_gradients_are_the_lemma3_formulas(args):
    from scipy.linalg import solve_discrete_lyapunov

    game, K, L, _ = _instance(args)
    ev = evaluate(game, K, L)
    A_cl = game.A - game.B @ K - game.C @ L
    P = solve_discrete_lyapunov(A_cl.T, game.Q + K.T @ game.Ru @ K - L.T @ game.Rv @ L)
    S = solve_discrete_lyapunov(A_cl, game.Sigma0)
    E = (game.Ru + game.B.T @ P @ game.B) @ K - game.B.T @ P @ (game.A - game.C @ L)
    F = (-game.Rv + game.C.T @ P @ game.C) @ L - game.C.T @ P @ (game.A - game.B @ K)
    pairs = [(ev.P, P), (ev.Sigma, S), (ev.E, E), (ev.F, F), (ev.grad_K, 2 * E @ S),
             (ev.grad_L, 2 * F @ S)]
    worst = max(np.linalg.norm(got - want) / max(np.linalg.norm(want), 1e-300)
                for got, want in pairs)
    gk = check_gradient(lambda X: cost(game, X, L), K, ev.grad_K, rtol=RTOL, order=4,
                        step="adaptive")
    gl = check_gradient(lambda X: cost(game, K, X), L, ev.grad_L, rtol=RTOL, order=4,
                        step="adaptive")
    ok = worst <= 1e-8 and gk.passed and gl.passed
    record(RESULT, LABEL, "grad_K = 2 E Sigma, grad_L = 2 F Sigma (evaluate)", passed=ok,
           ratio=worst, instance=f"d={game.d} m1={game.m1} m2={game.m2}")
    assert worst <= 1e-8, worst
    assert gk.passed and gl.passed, (gk.relative_error, gl.relative_error)


# --- At user scale: d >= 10, where the Stein equations take the Cayley-Schur
# route (below it, the Kronecker one) ----------------------------------------
#
# The evaluation's spectral radius (read off the Schur form), P, Sigma and
# the gradients against numpy's eigenvalues and scipy's Lyapunov solver; an
# unstable twin (the closed loop scaled past rho = 1) is refused by the gate.

large_instances = st.builds(
    lambda seed, d, m1, m2: (seed, d, m1, m2),
    st.integers(0, 2**32 - 1), st.integers(10, 16), st.integers(1, 3), st.integers(1, 3))


@given(large_instances, st.floats(1.02, 1.5))
def test_lemma3_formulas_at_user_scale_on_the_schur_route(args, beyond):
    from scipy.linalg import solve_discrete_lyapunov

    from lqverify.errors import NotStabilizingError
    from lqverify.stein import KRONECKER_MAX, SteinSolver

    seed, d, m1, m2 = args
    game, _ = random_game(seed, d=d, m1=m1, m2=m2)
    K, L = random_stabilizing_pair(game, seed + 1, radius=0.3)
    ev = evaluate(game, K, L)
    A_cl = game.A - game.B @ K - game.C @ L
    assert d > KRONECKER_MAX and SteinSolver(A_cl).method == "cayley-schur"
    eig = np.linalg.eigvals(A_cl)
    rho = float(np.max(np.abs(eig)))
    P = solve_discrete_lyapunov(A_cl.T, game.Q + K.T @ game.Ru @ K - L.T @ game.Rv @ L)
    S = solve_discrete_lyapunov(A_cl, game.Sigma0)
    E = (game.Ru + game.B.T @ P @ game.B) @ K - game.B.T @ P @ (game.A - game.C @ L)
    F = (-game.Rv + game.C.T @ P @ game.C) @ L - game.C.T @ P @ (game.A - game.B @ K)
    cond = 1.0 / (1.0 - rho)
    errs = [np.linalg.norm(a - b) / np.linalg.norm(b)
            for a, b in ((ev.P, P), (ev.Sigma, S), (ev.grad_K, 2 * E @ S), (ev.grad_L, 2 * F @ S))]
    ok = abs(ev.spectral_radius - rho) <= 1e-10 and max(errs) <= 1e-9 * cond
    record(RESULT, LABEL, "formulas at d >= 10 (Cayley-Schur Stein route)", passed=ok,
           ratio=max(errs), instance=f"d={d} m1={m1} m2={m2} rho={rho:.3g}")
    assert abs(ev.spectral_radius - rho) <= 1e-10, (ev.spectral_radius, rho)
    assert max(errs) <= 1e-9 * cond, errs
    # Every eigenvalue of the closed loop, complex pairs included.
    mine = np.sort_complex(np.round(SteinSolver(A_cl).eigenvalues, 7))
    assert np.allclose(mine, np.sort_complex(np.round(eig, 7)), rtol=0, atol=1e-6)
    # Broken twin: the closed loop scaled past the unit circle is refused.
    gone = game.replace(A=game.B @ K + game.C @ L + (beyond / rho) * A_cl)
    with pytest.raises(NotStabilizingError):
        evaluate(gone, K, L)
    assert cost(gone, K, L, unstable="inf") == float("inf")
