r"""The exact solution of the game: the generalized algebraic Riccati
equation (GARE) and the inner LQR problem for a fixed ``L``.

GARE (``equ:P_GARE``).  With the stacked input ``G = [B C]`` and
``R = diag(Ru, -Rv)`` the GARE is the discrete algebraic Riccati equation

.. math::

    P = A^T P A + Q - A^T P G (R + G^T P G)^{-1} G^T P A,

and the gains ``[K*; L*] = (R + G^T P G)^{-1} G^T P A`` are the Schur
complement forms ``equ:K_GARE`` and ``equ:L_GARE``.  The *stabilizing*
solution (``rho(A - B K* - C L*) < 1``) is computed by scipy's
``solve_discrete_are`` (a QZ method on the extended symplectic pencil,
which accepts the indefinite ``R``), polished by Newton's method on the
GARE, and cross-checked by an independent Newton run started from the
LQR solution with player 2 absent.  Under Assumption 1 (i) the
stabilizing solution is the minimal positive definite one the paper
calls ``P*`` (Başar & Bernhard 2008, Stoorvogel & Weeren 1994).

Beware: a stabilizing, even positive definite, solution can exist while
``Rv - C^T P C`` is not positive definite.  Such a game has no value in
the paper's sense; :func:`solve_gare` reports it as failing Assumption
1 (i) (``status = "assumption_i_fails"``) rather than as solved.

Inner problem (``equ:Inner_Riccati``, ``equ:KL_def``).  For a fixed
``L`` player 1 faces the LQR problem with ``A_L = A - C L`` and
``Q_L = Q - L^T Rv L``; :func:`solve_inner` returns ``P_L* = P_{K(L),L}``,
``K(L)``, ``Sigma_{K(L),L}``, ``W_L`` and the nested gradient
``nabla_L C~(L)``.  (The paper's display of ``equ:Inner_Riccati`` writes
``C`` where ``B`` is meant in the quadratic term; the code uses ``B``.)
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg

from ._linalg import min_eig, relative_residual, solve_stein, spectral_radius, symmetrize
from .errors import (
    AssumptionError,
    InnerProblemError,
    InvalidOptionError,
    NoStabilizingSolutionError,
)
from .game import ZeroSumLQGame
from .policy import W_matrix, validate_policy

__all__ = [
    "gare_residual",
    "gare_gains",
    "AssumptionReport",
    "assumption_report",
    "CrossCheck",
    "GameSolution",
    "solve_gare",
    "InnerSolution",
    "solve_inner",
    "inner_riccati_residual",
]

#: Newton stops when the relative change of P falls below this many
#: machine epsilons (it converges quadratically, so a few steps suffice).
NEWTON_STOP_EPS = 8.0
#: A Riccati "solution" whose relative residual after Newton polishing is
#: above this is not a solution (a genuine one polishes to ~1e-16; this
#: leaves room for condition numbers up to ~1e8).
NON_SOLUTION_RESIDUAL = 1e-8
#: Hewer's iteration for the inner problem stops once the relative residual
#: is this many ulps.
INNER_STOP_EPS = 64.0


def _stacked(game: ZeroSumLQGame) -> tuple[np.ndarray, np.ndarray]:
    G = np.hstack([game.B, game.C])
    R = scipy.linalg.block_diag(game.Ru, -game.Rv)
    return G, R


def _gare_terms(game: ZeroSumLQGame, P: np.ndarray):
    G, R = _stacked(game)
    H = R + G.T @ P @ G
    GPA = G.T @ P @ game.A
    gains = np.linalg.solve(H, GPA)
    AtPA = game.A.T @ P @ game.A
    correction = GPA.T @ gains
    return AtPA, correction, gains


def gare_residual(game: ZeroSumLQGame, P: np.ndarray) -> float:
    r"""Relative residual of the GARE ``equ:P_GARE`` at ``P``.

    .. math::

        \frac{\|A^T P A + Q - A^T P G H^{-1} G^T P A - P\|_F}
             {\|A^T P A\|_F + \|Q\|_F + \|A^T P G H^{-1} G^T P A\|_F + \|P\|_F},
        \qquad H = R + G^T P G.
    """
    AtPA, correction, _ = _gare_terms(game, P)
    res = AtPA + game.Q - correction - P
    return relative_residual(res, AtPA, game.Q, correction, P)


def gare_gains(game: ZeroSumLQGame, P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``K*`` and ``L*`` from ``P`` by the paper's formulas ``equ:K_GARE``,
    ``equ:L_GARE`` (Schur complements of the block matrix ``R + G^T P G``).

    Returns
    -------
    K : ndarray, shape (m1, d)
    L : ndarray, shape (m2, d)
    """
    A, B, C, Ru, Rv = game.A, game.B, game.C, game.Ru, game.Rv
    BPB, BPC, CPC = B.T @ P @ B, B.T @ P @ C, C.T @ P @ C
    BPA, CPA = B.T @ P @ A, C.T @ P @ A
    Mv = -Rv + CPC
    Mu = Ru + BPB
    K = np.linalg.solve(
        Mu - BPC @ np.linalg.solve(Mv, BPC.T), BPA - BPC @ np.linalg.solve(Mv, CPA)
    )
    L = np.linalg.solve(
        Mv - BPC.T @ np.linalg.solve(Mu, BPC), CPA - BPC.T @ np.linalg.solve(Mu, BPA)
    )
    return K, L


def _newton_step(game: ZeroSumLQGame, P: np.ndarray):
    """One Newton (Hewer-Kleinman) step: gains from P, then P_{K,L}."""
    _, _, gains = _gare_terms(game, P)
    K, L = gains[: game.m1], gains[game.m1 :]
    A_cl = game.A - game.B @ K - game.C @ L
    rho = spectral_radius(A_cl)
    if not rho < 1.0:
        return None, rho
    Q_KL = symmetrize(game.Q + K.T @ game.Ru @ K - L.T @ game.Rv @ L)
    return solve_stein(A_cl.T, Q_KL), rho


def _newton(game: ZeroSumLQGame, P0: np.ndarray, *, max_iter: int):
    """Newton's method on the GARE from ``P0``.

    Returns ``(P, iterations, converged)``; stops when the relative change
    of ``P`` reaches rounding level or the residual stops decreasing.
    """
    P = P0
    res = gare_residual(game, P)
    for it in range(1, max_iter + 1):
        try:
            P_new, _ = _newton_step(game, P)
        except np.linalg.LinAlgError:
            return P, it, False
        if P_new is None or not np.all(np.isfinite(P_new)):
            return P, it, False
        res_new = gare_residual(game, P_new)
        change = np.linalg.norm(P_new - P) / max(np.linalg.norm(P_new), np.finfo(float).tiny)
        if res_new <= res:
            P, res = P_new, res_new
        if change <= NEWTON_STOP_EPS * np.finfo(float).eps or res_new > res:
            return P, it, True
    return P, max_iter, False


@dataclass(frozen=True)
class AssumptionReport:
    """Assumption 1 (``assum:invertibility``) at a GARE solution, with margins.

    (i) holds when ``P* > 0``, ``Rv - C^T P* C > 0`` and ``(K*, L*)`` is
    stabilizing; (ii) when ``Q - L*^T Rv L* > 0``.  Each margin is a
    smallest eigenvalue (``1 - rho`` for stability), so its sign says
    whether the condition holds and its size by how much.
    """

    P_min_eig: float
    Rv_minus_CtPC_min_eig: float
    spectral_radius: float
    Q_minus_LtRvL_min_eig: float

    @property
    def stabilizing(self) -> bool:
        """``rho(A - B K* - C L*) < 1``."""
        return self.spectral_radius < 1.0

    @property
    def i(self) -> bool:
        """Assumption 1 (i)."""
        return self.P_min_eig > 0 and self.Rv_minus_CtPC_min_eig > 0 and self.stabilizing

    @property
    def ii(self) -> bool:
        """Assumption 1 (ii)."""
        return self.Q_minus_LtRvL_min_eig > 0

    def failures(self) -> list[str]:
        """One message per failed condition, saying by how much it fails."""
        out = []
        if not self.P_min_eig > 0:
            out.append(f"Assumption 1 (i) fails: P* is not positive definite "
                       f"(lambda_min(P*) = {self.P_min_eig:.6g})")
        if not self.Rv_minus_CtPC_min_eig > 0:
            out.append(f"Assumption 1 (i) fails: Rv - C^T P* C is not positive definite "
                       f"(lambda_min = {self.Rv_minus_CtPC_min_eig:.6g})")
        if not self.stabilizing:
            out.append(f"Assumption 1 (i) fails: (K*, L*) is not stabilizing "
                       f"(rho = {self.spectral_radius:.6g})")
        if not self.ii:
            out.append(f"Assumption 1 (ii) fails: Q - L*^T Rv L* is not positive definite "
                       f"(lambda_min = {self.Q_minus_LtRvL_min_eig:.6g})")
        return out

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready form (keys as in ``lqverify solve --json``)."""
        return {
            "i": self.i,
            "ii": self.ii,
            "P_min_eig": self.P_min_eig,
            "Rv_minus_CtPC_min_eig": self.Rv_minus_CtPC_min_eig,
            "spectral_radius": self.spectral_radius,
            "stabilizing": self.stabilizing,
            "Q_minus_LtRvL_min_eig": self.Q_minus_LtRvL_min_eig,
        }


def assumption_report(game: ZeroSumLQGame, P: np.ndarray, K: np.ndarray, L: np.ndarray) -> AssumptionReport:
    """Evaluate Assumption 1 at ``(P, K, L)``."""
    return AssumptionReport(
        P_min_eig=min_eig(P),
        Rv_minus_CtPC_min_eig=min_eig(game.Rv - game.C.T @ P @ game.C),
        spectral_radius=spectral_radius(game.A - game.B @ K - game.C @ L),
        Q_minus_LtRvL_min_eig=min_eig(game.Q - L.T @ game.Rv @ L),
    )


@dataclass(frozen=True)
class CrossCheck:
    """An independent solve of the GARE compared with the primary one.

    Attributes
    ----------
    method : str
        What was run.
    converged : bool
        Whether it reached a stabilizing fixed point.
    iterations : int
    residual : float
        Its relative GARE residual.
    relative_difference : float
        ``||P_check - P||_F / ||P||_F``.
    """

    method: str
    converged: bool
    iterations: int
    residual: float
    relative_difference: float


@dataclass(frozen=True, eq=False)
class GameSolution:
    """The stabilizing solution of the GARE and what it says about the game.

    Attributes
    ----------
    P, K, L : ndarray
        ``P*`` (d, d), ``K*`` (m1, d), ``L*`` (m2, d).
    value : float
        ``tr(P* Sigma0)``: the value of the game when Assumption 1 (i)
        holds (``status == "solved"``); otherwise only the cost of
        ``(K*, L*)``.
    spectral_radius : float
        ``rho(A - B K* - C L*)``.
    riccati_residual : float
        Relative GARE residual (see :func:`gare_residual`).
    assumption : AssumptionReport
    cross_check : CrossCheck
    converged : bool
        The Riccati solve succeeded to rounding level.
    status : str
        ``"solved"`` or ``"assumption_i_fails"``.
    message : str
    """

    P: np.ndarray
    K: np.ndarray
    L: np.ndarray
    value: float
    spectral_radius: float
    riccati_residual: float
    assumption: AssumptionReport
    cross_check: CrossCheck
    converged: bool
    status: str
    message: str

    @property
    def residual(self) -> float:
        """Alias of :attr:`riccati_residual`."""
        return self.riccati_residual

    def require_assumption(self, *, ii: bool = False) -> "GameSolution":
        """Return ``self`` if Assumption 1 (i) (and (ii) if asked) holds.

        Raises
        ------
        AssumptionError
            Naming the failed condition and its margin.
        """
        fails = [f for f in self.assumption.failures() if ii or "(ii)" not in f]
        if fails:
            raise AssumptionError("; ".join(fails))
        return self


def solve_gare(game: ZeroSumLQGame, *, max_newton: int = 50) -> GameSolution:
    r"""Solve the GARE ``equ:P_GARE`` for ``P*``, ``K*``, ``L*``.

    Parameters
    ----------
    game : ZeroSumLQGame
    max_newton : int, default 50
        Cap on the Newton iterations of the polish and of the cross-check
        (each converges quadratically, typically in 2 to 8 steps).

    Returns
    -------
    GameSolution
        ``status == "solved"`` when Assumption 1 (i) holds; otherwise
        ``"assumption_i_fails"`` with the reasons in ``message``.

    Raises
    ------
    NoStabilizingSolutionError
        No stabilizing solution of the GARE exists or could be computed
        (e.g. ``(A, [B C])`` not stabilizable, or eigenvalues of the
        symplectic pencil on the unit circle).

    Examples
    --------
    >>> from lqverify import paper_case
    >>> sol = solve_gare(paper_case(1))
    >>> sol.status, bool(sol.riccati_residual < 1e-12)
    ('solved', True)
    >>> round(sol.assumption.Q_minus_LtRvL_min_eig, 4)
    0.8739
    """
    if not (isinstance(max_newton, int) and max_newton >= 1):
        raise InvalidOptionError(f"max_newton must be a positive integer; got {max_newton!r}")
    G, R = _stacked(game)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            P0 = scipy.linalg.solve_discrete_are(game.A, G, game.Q, R)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise NoStabilizingSolutionError(
            f"the GARE has no stabilizing solution ({exc}); check that (A, [B C]) is "
            "stabilizable and that Rv is large enough"
        ) from None
    if not np.all(np.isfinite(P0)):
        raise NoStabilizingSolutionError("the GARE solver returned non-finite entries")
    P0 = symmetrize(P0)
    try:
        P, _, _ = _newton(game, P0, max_iter=max_newton)
        _, _, gains = _gare_terms(game, P)
    except np.linalg.LinAlgError:
        # Found by hypothesis (games strategy): scipy can return a P at which
        # R + G^T P G is singular, so the gains of equ:K_GARE do not exist.
        raise NoStabilizingSolutionError(
            "R + G^T P G = diag(Ru, -Rv) + [B C]^T P [B C] is singular at the computed "
            "GARE solution: the gains K*, L* are not defined"
        ) from None
    K, L = gains[: game.m1], gains[game.m1 :]
    residual = gare_residual(game, P)
    report = assumption_report(game, P, K, L)
    if not report.stabilizing:
        raise NoStabilizingSolutionError(
            f"the GARE solution found is not stabilizing (rho = {report.spectral_radius:.6g}); "
            "the game has no stabilizing saddle point"
        )
    # Rounding level for this problem: a few hundred ulps of the data.
    converged = residual <= 1e3 * np.finfo(float).eps * max(1.0, np.linalg.cond(R + G.T @ P @ G))
    if not residual <= NON_SOLUTION_RESIDUAL:
        # Found by hypothesis: on a game whose GARE has no real solution
        # (scalar, negative discriminant) scipy returns a P with residual
        # ~0.3 that Newton cannot repair; that is not a solution.
        raise NoStabilizingSolutionError(
            f"the GARE solver found no solution: the best P has relative GARE residual "
            f"{residual:.3g} after Newton polishing (the GARE may have no real solution, "
            "e.g. when Rv is too small)"
        )
    cross = _cross_check(game, P, max_iter=max_newton)
    fails = [f for f in report.failures() if "(ii)" not in f]
    if fails:
        status, message = "assumption_i_fails", "; ".join(fails)
    else:
        status = "solved"
        message = "stabilizing GARE solution; Assumption 1 (i) holds" + (
            ", (ii) holds" if report.ii else "; " + report.failures()[-1]
        )
    return GameSolution(
        P=P,
        K=K,
        L=L,
        value=float(np.trace(P @ game.Sigma0)),
        spectral_radius=report.spectral_radius,
        riccati_residual=residual,
        assumption=report,
        cross_check=cross,
        converged=bool(converged),
        status=status,
        message=message,
    )


def _cross_check(game: ZeroSumLQGame, P: np.ndarray, *, max_iter: int) -> CrossCheck:
    """Newton on the GARE from the LQR solution with player 2 absent.

    This start does not use the primary solution, so agreement is an
    independent confirmation of it.
    """
    method = "Newton on the GARE from the LQR solution of (A, B, Q, Ru)"
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            P_lqr = scipy.linalg.solve_discrete_are(game.A, game.B, game.Q, game.Ru)
        P_chk, its, ok = _newton(game, symmetrize(P_lqr), max_iter=max_iter)
    except (np.linalg.LinAlgError, ValueError):
        return CrossCheck(method, False, 0, float("inf"), float("inf"))
    diff = float(np.linalg.norm(P_chk - P) / np.linalg.norm(P))
    return CrossCheck(method, bool(ok), its, gare_residual(game, P_chk), diff)


# ---------------------------------------------------------------------------
# The inner problem for a fixed L
# ---------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class InnerSolution:
    r"""The inner LQR problem ``min_K C(K, L)`` for a fixed ``L``.

    Attributes
    ----------
    L : ndarray, shape (m2, d)
    P : ndarray, shape (d, d)
        ``P_L* = P_{K(L),L}``, the stabilizing solution of
        ``equ:Inner_Riccati``.
    K : ndarray, shape (m1, d)
        ``K(L) = (Ru + B^T P B)^{-1} B^T P (A - C L)`` (``equ:KL_def``).
    cost : float
        ``C~(L) = C(K(L), L) = tr(P_L* Sigma0)``.
    Sigma : ndarray, shape (d, d)
        ``Sigma_{K(L),L}``.
    W : ndarray, shape (m2, m2)
        ``W_L`` (``eq:define_wll``).
    grad : ndarray, shape (m2, d)
        The nested gradient ``nabla_L C~(L)`` (Section 4).
    spectral_radius : float
        ``rho(A - B K(L) - C L)``.
    residual : float
        Relative residual of the inner Riccati equation.
    """

    L: np.ndarray
    P: np.ndarray
    K: np.ndarray
    cost: float
    Sigma: np.ndarray
    W: np.ndarray
    grad: np.ndarray
    spectral_radius: float
    residual: float


def inner_riccati_residual(game: ZeroSumLQGame, L: np.ndarray, P: np.ndarray) -> float:
    """Relative residual of ``equ:Inner_Riccati`` at ``P`` for the given ``L``."""
    A_L = game.A - game.C @ L
    Q_L = game.Q - L.T @ game.Rv @ L
    BPA = game.B.T @ P @ A_L
    corr = BPA.T @ np.linalg.solve(game.Ru + game.B.T @ P @ game.B, BPA)
    AtPA = A_L.T @ P @ A_L
    return relative_residual(Q_L + AtPA - corr - P, Q_L, AtPA, corr, P)


def _nested_gradient(game: ZeroSumLQGame, L: np.ndarray, P: np.ndarray, Sigma: np.ndarray) -> np.ndarray:
    """The paper's closed form of ``nabla_L C~(L)`` (Section 4)."""
    A, B, C = game.A, game.B, game.C
    PB = P @ B
    Minv_BtP = np.linalg.solve(game.Ru + B.T @ PB, PB.T)
    first = (-game.Rv + C.T @ P @ C - C.T @ PB @ Minv_BtP @ C) @ L
    second = C.T @ P @ (A - B @ (Minv_BtP @ A))
    return 2.0 * (first - second) @ Sigma


def _hewer(game, L, A_L, Q_L, K, *, max_iter):
    """Hewer's iteration for ``equ:Inner_Riccati`` from a stabilizing ``K``.

    Each step solves ``equ:P_KL_Sol`` for ``(K, L)`` and sets ``K <- K(P)``
    (``equ:KL_def``); the iterates stay stabilizing and converge
    quadratically.  Returns ``(P, K, A_cl, rho, residual)`` for the best
    iterate (the smallest relative residual).
    """
    best = None
    for _ in range(max_iter):
        A_cl = A_L - game.B @ K
        rho = spectral_radius(A_cl)
        if not rho < 1.0:  # pragma: no cover - only at the stability boundary
            break
        P = solve_stein(A_cl.T, symmetrize(Q_L + K.T @ game.Ru @ K))
        K_new = np.linalg.solve(game.Ru + game.B.T @ P @ game.B, game.B.T @ P @ A_L)
        res = inner_riccati_residual(game, L, P)
        if best is not None and not res < best[0]:
            break
        best = (res, P, K_new)
        K = K_new
        if res <= INNER_STOP_EPS * np.finfo(float).eps:
            break  # rounding level: the usual case after one step
    if best is None:  # pragma: no cover - K was checked stabilizing
        raise InnerProblemError("K(L) is not stabilizing")
    residual, P, K = best
    A_cl = A_L - game.B @ K
    rho = spectral_radius(A_cl)
    if not rho < 1.0:  # pragma: no cover - only at the stability boundary
        raise InnerProblemError(f"K(L) is not stabilizing (rho = {rho:.6g})")
    return P, K, A_cl, rho, residual


def solve_inner(game: ZeroSumLQGame, L: Any, *, max_newton: int = 50) -> InnerSolution:
    r"""Solve the inner problem for a fixed ``L``: ``P_L*``, ``K(L)`` and the
    nested gradient.

    ``P_L*`` is the stabilizing solution of ``equ:Inner_Riccati``, the DARE
    of ``(A - C L, B, Q - L^T Rv L, Ru)``; it is polished by one Newton
    step (``P <- P_{K(P), L}``) so that ``P`` solves ``equ:P_KL_Sol`` for the
    pair ``(K(L), L)`` to rounding level.  Further Newton (Hewer) steps are
    taken while they reduce the residual, up to ``max_newton``.

    Raises
    ------
    InnerProblemError
        The inner LQR has no stabilizing solution with ``Ru + B^T P B > 0``
        (for example when ``L`` is far outside ``Omega``).
    """
    if not (isinstance(max_newton, int) and max_newton >= 1):
        raise InvalidOptionError(f"max_newton must be a positive integer; got {max_newton!r}")
    K0 = np.zeros((game.m1, game.d))
    _, L = validate_policy(game, K0, L)
    A_L = game.A - game.C @ L
    Q_L = symmetrize(game.Q - L.T @ game.Rv @ L)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            P = symmetrize(scipy.linalg.solve_discrete_are(A_L, game.B, Q_L, game.Ru))
        if not np.all(np.isfinite(P)):
            raise ValueError("non-finite entries")
    except (np.linalg.LinAlgError, ValueError) as exc:
        if not spectral_radius(A_L) < 1.0:
            raise InnerProblemError(
                f"the inner LQR for this L has no stabilizing solution ({exc})"
            ) from None
        # Found by hypothesis: scipy gives up on some badly scaled A_L
        # (entries 1e10 beside 1e-12) on which K = 0 is stabilizing, so
        # Hewer's iteration can start from P_{0,L}.
        P = solve_stein(A_L.T, Q_L)
    M = game.Ru + game.B.T @ P @ game.B
    if not min_eig(M) > 0:
        raise InnerProblemError(
            f"Ru + B^T P_L B is not positive definite (lambda_min = {min_eig(M):.6g}); "
            "the inner problem is unbounded below for this L"
        )
    K = np.linalg.solve(M, game.B.T @ P @ A_L)
    A_cl = A_L - game.B @ K
    rho = spectral_radius(A_cl)
    if not rho < 1.0:
        raise InnerProblemError(
            f"the inner Riccati solution is not stabilizing (rho = {rho:.6g})"
        )
    # Hewer's (Newton's) iteration: P <- P_{K(P),L} from its Lyapunov
    # equation, then K again, until the residual stops decreasing.  One step
    # suffices from an accurate DARE solution; hypothesis found badly
    # scaled games (entries of A near 2^-126 beside 1) where scipy's answer
    # is off by 10% and several steps are needed.
    P, K, A_cl, rho, residual = _hewer(game, L, A_L, Q_L, K, max_iter=max_newton)
    if not residual <= NON_SOLUTION_RESIDUAL:
        raise InnerProblemError(
            f"the inner Riccati solver found no solution for this L (relative residual "
            f"{residual:.3g} after {max_newton} Newton steps)"
        )
    Sigma = solve_stein(A_cl, game.Sigma0)
    return InnerSolution(
        L=L,
        P=P,
        K=K,
        cost=float(np.trace(P @ game.Sigma0)),
        Sigma=Sigma,
        W=W_matrix(game, P),
        grad=_nested_gradient(game, L, P, Sigma),
        spectral_radius=rho,
        residual=residual,
    )

