"""The paper's Section 6 games (``sec:simulations``) and the built-in
names."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ..errors import GameFileError, InvalidGameError
from .model import ZeroSumLQGame

__all__ = ["paper_case", "BUILTIN_GAMES", "builtin_game"]


# ---------------------------------------------------------------------------
# The paper's Section 6 games
# ---------------------------------------------------------------------------

# Section 6 (``sec:simulations``), after Al-Tamimi et al. (2007).
_PAPER_A = [
    [0.956488, 0.0816012, -0.0005],
    [0.0741349, 0.94121, -0.000708383],
    [0.0, 0.0, 0.132655],
]
_PAPER_B = [[-0.00550808], [-0.096], [0.867345]]
_PAPER_C = {
    1: [[0.00951892], [0.0038373], [0.001]],
    2: [[0.00951892], [0.0038373], [0.2]],
}
_PAPER_Q_SCALE = {1: 1.0, 2: 0.01}


def paper_case(n: int) -> ZeroSumLQGame:
    """The game of Case ``n`` (1 or 2) of the paper's Section 6.

    Both have the ``A``, ``B`` of Al-Tamimi et al. (2007), ``Ru = Rv = I``
    and ``Sigma0 = 0.03 I``; Case 1 has ``Q = I`` and Assumption 1 holds,
    Case 2 has ``Q = 0.01 I``, a larger third entry of ``C``, and
    Assumption 1 (ii) fails (``lambda_min(Q - L*^T Rv L*) = -0.0011``).

    Parameters
    ----------
    n : int
        1 or 2.

    Returns
    -------
    ZeroSumLQGame
        Named ``"case1"`` or ``"case2"``.

    Raises
    ------
    InvalidGameError
        If ``n`` is not 1 or 2.
    """
    if n not in _PAPER_C:
        raise InvalidGameError(f"the paper has Case 1 and Case 2; got case {n!r}")
    return ZeroSumLQGame(
        A=_PAPER_A,
        B=_PAPER_B,
        C=_PAPER_C[n],
        Q=_PAPER_Q_SCALE[n] * np.eye(3),
        Ru=np.eye(1),
        Rv=np.eye(1),
        Sigma0=0.03 * np.eye(3),
        name=f"case{n}",
    )


#: Built-in games by name: a factory and a one-line description.
BUILTIN_GAMES: dict[str, tuple[Callable[[], ZeroSumLQGame], str]] = {
    "case1": (
        lambda: paper_case(1),
        "Paper Section 6, Case 1: Q = I; Assumption 1 (i) and (ii) hold",
    ),
    "case2": (
        lambda: paper_case(2),
        "Paper Section 6, Case 2: Q = 0.01 I; Assumption 1 (i) holds, (ii) fails",
    ),
}


def builtin_game(name: str) -> ZeroSumLQGame:
    """The built-in game called ``name`` (see :data:`BUILTIN_GAMES`).

    Parameters
    ----------
    name : str
        ``"case1"`` or ``"case2"``.

    Returns
    -------
    ZeroSumLQGame

    Raises
    ------
    GameFileError
        No built-in game of that name.
    """
    try:
        factory, _ = BUILTIN_GAMES[name]
    except KeyError:
        raise GameFileError(
            f"unknown built-in game {name!r}; the built-ins are "
            f"{', '.join(sorted(BUILTIN_GAMES))}"
        ) from None
    return factory()
