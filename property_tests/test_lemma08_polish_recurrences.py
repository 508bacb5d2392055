r"""Lemma 8 (``lemma:proj_prop``): the polish's iterations are the recurrences
their docstrings state, step by step, with their stopping rules.

The projection in the coordinates ``N`` of the ball is the strongly convex
``min <N, A N B> - 2 <N, G>`` over ``||N||_2 <= 1``.  Its minimizer ``N*``
is known in closed form when the data are built from it: for
``N* = U diag(s*) V^T`` (``s* <= 1``) and a multiplier
``Gamma = U diag(gamma) U^T >= 0`` with ``gamma_i = 0`` where ``s*_i < 1``,
``G = A N* B + Gamma N*`` makes ``N*`` the KKT point (stationarity
``A N B - G + Gamma N = 0``, complementarity, feasibility).  Such problems
put singular values of the projected-gradient point a hair below 1 (a
weakly active ``gamma``) or just inside (``s* = 0.995``), the cases the
active-set guess of the polish is for.

* ``_newton``: ``R(N) = N - ball(N - t (A N B - G))``,
  ``t = 1/(lambda_max(A) lambda_max(B))``, from ``ball(N0)``; stop
  (converged, ``it - 1`` steps) when ``||R|| <= c eps (||Z|| + ||N||)``
  (``c = POLISH_STOP_ULPS``, ``Z = N - t (A N B - G)``); otherwise the step
  ``J dN = -R_tau`` with ``J = I - V_tau (I - t A (x) B)``, first with
  ``tau = min(ACTIVE_FACTOR ||R||, ACTIVE_TAU_MAX)`` (singular values of
  ``Z`` in ``[1 - tau, 1]`` put on the sphere, in the residual ``R_tau``
  and in the Jacobian ``V_tau`` alike), then, if that step is rejected (or
  cannot be solved), with ``tau = 0``; the line search tries
  ``alpha = 1, 1/2, ...`` down to ``NEWTON_MIN_STEP`` inclusive and accepts
  the first with ``||R(N + alpha dN)|| < (1 - 1e-4 alpha) ||R(N)||``; when
  no step is accepted it stops, not converged, counting the failed
  iteration; after ``max_iter`` steps ``converged`` is the stopping test at
  the last point.  The recurrence is recomputed here (with the module's
  ``_ball`` and ``_ball_jacobian``, checked against their definitions in
  ``test_lemma08_ball_jacobian``) and compared with ``_newton(max_iter=j)``
  for every ``j`` up to the steps the full run took, also with the line
  search cut to full steps (``NEWTON_MIN_STEP = 1``) and with the stopping
  constant ``c = 0`` (the iteration then runs until the line search fails).
* ``_fista``: from ``x = y = ball(N0)``,
  ``x+ = ball(y - (A y B - G)/L)``, stop (converged, ``it``) when
  ``||x+ - x|| <= c eps (||z|| + ||x+||)``; restart ``y = x+`` when
  ``<y - x+, x+ - x> > 0`` (O'Donoghue & Candes), else
  ``y = x+ + beta (x+ - x)``, ``beta = (sqrt(kappa) - 1)/(sqrt(kappa) + 1)``,
  ``kappa = L/mu`` with ``L = lambda_max(A) lambda_max(B)``,
  ``mu = lambda_min(A) lambda_min(B)``.  Compared with
  ``_fista(max_iter=j)`` for the first steps, around the first restarts and
  at the end.
* Boundaries of the rules, on exact data: at the minimizer itself
  (``G = 0``, ``N0 = 0``: residual and step exactly 0, scale 0) both stop
  at once, converged; a start whose residual (first step) is a given
  fraction of ``c eps scale`` stops (or not) as the rule says; a FISTA
  iterate whose restart product is exactly 0 keeps its momentum (the rule
  is strict); ``_secular_newton`` at ``||g/k|| = 1`` exactly takes no step,
  stops at an iterate with ``| ||n|| - 1 | = c eps`` exactly (inputs found
  by a search), and with small ``k`` (final ``gamma`` far below 1) follows its recurrence.

Broken inputs, rejected: the recurrence without the active-set guess
(``tau = 0`` only) is not what ``_newton`` computes where a singular value
lies in the band, a start at ``2 c eps scale`` is not converged, and a run
cut one step short has not converged.
"""

from contextlib import nullcontext
from unittest import mock

import numpy as np
import pytest
from hypothesis import example, given
from hypothesis import strategies as st

import lqverify.projections as proj

from ._record import record

RESULT, LABEL = "Lemma 8", "lemma:proj_prop"
EPS = float(np.finfo(float).eps)


# ---------------------------------------------------------------------------
# problems with a known minimizer
# ---------------------------------------------------------------------------

def _spd(rng, k, cond):
    Q = np.linalg.qr(rng.standard_normal((k, k)))[0]
    w = np.exp(np.linspace(0.0, np.log(cond), k))
    rng.shuffle(w)
    return (Q * w) @ Q.T


def _problem(seed, m, r, s_star, gamma, cond):
    rng = np.random.default_rng(seed)
    A, B = _spd(rng, m, cond), _spd(rng, r, cond)
    k = min(m, r)
    U = np.linalg.qr(rng.standard_normal((m, m)))[0][:, :k]
    V = np.linalg.qr(rng.standard_normal((r, r)))[0][:, :k]
    N_star = (U * s_star[:k]) @ V.T
    G = A @ N_star @ B + ((U * gamma[:k]) @ U.T) @ N_star
    return A, B, G, N_star, rng


def _fixed_point_residual(A, B, G, N):
    t = 1.0 / (np.linalg.eigvalsh(A)[-1] * np.linalg.eigvalsh(B)[-1])
    Z = N - t * (A @ N @ B - G)
    U, s, Vt = np.linalg.svd(Z, full_matrices=False)
    return float(np.linalg.norm(N - (U * np.minimum(s, 1.0)) @ Vt))


# ---------------------------------------------------------------------------
# the recurrences of the docstrings
# ---------------------------------------------------------------------------

def _newton_recurrence(A, B, G, N0, max_iter, *, active_set=True, trace=None):
    m, r = N0.shape
    n = m * r
    t = 1.0 / (float(np.linalg.eigvalsh(A)[-1]) * float(np.linalg.eigvalsh(B)[-1]))
    DZ = np.eye(n) - t * np.kron(A, B)
    c = proj.POLISH_STOP_ULPS * EPS

    def res(N, tau=0.0):
        Z = N - t * (A @ N @ B - G)
        P = proj._ball(Z, tau)
        return Z, P, N - P

    N = proj._ball(N0)
    Z, P, R = res(N)
    rn = float(np.linalg.norm(R))
    for it in range(1, max_iter + 1):
        if rn <= c * (float(np.linalg.norm(Z)) + float(np.linalg.norm(N))):
            return P, it - 1, True
        taus = (min(proj.ACTIVE_FACTOR * rn, proj.ACTIVE_TAU_MAX), 0.0) if active_set else (0.0,)
        new = None
        for tau in taus:
            R_tau = res(N, tau)[2]
            J = np.eye(n) - proj._ball_jacobian(Z, tau) @ DZ
            try:
                dN = np.linalg.solve(J, -R_tau.ravel()).reshape(m, r)
            except np.linalg.LinAlgError:
                continue
            alpha = 1.0
            while alpha >= proj.NEWTON_MIN_STEP:
                Zt, Pt, Rt = res(N + alpha * dN)
                rt = float(np.linalg.norm(Rt))
                if rt < (1.0 - 1e-4 * alpha) * rn:
                    new = (N + alpha * dN, Zt, Pt, Rt, rt)
                    break
                alpha *= 0.5
            if trace is not None:
                s = np.linalg.svd(Z, compute_uv=False)
                trace.append(dict(it=it, tau=tau, alpha=alpha if new is not None else None,
                                  band=bool(tau > 0 and np.any((s >= 1.0 - tau) & (s < 1.0)))))
            if new is not None:
                break
        if new is None:
            return P, it, False
        N, Z, P, R, rn = new
    return P, max_iter, bool(rn <= c * (float(np.linalg.norm(Z)) + float(np.linalg.norm(N))))


def _fista_recurrence(A, B, G, N0, max_iter, restarts=None):
    la, lb = np.linalg.eigvalsh(A), np.linalg.eigvalsh(B)
    lip, mu = la[-1] * lb[-1], la[0] * lb[0]
    kappa_root = np.sqrt(lip / mu)
    beta = (kappa_root - 1.0) / (kappa_root + 1.0)
    c = proj.POLISH_STOP_ULPS * EPS
    t = 1.0 / lip
    x = proj._ball(N0)
    y = x
    for it in range(1, max_iter + 1):
        z = y - t * (A @ y @ B) + t * G
        x_new = proj._ball(z)
        dx = x_new - x
        if float(np.linalg.norm(dx)) <= c * (float(np.linalg.norm(z)) + float(np.linalg.norm(x_new))):
            return x_new, it, True
        if float(np.sum((y - x_new) * dx)) > 0.0:
            y = x_new
            if restarts is not None:
                restarts.append(it)
        else:
            y = x_new + beta * dx
        x = x_new
    return x, max_iter, False


def _same(P, Q, scale=1.0):
    return np.allclose(P, Q, rtol=0.0, atol=1e-12 * scale)


# ---------------------------------------------------------------------------
# _newton
# ---------------------------------------------------------------------------

_NEWTON_CASES = st.tuples(
    st.integers(0, 2**32 - 1),
    st.sampled_from([(2, 3), (2, 2), (1, 3)]),
    st.sampled_from([0.5, 0.995]),            # the second singular value of N*
    st.sampled_from([1e-7, 1e-3, 1.0]),       # the multiplier of the active one
    st.sampled_from([1e-6, 1e-3, 0.3]),       # distance of the start
    st.sampled_from([10.0, 100.0]),           # condition of A and of B
    st.sampled_from(["default", "full steps", "no stopping"]),
)


# An active singular value a hair below 1 (weak multiplier, start 1e-6 away:
# residual ~1e-6, tau ~1e-4) next to an inactive one at 0.995, inside
# [1 - ACTIVE_TAU_MAX, 1 - tau): the active-set guess must take the first only.
@example((0, (2, 3), 0.995, 1e-7, 1e-6, 10.0, "default"))
@example((2, (2, 2), 0.995, 1e-7, 1e-6, 10.0, "default"))
@example((3, (2, 3), 0.995, 1e-7, 1e-6, 10.0, "default"))
@given(_NEWTON_CASES)
def test_the_polish_newton_is_its_recurrence_step_by_step(case):
    seed, (m, r), s2, gam1, dist, cond, variant = case
    A, B, G, N_star, rng = _problem(seed, m, r, np.array([1.0, s2]), np.array([gam1, 0.0]), cond)
    N0 = N_star + dist * rng.standard_normal(N_star.shape)
    patches = {"full steps": ("NEWTON_MIN_STEP", 1.0), "no stopping": ("POLISH_STOP_ULPS", 0.0)}
    with mock.patch.object(proj, *patches[variant]) if variant in patches else nullcontext():
        trace = []
        P, its, ok = _newton_recurrence(A, B, G, N0, proj.NEWTON_MAX_ITER, trace=trace)
        for j in range(its + 1):
            P_j, its_j, ok_j = _newton_recurrence(A, B, G, N0, j)
            got, got_its, got_ok = proj._newton(A, B, G, N0, max_iter=j)
            assert got_its == its_j and got_ok is ok_j, (j, its, got_its, its_j, got_ok, ok_j)
            assert _same(got, P_j), (j, np.abs(got - P_j).max())
        got, got_its, got_ok = proj._newton(A, B, G, N0, max_iter=proj.NEWTON_MAX_ITER)
        assert (got_its, got_ok) == (its, ok) and _same(got, P)
        if ok and variant != "no stopping":
            assert _fixed_point_residual(A, B, G, P) <= 1e-10
            assert np.linalg.norm(P - N_star) <= 1e-6 * cond
        # broken: without the active-set guess the iteration is another one
        # wherever a singular value was in the band [1 - tau, 1)
        band = [e["it"] for e in trace if e["band"] and e["alpha"] is not None]
        if band:
            j = band[0]
            other = _newton_recurrence(A, B, G, N0, j, active_set=False)
            mine = _newton_recurrence(A, B, G, N0, j)
            assert not (other[1:] == mine[1:] and _same(other[0], mine[0], 1e-3)), j
    record(RESULT, LABEL, "the polish Newton is its recurrence, step by step", passed=True,
           instance=f"m={m} r={r} s2={s2} gamma={gam1} dist={dist} cond={cond} {variant}: "
                    f"{its} steps, {sum(e['alpha'] is not None and e['alpha'] < 1 for e in trace)}"
                    f" backtracked, {sum(e['alpha'] is None for e in trace)} rejected, ok={ok}")


def test_newton_skips_an_active_set_step_it_cannot_solve():
    # A, B diagonal with dyadic entries: t = 1/4 and I - t A (x) B is diagonal
    # with 1/2 exactly at its first entry; a stand-in for the active-set
    # Jacobian equal to diag(2, 1, ...) there makes J exactly singular.
    A, B = np.diag([2.0, 1.0]), np.diag([1.0, 2.0, 0.5])
    rng = np.random.default_rng(3)
    G = 3.0 * rng.standard_normal((2, 3))  # unconstrained minimizer outside the ball
    N0 = proj._ball(rng.standard_normal((2, 3)))
    real = proj._ball_jacobian
    V_singular = np.eye(6)
    V_singular[0, 0] = 2.0
    calls = []

    def jacobian(Y, tau=0.0):
        calls.append(tau)
        return V_singular if tau > 0 else real(Y, tau)

    assert 1.0 - 0.25 * 2.0 * 1.0 == 0.5
    with mock.patch.object(proj, "_ball_jacobian", jacobian):
        P, its, ok = proj._newton(A, B, G, N0, max_iter=proj.NEWTON_MAX_ITER)
    want = _newton_recurrence(A, B, G, N0, proj.NEWTON_MAX_ITER, active_set=False)
    assert its == want[1] >= 1 and ok is want[2] is True and _same(P, want[0])
    assert any(tau > 0 for tau in calls) and 0.0 in calls
    assert _fixed_point_residual(A, B, G, P) <= 1e-10
    # broken: the singular stand-in alone (no fallback) cannot produce a step
    with pytest.raises(np.linalg.LinAlgError):
        np.linalg.solve(np.eye(6) - V_singular @ (np.eye(6) - 0.25 * np.kron(A, B)), np.ones(6))
    record(RESULT, LABEL, "the polish Newton skips an active-set step it cannot solve",
           passed=True, instance=f"{its} steps")


@pytest.mark.parametrize("fraction", [0.5, 0.9, 2.0])
def test_newton_and_fista_stop_by_their_rules_at_the_start(fraction):
    c = proj.POLISH_STOP_ULPS * EPS
    # at the minimizer itself: G = 0, N0 = 0, residual and step 0, scale 0
    Z0 = np.zeros((2, 3))
    A, B = _spd(np.random.default_rng(5), 2, 4.0), _spd(np.random.default_rng(6), 3, 4.0)
    for max_iter in (0, 1, 5):
        P, its, ok = proj._newton(A, B, Z0, Z0, max_iter=max_iter)
        assert np.array_equal(P, Z0) and its == 0 and ok is True
    for max_iter in (1, 5):
        x, its, ok = proj._fista(A, B, Z0, Z0, max_iter=max_iter)
        assert np.array_equal(x, Z0) and its == 1 and ok is True
    # an inactive minimizer (inside the ball, G = A N* B) and a start whose
    # residual is `fraction` times the stopping level c eps scale
    A, B, G, N_star, rng = _problem(11, 2, 3, np.array([0.9, 0.7]), np.zeros(2), 4.0)
    E = rng.standard_normal(N_star.shape)
    t = 1.0 / (np.linalg.eigvalsh(A)[-1] * np.linalg.eigvalsh(B)[-1])
    scale = 2.0 * np.linalg.norm(N_star)  # ||Z|| + ||N|| at N0, to 1e-13
    assert scale > 2.0  # so that c eps / scale is below c eps scale
    delta = fraction * c * scale / np.linalg.norm(t * (A @ E @ B))
    N0 = N_star + delta * E
    Z = N0 - t * (A @ N0 @ B - G)
    rn, level = float(np.linalg.norm(N0 - Z)), c * (np.linalg.norm(Z) + np.linalg.norm(N0))
    assert abs(rn / level - fraction) <= 0.05 * fraction  # the start is what it is meant to be
    P, its, ok = proj._newton(A, B, G, N0, max_iter=0)
    at_start = ok
    assert its == 0 and ok is (fraction <= 1.0) and np.array_equal(P, Z)
    P, its, ok = proj._newton(A, B, G, N0, max_iter=proj.NEWTON_MAX_ITER)
    assert ok is True and (its == 0) is (fraction <= 1.0)
    # FISTA's first step from the same start is -(A dE B)/L: the same size
    x, its, ok = proj._fista(A, B, G, N0, max_iter=1)
    want = _fista_recurrence(A, B, G, N0, 1)
    assert its == 1 and ok is want[2] is (fraction <= 1.0) and _same(x, want[0])
    # broken: twice the stopping level is not converged (fraction = 2)
    record(RESULT, LABEL, "Newton and FISTA stop by their rules at the start", passed=at_start,
           instance=f"residual {fraction} of the stopping level", broken=fraction > 1.0)


# ---------------------------------------------------------------------------
# _fista
# ---------------------------------------------------------------------------

@given(st.integers(0, 2**32 - 1), st.sampled_from([(2, 3), (1, 3), (2, 2)]),
       st.sampled_from([0.5, 0.995]), st.sampled_from([1e-3, 1.0]),
       st.sampled_from([4.0, 30.0]), st.sampled_from([1e-4, 0.3]))
def test_fista_is_its_recurrence_step_by_step(seed, shape, s2, gam1, cond, dist):
    m, r = shape
    A, B, G, N_star, rng = _problem(seed, m, r, np.array([1.0, s2]), np.array([gam1, 0.0]), cond)
    N0 = N_star + dist * rng.standard_normal(N_star.shape)
    restarts = []
    x, its, ok = _fista_recurrence(A, B, G, N0, proj.POLISH_MAX_ITER, restarts)
    assert ok and its < proj.POLISH_MAX_ITER
    checks = set(range(1, 9)) | {its - 1, its} | {j + d for j in restarts[:3] for d in (0, 1, 2)}
    for j in sorted(j for j in checks if 1 <= j <= its):
        want = _fista_recurrence(A, B, G, N0, j)
        got = proj._fista(A, B, G, N0, max_iter=j)
        assert got[1:] == want[1:] and _same(got[0], want[0]), (j, its, got[1:], want[1:])
    got = proj._fista(A, B, G, N0, max_iter=proj.POLISH_MAX_ITER)
    assert got[1:] == (its, True) and _same(got[0], x)
    assert np.linalg.norm(x - N_star) <= 1e-8 * cond
    # broken: one step short has not converged
    assert proj._fista(A, B, G, N0, max_iter=its - 1)[2] is False
    record(RESULT, LABEL, "FISTA is its recurrence, step by step", passed=True,
           instance=f"m={m} r={r} cond={cond} dist={dist}: {its} steps, {len(restarts)} restarts")


def test_fista_keeps_its_momentum_when_the_restart_product_is_zero():
    # Exact dyadic data, iterates inside the ball (where ball is the identity):
    # A = 1, B = diag(1, 3/4, 1/4): L = 1, mu = 1/4, sqrt(kappa) = 2, beta = 1/3.
    # Step 1 from 0: x1 = G.  Step 2: in the first coordinate x2 = g1 = x1
    # (dx = 0), in the second y2 = (1 + beta) g2 = x2 exactly for g2 = 3/16:
    # <y - x2, x2 - x1> = 0 exactly, so no restart (the rule is "> 0").
    A, B = np.array([[1.0]]), np.diag([1.0, 0.75, 0.25])
    G = np.array([[0.125, 0.1875, 0.0]])
    N0 = np.zeros((1, 3))
    beta = (2.0 - 1.0) / (2.0 + 1.0)
    x1 = G.copy()
    y1 = x1 + beta * x1
    x2 = y1 - A @ y1 @ B + G
    assert x2[0, 0] == x1[0, 0] and x2[0, 1] == y1[0, 1] and float(np.sum((y1 - x2) * (x2 - x1))) == 0.0
    y2 = x2 + beta * (x2 - x1)          # momentum kept
    x3 = y2 - A @ y2 @ B + G
    for j, want in ((1, x1), (2, x2), (3, x3)):
        got, its, ok = proj._fista(A, B, G, N0, max_iter=j)
        assert its == j and ok is False and _same(got, want, 1e-3), (j, got, want)
    # broken: a restart at step 2 (y2 = x2) gives another third iterate
    x3_restart = x2 - A @ x2 @ B + G
    assert not _same(x3_restart, x3, 1e-3)
    record(RESULT, LABEL, "FISTA keeps its momentum when the restart product is 0", passed=True,
           instance="1x3 dyadic")


# ---------------------------------------------------------------------------
# _secular_newton
# ---------------------------------------------------------------------------

def test_the_secular_newton_takes_no_step_on_the_sphere_exactly():
    k = np.array([1.0, 2.0, 4.0, 0.5])
    g = 0.5 * k  # n(0) = g / k = (1/2, 1/2, 1/2, 1/2): ||n(0)|| = 1 exactly
    assert float(np.sqrt((g / k) @ (g / k))) == 1.0
    n, its, ok = proj._secular_newton(k, g, max_iter=proj.NEWTON_MAX_ITER)
    assert np.array_equal(n, g / k) and its == 0 and ok is True
    # broken: just outside, a step is taken
    n, its, ok = proj._secular_newton(k, g * (1.0 + 1e-6), max_iter=proj.NEWTON_MAX_ITER)
    assert its >= 1 and abs(np.linalg.norm(n) - 1.0) <= 1e-12
    record(RESULT, LABEL, "the secular Newton takes no step on the sphere", passed=True,
           instance="||g/k|| = 1")


@pytest.mark.parametrize("kmin", [1e-9, 1e-6])
def test_the_secular_newton_with_a_small_multiplier_is_its_recurrence(kmin):
    # small k: the final gamma is far below 1, where c eps gamma is tiny
    k = kmin * np.array([1.0, 3.0, 30.0, 300.0])
    g = k * np.array([40.0, -20.0, 5.0, 1.0]) / 10.0
    c = proj.POLISH_STOP_ULPS * EPS
    gamma, x = 0.0, g / k
    nn = float(np.sqrt(x @ x))
    assert nn > 1.0
    for j in range(1, proj.NEWTON_MAX_ITER + 1):
        step = nn * nn * (nn - 1.0) / float(x @ (x / (k + gamma)))
        gamma += step
        x = g / (k + gamma)
        nn = float(np.sqrt(x @ x))
        stop = abs(nn - 1.0) <= c or abs(step) <= c * gamma
        got, its, ok = proj._secular_newton(k, g, max_iter=j)
        assert its == j and ok is stop and np.allclose(got, x, rtol=1e-13, atol=0), (j, its, ok)
        if stop:
            break
    assert stop and gamma < 1e-3 and abs(nn - 1.0) <= 1e-12
    # broken: one step short has not converged
    assert j >= 2 and proj._secular_newton(k, g, max_iter=j - 1)[2] is False
    record(RESULT, LABEL, "the secular Newton with a small multiplier is its recurrence",
           passed=True, instance=f"k_min={kmin} {j} steps gamma={gamma:.3g}")


@pytest.mark.parametrize("p", [1.7488721072237272, 1.7494128901915122])
def test_the_secular_newton_stops_at_its_tolerance_exactly(p):
    # inputs found by a search: an iterate with | ||n|| - 1 | = c eps exactly
    # (the rule is "<="), the step not yet at c eps gamma
    k, g = np.array([1.0, 3.0, 10.0]), p * np.array([1.0, 0.5, 0.25])
    c = proj.POLISH_STOP_ULPS * EPS
    gamma, x = 0.0, g / k
    nn = float(np.sqrt(x @ x))
    for j in range(1, proj.NEWTON_MAX_ITER + 1):
        step = nn * nn * (nn - 1.0) / float(x @ (x / (k + gamma)))
        gamma += step
        x = g / (k + gamma)
        nn = float(np.sqrt(x @ x))
        if abs(nn - 1.0) <= c or abs(step) <= c * gamma:
            break
    assert abs(nn - 1.0) == c and not abs(step) <= c * gamma  # the boundary case
    got, its, ok = proj._secular_newton(k, g, max_iter=proj.NEWTON_MAX_ITER)
    assert its == j and ok is True and np.allclose(got, x, rtol=1e-15, atol=0)
    # broken: one step short has not converged
    assert proj._secular_newton(k, g, max_iter=j - 1)[2] is False
    record(RESULT, LABEL, "the secular Newton stops at its tolerance exactly", passed=True,
           instance=f"p={p}: {j} steps")
