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
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ._linalg import symmetrize
from .errors import GameFileError, InvalidGameError, InvalidOptionError
from .validation import check_sample_time, check_spd, exactly_psd, is_positive_definite

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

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
]

#: Relative tolerance of the detectability test
#: (:meth:`ZeroSumLQGame.undetectable_modes`): an eigenvalue's PBH matrix
#: with a smallest singular value below this times the data's norm counts
#: as rank deficient, and an eigenvalue within it of the unit circle counts
#: as on it.  An eigenvalue of a d x d matrix is computed to about
#: ``eps * cond`` of its eigenvector basis; 1e-8 leaves room for that.
DETECT_RTOL = 1e-8

#: The seven matrices every game has (``Sigma0`` defaults to the identity).
MATRIX_KEYS = ("A", "B", "C", "Q", "Ru", "Rv", "Sigma0")
#: The optional cross weight: held (and written to files) only when given.
CROSS_KEY = "N"
#: Every matrix a game may hold: :data:`MATRIX_KEYS`, then ``N``.
ALL_MATRIX_KEYS = (*MATRIX_KEYS, CROSS_KEY)
REQUIRED_KEYS = ("A", "B", "C", "Q", "Ru", "Rv")
#: Keys a game file may carry besides the matrices.
METADATA_KEYS = ("name", "description", "dt")

def _as_matrix(name: str, value: Any) -> np.ndarray:
    """Convert ``value`` to a read-only 2-D float array or raise naming ``name``.

    A scalar is a ``1 x 1`` matrix; a 1-D array of length 1 too; a 1-D ``B``
    or ``C`` is one input column (``d x 1``), as for ``scipy`` and
    ``control.dare``.  Any other 1-D array is ambiguous and refused.
    """
    if type(value).__name__ in ("StateSpace", "TransferFunction") and hasattr(value, "dt"):
        raise InvalidGameError(
            f"{name} is a python-control {type(value).__name__}; build the game with "
            "ZeroSumLQGame.from_statespace(sys, m1=..., Q=..., Ru=..., Rv=...)")
    if isinstance(value, np.ndarray) and value.dtype.kind in "biuf":
        arr = np.array(value, dtype=float)
    else:
        try:
            arr = np.array(value, dtype=float)
        except (TypeError, ValueError) as exc:
            raise InvalidGameError(
                f"{name} has non-numeric or ragged entries ({exc})"
            ) from None
    if arr.ndim == 0:
        arr = arr.reshape(1, 1)
    elif arr.ndim == 1 and name in ("B", "C"):
        arr = arr.reshape(-1, 1)
    elif arr.ndim == 1 and arr.size == 1:
        arr = arr.reshape(1, 1)
    if arr.ndim != 2:
        extra = (" (a 1-D array is accepted only for B and C, as one input column, or "
                 "with one entry)" if arr.ndim == 1 else "")
        raise InvalidGameError(
            f"{name} must be a 2-D matrix; found an array of shape {arr.shape}{extra}"
        )
    arr.setflags(write=False)
    return arr


def _check_finite(name: str, M: np.ndarray) -> None:
    bad = np.argwhere(~np.isfinite(M))
    if bad.size:
        i, j = (int(k) for k in bad[0])
        raise InvalidGameError(
            f"{name} has a non-finite entry: {name}[{i}, {j}] = {float(M[i, j])!r} "
            f"({len(bad)} non-finite entr{'y' if len(bad) == 1 else 'ies'} in all)"
        )


def _check_shape(name: str, M: np.ndarray, expected: tuple[int, int]) -> None:
    if M.shape != expected:
        raise InvalidGameError(
            f"Incompatible dimensions of {name} matrix; expected {expected} "
            f"but found {M.shape}"
        )


def validate_game(
    A: Any, B: Any, C: Any, Q: Any, Ru: Any, Rv: Any, Sigma0: Any = None, *, N: Any = None
) -> tuple[np.ndarray, ...]:
    """Validate game data and return the matrices as read-only float arrays.

    This is the single validator of the game family: the constructor of
    :class:`ZeroSumLQGame` and every file loader go through it.

    Parameters
    ----------
    A : array_like, shape (d, d)
        State matrix.
    B : array_like, shape (d, m1)
        Player 1's input matrix (a 1-D array is one column).
    C : array_like, shape (d, m2)
        Player 2's input matrix (likewise).
    Q : array_like, shape (d, d)
        Symmetric positive semidefinite.  The paper assumes ``Q > 0``
        (Assumption 1 (ii) implies it); a singular ``Q`` (e.g. ``Q = H^T H``)
        is accepted, and :func:`lqverify.solve_gare` then checks that
        ``(Q, A)`` is detectable.
    Ru : array_like, shape (m1, m1)
        Symmetric positive definite.
    Rv : array_like, shape (m2, m2)
        Symmetric positive definite.
    Sigma0 : array_like, shape (d, d), optional
        ``E[x0 x0^T]``, symmetric positive definite; default the identity.
    N : array_like, shape (d, m1), optional
        Keyword-only.  The cross weight of ``2 x^T N u``; ``None`` (the
        default) is no cross term.  The joint weight
        ``[[Q, N], [N^T, Ru]]`` must be positive semidefinite, that is
        (``Ru > 0``) ``Q - N Ru^{-1} N^T >= 0``; decided on the joint
        weight itself by the test of :func:`lqverify.validation.check_spd`
        (its relative floor), which the rounding of the difference
        ``Q - N Ru^{-1} N^T`` cannot flip.

    Returns
    -------
    tuple of ndarray
        ``(A, B, C, Q, Ru, Rv, Sigma0)``, followed by ``N`` when ``N`` is
        given.

    Raises
    ------
    InvalidGameError
        Naming the offending matrix and what was expected vs found; for
        ``N``, also a joint weight that is not positive semidefinite.
    """
    mats = {
        "A": _as_matrix("A", A),
        "B": _as_matrix("B", B),
        "C": _as_matrix("C", C),
        "Q": _as_matrix("Q", Q),
        "Ru": _as_matrix("Ru", Ru),
        "Rv": _as_matrix("Rv", Rv),
    }
    d = mats["A"].shape[0]
    if d == 0:
        raise InvalidGameError("A must have at least one row (state dimension d >= 1)")
    if mats["A"].shape != (d, d):
        raise InvalidGameError(
            f"Incompatible dimensions of A matrix; expected a square matrix but "
            f"found {mats['A'].shape}"
        )
    m1 = mats["B"].shape[1]
    m2 = mats["C"].shape[1]
    for key, (rows, cols) in {"B": (d, m1), "C": (d, m2)}.items():
        if cols == 0:
            raise InvalidGameError(f"{key} must have at least one column")
        _check_shape(key, mats[key], (rows, cols))
    mats["Sigma0"] = (
        _as_matrix("Sigma0", np.eye(d)) if Sigma0 is None else _as_matrix("Sigma0", Sigma0)
    )
    expected = {"Q": (d, d), "Ru": (m1, m1), "Rv": (m2, m2), "Sigma0": (d, d)}
    for key, shape in expected.items():
        _check_shape(key, mats[key], shape)
    for key in MATRIX_KEYS:
        _check_finite(key, mats[key])
    for key in ("Q", "Ru", "Rv", "Sigma0"):
        check_spd(key, mats[key], psd=(key == "Q"), error=InvalidGameError)
    if N is None:
        return tuple(mats[k] for k in MATRIX_KEYS)
    mats["N"] = _as_matrix("N", N)
    _check_shape("N", mats["N"], (d, m1))
    _check_finite("N", mats["N"])
    _check_joint_weight(mats["Q"], mats["N"], mats["Ru"])
    return tuple(mats[k] for k in ALL_MATRIX_KEYS)


def _schur_complement(Q: np.ndarray, N: np.ndarray, Ru: np.ndarray
                      ) -> tuple[np.ndarray, np.ndarray]:
    """``Ru^{-1} N^T`` and ``Q - N Ru^{-1} N^T`` (symmetrized).

    Through the Cholesky factor ``Ru = Lc Lc^T``: ``N Ru^{-1} N^T = X^T X``
    with ``X = Lc^{-1} N^T``, so the rounding grows with ``cond(Ru)^{1/2}``,
    not ``cond(Ru)``.
    """
    Lc = np.linalg.cholesky(symmetrize(Ru))
    X = np.linalg.solve(Lc, N.T)
    return np.linalg.solve(Lc.T, X), symmetrize(Q) - symmetrize(X.T @ X)


def _check_joint_weight(Q: np.ndarray, N: np.ndarray, Ru: np.ndarray) -> None:
    # The joint matrix itself, not its Schur complement Q - N Ru^-1 N^T, is
    # tested: its eigenvalues are computed to rounding of its own norm (the
    # floor of check_spd), while the Schur complement is a difference whose
    # rounding grows with cond(Ru) and is the whole of it when D12 is square.
    J = np.block([[symmetrize(Q), N], [N.T, symmetrize(Ru)]])
    if not is_positive_definite(J, psd=True):
        lam_J = float(np.linalg.eigvalsh(J)[0])
        lam = float(np.linalg.eigvalsh(_schur_complement(Q, N, Ru)[1])[0])
        raise InvalidGameError(
            "the joint weight [[Q, N], [N^T, Ru]] must be positive semidefinite (the stage cost "
            "x^T Q x + 2 x^T N u + u^T Ru u can be negative otherwise), i.e. Q - N Ru^-1 N^T >= 0; "
            f"found lambda_min(Q - N Ru^-1 N^T) = {lam:.6g} (lambda_min of the joint weight "
            f"{lam_J:.6g}): N is too large for Q and Ru")


def _weights_of_output(d: int, m1: int, *, C1: Any, D12: Any, Q: Any, Ru: Any, N: Any
                       ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(Q, Ru, N) = (C1^T C1, D12^T D12, C1^T D12)`` of the performance
    output ``z = C1 x + D12 u``, with the argument checks of
    :meth:`ZeroSumLQGame.from_statespace`."""
    if C1 is None or D12 is None:
        given, other = ("C1", "D12") if D12 is None else ("D12", "C1")
        raise InvalidGameError(
            f"{given} is given without {other}: the performance output z = C1 x + D12 u needs both")
    clash = [k for k, v in (("Q", Q), ("N", N), ("Ru", Ru)) if v is not None]
    if clash:
        raise InvalidGameError(
            f"give either the weights Q, Ru (and N) or the performance output C1, D12, not both "
            f"(got {', '.join(clash)} with C1, D12): C1, D12 give Q = C1^T C1, N = C1^T D12, "
            "Ru = D12^T D12; for an extra input weight Ru0 append rows [0, Ru0^(1/2)] to [C1, D12]")
    C1_, D12_ = _as_matrix("C1", C1), _as_matrix("D12", D12)
    _check_finite("C1", C1_)
    _check_finite("D12", D12_)
    p = C1_.shape[0]
    _check_shape("C1", C1_, (p, d))
    _check_shape("D12", D12_, (p, m1))
    Ru_ = symmetrize(D12_.T @ D12_)
    if not is_positive_definite(Ru_):
        lam = float(np.linalg.eigvalsh(Ru_)[0])
        raise InvalidGameError(
            f"D12 must have full column rank ({m1}): D12^T D12, player 1's input cost Ru, is "
            f"singular (smallest eigenvalue {lam:.6g}), so some input u is free of cost; add a "
            "row that weights it")
    return exactly_psd(C1_.T @ C1_), Ru_, C1_.T @ D12_


def require_no_cross_term(game: ZeroSumLQGame, what: str) -> None:
    """Refuse a game with a cross weight ``N`` in a computation that does
    not model it, rather than silently ignore ``N``.

    The one guard for every such entry point (policy evaluation, the
    algorithms, the projections, ...).  A zero ``N`` passes.

    Parameters
    ----------
    game : ZeroSumLQGame
        The game.
    what : str
        The computation, named in the message (e.g. ``"policy evaluation"``).

    Raises
    ------
    InvalidGameError
        ``game.has_cross_term``; the message says to solve
        ``game.without_cross_term()`` and map gains back by
        ``K = K~ + Ru^-1 N^T``.

    Examples
    --------
    >>> import numpy as np
    >>> g = ZeroSumLQGame(A=0.5, B=1.0, C=0.1, Q=1.0, Ru=1.0, Rv=10.0, N=0.5)
    >>> require_no_cross_term(g.without_cross_term(), "policy evaluation")
    >>> require_no_cross_term(g, "policy evaluation")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    lqverify.errors.InvalidGameError: policy evaluation needs a game without cross term N; ...
    """
    if game.has_cross_term:
        raise InvalidGameError(
            f"{what} needs a game without cross term N; solve game.without_cross_term() "
            "instead (gains map back by K = K~ + Ru^-1 N')")


@dataclass(frozen=True, eq=False)
class ZeroSumLQGame:
    r"""An immutable, validated zero-sum LQ game.

    Parameters
    ----------
    A : array_like, shape (d, d)
        State matrix.
    B : array_like, shape (d, m1)
        Input matrix of player 1 (the minimizer, ``u = -K x``).
    C : array_like, shape (d, m2)
        Input matrix of player 2 (the maximizer, ``v = -L x``).
    Q : array_like, shape (d, d)
        State cost, symmetric positive semidefinite.  The paper's results
        need ``Q > 0`` (see :attr:`Q_positive_definite`); with a singular
        ``Q`` the GARE is well posed when ``(Q, A)`` is detectable
        (:meth:`undetectable_modes`), and Assumption 1 (ii) cannot hold.
    Ru : array_like, shape (m1, m1)
        Cost of player 1's input, symmetric positive definite.
    Rv : array_like, shape (m2, m2)
        Reward of player 2's input (it enters the cost with a minus sign),
        symmetric positive definite.
    Sigma0 : array_like, shape (d, d), default None
        Initial-state correlation ``E[x0 x0^T]``, symmetric positive
        definite; ``None`` is the identity.
    name : str, default ""
        A label used in reports (not part of equality).
    N : array_like, shape (d, m1), default None
        Cross weight: the stage cost gets ``2 x^T N u``.  ``None`` is no
        cross term and stays ``None`` (files, equality and ``repr`` of such
        a game are those of a game without the field).  The joint weight
        ``[[Q, N], [N^T, Ru]]`` must be positive semidefinite.
        :func:`lqverify.solve_gare` (and :func:`lqverify.riccati.gare_gains`,
        :func:`~lqverify.riccati.gare_residual`,
        :func:`~lqverify.riccati.assumption_report`) model ``N``; the
        computations of costs, gradients, best responses, algorithms and
        projections do not, and raise :class:`InvalidGameError` through
        :func:`require_no_cross_term` (use :meth:`without_cross_term`).
        After the fields that existed before it, so that positional calls
        written before it existed are unchanged.
    dt : float or None, default None
        The sample time of the discrete-time system the game was made from
        (``from_statespace`` keeps ``sys.dt``), positive; ``None`` when
        unspecified.  Metadata, as ``name``: not part of equality; it
        round-trips through game files and :meth:`to_statespace`.  The game
        is discrete-time whatever ``dt`` is: a continuous-time system
        (``dt = 0``) is refused, with the advice to discretize it.

    Examples
    --------
    >>> import numpy as np
    >>> g = ZeroSumLQGame(A=np.eye(2) * 0.9, B=np.eye(2), C=0.1 * np.ones((2, 1)),
    ...                   Q=np.eye(2), Ru=np.eye(2), Rv=np.eye(1))
    >>> (g.d, g.m1, g.m2)
    (2, 2, 1)
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    Q: np.ndarray
    Ru: np.ndarray
    Rv: np.ndarray
    if TYPE_CHECKING:
        Sigma0: np.ndarray  # never None once constructed (__post_init__ puts the identity for None)
    else:
        Sigma0: np.ndarray | None = None
    name: str = field(default="", compare=False)
    N: np.ndarray | None = None
    dt: float | None = field(default=None, compare=False)

    if TYPE_CHECKING:
        # The constructor the dataclass makes, as type checkers should see it: it takes
        # array_like matrices, which __post_init__ turns into the arrays the fields hold.
        def __init__(self, A: ArrayLike, B: ArrayLike, C: ArrayLike, Q: ArrayLike, Ru: ArrayLike,
                     Rv: ArrayLike, Sigma0: ArrayLike | None = None, name: str = "",
                     N: ArrayLike | None = None, dt: float | None = None) -> None: ...

    def __post_init__(self) -> None:
        values = validate_game(self.A, self.B, self.C, self.Q, self.Ru, self.Rv, self.Sigma0,
                               N=self.N)
        # seven values without N, eight with it (N then stays None)
        for key, value in zip(ALL_MATRIX_KEYS, values, strict=False):
            object.__setattr__(self, key, value)
        object.__setattr__(self, "dt", check_sample_time(self.dt))

    @property
    def d(self) -> int:
        """State dimension."""
        return int(self.A.shape[0])

    @property
    def m1(self) -> int:
        """Input dimension of player 1 (the minimizer)."""
        return int(self.B.shape[1])

    @property
    def m2(self) -> int:
        """Input dimension of player 2 (the maximizer)."""
        return int(self.C.shape[1])

    @cached_property
    def Q_positive_definite(self) -> bool:
        """Whether ``Q > 0`` (by :func:`lqverify.validation.is_positive_definite`).

        The paper assumes it; Assumption 1 (ii), ``Q - L*^T Rv L* > 0``,
        implies it, and ``Omega`` (``equ:def_Omega``) is empty without it.
        """
        return is_positive_definite(self.Q)

    def unstabilizable_modes(self, *, players: str = "u") -> np.ndarray:
        r"""The eigenvalues ``lambda`` of ``A`` with ``|lambda| >= 1`` that
        the inputs cannot move: ``(A, B)`` (``players="u"``) or ``(A, [B
        C])`` (``"uv"``) is stabilizable exactly when there are none (PBH:
        ``[A - lambda I, B]`` rank deficient).

        Decided in balanced coordinates (``scipy.linalg.matrix_balance``)
        with unit input columns, as ``sigma_min <= DETECT_RTOL * max(1,
        ||A||)``: the tolerance is relative, and a badly scaled similarity
        must not make a mode look fixed.

        Parameters
        ----------
        players : {"u", "uv"}, default "u"
            Player 1's input alone, or both players' (keyword-only).

        Returns
        -------
        ndarray of complex
            Possibly empty.

        Raises
        ------
        InvalidOptionError
            ``players`` is neither ``"u"`` nor ``"uv"``.

        Examples
        --------
        >>> import numpy as np
        >>> g = ZeroSumLQGame(A=np.diag([1.5, 0.5]), B=[[0.0], [1.0]], C=[[0.1], [0.1]],
        ...                   Q=np.eye(2), Ru=1.0, Rv=10.0)
        >>> g.unstabilizable_modes(), g.unstabilizable_modes(players="uv")
        (array([1.5+0.j]), array([], dtype=complex128))
        """
        from scipy.linalg import matrix_balance

        if players not in ("u", "uv"):
            raise InvalidOptionError(f"players must be 'u' or 'uv'; got {players!r}")
        A, T = matrix_balance(self.A, permute=False)
        B = np.linalg.solve(T, self.B if players == "u" else np.hstack([self.B, self.C]))
        B = B / np.maximum(np.linalg.norm(B, axis=0), np.finfo(float).tiny)
        d = self.d
        scale = max(1.0, float(np.linalg.norm(A, 2)))
        bad = [complex(lam) for lam in np.linalg.eigvals(A) if abs(lam) >= 1.0 - DETECT_RTOL
               and np.linalg.svd(np.hstack([A - lam * np.eye(d), B.astype(complex)]),
                                 compute_uv=False)[-1] <= DETECT_RTOL * scale]
        return np.array(bad, dtype=complex)

    def undetectable_modes(self) -> np.ndarray:
        r"""The eigenvalues ``lambda`` of ``A`` with ``|lambda| >= 1`` that
        ``Q`` does not see: ``(Q, A)`` is detectable exactly when there are
        none (the Popov-Belevitch-Hautus test).

        ``lambda`` is undetectable when ``[A - lambda I; Q]`` is rank
        deficient, decided as ``sigma_min([A - lambda I; Q]) <= DETECT_RTOL *
        max(1, ||A||_2, ||Q||_2)``.  With ``Q > 0`` there are none.

        Returns
        -------
        ndarray of complex
            Possibly empty, sorted by decreasing modulus.

        Examples
        --------
        >>> import numpy as np
        >>> g = ZeroSumLQGame(A=np.diag([1.2, 0.5]), B=np.ones((2, 1)), C=np.ones((2, 1)),
        ...                   Q=np.diag([0.0, 1.0]), Ru=1.0, Rv=10.0)
        >>> g.undetectable_modes()
        array([1.2+0.j])
        """
        if self.Q_positive_definite:
            return np.zeros(0, dtype=complex)
        A, Q, d = self.A, self.Q, self.d
        scale = max(1.0, float(np.linalg.norm(A, 2)), float(np.linalg.norm(Q, 2)))
        bad = []
        for lam in np.linalg.eigvals(A):
            if abs(lam) < 1.0 - DETECT_RTOL:
                continue
            M = np.vstack([A - lam * np.eye(d), Q.astype(complex)])
            if np.linalg.svd(M, compute_uv=False)[-1] <= DETECT_RTOL * scale:
                bad.append(complex(lam))
        return np.array(sorted(bad, key=abs, reverse=True), dtype=complex)

    def matrices(self) -> dict[str, np.ndarray]:
        """The matrices by name: the seven every game has, then ``N`` if
        the game holds one.

        ``ZeroSumLQGame(**g.matrices())`` is ``g`` again (up to the name),
        cross weight included.

        Returns
        -------
        dict of str to ndarray
            ``A, B, C, Q, Ru, Rv, Sigma0`` (read-only arrays), and ``N``
            when it is not ``None``.
        """
        out = {k: getattr(self, k) for k in MATRIX_KEYS}
        if self.N is not None:
            out[CROSS_KEY] = self.N
        return out

    @property
    def has_cross_term(self) -> bool:
        """Whether the stage cost has a cross term: ``N`` is given and not zero.

        A zero ``N`` is no cross term; the computations that refuse a cross
        term (:func:`require_no_cross_term`) accept it.
        """
        return self.N is not None and bool(np.any(self.N != 0.0))

    @cached_property
    def K_offset(self) -> np.ndarray:
        r"""``Ru^{-1} N^T``, shape (m1, d): the gain of the change of variables
        that removes the cross term (zeros when ``N`` is ``None``).

        With ``u = u~ - Ru^{-1} N^T x`` the stage cost becomes
        ``x^T (Q - N Ru^{-1} N^T) x + u~^T Ru u~ - v^T Rv v`` and the dynamics
        ``x+ = (A - B Ru^{-1} N^T) x + B u~ + C v`` (:meth:`without_cross_term`).
        A gain ``K~`` of that game (``u~ = -K~ x``) is
        ``K = K~ + K_offset`` here (``u = -K x``); ``L`` and the cost matrix
        ``P`` are the same in both.

        Returns
        -------
        ndarray, shape (m1, d)
            Read-only.
        """
        if self.N is None:
            out = np.zeros((self.m1, self.d))
        else:
            out = _schur_complement(self.Q, self.N, self.Ru)[0]
        out.setflags(write=False)
        return out

    def without_cross_term(self) -> ZeroSumLQGame:
        r"""The equivalent game without cross term, by the change of variables
        ``u = u~ - Ru^{-1} N^T x``.

        .. math::

            x^T Q x + 2 x^T N u + u^T R^u u
              = x^T \tilde Q x + \tilde u^T R^u \tilde u, \qquad
            x_{t+1} = \tilde A x_t + B \tilde u_t + C v_t,

        with ``A~ = A - B Ru^{-1} N^T`` and ``Q~ = Q - N Ru^{-1} N^T``
        (symmetrized; ``Q~ >= 0`` because the joint weight is).  ``B, C, Ru,
        Rv, Sigma0`` and the name are unchanged.  A gain ``K~`` of the
        returned game maps back as ``K = K~ + Ru^{-1} N^T``
        (:attr:`K_offset`); ``L``, ``P`` and the value are the same.  This is
        the standard reduction of LQ problems with cross-product terms (e.g.
        Anderson & Moore, *Optimal Control: Linear Quadratic Methods*, 1990,
        on cross-product terms).

        The joint weight being positive semidefinite (:func:`validate_game`),
        a negative eigenvalue of the computed ``Q~`` is rounding of the
        difference (with ``D12`` square, ``Q~ = 0`` exactly); such
        eigenvalues are set to zero, so that the returned game validates.

        Returns
        -------
        ZeroSumLQGame
            With ``N`` ``None``; ``self`` itself when ``N`` is ``None``, and
            the same matrices with ``N`` dropped when ``N`` is zero.
        """
        if self.N is None:
            return self
        if not self.has_cross_term:
            return self.replace(N=None)
        K_offset, Q_t = _schur_complement(self.Q, self.N, self.Ru)
        if not is_positive_definite(Q_t, psd=True):
            # The joint weight is PSD (validate_game), so a negative
            # eigenvalue here is rounding of the difference: clip it at 0.
            lam, V = np.linalg.eigh(Q_t)
            Q_t = symmetrize((V * np.maximum(lam, 0.0)) @ V.T)
        # exactly >= 0 as stored, for the certificates of the reduced game
        return self.replace(A=self.A - self.B @ K_offset, Q=exactly_psd(Q_t), N=None)

    @classmethod
    def from_statespace(cls, sys: Any, *, m1: int, Q: Any = None, Ru: Any = None, Rv: Any,
                        N: Any = None, C1: Any = None, D12: Any = None, Sigma0: Any = None,
                        name: str = "") -> ZeroSumLQGame:
        r"""The game of a discrete-time python-control system.

        ``x+ = A x + B_sys w`` with ``w = [u; v]``: the first ``m1`` inputs
        are player 1's (``B = B_sys[:, :m1]``), the rest player 2's
        (``C = B_sys[:, m1:]``).  The system's output (``C_sys``, ``D_sys``)
        does not enter the game.  The cost is given either directly
        (``Q``, ``Ru`` and optionally the cross weight ``N``) or as a
        performance output ``z = C1 x + D12 u`` (the habit of ``hinfsyn``'s
        generalized plant), whose ``|z|^2`` is the stage cost:

        .. math::

            Q = C_1^T C_1, \qquad N = C_1^T D_{12}, \qquad R^u = D_{12}^T D_{12}.

        Parameters
        ----------
        sys : control.StateSpace
            Discrete time (``sys.dt`` is ``True`` or positive).
        m1 : int, keyword-only
            Number of player 1's inputs, ``1 <= m1 < sys.ninputs``.
        Q : array_like or None, default None
            The state cost, as for :class:`ZeroSumLQGame` (keyword-only, as
            are the rest); required unless ``C1, D12`` are given, and
            refused with them.
        Ru : array_like or None, default None
            Player 1's input cost; required unless ``C1, D12`` are given,
            and refused with them (``Ru`` is then ``D12^T D12``; to add a
            weight ``Ru0``, append rows: ``C1 -> [C1; 0]``,
            ``D12 -> [D12; Ru0^{1/2}]``).
        Rv : array_like
            Player 2's input weight (required).
        N : array_like or None, default None
            The cross weight, shape (d, m1) (see :class:`ZeroSumLQGame`);
            refused with ``C1, D12``, which give it.
        C1 : array_like or None, default None
            Shape (p, d): the state part of the performance output.  Given
            together with ``D12``.
        D12 : array_like or None, default None
            Shape (p, m1): player 1's part of the performance output; it
            must have full column rank (``D12^T D12 > 0``).
        Sigma0 : array_like or None, default None
            ``E[x0 x0^T]``; ``None`` is the identity.
        name : str, default ""
            The game's label.

        Returns
        -------
        ZeroSumLQGame
            With ``N`` ``None`` when neither ``N`` nor ``C1, D12`` is given.

        Raises
        ------
        InvalidGameError
            A continuous-time system, no inputs left for player 2, a missing
            or conflicting cost argument, ``C1`` or ``D12`` of the wrong
            shape, non-finite, or ``D12`` without full column rank, or the
            game's own conditions.

        Examples
        --------
        >>> import control, numpy as np
        >>> sys = control.ss(0.9 * np.eye(2), np.eye(2), np.eye(2), 0, dt=True)
        >>> g = ZeroSumLQGame.from_statespace(sys, m1=1, Q=np.eye(2), Ru=1.0, Rv=5.0)
        >>> (g.d, g.m1, g.m2)
        (2, 1, 1)
        >>> h = ZeroSumLQGame.from_statespace(sys, m1=1, C1=[[1.0, 0.0], [0.0, 1.0], [0.0, 0.0]],
        ...                                   D12=[[0.0], [0.5], [1.0]], Rv=5.0)
        >>> h.N.tolist(), h.Ru.tolist()
        ([[0.0], [0.5]], [[1.25]])
        """
        dt = getattr(sys, "dt", None)
        if not hasattr(sys, "A") or not hasattr(sys, "B") or dt is None:
            raise InvalidGameError(f"sys must be a python-control StateSpace; got {type(sys).__name__}")
        if dt is False or dt == 0 or (dt is not True and not dt > 0):
            raise InvalidGameError(
                f"sys is a continuous-time system (dt = {dt!r}); the game is discrete-time: "
                "discretize it first (e.g. control.c2d(sys, Ts))")
        sample_time = None if dt is True else float(dt)
        B_sys = np.asarray(sys.B, dtype=float)
        n_in = B_sys.shape[1]
        if not (isinstance(m1, (int, np.integer)) and 1 <= int(m1) < n_in):
            raise InvalidGameError(
                f"m1 must be an integer with 1 <= m1 < {n_in} (the system's inputs: player 1's "
                f"first, then player 2's); got {m1!r}")
        m1 = int(m1)
        A = np.asarray(sys.A, dtype=float)
        if C1 is not None or D12 is not None:
            Q, Ru, N = _weights_of_output(A.shape[0], m1, C1=C1, D12=D12, Q=Q, Ru=Ru, N=N)
        else:
            missing = [k for k, v in (("Q", Q), ("Ru", Ru)) if v is None]
            if missing:
                raise InvalidGameError(
                    f"from_statespace needs {' and '.join(missing)}: give Q and Ru (and "
                    "optionally N), or the performance output C1, D12 instead")
        return cls(A=A, B=B_sys[:, :m1], C=B_sys[:, m1:], Q=Q, Ru=Ru, Rv=Rv, Sigma0=Sigma0,
                   name=name, N=N, dt=sample_time)

    def to_statespace(self) -> Any:
        """The dynamics as a discrete-time python-control system
        ``ss(A, [B C], I, 0, dt)`` (state output; inputs ``[u; v]``), with
        the game's sample time ``dt`` (``True``, unspecified, when it has
        none).

        The costs are not part of a ``StateSpace``; with
        :meth:`from_statespace` (``m1=self.m1`` and the same ``Q, Ru, Rv,
        N, Sigma0``) the game round-trips exactly.

        Returns
        -------
        control.StateSpace
            With ``dt = self.dt`` (or ``True``), ``m1 + m2`` inputs and ``d``
            outputs.
        """
        import control

        return control.ss(self.A, np.hstack([self.B, self.C]), np.eye(self.d),
                          np.zeros((self.d, self.m1 + self.m2)),
                          dt=True if self.dt is None else self.dt)

    def replace(self, **changes: Any) -> ZeroSumLQGame:
        """A copy with some matrices (or the name) replaced, validated again.

        Parameters
        ----------
        **changes
            New values by field name (``A``, ..., ``Sigma0``, ``name``,
            ``N``; ``N=None`` drops the cross weight).

        Returns
        -------
        ZeroSumLQGame

        Raises
        ------
        InvalidGameError
            The new data fail :func:`validate_game`.
        """
        data: dict[str, Any] = {**self.matrices(), "name": self.name, "dt": self.dt}
        data.update(changes)
        return ZeroSumLQGame(**data)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, ZeroSumLQGame):
            return NotImplemented
        if not all(np.array_equal(getattr(self, k), getattr(other, k)) for k in MATRIX_KEYS):
            return False
        if self.N is None and other.N is None:
            return True
        # A missing N is the zero cross weight: the same game.
        N_self, N_other = (np.zeros((g.d, g.m1)) if g.N is None else g.N for g in (self, other))
        return np.array_equal(N_self, N_other)

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        label = f" {self.name!r}" if self.name else ""
        cross = " with cross weight N" if self.N is not None else ""
        return f"<ZeroSumLQGame{label} d={self.d} m1={self.m1} m2={self.m2}{cross}>"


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


# ---------------------------------------------------------------------------
# JSON I/O
# ---------------------------------------------------------------------------


def _matrix_from_json(key: str, value: Any) -> list[list[float]]:
    """Check that a JSON value is a rectangular list of lists of numbers.

    A number is a ``1 x 1`` matrix (``"Ru": 1.0``); a flat list of numbers is
    one column for ``B`` and ``C`` (one input), and a ``1 x 1`` matrix when it
    has one entry, as in the constructor.
    """
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        value = [[value]]
    elif (isinstance(value, list) and value and
          all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in value)):
        if key in ("B", "C"):
            value = [[x] for x in value]
        elif len(value) == 1:
            value = [value]
        else:
            raise GameFileError(
                f"{key} is a flat list of {len(value)} numbers; write it as a list of rows "
                "(a flat list is accepted only for B and C, as one input column)")
    if not isinstance(value, list) or not value:
        raise GameFileError(f"{key} must be a non-empty list of rows; found {type(value).__name__}")
    rows: list[list[float]] = []
    width = None
    for i, row in enumerate(value):
        if not isinstance(row, list):
            raise GameFileError(
                f"{key} must be a list of rows; row {i} is a {type(row).__name__}"
            )
        if width is None:
            width = len(row)
        elif len(row) != width:
            raise GameFileError(
                f"{key} is ragged: row {i} has {len(row)} entries, expected {width}"
            )
        for j, x in enumerate(row):
            if isinstance(x, bool) or not isinstance(x, (int, float)):
                raise GameFileError(
                    f"{key}[{i}][{j}] is not a number: {json.dumps(x)[:40]}"
                )
        rows.append([float(x) for x in row])
    return rows


def game_from_dict(data: Mapping[str, Any], *, name: str = "") -> ZeroSumLQGame:
    """Build a game from a mapping with keys ``A, B, C, Q, Ru, Rv`` (and
    optionally ``Sigma0``, the cross weight ``N``, ``name``,
    ``description``) holding lists of rows.

    Parameters
    ----------
    data : Mapping
        The parsed JSON object (scalars stand for ``1 x 1`` matrices).
    name : str, default ""
        The label when ``data`` has no ``"name"`` (keyword-only).

    Returns
    -------
    ZeroSumLQGame

    Raises
    ------
    GameFileError
        Missing or unknown keys, non-numeric or ragged entries.
    InvalidGameError
        The matrices fail :func:`validate_game`.
    """
    if not isinstance(data, Mapping):
        raise GameFileError(
            f"a game must be a JSON object with keys {', '.join(REQUIRED_KEYS)}; "
            f"found {type(data).__name__}"
        )
    missing = [k for k in REQUIRED_KEYS if k not in data]
    if missing:
        raise GameFileError(f"the game is missing the key(s) {', '.join(missing)}")
    unknown = sorted(set(data) - set(ALL_MATRIX_KEYS) - set(METADATA_KEYS))
    if unknown:
        raise GameFileError(
            f"unknown key(s) {', '.join(map(repr, unknown))}; a game has "
            f"{', '.join(ALL_MATRIX_KEYS)} (Sigma0 and N optional) and optionally "
            f"{', '.join(METADATA_KEYS)}"
        )
    mats = {k: _matrix_from_json(k, data[k]) for k in ALL_MATRIX_KEYS if k in data}
    label = data.get("name", name)
    if not isinstance(label, str):
        raise GameFileError("name must be a string")
    dt = data.get("dt")
    if dt is not None and (isinstance(dt, bool) or not isinstance(dt, (int, float))):
        raise GameFileError(f"dt (the sample time) must be a number; got {dt!r}")
    return ZeroSumLQGame(**mats, name=label, dt=dt)


def dumps_game(game: ZeroSumLQGame) -> str:
    """The text :func:`save_game` writes: one key per line and one matrix
    row per line (numbers by ``repr``, so they round-trip bit for bit).

    Parameters
    ----------
    game : ZeroSumLQGame
        The game.

    Returns
    -------
    str
        JSON text ending with a newline.

    Examples
    --------
    >>> print(dumps_game(paper_case(1)), end="")  # doctest: +ELLIPSIS
    {
     "A": [[0.956488, 0.0816012, -0.0005],
           [0.0741349, 0.94121, -0.000708383],
           [0.0, 0.0, 0.132655]],
    ...
     "name": "case1"
    }
    """
    data = game_to_dict(game)
    lines = []
    for key, value in data.items():
        head = f" {json.dumps(key)}: "
        if isinstance(value, list):
            rows = [json.dumps(row, allow_nan=False) for row in value]
            lines.append(head + "[" + (",\n" + " " * (len(head) + 1)).join(rows) + "]")
        else:
            lines.append(head + json.dumps(value, allow_nan=False))
    return "{\n" + ",\n".join(lines) + "\n}\n"


def game_to_dict(game: ZeroSumLQGame) -> dict[str, Any]:
    """The JSON-ready mapping of ``game``; floats are written by ``repr``,
    so :func:`game_from_dict` recovers them bit for bit.

    Parameters
    ----------
    game : ZeroSumLQGame
        The game.

    Returns
    -------
    dict
        The seven matrices as lists of rows, then ``"N"`` if the game holds
        a cross weight (a game without one is written as before the key
        existed), ``"dt"`` if it has a sample time and ``"name"`` if it has
        one.
    """
    out: dict[str, Any] = {k: v.tolist() for k, v in game.matrices().items()}
    if game.dt is not None:
        out["dt"] = game.dt
    if game.name:
        out["name"] = game.name
    return out


#: Text formats a game file is sometimes written in, by suffix: named in the
#: message that lqverify reads only JSON.
_OTHER_FORMATS = {".yaml": "YAML", ".yml": "YAML", ".toml": "TOML", ".csv": "CSV",
                  ".txt": "plain-text", ".m": "MATLAB script", ".py": "Python"}


def load_game(spec: str | os.PathLike[str]) -> ZeroSumLQGame:
    """Load a game from a JSON file, or by built-in name (``case1``, ``case2``).

    A string that names a built-in game is taken as that game even if a
    file of the same name exists: write ``./case1`` for the file.

    Parameters
    ----------
    spec : str or path-like
        A built-in name or the path of a JSON game file (the format of
        :func:`save_game`; scalars stand for ``1 x 1`` matrices).

    Returns
    -------
    ZeroSumLQGame
        Named after the file's stem (or the built-in).

    Raises
    ------
    GameFileError
        The file is missing, empty, not JSON (a YAML, TOML, binary ... file
        is named as such: lqverify reads only JSON), or malformed.
    InvalidGameError
        The matrices fail validation.
    """
    if isinstance(spec, str) and spec in BUILTIN_GAMES:
        return builtin_game(spec)
    path = Path(spec)
    if not path.exists():
        raise GameFileError(
            f"no game file {str(path)!r} and no built-in game of that name "
            f"(built-ins: {', '.join(sorted(BUILTIN_GAMES))})"
        )
    if path.is_dir():
        raise GameFileError(f"{str(path)!r} is a directory, not a game file")
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise GameFileError(f"cannot read game file {str(path)!r}: {exc}") from None
    return game_from_bytes(data, origin=str(path), name=path.stem)


def game_from_bytes(data: bytes, *, origin: str, name: str = "") -> ZeroSumLQGame:
    """Build a game from the bytes of a game file, with the messages of
    :func:`load_game` (which reads the file and calls this).  Batches ship
    the bytes to their workers, so that no worker needs the user's files.

    Parameters
    ----------
    data : bytes
        The file's content (UTF-8 JSON).
    origin : str
        The file's path, for messages and for the suffix that names a
        non-JSON format (keyword-only).
    name : str, default ""
        The game's label when the file has no ``"name"`` (keyword-only).

    Returns
    -------
    ZeroSumLQGame

    Raises
    ------
    GameFileError
        Not UTF-8, empty, not JSON (a YAML, TOML ... file is named as such),
        or malformed.
    InvalidGameError
        The matrices fail validation.
    """
    suffix = Path(origin).suffix.lower()
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        raise GameFileError(
            f"{origin!r} is not a JSON game file (it is not UTF-8 text): lqverify reads only "
            "JSON game files; for .npz, .mat or other formats load the arrays yourself and pass "
            "them to ZeroSumLQGame(A=..., B=..., ...), then save_game() writes the JSON") from None
    if not text.strip():
        raise GameFileError(f"game file {origin!r} is empty")
    try:
        obj = json.loads(text)
    except json.JSONDecodeError as exc:
        other = _OTHER_FORMATS.get(suffix)
        looks_other = suffix != ".json" and not text.lstrip().startswith(("{", "["))
        if other is not None or looks_other:
            kind = f"a {other} file" if other else "not JSON"
            raise GameFileError(
                f"{origin!r} is {kind}: lqverify reads only JSON game files (an object "
                'with keys "A", "B", "C", "Q", "Ru", "Rv"); load the matrices yourself, pass '
                "them to ZeroSumLQGame(A=..., B=..., ...) and save_game() writes the JSON"
            ) from None
        raise GameFileError(
            f"game file {origin!r} is not valid JSON: {exc.msg} at line "
            f"{exc.lineno} column {exc.colno}"
        ) from None
    return game_from_dict(obj, name=name)


def save_game(
    game: ZeroSumLQGame, path: str | os.PathLike[str], *, overwrite: bool = False
) -> Path:
    """Write ``game`` as JSON to ``path``.

    Refuses to replace an existing file unless ``overwrite=True``.

    Parameters
    ----------
    game : ZeroSumLQGame
        The game.
    path : str or os.PathLike
        The file to write; its folder must exist.
    overwrite : bool, default False
        Replace an existing file (keyword-only).

    Returns
    -------
    pathlib.Path
        ``path``.

    Raises
    ------
    FileExistsError
        If ``path`` exists and ``overwrite`` is false.
    FileNotFoundError
        If the folder of ``path`` does not exist (none is created).
    """
    path = Path(path)
    if path.exists() and not overwrite:
        raise FileExistsError(f"{str(path)!r} exists; pass overwrite=True to replace it")
    if not path.parent.is_dir():
        raise FileNotFoundError(f"cannot write {str(path)!r}: directory {str(path.parent)!r} "
                                "does not exist (save_game creates no folders)")
    path.write_text(dumps_game(game), encoding="utf-8")
    return path

