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

from . import best_response, dare, gare, stein  # noqa: F401 - the submodules, as attributes
from .best_response import *  # noqa: F401,F403
from .dare import RiccatiSolution, dare_residual, newton_step, solve_dare
from .gare import *  # noqa: F401,F403
from .stein import SteinSolver, solve_stein

__all__ = [
    "SteinSolver",
    "solve_stein",
    "RiccatiSolution",
    "solve_dare",
    "dare_residual",
    "newton_step",
    *gare.__all__,
    *best_response.__all__,
]
