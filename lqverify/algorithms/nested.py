r"""Projected nested-gradient methods (the paper's Section 4).

For the current ``L_t`` the inner problem is solved (``K(L_t)``, by the
exact Riccati solve or by an inner policy-optimization loop), then
player 2 takes a projected ascent step on ``C~(L) = C(K(L), L)``:

.. math::

    L_{t+1} = P^{GD}_\Omega[L_t + \eta \nabla_L \tilde C(L_t)]
      \quad (pg,\ equ:algorithm\_nested\_L)\\
    L_{t+1} = P^{NG}_\Omega[L_t + \eta \nabla_L \tilde C(L_t) \Sigma^{-1}]
      \quad (npg,\ equ:algorithm\_natural\_nested\_L)\\
    L_{t+1} = P^{GN}_\Omega[L_t + \eta W_L^{-1} \nabla_L \tilde C(L_t) \Sigma^{-1}]
      \quad (gn,\ equ:algorithm\_nested\_precond\_L)

with ``Sigma = Sigma_{K(L_t),L_t}`` and ``W_L`` of ``eq:define_wll``.  The
projection (onto ``Omega = {L : Q - L^T Rv L >= zeta I}``) can be switched
off, as in the paper's experiments.  The recorded gradient mapping is
``(L_{t+1} - L_t) / (2 eta)`` (``equ:def_check_G``): with the projection
off it is half the update direction.
"""

from __future__ import annotations

from typing import Any, Literal

import numpy as np

from .._diagnostics import records_warnings
from .._threads import limit_blas_by_size
from ..errors import AlgorithmError, InnerProblemError, InvalidOptionError, NotStabilizingError
from ..game import ZeroSumLQGame, require_no_cross_term
from ..policy import PolicyEvaluation, W_matrix, evaluate
from ..riccati import GameSolution, solve_inner
from ..validation import check_choice, check_int, check_real, omega_margin
from ._runner import Callback, Recorder, exact_solution, initial_pair, omega_start
from ._steps import (
    UPDATES,
    L_direction,
    stationarity_L,
)
from ._stopping import Monitor
from .inner import run_inner
from .records import RunResult

__all__ = ["nested_gradient", "default_eta_nested", "INNER_SOLVERS"]

INNER_SOLVERS = ("exact", "pg", "npg", "gn")
_PROJECTION_KIND: dict[str, Literal["gd", "ng", "gn"]] = {"pg": "gd", "npg": "ng", "gn": "gn"}
#: Backtracking halves eta at most this many times per step.
MAX_HALVINGS = 30
#: Sufficient-increase constant of the backtracking (Armijo) test.
ARMIJO = 1e-4
#: Relative rounding level of a computed cost tr(P Sigma0).
COST_ROUNDING = 100 * float(np.finfo(float).eps)


def default_eta_nested(update: str, ev0: PolicyEvaluation, W0: np.ndarray) -> float:
    """Default outer step size, from the initial point.

    ``gn``: ``1/2`` -- then ``L_{t+1} = -W^{-1} C^T P (A - B (Ru + B^T P B)^{-1} B^T P A)``,
    player 2's policy-iteration step.  ``npg``: ``1 / (4 ||W_{L_0}||)``, half of
    the natural step that would equal the Gauss-Newton one were ``W`` a
    multiple of the identity.  ``pg``: ``1 / (4 ||W_{L_0}|| ||Sigma_0||)``
    with ``Sigma_0 = Sigma_{K(L_0),L_0}``.  These make the natural and plain
    steps conservative relative to Gauss-Newton (as the paper's step-size
    conditions ``equ:stepsz_cond_*`` are), so the ordering of speed
    GN < NPG < PG is a property of the methods, not of tuning.

    Parameters
    ----------
    update : {"pg", "npg", "gn"}
        The outer update.
    ev0 : PolicyEvaluation
        Policy evaluation at ``(K(L_0), L_0)`` (its ``Sigma`` is used).
    W0 : ndarray, shape (m2, m2)
        ``W_{L_0}`` (``eq:define_wll``).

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
    w = float(np.linalg.norm(W0, 2))
    eta = 1.0 / (4.0 * w)
    return eta if update == "npg" else eta / float(np.linalg.norm(ev0.Sigma, 2))


class _Inner:
    """Solves the inner problem at a given L, warm-started, and returns the
    policy evaluation at (K(L), L) plus W_L."""

    def __init__(self, game: ZeroSumLQGame, method: str, alpha: float | None, tol: float,
                 max_iter: int):
        self.game, self.method, self.alpha, self.tol, self.max_iter = game, method, alpha, tol, max_iter

    def __call__(self, L: np.ndarray, K_warm: np.ndarray | None):
        game = self.game
        if self.method == "exact":
            # The inner solve's P, Sigma, A_cl and rho are reused as they are.
            inn = solve_inner(game, L)
            return inn.evaluation, inn.W, 0
        ev0 = None
        if K_warm is not None:
            try:
                ev0 = evaluate(game, K_warm, L)
            except NotStabilizingError:
                ev0 = None
        if ev0 is None:
            # The previous K does not stabilize the new L (or there is none):
            # start the inner loop from the Riccati K(L), a stabilizing start.
            ev0 = solve_inner(game, L).evaluation
        run = run_inner(game, L, K0=ev0.K, update=self.method, alpha=self.alpha, tol=self.tol,
                        max_iter=self.max_iter, evaluation=ev0)
        if run.status == "left_stabilizing_set":
            raise InnerProblemError(run.message)
        if not run.converged:
            raise _InnerNotConverged(run.message)
        return run.evaluation, W_matrix(game, run.evaluation.P), run.iterations


class _InnerNotConverged(Exception):
    """An iterative inner loop stopped without reaching ``inner_tol``: the
    outer step would use a K that is not K(L)."""


@limit_blas_by_size
@records_warnings
def nested_gradient(
    game: ZeroSumLQGame,
    *,
    update: str = "gn",
    eta: float | None = None,
    inner: str = "exact",
    inner_alpha: float | None = None,
    inner_tol: float = 1e-13,
    inner_max_iter: int = 100_000,
    projection: bool = False,
    zeta: float | None = None,
    K0: Any = None,
    L0: Any = None,
    seed: int | None = 0,
    tol: float = 1e-11,
    max_iter: int = 5000,
    backtracking: bool = False,
    solution: GameSolution | None = None,
    callback: Callback | None = None,
) -> RunResult:
    """Run a (projected) nested-gradient method.

    Parameters
    ----------
    game : ZeroSumLQGame
        The game.
    update : {"pg", "npg", "gn"}, default "gn"
        Outer update: nested gradient, natural nested gradient, Gauss-Newton.
    eta : float or None, default None
        Outer step size, positive; ``None`` uses :func:`default_eta_nested`.
    inner : {"exact", "pg", "npg", "gn"}, default "exact"
        How ``K(L_t)`` is found: the inner Riccati equation, or the inner
        policy-optimization loop (:func:`lqverify.algorithms.inner.run_inner`)
        warm-started from the previous ``K``.
    inner_alpha : float or None, default None
        Step size of an iterative inner loop (``alpha`` of
        :func:`lqverify.algorithms.inner.run_inner`); ``None`` uses its
        default.  Ignored by ``inner="exact"``.
    inner_tol : float, default 1e-13
        Stationarity tolerance of an iterative inner loop; one that stops
        without reaching it ends the run (``status="inner_not_converged"``).
    inner_max_iter : int, default 100000
        Iteration cap of an iterative inner loop.
    projection : bool, default False
        Project onto ``Omega`` with the projection matching ``update``
        (``P^GD``, ``P^NG``, ``P^GN``).  The paper's experiments ran without.
    zeta : float or None, default None
        ``Omega``'s margin; ``None`` uses
        :func:`lqverify.projections.default_zeta`, ``lambda_min(Q - L*^T Rv L*) / 2``
        (none when Assumption 1 (ii) fails).  ``L0`` must lie in
        ``Omega`` when the projection is on.  Used only with
        ``projection=True``.
    K0 : array_like, shape (m1, d), or None, default None
        Player 1's initial gain (it starts an iterative inner loop);
        ``None`` draws it with :func:`lqverify.generators.random_initial_pair`
        from ``seed``.
    L0 : array_like, shape (m2, d), or None, default None
        Player 2's initial gain; ``None`` draws it likewise.
    seed : int or None, default 0
        Seed of the random initial pair (used only when ``K0`` or ``L0``
        is ``None``).
    tol : float, default 1e-11
        Stop when the relative stationarity of ``L_t``,
        ``||F|| / (||(-Rv + C^T P C) L|| + ||C^T P (A - B K)||)``, is ``<= tol``.
    max_iter : int, default 5000
        The most outer iterations.
    backtracking : bool, default False
        Halve the step (up to 30 times per iteration, starting from the
        last accepted step) until the inner problem at
        the next iterate is solvable and ``C~`` rises by at least ``1e-4``
        times the first-order prediction (Armijo).  Beyond
        the paper; the fixed-step update is the default.
    solution : GameSolution or None, default None
        The exact solution for distances; computed if ``None`` (distances
        are not reported if the game has none).
    callback : callable or None, default None
        ``callback(t, row)`` after each iteration, with the history row
        just recorded.

    Returns
    -------
    RunResult
        ``method="nested"``; a run that fails after its start ends with a
        status (``"inner_problem_failed"``, ``"inner_not_converged"``,
        ``"diverged"``, ``"max_iterations"``) instead of raising.

    Raises
    ------
    InvalidGameError
        The game has a cross weight ``N``
        (:func:`~lqverify.game.require_no_cross_term`).
    InvalidOptionError
        Unknown ``update`` or ``inner``; a step size, ``zeta`` or a
        tolerance not positive; ``max_iter`` or ``inner_max_iter`` not a
        positive integer.
    InvalidPolicyError
        ``K0`` or ``L0`` has the wrong shape or a non-finite entry.
    AlgorithmError
        The run cannot start: ``(K0, L0)`` is not stabilizing or no random
        initial pair exists, the inner problem at ``L0`` cannot be solved (or an iterative inner loop
        does not converge there), or with the projection no default
        ``zeta`` exists or ``L0`` is not in ``Omega``.
    NotStabilizingError
        ``update="gn"`` and ``W_L`` at an iterate is not positive definite
        (the Gauss-Newton direction is undefined there).
    """
    require_no_cross_term(game, "nested_gradient()")
    check_choice("update", update, UPDATES)
    check_choice("inner", inner, INNER_SOLVERS)
    for name, val in (("eta", eta), ("inner_alpha", inner_alpha), ("zeta", zeta)):
        check_real(name, val, gt=0.0, allow_none=True)
    check_real("tol", tol, gt=0.0)
    check_real("inner_tol", inner_tol, gt=0.0)
    check_int("max_iter", max_iter)
    check_int("inner_max_iter", inner_max_iter)
    if inner == "exact" and inner_alpha is not None:
        raise InvalidOptionError("inner_alpha is the step of an iterative inner solver "
                                 "(inner='pg', 'npg' or 'gn'); inner='exact' solves K(L) exactly")
    if zeta is not None and not projection:
        raise InvalidOptionError("zeta is Omega's margin for projection=True; without the "
                                 "projection it has no effect")
    sol = exact_solution(game, solution)
    K0, L0, _ = initial_pair(game, K0, L0, seed)
    proj = None
    if projection:
        from ..projections import project

        zeta = omega_start(game, L0, zeta, sol)
        proj = project
    solve = _Inner(game, inner, inner_alpha, inner_tol, inner_max_iter)
    rec = Recorder(game, "nested", update, sol, callback, check_solution=True)
    monitor = Monitor(tol)
    try:
        ev, W, n_inner = solve(L0, K0)
    except (InnerProblemError, NotStabilizingError, _InnerNotConverged) as exc:
        hint = ("; raise inner_max_iter or use inner='exact'"
                if isinstance(exc, _InnerNotConverged) else "")
        raise AlgorithmError(f"the inner problem at L0 cannot be solved: {exc}{hint}") from None
    eta0 = default_eta_nested(update, ev, W) if eta is None else float(eta)
    options = dict(update=update, eta=eta0, inner=inner, inner_alpha=inner_alpha,
                   inner_tol=inner_tol, inner_max_iter=inner_max_iter, projection=projection,
                   zeta=zeta, seed=seed, tol=tol, max_iter=max_iter, backtracking=backtracking,
                   K0=K0.tolist(), L0=L0.tolist())
    kind = _PROJECTION_KIND[update]
    L = ev.L
    last_step = eta0
    for t in range(max_iter + 1):
        res = stationarity_L(game, ev)
        if not np.isfinite(ev.cost) or not np.all(np.isfinite(ev.grad_L)):
            return rec.finish(status="diverged", message=f"non-finite values at iteration {t}",
                              iterations=t, ev=ev, options=options)
        stop = monitor(t, res, ev.P)
        direction = L_direction(game, ev, update, W=W if update == "gn" else None)
        # Backtracking starts from the last accepted step, so a step that had
        # to shrink is not re-shrunk from eta0 at every iteration (and never
        # creeps back up to where it oscillates).
        step = last_step if backtracking else eta0
        for _ in range(MAX_HALVINGS + 1):
            L_tilde = L + step * direction
            active = False
            if stop is not None or t == max_iter:
                # The terminating iteration takes no step, so it does not
                # project: its recorded gradient mapping is the unprojected
                # one (equal to the projected one when L_tilde is in Omega).
                L_next, next_state = L_tilde, None
                break
            if proj is not None:
                assert zeta is not None  # set by omega_start with the projection
                pr = proj(game, L_tilde, zeta=zeta, kind=kind, Sigma=ev.Sigma,
                          W=W if kind == "gn" else None)
                L_next, active = pr.L, pr.active
            else:
                L_next = L_tilde
            try:
                next_state = solve(L_next, ev.K)
                failure = None
            except (InnerProblemError, NotStabilizingError) as exc:
                next_state, failure = None, exc
            except _InnerNotConverged as exc:
                rec.record(cost=ev.cost, grad_mapping_sq=float("nan"),
                           nested_grad_sq=float(np.sum(ev.grad_L**2)),
                           grad_K_sq=float(np.sum(ev.grad_K**2)),
                           lambda_min_QL=omega_margin(game, L), projection_active=bool(active),
                           inner_iterations=int(n_inner), eta=step)
                return rec.finish(
                    status="inner_not_converged",
                    message=f"iteration {t + 1}: the inner loop at the new L did not reach "
                            f"inner_tol = {inner_tol:g} ({exc}); raise inner_max_iter or use "
                            "inner='exact'",
                    iterations=t, ev=ev, options=options, failed_at={"L": L_next, "K": ev.K})
            if not backtracking:
                break
            # Armijo condition for ascent along the step actually taken, up to
            # the rounding level of the cost (below it a rise cannot be seen).
            rise = ARMIJO * float(np.sum(ev.grad_L * (L_next - L)))
            noise = COST_ROUNDING * abs(ev.cost)
            if next_state is not None and next_state[0].cost >= ev.cost + rise - noise:
                break
            step /= 2.0
        last_step = step
        G = (L_next - L) / (2.0 * step)
        rec.record(cost=ev.cost, grad_mapping_sq=float(np.sum(G**2)),
                   nested_grad_sq=float(np.sum(ev.grad_L**2)),
                   grad_K_sq=float(np.sum(ev.grad_K**2)), lambda_min_QL=omega_margin(game, L),
                   projection_active=bool(active), inner_iterations=int(n_inner), eta=step)
        if stop is not None:
            return rec.finish(status=stop[0], message=stop[1], iterations=t, ev=ev,
                              options=options)
        if t == max_iter:
            break
        if next_state is None:
            return rec.finish(
                status="inner_problem_failed",
                message=f"iteration {t + 1}: the inner problem at the new L has no stabilizing "
                        f"solution ({failure}); the iterate left the region where K(L) exists "
                        "(use the projection, a smaller eta, or backtracking)",
                iterations=t, ev=ev, options=options,
                failed_at={"L": L_next, "K": ev.K})
        ev, W, n_inner = next_state
        L = ev.L
    return rec.finish(status="max_iterations",
                      message=f"stopped after max_iter = {max_iter} iterations (relative "
                              f"stationarity {res:.2e} > tol = {tol:g})",
                      iterations=max_iter, ev=ev, options=options)

