r"""The checks every other module uses: gains per player, definiteness,
keyword options, and the margin of ``Omega``.

One place for each decision, so that the same input gets the same verdict
(and the same message) whichever function it was given to:

* :func:`validate_gain`: a gain of one player (``K``: ``(m1, d)``, ``L``:
  ``(m2, d)``), shape and finiteness; :func:`lqverify.policy.validate_policy`
  checks a pair with it.
* :func:`check_spd` / :func:`is_positive_definite`: the one definiteness
  test (symmetric to a relative tolerance, smallest eigenvalue above
  ``PD_ULPS * n * spacing(||M||_2)``, below which rounding alone could flip
  the sign); ``psd=True`` for the semidefinite version.
* :func:`check_int`, :func:`check_real`, :func:`check_choice`,
  :func:`check_bool`: keyword options, one message style
  (``"NAME must be ...; got VALUE"``).
* :func:`Q_L` and :func:`omega_margin`: ``Q - L^T Rv L`` computed one way
  (``Q - L^T (Rv L)``), so that ``L = 0`` gives exactly ``Q`` and every
  caller that compares a margin with ``zeta`` sees the same number
  (``equ:def_Omega``).

This module imports nothing else of lqverify but its errors and
:mod:`lqverify._linalg`; a game is used only through its attributes.
"""

from __future__ import annotations

import numbers
from typing import TYPE_CHECKING, Any

import numpy as np

from ._linalg import min_eig, symmetrize, symmetry_defect
from .errors import InvalidOptionError, InvalidPolicyError, LQVerifyError

if TYPE_CHECKING:  # pragma: no cover
    from .game import ZeroSumLQGame

__all__ = [
    "PD_ULPS",
    "validate_gain",
    "check_spd",
    "is_positive_definite",
    "exactly_psd",
    "check_int",
    "check_real",
    "check_choice",
    "check_bool",
    "check_sample_time",
    "Q_L",
    "omega_margin",
]

#: A symmetric matrix counts as positive definite when its smallest
#: eigenvalue exceeds this many multiples of ``spacing(||M||_2)`` times its
#: order: below that, rounding alone could flip the sign.  For ``psd=True``
#: the same number, negated, is the most negative eigenvalue allowed.
PD_ULPS = 10.0

PLAYERS = {"K": "m1", "L": "m2"}


def validate_gain(game: ZeroSumLQGame, G: Any, player: str) -> np.ndarray:
    """Check one player's gain against ``game`` and return it as a float array.

    Parameters
    ----------
    game : ZeroSumLQGame
        The game (its ``d``, ``m1``, ``m2``).
    G : array_like
        ``K`` (player 1, ``u = -K x``, shape ``(m1, d)``) or ``L`` (player 2,
        ``v = -L x``, shape ``(m2, d)``).  A flat length-``d`` vector is
        accepted when the player has one input.
    player : {"K", "L"}
        Whose gain ``G`` is; also the name used in messages.

    Returns
    -------
    ndarray
        ``G`` as a new float array of the player's shape.

    Raises
    ------
    InvalidPolicyError
        Non-numeric or ragged entries, the wrong shape (expected vs found),
        or a non-finite entry.
    InvalidOptionError
        ``player`` is not ``"K"`` or ``"L"``.
    """
    if player not in PLAYERS:
        raise InvalidOptionError(f"player must be 'K' or 'L'; got {player!r}")
    shape = (int(getattr(game, PLAYERS[player])), int(game.d))
    try:
        M = np.array(G, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidPolicyError(f"{player} has non-numeric or ragged entries ({exc})") from None
    if M.ndim == 1 and shape[0] == 1 and M.shape[0] == shape[1]:
        M = M.reshape(shape)  # a single row given flat, as for m = 1
    if M.shape != shape:
        raise InvalidPolicyError(
            f"Incompatible dimensions of {player} matrix; expected {shape} but found {M.shape}"
        )
    if not np.all(np.isfinite(M)):
        i, j = (int(k) for k in np.argwhere(~np.isfinite(M))[0])
        raise InvalidPolicyError(
            f"{player} has a non-finite entry: {player}[{i}, {j}] = {float(M[i, j])!r}")
    return M


def _definiteness_floor(eig: np.ndarray) -> float:
    # ||M||_2 = max |lambda_i| of the symmetric M: read off the eigenvalues.
    norm2 = max(-float(eig[0]), float(eig[-1]), 0.0)
    return PD_ULPS * len(eig) * float(np.spacing(norm2))


def is_positive_definite(M: np.ndarray, *, psd: bool = False) -> bool:
    """Whether the symmetric part of ``M`` is positive (semi)definite, by the
    test of :func:`check_spd` (without its symmetry check).

    Parameters
    ----------
    M : ndarray, shape (n, n)
        The matrix (its symmetric part is tested).
    psd : bool, default False
        Test ``M >= 0`` instead of ``M > 0`` (keyword-only).

    Returns
    -------
    bool
    """
    eig = np.linalg.eigvalsh(symmetrize(np.asarray(M, dtype=float)))
    if eig.size == 0:
        return True
    floor = _definiteness_floor(eig)
    return bool(eig[0] >= -floor) if psd else bool(eig[0] > floor)


def exactly_psd(M: np.ndarray) -> np.ndarray:
    """A weight computed as a product (``Q = C1^T C1``, ``Q - N Ru^-1 N^T``)
    made exactly positive semidefinite as the binary64 matrix it is stored
    as: ``M`` itself when its exact rational value is ``>= 0``, else ``M +
    delta I`` with the smallest ``delta = 4^k spacing(||M||_2)`` (at most
    the rounding floor of :func:`is_positive_definite`) that makes it so.

    A rank-deficient product rounded to binary64 is indefinite in exact
    arithmetic about half the time, by a few ulps; the certificates decide
    ``Q >= 0`` exactly, so the weight they are given must be.  The shift is
    within the rounding error of forming the product.  ``M`` is returned
    unchanged (symmetrized) when no shift up to the floor suffices (then it
    is not a rounded semidefinite matrix, and the validators say so).

    Parameters
    ----------
    M : ndarray, shape (n, n)
        Symmetric (its symmetric part is used).

    Returns
    -------
    ndarray
    """
    from .certificates import exact
    from .certificates._refine import to_exact

    M = symmetrize(np.asarray(M, dtype=float))
    if M.size == 0 or exact.definiteness(to_exact(M), "psd").holds:
        return M
    eig = np.linalg.eigvalsh(M)
    norm2 = max(-float(eig[0]), float(eig[-1]), float(np.finfo(float).tiny))
    delta, floor = float(np.spacing(norm2)), 4 * _definiteness_floor(eig)
    while delta <= floor:
        shifted = M + delta * np.eye(M.shape[0])
        if exact.definiteness(to_exact(shifted), "psd").holds:
            return shifted
        delta *= 4
    return M


def check_spd(name: str, M: np.ndarray, *, psd: bool = False,
              error: type[LQVerifyError] = InvalidOptionError) -> np.ndarray:
    """Check that ``M`` is symmetric and positive (semi)definite.

    Parameters
    ----------
    name : str
        The matrix's name in the message.
    M : ndarray, shape (n, n)
        A finite square matrix.
    psd : bool, default False
        Keyword-only.  Accept ``M >= 0`` (smallest eigenvalue ``>= -floor``) instead of
        requiring ``M > 0`` (``> floor``); ``floor = PD_ULPS * n *
        spacing(||M||_2)``.
    error : type, default InvalidOptionError
        Keyword-only.  The exception class to raise (an :class:`~lqverify.errors.LQVerifyError`
        subclass); game data raise :class:`~lqverify.errors.InvalidGameError`.

    Returns
    -------
    ndarray
        ``(M + M^T) / 2``.

    Raises
    ------
    InvalidOptionError
        (or ``error``) ``M`` is not symmetric to the relative tolerance of
        :func:`lqverify._linalg.symmetry_defect` (``SYMMETRY_ULPS`` spacings of
        ``||M||_1``), or not positive (semi)definite;
        the message gives the defect or the smallest eigenvalue.
    """
    defect, allowed = symmetry_defect(M)
    if defect > allowed:
        raise error(
            f"{name} is not symmetric: ||{name} - {name}^T||_1 = {defect:.3g} "
            f"exceeds the relative tolerance {allowed:.3g}"
        )
    S = symmetrize(M)
    eig = np.linalg.eigvalsh(S)
    floor = _definiteness_floor(eig)
    if psd and not eig[0] >= -floor:
        raise error(f"{name} must be positive semidefinite; its smallest eigenvalue is "
                    f"{float(eig[0]):.6g}")
    if not psd and not eig[0] > floor:
        raise error(f"{name} must be positive definite; its smallest eigenvalue is "
                    f"{float(eig[0]):.6g}")
    return S


def check_int(name: str, value: Any, *, low: int = 1, high: int | None = None) -> int:
    """Check an integer option (``bool`` is refused; numpy integers are fine).

    Parameters
    ----------
    name : str
        The option's name in the message.
    value : object
        What the caller gave.
    low : int, default 1
        Inclusive lower bound (keyword-only).
    high : int or None, default None
        Inclusive upper bound (keyword-only); ``None``: none.

    Returns
    -------
    int

    Raises
    ------
    InvalidOptionError
        ``value`` is not an integer in ``[low, high]``.
    """
    if isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_)):
        if value >= low and (high is None or value <= high):
            return int(value)
    if high is not None:
        what = f"an integer from {low} to {high}"
    else:
        what = "a positive integer" if low == 1 else f"an integer >= {low}"
    raise InvalidOptionError(f"{name} must be {what}; got {value!r}")


def check_sample_time(dt: Any) -> float | None:
    """A game's sample time: ``None`` (unspecified) or a finite ``dt > 0``.

    Parameters
    ----------
    dt : float or None
        The sample time.

    Returns
    -------
    float or None

    Raises
    ------
    InvalidGameError
        ``dt = 0`` (a continuous-time system: the message says to discretize
        it), a negative, non-finite or non-numeric ``dt``.

    Examples
    --------
    >>> check_sample_time(0.01), check_sample_time(None)
    (0.01, None)
    """
    from .errors import InvalidGameError

    if dt is None:
        return None
    # (ignore: numpy's stubs accept no numbers.Real, an ABC that static typing cannot relate to float)
    if (isinstance(dt, bool) or not isinstance(dt, numbers.Real)
            or not np.isfinite(dt)):  # type: ignore[call-overload]
        raise InvalidGameError(f"dt (the sample time) must be a finite number > 0; got {dt!r}")
    if dt == 0:
        raise InvalidGameError(
            "dt = 0: the matrices are those of a continuous-time system, and the game is "
            "discrete-time (x+ = A x + B u + C v); discretize it first, e.g. control.c2d(sys, "
            "Ts), and write the discrete matrices with their dt = Ts")
    if dt < 0:
        raise InvalidGameError(f"dt (the sample time) must be > 0; got {dt!r}")
    return float(dt)


def check_real(name: str, value: Any, *, gt: float | None = None, ge: float | None = None,
               lt: float | None = None, le: float | None = None,
               allow_none: bool = False) -> float | None:
    """Check a finite real option against optional strict/inclusive bounds.

    Parameters
    ----------
    name : str
        The option's name in the message.
    value : object
        What the caller gave (``bool`` is refused).
    gt : float or None, default None
        Require ``value > gt`` (keyword-only, as are the next four).
    ge : float or None, default None
        Require ``value >= ge``.
    lt : float or None, default None
        Require ``value < lt``.
    le : float or None, default None
        Require ``value <= le``.
    allow_none : bool, default False
        Pass ``None`` through (an option whose default is computed).

    Returns
    -------
    float or None

    Raises
    ------
    InvalidOptionError
        ``value`` is not a finite real number within the bounds.
    """
    if value is None and allow_none:
        return None
    ok = (isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))
          and bool(np.isfinite(value)))  # type: ignore[call-overload]  # (as in check_sample_time)
    if ok:
        x = float(value)
        ok = ((gt is None or x > gt) and (ge is None or x >= ge)
              and (lt is None or x < lt) and (le is None or x <= le))
    if not ok:
        bounds = [f"{op} {b:g}" for op, b in ((">", gt), (">=", ge), ("<", lt), ("<=", le))
                  if b is not None]
        what = "a finite number" + (" " + " and ".join(bounds) if bounds else "")
        raise InvalidOptionError(f"{name} must be {what}; got {value!r}")
    return float(value)


def check_choice(name: str, value: Any, choices: tuple[str, ...]) -> str:
    """Check that ``value`` is one of ``choices``.

    Parameters
    ----------
    name : str
        The option's name in the message.
    value : object
        What the caller gave.
    choices : tuple of str
        The valid values, listed in the message.

    Returns
    -------
    str
        ``value``.

    Raises
    ------
    InvalidOptionError
        ``value`` is not one of ``choices``.
    """
    if not isinstance(value, str) or value not in choices:
        raise InvalidOptionError(
            f"{name} must be one of {', '.join(map(repr, choices))}; got {value!r}"
        )
    return value


def check_bool(name: str, value: Any) -> bool:
    """Check a flag (only ``True`` or ``False``, not a truthy object).

    Parameters
    ----------
    name : str
        The option's name in the message.
    value : object
        What the caller gave.

    Returns
    -------
    bool

    Raises
    ------
    InvalidOptionError
        ``value`` is not a ``bool``.
    """
    if not isinstance(value, (bool, np.bool_)):
        raise InvalidOptionError(f"{name} must be True or False; got {value!r}")
    return bool(value)


def Q_L(game: ZeroSumLQGame, L: np.ndarray) -> np.ndarray:
    r"""``Q - L^T Rv L`` (the paper's ``Q~_L``), symmetrized, computed as
    ``Q - L^T (Rv L)``: the one grouping every module uses.

    Parameters
    ----------
    game : ZeroSumLQGame
        The game (its ``Q`` and ``Rv``).
    L : ndarray, shape (m2, d)
        A validated gain of player 2 (see :func:`validate_gain`).

    Returns
    -------
    ndarray, shape (d, d)
    """
    return Q_L_of(game.Q, game.Rv, L)


def Q_L_of(Q: np.ndarray, Rv: np.ndarray, L: np.ndarray) -> np.ndarray:
    """:func:`Q_L` from the matrices (for loops that hold them already):
    ``symmetrize(Q - L^T (Rv L))``."""
    return symmetrize(Q - L.T @ (Rv @ L))


def margin_of(Q: np.ndarray, Rv: np.ndarray, L: np.ndarray, zeta: float = 0.0) -> float:
    """:func:`omega_margin` from the matrices and a validated ``L``."""
    return min_eig(Q_L_of(Q, Rv, L)) - float(zeta)


def omega_margin(game: ZeroSumLQGame, L: Any, zeta: float = 0.0) -> float:
    r"""``lambda_min(Q - L^T Rv L) - zeta``: nonnegative exactly when
    ``L`` is in ``Omega`` (``equ:def_Omega``); with ``zeta = 0``, positive
    exactly when ``L`` is in ``Omega_underline`` (Assumption 1 (ii) at
    ``L = L*``).

    ``L = 0`` gives exactly ``lambda_min(Q) - zeta`` (``Q - 0`` is ``Q`` bit
    for bit), the number the projections compare ``zeta`` with, so ``0`` is
    always in ``Omega`` when ``zeta <= lambda_min(Q)``.

    Parameters
    ----------
    game : ZeroSumLQGame
        The game (its ``Q`` and ``Rv``).
    L : array_like, shape (m2, d)
        Player 2's gain.
    zeta : float, default 0.0
        The margin of ``Omega``; 0 for ``Omega_underline`` (not
        range-checked).

    Returns
    -------
    float

    Raises
    ------
    InvalidPolicyError
        ``L`` has the wrong shape or a non-finite entry.

    Examples
    --------
    >>> from lqverify import paper_case
    >>> g = paper_case(1)                   # Q = I, Rv = 1
    >>> round(omega_margin(g, [[0.6, 0.0, 0.0]], 0.5), 12)
    0.14
    """
    return margin_of(game.Q, game.Rv, validate_gain(game, L, "L"), zeta)
