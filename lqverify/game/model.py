"""The zero-sum LQ game itself: :class:`ZeroSumLQGame`, validated when
made, immutable, with its python-control round trip and the change of
variables that removes a cross weight."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING, Any

import numpy as np

from .._linalg import symmetrize
from ..errors import InvalidGameError, InvalidOptionError
from ..validation import check_sample_time, exactly_psd, is_positive_definite
from .validate import (
    ALL_MATRIX_KEYS,
    CROSS_KEY,
    DETECT_RTOL,
    MATRIX_KEYS,
    _schur_complement,
    _weights_of_output,
    validate_game,
)

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

__all__ = ["ZeroSumLQGame"]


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
