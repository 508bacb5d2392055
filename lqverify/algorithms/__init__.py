"""The paper's policy-optimization algorithms.

* :func:`run_inner` -- the inner loop for a fixed ``L`` (``equ:inner_gd``,
  ``equ:inner_natural_gd``, ``equ:inner_gauss_newton``);
* :func:`nested_gradient` -- projected nested-gradient methods
  (``equ:algorithm_nested_L``, ``equ:algorithm_natural_nested_L``,
  ``equ:algorithm_nested_precond_L``);
* :func:`alternating_gradient`, :func:`gradient_descent_ascent` -- the
  Appendix C variants (``alg:AG``, ``alg:GDA``);
* :func:`model_free_inner`, :func:`model_free_nested` -- the model-free
  (zeroth-order) versions (``alg:est_grad_corre``, ``alg:model_free_inner_NPG``,
  ``alg:model_free_outer_NPG``), in :mod:`lqverify.algorithms.model_free`;
* :func:`run` -- any of the three outer methods by name.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from ..game import ZeroSumLQGame
from ..validation import check_choice
from ._steps import UPDATES
from .inner import InnerRun, run_inner
from .model_free import model_free_inner, model_free_nested
from .nested import nested_gradient
from .records import History, RunResult
from .simultaneous import alternating_gradient, gradient_descent_ascent

__all__ = [
    "METHODS",
    "UPDATES",
    "run",
    "run_inner",
    "InnerRun",
    "nested_gradient",
    "alternating_gradient",
    "gradient_descent_ascent",
    "model_free_inner",
    "model_free_nested",
    "History",
    "RunResult",
]

METHODS = ("nested", "alternating", "gda")

_RUNNERS: dict[str, Callable[..., RunResult]] = {
    "nested": nested_gradient,
    "alternating": alternating_gradient,
    "gda": gradient_descent_ascent,
}


def run(game: ZeroSumLQGame, *, method: str = "nested", update: str = "gn",
        **options: Any) -> RunResult:
    """Run ``method`` (``"nested"``, ``"alternating"`` or ``"gda"``) with
    ``update`` (``"pg"``, ``"npg"``, ``"gn"``).

    Parameters
    ----------
    game : ZeroSumLQGame
        The game.
    method : {"nested", "alternating", "gda"}, default "nested"
        The outer algorithm: :func:`nested_gradient`,
        :func:`alternating_gradient` or :func:`gradient_descent_ascent`.
    update : {"pg", "npg", "gn"}, default "gn"
        The update (policy gradient, natural PG, Gauss-Newton).
    **options
        Passed to the chosen function unchanged (step sizes, ``K0``,
        ``L0``, ``seed``, ``tol``, ``max_iter``, ``solution``,
        ``callback``, ...); see its documentation for what it accepts.

    Returns
    -------
    RunResult
        The run's result and history.

    Raises
    ------
    InvalidOptionError
        ``method`` or ``update`` is not one of the values above, or an
        option is out of range (raised by the chosen function).
    TypeError
        An option the chosen function does not take.
    AlgorithmError
        The run cannot start (see the chosen function).
    """
    check_choice("method", method, METHODS)
    check_choice("update", update, UPDATES)
    return _RUNNERS[method](game, update=update, **options)
