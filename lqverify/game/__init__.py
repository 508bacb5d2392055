r"""The zero-sum LQ game, its validation, JSON file I/O and the paper's cases.

The game (paper, Section 2, ``equ:minimax_def``) is

.. math::

    x_{t+1} = A x_t + B u_t + C v_t, \qquad
    \inf_{u}\sup_{v}\; \mathbb{E}_{x_0}\sum_{t\ge 0}
        x_t^T Q x_t + u_t^T R^u u_t - v_t^T R^v v_t,

with ``x in R^d``, ``u in R^{m1}`` (player 1, the minimizer) and
``v in R^{m2}`` (player 2, the maximizer).  ``Sigma0 = E[x0 x0^T]`` enters
only through the cost ``C(K, L) = tr(P_{K,L} Sigma0)``.

A game may also carry a cross weight ``N`` (shape ``(d, m1)``), the stage
cost then being ``x^T Q x + 2 x^T N u + u^T R^u u - v^T R^v v``, as a
performance output ``z = C1 x + D12 u`` gives it (``Q = C1^T C1``,
``N = C1^T D12``, ``Ru = D12^T D12``; see
:meth:`ZeroSumLQGame.from_statespace`).  The change of variables
``u = u~ - Ru^{-1} N^T x`` removes it exactly
(:meth:`ZeroSumLQGame.without_cross_term`); :func:`lqverify.solve_gare`
solves such a game that way, and every other computation refuses it
through :func:`require_no_cross_term` rather than ignore ``N``.

Every game goes through one validator, :func:`validate_game`, called by the
constructor, so a :class:`ZeroSumLQGame` that exists is well formed.

Modules: :mod:`.validate` (the validator and the format's constants),
:mod:`.model` (:class:`ZeroSumLQGame`), :mod:`.cases` (the paper's games),
:mod:`.io` (game files).
"""

from .cases import BUILTIN_GAMES, builtin_game, paper_case
from .io import dumps_game, game_from_bytes, game_from_dict, game_to_dict, load_game, save_game
from .model import ZeroSumLQGame
from .validate import (
    ALL_MATRIX_KEYS,
    CROSS_KEY,
    DETECT_RTOL,
    MATRIX_KEYS,
    METADATA_KEYS,
    REQUIRED_KEYS,
    require_no_cross_term,
    validate_game,
)

__all__ = [
    "ZeroSumLQGame",
    "validate_game",
    "require_no_cross_term",
    "paper_case",
    "BUILTIN_GAMES",
    "builtin_game",
    "load_game",
    "save_game",
    "game_from_dict",
    "game_from_bytes",
    "game_to_dict",
    "dumps_game",
    "DETECT_RTOL",
    "MATRIX_KEYS",
    "CROSS_KEY",
    "ALL_MATRIX_KEYS",
    "REQUIRED_KEYS",
    "METADATA_KEYS",
]
