"""Scaffolding shared by the three outer algorithms: the initial pair, the
exact solution for distances, the clock, the history and the result."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np

from ..errors import AlgorithmError, LQVerifyError, NoStabilizingSolutionError, NotStabilizingError
from ..game import ZeroSumLQGame
from ..generators import random_initial_pair
from ..policy import PolicyEvaluation, evaluate, validate_policy
from ..riccati import GameSolution, solve_gare
from ._steps import stationarity_K, stationarity_L
from ._stopping import NE_RTOL, distance_to
from .records import History, RunResult

#: ``callback(t, row)`` is called after every outer iteration with the
#: history row just recorded (used by the CLI's progress bar).
Callback = Callable[[int, dict[str, Any]], None]


def exact_solution(game: ZeroSumLQGame, solution: GameSolution | None) -> GameSolution | None:
    """The GARE solution to measure distances against, or ``None`` if the
    game has none (then distances are not reported)."""
    if solution is not None:
        return solution
    try:
        return solve_gare(game)
    except LQVerifyError:
        return None


def initial_pair(
    game: ZeroSumLQGame, K0: Any, L0: Any, seed: int | np.random.Generator | None
) -> tuple[np.ndarray, np.ndarray, PolicyEvaluation]:
    """``(K0, L0)`` as given, or drawn by :func:`random_initial_pair` from
    ``seed`` where missing; it must be stabilizing."""
    if K0 is None or L0 is None:
        try:
            K_r, L_r = random_initial_pair(game, seed)
        except NoStabilizingSolutionError as exc:
            raise AlgorithmError(f"no random initial pair: {exc}; pass K0 and L0") from None
        K0 = K_r if K0 is None else K0
        L0 = L_r if L0 is None else L0
    K0, L0 = validate_policy(game, K0, L0)
    try:
        ev = evaluate(game, K0, L0)
    except NotStabilizingError as exc:
        raise AlgorithmError(f"the initial pair (K0, L0) is not stabilizing: {exc}") from None
    return K0, L0, ev


def omega_start(game: ZeroSumLQGame, L0: np.ndarray, zeta: float | None,
                solution: GameSolution | None) -> float:
    """``zeta`` for a projected run from ``L0``: as given, or the default of
    :func:`lqverify.projections.default_zeta` (which needs the GARE solution);
    ``L0`` must lie in ``Omega`` for it (``equ:def_Omega``).

    Raises
    ------
    AlgorithmError
        No default ``zeta`` (no solution, or Assumption 1 fails), or ``L0``
        outside ``Omega``; the message names the remedy.
    """
    from ..errors import AssumptionError
    from ..projections import default_zeta, omega_margin

    if zeta is None:
        if solution is None:
            raise AlgorithmError("no default zeta: the game has no GARE solution; "
                                 "pass zeta explicitly")
        try:
            zeta = default_zeta(game, solution=solution)
        except AssumptionError as exc:
            raise AlgorithmError(f"no default zeta: {exc}; pass zeta explicitly") from None
    zeta = float(zeta)
    margin = omega_margin(game, L0, zeta)
    if margin < 0:
        raise AlgorithmError(
            f"L0 is not in Omega for zeta = {zeta:.6g}: lambda_min(Q - L0^T Rv L0) - zeta "
            f"= {margin:.6g} < 0; choose a smaller zeta or another L0"
        )
    return zeta


class Recorder:
    """Collects the history and builds the :class:`RunResult`."""

    def __init__(self, game: ZeroSumLQGame, method: str, update: str,
                 solution: GameSolution | None, callback: Callback | None, *,
                 check_solution: bool = False):
        self.check_solution = check_solution
        self.game = game
        self.method = method
        self.update = update
        self.solution = solution
        self.callback = callback
        self.history = History()
        self.start = time.perf_counter()

    def elapsed(self) -> float:
        return time.perf_counter() - self.start

    def record(self, **row: Any) -> None:
        row["elapsed"] = self.elapsed()
        self.history.append(**row)
        if self.callback is not None:
            self.callback(len(self.history) - 1, row)

    def finish(self, *, status: str, message: str, iterations: int, ev: PolicyEvaluation,
               options: dict[str, Any], failed_at: dict[str, Any] | None = None) -> RunResult:
        sol = self.solution
        dK = dL = rel = None
        if sol is not None:
            dK = float(np.linalg.norm(ev.K - sol.K))
            dL = float(np.linalg.norm(ev.L - sol.L))
            rel = float(abs(ev.cost - sol.value) / abs(sol.value)) if sol.value else None
        residual = max(stationarity_K(self.game, ev), stationarity_L(self.game, ev))
        if status == "converged" and self.check_solution and sol is not None:
            # the flag means the NE, not only a small stationarity measure
            dist = distance_to(ev.K, ev.L, sol.K, sol.L)
            if dist > NE_RTOL:
                status = "not_at_solution"
                message = (f"{message}; but (K, L) is {dist:.2e} (relative) from the GARE "
                           f"solution, more than {NE_RTOL:g}: stationary to this tolerance "
                           "without being at the NE (lower tol)")
        return RunResult(
            method=self.method, update=self.update, converged=status == "converged",
            status=status, message=message, iterations=iterations, K=ev.K, L=ev.L,
            cost=ev.cost, residual=residual, distance_K=dK, distance_L=dL,
            relative_cost_error=rel, failed_at=failed_at, history=self.history,
            options=options, elapsed=self.elapsed(),
        )
