"""Every Riccati and Stein equation of the game, in one package.

* :mod:`~lqverify.riccati.stein`: Stein (discrete Lyapunov) equations,
  one factorization per matrix for both ``X = F X F^T + W`` and
  ``X = F^T X F + W``.
* :mod:`~lqverify.riccati.dare`: the DARE with a possibly indefinite
  ``R`` (doubling, QZ fallback, the shared Newton step).
* :mod:`~lqverify.riccati.gare`: the game's GARE ``equ:P_GARE``, ``P*``,
  ``K*``, ``L*`` and the Assumption 1 report.
* :mod:`~lqverify.riccati.best_response`: ``K(L)`` (the inner problem,
  ``equ:Inner_Riccati``) and ``L(K)``, one result type.
"""

from .stein import SteinSolver, solve_stein  # noqa: I001  (no dependence on the rest)
from .dare import RiccatiSolution, dare_residual, newton_step, solve_dare
from .gare import (
    AssumptionReport,
    CrossCheck,
    GameSolution,
    NON_SOLUTION_RESIDUAL,
    assumption_report,
    gare_gains,
    gare_residual,
    solve_gare,
)
from .best_response import (
    BestResponse,
    InnerSolution,
    best_response_K,
    best_response_L,
    inner_riccati_residual,
    solve_inner,
)

__all__ = [
    "SteinSolver",
    "solve_stein",
    "RiccatiSolution",
    "solve_dare",
    "dare_residual",
    "newton_step",
    "gare_residual",
    "gare_gains",
    "AssumptionReport",
    "assumption_report",
    "CrossCheck",
    "GameSolution",
    "solve_gare",
    "BestResponse",
    "InnerSolution",
    "best_response_K",
    "best_response_L",
    "solve_inner",
    "inner_riccati_residual",
    "NON_SOLUTION_RESIDUAL",
]
