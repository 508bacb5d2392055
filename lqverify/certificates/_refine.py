r"""Multiprecision witnesses for the producer: Riccati solutions refined
beyond binary64 by Newton's method with exactly computed residuals.

Every equation the certificates need is one discrete algebraic Riccati
equation (DARE) with a possibly indefinite input weight,

.. math::

    \mathcal R(P) = Q + A^T P A - A^T P B\,S^{-1} B^T P A - P = 0,
    \qquad S = R + B^T P B,

the game's GARE (``equ:GARE``: ``B = [B C]``, ``R = diag(Ru, -Rv)``),
player 1's inner equation for a fixed ``L`` (``equ:Inner_Riccati``:
``A - C L``, ``B``, ``Q - L^T Rv L``, ``Ru``) and player 2's against a fixed
``K`` (``A - B K``, ``C``, ``Q + K^T Ru K``, ``-Rv``).  Its Fréchet
derivative at ``P`` is ``X -> A_F^T X A_F - X`` with the closed loop
``A_F = A - B F``, ``F = S^-1 B^T P A`` (the terms in ``dF`` cancel), so a
Newton step solves the Stein equation

.. math::

    \Delta - A_F^T \Delta A_F = \mathcal R(P).

Here ``R(P)`` is computed **exactly** in rational arithmetic (FLINT), and
only the correction ``Delta`` is solved in binary64
(:class:`lqverify.riccati.SteinSolver`) and added exactly: mixed-precision
Newton (iterative refinement).  Each step gains about
``-log10(kappa u)`` digits (``u = 2^-53``, ``kappa`` the conditioning of
the Stein operator) until the requested residual is reached; nothing here
is trusted -- the checker re-derives every claimed inequality exactly.

This module is the producer's (it uses numpy); the checker never imports it.
"""

from __future__ import annotations

from collections.abc import Iterable
from fractions import Fraction

import flint
import numpy as np

from ..errors import NotCertifiedError
from ..riccati import SteinSolver
from . import exact

__all__ = ["to_exact", "to_float", "exact_dare_residual", "refine_dare", "gains", "round_to",
           "rational_strings", "max_abs", "amplification_bits", "grid_bits", "stein_balls"]

fmpq = flint.fmpq
fmpq_mat = flint.fmpq_mat


def to_exact(M: np.ndarray | Iterable) -> fmpq_mat:
    """The binary64 matrix ``M`` as exact rationals.

    Parameters
    ----------
    M : array_like
        A float matrix (a vector or scalar is made 2-D by
        ``numpy.atleast_2d``).

    Returns
    -------
    fmpq_mat
        The exact binary64 values of the entries.
    """
    M = np.atleast_2d(np.asarray(M, dtype=float))
    flat = [fmpq(*float(x).as_integer_ratio()) for x in M.ravel()]
    return fmpq_mat(M.shape[0], M.shape[1], flat)


def to_float(M: fmpq_mat) -> np.ndarray:
    """Nearest binary64 matrix (each entry correctly rounded).

    Parameters
    ----------
    M : fmpq_mat
        An exact matrix.

    Returns
    -------
    ndarray
        Each entry correctly rounded (``+-inf`` beyond the float range).
    """
    return np.array([[exact.to_float(x) for x in row] for row in M.tolist()], dtype=float)


def max_abs(M: fmpq_mat) -> fmpq:
    """``max |m_ij|``, exactly.

    Parameters
    ----------
    M : fmpq_mat
        An exact matrix.

    Returns
    -------
    fmpq
        The largest magnitude of an entry (``0`` for an empty matrix).
    """
    best = fmpq(0)
    for x in M.entries():
        if abs(x) > best:
            best = abs(x)
    return best


def round_to(M: fmpq_mat, bits: int) -> fmpq_mat:
    """``M`` rounded entrywise to the dyadic grid ``2^-bits`` (keeps the
    witnesses' integers small; the rounding is part of what is checked).

    Parameters
    ----------
    M : fmpq_mat
        An exact matrix.
    bits : int
        The grid is ``2^-bits`` (``bits >= 0``).

    Returns
    -------
    fmpq_mat
        Each entry rounded to the nearest grid point (ties upwards).
    """
    scale = 1 << bits
    flat = []
    for x in M.entries():
        p, q = int(x.p), int(x.q)
        flat.append(fmpq((2 * p * scale + q) // (2 * q), scale))
    return fmpq_mat(M.nrows(), M.ncols(), flat)


def _sym(M: fmpq_mat) -> fmpq_mat:
    return (M + M.transpose()) * fmpq(1, 2)


def gains(A: fmpq_mat, B: fmpq_mat, R: fmpq_mat, P: fmpq_mat) -> fmpq_mat:
    """``F = (R + B^T P B)^-1 B^T P A``, exactly.

    Parameters
    ----------
    A : fmpq_mat, shape (n, n)
        The state matrix, exact.
    B : fmpq_mat, shape (n, m)
        The input matrix, exact.
    R : fmpq_mat, shape (m, m)
        The input weight, exact (possibly indefinite).
    P : fmpq_mat, shape (n, n)
        The Riccati iterate.

    Returns
    -------
    fmpq_mat, shape (m, n)
        The gain ``F``.

    Raises
    ------
    ZeroDivisionError
        ``R + B^T P B`` is singular (FLINT's ``inv``).
    """
    Bt = B.transpose()
    return (R + Bt * P * B).inv() * (Bt * P * A)


def exact_dare_residual(A: fmpq_mat, B: fmpq_mat, Q: fmpq_mat, R: fmpq_mat,
                        P: fmpq_mat) -> tuple[fmpq_mat, fmpq_mat]:
    """``(R(P), F)``: the exact DARE residual of the module docstring and the
    gain ``F`` at ``P``.

    Parameters
    ----------
    A : fmpq_mat, shape (n, n)
        The state matrix, exact.
    B : fmpq_mat, shape (n, m)
        The input matrix, exact.
    Q : fmpq_mat, shape (n, n)
        The state weight, exact.
    R : fmpq_mat, shape (m, m)
        The input weight, exact (possibly indefinite).
    P : fmpq_mat, shape (n, n)
        The Riccati iterate.

    Returns
    -------
    residual : fmpq_mat, shape (n, n)
        ``R(P)``, symmetrized exactly.
    F : fmpq_mat, shape (m, n)
        The gain at ``P`` (:func:`gains`).

    Raises
    ------
    ZeroDivisionError
        ``R + B^T P B`` is singular.
    """
    F = gains(A, B, R, P)
    At = A.transpose()
    PA = P * A
    # A^T P A - A^T P B F = A^T P (A - B F)
    res = Q + At * (PA - P * B * F) - P
    return _sym(res), F


def refine_dare(A: fmpq_mat, B: fmpq_mat, Q: fmpq_mat, R: fmpq_mat, P0: np.ndarray | fmpq_mat, *,
                rtol: float | Fraction, max_steps: int = 30, what: str = "Riccati equation"
                ) -> tuple[fmpq_mat, fmpq_mat, fmpq]:
    """Refine a binary64 solution ``P0`` of the DARE until
    ``max|R(P)| <= rtol max|P|`` (exactly).

    Parameters
    ----------
    A, B, Q, R : fmpq_mat
        The equation's data, exact (e.g. :func:`to_exact` of binary64 data,
        or a closed loop with a refined gain): state matrix, input matrix,
        state weight, input weight.
    P0 : ndarray or fmpq_mat
        An approximate stabilizing solution (e.g. from :func:`lqverify.solve_gare`).
    rtol : float or Fraction
        The relative residual to reach (may be far below binary64's 1e-16).
    max_steps : int, default 30
        Newton steps allowed.
    what : str, default "Riccati equation"
        What the equation is, for the error message.

    Returns
    -------
    P : fmpq_mat
        The refined solution (exactly symmetric).
    F : fmpq_mat
        The gain at ``P``.
    residual : fmpq
        ``max|R(P)| / max|P|``, exactly.

    Raises
    ------
    NotCertifiedError
        If the residual stops decreasing (the solution is not stabilizing or
        the Stein operator too ill-conditioned for binary64 corrections).
    """
    import math

    Aq, Bq, Qq, Rq = A, B, Q, R
    P = _sym(P0 if isinstance(P0, fmpq_mat) else to_exact(P0))
    target = Fraction(rtol)
    # P is kept on a dyadic grid 2^-20 finer than the target residual, so
    # its integers stay small (a correction's float adds up to 53 new bits
    # at an arbitrary exponent otherwise)
    scale0 = float(max_abs(P)) or 1.0
    # ... and finer still by what the residual's products amplify a rounding
    # of P by (|A|^2, |B|^2: a badly scaled state made this stall just short
    # of the target)
    amplify = amplification_bits(Aq, Bq)
    bits = max(60, math.ceil(-math.log2(float(target) * scale0) + amplify) + 20)
    P = round_to(P, bits)
    prev = None
    balls = False  # corrections in binary64 until they stall, then on balls
    for _ in range(max_steps + 1):
        res, F = exact_dare_residual(Aq, Bq, Qq, Rq, P)
        scale = max_abs(P)
        rel = max_abs(res) / scale if scale != 0 else max_abs(res)
        if Fraction(int(rel.p), int(rel.q)) <= target:
            return P, F, rel
        if prev is not None and not rel < prev * fmpq(1, 2):
            if balls:
                break
            # binary64 corrections stall when the closed loop is nearly
            # marginal (the Stein operator's condition ~ 1/(1 - rho^2) >= 1/u)
            balls = True
        prev = rel
        if balls:
            delta_q = stein_balls(Aq - Bq * F, res, prec=bits + 64)
            if delta_q is None:
                break
            P = round_to(_sym(P + delta_q), bits)
            continue
        A_F = to_float(Aq - Bq * F)
        delta = SteinSolver(A_F).solve_transposed(to_float(res))
        if not np.all(np.isfinite(delta)):
            break
        P = round_to(_sym(P + to_exact((delta + delta.T) / 2)), bits)
    raise NotCertifiedError(
        f"{what}: Newton refinement with exact residuals stalled at relative residual "
        f"{float(prev) if prev is not None else float('nan'):.3g} (asked {float(target):.3g}); "
        "the solution may not be stabilizing, or the equation is too ill-conditioned for "
        "binary64 corrections")


def stein_balls(A: fmpq_mat, R: fmpq_mat, *, prec: int, max_steps: int = 80) -> fmpq_mat | None:
    """``X - A^T X A = R`` solved by Smith's doubling, ``X = sum_k (A^T)^k R
    A^k``, on FLINT balls at ``prec`` bits (``X_{j+1} = X_j + M_j X_j
    M_j^T``, ``M_{j+1} = M_j^2``, ``M_0 = A^T``): ``log2`` of the number of
    terms, so a closed loop with ``rho = 1 - 1e-9`` takes about 40 steps.
    Returns the midpoints as exact rationals (a Newton correction need only
    be accurate), or ``None`` when the series has not converged.

    Parameters
    ----------
    A, R : fmpq_mat
        Exact; ``rho(A) < 1``.
    prec : int
        Working precision in bits (keyword-only).
    max_steps : int, default 80
        Doublings allowed.

    Returns
    -------
    fmpq_mat or None
    """
    old = flint.ctx.prec
    flint.ctx.prec = prec
    try:
        M, X = flint.arb_mat(A.transpose()), flint.arb_mat(R)
        tiny = flint.arb(2) ** (-prec)
        n = A.nrows()
        for _ in range(max_steps):
            X = X + M * X * M.transpose()
            M = M * M
            if all(abs(M[i, j]).upper() < tiny for i in range(n) for j in range(n)):
                rows = [[_ball_mid(X[i, j]) for j in range(n)] for i in range(n)]
                return fmpq_mat(n, n, [x for row in rows for x in row])
        return None
    finally:
        flint.ctx.prec = old


def _ball_mid(x: flint.arb) -> fmpq:
    m, e = (int(v) for v in x.mid().man_exp())
    return exact.to_fmpq(Fraction(m) * Fraction(2) ** e)


def amplification_bits(*matrices: fmpq_mat | np.ndarray) -> float:
    """``sum 2 log2 max(1, max|M|)``: the bits by which the products of a
    Riccati residual or an LMI (``A^T P A``, ``B^T P B``) can amplify a
    rounding of ``P``; a witness's rounding grid is made this much finer (a
    badly scaled state, ``|A| ~ 1e5``, otherwise lost the margin to it).

    Parameters
    ----------
    *matrices : fmpq_mat or ndarray
        The data multiplying the rounded matrix.

    Returns
    -------
    float
    """
    import math

    out = 0.0
    for M in matrices:
        top = float(max_abs(M)) if isinstance(M, fmpq_mat) else float(np.max(np.abs(M), initial=0))
        out += 2 * math.log2(max(1.0, top))
    return out


def grid_bits(digits: int, extra: int, *matrices: fmpq_mat | np.ndarray) -> int:
    """The rounding grid (bits after the binary point) of a witness refined
    to ``digits``: ``10^-(digits + extra)`` / 256, finer by
    :func:`amplification_bits` of ``matrices``.

    Parameters
    ----------
    digits : int
        The digits the witness is refined to.
    extra : int
        Further decimal digits of the grid (below the back-off).
    *matrices : fmpq_mat or ndarray
        The data multiplying the rounded matrix.

    Returns
    -------
    int
    """
    import math

    return math.ceil((digits + extra) * math.log2(10) + amplification_bits(*matrices)) + 8


def rational_strings(M: fmpq_mat) -> list[list[str]]:
    """Rows of ``"p/q"`` (or ``"p"``) strings: the certificate's exact form.

    Parameters
    ----------
    M : fmpq_mat
        An exact matrix.

    Returns
    -------
    list of list of str
        :func:`lqverify.certificates.exact.rational_str` of each entry.
    """
    return [[exact.rational_str(x) for x in row] for row in M.tolist()]
