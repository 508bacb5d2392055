r"""Theorem 2 (``thm:full_grad_conv_local``): under the conditions of Theorem 1
the projected nested-gradient updates converge *locally linearly* near the
Nash equilibrium: ``C(K*, L*) - C(K(L_t), L_t) -> 0`` and
``||grad_L C~(L_t)||^2 -> 0``, both at linear rates.  The proof gives, for
Gauss-Newton, ``gap_{t+1} <= (1 - 2 eta mu zeta / (C* + vartheta)) gap_t``
(``equ:GN_local_rate_final_C``) and for the natural update the same with
``mu zeta nu`` (``equ:NG_local_rate_final_C``), for some unknown
``vartheta >= 0``.

How it is checked.  ``L_0 = L* + (r/2) D`` with ``||D||_2 = 1`` and ``r`` the
radius of the ball around ``L*`` inside ``Omega`` (``zeta`` = half of
``lambda_min(Q - L*^T Rv L*)``); a run of
:func:`lqverify.algorithms.nested_gradient` with ``projection=True`` and the
update drawn among plain (default ``eta``), natural (default ``eta``) and
Gauss-Newton (``eta = 1/4``: ``eta = 1/2`` is the policy-iteration step,
which converges superlinearly and leaves too few points to fit).  The run
goes on until the gap reaches the rounding floor ``FLOOR = 1e5 eps C*``
(below it the gap is noise), until it *stalls* (the secant rate of the gap
over the second half of the iterates exceeds ``1 - 1e-4``, from 12
iterates on: far flatter than any rate the check accepts; this only saves
time, the stalled run is judged like any other), or for ``MAX_ITER = 300``
iterations.  The check, with its two parts recorded separately:

* the run ends well (reached the floor, stalled, ``max_iterations`` or
  ``converged``; not ``inner_problem_failed`` or ``diverged``), and, for
  the gap part, every gap is ``>= -FLOOR`` (no cost above ``C*`` beyond
  rounding);
* if the floor was reached with fewer than 4 iterates above it, that is a
  pass (faster than any fit can show); the recorded rate is then
  ``(gap_k / gap_0)^{1/k}`` at the first iterate ``k`` at the floor (the
  same for ``||grad||^2``), an upper bound on the average rate;
* otherwise, on the *tail* -- the second half of the iterates above the
  floor (all but the first when there are fewer than 8) -- least squares
  fits ``log gap_t ~ a + t log rho`` and ``log ||grad_t||^2 ~ b + t log rho_g``;
  each rate must be ``<= r_max`` and its quantity must fall across the
  window by at least ``min(10, r_max^{-(n-1)})`` for a window of ``n``
  iterates (scaled to the window, so a slow linear run that hits
  ``MAX_ITER`` is not failed for its slowness).  ``r_max = RATE_MAX = 1 - 1e-3``,
  unless the update itself is slower near ``L*``: ``rho_lin = rho(J)^2``
  for the Jacobian ``J`` of the unprojected update ``L -> L + eta d(L)`` at
  ``L*`` (central differences, :func:`linearized_rate`) is the rate at which
  the gap and ``||grad||^2`` (both quadratic in ``L - L*``) fall near ``L*``,
  and then ``r_max = rho_lin^0.9`` (the run must fall at least 90% as fast,
  in ``log``, as the linearization's slowest mode).  This is the case of
  plain gradient steps on games with an ill-conditioned ``Sigma_L*``: the
  default ``eta = 1 / (4 ||W|| ||Sigma||)`` gives ``rho_lin ~ 1 - 1/(2
  kappa(Sigma))``, e.g. ``0.99906`` on a ``d = 2`` game with
  ``A = [[0, 0], [32.6, 1.1]]``, ``C = 0``, found by the thorough profile,
  where the fitted tail rate agrees with ``rho_lin`` to ``1e-14`` -- linear
  convergence, slower than ``RATE_MAX``.  A run slower than its
  linearization (a plateau, or sublinear decay) still fails.

The fitted rates are recorded (``rate``), and for Gauss-Newton and natural
updates also whether the gap's rate beats the proof's with ``vartheta = 0``
(``ratio = (1 - rho) / (2 eta mu zeta c / C*)``; ``>= 1`` means the bound
holds with ``vartheta = 0``, below 1 it needs ``vartheta > 0``, which the
theorem allows).

Rejected draws (``event`` says why): a start whose gap is already at the
floor (the gap is quadratic in ``L0 - L*``; this happens only in
degenerate games, e.g. ``C = 0``).

Broken variant, rejected by the gap part of the same check (same runner,
same ``MAX_ITER``): a game where Assumption 1 (ii) fails
(:func:`lqverify.strategies.games_failing_ii` with ``max_halvings = 12``, now
its default: more halvings leave ``Q`` near ``1e-9``, where the projection SDP is solved only
inaccurately and the adversary's effect on the cost nears the floor; and with
its ``||P*|| <= 1e4`` bound), so
``L*`` is outside ``Omega`` (``zeta = 0.95 lambda_min(Q)``).  The start is as
close to ``L*`` as ``Omega`` allows along the segment ``[0, L*]``, on its
boundary.  The projected iterates converge to a point of ``Omega`` with
``C~ < C*`` and the gap levels off (the paper notes the local result may
then fail).  Asserted: the run ends well, the tail could be fitted (at least
4 iterates above the floor), the gap part fails, and the final gap is at
least ``1e3 FLOOR`` (a plateau, not the floor).  Draws where ``L`` moves the
cost by less than ``1e5 FLOOR`` (``C* - C~(0)``) are rejected: there no
plateau could be told apart from the floor; so are draws whose linearized
update is itself as slow as a stall (accepted rate ``>= STALL_RATE``; the
thorough profile found pg on a game with ``||P*|| = 1e6``, where
``rho(J)^2 = 1 - 1.4e-6``): there the approach to a plateau passes as slow
linear convergence.

Not tested: the size of the neighbourhood (``omega_1``, ``omega_2`` of the
proof are not computable), ``vartheta`` itself, convergence from far away
(Theorem 1), and the rates themselves against a constant of the paper
(``vartheta`` is unknown; the ``ratio`` recorded above is informative only).
"""

import numpy as np
from hypothesis import event, example, given, reject, settings
from hypothesis import strategies as st

from lqverify.algorithms import nested_gradient
from lqverify.algorithms.nested import default_eta_nested
from lqverify.policy import W_matrix, evaluate
from lqverify.projections import default_zeta, omega_margin
from lqverify.game import ZeroSumLQGame
from lqverify.riccati import solve_gare, solve_inner
from lqverify.strategies import games, games_failing_ii, grid_arrays

from ._operators import n2
from ._record import record

RESULT, LABEL = "Theorem 2", "thm:full_grad_conv_local"

RUN_SETTINGS = settings(max_examples=max(4, settings().max_examples // 2))
BROKEN_SETTINGS = settings(max_examples=max(2, settings().max_examples // 5))
#: Cap on the iterations; the slowest default-step pg runs seen (rate
#: ~0.96) reach the floor after ~430, so at the cap their window is ~150
#: iterates long.
MAX_ITER = 300
ETA = {"pg": None, "npg": None, "gn": 0.25}
FLOOR = 1e5 * float(np.finfo(float).eps)
RATE_MAX = 1.0 - 1e-3
LIN_SHARE = 0.9
MIN_DECREASE = 10.0
MIN_POINTS = 4
STALL_RATE, STALL_MIN = 1.0 - 1e-4, 12
GOOD_ENDS = ("reached_floor", "stalled", "max_iterations", "converged")
#: Broken variant: Q halvings, zeta / lambda_min(Q), required plateau and
#: the least effect of L on the cost, in units of FLOOR * C*.
BROKEN_HALVINGS, BROKEN_ZETA, PLATEAU_MIN, BROKEN_RANGE_MIN = 12, 0.95, 1e3, 1e5



def fit_rate(y):
    """``exp`` of the least-squares slope of ``log y`` against the index."""
    t = np.arange(len(y), dtype=float)
    A = np.vstack([t, np.ones_like(t)]).T
    return float(np.exp(np.linalg.lstsq(A, np.log(y), rcond=None)[0][0]))


class _Stop(Exception):
    """Raised by the run's callback to end it (reached the floor / stalled)."""


def run_until_floor(game, sol, update, zeta, L0):
    """The projected run from ``L0``: ``(status, gaps, ||grad||^2's, eta)``."""
    inn = solve_inner(game, L0)
    eta = ETA[update] or default_eta_nested(update, evaluate(game, inn.K, L0), inn.W)
    floor = FLOOR * abs(sol.value)
    gaps, g2 = [], []

    def watch(t, row):
        gaps.append(sol.value - row["cost"])
        g2.append(row["nested_grad_sq"])
        n = len(gaps)
        if gaps[-1] <= floor:
            raise _Stop("reached_floor")
        if n >= STALL_MIN and gaps[n // 2] <= gaps[-1] * STALL_RATE ** -(n - 1 - n // 2):
            raise _Stop("stalled")

    try:
        status = nested_gradient(game, update=update, eta=eta, projection=True, zeta=zeta,
                                 K0=inn.K, L0=L0, solution=sol, max_iter=MAX_ITER,
                                 callback=watch).status
    except _Stop as stop:
        status = stop.args[0]
    return status, np.array(gaps), np.array(g2), eta


def outer_direction(game, L, update):
    """Player 2's ascent direction of the nested update at ``(K(L), L)``
    (``L' = L + eta d``): ``2 F Sigma`` (pg), ``2 F`` (npg), ``2 W_L^{-1} F`` (gn)."""
    inn = solve_inner(game, L)
    ev = evaluate(game, inn.K, L)
    if update == "pg":
        return ev.grad_L
    if update == "npg":
        return 2.0 * ev.F
    return 2.0 * np.linalg.solve(inn.W, ev.F)


def linearized_rate(game, L_star, update, eta):
    """``rho(J)^2`` for the Jacobian ``J`` of the unprojected update
    ``L -> L + eta d(L)`` at ``L*`` (central differences, step
    ``1e-5 max(1, ||L*||)``): the rate at which the gap and ``||grad||^2``,
    both quadratic in ``L - L*``, fall near ``L*`` (generic start)."""
    h = 1e-5 * max(1.0, n2(L_star))
    n = L_star.size
    J = np.eye(n)
    for j in range(n):
        E = np.zeros(n)
        E[j] = h
        E = E.reshape(L_star.shape)
        dp = outer_direction(game, L_star + E, update)
        dm = outer_direction(game, L_star - E, update)
        J[:, j] += eta * (dp - dm).ravel() / (2.0 * h)
    return float(np.max(np.abs(np.linalg.eigvals(J)))) ** 2


def rate_threshold(rho_lin):
    """The largest fitted rate the check accepts: ``RATE_MAX``, or for a run
    whose linearization is slower, ``rho_lin^LIN_SHARE`` (the run must fall
    at least ``LIN_SHARE`` as fast, in ``log``, as the slowest linear mode)."""
    if not (np.isfinite(rho_lin) and rho_lin < 1.0):
        return RATE_MAX
    return max(RATE_MAX, rho_lin ** LIN_SHARE)


def _window_rate(y, window, need, rate_max):
    """Fitted rate and decrease of ``y`` on ``window``, and whether both pass."""
    yw = y[window]
    if not np.all(yw > 0):
        return float("nan"), 0.0, False
    rho, dec = fit_rate(yw), float(yw[0] / yw[-1])
    return rho, dec, bool(rho <= rate_max and dec >= need)


def check(status, gap, g2, c_star, rho_lin=float("nan")):
    """Theorem 2's check on a run; a dict with each part's outcome
    (``gap_ok``, ``grad_ok``), the rates, the window and ``fitted`` (the
    tail could be fitted).  ``rho_lin`` is :func:`linearized_rate`."""
    rate_max = rate_threshold(rho_lin)
    floor = FLOOR * abs(c_star)
    ends_well = status in GOOD_ENDS
    nonneg = bool(np.all(gap >= -floor))
    low = np.nonzero(gap <= floor)[0]
    k = int(low[0]) if low.size else len(gap)          # leading iterates above the floor
    out = dict(status=status, ends_well=ends_well, nonneg=nonneg, k=k, fitted=False,
               rho_lin=rho_lin, rate_max=rate_max, fast=False, n=0, decrease=None, decrease_g=None)
    if status == "reached_floor" and 1 <= k < MIN_POINTS:
        out.update(fast=True, n=k + 1,
                   rho=float((max(gap[k], floor) / gap[0]) ** (1.0 / k)),
                   rho_g=float((g2[k] / g2[0]) ** (1.0 / k)) if g2[0] > 0 else float("nan"))
        gap_fit_ok = grad_fit_ok = True
    elif k >= MIN_POINTS:
        window = np.arange(k // 2, k) if k >= 8 else np.arange(1, k)
        need = min(MIN_DECREASE, rate_max ** -(len(window) - 1))
        rho, dec, gap_fit_ok = _window_rate(gap, window, need, rate_max)
        rho_g, dec_g, grad_fit_ok = _window_rate(g2, window, need, rate_max)
        out.update(fitted=True, n=len(window), rho=rho, rho_g=rho_g, decrease=dec,
                   decrease_g=dec_g, need=need)
    else:
        out.update(rho=float("nan"), rho_g=float("nan"))
        gap_fit_ok = grad_fit_ok = False
    out["gap_ok"] = bool(ends_well and nonneg and gap_fit_ok)
    out["grad_ok"] = bool(ends_well and grad_fit_ok)
    return out


def _finite(x):
    return float(x) if np.isfinite(x) else None


def _describe(game, update, eta, res, gap, c_star):
    dec = "" if res["decrease"] is None else f" decrease={res['decrease']:.3g}"
    return (f"d={game.d} m1={game.m1} m2={game.m2} {update} eta={eta:.3g} "
            f"status={res['status']} iterates={len(gap)} window={res['n']}"
            f"{' (fast)' if res['fast'] else ''}{dec} final gap/C*={gap[-1] / c_star:.3g} "
            f"rho(J)^2={res['rho_lin']:.6g} accepted rate<={res['rate_max']:.6g}")


@st.composite
def instances(draw):
    game, sol = draw(games())
    zeta = default_zeta(game, solution=sol)
    raw = draw(grid_arrays(sol.L.shape))
    if not np.any(raw):
        raw = np.ones_like(raw)
    D = raw / n2(raw)
    update = draw(st.sampled_from(("pg", "npg", "gn")))
    return game, sol, zeta, D, update


@RUN_SETTINGS
@given(instances())
def test_thm2_local_linear_rate(inst):
    game, sol, zeta, D, update = inst
    nL, nR = n2(sol.L), n2(game.Rv)
    margin = sol.assumption.Q_minus_LtRvL_min_eig - zeta       # L*'s margin in Omega
    r = -nL + np.sqrt(nL**2 + margin / nR)
    L0 = sol.L + 0.5 * r * D
    if not sol.value - solve_inner(game, L0).cost > FLOOR * abs(sol.value):
        event("rejected: the start's gap is already at the rounding floor (degenerate game)")
        reject()
    status, gap, g2, eta = run_until_floor(game, sol, update, zeta, L0)
    res = check(status, gap, g2, sol.value, linearized_rate(game, sol.L, update, eta))
    rho, rho_g = res["rho"], res["rho_g"]
    mu = float(np.linalg.eigvalsh(game.Sigma0)[0])
    c = {"gn": 1.0, "npg": float(np.linalg.eigvalsh(W_matrix(game, sol.P))[0]), "pg": None}[update]
    vs_proof = (None if c is None or not np.isfinite(rho)
                else (1.0 - rho) / (2 * eta * mu * zeta * c / sol.value))
    where = _describe(game, update, eta, res, gap, sol.value)
    rate_max = res["rate_max"]
    record(RESULT, LABEL, "fitted rate of C* - C(K(L_t),L_t) on the tail < 1",
           passed=res["gap_ok"], margin=_finite(rate_max - rho), rate=_finite(rho),
           ratio=vs_proof, instance=where)
    record(RESULT, LABEL, "fitted rate of ||grad C~(L_t)||^2 on the tail < 1",
           passed=res["grad_ok"], margin=_finite(rate_max - rho_g), rate=_finite(rho_g),
           instance=where)

    assert res["gap_ok"] and res["grad_ok"], res


def _boundary_start(game, L_star, zeta):
    """``s L*`` with the largest ``s`` in ``[0, 1]`` keeping it in ``Omega``
    (bisection; ``0`` is in ``Omega``)."""
    lo, hi = 0.0, 1.0
    for _ in range(60):
        mid = (lo + hi) / 2.0
        lo, hi = (mid, hi) if omega_margin(game, mid * L_star, zeta) >= 0 else (lo, mid)
    return lo * L_star


def _slow_broken_game():
    """The thorough profile's draw whose pg run reached a plateau at a rate
    the check accepted (rejected now, see the module docstring)."""
    B = np.zeros((4, 2))
    B[0, 0] = B[1, 1] = 1.0
    B[3, 1] = 397 * 2.0**-20
    C = np.zeros((4, 1))
    C[3, 0] = 0.75 * 2.0**-20
    game = ZeroSumLQGame(A=np.diag([0.0, 0.0, 0.0, 1.05]), B=B, C=C, Q=0.5 * np.eye(4),
                         Ru=np.eye(2), Rv=np.eye(1), Sigma0=np.eye(4))
    return game, solve_gare(game)


@BROKEN_SETTINGS
@given(games_failing_ii(max_halvings=BROKEN_HALVINGS), st.sampled_from(("pg", "npg", "gn")))
@example(pair=_slow_broken_game(), update="pg")
@example(pair=_slow_broken_game(), update="gn")
def test_broken_game_failing_ii_is_rejected(pair, update):
    game, sol = pair
    floor = FLOOR * abs(sol.value)
    if not sol.value - solve_inner(game, np.zeros_like(sol.L)).cost >= BROKEN_RANGE_MIN * floor:
        event("rejected: L moves the cost by less than 1e5 floors (C* - C~(0)): "
              "a plateau could not be told from the floor")
        reject()
    zeta = BROKEN_ZETA * float(np.linalg.eigvalsh(game.Q)[0])
    L0 = _boundary_start(game, sol.L, zeta)
    status, gap, g2, eta = run_until_floor(game, sol, update, zeta, L0)
    res = check(status, gap, g2, sol.value, linearized_rate(game, sol.L, update, eta))
    if res["rate_max"] >= STALL_RATE:
        # Found by the thorough profile: pg on a game with ||P*|| = 1e6 (an
        # unstable mode B barely reaches) has rho(J)^2 = 1 - 1.4e-6 at L*, so
        # the check accepts rates up to 1 - 1.3e-6, and the run's approach to
        # its plateau (rate 1 - 7.6e-5) passes as slow linear convergence.
        event("rejected: the linearized update is as slow as a stall (accepted rate >= "
              "STALL_RATE): a plateau could not be told from slow convergence")
        reject()
    where = _describe(game, update, eta, res, gap, sol.value)
    record(RESULT, LABEL, "broken: Assumption 1 (ii) fails, L* outside Omega",
           passed=res["gap_ok"], broken=True, rate=_finite(res["rho"]), instance=where)
    # It must fail for its rate, not for a bad end, a negative gap or too few points.
    assert res["ends_well"] and res["nonneg"] and res["fitted"], res
    assert not res["gap_ok"], res
    assert gap[-1] >= PLATEAU_MIN * floor, (gap[-1] / floor, res)
