r"""Policy evaluation for a pair of linear state-feedback policies.

Player 1 plays ``u = -K x`` and player 2 plays ``v = -L x``; the closed
loop is ``A_cl = A - B K - C L``.  For a *stabilizing* pair
(``rho(A_cl) < 1``) this module computes

* ``P_{K,L}``: the solution of the Lyapunov equation (``equ:P_KL_Sol``)

  .. math:: P_{K,L} = Q + K^T R^u K - L^T R^v L + A_{cl}^T P_{K,L} A_{cl},

* ``Sigma_{K,L} = E sum_t x_t x_t^T``, the solution of
  ``Sigma = Sigma0 + A_cl Sigma A_cl^T``,
* the cost ``C(K, L) = tr(P_{K,L} Sigma0)``,
* ``E_{K,L}``, ``F_{K,L}`` (``equ:def_E_F_mu_1``, ``equ:def_E_F_mu_2``) and
  the policy gradients of Lemma 3 (``lemma:policy_grad``)

  .. math::

      \nabla_K C = 2 E_{K,L} \Sigma_{K,L},\quad
      \nabla_L C = 2 F_{K,L} \Sigma_{K,L},

* ``W_L`` of ``eq:define_wll`` from a given ``P``;

all of them (but ``W_L``) in one call, :func:`evaluate`, which returns a
:class:`PolicyEvaluation` (one factorization of ``A_cl`` serves both
Lyapunov equations); :func:`cost` alone when only the number is needed.

A pair that is not stabilizing raises :class:`NotStabilizingError`
(:func:`cost` can return ``+inf`` instead), never a meaningless number.
Every public function validates ``(K, L)`` through :func:`validate_policy`.
Those that involve the cost refuse a game with a cross weight ``N``
(:func:`lqverify.game.require_no_cross_term`) rather than ignore it; the
closed loop and :func:`is_stabilizing` do not involve ``N`` and accept such
a game.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from ._linalg import relative_residual, spectral_radius, symmetrize
from ._threads import limit_blas_by_size
from .errors import InvalidOptionError, NotStabilizingError
from .game import ZeroSumLQGame, require_no_cross_term
from .stein import SmithSolver, SteinSolver
from .validation import validate_gain

__all__ = [
    "validate_policy",
    "closed_loop",
    "closed_loop_spectral_radius",
    "is_stabilizing",
    "PolicyEvaluation",
    "evaluate",
    "cost",
    "W_matrix",
    "evaluation_from_solutions",
]


def validate_policy(game: ZeroSumLQGame, K: Any, L: Any) -> tuple[np.ndarray, np.ndarray]:
    """Check a policy pair against ``game`` and return it as float arrays.

    Parameters
    ----------
    game : ZeroSumLQGame
        The game whose shapes ``(m1, d)``, ``(m2, d)`` the gains must have.
    K : array_like, shape (m1, d)
        Player 1's gain (``u = -K x``).  A flat length-``d`` vector is
        accepted when ``m1 = 1``.
    L : array_like, shape (m2, d)
        Player 2's gain (``v = -L x``); likewise.

    Returns
    -------
    K, L : ndarray
        New float arrays of shapes ``(m1, d)`` and ``(m2, d)``.

    Raises
    ------
    InvalidPolicyError
        Wrong shape (expected vs found) or a non-finite entry
        (:func:`lqverify.validation.validate_gain`).
    """
    return validate_gain(game, K, "K"), validate_gain(game, L, "L")


def closed_loop(game: ZeroSumLQGame, K: Any, L: Any) -> np.ndarray:
    """``A - B K - C L``, shape (d, d).

    Parameters
    ----------
    game : ZeroSumLQGame
        The game.
    K : array_like, shape (m1, d)
        Player 1's gain (``u = -K x``).
    L : array_like, shape (m2, d)
        Player 2's gain (``v = -L x``).

    Returns
    -------
    ndarray, shape (d, d)
        The closed-loop matrix ``A_cl``.

    Raises
    ------
    InvalidPolicyError
        ``K`` or ``L`` has the wrong shape or a non-finite entry.
    """
    K, L = validate_policy(game, K, L)
    return game.A - game.B @ K - game.C @ L


def closed_loop_spectral_radius(game: ZeroSumLQGame, K: Any, L: Any) -> float:
    """``rho(A - B K - C L)``.

    Parameters
    ----------
    game : ZeroSumLQGame
        The game.
    K : array_like, shape (m1, d)
        Player 1's gain (``u = -K x``).
    L : array_like, shape (m2, d)
        Player 2's gain (``v = -L x``).

    Returns
    -------
    float
        The spectral radius of the closed loop.

    Raises
    ------
    InvalidPolicyError
        ``K`` or ``L`` has the wrong shape or a non-finite entry.
    """
    return spectral_radius(closed_loop(game, K, L))


def is_stabilizing(game: ZeroSumLQGame, K: Any, L: Any) -> bool:
    """Whether ``rho(A - B K - C L) < 1``.

    Parameters
    ----------
    game : ZeroSumLQGame
        The game.
    K : array_like, shape (m1, d)
        Player 1's gain (``u = -K x``).
    L : array_like, shape (m2, d)
        Player 2's gain (``v = -L x``).

    Returns
    -------
    bool
        ``True`` when the pair is stabilizing.

    Raises
    ------
    InvalidPolicyError
        ``K`` or ``L`` has the wrong shape or a non-finite entry.
    """
    return closed_loop_spectral_radius(game, K, L) < 1.0


#: Within this distance of 1 the spectral radius read off the Schur form of
#: the Cayley transform is recomputed from A_cl itself before deciding.
_BOUNDARY = 1e-8


#: Relative residual of ``P`` or ``Sigma`` above which :func:`evaluate` also
#: tries the Smith iteration (:class:`~lqverify.stein.SmithSolver`).
FALLBACK_RESIDUAL = 1e-10


def _stable_solver(A_cl: np.ndarray) -> tuple[SteinSolver, float]:
    """One factorization of ``A_cl`` for both Stein equations, and
    ``rho(A_cl) < 1`` (else :class:`NotStabilizingError`)."""
    stein: SteinSolver | None
    try:
        stein = SteinSolver(A_cl)
        rho = stein.spectral_radius
    except np.linalg.LinAlgError:  # an eigenvalue -1 (to rounding), or a pair multiplying to 1
        stein, rho = None, spectral_radius(A_cl)
    if abs(rho - 1.0) <= _BOUNDARY:
        rho = spectral_radius(A_cl)
    _require_stable(A_cl, rho)
    if stein is None:
        # stable, yet the Cayley transform failed (an eigenvalue within
        # rounding of -1): the squared Smith iteration needs no inverse
        stein = _smith(A_cl, rho)
    return stein, rho


def _smith(A_cl: np.ndarray, rho: float) -> SteinSolver:
    """:class:`SmithSolver` of a stable ``A_cl``, or
    :class:`NotStabilizingError` when even it cannot sum the series (``rho``
    within rounding of 1)."""
    try:
        return SmithSolver(A_cl)
    except np.linalg.LinAlgError as exc:
        raise NotStabilizingError(
            f"the pair (K, L) is stabilizing only to rounding: rho(A - B K - C L) = {rho!r} "
            f"and {exc}", spectral_radius=rho) from None


def _require_stable(A_cl: np.ndarray, rho: float | None = None) -> float:
    rho = spectral_radius(A_cl) if rho is None else rho
    if not rho < 1.0:
        raise NotStabilizingError(
            f"the pair (K, L) is not stabilizing: rho(A - B K - C L) = {rho:.6g} >= 1",
            spectral_radius=rho,
        )
    return rho


def _Q_KL(game: ZeroSumLQGame, K: np.ndarray, L: np.ndarray) -> np.ndarray:
    return symmetrize(game.Q + K.T @ game.Ru @ K - L.T @ game.Rv @ L)


def _residual_P(A_cl: np.ndarray, Q_KL: np.ndarray, P: np.ndarray) -> float:
    APA = A_cl.T @ P @ A_cl
    return relative_residual(APA + Q_KL - P, APA, Q_KL, P)


def _residual_Sigma(A_cl: np.ndarray, Sigma0: np.ndarray, Sigma: np.ndarray) -> float:
    ASA = A_cl @ Sigma @ A_cl.T
    return relative_residual(ASA + Sigma0 - Sigma, ASA, Sigma0, Sigma)


def _E(game: ZeroSumLQGame, K: np.ndarray, L: np.ndarray, P: np.ndarray) -> np.ndarray:
    B = game.B
    return (game.Ru + B.T @ P @ B) @ K - B.T @ P @ (game.A - game.C @ L)


def _F(game: ZeroSumLQGame, K: np.ndarray, L: np.ndarray, P: np.ndarray) -> np.ndarray:
    C = game.C
    return (-game.Rv + C.T @ P @ C) @ L - C.T @ P @ (game.A - game.B @ K)


@dataclass(frozen=True, eq=False)
class PolicyEvaluation:
    """Everything policy evaluation gives for one stabilizing pair.

    Attributes
    ----------
    K, L : ndarray, shapes (m1, d), (m2, d)
        The pair evaluated (validated float arrays).
    A_cl : ndarray, shape (d, d)
        ``A - B K - C L``.
    spectral_radius : float
        ``rho(A_cl) < 1``.
    P : ndarray, shape (d, d)
        ``P_{K,L}`` (``equ:P_KL_Sol``).
    Sigma : ndarray, shape (d, d)
        ``Sigma_{K,L}``.
    cost : float
        ``C(K, L) = tr(P_{K,L} Sigma0)``.
    E, F : ndarray, shapes (m1, d), (m2, d)
        ``E_{K,L}``, ``F_{K,L}`` (``equ:def_E_F_mu_1``, ``_2``).
    grad_K, grad_L : ndarray
        ``2 E Sigma`` and ``2 F Sigma`` (Lemma 3, ``lemma:policy_grad``).
    residual : float
        The larger relative residual of the two Lyapunov equations.
    """

    K: np.ndarray
    L: np.ndarray
    A_cl: np.ndarray
    spectral_radius: float
    P: np.ndarray
    Sigma: np.ndarray
    cost: float
    E: np.ndarray
    F: np.ndarray
    grad_K: np.ndarray
    grad_L: np.ndarray
    residual: float


@limit_blas_by_size
def evaluate(game: ZeroSumLQGame, K: Any, L: Any) -> PolicyEvaluation:
    """Evaluate the pair ``(K, L)``: ``P``, ``Sigma``, cost and gradients.

    Two Stein equations are solved once each; everything else follows.

    Parameters
    ----------
    game : ZeroSumLQGame
        The game.
    K : array_like, shape (m1, d)
        Player 1's gain (``u = -K x``).
    L : array_like, shape (m2, d)
        Player 2's gain (``v = -L x``).

    Returns
    -------
    PolicyEvaluation
        ``P_{K,L}``, ``Sigma_{K,L}``, the cost, ``E``, ``F``, both
        gradients and the larger Lyapunov residual.

    Raises
    ------
    InvalidGameError
        The game has a cross weight ``N``
        (:func:`~lqverify.game.require_no_cross_term`).
    InvalidPolicyError
        ``K`` or ``L`` has the wrong shape or a non-finite entry.
    NotStabilizingError
        ``rho(A - B K - C L) >= 1``.

    Examples
    --------
    >>> from lqverify import paper_case, solve_gare
    >>> g = paper_case(1)
    >>> sol = solve_gare(g)
    >>> ev = evaluate(g, sol.K, sol.L)
    >>> bool(abs(ev.cost - sol.value) <= 1e-10 * sol.value)
    True
    """
    require_no_cross_term(game, "evaluate()")
    K, L = validate_policy(game, K, L)
    A_cl = game.A - game.B @ K - game.C @ L
    stein, rho = _stable_solver(A_cl)
    Q_KL = _Q_KL(game, K, L)
    P = stein.solve_transposed(Q_KL)
    Sigma = stein.solve(game.Sigma0)
    res_P, res_S = _residual_P(A_cl, Q_KL, P), _residual_Sigma(A_cl, game.Sigma0, Sigma)
    if not max(res_P, res_S) <= FALLBACK_RESIDUAL and stein.method != "smith":
        # an ill-conditioned Kronecker or Cayley solve: the Smith iteration,
        # kept where its residuals are smaller
        smith = _smith(A_cl, rho)
        P2, S2 = smith.solve_transposed(Q_KL), smith.solve(game.Sigma0)
        r2 = _residual_P(A_cl, Q_KL, P2), _residual_Sigma(A_cl, game.Sigma0, S2)
        if max(r2) < max(res_P, res_S) or not np.isfinite(max(res_P, res_S)):
            P, Sigma, (res_P, res_S) = P2, S2, r2
    E = _E(game, K, L, P)
    F = _F(game, K, L, P)
    return PolicyEvaluation(
        K=K,
        L=L,
        A_cl=A_cl,
        spectral_radius=rho,
        P=P,
        Sigma=Sigma,
        cost=float(np.trace(P @ game.Sigma0)),
        E=E,
        F=F,
        grad_K=2.0 * E @ Sigma,
        grad_L=2.0 * F @ Sigma,
        residual=max(res_P, res_S),
    )


def cost(
    game: ZeroSumLQGame, K: Any, L: Any, *, unstable: Literal["raise", "inf"] = "raise"
) -> float:
    """``C(K, L) = tr(P_{K,L} Sigma0)``.

    Parameters
    ----------
    game : ZeroSumLQGame
        The game.
    K : array_like, shape (m1, d)
        Player 1's gain (``u = -K x``).
    L : array_like, shape (m2, d)
        Player 2's gain (``v = -L x``).
    unstable : {"raise", "inf"}, default "raise"
        For a non-stabilizing pair, raise :class:`NotStabilizingError`
        or return ``+inf``.  (``+inf`` is the natural value for player 1's
        view; for player 2 the sum may also diverge to ``-inf``, so callers
        that maximize should keep the default.)

    Returns
    -------
    float
        ``C(K, L)``, or ``inf`` for a non-stabilizing pair when
        ``unstable="inf"``.

    Raises
    ------
    InvalidGameError
        The game has a cross weight ``N``
        (:func:`~lqverify.game.require_no_cross_term`).
    InvalidOptionError
        ``unstable`` is neither ``"raise"`` nor ``"inf"``.
    InvalidPolicyError
        ``K`` or ``L`` has the wrong shape or a non-finite entry.
    NotStabilizingError
        ``rho(A - B K - C L) >= 1`` and ``unstable="raise"``.
    """
    require_no_cross_term(game, "cost()")
    if unstable not in ("raise", "inf"):
        raise InvalidOptionError(f"unstable must be 'raise' or 'inf'; got {unstable!r}")
    K, L = validate_policy(game, K, L)
    A_cl = game.A - game.B @ K - game.C @ L
    try:
        stein, _ = _stable_solver(A_cl)
    except NotStabilizingError:
        if unstable == "inf":
            return float("inf")
        raise
    return float(np.trace(stein.solve_transposed(_Q_KL(game, K, L)) @ game.Sigma0))


def W_matrix(game: ZeroSumLQGame, P: np.ndarray) -> np.ndarray:
    r"""``W = Rv - C^T [P - P B (Ru + B^T P B)^{-1} B^T P] C`` (``eq:define_wll``).

    With ``P = P_{K(L),L}`` this is the paper's ``W_L``, the Gauss-Newton
    preconditioner of the outer loop; see :func:`lqverify.riccati.solve_inner`,
    which returns it for a given ``L``.

    Parameters
    ----------
    game : ZeroSumLQGame
        The game.
    P : ndarray, shape (d, d)
        A symmetric matrix, usually ``P_{K(L),L}`` (not validated).

    Returns
    -------
    ndarray, shape (m2, m2)
        ``W``, symmetrized.

    Raises
    ------
    InvalidGameError
        The game has a cross weight ``N``
        (:func:`~lqverify.game.require_no_cross_term`).
    numpy.linalg.LinAlgError
        ``Ru + B^T P B`` is singular.
    """
    require_no_cross_term(game, "W_matrix()")
    B, C = game.B, game.C
    PB = P @ B
    inner = P - PB @ np.linalg.solve(game.Ru + B.T @ PB, PB.T)
    return symmetrize(game.Rv - C.T @ inner @ C)


def evaluation_from_solutions(
    game: ZeroSumLQGame, K: np.ndarray, L: np.ndarray, P: np.ndarray, Sigma: np.ndarray, *,
    A_cl: np.ndarray | None = None, spectral_radius: float | None = None,
) -> PolicyEvaluation:
    """A :class:`PolicyEvaluation` from ``P_{K,L}`` and ``Sigma_{K,L}`` that
    the caller already solved for (e.g. :func:`lqverify.riccati.solve_inner`),
    so the two Lyapunov equations are not solved twice.  The residuals are
    recomputed, so a wrong ``P`` or ``Sigma`` shows up in ``residual``.

    Parameters
    ----------
    game : ZeroSumLQGame
        The game.
    K : array_like, shape (m1, d)
        Player 1's gain (``u = -K x``).
    L : array_like, shape (m2, d)
        Player 2's gain (``v = -L x``).
    P : ndarray, shape (d, d)
        ``P_{K,L}`` as solved by the caller (trusted, checked only through
        the residual).
    Sigma : ndarray, shape (d, d)
        ``Sigma_{K,L}`` likewise.
    A_cl : ndarray, shape (d, d), or None, default None
        ``A - B K - C L`` when the caller has it for this pair (not
        recomputed then); ``None`` computes it.
    spectral_radius : float or None, default None
        ``rho(A_cl)`` when the caller has it (not recomputed then);
        ``None`` computes it.

    Returns
    -------
    PolicyEvaluation
        Built from ``P`` and ``Sigma``; ``residual`` is the larger
        relative residual of the two Lyapunov equations at them.

    Raises
    ------
    InvalidGameError
        The game has a cross weight ``N``
        (:func:`~lqverify.game.require_no_cross_term`).
    InvalidPolicyError
        ``K`` or ``L`` has the wrong shape or a non-finite entry.
    NotStabilizingError
        ``rho(A - B K - C L) >= 1``.
    """
    require_no_cross_term(game, "evaluation_from_solutions()")
    K, L = validate_policy(game, K, L)
    if A_cl is None:
        A_cl = game.A - game.B @ K - game.C @ L
    rho = _require_stable(A_cl, spectral_radius)
    res_P = _residual_P(A_cl, _Q_KL(game, K, L), P)
    res_S = _residual_Sigma(A_cl, game.Sigma0, Sigma)
    E = _E(game, K, L, P)
    F = _F(game, K, L, P)
    return PolicyEvaluation(
        K=K, L=L, A_cl=A_cl, spectral_radius=rho, P=P, Sigma=Sigma,
        cost=float(np.trace(P @ game.Sigma0)), E=E, F=F,
        grad_K=2.0 * E @ Sigma, grad_L=2.0 * F @ Sigma, residual=max(res_P, res_S),
    )
