r"""The Appendix C variants: alternating-gradient (``alg:AG``) and
gradient-descent-ascent (``alg:GDA``).

Both keep an explicit pair ``(K_t, L_t)``; the cost recorded is
``C(K_t, L_t)``.

* **AG** (after Nouiehed et al. 2019): at each outer step, a finite number
  ``inner_steps`` of player-1 updates ``K <- K - alpha d_K(K, L_t)``, then one
  player-2 update ``L_{t+1} = L_t + eta d_L(K, L_t)``.
* **GDA**: both players step simultaneously from ``(K_t, L_t)``.

Directions ``d_K``, ``d_L`` as in :mod:`lqverify.algorithms._steps`: plain
gradient (``pg``), natural gradient (``npg``: times ``Sigma^{-1}``), or
Gauss-Newton (``gn``: also preconditioned by ``(Ru + B^T P B)^{-1}`` and
``(Rv - C^T P C)^{-1}``).  No projection is applied (the paper defines
none for these variants).  A step that leaves the stabilizing set stops the
run with status ``"left_stabilizing_set"`` and the offending pair in
``failed_at``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .._diagnostics import records_warnings
from .._threads import limit_blas_by_size
from ..errors import NotStabilizingError
from ..game import ZeroSumLQGame, require_no_cross_term
from ..policy import PolicyEvaluation, evaluate
from ..riccati import GameSolution
from ..validation import check_choice, check_int, check_real, omega_margin
from ._runner import Callback, Recorder, exact_solution, initial_pair
from ._steps import UPDATES, directions, stationarity_K, stationarity_L
from ._stopping import Monitor
from .inner import default_alpha
from .records import RunResult

__all__ = ["alternating_gradient", "gradient_descent_ascent", "default_eta_game"]


def default_eta_game(game: ZeroSumLQGame, ev0: PolicyEvaluation, update: str) -> float:
    """Default player-2 step size for AG and GDA, from the initial pair.

    ``gn``: ``1/2`` (player 2's policy-iteration step).  ``npg``:
    ``1 / (4 ||Rv - C^T P_0 C||)``; ``pg``: that divided by ``||Sigma_0||``.

    Parameters
    ----------
    game : ZeroSumLQGame
        The game.
    ev0 : PolicyEvaluation
        Policy evaluation at the initial pair (``P_0``, ``Sigma_0``).
    update : {"pg", "npg", "gn"}
        The update.

    Returns
    -------
    float
        The step size ``eta``.

    Raises
    ------
    InvalidOptionError
        ``update`` is not one of ``"pg"``, ``"npg"``, ``"gn"``.
    """
    check_choice("update", update, UPDATES)
    if update == "gn":
        return 0.5
    w = float(np.linalg.norm(game.Rv - game.C.T @ ev0.P @ game.C, 2))
    eta = 1.0 / (4.0 * w)
    return eta if update == "npg" else eta / float(np.linalg.norm(ev0.Sigma, 2))


def _checks(update, alpha, eta, tol, max_iter):
    check_choice("update", update, UPDATES)
    check_real("alpha", alpha, gt=0.0, allow_none=True)
    check_real("eta", eta, gt=0.0, allow_none=True)
    check_real("tol", tol, gt=0.0)
    check_int("max_iter", max_iter)


#: Halvings of both step sizes tried before a step that leaves the
#: stabilizing set is reported as such (``backtracking=True``).
MAX_HALVINGS = 30
#: Idle iterations (no 1% fall of the best stationarity) after which
#: default step sizes are recomputed at the current pair (at most
#: :data:`MAX_RESCALES` times): the defaults are set from ``P`` at the start,
#: which can be orders of magnitude from ``P`` along the run (badly scaled
#: games), leaving the steps too small to make progress; where the
#: recomputed steps are the same (the constants of ``gn``), both are halved
#: instead (a fixed step can cycle).
RESCALE_WINDOW = 100
MAX_RESCALES = 5
#: After a halving, accepted steps in a row before both step sizes are
#: doubled again (never above the initial ones): a halving made far from
#: the NE must not slow the rest of the run to a standstill.
REGROW_AFTER = 20


def _step(game, method, update, K, L, ev, a, e, inner_steps):
    """One AG / GDA step: ``(K_next, L_next, ev_next, dL, n_inner,
    safeguards)``; raises NotStabilizingError when an iterate leaves the
    stabilizing set."""
    fixes = 0
    if method == "gda":
        dK, dL, fixed = directions(game, ev, update)
        fixes += fixed
        K_next = K - a * dK
        L_next = L + e * dL
        n_inner = 1
    else:
        ev_K = ev
        for _ in range(inner_steps):
            dK, _, fixed = directions(game, ev_K, update)
            fixes += fixed
            ev_K = evaluate(game, ev_K.K - a * dK, L)
        _, dL, fixed = directions(game, ev_K, update)
        fixes += fixed
        K_next, L_next = ev_K.K, L + e * dL
        n_inner = inner_steps
    ev_next = evaluate(game, K_next, L_next)
    if not np.isfinite(ev_next.cost):
        raise NotStabilizingError(f"the step's cost is not finite ({ev_next.cost!r})")
    return K_next, L_next, ev_next, dL, n_inner, fixes


def _run(game, *, method, update, alpha, eta, inner_steps, K0, L0, seed, tol, max_iter,
         solution, callback, backtracking=True) -> RunResult:
    sol = exact_solution(game, solution)
    K, L, ev = initial_pair(game, K0, L0, seed)
    a0 = default_alpha(game, ev, update) if alpha is None else float(alpha)
    e0 = default_eta_game(game, ev, update) if eta is None else float(eta)
    a, e = a0, e0
    options = dict(update=update, alpha=a0, eta=e0, seed=seed, tol=tol, max_iter=max_iter,
                   K0=K.tolist(), L0=L.tolist(), backtracking=backtracking)
    halvings = regrowths = safeguards = accepted = rescales = 0
    if method == "alternating":
        options["inner_steps"] = inner_steps
    rec = Recorder(game, method, update, sol, callback, check_solution=True)
    monitor = Monitor(tol)
    stop = None

    def finish(status: str, message: str, t: int, **kw: Any) -> RunResult:
        options.update(alpha_final=a, eta_final=e, halvings=halvings, regrowths=regrowths,
                       safeguarded_steps=safeguards, rescales=rescales)
        return rec.finish(status=status, message=message, iterations=t, ev=ev, options=options,
                          **kw)

    for t in range(max_iter + 1):
        res = max(stationarity_K(game, ev), stationarity_L(game, ev))
        if not np.isfinite(ev.cost):
            return finish("diverged", f"non-finite cost at iteration {t}", t)
        row = dict(cost=ev.cost, nested_grad_sq=float(np.sum(ev.grad_L**2)),
                   grad_K_sq=float(np.sum(ev.grad_K**2)), lambda_min_QL=omega_margin(game, L),
                   projection_active=False, eta=e)
        stop = monitor(t, res, ev.P)
        if (stop is None and monitor.idle(t) >= RESCALE_WINDOW and rescales < MAX_RESCALES
                and (alpha is None or eta is None)):
            # the safeguard against the stall: default steps from this pair,
            # or, where they are what the run already has (gn's constants),
            # both halved (a fixed step can cycle: AG's gn at eta = 1/2)
            na = default_alpha(game, ev, update) if alpha is None else a0
            ne = default_eta_game(game, ev, update) if eta is None else e0
            if abs(na - a0) <= 0.01 * a0 and abs(ne - e0) <= 0.01 * e0:
                na, ne = a0 / 2.0, e0 / 2.0
            a0, e0 = na, ne
            a, e, accepted = a0, e0, 0
            rescales += 1
            monitor.restart(t)
        if stop is not None or t == max_iter:
            dL = directions(game, ev, update)[1]
            rec.record(grad_mapping_sq=float(np.sum(dL**2)) / 4.0, inner_iterations=0, **row)
            break
        for attempt in range(MAX_HALVINGS + 1 if backtracking else 1):
            try:
                K_next, L_next, ev_next, dL, n_inner, fixes = _step(
                    game, method, update, K, L, ev, a, e, inner_steps)
                break
            except NotStabilizingError as exc:
                failure = exc
                if not backtracking or attempt == MAX_HALVINGS:
                    rec.record(grad_mapping_sq=float("nan"), inner_iterations=0, **row)
                    tried = (f" after halving both step sizes {MAX_HALVINGS} times"
                             if backtracking else "; use smaller step sizes (or backtracking=True)")
                    dK, dL0, _ = directions(game, ev, update)
                    return finish(
                        "left_stabilizing_set",
                        f"iteration {t + 1}: the step left the stabilizing set ({failure}){tried}",
                        t,
                        # GDA: the pair that left the set; AG: the pair it started from
                        # (the inner steps leave it at an unrecorded point)
                        failed_at={"K": K - a * dK, "L": L + e * dL0}
                        if method == "gda" else {"K": K, "L": L})
                # the safe adaptive step: both step sizes halved (regrown
                # after REGROW_AFTER accepted steps, never above a0, e0)
                a, e = a / 2.0, e / 2.0
                halvings += 1
                accepted = 0
        safeguards += fixes
        accepted += 1
        if accepted >= REGROW_AFTER and a < a0:
            a, e, accepted = min(2.0 * a, a0), min(2.0 * e, e0), 0
            regrowths += 1
        # The gradient mapping of an unprojected step is half its direction.
        rec.record(grad_mapping_sq=float(np.sum(dL**2)) / 4.0, inner_iterations=n_inner, **row)
        K, L, ev = K_next, L_next, ev_next
    if stop is not None:
        return finish(*stop, t)
    return finish("max_iterations",
                  f"stopped after max_iter = {max_iter} iterations (relative stationarity "
                  f"{res:.2e} > tol = {tol:g})", max_iter)


@limit_blas_by_size
@records_warnings
def alternating_gradient(
    game: ZeroSumLQGame,
    *,
    update: str = "gn",
    alpha: float | None = None,
    eta: float | None = None,
    inner_steps: int = 5,
    K0: Any = None,
    L0: Any = None,
    seed: int | None = 0,
    tol: float = 1e-11,
    max_iter: int = 20_000,
    solution: GameSolution | None = None,
    callback: Callback | None = None,
    backtracking: bool = True,
) -> RunResult:
    """Alternating-gradient method (``alg:AG``).

    Parameters
    ----------
    game : ZeroSumLQGame
        The game.
    update : {"pg", "npg", "gn"}, default "gn"
        The update of both players: gradient, natural gradient or
        Gauss-Newton (see :mod:`lqverify.algorithms._steps`).
    alpha : float or None, default None
        Player 1's step size, positive; ``None`` uses
        :func:`lqverify.algorithms.inner.default_alpha` at ``(K0, L0)``.
    eta : float or None, default None
        Player 2's step size, positive; ``None`` uses
        :func:`default_eta_game`.
    inner_steps : int, default 5
        Player-1 updates per outer step (the paper's ``T``-calligraphic).
    K0 : array_like, shape (m1, d), or None, default None
        Player 1's initial gain; ``None`` draws it with
        :func:`lqverify.generators.random_initial_pair` from ``seed``.
    L0 : array_like, shape (m2, d), or None, default None
        Player 2's initial gain; ``None`` draws it likewise.  ``(K0, L0)``
        must be stabilizing.
    seed : int or None, default 0
        Seed of the random initial pair (used only when ``K0`` or ``L0``
        is ``None``).
    tol : float, default 1e-11
        Stop when both players' relative stationarity is ``<= tol``.
    max_iter : int, default 20000
        The most outer iterations.
    solution : GameSolution or None, default None
        The exact solution for distances; computed if ``None`` (distances
        are not reported if the game has none).
    callback : callable or None, default None
        ``callback(t, row)`` after each iteration, with the history row
        just recorded.
    backtracking : bool, default True
        The safe adaptive step: when a step leaves the stabilizing set (or
        its cost is not finite), both step sizes are halved, for the rest
        of the run, and the step is retried (at most :data:`MAX_HALVINGS`
        times); the final sizes and the number of halvings are in
        ``options``.  A step that stays stabilizing is never changed, so
        runs that converge with fixed steps are identical.  ``False``: the
        paper's fixed steps (status ``left_stabilizing_set`` at once).

    Returns
    -------
    RunResult
        ``method="alternating"``; ``status`` ``"converged"``,
        ``"max_iterations"``, ``"diverged"`` or ``"left_stabilizing_set"``.

    Raises
    ------
    InvalidGameError
        The game has a cross weight ``N``
        (:func:`~lqverify.game.require_no_cross_term`).
    InvalidOptionError
        Unknown ``update``; ``alpha``, ``eta`` or ``tol`` not positive;
        ``max_iter`` or ``inner_steps`` not a positive integer.
    InvalidPolicyError
        ``K0`` or ``L0`` has the wrong shape or a non-finite entry.
    AlgorithmError
        ``(K0, L0)`` is not stabilizing, or (``K0`` or ``L0`` is ``None``)
        no random initial pair exists (the inner problem at the drawn ``L0``
        has no stabilizing solution).
    NotStabilizingError
        ``update="gn"`` and ``Rv - C^T P C`` is not positive definite at
        the final iterate, where the recorded direction is computed
        outside the backtracking.
    """
    require_no_cross_term(game, "alternating_gradient()")
    _checks(update, alpha, eta, tol, max_iter)
    check_int("inner_steps", inner_steps)
    return _run(game, method="alternating", update=update, alpha=alpha, eta=eta,
                inner_steps=inner_steps, K0=K0, L0=L0, seed=seed, tol=tol, max_iter=max_iter,
                solution=solution, callback=callback, backtracking=bool(backtracking))


@limit_blas_by_size
@records_warnings
def gradient_descent_ascent(
    game: ZeroSumLQGame,
    *,
    update: str = "gn",
    alpha: float | None = None,
    eta: float | None = None,
    K0: Any = None,
    L0: Any = None,
    seed: int | None = 0,
    tol: float = 1e-11,
    max_iter: int = 20_000,
    solution: GameSolution | None = None,
    callback: Callback | None = None,
    backtracking: bool = True,
) -> RunResult:
    """Gradient-descent-ascent with simultaneous updates (``alg:GDA``).

    Both players step from ``(K_t, L_t)``; otherwise as
    :func:`alternating_gradient` (without ``inner_steps``).

    Parameters
    ----------
    game : ZeroSumLQGame
        The game.
    update : {"pg", "npg", "gn"}, default "gn"
        The update of both players: gradient, natural gradient or
        Gauss-Newton (see :mod:`lqverify.algorithms._steps`).
    alpha : float or None, default None
        Player 1's step size, positive; ``None`` uses
        :func:`lqverify.algorithms.inner.default_alpha` at ``(K0, L0)``.
    eta : float or None, default None
        Player 2's step size, positive; ``None`` uses
        :func:`default_eta_game`.
    K0 : array_like, shape (m1, d), or None, default None
        Player 1's initial gain; ``None`` draws it with
        :func:`lqverify.generators.random_initial_pair` from ``seed``.
    L0 : array_like, shape (m2, d), or None, default None
        Player 2's initial gain; ``None`` draws it likewise.  ``(K0, L0)``
        must be stabilizing.
    seed : int or None, default 0
        Seed of the random initial pair (used only when ``K0`` or ``L0``
        is ``None``).
    tol : float, default 1e-11
        Stop when both players' relative stationarity is ``<= tol``.
    max_iter : int, default 20000
        The most outer iterations.
    solution : GameSolution or None, default None
        The exact solution for distances; computed if ``None`` (distances
        are not reported if the game has none).
    callback : callable or None, default None
        ``callback(t, row)`` after each iteration, with the history row
        just recorded.
    backtracking : bool, default True
        The safe adaptive step: when a step leaves the stabilizing set (or
        its cost is not finite), both step sizes are halved, for the rest
        of the run, and the step is retried (at most :data:`MAX_HALVINGS`
        times); the final sizes and the number of halvings are in
        ``options``.  A step that stays stabilizing is never changed, so
        runs that converge with fixed steps are identical.  ``False``: the
        paper's fixed steps (status ``left_stabilizing_set`` at once).

    Returns
    -------
    RunResult
        ``method="gda"``; ``status`` ``"converged"``, ``"max_iterations"``,
        ``"diverged"`` or ``"left_stabilizing_set"``.

    Raises
    ------
    InvalidGameError
        The game has a cross weight ``N``
        (:func:`~lqverify.game.require_no_cross_term`).
    InvalidOptionError
        Unknown ``update``; ``alpha``, ``eta`` or ``tol`` not positive;
        ``max_iter`` not a positive integer.
    InvalidPolicyError
        ``K0`` or ``L0`` has the wrong shape or a non-finite entry.
    AlgorithmError
        ``(K0, L0)`` is not stabilizing, or (``K0`` or ``L0`` is ``None``)
        no random initial pair exists (the inner problem at the drawn ``L0``
        has no stabilizing solution).
    NotStabilizingError
        ``update="gn"`` and ``Rv - C^T P C`` is not positive definite at
        the final iterate, where the recorded direction is computed
        outside the backtracking.
    """
    require_no_cross_term(game, "gradient_descent_ascent()")
    _checks(update, alpha, eta, tol, max_iter)
    return _run(game, method="gda", update=update, alpha=alpha, eta=eta, inner_steps=1,
                K0=K0, L0=L0, seed=seed, tol=tol, max_iter=max_iter, solution=solution,
                callback=callback, backtracking=bool(backtracking))
