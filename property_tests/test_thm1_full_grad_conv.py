r"""Theorem 1 (``thm:full_grad_conv``): with ``L_0`` in ``Omega``, the projected
nested-gradient updates (``equ:algorithm_nested_L``, natural
``equ:algorithm_natural_nested_L``, Gauss-Newton ``equ:algorithm_nested_precond_L``)

ii) generate pairs ``(K(L_t), L_t)`` that are always stabilizing, *whatever
    the stepsize* ``eta``, and
iii) for proper ``eta`` have gradient mappings (``equ:def_check_G``) with
     ``t^{-1} sum_{tau < t} ||G_tau||^2 = O(1/t)``; the proof's constant is
     ``t * avg_t <= (C(K*, L*) - C(K(L_0), L_0)) / (2 c eta)`` with ``c = mu nu``
     (Gauss-Newton), ``mu`` (natural), ``1`` (plain), from summing
     ``equ:cost_diff_bnd_trash_2``, ``_3``, ``_4``.

How it is checked, with :func:`lqverify.algorithms.nested_gradient`
(``projection=True``, exact inner solve; the recorded
``grad_mapping_sq`` is ``||(L_{t+1} - L_t) / (2 eta)||_F^2``, i.e. ``||G||_F^2``
of the update used).  ``L_0`` comes from :func:`lqverify.strategies.omega_members`
with ``max_fill = 1``, so starts on the boundary of ``Omega`` are drawn (this
module found that rounding could put such an ``L_0`` ``1e-16`` outside
``Omega``, which ``nested_gradient`` then refused; the strategy now pulls
it in).

* *any eta*: for every instance, every factor in ``FACTORS`` = 1, 10, 100,
  1e3, 1e6 times the library's default
  (:func:`lqverify.algorithms.nested.default_eta_nested`) is run (8
  iterations at 1x, 4 at 10x, 3 at the large factors, whose every step is a
  projection SDP: the first lands on the boundary of ``Omega``, the next
  ones start there).  The check has two parts, recorded separately and
  both asserted: *membership* -- every iterate, including one the run failed
  at, lies in ``Omega`` (``lambda_min(Q - L_t^T Rv L_t) - zeta >= -tol``,
  ``tol`` = a few hundred ulps of ``||Q|| (1 + cond(Rv))``, the rounding of that
  eigenvalue); *stabilization* -- the run does not stop with
  ``inner_problem_failed`` or ``diverged`` (the inner Riccati equation is
  solved at every iterate and :func:`solve_inner` rejects a non-stabilizing
  ``K(L_t)``) and the final pair is stabilizing.  For the factors 1e3 and
  1e6 the projection must have been active at least once (asserted), so
  large steps are really exercised.  Both parts record the factor as their
  ratio (so a max ratio of 1e6 says the largest step was tried) and
  membership records its worst eigenvalue slack as the margin.
* *O(1/t)*: at the default ``eta`` (moderate: conservative relative to
  Gauss-Newton), 40 iterations; ``S_t = t * avg_t = sum_{tau < t} ||G_tau||_F^2``
  must stay below the proof's constant for every ``t``, so ``avg_t`` falls
  at least like ``1/t``; we record ``max_t t * avg_t = S_T`` and its ratio to
  the constant.

Rejected draws (``event`` says why): ``L_0`` from which even the first
1000-times-default unprojected step stays inside ``Omega`` (``L_0``
numerically stationary, e.g. ``C = 0`` and ``L_0 = 0``, or very deep inside):
the large steps would not be exercised; in the O(1/t) test, runs that stop
at ``L_0`` because it is already stationary (``S = 0``, nothing to bound).

Broken variant, rejected by the *stabilization* part of the same check: the
update without the projection, with ``eta`` raised (from twice the step at
which ``L_0 + eta d`` leaves ``Omega``, ``d`` the update direction at ``L_0``,
by factors of 4) until the inner problem at ``L_0 + eta d`` has no
stabilizing solution -- the projection is what the stability claim rests on.
The assertion is that the stabilization part fails (not merely membership).
Draws where no such ``eta`` is found within ``4^30`` times the exit step
are rejected (the minimizer can cancel ``C L``: ``K(L)`` exists along the
whole ray, so an unprojected step cannot destabilize there).

Not tested: the step-size conditions ``equ:stepsz_cond_*`` (they involve
``K^L_Omega``, an infimum over ``Omega``); we assume the default ``eta`` is
"proper" and report the ratio.  "Any eta" is sampled at five factors up to
1e6, with a few iterations each, not for all ``eta`` and all ``t``.  The
inner-loop claim i) (linear convergence of the inner updates) belongs to
Proposition 1.
"""

import numpy as np
from hypothesis import event, given, reject, settings
from hypothesis import strategies as st

from lqverify.algorithms import nested_gradient
from lqverify.algorithms.nested import default_eta_nested
from lqverify.errors import InnerProblemError, NotStabilizingError
from lqverify.policy import W_matrix, closed_loop_spectral_radius, evaluate
from lqverify.projections import default_zeta, omega_margin
from lqverify.riccati import solve_inner
from lqverify.strategies import games, omega_members

from ._record import record

RESULT, LABEL = "Theorem 1", "thm:full_grad_conv"

#: Runs are costly (an SDP per projected step): half of the profile's
#: examples, at least 4 (7 under ci).
RUN_SETTINGS = settings(max_examples=max(4, settings().max_examples // 2))
#: Step-size factors (times the default) run on every instance, with their
#: iteration counts; the large ones project at every step.
FACTORS = {1.0: 8, 10.0: 4, 100.0: 3, 1e3: 3, 1e6: 3}
#: Factors for which the projection must have been active.
LARGE = 1e3
RATE_ITERS = 40
#: Up to the boundary of Omega (see the module docstring).
MAX_FILL = 1.0
#: The broken variant raises eta by this factor at most this many times.
BROKEN_GROWTH, BROKEN_TRIES = 4.0, 30
_EPS = float(np.finfo(float).eps)
_INNER_FAILURES = (InnerProblemError, NotStabilizingError, np.linalg.LinAlgError)


@st.composite
def instances(draw):
    game, sol = draw(games())
    zeta = default_zeta(game, solution=sol)
    L0 = draw(omega_members(game, zeta=zeta, max_fill=MAX_FILL))
    update = draw(st.sampled_from(("pg", "npg", "gn")))
    return game, sol, zeta, L0, update


def _omega_tol(game):
    """Rounding of ``lambda_min(Q - L^T Rv L)`` for ``L`` in ``Omega_``
    (``||L^T Rv L|| <= ||Q||`` there, the products carry ``cond(Rv)``)."""
    ev = np.linalg.eigvalsh(game.Rv)
    return 256 * game.d * _EPS * float(np.linalg.norm(game.Q, 2)) * (1.0 + ev[-1] / ev[0])


def _default_eta(game, L0, update):
    inn = solve_inner(game, L0)
    return default_eta_nested(update, evaluate(game, inn.K, L0), inn.W), inn


def _stability(game, zeta, run):
    """Theorem 1 ii) on a run, in two parts: ``(in_omega, stabilizing, worst
    Omega margin)``.  Membership covers every recorded iterate and the one
    the run failed at, if any; stabilization is "no inner failure or
    divergence, and the final pair is stabilizing"."""
    if run is None:
        # The inner Stein solve broke down: nothing is known to be in Omega,
        # and the run could not go on.
        return False, False, float("-inf")
    lam = list(np.array(run.history.lambda_min_QL) - zeta)
    if run.failed_at is not None:
        lam.append(omega_margin(game, run.failed_at["L"], zeta))
    worst = float(min(lam)) if lam else float("-inf")
    in_omega = worst >= -_omega_tol(game)
    solved = run.status not in ("inner_problem_failed", "diverged")
    stabilizing = solved and bool(closed_loop_spectral_radius(game, run.K, run.L) < 1.0)
    return in_omega, stabilizing, worst


def _run(game, sol, zeta, L0, update, eta, *, projection, max_iter):
    # K0 = K(L0): the exact inner solve ignores K0, but the run checks that
    # (K0, L0) is stabilizing, and a random K0 need not be.
    try:
        return nested_gradient(game, update=update, eta=eta, projection=projection,
                               zeta=zeta if projection else None,
                               K0=solve_inner(game, L0).K, L0=L0, solution=sol,
                               max_iter=max_iter)
    except np.linalg.LinAlgError:
        # Far outside Omega_ the inner Stein solve can be singular: the run
        # could not go on, which the check counts as a failure.
        return None


def _direction(game, inn, L, update):
    F = evaluate(game, inn.K, L).F
    return {"pg": 2.0 * F @ inn.Sigma, "npg": 2.0 * F,
            "gn": 2.0 * np.linalg.solve(inn.W, F)}[update]


def _where(game, update):
    return f"d={game.d} m1={game.m1} m2={game.m2} {update}"


@RUN_SETTINGS
@given(instances())
def test_thm1_stabilizing_for_any_eta(inst):
    game, sol, zeta, L0, update = inst
    eta0, inn = _default_eta(game, L0, update)
    d0 = _direction(game, inn, L0, update)
    if omega_margin(game, L0 + LARGE * eta0 * d0, zeta) >= 0:
        event("rejected: a 1000x-default unprojected step from L0 stays in Omega "
              "(L0 numerically stationary or deep inside): large eta not exercised")
        reject()
    bad, idle = [], []
    for factor, iters in FACTORS.items():
        run = _run(game, sol, zeta, L0, update, factor * eta0, projection=True, max_iter=iters)
        in_omega, stabilizing, worst = _stability(game, zeta, run)
        n_active = 0 if run is None else int(sum(run.history.projection_active))
        where = (f"{_where(game, update)} eta={factor:g}x default "
                 f"status={None if run is None else run.status} projection active {n_active}x")
        record(RESULT, LABEL, "ii) projected iterates stay in Omega", passed=in_omega,
               margin=worst, ratio=factor, instance=where)
        record(RESULT, LABEL, "ii) (K(L_t), L_t) stabilizing, no inner failure",
               passed=stabilizing, ratio=factor, instance=where)
        if not (in_omega and stabilizing):
            bad.append((factor, None if run is None else run.status, worst))
        if factor >= LARGE and n_active == 0:
            idle.append(factor)
    assert not bad, bad
    assert not idle, f"projection never active for eta factors {idle}: large eta not exercised"


@RUN_SETTINGS
@given(instances())
def test_thm1_gradient_mapping_average_is_O_1_over_t(inst):
    game, sol, zeta, L0, update = inst
    eta, inn0 = _default_eta(game, L0, update)
    run = nested_gradient(game, update=update, eta=eta, projection=True, zeta=zeta,
                          K0=inn0.K, L0=L0, solution=sol, max_iter=RATE_ITERS)
    if run.status == "converged" and len(run.history) == 1:
        event("rejected: L0 already stationary (the run stops at L0, S = 0)")
        reject()
    S = np.cumsum(run.history.grad_mapping_sq)           # S_t = t * avg_t
    mu = float(np.linalg.eigvalsh(game.Sigma0)[0])
    nu = float(np.linalg.eigvalsh(W_matrix(game, sol.P))[0])
    c = {"pg": 1.0, "npg": mu, "gn": mu * nu}[update]
    gap0 = max(sol.value - inn0.cost, 0.0) + 1e-12 * abs(sol.value)
    bound = gap0 / (2.0 * c * eta)
    S_T = float(S[-1])                                   # = max_t t * avg_t
    below = bool(np.all(S <= bound * (1 + 1e-9)))
    where = (f"{_where(game, update)} T={len(S)} status={run.status} "
             f"max t*avg_t={S_T:.3g}")
    record(RESULT, LABEL, "iii) t * avg_t <= (C* - C(K(L0),L0)) / (2 c eta) for all t",
           passed=below, margin=1.0 - S_T / bound, ratio=S_T / bound, instance=where)
    assert below, (S_T, bound)


def _exit_step(game, L0, d, zeta):
    """The step ``s`` at which ``L0 + s d`` leaves ``Omega`` (bisection)."""
    hi = 1.0
    while omega_margin(game, L0 + hi * d, zeta) >= 0:
        hi *= 2.0
    lo = 0.0
    for _ in range(60):
        mid = (lo + hi) / 2.0
        lo, hi = (mid, hi) if omega_margin(game, L0 + mid * d, zeta) >= 0 else (lo, mid)
    return hi


def _destabilizing_eta(game, L0, d, zeta):
    """From twice the exit step, ``eta`` times ``BROKEN_GROWTH`` until the
    inner problem at ``L0 + eta d`` has no stabilizing solution; ``None`` if
    ``BROKEN_TRIES`` growths do not get there."""
    eta = 2.0 * _exit_step(game, L0, d, zeta)
    for _ in range(BROKEN_TRIES):
        try:
            solve_inner(game, L0 + eta * d)
        except _INNER_FAILURES:
            return eta
        eta *= BROKEN_GROWTH
    return None


@RUN_SETTINGS
@given(instances())
def test_broken_unprojected_destabilizing_step_is_rejected(inst):
    game, sol, zeta, L0, update = inst
    inn = solve_inner(game, L0)
    d = _direction(game, inn, L0, update)
    # L0 must not be (numerically) stationary, e.g. L0 = L*: then nothing moves.
    if not (np.linalg.norm(d) > 1e-8 * np.linalg.norm(inn.Sigma, 2)
            * (1.0 + np.linalg.norm(inn.P, 2))):
        event("rejected: L0 numerically stationary, the update does not move")
        reject()
    eta = _destabilizing_eta(game, L0, d, zeta)
    if eta is None:
        # Found by hypothesis (~3% of draws, e.g. d = 1 with B, C ~ 1e-6): the
        # minimizer cancels C L with B K, K(L) exists for every L on the ray,
        # and no step size makes the unprojected step destabilizing.
        event("rejected: no step up to 4^30 x the exit step makes the unprojected step "
              "destabilizing (B K(L) cancels C L): no broken input along d")
        reject()
    run = _run(game, sol, zeta, L0, update, eta, projection=False, max_iter=3)
    in_omega, stabilizing, worst = _stability(game, zeta, run)
    record(RESULT, LABEL, "broken: no projection, step beyond the stabilizing set",
           passed=in_omega and stabilizing, broken=True, margin=worst,
           instance=f"{_where(game, update)} eta={eta:.3g} "
                    f"status={None if run is None else run.status}")
    assert not stabilizing, (run.status if run else None, worst)


# --- Each step of the theorem's iterations, against its definition ---------
#
# Convergence checks cannot see a step that is wrong but still an ascent
# direction (the natural step for L with Sigma instead of Sigma^-1, or
# Gauss-Newton without its preconditioner still converge).  So one step of
# each update is compared with its formula, computed here from scipy's
# Lyapunov and Riccati solvers, independently of lqverify's policy module:
#   pg:  L+ = L + eta 2 F Sigma,  npg: L+ = L + eta 2 F,
#   gn:  L+ = L + eta 2 W_L^-1 F, and at eta = 1/2 that is player 2's policy
#        iteration  L+ = -W_L^-1 C'P (A - B (Ru + B'PB)^-1 B'P A),
# with K = K(L), P = P_L* (the inner Riccati solution), Sigma = Sigma_{K(L),L},
# F = (-Rv + C'PC) L - C'P (A - B K), W_L = Rv - C'(P - PB(Ru + B'PB)^-1 B'P) C.

def _definitions(game, L):
    import scipy.linalg as sla

    A, B, C, Q, Ru, Rv = game.A, game.B, game.C, game.Q, game.Ru, game.Rv
    A_L = A - C @ L
    P = sla.solve_discrete_are(A_L, B, Q - L.T @ Rv @ L, Ru)
    K = np.linalg.solve(Ru + B.T @ P @ B, B.T @ P @ A_L)
    A_cl = A_L - B @ K
    Sigma = sla.solve_discrete_lyapunov(A_cl, game.Sigma0)
    F = (-Rv + C.T @ P @ C) @ L - C.T @ P @ (A - B @ K)
    PB = P @ B
    W = Rv - C.T @ (P - PB @ np.linalg.solve(Ru + B.T @ PB, PB.T)) @ C
    return K, P, Sigma, F, W


@given(games(d=st.integers(1, 4), m1=st.integers(1, 2), m2=st.integers(1, 2)), st.data())
def test_each_nested_step_is_its_formula(drawn, data):
    from lqverify.strategies import omega_underline_members

    game, sol = drawn
    L = data.draw(omega_underline_members(game, max_fill=0.5))
    K, P, Sigma, F, W = _definitions(game, L)
    eta = 1e-3
    expected = {"pg": L + eta * 2 * F @ Sigma, "npg": L + eta * 2 * F,
                "gn": L + eta * 2 * np.linalg.solve(W, F)}
    for update, L_next in expected.items():
        run = nested_gradient(game, update=update, eta=eta, L0=L, K0=K, solution=sol,
                              max_iter=1, tol=1e-300)
        # (a run at an exactly stationary L, e.g. C = 0, takes no step)
        assert run.iterations == 1 or np.abs(F).max() == 0.0, run.message
        np.testing.assert_allclose(run.L, L_next, rtol=1e-7, atol=1e-9 * max(1, np.abs(L).max()))
    # Gauss-Newton at eta = 1/2 is player 2's policy-iteration step.
    run = nested_gradient(game, update="gn", eta=0.5, L0=L, K0=K, solution=sol, max_iter=1,
                          tol=1e-300)
    pi = -np.linalg.solve(W, C_T_P_A_K(game, P))
    np.testing.assert_allclose(run.L, pi, rtol=1e-7, atol=1e-9 * max(1, np.abs(pi).max()))
    record(RESULT, LABEL, "one step of each update equals its formula", passed=True,
           instance=f"d={game.d}")


def C_T_P_A_K(game, P):
    """``C'P (A - B (Ru + B'PB)^-1 B'P A)``."""
    A, B, C = game.A, game.B, game.C
    return C.T @ P @ (A - B @ np.linalg.solve(game.Ru + B.T @ P @ B, B.T @ P @ A))


@given(games(d=st.integers(1, 4), m1=st.integers(1, 2), m2=st.integers(1, 2)), st.data())
def test_each_inner_step_is_its_formula(drawn, data):
    """The inner loop's steps (player 1, ``equ:inner_gd``,
    ``equ:inner_natural_gd``, ``equ:inner_gauss_newton``) against their
    formulas from scipy's Lyapunov solver: K+ = K - alpha 2 E Sigma (pg),
    K - alpha 2 E (npg), K - alpha 2 (Ru + B'PB)^-1 E (gn), with P = P_{K,L},
    Sigma = Sigma_{K,L}, E = (Ru + B'PB) K - B'P (A - C L); and gn at
    alpha = 1/2 is player 1's policy iteration K+ = (Ru + B'PB)^-1 B'P (A - C L)."""
    import scipy.linalg as sla

    from lqverify.algorithms import run_inner
    from lqverify.strategies import omega_underline_members

    game, sol = drawn
    L = data.draw(omega_underline_members(game, max_fill=0.5))
    A, B, C, Q, Ru, Rv = game.A, game.B, game.C, game.Q, game.Ru, game.Rv
    K = _definitions(game, L)[0] + 1e-3  # near K(L): stabilizing, not stationary
    A_cl = A - B @ K - C @ L
    if not np.max(np.abs(np.linalg.eigvals(A_cl))) < 0.999:
        K = _definitions(game, L)[0]
        A_cl = A - B @ K - C @ L
    P = sla.solve_discrete_lyapunov(A_cl.T, Q + K.T @ Ru @ K - L.T @ Rv @ L)
    Sigma = sla.solve_discrete_lyapunov(A_cl, game.Sigma0)
    H = Ru + B.T @ P @ B
    E = H @ K - B.T @ P @ (A - C @ L)
    alpha = 1e-5
    expected = {"pg": K - alpha * 2 * E @ Sigma, "npg": K - alpha * 2 * E,
                "gn": K - alpha * 2 * np.linalg.solve(H, E)}
    for update, K_next in expected.items():
        run = run_inner(game, L, K0=K, update=update, alpha=alpha, max_iter=1, tol=1e-300)
        if run.iterations == 0:  # E = 0 exactly, or the step left the stabilizing set
            event(f"no inner step ({update})")
            continue
        np.testing.assert_allclose(run.K, K_next, rtol=1e-7, atol=1e-9 * max(1, np.abs(K).max()))
    run = run_inner(game, L, K0=K, update="gn", alpha=0.5, max_iter=1, tol=1e-300)
    pi = np.linalg.solve(H, B.T @ P @ (A - C @ L))
    np.testing.assert_allclose(run.K, pi, rtol=1e-7, atol=1e-9 * max(1, np.abs(pi).max()))
    record(RESULT, LABEL, "one inner step of each update equals its formula", passed=True,
           instance=f"d={game.d}")
