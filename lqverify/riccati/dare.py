r"""The discrete algebraic Riccati equation with a possibly indefinite ``R``.

.. math::

    P = A^T P A + Q - A^T P B (R + B^T P B)^{-1} B^T P A,
    \qquad F = (R + B^T P B)^{-1} B^T P A,\quad A_{cl} = A - B F.

Every Riccati equation of the game is one of these: the GARE
(``equ:P_GARE``) with ``B = [B C]``, ``R = diag(Ru, -Rv)``; player 1's
best response ``K(L)`` (``equ:Inner_Riccati``) with ``(A - C L, B, Q - L^T
Rv L, Ru)``; player 2's best response ``L(K)`` with ``(A - B K, C, Q + K^T
Ru K, -Rv)``.  :func:`solve_dare` finds the *stabilizing* solution
(``rho(A_cl) < 1``); :func:`newton_step` is the Newton (Hewer-Kleinman)
step all three share.

Methods (the result's ``method`` says which produced ``P``):

``"sda"``
    The structure-preserving doubling algorithm (Chu, Fan, Lin & Wang,
    *Linear Algebra Appl.* 396, 2005) in the form that needs no Cholesky
    factor of ``R``, only ``G = B R^{-1} B^T`` (indefinite for the game):

    .. math::

        A_{k+1} = A_k (I + G_k H_k)^{-1} A_k,\quad
        G_{k+1} = G_k + A_k (I + G_k H_k)^{-1} G_k A_k^T,\quad
        H_{k+1} = H_k + A_k^T H_k (I + G_k H_k)^{-1} A_k,

    from ``A_0 = A``, ``G_0 = G``, ``H_0 = Q``; ``H_k -> P`` quadratically,
    at the rate ``rho(A_cl)^{2^k}``.  One LU factorization and a few
    matrix products per step, no QZ.
``"qz"``
    scipy's ``solve_discrete_are`` (QZ on the extended symplectic pencil,
    as SLICOT's SB02OD), the fallback when doubling meets a singular
    ``I + G H`` (or ``R``), stagnates, or does not converge in
    :data:`SDA_MAX_ITER` steps (eigenvalues of the pencil near the unit
    circle).
``"+newton"``
    Appended when the solution's relative residual was above
    :data:`RESIDUAL_TARGET` and Newton steps polished it.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, replace
from typing import Literal

import numpy as np

from .._linalg import relative_residual, spectral_radius, symmetrize
from ..errors import InvalidOptionError, NoStabilizingSolutionError
from ..stein import SteinSolver

__all__ = [
    "RiccatiSolution",
    "solve_dare",
    "dare_residual",
    "dare_gains",
    "newton_step",
    "newton_polish",
    "METHODS",
    "RESIDUAL_TARGET",
    "SDA_MAX_ITER",
    "NON_SOLUTION_RESIDUAL",
]

METHODS = ("auto", "sda", "qz")
#: Relative residual at or below which no Newton polish is run (a factor
#: ten below the 1e-12 users are promised; doubling gives 1e-16 to 1e-14).
RESIDUAL_TARGET = 1e-13
#: A Riccati "solution" whose relative residual after Newton polishing is
#: above this is not a solution (a genuine one polishes to ~1e-16; this
#: leaves room for condition numbers up to ~1e8).
NON_SOLUTION_RESIDUAL = 1e-8
#: Doubling steps before falling back to QZ.  Convergence is quadratic
#: at the rate rho(A_cl)^(2^k): rho = 1 - 1e-6 needs about 25 steps; 60
#: only fail near-unit-circle spectra, which QZ then judges.
SDA_MAX_ITER = 60
#: Doubling stops when the relative change of H_k (or its prediction for
#: the next step) is at most this.
SDA_TOL = 4.0 * float(np.finfo(float).eps)
#: Newton stops when the relative change of P is at most this.
NEWTON_STOP = 8.0 * float(np.finfo(float).eps)

_EPS = float(np.finfo(float).eps)


@dataclass(frozen=True, eq=False)
class RiccatiSolution:
    """The stabilizing solution of a DARE and how it was found.

    Attributes
    ----------
    P : ndarray, shape (n, n)
        The solution found (symmetric; the stabilizing one when
        ``converged``).
    F : ndarray, shape (m, n)
        ``(R + B^T P B)^{-1} B^T P A``.
    A_cl : ndarray, shape (n, n)
        ``A - B F``.
    spectral_radius : float
        ``rho(A_cl)``.
    residual : float
        Relative residual (:func:`dare_residual`).
    converged : bool
        The method converged and ``P`` is stabilizing.
    status : str
        ``"converged"`` or ``"not_stabilizing"``.
    iterations : int
        Doubling steps (or 0 for QZ) plus Newton steps.
    method : str
        ``"sda"``, ``"qz"``, with ``"+newton"`` when polished.
    message : str
        Why a fallback was taken, if one was.
    """

    P: np.ndarray
    F: np.ndarray
    A_cl: np.ndarray
    spectral_radius: float
    residual: float
    converged: bool
    status: str
    iterations: int
    method: str
    message: str = ""


def dare_gains(A: np.ndarray, B: np.ndarray, R: np.ndarray, P: np.ndarray) -> np.ndarray:
    """``F = (R + B^T P B)^{-1} B^T P A``.

    Parameters
    ----------
    A : ndarray, shape (n, n)
        The state matrix.
    B : ndarray, shape (n, m)
        The input matrix.
    R : ndarray, shape (m, m)
        The input weight (symmetric, possibly indefinite).
    P : ndarray, shape (n, n)
        A symmetric matrix, usually a DARE solution.

    Returns
    -------
    F : ndarray, shape (m, n)
        The gain of ``P``.

    Raises
    ------
    numpy.linalg.LinAlgError
        ``R + B^T P B`` is singular.
    """
    PB = P @ B
    return np.linalg.solve(R + B.T @ PB, PB.T @ A)


def _residual_terms(A, B, R, P):
    # A^T P A, the correction A^T P B (R + B^T P B)^{-1} B^T P A and the gain
    # (Q enters the residual outside: A^T P A - corr + Q - P).
    PB = P @ B
    H = R + B.T @ PB
    BPA = PB.T @ A
    F = np.linalg.solve(H, BPA)
    AtPA = A.T @ P @ A
    corr = BPA.T @ F
    return AtPA, corr, F


def dare_residual(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray,
                  P: np.ndarray) -> float:
    r"""Relative residual of the DARE at ``P``:

    .. math::

        \frac{\|A^T P A + Q - A^T P B (R + B^T P B)^{-1} B^T P A - P\|_F}
             {\|A^T P A\|_F + \|Q\|_F + \|A^T P B (R + B^T P B)^{-1} B^T P A\|_F + \|P\|_F}.

    Parameters
    ----------
    A : ndarray, shape (n, n)
        The state matrix.
    B : ndarray, shape (n, m)
        The input matrix.
    Q : ndarray, shape (n, n)
        The state weight (symmetric).
    R : ndarray, shape (m, m)
        The input weight (symmetric, possibly indefinite).
    P : ndarray, shape (n, n)
        The candidate solution.

    Returns
    -------
    float
        The relative residual (:func:`lqverify._linalg.relative_residual`).

    Raises
    ------
    numpy.linalg.LinAlgError
        ``R + B^T P B`` is singular.
    """
    AtPA, corr, _ = _residual_terms(A, B, R, P)
    return relative_residual(AtPA + Q - corr - P, AtPA, Q, corr, P)


def newton_step(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray, P: np.ndarray
                ) -> tuple[np.ndarray | None, np.ndarray, np.ndarray, float]:
    r"""One Newton (Hewer-Kleinman) step: ``F = F(P)``, then ``P_F`` from

    .. math:: P_F = (A - B F)^T P_F (A - B F) + Q + F^T R F

    (``equ:P_KL_Sol`` for the GARE, ``F = [K; L]``).

    Parameters
    ----------
    A : ndarray, shape (n, n)
        The state matrix.
    B : ndarray, shape (n, m)
        The input matrix.
    Q : ndarray, shape (n, n)
        The state weight (symmetric).
    R : ndarray, shape (m, m)
        The input weight (symmetric, possibly indefinite).
    P : ndarray, shape (n, n)
        The current iterate.

    Returns
    -------
    P_F : ndarray, shape (n, n), or None
        The next iterate; ``None`` when ``A - B F`` is not Schur stable
        (the step is then undefined).
    F : ndarray, shape (m, n)
        ``F(P) = (R + B^T P B)^{-1} B^T P A``.
    A_cl : ndarray, shape (n, n)
        ``A - B F``.
    rho : float
        ``rho(A - B F)``.

    Raises
    ------
    numpy.linalg.LinAlgError
        ``R + B^T P B`` is singular.
    """
    F = dare_gains(A, B, R, P)
    A_cl = A - B @ F
    stein = SteinSolver(A_cl)
    rho = stein.spectral_radius
    if not rho < 1.0:
        return None, F, A_cl, rho
    return stein.solve_transposed(symmetrize(Q + F.T @ R @ F)), F, A_cl, rho


def newton_polish(A, B, Q, R, P0, *, max_iter: int, residual: float | None = None):
    """Newton steps from ``P0`` while they lower the residual.

    The steps (:func:`newton_step`) stop at the first that raises the
    residual (it is not kept), is undefined (a singular ``R + B^T P B``, an unstable
    ``A - B F``, non-finite entries), changes ``P`` by at most
    ``NEWTON_STOP`` relatively, or reaches a residual of at most machine epsilon.

    Parameters
    ----------
    A : ndarray, shape (n, n)
        The state matrix.
    B : ndarray, shape (n, m)
        The input matrix.
    Q : ndarray, shape (n, n)
        The state weight (symmetric).
    R : ndarray, shape (m, m)
        The input weight (symmetric, possibly indefinite).
    P0 : ndarray, shape (n, n)
        The starting point.
    max_iter : int
        The most Newton steps taken (keyword-only, required).
    residual : float or None, default None
        :func:`dare_residual` at ``P0`` when the caller already has it;
        ``None`` computes it.

    Returns
    -------
    P : ndarray, shape (n, n)
        The last iterate kept (``P0`` if every step raised the residual).
    residual : float
        Its relative residual.
    steps : int
        The Newton steps attempted (the last may have been rejected).
    """
    P = P0
    res = dare_residual(A, B, Q, R, P) if residual is None else residual
    steps = 0
    for steps in range(1, max_iter + 1):  # noqa: B007 - the count is read after the loop
        try:
            P_new = newton_step(A, B, Q, R, P)[0]
        except np.linalg.LinAlgError:
            break
        if P_new is None or not np.all(np.isfinite(P_new)):
            break
        res_new = dare_residual(A, B, Q, R, P_new)
        change = np.linalg.norm(P_new - P) / max(np.linalg.norm(P_new), np.finfo(float).tiny)
        improved = res_new <= res
        if improved:
            P, res = P_new, res_new
        if change <= NEWTON_STOP or not improved or res <= _EPS:
            break
    return P, res, steps


class _SDAFailure(Exception):
    """Doubling cannot be used or did not converge; the message says why."""


def _sda(A: np.ndarray, G: np.ndarray, H: np.ndarray) -> tuple[np.ndarray, int]:
    """The doubling iteration; returns ``(H_inf, steps)`` or raises
    :class:`_SDAFailure`."""
    with np.errstate(over="ignore", invalid="ignore"):  # non-finite iterates are detected
        return _sda_steps(A, G, H)


def _fro(M: np.ndarray) -> float:
    """Frobenius norm without ``numpy.linalg.norm``'s per-call overhead,
    which dominates at the paper's sizes (d = 3)."""
    v = M.ravel()
    return math.sqrt(float(v @ v))


def _sda_steps(A: np.ndarray, G: np.ndarray, H: np.ndarray) -> tuple[np.ndarray, int]:
    n = A.shape[0]
    I = np.eye(n)
    norm_A = _fro(A)
    tiny = np.finfo(float).tiny
    for k in range(1, SDA_MAX_ITER + 1):
        # numpy's solve (LAPACK gesv), so that the doubling path needs no
        # scipy import; a nearly singular I + G H shows up as a non-finite
        # or inaccurate iterate, which the checks below and the final
        # residual and stability tests of solve_dare send to QZ.
        try:
            V = np.linalg.solve(I + G @ H, np.concatenate((A, G), axis=1))
        except np.linalg.LinAlgError:
            raise _SDAFailure(f"I + G H is singular at doubling step {k}") from None
        V1, V2 = V[:, :n], V[:, n:]
        dH = A.T @ (H @ V1)
        H = H + dH
        H = (H + H.T) * 0.5
        A_next = A @ V1
        change = _fro(dH) / max(_fro(H), tiny)
        norm_next = _fro(A_next)
        if not (math.isfinite(change) and math.isfinite(norm_next)):
            raise _SDAFailure(f"non-finite iterate at doubling step {k}")
        # The next increment is quadratic in A_{k+1}: predict it from this
        # one and stop a step early when it is below rounding level.
        ratio = norm_next / norm_A if norm_A > 0 else 0.0
        if change <= SDA_TOL or change * ratio * ratio <= SDA_TOL:
            return H, k
        G = G + (A @ V2) @ A.T
        G = (G + G.T) * 0.5
        A, norm_A = A_next, norm_next
    raise _SDAFailure(f"doubling did not converge in {SDA_MAX_ITER} steps (eigenvalues of the "
                      "symplectic pencil near the unit circle?)")


def _qz(A, B, Q, R) -> np.ndarray:
    import scipy.linalg  # only here: the doubling path needs numpy alone

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            P = scipy.linalg.solve_discrete_are(A, B, Q, R)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise NoStabilizingSolutionError(
            f"no stabilizing solution (scipy's solve_discrete_are: {exc})") from None
    if not np.all(np.isfinite(P)):
        raise NoStabilizingSolutionError("QZ returned non-finite entries")
    return symmetrize(P)


def solve_dare(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray, *,
               method: Literal["auto", "sda", "qz"] = "auto", max_newton: int = 50
               ) -> RiccatiSolution:
    r"""The stabilizing solution of the DARE (``R`` invertible, maybe indefinite).

    Parameters
    ----------
    A : ndarray, shape (n, n)
        The state matrix.
    B : ndarray, shape (n, m)
        The input matrix.
    Q : ndarray, shape (n, n)
        Symmetric.
    R : ndarray, shape (m, m)
        Symmetric; doubling needs it invertible (QZ does not).
    method : {"auto", "sda", "qz"}, default "auto"
        ``"auto"``: doubling, with QZ as the fallback (see the module
        docstring); ``"sda"``, ``"qz"``: that method only.
    max_newton : int, default 50
        Cap on the Newton polishing steps (run only when the residual is
        above :data:`RESIDUAL_TARGET`).

    Returns
    -------
    RiccatiSolution
        ``status == "not_stabilizing"`` when the solution found does not
        stabilize (callers decide what that means for them).

    Raises
    ------
    InvalidOptionError
        ``method`` is not one of :data:`METHODS`.
    NoStabilizingSolutionError
        Neither method produced a solution (``R + B^T P B`` singular at
        it, or QZ failed: e.g. not stabilizable, or eigenvalues of the
        pencil on the unit circle), or ``method="sda"`` and doubling
        failed.

    Examples
    --------
    >>> import numpy as np
    >>> A, B = np.array([[1.0, 1.0], [0.0, 1.0]]), np.array([[0.0], [1.0]])
    >>> sol = solve_dare(A, B, np.eye(2), np.eye(1))
    >>> sol.method, bool(sol.residual < 1e-14), bool(sol.spectral_radius < 1)
    ('sda', True, True)
    """
    if method not in METHODS:
        raise InvalidOptionError(f"method must be one of {METHODS}; got {method!r}")
    Q = symmetrize(np.asarray(Q, dtype=float))
    R = symmetrize(np.asarray(R, dtype=float))
    message, iterations, P = "", 0, None
    if method in ("auto", "sda"):
        try:
            try:
                RinvBt = np.linalg.solve(R, B.T)
            except np.linalg.LinAlgError:
                raise _SDAFailure("R is singular") from None
            P, iterations = _sda(A, symmetrize(B @ RinvBt), Q)
            used = "sda"
        except _SDAFailure as exc:
            if method == "sda":
                raise NoStabilizingSolutionError(f"doubling failed: {exc}") from None
            message = f"doubling failed ({exc}); QZ used"
    if P is None:
        P = _qz(A, B, Q, R)
        used = "qz"
    try:
        AtPA, corr, F = _residual_terms(A, B, R, P)
    except np.linalg.LinAlgError:
        raise NoStabilizingSolutionError(
            "R + B^T P B is singular at the computed solution: the gains are not defined"
        ) from None
    residual = relative_residual(AtPA + Q - corr - P, AtPA, Q, corr, P)
    if not residual <= RESIDUAL_TARGET and max_newton > 0:
        P_new, res_new, steps = newton_polish(A, B, Q, R, P, max_iter=max_newton,
                                              residual=residual)
        if res_new < residual:
            P, residual, used = P_new, res_new, used + "+newton"
            F = dare_gains(A, B, R, P)
        iterations += steps
    A_cl = A - B @ F
    rho = spectral_radius(A_cl)
    if method == "auto" and used.startswith("sda") and not (
            rho < 1.0 and residual <= NON_SOLUTION_RESIDUAL):
        # Doubling found a solution that is not the stabilizing one, or none
        # (e.g. through a nearly singular I + G H): let QZ judge.
        alt = solve_dare(A, B, Q, R, method="qz", max_newton=max_newton)
        return replace(alt, message=f"doubling gave rho = {rho:.6g}, relative residual "
                                    f"{residual:.3g}; QZ used")
    stable = bool(rho < 1.0)
    return RiccatiSolution(P=P, F=F, A_cl=A_cl, spectral_radius=rho, residual=residual,
                           converged=stable, status="converged" if stable else "not_stabilizing",
                           iterations=iterations, method=used, message=message)
