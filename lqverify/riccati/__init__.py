"""Every Riccati equation of the game, in one package (the Stein equations
they and policy evaluation solve are :mod:`lqverify.stein`).

* :mod:`~lqverify.riccati.dare`: the DARE with a possibly indefinite
  ``R`` (doubling, QZ fallback, the shared Newton step).
* :mod:`~lqverify.riccati.gare`: the game's GARE ``equ:P_GARE``, ``P*``,
  ``K*``, ``L*``;
* :mod:`~lqverify.riccati.assumption`: the Assumption 1 report at a
  solution.
* :mod:`~lqverify.riccati.best_response`: ``K(L)`` (the inner problem,
  ``equ:Inner_Riccati``) and ``L(K)``, one result type.
"""

from ..stein import SteinSolver, solve_stein
from . import best_response, dare, gare  # noqa: F401 - the submodules, as attributes
from .best_response import *  # noqa: F401,F403
from .dare import RiccatiSolution, dare_residual, newton_step, solve_dare
from .gare import *  # noqa: F401,F403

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
