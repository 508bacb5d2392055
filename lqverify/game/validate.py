"""The game's data checked: one validator (:func:`validate_game`), the
constants of the format, the cross weight's joint weight and the guard of
the computations that do not model it."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from .._linalg import symmetrize
from ..errors import InvalidGameError
from ..validation import check_spd, exactly_psd, is_positive_definite

if TYPE_CHECKING:
    from .model import ZeroSumLQGame

__all__ = ["validate_game", "require_no_cross_term", "DETECT_RTOL", "MATRIX_KEYS", "CROSS_KEY",
           "ALL_MATRIX_KEYS", "REQUIRED_KEYS", "METADATA_KEYS"]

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
    >>> from lqverify import ZeroSumLQGame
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
