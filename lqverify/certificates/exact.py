r"""Exact rational linear algebra for the certificate checker.

Everything here is exact over :math:`\mathbb{Q}`: matrices are FLINT
``fmpq_mat`` objects (python-flint), scalars ``fmpq``.  No floating point
enters a decision; floats appear only in reports (``margin_float``).

:func:`definiteness` decides whether a symmetric rational matrix is
positive (semi)definite by one of two exact methods.

**The rounding-error bound** (``method="bound"``, tried first).  With
:math:`T = \operatorname{diag}(2^{e_i})` chosen so that the scaled diagonal
of :math:`M_s = T M T` lies in :math:`[1/4, 32)` (a congruence: same
inertia), a floating-point Cholesky factor of :math:`M_s - sI` for a small
dyadic shift :math:`s > 0` is rounded to a lower-triangular dyadic matrix
:math:`\tilde R` (entries on the grid :math:`2^{-62}`).  Then
:math:`E = M_s - sI - \tilde R \tilde R^T` is computed **exactly** (integer
matrix products in FLINT), and

.. math::

    x^T M_s x = s\|x\|^2 + \|\tilde R^T x\|^2 + x^T E x
              \ge (s - \|E\|_F)\,\|x\|^2 ,

so :math:`\|E\|_F < s` proves :math:`M_s \succ 0`, hence :math:`M \succ 0`,
with :math:`\lambda_{\min}(M) \ge (s - r)\, 2^{-2\max_i e_i}` for any
:math:`r \ge \|E\|_F` (the comparison :math:`\|E\|_F^2 < s^2` is between
integers; ``r`` comes from :func:`sqrt_upper`).  Nothing about the
floating-point factorization is trusted: a wrong factor only makes ``E``
large and the test inconclusive.  The shift is first
:math:`s = 2^{-44}(n + 8)`, which the rounding errors of a Cholesky
factorization of a well-scaled matrix stay far below; if that fails, an
estimate :math:`\hat\lambda` of :math:`\lambda_{\min}(M_s)` (inverse
iteration with the unshifted factor) gives :math:`s = \hat\lambda / 4`,
then :math:`\hat\lambda / 64`.  The cost is one or two :math:`n^3/6`
floating-point factorizations and one integer matrix product.

**Exact elimination** (``method="ldl"``, the fallback when the bound is
inconclusive: a singular, nearly singular or indefinite matrix).  Symmetric
Gaussian elimination without pivoting, :math:`M = L D L^T`.  Sylvester's
criterion in pivot form says

.. math::

    M \succ 0 \iff d_k > 0 \text{ for all } k, \qquad
    d_k = \frac{\det M_{1:k,1:k}}{\det M_{1:k-1,1:k-1}},

and :math:`M \succeq 0` iff the elimination meets no negative pivot and every
zero pivot has an all-zero remaining column: when the leading block
:math:`M_{KK}` of the pivots used so far is positive definite,
:math:`M \succeq 0` iff its Schur complement :math:`S` is; a zero diagonal
entry :math:`S_{kk}=0` next to :math:`S_{kj}\neq 0` gives the negative
:math:`2\times 2` principal minor :math:`-S_{kj}^2`, and a zero row of
:math:`S` can simply be dropped.

The elimination is done fraction-free (Bareiss) on the integer matrix
:math:`N = \delta M` (:math:`\delta` the common denominator): every
intermediate entry is a minor of :math:`N`, an integer, so the cost is
:math:`n^3/6` big-integer multiply-subtract-exact-divide steps with no gcds,
but the integers grow with ``n`` (a ``60 x 60`` matrix whose entries carry
250-bit denominators takes about one second; ``d = 150`` took 40 s).

Before either, the diagonal decides at once when it can: ``m_ii < 0``
refutes ``M >= 0`` (``e_i^T M e_i < 0``), ``m_ii = 0`` refutes ``M > 0``,
and a diagonal matrix (``Sigma0 = I``, ``Ru``, ...) is decided by its entries,
its eigenvalues (``method = "diagonal"``, margin the smallest entry).

Between the bound and the elimination (see :mod:`._definite` for the
parts): over long distinct denominators the bound works on an entry-wise
grid instead of one common denominator; a vector from the float
factorization's breakdown, checked exactly, refutes (``method =
"vector"``); a singular matrix with a short common denominator is proven
positive semidefinite by the rank split (``method = "rank"``); the
elimination runs in reduced rationals when the common denominator is long;
and a :class:`Lazy` matrix (a formula over exact leaves) is first decided
from a ball enclosure.  An exact decision beyond ``max_work`` estimated word
operations is refused (:class:`CertificateLimitError`).

This module imports only the standard library and ``flint`` (see
:mod:`lqverify.certificates`).
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from fractions import Fraction
from operator import mul
from typing import Literal

import flint

from . import _definite
from ._errors import CertificateLimitError

__all__ = [
    "fmpq",
    "fmpz",
    "fmpq_mat",
    "DefinitenessResult",
    "definiteness",
    "is_pd",
    "is_psd",
    "to_fmpq",
    "fmpq_to_fraction",
    "rational_str",
    "to_float",
    "sqrt_upper",
    "matrix",
    "column",
    "identity",
    "zeros",
    "block",
    "trace",
    "trace_product",
    "asymmetry",
    "Lazy",
]

fmpq = flint.fmpq
fmpz = flint.fmpz
fmpq_mat = flint.fmpq_mat
fmpz_mat = flint.fmpz_mat

Kind = Literal["pd", "psd", "nd", "nsd"]
Method = Literal["auto", "bound", "ldl"]

_KIND_TEXT = {
    "pd": "positive definite",
    "psd": "positive semidefinite",
    "nd": "negative definite",
    "nsd": "negative semidefinite",
}


# ---------------------------------------------------------------- scalars


def to_fmpq(x: fmpq | fmpz | Fraction | int) -> fmpq:
    """Convert an exact rational (``int``, ``Fraction``, ``fmpz``, ``fmpq``)
    to ``fmpq``.

    Floats are deliberately not accepted here: the certificate parser
    (:func:`lqverify.certificates.format.to_fraction`) decides what a float
    means before anything reaches this module.

    Parameters
    ----------
    x : fmpq, fmpz, Fraction or int
        The rational (not a ``bool``, not a ``float``).

    Returns
    -------
    fmpq
        The same rational (``x`` itself when it is an ``fmpq``).

    Raises
    ------
    TypeError
        ``x`` is a ``bool``, a ``float`` or any other type.
    """
    if isinstance(x, fmpq):
        return x
    if isinstance(x, Fraction):
        return fmpq(x.numerator, x.denominator)
    if isinstance(x, bool):
        raise TypeError("a bool is not a rational number")
    if isinstance(x, (int, fmpz)):
        return fmpq(x)
    raise TypeError(f"cannot convert {type(x).__name__} to an exact rational")


def fmpq_to_fraction(q: fmpq) -> Fraction:
    """The same rational as a :class:`fractions.Fraction`.

    Parameters
    ----------
    q : fmpq
        The rational.

    Returns
    -------
    Fraction
        ``Fraction(q.p, q.q)``.
    """
    return Fraction(int(q.p), int(q.q))


def rational_str(q: fmpq | Fraction | int) -> str:
    """Reduced ``"p/q"`` string of ``q``, or ``"p"`` when ``q`` is an integer.

    Parameters
    ----------
    q : fmpq, Fraction or int
        The rational (see :func:`to_fmpq`).

    Returns
    -------
    str
        ``"p/q"`` in lowest terms with ``q > 0``, or ``"p"``.

    Raises
    ------
    TypeError
        ``q`` is not an exact rational.
    """
    q = to_fmpq(q)
    # FLINT's own conversion: no Python int-to-str digit limit, and fast.
    return str(q.p) if q.q == 1 else f"{q.p}/{q.q}"


def to_float(q: fmpq | Fraction | int) -> float:
    """Nearest float to ``q`` (correctly rounded); ``+-inf`` beyond the
    float range.

    Parameters
    ----------
    q : fmpq, Fraction or int
        The rational (see :func:`to_fmpq`).

    Returns
    -------
    float
        ``q`` correctly rounded, or ``inf``/``-inf`` when it overflows.

    Raises
    ------
    TypeError
        ``q`` is not an exact rational.
    """
    q = to_fmpq(q)
    p, d = int(q.p), int(q.q)  # already reduced: no gcd (quadratic on long integers)
    try:
        return p / d  # correctly rounded true division
    except OverflowError:
        return math.inf if p > 0 else -math.inf


def sqrt_upper(q: fmpq | Fraction | int) -> float:
    """The smallest float ``x`` with ``x >= sqrt(q)`` exactly (the square
    root rounded up; so at most one ulp above the correctly rounded root).

    Proved, not estimated: an integer square root gives a dyadic ``u =
    s / 2^k >= sqrt(q)`` (``s = isqrt(floor(q 4^k)) + 1``, so ``s^2 >= q 4^k``; an exact root is
    found exactly)
    with ``k`` chosen so that ``s`` has about 70 bits; ``x`` is ``u``
    rounded to a float, stepped up once if the rounding went down.  The
    work does not depend on the magnitude of ``q`` (``2^-1100`` or a
    10^5-digit numerator take the same few operations), and ``+inf`` is
    returned when ``sqrt(q)`` exceeds the float range.

    Parameters
    ----------
    q : fmpq, Fraction or int
        Non-negative.

    Returns
    -------
    float
        An upper bound on ``sqrt(q)`` (``0.0`` for ``q = 0``, ``inf``
        beyond the float range).

    Raises
    ------
    ValueError
        If ``q < 0``.
    """
    q = to_fmpq(q)
    if q < 0:
        raise ValueError(f"sqrt_upper needs q >= 0; got {rational_str(q)}")
    if q == 0:
        return 0.0
    p, r = int(q.p), int(q.q)
    k = max(0, (140 - (p.bit_length() - r.bit_length())) // 2)
    t = math.isqrt((p << (2 * k)) // r)
    s = t if t * t * r == p << (2 * k) else t + 1  # exact roots stay exact
    u = Fraction(s, 1 << k)
    try:
        x = float(u)
    except OverflowError:
        return math.inf
    if math.isinf(x):
        return math.inf
    if Fraction(x) < u:
        x = math.nextafter(x, math.inf)
    return x


# ---------------------------------------------------------------- matrices


def matrix(rows: Sequence[Sequence[fmpq | Fraction | int]], ncols: int | None = None) -> fmpq_mat:
    """Build an ``fmpq_mat`` from a list of rows of exact rationals.

    Parameters
    ----------
    rows : sequence of sequence of (fmpq, Fraction or int)
        The rows, all of the same length.
    ncols : int or None, default None
        The number of columns; ``None`` takes the length of the first row.
        It must be given when every row is empty (an ``r x 0`` matrix).

    Returns
    -------
    fmpq_mat
        The ``len(rows) x ncols`` matrix.

    Raises
    ------
    ValueError
        The rows do not all have ``ncols`` entries.
    TypeError
        An entry is not an exact rational.
    """
    r = len(rows)
    c = len(rows[0]) if r and ncols is None else (ncols or 0)
    flat = [to_fmpq(x) for row in rows for x in row]
    if len(flat) != r * c:
        raise ValueError("rows of unequal length")
    return fmpq_mat(r, c, flat)


def column(entries: Iterable[fmpq | Fraction | int]) -> fmpq_mat:
    """An ``n x 1`` column vector.

    Parameters
    ----------
    entries : iterable of (fmpq, Fraction or int)
        The ``n`` entries.

    Returns
    -------
    fmpq_mat
        The column.

    Raises
    ------
    TypeError
        An entry is not an exact rational.
    """
    flat = [to_fmpq(x) for x in entries]
    return fmpq_mat(len(flat), 1, flat)


def identity(n: int) -> fmpq_mat:
    """The ``n x n`` identity.

    Parameters
    ----------
    n : int
        The order.

    Returns
    -------
    fmpq_mat
        ``I_n``.
    """
    return fmpq_mat(n, n, [1 if i == j else 0 for i in range(n) for j in range(n)])


def zeros(r: int, c: int) -> fmpq_mat:
    """The ``r x c`` zero matrix.

    Parameters
    ----------
    r : int
        Rows.
    c : int
        Columns.

    Returns
    -------
    fmpq_mat
        The zero matrix.
    """
    return fmpq_mat(r, c)


def block(M11: fmpq_mat, M12: fmpq_mat, M21: fmpq_mat, M22: fmpq_mat) -> fmpq_mat:
    """The ``2 x 2`` block matrix ``[[M11, M12], [M21, M22]]``.

    Parameters
    ----------
    M11 : fmpq_mat
        Top-left block.
    M12 : fmpq_mat
        Top-right block, as many rows as ``M11``.
    M21 : fmpq_mat
        Bottom-left block, as many columns as ``M11``.
    M22 : fmpq_mat
        Bottom-right block, as many rows as ``M21`` and columns as ``M12``.

    Returns
    -------
    fmpq_mat
        The assembled matrix.

    Raises
    ------
    ValueError
        The blocks' shapes do not fit together.
    """
    if M11.nrows() != M12.nrows() or M21.nrows() != M22.nrows():
        raise ValueError("block rows have unequal heights")
    if M11.ncols() != M21.ncols() or M12.ncols() != M22.ncols():
        raise ValueError("block columns have unequal widths")
    top = [a + b for a, b in zip(M11.tolist(), M12.tolist(), strict=True)]
    bottom = [a + b for a, b in zip(M21.tolist(), M22.tolist(), strict=True)]
    r = M11.nrows() + M21.nrows()
    c = M11.ncols() + M12.ncols()
    # an enclosure (arb_mat) in any block makes the result one (Lazy.ball)
    kind = next((type(X) for X in (M11, M12, M21, M22) if not isinstance(X, fmpq_mat)), fmpq_mat)
    return kind(r, c, [x for row in top + bottom for x in row])


def trace(M: fmpq_mat) -> fmpq:
    """``tr(M)`` of a square matrix.

    Parameters
    ----------
    M : fmpq_mat
        A square matrix.

    Returns
    -------
    fmpq
        The sum of the diagonal, exactly.

    Raises
    ------
    ValueError
        ``M`` is not square.
    """
    if M.nrows() != M.ncols():
        raise ValueError("trace of a non-square matrix")
    total = fmpq(0)
    for k in range(M.nrows()):
        total += M[k, k]
    return total


def trace_product(A: fmpq_mat, B: fmpq_mat) -> fmpq:
    """``tr(A B) = sum_ij A_ij B_ji``, exactly, in ``O(n^2)`` (no product matrix).

    Parameters
    ----------
    A : fmpq_mat, shape (r, c)
        The left factor.
    B : fmpq_mat, shape (c, r)
        The right factor.

    Returns
    -------
    fmpq
        ``tr(A B)``.

    Raises
    ------
    ValueError
        The shapes are not ``(r, c)`` and ``(c, r)``.
    """
    if A.nrows() != B.ncols() or A.ncols() != B.nrows():
        raise ValueError("trace_product needs A (r x c) and B (c x r)")
    if _definite.common_denominator(A) is None or _definite.common_denominator(B) is None:
        # long distinct denominators: no common denominator over the whole
        # matrix (its length would be their product); entry by entry instead
        total_q = fmpq(0)
        for a, b in zip(A.entries(), B.transpose().entries(), strict=True):
            if a != 0 and b != 0:
                total_q += a * b
        return total_q
    NA, dA = A.numer_denom()
    NB, dB = B.transpose().numer_denom()
    total = sum((a * b for a, b in zip(NA.entries(), NB.entries(), strict=True)), fmpz(0))
    return fmpq(total, 1) / (dA * dB)


def asymmetry(M: fmpq_mat) -> tuple[int, int] | None:
    """The first ``(i, j)`` (row-major, ``i < j``) with ``M[i, j] != M[j, i]``,
    or ``None`` when ``M`` is exactly symmetric.

    Parameters
    ----------
    M : fmpq_mat
        The matrix.

    Returns
    -------
    tuple of (int, int) or None
        The first asymmetric position; ``(-1, -1)`` for a non-square
        matrix; ``None`` when ``M == M^T`` exactly.
    """
    if M.nrows() != M.ncols():
        return (-1, -1)
    if M == M.transpose():
        return None
    rows = M.tolist()
    n = len(rows)
    for i in range(n):
        for j in range(i + 1, n):
            if rows[i][j] != rows[j][i]:
                return (i, j)
    return None  # pragma: no cover - unreachable once M != M^T


# ---------------------------------------------------------------- definiteness


@dataclass(frozen=True)
class DefinitenessResult:
    """The exact verdict of :func:`definiteness`.

    Attributes
    ----------
    kind : {"pd", "psd", "nd", "nsd"}
        The property tested.
    holds : bool
        Whether the matrix has it (exactly).
    symmetric : bool
        Whether the matrix is exactly symmetric; if not, ``holds`` is False.
    margin : fmpq or None
        For ``method == "bound"``: a proven lower bound on the smallest
        eigenvalue of ``M`` (``pd``/``psd``) or of ``-M`` (``nd``/``nsd``),
        positive.  For ``method == "ldl"``: the smallest LDL^T pivot, over
        the pivots computed before the verdict: when the property fails this
        is the offending pivot (``<= 0`` for ``pd``, ``< 0`` or the zero
        pivot for ``psd``); it is positive exactly when the definite property
        holds, and it bounds the extreme eigenvalue from above (every pivot
        is ``>= lambda_min``, Cauchy interlacing).  For ``method ==
        "diagonal"``: the offending diagonal entry, or for a diagonal
        matrix its smallest entry (its smallest eigenvalue).  ``None`` for a
        non-symmetric or empty matrix.
    margin_float : float or None
        ``margin`` rounded to the nearest float.
    index : int or None
        The pivot index at which the test failed, ``None`` if it holds.
    detail : str
        A one-line explanation of a failure (empty when it holds).
    method : {"bound", "ldl", "diagonal", "none"}
        What decided: the rounding-error bound, the exact elimination, the
        diagonal (a refuting entry, or a diagonal matrix), or nothing
        (non-square, non-symmetric, empty).
    """

    kind: Kind
    holds: bool
    symmetric: bool
    margin: fmpq | None
    margin_float: float | None
    index: int | None
    detail: str = ""
    method: str = "ldl"

    @property
    def margin_exact(self) -> str | None:
        """``margin`` as a reduced ``"p/q"`` string."""
        return None if self.margin is None else rational_str(self.margin)

    def __bool__(self) -> bool:
        return self.holds


def _pivot_failure(k: int, p: fmpz | fmpq, pivot: fmpq, row: list, strict: bool
                   ) -> tuple[bool, fmpq, int, str] | None:
    """The elimination's verdict at pivot ``k`` (``p`` its sign-carrying
    numerator or itself, ``pivot`` the LDL^T pivot, ``row`` its row): a
    negative pivot (or a zero one, when ``strict``) fails; a zero pivot
    with a non-zero entry to its right fails (a negative 2x2 principal
    minor); else None."""
    if p < 0 or (strict and p == 0):
        word = "negative" if p < 0 else "zero"
        return False, pivot, k, f"pivot {k} of the LDL^T elimination is {word} ({rational_str(pivot)})"
    if p == 0:
        for j in range(k + 1, len(row)):
            if row[j] != 0:
                return (False, pivot, k,
                        f"pivot {k} is zero but its column has a non-zero entry in row {j}, "
                        f"so a 2x2 principal minor of the Schur complement is negative")
    return None


def _ldl_scan(M: fmpq_mat, strict: bool) -> tuple[bool, fmpq | None, int | None, str]:
    """Symmetric fraction-free elimination of ``M``; see the module docstring.

    Only the upper triangle of the trailing block is updated.  With ``K`` the
    set of pivots used so far (zero pivots with a zero row are skipped, so
    they are not in ``K``), entry ``a[i][j]`` holds the integer minor
    ``det N[K+i, K+j]`` and ``prev = det N[K, K] > 0``; Sylvester's identity
    makes the ``//`` division exact.  The LDL^T pivot of ``M`` at ``k`` is
    ``a[k][k] / (prev * delta)``.
    """
    n = M.nrows()
    if n == 0:
        return True, None, None, ""
    if _definite.common_denominator(M) is None:
        # long distinct denominators: over one denominator every minor would
        # carry their product; reduced rationals keep the Schur complements short
        return _ldl_rational(M, strict)
    N, delta = M.numer_denom()
    a = N.tolist()
    prev = fmpz(1)
    min_pivot: fmpq | None = None
    for k in range(n):
        rk = a[k]
        p = rk[k]
        pivot = fmpq(p, prev * delta)
        if min_pivot is None or pivot < min_pivot:
            min_pivot = pivot
        failure = _pivot_failure(k, p, pivot, rk, strict)
        if failure is not None:
            return failure
        if p == 0:
            continue
        for i in range(k + 1, n):
            ai = a[i]
            aik = rk[i]
            if aik == 0:
                for j in range(i, n):
                    ai[j] = (p * ai[j]) // prev
            else:
                for j in range(i, n):
                    ai[j] = (p * ai[j] - aik * rk[j]) // prev
        prev = p
    return True, min_pivot, None, ""


def _ldl_rational(M: fmpq_mat, strict: bool) -> tuple[bool, fmpq | None, int | None, str]:
    """The elimination of :func:`_ldl_scan` in reduced rationals: the same
    pivots (``a[k][k]`` is the LDL^T pivot itself), the same decisions and
    messages, for matrices whose entries have long distinct denominators
    (each Schur complement entry is a ratio of minors of ``M``, kept in
    lowest terms)."""
    n = M.nrows()
    a = M.tolist()
    min_pivot: fmpq | None = None
    for k in range(n):
        rk = a[k]
        pivot = rk[k]
        if min_pivot is None or pivot < min_pivot:
            min_pivot = pivot
        failure = _pivot_failure(k, pivot, pivot, rk, strict)
        if failure is not None:
            return failure
        if pivot == 0:
            continue
        for i in range(k + 1, n):
            aik = rk[i]
            if aik == 0:
                continue
            f = aik / pivot
            ai = a[i]
            for j in range(i, n):
                if rk[j] != 0:
                    ai[j] -= f * rk[j]
    return True, min_pivot, None, ""


#: Set (to anything but "" or "0") to make every ``method="auto"`` decision
#: also run the exact elimination and raise :class:`AssertionError` if the
#: two verdicts differ.  The test suites set it, so that every certificate
#: they build or verify is decided both ways.
CROSS_CHECK_ENV = "LQVERIFY_DEFINITENESS_CROSS_CHECK"

#: Bits of the grid of the rounded Cholesky factor (its entries are at most
#: about 4 in magnitude after scaling, so 62 fractional bits keep every
#: entry to within 2^-63 of the float factor).
_GRID_BITS = 62


def _scaled(M: fmpq_mat) -> tuple[fmpz_mat, list[int], int, list[int]] | None:
    """``M_s = T M T`` as an integer matrix over one denominator, and the
    exponents.

    Returns ``(N_s, entries, den, e)`` with ``M_s = N_s / den`` (``entries``
    its row-major Python integers) and ``T = diag(2^e_i)`` chosen from the
    diagonal so that ``M_s[i][i]`` is in ``[1/4, 2)``, or in ``[1/4, 32)``
    with one exponent for all (the largest, ``e_i`` differing by at most 2:
    then FLINT scales, no Python loop); None when a diagonal entry is not
    positive.
    """
    n = M.nrows()
    N, delta = M.numer_denom()
    den = int(delta)
    dbits = den.bit_length()
    diag = [int(N[i, i]) for i in range(n)]
    if any(x <= 0 for x in diag):
        return None
    # m_ii = diag_i / den is within a factor 2 of 2^(bits(diag_i) - bits(den)).
    e = [(dbits - x.bit_length()) // 2 for x in diag]
    lo, hi = min(e), max(e)
    if hi - lo <= 2:
        e = [hi] * n
        if hi >= 0:
            N_s = N * (1 << (2 * hi))
        else:
            N_s = N
            den <<= -2 * hi
        return N_s, [int(x) for x in N_s.entries()], den, e
    a = [int(x) for x in N.entries()]
    shifts = [k - lo for k in e]
    out = [a[i * n + j] << (shifts[i] + shifts[j]) for i in range(n) for j in range(n)]
    # den' = den * 2^(-2 lo) when lo < 0, else the entries carry 2^(2 lo).
    if lo >= 0:
        out = [x << (2 * lo) for x in out]
    else:
        den <<= -2 * lo
    return fmpz_mat(n, n, out), out, den, e


def _float_cholesky(a: list[list[float]], shift: float) -> list[list[float]] | None:
    """Rows of the lower Cholesky factor of ``a - shift I`` in floats, or
    None when a pivot is not positive (or not finite)."""
    L: list[list[float]] = []
    for i, ai in enumerate(a):
        Li: list[float] = []
        for j in range(i):
            Lj = L[j]
            Li.append((ai[j] - sum(map(mul, Li, Lj))) / Lj[j])
        dval = ai[i] - shift - sum(map(mul, Li, Li))
        if not (dval > 0.0 and math.isfinite(dval)):
            return None
        Li.append(math.sqrt(dval))
        L.append(Li)
    return L


def _lambda_min_estimate(L: list[list[float]], steps: int = 8) -> float:
    """Inverse iteration with ``M = L L^T``: an estimate (from above) of the
    smallest eigenvalue.  Floating point, untrusted: it only chooses a shift."""
    n = len(L)
    x = [1.0 / math.sqrt(n)] * n
    lam = math.inf
    for _ in range(steps):
        y = [0.0] * n  # L y = x
        for i in range(n):
            Li = L[i]
            y[i] = (x[i] - sum(map(mul, Li[:i], y))) / Li[i]
        z = [0.0] * n  # L^T z = y
        for i in range(n - 1, -1, -1):
            z[i] = (y[i] - sum(L[k][i] * z[k] for k in range(i + 1, n))) / L[i][i]
        xz = sum(map(mul, x, z))
        norm = math.sqrt(sum(map(mul, z, z)))
        if not (xz > 0 and norm > 0 and math.isfinite(norm)):
            return 0.0
        lam = 1.0 / xz  # Rayleigh quotient x^T x / x^T M^-1 x, with |x| = 1
        x = [v / norm for v in z]
    return lam


class _Scaled:
    """``M_s = T M T`` for the decisions: its floats ``a`` and exact
    evaluators, over one common denominator (``N_s / den``, exact) when that
    is short, else on the entry-wise grid (:class:`._definite.Grid`, with
    its rounding term).  Built by :func:`_scaled_for`."""

    def __init__(self, n: int, e: list[int], a: list[list[float]] | None, *,
                 N_s: fmpz_mat | None = None, den: int = 1, grid: _definite.Grid | None = None) -> None:
        self.n, self.e, self.a = n, e, a
        self.N_s, self.den, self.grid = N_s, den, grid

    def bound(self, L: list[list[float]], shift: float) -> fmpq | None:
        if self.grid is not None:
            return self.grid.bound(L, shift)
        assert self.N_s is not None
        return _exact_bound(self.N_s, self.den, L, shift)

    def quad_upper(self, x: Sequence[int]) -> Fraction:
        """An upper bound on ``x^T M_s x`` (exact on the common denominator)."""
        if self.grid is not None:
            return self.grid.quad_upper(x)
        assert self.N_s is not None
        X = fmpz_mat(self.n, 1, list(x))
        return Fraction(int((X.transpose() * self.N_s * X)[0, 0]), self.den)

    def scale_sq(self) -> fmpq:
        """``min_i 4^(-e_i)``: ``lambda_min(M) >= lambda_min(M_s)`` times this."""
        return fmpq(1, 4) ** max(self.e) if self.e else fmpq(1)


def _scaled_for(M: fmpq_mat) -> _Scaled | None:
    """:class:`_Scaled` of ``M`` (None when a diagonal entry is not positive):
    the common denominator when :func:`._definite.common_denominator` finds a
    short one, else the grid."""
    n = M.nrows()
    if _definite.common_denominator(M) is not None:
        sc = _scaled(M)
        if sc is None:
            return None
        N_s, ints, den, e = sc
        try:
            a: list[list[float]] | None = [[ints[i * n + j] / den for j in range(n)] for i in range(n)]
        except OverflowError:
            a = None
        if a is not None and not all(math.isfinite(x) for row in a for x in row):
            a = None
        return _Scaled(n, e, a, N_s=N_s, den=den)
    diag = [M[i, i] for i in range(n)]
    if any(x <= 0 for x in diag):
        return None
    e = [(int(x.q.bit_length()) - int(x.p.bit_length())) // 2 for x in diag]
    grid = _definite.Grid.from_exact(M, e)
    return _Scaled(n, e, grid.floats(), grid=grid)


def _bound_test(M: fmpq_mat) -> tuple[fmpq, float] | None:
    """The rounding-error bound of the module docstring: a proven lower bound
    on ``lambda_min(M)`` (positive) and the shift used, or None when it is
    inconclusive."""
    sc = _scaled_for(M)
    return None if sc is None else _bound_scaled(sc)


def _bound_scaled(sc: _Scaled) -> tuple[fmpq, float] | None:
    """:func:`_bound_test` on a prepared :class:`_Scaled`."""
    n, a = sc.n, sc.a
    if a is None:
        return None
    shift = math.ldexp(n + 8, -44)
    first = _float_cholesky(a, shift)
    margin = None if first is None else sc.bound(first, shift)
    if margin is None:
        unshifted = _float_cholesky(a, 0.0)
        if unshifted is None:
            return None
        lam = _lambda_min_estimate(unshifted)
        for div in (4.0, 64.0):
            shift = lam / div
            if not shift > 0:
                break
            L = _float_cholesky(a, shift)
            margin = None if L is None else sc.bound(L, shift)
            if margin is not None:
                break
    if margin is None:
        return None
    # lambda_min(M) >= lambda_min(M_s) min_i 2^(-2 e_i)
    return margin * sc.scale_sq(), shift


def _refute(sc: _Scaled) -> tuple[fmpq, int, str] | None:
    """A vector ``y = T x`` with ``y^T M y < 0``, proven (from the float
    factorization's breakdown, :func:`._definite.negative_direction`): an
    upper bound on ``lambda_min(M)`` (negative, the Rayleigh quotient's
    bound) and a detail, or None."""
    if sc.a is None:
        return None
    found = _definite.negative_direction(sc.a)
    if found is None or not any(found[0]):
        return None
    x, row = found
    upper = sc.quad_upper(x)
    if not upper < 0:
        return None
    norm_sq = sum(Fraction(v * v) * (Fraction(4) ** e) for v, e in zip(x, sc.e, strict=True) if v)
    rayleigh = upper / norm_sq
    return (fmpq(rayleigh.numerator, rayleigh.denominator), row,
            f"y^T M y < 0 for the vector y = T x of the factorization's breakdown at row {row} "
            f"(Rayleigh quotient <= {float(rayleigh):.3g}, so lambda_min < 0)")


def _refuse(work: int, max_work: int | None, n: int, what: str) -> None:
    """Raise :class:`CertificateLimitError` when ``work > max_work``."""
    if max_work is not None and work > max_work:
        raise CertificateLimitError(
            f"beyond the checker's limits (an exact {what} of a matrix of order {n} is needed, about "
            f"{work:.2g} word operations, more than max_exact_work = {max_work}); raise with "
            f"--max-exact-work", limit="max_exact_work")


def _rank_split(M: fmpq_mat, sc: _Scaled, max_work: int | None = None) -> tuple[int, int, int] | None:
    """``(r, n, k)`` when ``M`` is proven positive semidefinite of rank
    ``r < n`` (a positive definite principal block of order ``r`` with an
    exactly zero Schur complement: :func:`._definite.schur_is_zero`; ``k``
    the first row outside that block), else None (undecided: the
    elimination decides)."""
    n = M.nrows()
    if sc.a is None or sc.N_s is None:  # long distinct denominators: the rational elimination decides
        return None
    J = _definite.modular_pivots(sc.N_s)
    r = len(J)
    if r == n:
        return None
    t = M.tolist()
    first = min(set(range(n)) - set(J))
    if r == 0:
        return (0, n, first) if all(x == 0 for x in M.entries()) else None
    MJJ = fmpq_mat(r, r, [t[i][j] for i in J for j in J])
    if _bound_test(MJJ) is None:
        return None
    _refuse(_definite.schur_work(sc.N_s, J), max_work, n, f"rank split (rank {r})")
    return (r, n, first) if _definite.schur_is_zero(sc.N_s, J) is True else None


def _exact_bound(N_s: fmpz_mat, den: int, L: list[list[float]], shift: float) -> fmpq | None:
    """``s - r`` with ``r >= ||M_s - s I - R R^T||_F`` computed exactly (``R``
    the factor ``L`` rounded to the grid), when positive; else None."""
    n = N_s.nrows()
    k = _GRID_BITS
    R = fmpz_mat(n, n, [round(math.ldexp(L[i][j], k)) if j <= i else 0
                        for i in range(n) for j in range(n)])
    # s = S / 2^(2k), exactly (a float times a power of two is an integer
    # once the power is large enough; round down to stay a lower shift).
    S = math.floor(math.ldexp(shift, 2 * k))
    if S <= 0:
        return None
    scale = 1 << (2 * k)
    # 2^(2k) den E = 2^(2k) N_s - den (R R^T + S I)
    RRt = R * R.transpose()
    for i in range(n):
        RRt[i, i] += S
    E = N_s * scale - RRt * den
    norm_sq = sum(x * x for x in E.entries())
    total = scale * den
    if not norm_sq < (S * den) ** 2:
        return None
    r = Fraction(sqrt_upper(fmpq(int(norm_sq), int(total) ** 2)))
    margin = Fraction(S, scale) - r
    if not margin > 0:
        return None
    return fmpq(margin.numerator, margin.denominator)


def _is_diagonal(M: fmpq_mat) -> bool:
    """Whether every off-diagonal entry is zero (one comparison in FLINT)."""
    n = M.nrows()
    D = fmpq_mat(n, n)
    for i in range(n):
        D[i, i] = M[i, i]
    return M == D


def _diagonal_verdict(M: fmpq_mat, strict: bool) -> tuple[fmpq, int, str] | None:
    """A diagonal entry that refutes the property (``< 0``, or ``= 0`` for a
    strict test), or None."""
    for i in range(M.nrows()):
        m = M[i, i]
        if m < 0 or (strict and m == 0):
            word = "negative" if m < 0 else "zero"
            return m, i, (f"diagonal entry [{i}][{i}] is {word} ({rational_str(m)}), so e_{i}^T M e_{i} "
                          f"{'<' if m < 0 else '='} 0")
    return None


class Lazy:
    """A matrix given by a formula over exact leaves, evaluated only as far
    as the decision needs: in rational arithmetic (:meth:`exact`), or as an
    enclosure in ball arithmetic (:meth:`ball`, FLINT's ``arb_mat``: every
    entry of the exact matrix lies in its ball).

    :func:`definiteness` decides a ``Lazy`` from its enclosure when its
    leaves have long distinct denominators (the exact product would cost
    time and memory of the order of their product) and the enclosure
    decides; otherwise it forms the exact matrix and decides as for an
    ``fmpq_mat``.  The enclosure is used only when the matrix is symmetric
    by construction: ``symmetric`` names the leaves whose exact symmetry
    makes the formula's value symmetric (each formula is a sum of those
    leaves, congruences ``F^T S F`` of them and blocks ``[[S1, G], [G^T,
    S2]]``); if one of them is not symmetric, the exact matrix is formed and
    its symmetry checked.

    Parameters
    ----------
    formula : callable
        ``formula(*leaves)`` with ``fmpq_mat`` leaves gives the matrix; with
        ``arb_mat`` leaves, its enclosure (the formula uses only ``+``,
        ``-``, ``*``, ``transpose``, :func:`block` and rational scalars).
    leaves : sequence of fmpq_mat
        The exact inputs.
    symmetric : sequence of fmpq_mat, keyword-only
        The leaves whose symmetry makes the value symmetric.
    """

    def __init__(self, formula, leaves: Sequence[fmpq_mat], *, symmetric: Sequence[fmpq_mat]) -> None:
        self.formula = formula
        self.leaves = tuple(leaves)
        self.symmetric_leaves = tuple(symmetric)
        self._exact: fmpq_mat | None = None

    def exact(self) -> fmpq_mat:
        """The matrix in rational arithmetic (computed once).

        Returns
        -------
        fmpq_mat
            ``formula(*leaves)``.
        """
        if self._exact is None:
            self._exact = self.formula(*self.leaves)
        return self._exact

    def ball(self, prec: int) -> flint.arb_mat:
        """An enclosure computed in ball arithmetic.

        Parameters
        ----------
        prec : int
            The working precision in bits (FLINT's ``ctx.prec``, restored
            afterwards).

        Returns
        -------
        arb_mat
            ``formula`` of the leaves as balls: every exact entry lies in
            its ball.
        """
        old = flint.ctx.prec
        try:
            flint.ctx.prec = prec
            return self.formula(*[flint.arb_mat(M) for M in self.leaves])
        finally:
            flint.ctx.prec = old

    def cheap(self, cache: dict[int, bool] | None = None) -> bool:
        """Whether every leaf has a short common denominator (then the exact
        matrix is formed: products of such leaves stay short).

        Parameters
        ----------
        cache : dict or None, default None
            Maps ``id(leaf)`` to the answer, for leaves that outlive it (the
            checker keeps one per certificate, filled while parsing).

        Returns
        -------
        bool
            True when every leaf's common denominator is short
            (:func:`._definite.common_denominator`).
        """
        for M in self.leaves:
            key = id(M)
            if cache is not None and key in cache:
                short = cache[key]
            else:
                short = _definite.common_denominator(M) is not None
                if cache is not None:
                    cache[key] = short
            if not short:
                return False
        return True

    def symmetric_by_construction(self) -> bool:
        """Whether the value is symmetric by construction.

        Returns
        -------
        bool
            True when at least one leaf is named ``symmetric`` and every
            leaf so named is exactly symmetric.
        """
        return bool(self.symmetric_leaves) and all(asymmetry(M) is None for M in self.symmetric_leaves)


#: Precision (bits) of the enclosures of :class:`Lazy` matrices.
_BALL_PREC = 320


def _ball_upper(x: flint.arb) -> fmpq:
    """The upper end ``mid + rad`` of a ball, exactly."""
    m, e = (int(v) for v in x.mid().man_exp())
    r, f = (int(v) for v in x.rad().mid().man_exp())
    return to_fmpq(Fraction(m) * Fraction(2) ** e + Fraction(r) * Fraction(2) ** f)


def _ball_decision(M: Lazy, kind: Kind) -> DefinitenessResult | None:
    """Decide ``M`` from an enclosure, when the rounding-error bound proves it
    definite or a vector refutes it (:class:`._definite.Grid.from_balls`);
    None otherwise."""
    negated = kind in ("nd", "nsd")
    B = M.ball(_BALL_PREC)
    if negated:
        B = B * fmpq(-1)
    strict = kind in ("pd", "nd")
    cross_check = os.environ.get(CROSS_CHECK_ENV, "0") not in ("", "0")

    def done(holds: bool, margin: fmpq, index: int | None, detail: str, how: str) -> DefinitenessResult:
        if cross_check:
            target = -M.exact() if negated else M.exact()
            if _ldl_scan(target, strict=strict)[0] != holds:
                raise AssertionError(f"definiteness: the enclosure's {how} test says {holds} but the exact "
                                     f"elimination does not (n = {B.nrows()}): a bug in one of them")
        if negated and detail:
            detail += " (of the negated matrix)"
        return DefinitenessResult(kind, holds, True, margin, to_float(margin), index, detail, how)

    for i in range(B.nrows()):
        x = B[i, i]
        if x < 0:  # the whole ball: e_i^T M e_i < 0
            upper = _ball_upper(x)
            return done(False, upper, i, f"diagonal entry [{i}][{i}] is negative (at most "
                        f"{to_float(upper):.6g}, from an enclosure), so e_{i}^T M e_{i} < 0", "diagonal")
    grid = _definite.Grid.from_balls(B)
    if grid is None:
        return None
    sc = _Scaled(grid.n, grid.e, grid.floats(), grid=grid)
    bound = _bound_scaled(sc)
    if bound is not None:
        return done(True, bound[0], None, "", "bound")
    refuted = _refute(sc)
    if refuted is not None:
        return done(False, refuted[0], refuted[1], refuted[2], "vector")
    return None


def _zero_diagonal_verdict(M: fmpq_mat) -> tuple | None:
    """For ``M >= 0`` (no negative diagonal entry): a zero diagonal entry
    with a non-zero entry in its row refutes it (the ``2 x 2`` principal
    minor ``-m_ij^2 < 0``): ``(False, i, detail)``; zero rows and columns
    are dropped (``M >= 0`` iff the rest is): ``(True, rest, kept rows)``;
    None when no diagonal entry is zero."""
    n = M.nrows()
    zeros = [i for i in range(n) if M[i, i] == 0]
    if not zeros:
        return None
    rows = M.tolist()
    for i in zeros:
        for j in range(n):
            if rows[i][j] != 0:
                return (False, i, f"diagonal entry [{i}][{i}] is zero but entry [{i}][{j}] is not, so the "
                                  f"2x2 principal minor on rows {min(i, j)}, {max(i, j)} is negative")
    keep = [i for i in range(n) if M[i, i] != 0]
    return (True, fmpq_mat(len(keep), len(keep), [rows[i][j] for i in keep for j in keep]), keep)


def definiteness(M: fmpq_mat | Lazy, kind: Kind, *, method: Method = "auto",
                 max_work: int | None = None, cache: dict[int, bool] | None = None) -> DefinitenessResult:
    r"""Decide exactly whether a rational matrix is PD, PSD, ND or NSD.

    Parameters
    ----------
    M : fmpq_mat, shape (n, n)
        The matrix.  It must be exactly symmetric; a non-symmetric matrix
        fails every test (``symmetric=False``), since a quadratic form only
        sees the symmetric part and a certificate that relies on an
        asymmetric matrix is malformed mathematics.
    kind : {"pd", "psd", "nd", "nsd"}
        ``"nd"``/``"nsd"`` test ``-M`` for ``"pd"``/``"psd"``.
    method : {"auto", "bound", "ldl"}, keyword-only
        ``"auto"`` (default): the rounding-error bound, then the exact
        elimination when the bound is inconclusive; ``"bound"``: the bound
        alone (an inconclusive bound gives ``holds=False`` with a detail
        saying so, never a wrong "holds"); ``"ldl"``: the exact elimination
        alone.  Both are exact decisions (see the module docstring); they
        differ in cost and in what ``margin`` means.
    max_work : int or None, default None
        (Keyword-only.)  Refuse an exact decision (the rank split or the
        elimination) whose estimated word operations exceed this (``None``:
        no limit).
    cache : dict or None, default None
        (Keyword-only.)  For a :class:`Lazy` ``M``: see :meth:`Lazy.cheap`.

    Returns
    -------
    DefinitenessResult

    Raises
    ------
    CertificateLimitError
        The exact decision would exceed ``max_work``.

    Examples
    --------
    >>> from lqverify.certificates.exact import matrix, definiteness
    >>> definiteness(matrix([[1, 1], [1, 1]]), "psd").holds
    True
    >>> definiteness(matrix([[1, 1], [1, 1]]), "pd").holds
    False
    >>> r = definiteness(matrix([[2, 1], [1, 2]]), "pd")
    >>> r.holds, r.method, 0 < r.margin <= 1   # lambda_min = 1
    (True, 'bound', True)
    """
    if kind not in _KIND_TEXT:
        raise ValueError(f"kind must be one of {sorted(_KIND_TEXT)}; got {kind!r}")
    if method not in ("auto", "bound", "ldl"):
        raise ValueError(f"method must be 'auto', 'bound' or 'ldl'; got {method!r}")
    if isinstance(M, Lazy):
        if method != "ldl" and M.symmetric_by_construction() and not M.cheap(cache):
            fast = _ball_decision(M, kind)
            if fast is not None:
                return fast
        M = M.exact()
    if M.nrows() != M.ncols():
        return DefinitenessResult(
            kind, False, False, None, None, None,
            f"matrix is not square ({M.nrows()} x {M.ncols()})", "none",
        )
    bad = asymmetry(M)
    if bad is not None:
        i, j = bad
        return DefinitenessResult(
            kind, False, False, None, None, None,
            f"matrix is not symmetric: entry [{i}][{j}] = {rational_str(M[i, j])} "
            f"but [{j}][{i}] = {rational_str(M[j, i])}", "none",
        )
    if M.nrows() == 0:
        return DefinitenessResult(kind, True, True, None, None, None, "", "none")
    negated = kind in ("nd", "nsd")
    strict = kind in ("pd", "nd")
    target = -M if negated else M
    suffix = " (elimination of the negated matrix)" if negated else ""

    kept: list[int] | None = None  # rows kept when zero rows and columns were dropped

    def result(holds: bool, margin: fmpq | None, index: int | None, detail: str,
               how: str) -> DefinitenessResult:
        if kept is not None:
            # M is the kept block plus zero rows and columns: lambda_min(M) =
            # min(lambda_min(block), 0), so a verdict of >= 0 has margin 0
            # exactly; indices are mapped back to the rows of M
            if holds:
                margin = fmpq(0)
            if index is not None:
                index = kept[index]
            if detail and how in ("ldl", "vector", "rank"):  # their details name rows of the block
                detail += " (in the matrix without its zero rows and columns)"
        if negated and detail:
            detail += suffix if how == "ldl" else " (of the negated matrix)"
        return DefinitenessResult(kind, holds, True, margin,
                                  None if margin is None else to_float(margin), index, detail, how)

    cross_check = method == "auto" and os.environ.get(CROSS_CHECK_ENV, "0") not in ("", "0")

    def confirm(holds: bool, how: str) -> None:
        if cross_check and _ldl_scan(target, strict=strict)[0] != holds:
            raise AssertionError(
                f"definiteness: the {how} test says {_KIND_TEXT[kind]} is {holds} but the exact "
                f"elimination says {not holds} (n = {M.nrows()}): a bug in one of them")

    if method != "ldl":
        diag = _diagonal_verdict(target, strict)
        if diag is not None:
            confirm(False, "diagonal")
            return result(False, diag[0], diag[1], diag[2], "diagonal")
        if _is_diagonal(target):
            # its eigenvalues are its diagonal entries, none of which refutes
            smallest = min(target[i, i] for i in range(target.nrows()))
            confirm(True, "diagonal")
            return result(True, smallest, None, "", "diagonal")
        if not strict:
            zero = _zero_diagonal_verdict(target)
            if zero is not None:
                if zero[0] is False:
                    confirm(False, "zero-diagonal")
                    return result(False, fmpq(0), zero[1], zero[2], "diagonal")
                target, kept = zero[1], zero[2]   # the zero rows and columns dropped: the same verdict
                if target.nrows() == 0:
                    confirm(True, "zero matrix")
                    return result(True, fmpq(0), None, "", "diagonal")
        sc = _scaled_for(target)
        bound = None if sc is None else _bound_scaled(sc)
        if bound is not None:
            confirm(True, "rounding-error bound")
            return result(True, bound[0], None, "", "bound")
        if method == "bound":
            return result(False, None, None,
                          "the rounding-error bound is inconclusive (the matrix may be singular, "
                          "nearly singular or indefinite); the exact elimination decides", "bound")
        refuted = None if sc is None else _refute(sc)
        if refuted is not None:
            confirm(False, "refuting vector")
            return result(False, refuted[0], refuted[1], refuted[2], "vector")
        split = None if sc is None else _rank_split(target, sc, max_work)
        if split is not None:
            r, n, first_dependent = split
            confirm(not strict, "rank split")
            if strict:
                return result(False, fmpq(0), first_dependent,
                              f"the matrix is singular: rank {r} < {n} (a positive definite principal "
                              f"block of order {r} whose Schur complement is exactly zero)", "rank")
            return result(True, fmpq(0), None, "", "rank")
    if method == "auto" and BALL_LDL_MIN_ORDER <= target.nrows() <= BALL_LDL_MAX_ORDER:
        low = _ball_ldl_pivot(target)
        if low is not None:  # every pivot of the enclosure is positive: M > 0
            confirm(True, "ball elimination")
            return result(True, low, None, "", "ball-ldl")
    if max_work is not None:
        rational = _definite.common_denominator(target) is None
        _refuse(_definite.elimination_work(target, rational), max_work, target.nrows(), "elimination")
    holds, margin, index, detail = _ldl_scan(target, strict=strict)
    return result(holds, margin, index, detail, "ldl")


#: Orders from which a definite matrix the rounding-error bound could not
#: decide is first tried by :func:`_ball_ldl_pivot` (below, the exact
#: elimination is as fast).
BALL_LDL_MIN_ORDER = 16

#: ... and up to which: the elimination runs in Python over ``arb`` entries,
#: ``n^3 / 3`` operations (0.04 s at order 51, 0.5 s at 120; a 600 x 600
#: matrix would take longer than the refusal of its exact elimination).
BALL_LDL_MAX_ORDER = 120


def _ball_ldl_pivot(M: fmpq_mat) -> fmpq | None:
    """The LDL^T elimination of ``M`` on FLINT balls at :data:`_BALL_PREC`
    bits: when every pivot's ball is positive, the exact pivots (which the
    balls enclose) are positive and ``M > 0``; returns the smallest pivot's
    lower end (exact), or ``None`` when a pivot's ball is not positive (the
    exact elimination then decides).  For margins below binary64's reach
    (refined witnesses, ``lambda_min ~ 1e-28``), where the exact elimination
    of long rationals was the cost."""
    old = flint.ctx.prec
    flint.ctx.prec = _BALL_PREC
    try:
        n = M.nrows()
        a = [[flint.arb(x) for x in row] for row in M.tolist()]
        low = None
        for k in range(n):
            d = a[k][k]
            if not d > 0:
                return None
            bound = -_ball_upper(-d)
            low = bound if low is None or bound < low else low
            row_k = a[k]
            for i in range(k + 1, n):  # Gaussian elimination: the pivots are LDL^T's
                if row_k[i].is_zero():
                    continue
                f = a[i][k] / d
                row_i = a[i]
                for j in range(k + 1, n):
                    row_i[j] -= f * row_k[j]
        return low
    finally:
        flint.ctx.prec = old


def is_pd(M: fmpq_mat) -> bool:
    """Whether ``M`` is exactly symmetric positive definite.

    Parameters
    ----------
    M : fmpq_mat
        The matrix.

    Returns
    -------
    bool
        ``definiteness(M, "pd").holds``.
    """
    return definiteness(M, "pd").holds


def is_psd(M: fmpq_mat) -> bool:
    """Whether ``M`` is exactly symmetric positive semidefinite.

    Parameters
    ----------
    M : fmpq_mat
        The matrix.

    Returns
    -------
    bool
        ``definiteness(M, "psd").holds``.
    """
    return definiteness(M, "psd").holds
