"""Seeded random games and policies, built so that they satisfy what they
promise (no rejection sampling).

These are plain-numpy generators for benchmarks, examples and tests; the
hypothesis strategies of :mod:`lqverify.strategies` (a later module) draw
their parameters and call these.

The games control engineers meet (a singular ``Q``, bad scaling, marginal
modes, ...) are :mod:`lqverify.engineer_games`.
"""

from __future__ import annotations

import numpy as np

from .errors import InvalidOptionError, NoStabilizingSolutionError
from .game import ZeroSumLQGame
from .riccati import GameSolution, solve_gare
from .validation import check_int, check_real, margin_of

__all__ = ["as_generator", "random_spd", "random_game", "shrink_C_until_assumption_1",
           "random_stabilizing_pair", "random_initial_pair", "spd_from_spectrum",
           "scale_into_omega", "halve_until_stabilizing"]


def as_generator(seed: int | np.random.Generator | None, *, name: str = "seed"
                 ) -> np.random.Generator:
    """A ``numpy.random.Generator`` from a seed or a generator (passed through).

    Parameters
    ----------
    seed : int, numpy.random.Generator or None
        An integer seed (not a ``bool``), ``None`` for fresh OS entropy (not
        reproducible), or a generator, returned unchanged.
    name : str, default "seed"
        The option's name in the message (keyword-only).

    Returns
    -------
    numpy.random.Generator
        ``seed`` itself or ``numpy.random.default_rng(seed)``.

    Raises
    ------
    InvalidOptionError
        ``seed`` is none of the three (a ``bool`` is refused).
    """
    if isinstance(seed, np.random.Generator):
        return seed
    if seed is None or (isinstance(seed, (int, np.integer)) and not isinstance(seed, bool)):
        return np.random.default_rng(seed)
    raise InvalidOptionError(f"{name} must be an int, a numpy Generator or None; got {seed!r}")


def spd_from_spectrum(U: np.ndarray, t: np.ndarray, *, cond: float, scale: float) -> np.ndarray:
    """``U diag(scale * cond^-t) U^T``, symmetrized: the construction behind
    :func:`random_spd` and :func:`lqverify.strategies.spd_matrices`.

    Parameters
    ----------
    U : ndarray, shape (n, n)
        Orthogonal.
    t : ndarray, shape (n,)
        Exponents in ``[0, 1]``, so the eigenvalues lie in ``[scale / cond,
        scale]``.
    cond : float
        The largest condition number (keyword-only).
    scale : float
        The largest eigenvalue (keyword-only).

    Returns
    -------
    ndarray, shape (n, n)
    """
    M = (U * (scale * cond ** (-np.asarray(t, dtype=float)))) @ U.T
    return (M + M.T) / 2.0


def random_spd(rng: np.random.Generator, n: int, *, cond: float = 10.0, scale: float = 1.0) -> np.ndarray:
    """A random symmetric positive definite ``(n, n)`` matrix with eigenvalues
    spread geometrically in ``[scale / cond, scale]`` (so its condition
    number is at most ``cond``, attained for ``n > 1``) and a Haar-random
    eigenbasis.

    Parameters
    ----------
    rng : numpy.random.Generator
        The source of randomness.
    n : int
        The order of the matrix.
    cond : float, default 10.0
        The condition number, ``>= 1`` (attained for ``n >= 2``: both ends
        of the spectrum are pinned).
    scale : float, default 1.0
        The largest eigenvalue, ``> 0``.

    Returns
    -------
    ndarray, shape (n, n)
        The matrix, exactly symmetric.

    Raises
    ------
    InvalidOptionError
        ``cond < 1`` or ``scale <= 0``.
    """
    check_real("cond", cond, ge=1.0)
    check_real("scale", scale, gt=0.0)
    Qm, R = np.linalg.qr(rng.standard_normal((n, n)))
    Qm = Qm * np.sign(np.diag(R))
    t = rng.uniform(0.0, 1.0, n)
    t[0] = 0.0  # pin both ends so the bound is attained
    if n > 1:
        t[-1] = 1.0
    return spd_from_spectrum(Qm, t, cond=float(cond), scale=float(scale))


def scale_into_omega(game: ZeroSumLQGame, G: np.ndarray, fill: float, *, zeta: float = 0.0
                     ) -> np.ndarray:
    r"""``L = (fill / n) G`` with ``n = ||Rv^{1/2} G (Q - zeta I)^{-1/2}||_2``,
    so that ``Q - zeta I - L^T Rv L >= (1 - fill^2)(Q - zeta I)``: in
    ``Omega`` (``equ:def_Omega``) for ``fill <= 1``, strictly inside for
    ``fill < 1``.

    At ``fill = 1`` rounding can put ``L`` ~1e-16 outside ``Omega`` by the
    float test :func:`lqverify.validation.omega_margin` ``>= 0`` that the
    algorithms apply (found by the Theorem 1 property test); ``L`` is then
    pulled in until that test passes.

    Parameters
    ----------
    game : ZeroSumLQGame
        The game, with ``zeta < lambda_min(Q)``.
    G : ndarray, shape (m2, d)
        A direction.
    fill : float
        In ``[0, 1]``.
    zeta : float, default 0.0
        The margin of ``Omega`` (keyword-only); 0 for ``Omega_underline``.

    Returns
    -------
    ndarray, shape (m2, d)
    """
    S = game.Q - zeta * np.eye(game.d)
    Rv_half = np.linalg.cholesky(game.Rv).T
    S_inv_half = np.linalg.inv(np.linalg.cholesky(S).T)
    n = np.linalg.norm(Rv_half @ G @ S_inv_half, 2)
    if n == 0:
        return np.zeros((game.m2, game.d))
    L = (fill / n) * G
    for _ in range(60):
        if margin_of(game.Q, game.Rv, L, zeta) >= 0.0:
            break
        L = L * (1.0 - 1e-12)
    return L


def halve_until_stabilizing(game: ZeroSumLQGame, K0: np.ndarray, L0: np.ndarray,
                            DK: np.ndarray, DL: np.ndarray, t: float, *, max_rho: float,
                            max_halvings: int = 60) -> tuple[np.ndarray, np.ndarray]:
    """``(K0 + t DK, L0 + t DL)`` with ``t`` halved until ``rho(A - B K - C L)
    <= max_rho``; ``(K0, L0)`` (copies) if that never happens.

    Parameters
    ----------
    game : ZeroSumLQGame
        The game.
    K0 : ndarray, shape (m1, d)
        The center's ``K``.
    L0 : ndarray, shape (m2, d)
        The center's ``L``; the center is normally stabilizing with ``rho
        <= max_rho`` (then the loop ends for enough halvings).
    DK : ndarray, shape (m1, d)
        The direction of ``K``.
    DL : ndarray, shape (m2, d)
        The direction of ``L``.
    t : float
        The first step.
    max_rho : float
        The spectral-radius bound (keyword-only).
    max_halvings : int, default 60
        Halvings tried (keyword-only).

    Returns
    -------
    K, L : ndarray
    """
    from .policy import closed_loop_spectral_radius

    for _ in range(max_halvings):
        K, L = K0 + t * DK, L0 + t * DL
        if closed_loop_spectral_radius(game, K, L) <= max_rho:
            return K, L
        t /= 2.0
    return K0.copy(), L0.copy()


def random_game(
    seed: int | np.random.Generator | None = None,
    *,
    d: int = 3,
    m1: int = 1,
    m2: int = 1,
    open_loop_radius: float = 1.05,
    margin_i: float = 0.1,
    margin_ii: float = 0.1,
    cond: float = 10.0,
    max_halvings: int = 60,
) -> tuple[ZeroSumLQGame, GameSolution]:
    """A random game satisfying Assumption 1 with the given relative margins.

    Construction: ``A`` is Gaussian scaled to spectral radius
    ``open_loop_radius``; ``B``, ``C`` Gaussian; ``Q``, ``Ru``, ``Rv``,
    ``Sigma0`` from :func:`random_spd` with condition number ``<= cond``.
    Then ``C`` is halved until the GARE has a stabilizing solution with
    ``lambda_min(Rv - C^T P* C) >= margin_i * lambda_min(Rv)`` and
    ``lambda_min(Q - L*^T Rv L*) >= margin_ii * lambda_min(Q)`` (and
    ``P* > 0``).  As ``C -> 0`` the game tends to the LQR problem of
    ``(A, B, Q, Ru)``, whose ``P`` is positive definite and whose ``L* = 0``,
    so the loop ends (a Gaussian ``(A, B)`` is stabilizable with
    probability one).

    Parameters
    ----------
    seed : int, numpy.random.Generator or None, default None
        Seed of the random draws; a ``Generator`` is used as is (see
        :func:`as_generator`).
    d : int, default 3
        The state dimension.
    m1 : int, default 1
        Player 1's input dimension.
    m2 : int, default 1
        Player 2's input dimension.
    open_loop_radius : float, default 1.05
        ``rho(A)``, ``> 0`` (above 1: the open loop is unstable).
    margin_i : float, default 0.1
        Relative margin of Assumption 1 (i), in ``[0, 1)``.
    margin_ii : float, default 0.1
        Relative margin of Assumption 1 (ii), in ``[0, 1)``.
    cond : float, default 10.0
        Condition number of ``Q``, ``Ru``, ``Rv`` and ``Sigma0``.
    max_halvings : int, default 60
        The most halvings of ``C`` (see :func:`shrink_C_until_assumption_1`).

    Returns
    -------
    game : ZeroSumLQGame
        The game, named ``"random"``.
    solution : GameSolution
        Its GARE solution (:func:`lqverify.riccati.solve_gare`), computed
        on the way.

    Raises
    ------
    InvalidOptionError
        ``d``, ``m1`` or ``m2`` is not a positive integer, a margin is
        outside ``[0, 1)``, ``open_loop_radius <= 0``, ``cond < 1`` or
        ``seed`` is not a seed.
    NoStabilizingSolutionError
        No game with the margins after ``max_halvings`` halvings.
    """
    for key, val in (("d", d), ("m1", m1), ("m2", m2)):
        check_int(key, val)
    check_real("margin_i", margin_i, ge=0.0, lt=1.0)
    check_real("margin_ii", margin_ii, ge=0.0, lt=1.0)
    check_real("open_loop_radius", open_loop_radius, gt=0.0)
    rng = as_generator(seed)
    A = rng.standard_normal((d, d))
    A *= open_loop_radius / max(np.max(np.abs(np.linalg.eigvals(A))), 1e-300)
    B = rng.standard_normal((d, m1)) / np.sqrt(d)
    C = rng.standard_normal((d, m2)) / np.sqrt(d)
    Q = random_spd(rng, d, cond=cond)
    Ru = random_spd(rng, m1, cond=cond)
    Rv = random_spd(rng, m2, cond=cond)
    Sigma0 = random_spd(rng, d, cond=cond)
    return shrink_C_until_assumption_1(A, B, C, Q, Ru, Rv, Sigma0, margin_i=margin_i,
                                       margin_ii=margin_ii, max_halvings=max_halvings)


def shrink_C_until_assumption_1(
    A: np.ndarray, B: np.ndarray, C: np.ndarray, Q: np.ndarray, Ru: np.ndarray,
    Rv: np.ndarray, Sigma0: np.ndarray, *, margin_i: float = 0.1, margin_ii: float = 0.1,
    max_halvings: int = 60,
) -> tuple[ZeroSumLQGame, GameSolution]:
    """Halve ``C`` until Assumption 1 holds with the relative margins
    ``lambda_min(Rv - C^T P* C) >= margin_i lambda_min(Rv)`` and
    ``lambda_min(Q - L*^T Rv L*) >= margin_ii lambda_min(Q)`` (and ``P* > 0``).

    As ``C -> 0`` the game tends to the LQR problem of ``(A, B, Q, Ru)``
    (``L* -> 0``, ``P*`` positive definite), so for a stabilizable
    ``(A, B)`` the loop ends.

    Parameters
    ----------
    A : ndarray, shape (d, d)
        The state matrix.
    B : ndarray, shape (d, m1)
        Player 1's input matrix.
    C : ndarray, shape (d, m2)
        Player 2's input matrix, the one halved.
    Q : ndarray, shape (d, d)
        State weight, symmetric positive definite.
    Ru : ndarray, shape (m1, m1)
        Player 1's input weight, symmetric positive definite.
    Rv : ndarray, shape (m2, m2)
        Player 2's input weight, symmetric positive definite.
    Sigma0 : ndarray, shape (d, d)
        ``E[x0 x0^T]``, symmetric positive definite.
    margin_i : float, default 0.1
        Relative margin of Assumption 1 (i).
    margin_ii : float, default 0.1
        Relative margin of Assumption 1 (ii).
    max_halvings : int, default 60
        The most games tried (``C``, ``C / 2``, ...).

    Returns
    -------
    game : ZeroSumLQGame
        The first game with the margins, named ``"random"``.
    solution : GameSolution
        Its GARE solution.

    Raises
    ------
    InvalidGameError
        The matrices do not make a valid game.
    NoStabilizingSolutionError
        After ``max_halvings`` halvings (``(A, B)`` not stabilizable).
    """
    lam_Q, lam_Rv = np.linalg.eigvalsh(Q)[0], np.linalg.eigvalsh(Rv)[0]
    for _ in range(max_halvings):
        game = ZeroSumLQGame(A=A, B=B, C=C, Q=Q, Ru=Ru, Rv=Rv, Sigma0=Sigma0, name="random")
        try:
            sol = solve_gare(game)
        except NoStabilizingSolutionError:
            C = C / 2.0
            continue
        rep = sol.assumption
        if (
            sol.status == "solved"
            and sol.converged
            and rep.P_min_eig > 0
            and rep.Rv_minus_CtPC_min_eig >= margin_i * lam_Rv
            and rep.Q_minus_LtRvL_min_eig >= margin_ii * lam_Q
        ):
            return game, sol
        C = C / 2.0
    raise NoStabilizingSolutionError(
        f"no game with the requested margins after {max_halvings} halvings of C; "
        "(A, B) is probably not stabilizable"
    )


def random_stabilizing_pair(
    game: ZeroSumLQGame,
    seed: int | np.random.Generator | None = None,
    *,
    center: tuple[np.ndarray, np.ndarray] | None = None,
    radius: float = 0.5,
    max_rho: float = 0.999,
    max_halvings: int = 60,
) -> tuple[np.ndarray, np.ndarray]:
    """A random stabilizing pair ``(K, L)`` near a stabilizing ``center``.

    A Gaussian direction is scaled to relative size ``radius`` (Frobenius
    norm relative to ``max(1, ||center||)``) and halved until
    ``rho(A - B K - C L) <= max_rho``; since the center is stabilizing,
    this ends.

    Parameters
    ----------
    game : ZeroSumLQGame
        The game.
    seed : int, numpy.random.Generator or None, default None
        Seed of the random draws; a ``Generator`` is used as is (see
        :func:`as_generator`).
    center : tuple of ndarray or None, default None
        ``(K, L)`` with ``rho(A - B K - C L) <= max_rho``; ``None`` uses
        ``(K*, L*)`` of the game.
    radius : float, default 0.5
        Relative size of the first step away from ``center``.
    max_rho : float, default 0.999
        The spectral radius the pair must not exceed.
    max_halvings : int, default 60
        The most halvings of the step; after them ``center`` itself is
        returned.

    Returns
    -------
    K : ndarray, shape (m1, d)
        Player 1's gain.
    L : ndarray, shape (m2, d)
        Player 2's gain.

    Raises
    ------
    InvalidOptionError
        ``center`` has ``rho > max_rho``, or ``seed`` is not a seed.
    InvalidPolicyError
        ``center`` has the wrong shapes or a non-finite entry.
    NoStabilizingSolutionError
        ``center`` is ``None`` and the game's GARE has no stabilizing
        solution.
    """
    from .policy import closed_loop_spectral_radius

    check_real("radius", radius, ge=0.0)
    check_real("max_rho", max_rho, gt=0.0, lt=1.0)
    check_int("max_halvings", max_halvings)
    rng = as_generator(seed)
    if center is None:
        sol = solve_gare(game)
        center = (sol.K, sol.L)
    K0, L0 = (np.asarray(M, dtype=float) for M in center)
    if not closed_loop_spectral_radius(game, K0, L0) <= max_rho:
        raise InvalidOptionError("center must be a stabilizing pair with rho <= max_rho")
    DK = rng.standard_normal(K0.shape)
    DL = rng.standard_normal(L0.shape)
    scale = radius * max(1.0, float(np.sqrt(np.sum(K0**2) + np.sum(L0**2))))
    norm = float(np.sqrt(np.sum(DK**2) + np.sum(DL**2)))
    return halve_until_stabilizing(game, K0, L0, DK, DL, scale / norm, max_rho=max_rho,
                                   max_halvings=max_halvings)


def random_initial_pair(
    game: ZeroSumLQGame,
    seed: int | np.random.Generator | None = None,
    *,
    L_scale: float = 0.5,
    K_radius: float = 0.3,
    max_rho: float = 0.999,
) -> tuple[np.ndarray, np.ndarray]:
    """A random stabilizing initialization ``(K0, L0)`` for the algorithms.

    ``L0 = s G`` with ``G`` Gaussian and ``s`` chosen so that
    ``||Rv^{1/2} L0 Q^{-1/2}||_2 = L_scale``; hence
    ``Q - L0^T Rv L0 >= (1 - L_scale^2) Q``: ``L0`` lies in ``Omega`` for every
    ``zeta <= (1 - L_scale^2) lambda_min(Q)``.  ``K0`` is ``K(L0)`` (the
    exact inner solution) plus a Gaussian perturbation of relative size
    ``K_radius``, halved until ``rho(A - B K0 - C L0) <= max_rho``.  With a
    singular ``Q`` (``Omega`` is empty) ``L0 = 0``.

    Parameters
    ----------
    game : ZeroSumLQGame
        The game.
    seed : int, numpy.random.Generator or None, default None
        Seed of the random draws; a ``Generator`` is used as is (see
        :func:`as_generator`).
    L_scale : float, default 0.5
        ``||Rv^{1/2} L0 Q^{-1/2}||_2``, in ``[0, 1)``.
    K_radius : float, default 0.3
        Relative size of the perturbation of ``K(L0)``.
    max_rho : float, default 0.999
        The spectral radius ``(K0, L0)`` must not exceed (after 60
        halvings ``K(L0)`` itself is returned).

    Returns
    -------
    K0 : ndarray, shape (m1, d)
        Player 1's initial gain.
    L0 : ndarray, shape (m2, d)
        Player 2's initial gain.

    Raises
    ------
    InvalidOptionError
        ``L_scale`` is outside ``[0, 1)``, ``K_radius < 0``, ``max_rho``
        outside ``(0, 1)``, or ``seed`` is not a seed.
    InnerProblemError
        If the inner problem at ``L0`` has no stabilizing solution.
    """
    from .riccati import solve_inner

    check_real("L_scale", L_scale, ge=0.0, lt=1.0)
    check_real("K_radius", K_radius, ge=0.0)
    check_real("max_rho", max_rho, gt=0.0, lt=1.0)
    rng = as_generator(seed)
    G = rng.standard_normal((game.m2, game.d))
    # With a singular Q no nonzero L is known to keep Q - L^T Rv L >= 0.
    L0 = scale_into_omega(game, G, L_scale) if game.Q_positive_definite else 0.0 * G
    K_L0 = solve_inner(game, L0).K
    D = rng.standard_normal(K_L0.shape)
    t = K_radius * max(1.0, float(np.linalg.norm(K_L0))) / float(np.linalg.norm(D))
    return halve_until_stabilizing(game, K_L0, L0, D, np.zeros_like(L0), t, max_rho=max_rho)
