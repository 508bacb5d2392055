r"""Lemma 2 (``lemma:nonconvex_nonconcave``), the exact arithmetic behind its
certificates: the pieces of the rounding-error bound of
:mod:`lqverify.certificates.exact` against their definitions, at the
boundaries of the inequalities they decide.

* ``sqrt_upper(q)`` is the smallest float ``F`` with ``F^2 >= q`` (checked
  exactly: ``F^2 >= q > (F^-)^2``, ``F^-`` the float below ``F``).  This is
  what the docstring's recipe gives: ``u = s / 2^k`` with ``s =
  isqrt(floor(q 4^k)) + 1`` (or the exact root) is the least multiple of
  ``2^-k`` above ``sqrt(q)``; since ``s`` has about 70 (at least 53) bits,
  the upward-rounded root ``F`` is itself a multiple of ``2^-k``, so
  ``sqrt(q) <= u <= F`` and rounding ``u`` up gives ``F`` -- in particular
  for ``q`` a hair below ``F^2`` and for ``q`` exactly ``F^2``;
* ``_lambda_min_estimate(L, steps)`` is inverse iteration with ``M = L L^T``
  from ``x = 1 / sqrt(n)`` (unit norm): after ``j`` steps it is the
  Rayleigh quotient ``w^T w / w^T M^-1 w`` of ``w = M^-(j-1) 1``
  (recomputed here in exact rationals), for ``j = 1 .. 9``, with ``steps =
  8`` by default (the signature); it estimates ``lambda_min`` from above;
  on factors where the iteration underflows or cancels to ``x^T z = 0``
  it still returns a float, and that float is 0 ("no estimate", which
  ``_bound_test`` reads as "stop") or an upper estimate;
* ``_bound_test`` tries the shifts in the documented order, first
  ``(n + 8) 2^-44``, then ``lambda^ / 4``, then ``lambda^ / 64``, and uses
  the first that certifies: on ``diag(B1, B2)`` (``B1 = [[1, 1], [1, 1 +
  t]]``, ``B2 = [[1, -1], [-1, 1 + r t]]``, permuted; the start vector
  ``1`` lies along ``B2``'s eigenvector, so eight steps stop near
  ``lambda_min(B2) ~ r lambda_min``) the estimate over four is refuted
  and the third shift decides;
* ``_exact_bound`` is ``s - r``, ``s = floor(shift 2^124) / 2^124``, ``r``
  the upward-rounded ``||M_s - s I - R R^T||_F``, when ``||E||_F < s`` and
  ``s - r > 0``, else None -- at ``E = 0`` with the smallest grid shift
  ``s = 2^-124`` (it is ``s``), at ``s = 0`` (None), at ``||E||_F`` a hair
  below ``s`` (``r = s``, so None) and at ``||E||_F = s`` (None);
* ``_scaled`` uses one exponent for all (the largest) exactly when the
  diagonal's own exponents differ by at most 2 (here each diagonal entry
  ``c 4^j``, ``c in [1/2, 1)``, has a single exponent putting it in
  ``[1/4, 2)``);
* ``trace`` refuses a non-square matrix by name.

Broken inputs, rejected by the same checks: the float one ulp above the
root, the estimate divided by four (below ``lambda_min`` when converged),
the estimate over four as a lower bound, and a non-square matrix.
"""

import math
import struct
from fractions import Fraction

import numpy as np
import pytest
from flint import fmpq, fmpq_mat, fmpz_mat
from hypothesis import example, given
from hypothesis import strategies as st

from lqverify.certificates import exact

from ._record import record
from .test_lemma02_exact_definiteness import _pivots

RESULT, LABEL = "Lemma 2", "lemma:nonconvex_nonconcave"


def _ceil_root(q):
    """The smallest float ``F >= 0`` with ``F^2 >= q``, ``inf`` if none: a
    bisection over the ordered bit patterns of the non-negative floats, with
    exact comparisons."""
    lo, hi = 0, 0x7FF0000000000000  # the patterns of 0.0 and inf
    while lo < hi:
        mid = (lo + hi) // 2
        if Fraction(struct.unpack("<d", struct.pack("<q", mid))[0]) ** 2 >= q:
            hi = mid
        else:
            lo = mid + 1
    return struct.unpack("<d", struct.pack("<q", lo))[0]


def _is_upward_root(F, q):
    below = math.nextafter(F, 0.0)
    return Fraction(F) ** 2 >= q and (F == 0.0 or Fraction(below) ** 2 < q)


@given(st.floats(1.0, 2.0, exclude_max=True), st.integers(-1000, 500),
       st.sampled_from(["square", "hair below", "hair above", "above previous", "between"]),
       st.integers(60, 200))
@example(1.5, 40, "hair below", 100)  # sqrt(q) above 2^69: no 2^-k refinement (k = 0)
@example(1.0, 0, "hair below", 100)
def test_sqrt_upper_is_the_upward_rounded_root(mant, e, where, tiny):
    F = math.ldexp(mant, e)
    prev = math.nextafter(F, 0.0)
    sq = Fraction(F) ** 2
    q = {"square": sq,
         "hair below": sq * (1 - Fraction(1, 2 ** tiny)),
         "hair above": sq * (1 + Fraction(1, 2 ** tiny)),
         "above previous": Fraction(prev) ** 2 * (1 + Fraction(1, 2 ** tiny)),
         "between": (Fraction(prev) ** 2 + sq) / 2}[where]
    want = _ceil_root(q)
    assert _is_upward_root(want, q)
    assert want == (math.nextafter(F, math.inf) if where == "hair above" else F)
    got = exact.sqrt_upper(q)
    assert got == want, (where, q, got, want)
    # broken: one ulp above the root is no longer the upward-rounded root
    assert not _is_upward_root(math.nextafter(got, math.inf), q)
    record(RESULT, LABEL, "sqrt_upper is the upward-rounded root", passed=True,
           instance=f"2^{e} {where}")


def _rows_to_fractions(L):
    n = len(L)
    return [[Fraction(L[i][j]) if j <= i else Fraction(0) for j in range(n)] for i in range(n)]


def _gram(Lf):
    n = len(Lf)
    return [[sum(Lf[i][t] * Lf[j][t] for t in range(n)) for j in range(n)] for i in range(n)]


def _solve(M, b):
    """``M^-1 b`` by exact Gaussian elimination (``M`` positive definite)."""
    n = len(M)
    a = [row[:] + [b[i]] for i, row in enumerate(M)]
    for k in range(n):
        for i in range(k + 1, n):
            f = a[i][k] / a[k][k]
            for j in range(k, n + 1):
                a[i][j] -= f * a[k][j]
    x = [Fraction(0)] * n
    for i in range(n - 1, -1, -1):
        x[i] = (a[i][n] - sum(a[i][j] * x[j] for j in range(i + 1, n))) / a[i][i]
    return x


def _rayleigh_recurrence(M, steps):
    """Rayleigh quotients ``w^T w / w^T M^-1 w`` for ``w = M^-(j-1) 1``,
    ``j = 1 .. steps`` (inverse iteration from ``1 / sqrt(n)``, exactly)."""
    w = [Fraction(1)] * len(M)
    out = []
    for _ in range(steps):
        z = _solve(M, w)
        out.append(sum(x * x for x in w) / sum(x * y for x, y in zip(w, z)))
        w = z
    return out


def _not_below_lambda_min(M, r):
    """Whether ``r >= lambda_min(M)`` (exactly: ``M - r I`` is not positive
    definite, by the Fraction elimination of ``test_lemma02_exact_definiteness``)."""
    n = len(M)
    shifted = [[M[i][j] - (Fraction(r) if i == j else 0) for j in range(n)] for i in range(n)]
    return not _pivots(shifted, strict=True)[0]


@given(st.integers(1, 4), st.lists(st.integers(-4, 4), min_size=16, max_size=16),
       st.integers(1, 6))
@example(2, [1, 0, 0, 0, 1, 1] + [0] * 10, 1)  # M = [[1, 1], [1, 2]] + I: slow convergence
def test_the_inverse_iteration_is_its_recurrence(n, entries, diag):
    G = np.array(entries[: n * n], dtype=float).reshape(n, n)
    M0 = G @ G.T + diag * np.eye(n)
    C = np.linalg.cholesky(M0)
    L = [[float(C[i, j]) for j in range(i + 1)] for i in range(n)]
    M = _gram(_rows_to_fractions(L))  # exactly L L^T
    ref = _rayleigh_recurrence(M, 9)
    for j in range(1, 10):
        est = exact._lambda_min_estimate(L, steps=j)
        assert abs(Fraction(est) - ref[j - 1]) <= Fraction(1, 10 ** 9) * ref[j - 1], (j, est, ref)
        assert _not_below_lambda_min(M, est * (1 + 1e-12))  # from above
    # the default is the signature's eight steps
    default = exact._lambda_min_estimate(L)
    assert abs(Fraction(default) - ref[7]) <= Fraction(1, 10 ** 9) * ref[7], (default, ref)
    # broken: a quarter of a converged estimate is below lambda_min
    lam = float(np.linalg.eigvalsh(M0)[0])
    if abs(default - lam) <= 1e-6 * lam:
        assert not _not_below_lambda_min(M, default / 4)
    record(RESULT, LABEL, "the inverse iteration is its recurrence", passed=True,
           instance=f"n={n}")


# p, b of L = [[p, 0], [p, b]] on which the first step's x^T z is exactly 0
# (cancellation) while ||z|| is a positive float; found by a search over p
# in [1/2, 2) and b = 2^-20 .. 2^-80.
_CANCELLING = [("0x1.3e3c62509b76cp+0", "0x1.fbc165cf9c71bp-71"),
               ("0x1.27741d0ee2f5dp+0", "0x1.998f675e36fd9p-58"),
               ("0x1.6570d5489d37cp+0", "0x1.547b34c3abb36p-75")]


@given(st.sampled_from(["cancelling", "underflow", "overflow", "tiny pivot"]), st.integers(0, 2),
       st.integers(80, 500))
@example("underflow", 0, 85)   # z = 2^-170: x^T z > 0 but ||z|| underflows to 0
@example("underflow", 0, 300)  # z underflows to 0 altogether
@example("cancelling", 0, 80)
@example("cancelling", 1, 80)
def test_the_inverse_iteration_on_degenerate_factors(kind, which, j):
    """A Cholesky factor with a positive diagonal on which the floating
    point iteration breaks down: the estimate is still a float, 0 (no
    estimate) or at least lambda_min (exactly)."""
    if kind == "cancelling":
        p, b = (float.fromhex(h) for h in _CANCELLING[which])
        L = [[p], [p, b]]
    elif kind == "underflow":
        L = [[math.ldexp(1.0, j)]] if which == 0 else [[1.0], [0.0, math.ldexp(1.0, j)]]
    elif kind == "overflow":
        L = [[math.ldexp(1.0, -(j + 100))]]  # z = 2^(2 j + 200): past the float range from j = 412
    else:
        L = [[1.0], [1.0 - 2.0 ** -52, math.ldexp(1.0, -j // 4)]]
    M = _gram(_rows_to_fractions(L))
    for steps in (1, 8):
        est = exact._lambda_min_estimate(L, steps=steps)
        assert isinstance(est, float)
        assert est == 0.0 or _not_below_lambda_min(M, est * (1 + 1e-12)), (kind, L, steps, est)
        if kind == "cancelling" or (kind == "underflow" and which == 0 and j >= 300):
            # the breakdown the inputs were found for: x^T z = 0, or z = 0,
            # is the docstring's "no estimate" (an ordinary factor of the
            # same shape gives a positive estimate)
            assert est == 0.0, (kind, L, est)
    record(RESULT, LABEL, "the inverse iteration on degenerate factors", passed=True,
           instance=f"{kind} j={j}")


def _is_lower_bound(M, b):
    n = M.nrows()
    S = fmpq_mat(n, n, [M[i, k] - (b if i == k else 0) for i in range(n) for k in range(n)])
    return b > 0 and exact._ldl_scan(S, strict=False)[0]


def _bound_at(N_s, den, e, a, shift):
    L = exact._float_cholesky(a, shift)
    margin = None if L is None else exact._exact_bound(N_s, den, L, shift)
    return None if margin is None else margin * fmpq(1, 4) ** max(e)


@given(st.integers(40, 45), st.sampled_from([8, 16, 32]), st.permutations(range(4)))
def test_the_bound_falls_back_to_the_estimate_over_sixty_four(j, ratio, perm):
    t = fmpq(1, 2 ** j)
    B1 = [[1, 1], [1, 1 + t]]            # lambda_min ~ t / 2, eigenvector ~ (1, -1)
    B2 = [[1, -1], [-1, 1 + ratio * t]]  # lambda_min ~ ratio t / 2, eigenvector ~ (1, 1)
    D = [[0] * 4 for _ in range(4)]
    for off, B in ((0, B1), (2, B2)):
        for r in range(2):
            for c in range(2):
                D[off + r][off + c] = B[r][c]
    M = fmpq_mat(4, 4, [fmpq(D[perm[r]][perm[c]]) for r in range(4) for c in range(4)])
    N_s, ints, den, e = exact._scaled(M)
    a = [[ints[r * 4 + c] / den for c in range(4)] for r in range(4)]
    first = math.ldexp(4 + 8, -44)
    assert _bound_at(N_s, den, e, a, first) is None  # lambda_min ~ 2^-41 .. 2^-46: below it
    lam = exact._lambda_min_estimate(exact._float_cholesky(a, 0.0))
    scale = fmpq(1, 4) ** max(e)
    # the estimate over four is no lower bound (broken as a bound), so that shift fails ...
    assert not _is_lower_bound(M, exact.to_fmpq(Fraction(lam / 4)) * scale)
    assert _bound_at(N_s, den, e, a, lam / 4) is None
    # ... and the third shift of the docstring, lam / 64, is the one used
    want = _bound_at(N_s, den, e, a, lam / 64)
    assert want is not None and _is_lower_bound(M, want)
    out = exact._bound_test(M)
    assert out is not None and out == (want, lam / 64), (out, want, lam)
    record(RESULT, LABEL, "the bound falls back to the estimate over sixty-four", passed=True,
           ratio=float(want / (t / 2)), instance=f"t=2^-{j} r={ratio}")


GRID = exact._GRID_BITS


@given(st.integers(1, 3), st.lists(st.integers(-2 ** 52, 2 ** 52), min_size=6, max_size=6),
       st.sampled_from([0, 1, 2, 3, 2 ** 20, 2 ** 80 + 2 ** 30]),
       st.sampled_from(["zero", "hair below", "equal", "half", "twice"]), st.booleans())
@example(1, [2 ** 52] * 6, 1, "zero", False)  # the smallest positive grid shift, exact factor
@example(1, [2 ** 52] * 6, 2 ** 20, "hair below", False)
def test_the_exact_bound_at_the_grid_boundaries(n, ints, S, err, negative):
    """``M_s = R R^T + s I + E`` with ``R`` on the grid ``2^-62``: the bound
    is ``s - r``, ``r`` the upward-rounded ``||E||_F``, when ``||E||_F < s``
    and ``s - r > 0``; else None."""
    R = [[0] * n for _ in range(n)]
    it = iter(ints)
    for i in range(n):
        for k in range(i + 1):
            v = next(it)
            R[i][k] = abs(v) + 2 ** 40 if i == k else v  # positive diagonal
    L = [[math.ldexp(R[i][k], -GRID) for k in range(i + 1)] for i in range(n)]
    assert all(round(math.ldexp(L[i][k], GRID)) == R[i][k] for i in range(n) for k in range(i + 1))
    shift = math.ldexp(S, -2 * GRID)
    s = Fraction(S, 2 ** (2 * GRID))
    e = {"zero": Fraction(0), "hair below": s * (1 - Fraction(1, 2 ** 70)), "equal": s,
         "half": s / 2, "twice": 2 * s}[err]
    e = -e if negative else e
    Ms = [[Fraction(sum(R[i][t] * R[k][t] for t in range(n)), 2 ** (2 * GRID))
           + (s if i == k else 0) + (e if i == k == 0 else 0) for k in range(n)] for i in range(n)]
    den = 2 ** (2 * GRID + 80)
    assert all((x * den).denominator == 1 for row in Ms for x in row)
    N_s = fmpz_mat(n, n, [int(x * den) for row in Ms for x in row])
    got = exact._exact_bound(N_s, den, L, shift)
    norm_sq = e * e  # ||E||_F^2: E is e at (0, 0)
    if norm_sq < s * s and s - Fraction(_ceil_root(norm_sq)) > 0:
        want = s - Fraction(_ceil_root(norm_sq))
        assert got is not None and Fraction(int(got.p), int(got.q)) == want, (got, want)
    else:
        assert got is None, (S, err, got)
    if err == "zero" and S > 0:
        assert got == fmpq(S, 2 ** (2 * GRID))  # an exact factor: the bound is s itself
    record(RESULT, LABEL, "the exact bound at the grid boundaries", passed=True,
           instance=f"n={n} S={S} {err}")


@given(st.integers(1, 4), st.lists(st.integers(-6, 6), min_size=4, max_size=4),
       st.lists(st.integers(0, 2 ** 20 - 1), min_size=4, max_size=4), st.integers(0, 3))
@example(2, [0, -2, 0, 0], [0, 0, 0, 0], 0)  # exponents exactly 2 apart
@example(2, [0, -3, 0, 0], [0, 0, 0, 0], 0)  # 3 apart
def test_the_scaling_uses_one_exponent_within_two(n, js, cs, zero):
    """Diagonal ``c_i 4^j_i`` with ``c_i in [1/2, 1)``: the only exponent
    putting entry ``i`` in ``[1/4, 2)`` is ``-j_i``; within 2 of each other
    the scaling takes the largest for all, beyond that one each."""
    diag = [(Fraction(2 ** 20 + c, 2 ** 21)) * Fraction(4) ** j for c, j in zip(cs[:n], js[:n])]
    own = [-j for j in js[:n]]
    for x, k in zip(diag, own):
        assert [t for t in range(-20, 21) if Fraction(1, 4) <= x * Fraction(4) ** t < 2] == [k]
    M = fmpq_mat(n, n, [fmpq(diag[i].numerator, diag[i].denominator) if i == k else 0
                        for i in range(n) for k in range(n)])
    N_s, ints, den, e = exact._scaled(M)
    if max(own) - min(own) <= 2:
        assert e == [max(own)] * n, (own, e)
    else:
        assert e == own, (own, e)
    for i in range(n):
        assert Fraction(int(N_s[i, i]), den) == diag[i] * Fraction(4) ** e[i]
    # broken: a zero diagonal entry has no scaling
    Z = fmpq_mat(n, n, [0 if i == k == zero % n else M[i, k] for i in range(n) for k in range(n)])
    assert exact._scaled(Z) is None
    record(RESULT, LABEL, "the scaling uses one exponent within two", passed=True,
           instance=f"exponents {own}")


@given(st.integers(1, 3), st.integers(1, 3), st.lists(st.integers(-9, 9), min_size=9, max_size=9))
def test_trace_is_the_diagonal_sum_of_a_square_matrix(r, c, entries):
    M = fmpq_mat(r, c, entries[: r * c])
    if r == c:
        assert exact.trace(M) == sum(entries[i * c + i] for i in range(r))
    else:  # broken: not square
        with pytest.raises(ValueError, match="^trace of a non-square matrix$"):
            exact.trace(M)
    record(RESULT, LABEL, "trace is the diagonal sum of a square matrix", passed=True,
           instance=f"{r}x{c}")
