r"""The players' best responses: ``K(L)`` (the inner problem) and ``L(K)``.

Player 1 against a fixed ``L`` (``equ:Inner_Riccati``, ``equ:KL_def``)
faces the LQR problem with ``A_L = A - C L`` and ``Q_L = Q - L^T Rv L``;
its stabilizing Riccati solution is ``P_L* = P_{K(L),L}`` and
``K(L) = (Ru + B^T P B)^{-1} B^T P A_L``.  Player 2 against a fixed
``K`` maximizes with ``A_K = A - B K``, ``Q_K = Q + K^T Ru K`` and the
weight ``-Rv``: ``P_K* = P_{K,L(K)}``, ``L(K) = -(Rv - C^T P C)^{-1}
C^T P A_K``, which needs ``Rv - C^T P_K* C > 0`` (else player 2 gains
without bound).  Both are :func:`lqverify.riccati.dare.solve_dare`
(doubling, QZ fallback, Newton polish only above target) on those
data, and both return a :class:`BestResponse`.

(The paper's display of ``equ:Inner_Riccati`` writes ``C`` where ``B`` is
meant in the quadratic term; the code uses ``B``.)
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import Any, Literal

import numpy as np

from .. import policy as _policy
from .._linalg import min_eig, spectral_radius, symmetrize
from .._threads import limit_blas_by_size
from ..errors import InnerProblemError, NoStabilizingSolutionError
from ..game import ZeroSumLQGame, require_no_cross_term
from ..stein import SteinSolver
from ..validation import Q_L, check_choice, check_int, validate_gain
from .dare import METHODS, NON_SOLUTION_RESIDUAL, dare_gains, dare_residual, newton_polish, solve_dare

__all__ = [
    "BestResponse",
    "InnerSolution",
    "best_response_K",
    "best_response_L",
    "solve_inner",
    "inner_riccati_residual",
]

@dataclass(frozen=True, eq=False)
class BestResponse:
    r"""One player's best response to the other's fixed gain.

    Attributes
    ----------
    responder : {1, 2}
        1: ``K = K(L)`` for the given ``L`` (the inner problem);
        2: ``L = L(K)`` for the given ``K``.
    K : ndarray, shape (m1, d)
        Player 1's gain: ``K(L)`` (responder 1) or the given ``K``.
    L : ndarray, shape (m2, d)
        Player 2's gain: the given ``L`` or ``L(K)`` (responder 2).
    P : ndarray, shape (d, d)
        ``P_{K,L}`` at the best response: ``P_L*`` (responder 1) or
        ``P_K*`` (responder 2).
    cost : float
        ``tr(P Sigma0)``: ``C~(L)`` for responder 1, ``max_L C(K, L)``
        for responder 2.
    W : ndarray
        The outer Gauss-Newton matrix.  Responder 1: ``W_L = Rv - C^T
        [P - P B (Ru + B^T P B)^{-1} B^T P] C`` (``eq:define_wll``),
        shape (m2, m2); responder 2: ``Ru + B^T [P + P C (Rv - C^T P C)^{-1}
        C^T P] B``, shape (m1, m1).
    spectral_radius : float
        ``rho(A - B K - C L)``.
    residual : float
        Relative residual of the best response's Riccati equation.
    converged : bool
        Always ``True`` (a best response that failed raises instead).
    status : str
        Always ``"converged"``.
    iterations : int
        Doubling steps (0 for QZ) plus Newton steps, as for
        :class:`lqverify.riccati.dare.RiccatiSolution`.
    method : str
        As for :class:`lqverify.riccati.dare.RiccatiSolution`; for
        responder 1 also ``"newton"`` when both Riccati solvers failed
        and Newton steps from ``K = 0`` (``A - C L`` stable) found ``P``.
    message : str
        Why a fallback was taken, if one was.
    A_cl : ndarray, shape (d, d)
        ``A - B K - C L``.
    stein : SteinSolver
        The factorization of ``A_cl`` (computed on first use).
    Sigma : ndarray, shape (d, d)
        ``Sigma_{K,L}`` (computed on first use).
    grad : ndarray
        The nested gradient of the outer player (computed on first use):
        ``2 F_{K(L),L} Sigma``, shape (m2, d), for responder 1 and
        ``2 E_{K,L(K)} Sigma``, shape (m1, d), for responder 2.
    evaluation : PolicyEvaluation
        The full :class:`lqverify.policy.PolicyEvaluation` at ``(K, L)``
        (computed on first use).

    Notes
    -----
    ``Sigma``, ``grad`` and ``evaluation`` share one factorization of
    ``A_cl`` (``stein``).  Instances are built by :func:`best_response_K`
    and :func:`best_response_L`; the private field ``_game`` is the game
    they were computed for.
    """

    responder: int
    K: np.ndarray
    L: np.ndarray
    P: np.ndarray
    cost: float
    W: np.ndarray
    spectral_radius: float
    residual: float
    converged: bool
    status: str
    iterations: int
    method: str
    message: str
    A_cl: np.ndarray = field(repr=False)
    _game: ZeroSumLQGame = field(repr=False)

    @cached_property
    def stein(self) -> SteinSolver:
        """The factorization of ``A_cl`` that ``Sigma`` (and any other Stein
        equation of this closed loop, e.g. a certificate's witness) uses."""
        return SteinSolver(self.A_cl)

    @cached_property
    def Sigma(self) -> np.ndarray:
        """``Sigma_{K,L}``, shape (d, d)."""
        return self.stein.solve(self._game.Sigma0)

    @cached_property
    def grad(self) -> np.ndarray:
        """The outer player's nested gradient (Section 4): ``nabla_L C~(L)``
        (responder 1), shape (m2, d), or ``nabla_K max_L C(K, L)``
        (responder 2), shape (m1, d)."""
        if self.responder == 1:
            return _nested_gradient(self._game, self.L, self.P, self.Sigma)
        return 2.0 * _policy._E(self._game, self.K, self.L, self.P) @ self.Sigma

    @cached_property
    def evaluation(self) -> _policy.PolicyEvaluation:
        """Policy evaluation at ``(K, L)`` from the P and Sigma already
        solved for (no further Stein solve)."""
        return _policy.evaluation_from_solutions(
            self._game, self.K, self.L, self.P, self.Sigma, A_cl=self.A_cl,
            spectral_radius=self.spectral_radius)


#: The inner problem's result (the name used before player 2's best
#: response shared the type).
InnerSolution = BestResponse


def inner_riccati_residual(game: ZeroSumLQGame, L: np.ndarray, P: np.ndarray) -> float:
    """Relative residual of ``equ:Inner_Riccati`` at ``P`` for the given ``L``.

    The DARE of ``(A - C L, B, Q - L^T Rv L, Ru)``, measured by
    :func:`lqverify.riccati.dare.dare_residual`.

    Parameters
    ----------
    game : ZeroSumLQGame
        The game.
    L : ndarray, shape (m2, d)
        Player 2's fixed gain (not validated).
    P : ndarray, shape (d, d)
        The candidate ``P_L*``.

    Returns
    -------
    float
        The relative residual.

    Raises
    ------
    InvalidGameError
        The game has a cross weight ``N``
        (:func:`~lqverify.game.require_no_cross_term`).
    numpy.linalg.LinAlgError
        ``Ru + B^T P B`` is singular.
    """
    require_no_cross_term(game, "inner_riccati_residual()")
    return dare_residual(game.A - game.C @ L, game.B, Q_L(game, L), game.Ru, P)


def _nested_gradient(game: ZeroSumLQGame, L: np.ndarray, P: np.ndarray, Sigma: np.ndarray) -> np.ndarray:
    """The paper's closed form of ``nabla_L C~(L)`` (Section 4)."""
    A, B, C = game.A, game.B, game.C
    PB = P @ B
    Minv_BtP = np.linalg.solve(game.Ru + B.T @ PB, PB.T)
    first = (-game.Rv + C.T @ P @ C - C.T @ PB @ Minv_BtP @ C) @ L
    second = C.T @ P @ (A - B @ (Minv_BtP @ A))
    return 2.0 * (first - second) @ Sigma


def _check_options(method: Any, max_newton: Any) -> None:
    check_int("max_newton", max_newton)
    check_choice("method", method, METHODS)


@limit_blas_by_size
def best_response_K(game: ZeroSumLQGame, L: Any, *, method: Literal["auto", "sda", "qz"] = "auto",
                    max_newton: int = 50) -> BestResponse:
    r"""Player 1's best response to ``L``: ``P_L*``, ``K(L)`` and the nested
    gradient (the inner problem, ``equ:Inner_Riccati``, ``equ:KL_def``).

    ``P_L*`` is the stabilizing solution of the DARE of ``(A - C L, B,
    Q - L^T Rv L, Ru)``; when its residual is above target it is polished
    by Newton (Hewer) steps ``P <- P_{K(P), L}``.

    Parameters
    ----------
    game : ZeroSumLQGame
        The game.
    L : array_like, shape (m2, d)
        Player 2's fixed gain (``v = -L x``).
    method : {"auto", "sda", "qz"}, default "auto"
        As for :func:`lqverify.riccati.dare.solve_dare`.
    max_newton : int, default 50
        Cap on the Newton polishing steps.

    Returns
    -------
    BestResponse
        ``responder == 1``: ``K = K(L)``, ``P = P_L*``, ``cost = C~(L)``,
        ``W = W_L`` and, on first use, the nested gradient ``grad``.

    Raises
    ------
    InvalidGameError
        The game has a cross weight ``N``
        (:func:`~lqverify.game.require_no_cross_term`).
    InvalidOptionError
        ``max_newton`` is not a positive integer or ``method`` is not one
        of ``"auto"``, ``"sda"``, ``"qz"``.
    InvalidPolicyError
        ``L`` has the wrong shape or a non-finite entry.
    InnerProblemError
        The inner LQR has no stabilizing solution with ``Ru + B^T P B > 0``
        (for example when ``L`` is far outside ``Omega``), or the best
        ``P`` found has a relative residual above
        ``NON_SOLUTION_RESIDUAL``.

    Examples
    --------
    >>> from lqverify import paper_case, solve_gare
    >>> g = paper_case(1)
    >>> br = best_response_K(g, solve_gare(g).L)
    >>> br.method, bool(br.residual < 1e-13), bool(br.spectral_radius < 1)
    ('sda', True, True)
    """
    require_no_cross_term(game, "best_response_K()")
    _check_options(method, max_newton)
    L = validate_gain(game, L, "L")
    A_L = game.A - game.C @ L
    Q_L_ = Q_L(game, L)
    try:
        sol = solve_dare(A_L, game.B, Q_L_, game.Ru, method=method, max_newton=max_newton)
        P, K, A_cl, rho = sol.P, sol.F, sol.A_cl, sol.spectral_radius
        residual, its, used, note = sol.residual, sol.iterations, sol.method, sol.message
    except (NoStabilizingSolutionError, np.linalg.LinAlgError) as exc:
        if not spectral_radius(A_L) < 1.0:
            raise InnerProblemError(
                f"the inner LQR for this L has no stabilizing solution ({exc})"
            ) from None
        # Found by hypothesis: QZ gives up on some badly scaled A_L
        # (entries 1e10 beside 1e-12) on which K = 0 is stabilizing, so
        # Newton (Hewer) can start from P_{0,L}.
        P0 = SteinSolver(A_L).solve_transposed(Q_L_)
        R = game.Ru
        P, residual, its = newton_polish(A_L, game.B, Q_L_, R, P0, max_iter=max_newton,
                                         residual=float("inf"))
        K = dare_gains(A_L, game.B, R, P)
        A_cl = A_L - game.B @ K
        rho = spectral_radius(A_cl)
        used, note = "newton", f"Riccati solvers failed ({exc}); Newton from K = 0"
    M = game.Ru + game.B.T @ P @ game.B
    if not min_eig(M) > 0:
        raise InnerProblemError(
            f"Ru + B^T P_L B is not positive definite (lambda_min = {min_eig(M):.6g}); "
            "the inner problem is unbounded below for this L"
        )
    if not rho < 1.0:
        raise InnerProblemError(
            f"the inner Riccati solution is not stabilizing (rho = {rho:.6g})"
        )
    if not residual <= NON_SOLUTION_RESIDUAL:
        raise InnerProblemError(
            f"the inner Riccati solver found no solution for this L (relative residual "
            f"{residual:.3g} after {max_newton} Newton steps)"
        )
    return BestResponse(
        responder=1, K=K, L=L, P=P, cost=float(np.trace(P @ game.Sigma0)),
        W=_policy.W_matrix(game, P), spectral_radius=rho, residual=residual, converged=True,
        status="converged", iterations=its, method=used, message=note, A_cl=A_cl, _game=game)


def solve_inner(game: ZeroSumLQGame, L: Any, *, max_newton: int = 50,
                method: Literal["auto", "sda", "qz"] = "auto") -> BestResponse:
    r"""Solve the inner problem for a fixed ``L``: ``P_L*``, ``K(L)`` and the
    nested gradient.  The same as :func:`best_response_K`.

    Parameters
    ----------
    game : ZeroSumLQGame
        The game.
    L : array_like, shape (m2, d)
        Player 2's fixed gain (``v = -L x``).
    max_newton : int, default 50
        Cap on the Newton polishing steps.
    method : {"auto", "sda", "qz"}, default "auto"
        As for :func:`lqverify.riccati.dare.solve_dare`.

    Returns
    -------
    BestResponse
        As :func:`best_response_K` returns it (``responder == 1``).

    Raises
    ------
    InvalidGameError
        The game has a cross weight ``N``
        (:func:`~lqverify.game.require_no_cross_term`).
    InvalidOptionError
        ``max_newton`` is not a positive integer or ``method`` is not one
        of ``"auto"``, ``"sda"``, ``"qz"``.
    InvalidPolicyError
        ``L`` has the wrong shape or a non-finite entry.
    InnerProblemError
        The inner LQR has no stabilizing solution with ``Ru + B^T P B > 0``
        (for example when ``L`` is far outside ``Omega``).
    """
    require_no_cross_term(game, "solve_inner()")
    return best_response_K(game, L, method=method, max_newton=max_newton)


@limit_blas_by_size
def best_response_L(game: ZeroSumLQGame, K: Any, *, method: Literal["auto", "sda", "qz"] = "auto",
                    max_newton: int = 50) -> BestResponse:
    r"""Player 2's best response to ``K``: ``P_K*`` and ``L(K)``.

    ``P_K*`` is the stabilizing solution of the DARE of ``(A - B K, C,
    Q + K^T Ru K, -Rv)``,

    .. math::

        P = Q_K + A_K^T P A_K + A_K^T P C (Rv - C^T P C)^{-1} C^T P A_K,

    and ``L(K) = -(Rv - C^T P C)^{-1} C^T P A_K``.  It is player 2's best
    response only when ``Rv - C^T P_K* C > 0``.

    Parameters
    ----------
    game : ZeroSumLQGame
        The game.
    K : array_like, shape (m1, d)
        Player 1's fixed gain (``u = -K x``).
    method : {"auto", "sda", "qz"}, default "auto"
        As for :func:`lqverify.riccati.dare.solve_dare`.
    max_newton : int, default 50
        Cap on the Newton polishing steps.

    Returns
    -------
    BestResponse
        ``responder == 2``: ``L = L(K)``, ``P = P_K*``,
        ``cost = max_L C(K, L)``, ``W = Ru + B^T [P + P C (Rv - C^T P C)^{-1}
        C^T P] B``.

    Raises
    ------
    InvalidGameError
        The game has a cross weight ``N``
        (:func:`~lqverify.game.require_no_cross_term`).
    InvalidOptionError
        ``max_newton`` is not a positive integer or ``method`` is not one
        of ``"auto"``, ``"sda"``, ``"qz"``.
    InvalidPolicyError
        ``K`` has the wrong shape or a non-finite entry.
    NoStabilizingSolutionError
        ``A - B K`` is not stable (then ``v = 0`` already gives player 2 an
        infinite cost, so the supremum is not attained by any ``L``), no
        stabilizing solution, or one whose relative residual is above
        ``NON_SOLUTION_RESIDUAL``, or ``Rv - C^T P C`` is not positive
        definite (player 2 can gain without bound against ``K``).

    Examples
    --------
    >>> from lqverify import paper_case, solve_gare
    >>> g = paper_case(1)
    >>> sol = solve_gare(g)
    >>> br = best_response_L(g, sol.K)
    >>> bool(abs(br.cost - sol.value) <= 1e-12 * sol.value)
    True
    """
    require_no_cross_term(game, "best_response_L()")
    _check_options(method, max_newton)
    K = validate_gain(game, K, "K")
    A_K = game.A - game.B @ K
    rho_K = spectral_radius(A_K)
    if not rho_K < 1.0:
        raise NoStabilizingSolutionError(
            f"u = -K x does not stabilize A - B K (rho = {rho_K:.6g}): against it player 2 gets an "
            "infinite cost already with v = 0, so sup_v C(K, v) is infinite")
    Q_K = symmetrize(game.Q + K.T @ game.Ru @ K)
    try:
        sol = solve_dare(A_K, game.C, Q_K, -game.Rv, method=method, max_newton=max_newton)
    except NoStabilizingSolutionError as exc:
        raise NoStabilizingSolutionError(
            f"player 2's problem against K has no stabilizing Riccati solution ({exc})"
        ) from None
    P = sol.P
    Wv = game.Rv - game.C.T @ P @ game.C
    lam = min_eig(Wv)
    if not lam > 0:
        raise NoStabilizingSolutionError(
            f"Rv - C^T P_K C is not positive definite (lambda_min = {lam:.6g}): player 2 can "
            "gain without bound against K"
        )
    if not (sol.converged and sol.residual <= NON_SOLUTION_RESIDUAL):
        raise NoStabilizingSolutionError(
            f"player 2's Riccati solution against K is not stabilizing or not a solution "
            f"(rho = {sol.spectral_radius:.6g}, relative residual {sol.residual:.3g})"
        )
    PC = P @ game.C
    Wk = symmetrize(game.Ru + game.B.T @ (P + PC @ np.linalg.solve(Wv, PC.T)) @ game.B)
    return BestResponse(
        responder=2, K=K, L=sol.F, P=P, cost=float(np.trace(P @ game.Sigma0)), W=Wk,
        spectral_radius=sol.spectral_radius, residual=sol.residual, converged=True,
        status="converged", iterations=sol.iterations, method=sol.method, message=sol.message,
        A_cl=sol.A_cl, _game=game)
