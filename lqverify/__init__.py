"""lqverify: solve, run policy optimization on, and verify zero-sum LQ games.

Implements Zhang, Yang & Başar, *Policy Optimization Provably Converges to
Nash Equilibria in Zero-Sum Linear Quadratic Games* (NeurIPS 2019).
"""

from .errors import (
    AlgorithmError,
    AssumptionError,
    GameFileError,
    InnerProblemError,
    InvalidGameError,
    InvalidOptionError,
    InvalidPolicyError,
    LQVerifyError,
    NoStabilizingSolutionError,
    NotCertifiedError,
    NotStabilizingError,
    ProjectionError,
)
from .game import ZeroSumLQGame, load_game, paper_case, save_game
from .policy import (
    PolicyEvaluation,
    closed_loop,
    cost,
    evaluate,
    is_stabilizing,
)
from .riccati import GameSolution, InnerSolution, solve_gare, solve_inner

__version__ = "0.1.0"

__all__ = [
    "__version__",
    "ZeroSumLQGame",
    "load_game",
    "save_game",
    "paper_case",
    "PolicyEvaluation",
    "closed_loop",
    "cost",
    "evaluate",
    "is_stabilizing",
    "GameSolution",
    "InnerSolution",
    "solve_gare",
    "solve_inner",
    "LQVerifyError",
    "InvalidGameError",
    "GameFileError",
    "InvalidPolicyError",
    "InvalidOptionError",
    "NotStabilizingError",
    "NoStabilizingSolutionError",
    "InnerProblemError",
    "AssumptionError",
    "ProjectionError",
    "AlgorithmError",
    "NotCertifiedError",
]

#: Entry points used throughout the docs, imported on first use so that
#: ``import lqverify`` (and ``lqverify solve``) stays light: cvxpy, the
#: algorithms and FLINT load only when asked for.
_LAZY = {
    "project": ("lqverify.projections", "project"),
    "run": ("lqverify.algorithms", "run"),
    "verify": ("lqverify.certificates", "verify"),
    "attenuation": ("lqverify.robust", "attenuation"),
}
__all__ += list(_LAZY)


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        module, attr = _LAZY[name]
        value = getattr(importlib.import_module(module), attr)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'lqverify' has no attribute {name!r}")
