r"""The generalized algebraic Riccati equation (GARE) of the game.

GARE (``equ:P_GARE``).  With the stacked input ``G = [B C]`` and
``R = diag(Ru, -Rv)`` the GARE is the discrete algebraic Riccati equation

.. math::

    P = A^T P A + Q - A^T P G (R + G^T P G)^{-1} G^T P A,

and the gains ``[K*; L*] = (R + G^T P G)^{-1} G^T P A`` are the Schur
complement forms ``equ:K_GARE`` and ``equ:L_GARE``.  The *stabilizing*
solution (``rho(A - B K* - C L*) < 1``) is computed by
:func:`lqverify.riccati.dare.solve_dare`: structure-preserving doubling
with ``G R^{-1} G^T = B Ru^{-1} B^T - C Rv^{-1} C^T`` (the indefinite
``R`` needs no Cholesky factor), scipy's QZ as the fallback, and Newton
polishing only when the residual is above target; the result says which
method produced ``P``.  On request (``cross_check=True``) an independent
Newton run started from the LQR solution with player 2 absent confirms
it.  Under Assumption 1 (i) the stabilizing solution is the minimal
positive definite one the paper calls ``P*`` (Başar & Bernhard 2008,
Stoorvogel & Weeren 1994).

A game with a cross weight ``N`` (stage cost ``x^T Q x + 2 x^T N u +
u^T Ru u - v^T Rv v``) is solved through the change of variables
``u = u~ - Ru^{-1} N^T x``
(:meth:`~lqverify.game.ZeroSumLQGame.without_cross_term`): its GARE,

.. math::

    P = Q + A^T P A - (A^T P G + S)(R + G^T P G)^{-1}(G^T P A + S^T),
    \qquad S = [N\ 0],

is the GARE above of ``A~ = A - B Ru^{-1} N^T``, ``Q~ = Q - N Ru^{-1} N^T``
with the same ``P``, and ``K* = K~* + Ru^{-1} N^T``, ``L* = L~*``.

Beware: a stabilizing, even positive definite, solution can exist while
``Rv - C^T P C`` is not positive definite.  Such a game has no value in
the paper's sense; :func:`solve_gare` reports it as failing Assumption
1 (i) (``status = "assumption_i_fails"``) rather than as solved.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Literal

import numpy as np

from .._diagnostics import records_warnings
from .._linalg import spectral_radius as _spectral_radius
from .._linalg import symmetrize
from .._threads import limit_blas_by_size
from ..errors import AssumptionError, NoStabilizingSolutionError
from ..game import ZeroSumLQGame
from ..validation import check_choice, check_int
from .assumption import AssumptionReport, assumption_report
from .dare import METHODS, NON_SOLUTION_RESIDUAL, dare_gains, dare_residual, newton_polish, solve_dare

__all__ = [
    "gare_residual",
    "gare_gains",
    "AssumptionReport",
    "assumption_report",
    "CrossCheck",
    "GameSolution",
    "solve_gare",
    "NON_SOLUTION_RESIDUAL",
]


def _stacked(game: ZeroSumLQGame) -> tuple[np.ndarray, np.ndarray]:
    """``G = [B C]`` and ``R = diag(Ru, -Rv)``."""
    m1, m2 = game.m1, game.m2
    R = np.zeros((m1 + m2, m1 + m2))
    R[:m1, :m1], R[m1:, m1:] = game.Ru, -game.Rv
    return np.hstack([game.B, game.C]), R


def _fmt_complex(z: complex) -> str:
    z = complex(z)
    return f"{z.real:.6g}" if z.imag == 0 else f"{z.real:.6g}{z.imag:+.6g}j"


def gare_residual(game: ZeroSumLQGame, P: np.ndarray) -> float:
    r"""Relative residual of the GARE ``equ:P_GARE`` at ``P``.

    .. math::

        \frac{\|A^T P A + Q - A^T P G H^{-1} G^T P A - P\|_F}
             {\|A^T P A\|_F + \|Q\|_F + \|A^T P G H^{-1} G^T P A\|_F + \|P\|_F},
        \qquad H = R + G^T P G.

    For a game with a cross weight ``N`` this is the residual of the
    reduced game's GARE (:meth:`~lqverify.game.ZeroSumLQGame.without_cross_term`),
    the same equation in the variables ``u~ = u + Ru^{-1} N^T x``: the same
    ``P`` solves both, and the terms are those of ``A~``, ``Q~``.

    Parameters
    ----------
    game : ZeroSumLQGame
        The game (``G = [B C]``, ``R = diag(Ru, -Rv)``).
    P : ndarray, shape (d, d)
        The candidate solution.

    Returns
    -------
    float
        The relative residual.

    Raises
    ------
    numpy.linalg.LinAlgError
        ``R + G^T P G`` is singular.
    """
    game = game.without_cross_term()
    G, R = _stacked(game)
    return dare_residual(game.A, G, game.Q, R, P)


def gare_gains(game: ZeroSumLQGame, P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``K*`` and ``L*`` from ``P`` by the paper's formulas ``equ:K_GARE``,
    ``equ:L_GARE`` (Schur complements of the block matrix ``R + G^T P G``).

    For a game with a cross weight ``N`` the formulas are applied to the
    reduced game (:meth:`~lqverify.game.ZeroSumLQGame.without_cross_term`)
    and ``K`` is mapped back: ``K* = K~* + Ru^{-1} N^T``; ``L*`` is the same.

    Parameters
    ----------
    game : ZeroSumLQGame
        The game.
    P : ndarray, shape (d, d)
        A GARE solution (usually ``P*``).

    Returns
    -------
    K : ndarray, shape (m1, d)
        Player 1's gain ``K*``.
    L : ndarray, shape (m2, d)
        Player 2's gain ``L*``.

    Raises
    ------
    numpy.linalg.LinAlgError
        ``Ru + B^T P B``, ``-Rv + C^T P C`` or one of their Schur
        complements is singular.
    """
    K_offset = game.K_offset if game.has_cross_term else None
    game = game.without_cross_term()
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
    return (K if K_offset is None else K + K_offset), L


#: Relative difference within which the cross-check agrees with ``P``.
CROSS_CHECK_RTOL = 1e-8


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
        Newton steps attempted (0 when the solve raised an error).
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

    @property
    def verdict(self) -> str:
        """``"agrees"`` (converged, within :data:`CROSS_CHECK_RTOL` of ``P``),
        ``"disagrees"`` (converged to a stabilizing solution elsewhere: the
        stabilizing solution is unique, so one of the two is wrong) or
        ``"inconclusive"`` (the independent route did not reach a solution
        from its start: it neither confirms nor contradicts ``P``)."""
        if not self.converged:
            return "inconclusive"
        return "agrees" if self.relative_difference <= CROSS_CHECK_RTOL else "disagrees"

    def describe(self) -> str:
        """One sentence: the verdict, what was run and what it means.

        Returns
        -------
        str
        """
        if self.verdict == "agrees":
            return (f"agrees: {self.method} converged in {self.iterations} iterations to P* "
                    f"(relative difference {self.relative_difference:.2e})")
        if self.verdict == "disagrees":
            return (f"DISAGREES: {self.method} converged in {self.iterations} iterations to a "
                    f"stabilizing solution {self.relative_difference:.2e} (relative) from P*, "
                    f"with residual {self.residual:.2e}; the stabilizing solution is unique, so "
                    "one of the two is wrong (compare the residuals)")
        return (f"inconclusive: {self.method} did not reach a stabilizing solution from its "
                f"start (stopped after {self.iterations} iterations); this neither confirms "
                "nor contradicts P*, whose own checks (residual, stabilizing closed loop) are "
                "above")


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
        The margins of Assumption 1 at ``(P*, K*, L*)``.
    cross_check : CrossCheck or None
        The independent solve, when asked for (``cross_check=True``).
    converged : bool
        The Riccati solve succeeded to rounding level.
    status : str
        ``"solved"`` or ``"assumption_i_fails"``.
    message : str
        What was found: that Assumption 1 (i) holds and whether (ii) does,
        or the failed conditions of (i) with their margins; the fallback
        taken by the solver, if any, in parentheses.
    method : str
        What produced ``P``: ``"sda"`` (doubling) or ``"qz"`` (scipy's
        fallback), with ``"+newton"`` when Newton steps polished it.
    iterations : int
        Doubling plus Newton steps.
    warnings : tuple of str
        Numerical warnings met during the solve (one line per distinct
        message, with its count); empty normally.  They were also summarized
        as one :class:`~lqverify.errors.NumericalWarning`.
    """

    P: np.ndarray
    K: np.ndarray
    L: np.ndarray
    value: float
    spectral_radius: float
    riccati_residual: float
    assumption: AssumptionReport
    cross_check: CrossCheck | None
    converged: bool
    status: str
    message: str
    method: str = ""
    iterations: int = 0
    warnings: tuple[str, ...] = ()

    @property
    def residual(self) -> float:
        """Alias of :attr:`riccati_residual`."""
        return self.riccati_residual

    def require_assumption(self, *, ii: bool = False) -> GameSolution:
        """Return ``self`` if Assumption 1 (i) (and (ii) if asked) holds.

        Parameters
        ----------
        ii : bool, default False
            Also require Assumption 1 (ii).

        Returns
        -------
        GameSolution
            ``self``, unchanged.

        Raises
        ------
        AssumptionError
            Naming the failed condition and its margin.
        """
        fails = [f for f in self.assumption.failures() if ii or "(ii)" not in f]
        if fails:
            raise AssumptionError("; ".join(fails))
        return self


@limit_blas_by_size
@records_warnings
def solve_gare(game: ZeroSumLQGame, *, method: Literal["auto", "sda", "qz"] = "auto",
               cross_check: bool = False, max_newton: int = 50) -> GameSolution:
    r"""Solve the GARE ``equ:P_GARE`` for ``P*``, ``K*``, ``L*``.

    A game with a cross weight ``N`` is solved as its reduced game
    (:meth:`~lqverify.game.ZeroSumLQGame.without_cross_term`, ``u = u~ -
    Ru^{-1} N^T x``) and ``K*`` is mapped back, ``K* = K~* + Ru^{-1} N^T``;
    ``P*``, ``L*`` and the value are those of the reduced game.  So are
    the residual, the detectability test (of ``(Q~, A~)``), the
    cross-check and the Assumption 1 report ((ii) reads
    ``Q~ - L*^T Rv L* > 0``, ``Q~ = Q - N Ru^{-1} N^T``); ``message`` says
    that the reduction ran.

    Parameters
    ----------
    game : ZeroSumLQGame
        The game (with or without a cross weight ``N``).
    method : {"auto", "sda", "qz"}, default "auto"
        ``"auto"``: doubling, falling back to QZ when doubling meets a
        singular ``I + G H``, stagnates or does not converge (see
        :mod:`lqverify.riccati.dare`); or force one method.
    cross_check : bool, default False
        Also run the independent Newton solve from the LQR solution of
        ``(A, B, Q, Ru)`` and report its agreement in ``cross_check``.
        The real checks (residual, stabilizing, Assumption 1 margins) run
        on every solve regardless.
    max_newton : int, default 50
        Cap on the Newton iterations of the polish (run only when the
        residual is above target) and of the cross-check.

    Returns
    -------
    GameSolution
        ``status == "solved"`` when Assumption 1 (i) holds; otherwise
        ``"assumption_i_fails"`` with the reasons in ``message``.

    Raises
    ------
    InvalidOptionError
        ``max_newton`` is not a positive integer, or ``method`` is not one
        of ``"auto"``, ``"sda"``, ``"qz"``.
    NoStabilizingSolutionError
        No stabilizing solution of the GARE exists or could be computed
        (e.g. ``(A, [B C])`` not stabilizable, or eigenvalues of the
        symplectic pencil on the unit circle), or the best ``P`` found
        has a relative residual above ``NON_SOLUTION_RESIDUAL``.
    AssumptionError
        ``Q`` is singular and ``(Q, A)`` is not detectable (a mode of ``A``
        on or outside the unit circle that ``Q`` does not see; see
        :meth:`~lqverify.game.ZeroSumLQGame.undetectable_modes`).
    InvalidOptionError
        ``method`` or ``max_newton`` is not one of the documented values.

    Examples
    --------
    >>> from lqverify import paper_case
    >>> sol = solve_gare(paper_case(1))
    >>> sol.status, sol.method, bool(sol.riccati_residual < 1e-12)
    ('solved', 'sda', True)
    >>> round(sol.assumption.Q_minus_LtRvL_min_eig, 4)
    0.8739
    """
    check_int("max_newton", max_newton)
    check_choice("method", method, METHODS)
    reduced = game.without_cross_term()
    modes: np.ndarray | list[complex]  # a list: none looked for (below)
    modes = reduced.undetectable_modes()
    if modes.size:
        pair = ("(Q - N Ru^-1 N^T, A - B Ru^-1 N^T), the pair of the game without its cross "
                "term," if game.has_cross_term else "(Q, A)")
        raise AssumptionError(
            f"{pair} is not detectable: the eigenvalue {_fmt_complex(modes[0])} of A "
            f"(|lambda| = {abs(modes[0]):.6g} >= 1) is unobservable from Q (Q v = 0 for its "
            "eigenvector v); with a singular Q the GARE is well posed only when every mode of A "
            "on or outside the unit circle is seen by Q"
        )
    G, R = _stacked(reduced)
    try:
        dare = solve_dare(reduced.A, G, reduced.Q, R, method=method, max_newton=max_newton)
    except NoStabilizingSolutionError as exc:
        # Found by hypothesis (games strategy): a P at which R + G^T P G is
        # singular, so the gains of equ:K_GARE do not exist, is one way here.
        modes = reduced.unstabilizable_modes(players="uv")
        why = str(exc)  # "no stabilizing solution (...)" is said once, not twice
        prefix = "no stabilizing solution ("
        if why.startswith(prefix) and why.endswith(")"):
            why = why[len(prefix):-1]
        if len(modes):
            raise NoStabilizingSolutionError(
                f"the GARE has no stabilizing solution: (A, [B C]) is not stabilizable, the "
                f"mode {_fmt_complex(modes[0])} of A (|lambda| = {abs(modes[0]):.6g} >= 1) is "
                f"moved by neither u nor v ({why})") from None
        raise NoStabilizingSolutionError(
            f"the GARE has no stabilizing solution ({why}); (A, [B C]) is stabilizable, so Rv "
            "may be too small for a saddle point (lqverify gamma finds the least gamma with "
            "Rv = gamma^2 Rv0)") from None
    P, residual = dare.P, dare.residual
    K, L = dare.F[: game.m1], dare.F[game.m1 :]
    if game.has_cross_term:
        K = K + game.K_offset
    if not dare.converged:
        raise NoStabilizingSolutionError(
            f"the GARE solution found is not stabilizing (rho = {dare.spectral_radius:.6g}); "
            "the game has no stabilizing saddle point"
        )
    report = assumption_report(game, P, K, L, spectral_radius=dare.spectral_radius)
    # Rounding level for this problem: a few hundred ulps of the data.
    H = R + G.T @ P @ G
    converged = residual <= 1e3 * np.finfo(float).eps * max(1.0, np.linalg.cond(H))
    if not residual <= NON_SOLUTION_RESIDUAL:
        # Found by hypothesis: on a game whose GARE has no real solution
        # (scalar, negative discriminant) QZ returns a P with residual
        # ~0.3 that Newton cannot repair; that is not a solution.
        raise NoStabilizingSolutionError(
            f"the GARE solver found no solution: the best P has relative GARE residual "
            f"{residual:.3g} after Newton polishing (the GARE may have no real solution, "
            "e.g. when Rv is too small)"
        )
    cross = _cross_check(reduced, P, max_iter=max_newton) if cross_check else None
    fails = [f for f in report.failures() if "(ii)" not in f]
    if fails:
        status, message = "assumption_i_fails", "; ".join(fails)
        modes = reduced.unstabilizable_modes(players="u") if not report.P_min_eig > 0 else []
        if len(modes):
            message += (f": (A, B) is not stabilizable, the mode {_fmt_complex(modes[0])} of A "
                        f"(|lambda| = {abs(modes[0]):.6g} >= 1) cannot be moved by u (only v "
                        "moves it), so player 1 alone cannot keep the cost finite")
    else:
        status = "solved"
        message = "stabilizing GARE solution; Assumption 1 (i) holds" + (
            ", (ii) holds" if report.ii else "; " + report.failures()[-1]
        )
    if dare.message:
        message += f" ({dare.message})"
    if game.has_cross_term:
        message += (" (cross term N removed by u = u~ - Ru^-1 N^T x; solved the reduced game, "
                    "K* = K~* + Ru^-1 N^T)")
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
        method=dare.method,
        iterations=dare.iterations,
    )


def _cross_check(game: ZeroSumLQGame, P: np.ndarray, *, max_iter: int) -> CrossCheck:
    """Newton on the GARE from the LQR solution with player 2 absent.

    This start does not use the primary solution, so agreement is an
    independent confirmation of it.
    """
    import scipy.linalg

    method = "Newton on the GARE from the LQR solution of (A, B, Q, Ru)"
    G, R = _stacked(game)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            P_lqr = scipy.linalg.solve_discrete_are(game.A, game.B, game.Q, game.Ru)
        P_chk, res, its = newton_polish(game.A, G, game.Q, R, symmetrize(P_lqr),
                                        max_iter=max_iter, residual=float("inf"))
    except (np.linalg.LinAlgError, ValueError):
        return CrossCheck(method, False, 0, float("inf"), float("inf"))
    ok = bool(np.isfinite(res) and res <= NON_SOLUTION_RESIDUAL
              and _spectral_radius(game.A - G @ dare_gains(game.A, G, R, P_chk)) < 1.0)
    diff = float(np.linalg.norm(P_chk - P) / np.linalg.norm(P))
    return CrossCheck(method, ok, its, res, diff)
