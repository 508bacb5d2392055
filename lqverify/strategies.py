"""Hypothesis strategies for zero-sum LQ games, policies and the sets of
the paper -- for lqverify's own property tests and for yours.

Every strategy builds a valid object directly (no ``assume`` filtering):
the raw numbers are bounded floats drawn by hypothesis on a grid of spacing
``2^-20`` (so failures shrink, and no entry is a stray ``1e-300``), and a
deterministic construction turns them into an object with the promised
property.  All options are keyword-only and checked.

================================  ==================================================
strategy                          guarantee
================================  ==================================================
:func:`spd_matrices`              symmetric, eigenvalues in ``[scale/cond, scale]``
:func:`games`                     Assumption 1 holds with the requested margins
:func:`games_failing_ii`          Assumption 1 (i) holds, (ii) fails
:func:`stabilizing_pairs`         ``rho(A - B K - C L) <= max_rho < 1``
:func:`omega_members`             ``Q - L^T Rv L >= zeta I`` (``L`` in ``Omega``)
:func:`omega_underline_members`   ``Q - L^T Rv L > 0`` (``L`` in ``Omega_``)
================================  ==================================================

Example
-------
>>> from hypothesis import given, settings
>>> from lqverify.strategies import games
>>> @settings(max_examples=3, deadline=None)
... @given(games(d=2))
... def test_value_is_positive(pair):
...     game, sol = pair
...     assert sol.value > 0
>>> test_value_is_positive()
"""

from __future__ import annotations

from typing import Any, TypeGuard

import numpy as np
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from ._linalg import min_eig
from .errors import InvalidOptionError, NoStabilizingSolutionError
from .game import ZeroSumLQGame, paper_case
from .generators import (
    halve_until_stabilizing,
    scale_into_omega,
    shrink_C_until_assumption_1,
    spd_from_spectrum,
)
from .riccati import GameSolution, solve_gare
from .validation import check_int, check_real

__all__ = [
    "grid_arrays",
    "spd_matrices",
    "games",
    "games_failing_ii",
    "stabilizing_pairs",
    "omega_members",
    "omega_underline_members",
]

#: Raw entries are drawn from [-BOUND, BOUND] (then scaled) ...
BOUND = 1.0
#: ... on a grid of spacing 2^-GRID_BITS.  Unrestricted floats let
#: hypothesis draw entries like 1e-274 beside 1, and cancellations like
#: 1.1e-16 = 1 + (-1 + 2^-53); on such data scipy's Riccati solvers return
#: non-solutions (the solvers now refuse them, see lqverify.riccati), and the
#: draw tests float64 scaling rather than the paper.  On the grid every
#: nonzero raw entry is at least 2^-20 ~ 1e-6 in magnitude, and it still
#: shrinks (towards 0 and small multiples of the spacing).
GRID_BITS = 20


def _entries(shape: tuple[int, ...]) -> st.SearchStrategy[np.ndarray]:
    n = 2**GRID_BITS
    k = int(BOUND * n)
    return hnp.arrays(np.float64, shape,
                      elements=st.integers(-k, k).map(lambda i: i / n))


def grid_arrays(shape: int | tuple[int, ...], *, bound: float = 1.0
                ) -> st.SearchStrategy[np.ndarray]:
    """Float arrays of ``shape`` with entries in ``[-bound, bound]`` on the grid
    of spacing ``bound 2^-GRID_BITS``: the raw draws of every strategy here.

    Use it for directions, probes and perturbations in your own tests instead
    of ``hypothesis.extra.numpy.arrays`` with unrestricted floats, which draws
    subnormals such as ``2.2e-313`` (products of those lose all relative
    precision, and a check with a relative tolerance fails on rounding, not on
    the property under test).  Every nonzero entry has magnitude at least
    ``bound 2^-20``; draws shrink towards zero.

    Parameters
    ----------
    shape : int or tuple of int
        The array shape (non-negative integers).
    bound : float, default 1.0
        The largest magnitude of an entry, finite and ``> 0``.

    Returns
    -------
    SearchStrategy of ndarray
        The float64 arrays.

    Raises
    ------
    InvalidOptionError
        ``shape`` has a negative or non-integer entry, or ``bound`` is not
        a finite number ``> 0``.
    """
    shape = (shape,) if isinstance(shape, int) else tuple(shape)
    if not all(isinstance(n, int) and n >= 0 for n in shape):
        raise InvalidOptionError(f"shape must be a tuple of non-negative integers; got {shape!r}")
    if not (isinstance(bound, (int, float)) and np.isfinite(bound) and bound > 0):
        raise InvalidOptionError(f"bound must be a finite number > 0; got {bound!r}")
    return _entries(shape).map(lambda a: a * float(bound)) if bound != 1.0 else _entries(shape)


def _dim(name: str, value: int | st.SearchStrategy[int]) -> st.SearchStrategy[int]:
    if isinstance(value, st.SearchStrategy):
        return value
    if not (isinstance(value, int) and not isinstance(value, bool) and 1 <= value <= 60):
        raise InvalidOptionError(f"{name} must be an integer in [1, 60] or a strategy; got {value!r}")
    return st.just(value)


def _check_P_bound(max_P_norm: float) -> None:
    if not (isinstance(max_P_norm, (int, float)) and max_P_norm == np.inf):
        check_real("max_P_norm", max_P_norm, ge=2.0)


def _orthogonal(raw: np.ndarray) -> np.ndarray:
    """An orthogonal matrix from raw entries: the Q factor of ``raw + 2 I``
    (any square matrix has one; the shift keeps the all-zero draw, to which
    hypothesis shrinks, from giving a degenerate factorization)."""
    n = raw.shape[0]
    Qm, R = np.linalg.qr(raw + 2.0 * np.eye(n))
    signs = np.sign(np.diag(R))
    signs[signs == 0] = 1.0
    return Qm * signs


@st.composite
def _spd(draw: Any, n: int, cond: float, scale: float) -> np.ndarray:
    U = _orthogonal(draw(_entries((n, n))))
    t = draw(hnp.arrays(np.float64, (n,), elements=st.floats(0.0, 1.0)))
    return spd_from_spectrum(U, t, cond=cond, scale=scale)


def spd_matrices(n: int, *, cond: float = 10.0, scale: float = 1.0) -> st.SearchStrategy[np.ndarray]:
    """Symmetric positive definite ``(n, n)`` matrices ``U diag(s) U^T`` with
    ``U`` orthogonal and ``s`` in ``[scale / cond, scale]`` (so the condition
    number is at most ``cond``).

    Parameters
    ----------
    n : int
        The order, ``>= 1``.
    cond : float, default 10.0
        The largest condition number, ``>= 1``.
    scale : float, default 1.0
        The largest eigenvalue, ``> 0``.

    Returns
    -------
    SearchStrategy of ndarray
        The ``(n, n)`` matrices, exactly symmetric.

    Raises
    ------
    InvalidOptionError
        ``n`` is not a positive integer, ``cond < 1`` or ``scale <= 0``.
    """
    check_int("n", n)
    check_real("cond", cond, ge=1.0)
    check_real("scale", scale, gt=0.0)
    return _spd(n, float(cond), float(scale))


@st.composite
def _raw_game(draw: Any, d: int, m1: int, m2: int, radius: tuple[float, float], cond: float):
    A = draw(_entries((d, d)))
    rho = np.max(np.abs(np.linalg.eigvals(A))) if d else 0.0
    target = draw(st.floats(*radius))
    A = A * (target / rho) if rho > 1e-12 else np.eye(d) * target
    B = draw(_entries((d, m1)))
    # Keep (A, B) stabilizable: a B that shrank towards 0 is lifted by a
    # fixed full-rank-ish part (B + e_1 direction).
    B = B + np.eye(d, m1)
    C = draw(_entries((d, m2))) / np.sqrt(d)
    Q = draw(_spd(d, cond, 1.0))
    Ru = draw(_spd(m1, cond, 1.0))
    Rv = draw(_spd(m2, cond, 1.0))
    Sigma0 = draw(_spd(d, cond, 1.0))
    return A, B, C, Q, Ru, Rv, Sigma0


def _assumption_1_game(A, B, C, Q, Ru, Rv, Sigma0, margin_i, margin_ii, max_P_norm):
    """:func:`shrink_C_until_assumption_1`, with ``||P*||_2 <= max_P_norm ||Q||_2``.

    If ``(A, B)`` is not stabilizable, or only barely (an unstable mode that
    ``B`` hardly reaches makes ``P*`` huge: ``A = diag(0, 1.125)``,
    ``B = [1, -2^-20]^T`` gives ``||P*|| = 5.8e11``), ``A`` is scaled to
    spectral norm ``0.9, 0.45, ...`` (then ``K = 0`` stabilizes and, as
    ``C -> 0``, ``||P*|| <= ||Q|| / (1 - ||A||^2)``), and as a last resort
    ``C`` is set to 0: so this always returns, for ``max_P_norm >= 2``.
    """
    nQ = float(np.linalg.norm(Q, 2))
    for k in range(9):
        if k:
            A = A * (0.9 * 2.0 ** -(k - 1) / max(float(np.linalg.norm(A, 2)), 1e-300))
        if k == 8:
            C = np.zeros_like(C)
        try:
            game, sol = shrink_C_until_assumption_1(A, B, C, Q, Ru, Rv, Sigma0,
                                                    margin_i=margin_i, margin_ii=margin_ii)
        except NoStabilizingSolutionError:
            continue
        if float(np.linalg.norm(sol.P, 2)) <= max_P_norm * nQ:
            return game, sol
    raise AssertionError("unreachable: ||A|| <= 0.9 / 2^6 and C = 0 bound ||P*||")  # pragma: no cover


@st.composite
def _games(draw: Any, d, m1, m2, margin_i, margin_ii, radius, cond, max_P_norm=np.inf):
    dims = draw(d), draw(m1), draw(m2)
    A, B, C, Q, Ru, Rv, Sigma0 = draw(_raw_game(*dims, radius, cond))
    return _assumption_1_game(A, B, C, Q, Ru, Rv, Sigma0, margin_i, margin_ii, max_P_norm)


def games(*, d: int | st.SearchStrategy[int] = st.integers(1, 4),
          m1: int | st.SearchStrategy[int] = st.integers(1, 2),
          m2: int | st.SearchStrategy[int] = st.integers(1, 2),
          margin_i: float = 0.1, margin_ii: float = 0.1,
          open_loop_radius: tuple[float, float] = (0.5, 1.2), cond: float = 10.0,
          max_P_norm: float = 1e4,
          ) -> st.SearchStrategy[tuple[ZeroSumLQGame, GameSolution]]:
    """Games satisfying Assumption 1, with their exact solution.

    ``A`` is scaled to a drawn spectral radius in ``open_loop_radius``;
    ``B`` gets a fixed part ``I[:, :m1]`` added so that shrinking (towards
    0) never makes it vanish (a drawn ``-1`` can still cancel it, even to
    ``B = 0``; ``A`` is then scaled to be stable, below); ``Q, Ru, Rv,
    Sigma0`` come from :func:`spd_matrices` with condition number ``<=
    cond``.  Then ``C`` is halved until
    ``lambda_min(Rv - C^T P* C) >= margin_i lambda_min(Rv)``,
    ``lambda_min(Q - L*^T Rv L*) >= margin_ii lambda_min(Q)`` and ``P* > 0``
    (:func:`lqverify.generators.shrink_C_until_assumption_1`); small margins
    give games near the boundary of Assumption 1.  ``||P*||_2 <=
    max_P_norm ||Q||_2``: if ``(A, B)`` is not stabilizable, or so barely
    that ``P*`` exceeds that (an unstable mode ``B`` hardly reaches), ``A``
    is scaled to spectral norm ``0.9`` (then ``0.45, ...``) and ``C`` shrunk
    again (documented fallback; the thorough profile found a game with
    ``||P*|| = 5.8e11`` before it existed).

    Parameters
    ----------
    d : int or SearchStrategy of int, default st.integers(1, 4)
        The state dimension, or a strategy drawing it (an int must lie in
        ``[1, 60]``).
    m1 : int or SearchStrategy of int, default st.integers(1, 2)
        Player 1's input dimension, likewise.
    m2 : int or SearchStrategy of int, default st.integers(1, 2)
        Player 2's input dimension, likewise.
    margin_i : float, default 0.1
        Relative margin of Assumption 1 (i), in ``[0, 1)``.
    margin_ii : float, default 0.1
        Relative margin of Assumption 1 (ii), in ``[0, 1)``.
    open_loop_radius : tuple of float, default (0.5, 1.2)
        ``(low, high)`` with ``0 < low <= high``: the range of ``rho(A)``
        drawn from.
    cond : float, default 10.0
        The condition number bound of ``Q``, ``Ru``, ``Rv``, ``Sigma0``
        (not range-checked here; it should be ``>= 1``).
    max_P_norm : float, default 1e4
        The bound on ``||P*||_2 / ||Q||_2``, ``>= 2``.

    Returns
    -------
    SearchStrategy of (ZeroSumLQGame, GameSolution)
        Draws ``(game, solution)``.

    Raises
    ------
    InvalidOptionError
        A margin is outside ``[0, 1)``, ``open_loop_radius`` is not
        ``(low, high)`` with ``0 < low <= high``, ``max_P_norm < 2``, or a
        dimension is neither a strategy nor an integer in ``[1, 60]``.
    """
    check_real("margin_i", margin_i, ge=0.0, lt=1.0)
    check_real("margin_ii", margin_ii, ge=0.0, lt=1.0)
    lo, hi = open_loop_radius
    if not 0 < lo <= hi:
        raise InvalidOptionError(f"open_loop_radius must be (low, high) with 0 < low <= high; "
                                 f"got {open_loop_radius!r}")
    check_real("cond", cond, ge=1.0)
    _check_P_bound(max_P_norm)
    return _games(_dim("d", d), _dim("m1", m1), _dim("m2", m2), margin_i, margin_ii,
                  (float(lo), float(hi)), float(cond), float(max_P_norm))


def _solve_or_none(game: ZeroSumLQGame) -> GameSolution | None:
    try:
        return solve_gare(game)
    except NoStabilizingSolutionError:
        return None


@st.composite
def _games_failing_ii(draw: Any, d, m1, m2, max_halvings, max_P_norm):
    game, _ = draw(_games(d, m1, m2, 0.05, 0.05, (1.05, 1.3), 10.0, max_P_norm))
    lam_Rv = min_eig(game.Rv)
    P_bound = max_P_norm * float(np.linalg.norm(game.Q, 2))

    def keeps_i(s: GameSolution | None) -> TypeGuard[GameSolution]:
        return (s is not None and s.status == "solved" and s.assumption.P_min_eig > 0
                and s.assumption.Rv_minus_CtPC_min_eig >= 0.05 * lam_Rv
                and float(np.linalg.norm(s.P, 2)) <= P_bound)

    if not np.any(game.C):  # C = 0 keeps L* = 0, so (ii) could never fail
        g = game.replace(C=2.0**-10 * np.eye(game.d, game.m2))
        if keeps_i(_solve_or_none(g)):
            game = g
    doublings = halvings = 0
    for _ in range(2 * max_halvings):
        s = None
        if doublings < max_halvings and np.any(game.C):
            doublings += 1
            g = game.replace(C=2.0 * game.C)
            s = _solve_or_none(g)
            s = s if keeps_i(s) else None
        if s is None:  # C cannot grow: halve Q (P* falls with Q, so (i) keeps)
            if halvings == max_halvings:
                break
            halvings += 1
            g = game.replace(Q=game.Q / 2.0)
            s = _solve_or_none(g)
            if not keeps_i(s):
                break
        game = g
        if not s.assumption.ii:
            return game, s
    # Documented fallback: the paper's Case 2, where (ii) fails.
    g = paper_case(2)
    return g, solve_gare(g)


def games_failing_ii(*, d: int | st.SearchStrategy[int] = st.integers(1, 4),
                     m1: int | st.SearchStrategy[int] = st.integers(1, 2),
                     m2: int | st.SearchStrategy[int] = st.integers(1, 2),
                     max_halvings: int = 12, max_P_norm: float = 1e4,
                     ) -> st.SearchStrategy[tuple[ZeroSumLQGame, GameSolution]]:
    """Games where Assumption 1 (i) holds but (ii) fails, with their solution.

    From an open-loop unstable game of :func:`games` (with ``max_P_norm``),
    the adversary is made stronger until ``Q - L*^T Rv L*`` loses
    definiteness: ``C`` is doubled while (i) keeps the margin
    ``lambda_min(Rv - C^T P* C) >= 0.05 lambda_min(Rv)`` and
    ``||P*||_2 <= max_P_norm ||Q_drawn||_2``, and when it cannot grow ``Q``
    is halved instead (``P*`` falls with ``Q``, so (i) keeps, and as
    ``Q -> 0`` the cost of stabilizing keeps ``L*`` away from 0).  A drawn
    ``C = 0`` (which keeps ``L* = 0``) is replaced by ``2^-10 I[:, :m2]``
    first.  At most ``max_halvings`` doublings and as many halvings; if
    (ii) still holds, the paper's Case 2 is returned (documented fallback:
    8-15 % of draws in runs of 300; 56 % when only ``Q`` was halved).

    Guarantees: (i) holds with the margin above, (ii) fails,
    ``||P*||_2 <= max_P_norm`` (the drawn ``Q`` has ``||Q||_2 <= 1``; Case 2
    has ``||P*||_2 = 11.4``).  The default ``max_halvings = 12`` keeps
    ``Q >= 2^-12 Q_drawn``: with 40, games with ``Q ~ 1e-9`` came out, on
    which the Omega-projection SDP is solved only to Clarabel's
    ``optimal_inaccurate`` (the Theorem 2 property test found this); without
    the ``P*`` bound, a game with ``||P*|| = 1e6`` (an unstable mode ``B``
    barely reaches) made Theorem 2's broken variant uninformative.

    Parameters
    ----------
    d : int or SearchStrategy of int, default st.integers(1, 4)
        The state dimension, or a strategy drawing it (an int must lie in
        ``[1, 60]``).
    m1 : int or SearchStrategy of int, default st.integers(1, 2)
        Player 1's input dimension, likewise.
    m2 : int or SearchStrategy of int, default st.integers(1, 2)
        Player 2's input dimension, likewise.
    max_halvings : int, default 12
        The most doublings of ``C`` and, separately, the most halvings of
        ``Q``; a positive integer.
    max_P_norm : float, default 1e4
        The bound on ``||P*||_2 / ||Q_drawn||_2``, ``>= 2``.

    Returns
    -------
    SearchStrategy of (ZeroSumLQGame, GameSolution)
        Draws ``(game, solution)`` with ``solution.assumption.ii`` false.

    Raises
    ------
    InvalidOptionError
        ``max_halvings`` is not a positive integer, ``max_P_norm < 2``, or
        a dimension is neither a strategy nor an integer in ``[1, 60]``.
    """
    check_int("max_halvings", max_halvings)
    _check_P_bound(max_P_norm)
    return _games_failing_ii(_dim("d", d), _dim("m1", m1), _dim("m2", m2), max_halvings,
                             float(max_P_norm))


@st.composite
def _pairs(draw: Any, game: ZeroSumLQGame, center, radius: float, max_rho: float):
    if center is None:
        sol = solve_gare(game)
        center = (sol.K, sol.L)
    K0, L0 = (np.asarray(M, dtype=float) for M in center)
    DK = draw(_entries(K0.shape))
    DL = draw(_entries(L0.shape))
    t = draw(st.floats(0.0, radius)) * max(1.0, float(np.linalg.norm(K0) + np.linalg.norm(L0)))
    norm = float(np.sqrt(np.sum(DK**2) + np.sum(DL**2)))
    if norm == 0:
        return K0.copy(), L0.copy()
    return halve_until_stabilizing(game, K0, L0, DK, DL, t / norm, max_rho=max_rho)


def stabilizing_pairs(game: ZeroSumLQGame, *, center: tuple[Any, Any] | None = None,
                      radius: float = 0.5, max_rho: float = 0.999
                      ) -> st.SearchStrategy[tuple[np.ndarray, np.ndarray]]:
    """Stabilizing pairs ``(K, L)`` of ``game`` around ``center`` (default
    ``(K*, L*)``, which must be stabilizing with ``rho <= max_rho``): a
    drawn direction of relative size up to ``radius``, halved until
    ``rho(A - B K - C L) <= max_rho``.

    Parameters
    ----------
    game : ZeroSumLQGame
        The game.
    center : tuple of array_like or None, default None
        ``(K, L)`` to draw around, stabilizing with ``rho <= max_rho``;
        ``None`` uses ``(K*, L*)`` (solved when the strategy draws).  It is
        not checked: if after 60 halvings no pair has ``rho <= max_rho``,
        ``center`` itself is drawn.
    radius : float, default 0.5
        The largest relative size of the step away from ``center``,
        ``>= 0``.
    max_rho : float, default 0.999
        The spectral radius bound, in ``[0, 1)``.

    Returns
    -------
    SearchStrategy of (ndarray, ndarray)
        Draws ``(K, L)``.

    Raises
    ------
    InvalidOptionError
        ``radius < 0`` or ``max_rho`` is outside ``[0, 1)``.
    """
    check_real("radius", radius, ge=0.0)
    check_real("max_rho", max_rho, ge=0.0, lt=1.0)
    return _pairs(game, center, float(radius), float(max_rho))


@st.composite
def _omega(draw: Any, game: ZeroSumLQGame, zeta: float, max_fill: float):
    G = draw(_entries((game.m2, game.d)))
    u = draw(st.floats(0.0, max_fill))
    return scale_into_omega(game, G, u, zeta=zeta)


def omega_members(game: ZeroSumLQGame, *, zeta: float, max_fill: float = 1.0
                  ) -> st.SearchStrategy[np.ndarray]:
    """``L`` in ``Omega = {L : Q - L^T Rv L >= zeta I}`` (``equ:def_Omega``):
    ``L = (u / n) G`` with ``n = ||Rv^{1/2} G (Q - zeta I)^{-1/2}||_2`` and
    ``u`` in ``[0, max_fill]``, so ``Q - zeta I - L^T Rv L >= (1 - u^2)(Q - zeta I)``.
    ``max_fill = 1`` reaches the boundary of ``Omega``.

    Parameters
    ----------
    game : ZeroSumLQGame
        The game.
    zeta : float
        The margin of ``Omega`` (keyword-only, required), in
        ``[0, lambda_min(Q))``.
    max_fill : float, default 1.0
        The largest ``u``, in ``[0, 1]``.

    Returns
    -------
    SearchStrategy of ndarray
        Draws ``L``, shape ``(m2, d)``, in ``Omega`` (near the boundary
        pulled in until the float test ``lambda_min(Q - L^T Rv L) >= zeta``
        the algorithms apply passes).

    Raises
    ------
    InvalidOptionError
        ``zeta`` is outside ``[0, lambda_min(Q))`` or ``max_fill`` outside
        ``[0, 1]``.
    """
    check_real(f"zeta (lambda_min(Q) = {min_eig(game.Q):.6g})", zeta, ge=0.0,
               lt=min_eig(game.Q))
    check_real("max_fill", max_fill, ge=0.0, le=1.0)
    return _omega(game, float(zeta), float(max_fill))


def omega_underline_members(game: ZeroSumLQGame, *, max_fill: float = 0.99
                            ) -> st.SearchStrategy[np.ndarray]:
    """``L`` in ``Omega_ = {L : Q - L^T Rv L > 0}`` (``equ:def_Omega_underline``):
    :func:`omega_members` with ``zeta = 0`` and ``max_fill < 1``.

    Parameters
    ----------
    game : ZeroSumLQGame
        The game.
    max_fill : float, default 0.99
        The largest ``u``, in ``[0, 1)`` (so the boundary is never reached).

    Returns
    -------
    SearchStrategy of ndarray
        Draws ``L``, shape ``(m2, d)``.

    Raises
    ------
    InvalidOptionError
        ``max_fill`` is outside ``[0, 1)``.
    """
    check_real("max_fill", max_fill, ge=0.0, lt=1.0)
    return _omega(game, 0.0, float(max_fill))
