r"""Exact rational linear algebra for the certificate checker.

Everything here is exact over :math:`\mathbb{Q}`: matrices are FLINT
``fmpq_mat`` objects (python-flint), scalars ``fmpq``.  No floating point
enters a decision; floats appear only in reports (``margin_float``).

The one non-trivial algorithm is :func:`definiteness`, which decides whether
a symmetric rational matrix is positive (semi)definite by symmetric Gaussian
elimination without pivoting, :math:`M = L D L^T`.  Sylvester's criterion in
pivot form says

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
:math:`n^3/6` big-integer multiply-subtract-exact-divide steps with no gcds.
A ``60 x 60`` matrix whose entries carry 250-bit denominators takes about one
second.

This module imports only the standard library and ``flint`` (see
:mod:`lqverify.certificates`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction
from typing import Iterable, Literal, Sequence

import flint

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
    "asymmetry",
]

fmpq = flint.fmpq
fmpz = flint.fmpz
fmpq_mat = flint.fmpq_mat

Kind = Literal["pd", "psd", "nd", "nsd"]

_KIND_TEXT = {
    "pd": "positive definite",
    "psd": "positive semidefinite",
    "nd": "negative definite",
    "nsd": "negative semidefinite",
}


# ---------------------------------------------------------------- scalars


def to_fmpq(x: "fmpq | fmpz | Fraction | int") -> fmpq:
    """Convert an exact rational (``int``, ``Fraction``, ``fmpz``, ``fmpq``)
    to ``fmpq``.

    Floats are deliberately not accepted here: the certificate parser
    (:func:`lqverify.certificates.format.to_fraction`) decides what a float
    means before anything reaches this module.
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
    """The same rational as a :class:`fractions.Fraction`."""
    return Fraction(int(q.p), int(q.q))


def rational_str(q: "fmpq | Fraction | int") -> str:
    """Reduced ``"p/q"`` string of ``q``, or ``"p"`` when ``q`` is an integer."""
    q = to_fmpq(q)
    # FLINT's own conversion: no Python int-to-str digit limit, and fast.
    return str(q.p) if q.q == 1 else f"{q.p}/{q.q}"


def to_float(q: "fmpq | Fraction | int") -> float:
    """Nearest float to ``q`` (correctly rounded); ``+-inf`` beyond the
    float range."""
    fr = fmpq_to_fraction(to_fmpq(q))
    try:
        return float(fr)
    except OverflowError:
        return math.inf if fr > 0 else -math.inf


def sqrt_upper(q: "fmpq | Fraction | int") -> float:
    """A float ``x`` with ``x >= sqrt(q)`` exactly, at most one ulp above
    the correctly rounded square root.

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


def matrix(rows: Sequence[Sequence["fmpq | Fraction | int"]], ncols: int | None = None) -> fmpq_mat:
    """Build an ``fmpq_mat`` from a list of rows of exact rationals.

    ``ncols`` must be given when every row is empty (an ``r x 0`` matrix).
    """
    r = len(rows)
    c = len(rows[0]) if r and ncols is None else (ncols or 0)
    flat = [to_fmpq(x) for row in rows for x in row]
    if len(flat) != r * c:
        raise ValueError("rows of unequal length")
    return fmpq_mat(r, c, flat)


def column(entries: Iterable["fmpq | Fraction | int"]) -> fmpq_mat:
    """An ``n x 1`` column vector."""
    flat = [to_fmpq(x) for x in entries]
    return fmpq_mat(len(flat), 1, flat)


def identity(n: int) -> fmpq_mat:
    """The ``n x n`` identity."""
    return fmpq_mat(n, n, [1 if i == j else 0 for i in range(n) for j in range(n)])


def zeros(r: int, c: int) -> fmpq_mat:
    """The ``r x c`` zero matrix."""
    return fmpq_mat(r, c)


def block(M11: fmpq_mat, M12: fmpq_mat, M21: fmpq_mat, M22: fmpq_mat) -> fmpq_mat:
    """The ``2 x 2`` block matrix ``[[M11, M12], [M21, M22]]``."""
    if M11.nrows() != M12.nrows() or M21.nrows() != M22.nrows():
        raise ValueError("block rows have unequal heights")
    if M11.ncols() != M21.ncols() or M12.ncols() != M22.ncols():
        raise ValueError("block columns have unequal widths")
    top = [a + b for a, b in zip(M11.tolist(), M12.tolist())]
    bottom = [a + b for a, b in zip(M21.tolist(), M22.tolist())]
    r = M11.nrows() + M21.nrows()
    c = M11.ncols() + M12.ncols()
    return fmpq_mat(r, c, [x for row in top + bottom for x in row])


def trace(M: fmpq_mat) -> fmpq:
    """``tr(M)`` of a square matrix."""
    if M.nrows() != M.ncols():
        raise ValueError("trace of a non-square matrix")
    total = fmpq(0)
    for k in range(M.nrows()):
        total += M[k, k]
    return total


def asymmetry(M: fmpq_mat) -> tuple[int, int] | None:
    """The first ``(i, j)`` (row-major, ``i < j``) with ``M[i, j] != M[j, i]``,
    or ``None`` when ``M`` is exactly symmetric.

    A non-square matrix reports ``(-1, -1)``.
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
        The smallest LDL^T pivot of ``M`` (``pd``/``psd``) or of ``-M``
        (``nd``/``nsd``), over the pivots computed before the verdict: when
        the property fails this is the offending pivot (``<= 0`` for ``pd``,
        ``< 0`` or the zero pivot for ``psd``).  It is positive exactly when
        the definite property holds, and it bounds the extreme eigenvalue
        from above: every pivot is ``>= lambda_min`` (Cauchy interlacing).
        ``None`` for a non-symmetric or empty matrix.
    margin_float : float or None
        ``margin`` rounded to the nearest float.
    index : int or None
        The pivot index at which the test failed, ``None`` if it holds.
    detail : str
        A one-line explanation of a failure (empty when it holds).
    """

    kind: Kind
    holds: bool
    symmetric: bool
    margin: fmpq | None
    margin_float: float | None
    index: int | None
    detail: str = ""

    @property
    def margin_exact(self) -> str | None:
        """``margin`` as a reduced ``"p/q"`` string."""
        return None if self.margin is None else rational_str(self.margin)

    def __bool__(self) -> bool:
        return self.holds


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
        if p < 0 or (strict and p == 0):
            word = "negative" if p < 0 else "zero"
            return False, pivot, k, f"pivot {k} of the LDL^T elimination is {word} ({rational_str(pivot)})"
        if p == 0:
            for j in range(k + 1, n):
                if rk[j] != 0:
                    return (
                        False,
                        pivot,
                        k,
                        f"pivot {k} is zero but its column has a non-zero entry in row {j}, "
                        f"so a 2x2 principal minor of the Schur complement is negative",
                    )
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


def definiteness(M: fmpq_mat, kind: Kind) -> DefinitenessResult:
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

    Returns
    -------
    DefinitenessResult
        With the smallest pivot as the exact margin.

    Examples
    --------
    >>> from lqverify.certificates.exact import matrix, definiteness
    >>> definiteness(matrix([[1, 1], [1, 1]]), "psd").holds
    True
    >>> definiteness(matrix([[1, 1], [1, 1]]), "pd").holds
    False
    """
    if kind not in _KIND_TEXT:
        raise ValueError(f"kind must be one of {sorted(_KIND_TEXT)}; got {kind!r}")
    if M.nrows() != M.ncols():
        return DefinitenessResult(
            kind, False, False, None, None, None,
            f"matrix is not square ({M.nrows()} x {M.ncols()})",
        )
    bad = asymmetry(M)
    if bad is not None:
        i, j = bad
        return DefinitenessResult(
            kind, False, False, None, None, None,
            f"matrix is not symmetric: entry [{i}][{j}] = {rational_str(M[i, j])} "
            f"but [{j}][{i}] = {rational_str(M[j, i])}",
        )
    target = M if kind in ("pd", "psd") else -M
    holds, margin, index, detail = _ldl_scan(target, strict=kind in ("pd", "nd"))
    if kind in ("nd", "nsd") and detail:
        detail = detail + " (elimination of the negated matrix)"
    return DefinitenessResult(
        kind,
        holds,
        True,
        margin,
        None if margin is None else to_float(margin),
        index,
        detail,
    )


def is_pd(M: fmpq_mat) -> bool:
    """Whether ``M`` is exactly symmetric positive definite."""
    return definiteness(M, "pd").holds


def is_psd(M: fmpq_mat) -> bool:
    """Whether ``M`` is exactly symmetric positive semidefinite."""
    return definiteness(M, "psd").holds
