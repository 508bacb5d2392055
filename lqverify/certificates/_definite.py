r"""Definiteness decisions that the common-denominator bound cannot make
cheaply: large distinct denominators, refutations, singular matrices.

Three exact tools for :func:`lqverify.certificates.exact.definiteness`
(its module docstring states the methods; this module holds their parts).

**The entry-wise grid** (:class:`Grid`).  Putting all ``n^2`` entries of a
matrix over one common denominator costs memory of the order ``n^2`` times
the length of that denominator, which for entries with distinct long
denominators is the product of all of them (a ``40 x 40`` matrix of 40-digit
rationals gave 1.35 GB).  Instead each entry of the scaled ``M_s = T M T``
is rounded to the grid ``2^-K`` (``K = 124``) on its own:
``M_s = Rg / 2^K + Delta`` with ``Rg`` an integer matrix and
``|Delta_ij| <= 2^-(K+1)``, so ``||Delta||_F <= n 2^-(K+1)``.  Every bound
then carries that term: the rounding-error bound proves ``M_s > 0`` from
``||E'||_F + n/2 < S`` (units ``2^-K``, ``E' = Rg - S I - R R^T``), and a
quadratic form is bounded by ``x^T M_s x <= (2 x^T Rg x + ||x||_1^2) /
2^(K+1)`` for an integer vector ``x``.  Memory is ``n^2`` integers of about
``K`` bits, whatever the denominators.

**Refuting vectors** (:func:`negative_direction`).  When the float Cholesky
factorization of ``M_s`` breaks down at row ``k`` (pivot ``d_k <= 0``), the
vector ``x = (-L_11^-T l, 1, 0, ...)`` (``l`` the row computed so far) has
``x^T M_s x = d_k`` in exact arithmetic on the floats; rounded to integers it
is checked exactly (or, on the grid, bounded from above): ``x^T M_s x < 0``
refutes ``M >= 0`` and ``M > 0`` (``y = T x`` gives ``y^T M y = x^T M_s x``).

**The rank split** (:func:`modular_pivots`, :func:`schur_is_zero`).  For a
singular ``M``: choose ``J`` as the pivot columns modulo one prime
(untrusted: a wrong ``J`` only sends the decision on to the elimination),
prove ``M_JJ > 0`` by the rounding-error bound, and prove that the Schur
complement ``S = M_KK - M_KJ M_JJ^-1 M_JK`` is exactly zero.  Then (Haynsworth
inertia additivity, ``In(M) = In(M_JJ) + In(S)``) ``M >= 0`` with rank
``|J|``: ``M`` is positive semidefinite and, when ``K`` is not empty,
singular, so not positive definite.  ``S = 0`` is proven in integers: for
``N = delta M`` integer, ``det(N_JJ) S`` is the integer matrix of bordered
minors ``det N[J+i, J+j]``, bounded by Hadamard's inequality by ``B``; it is
reduced modulo word-size primes whose product exceeds ``2 B``, and for each
prime ``W = N_JJ^-1 N_JK mod p`` is checked (``N_JJ W = N_JK mod p``) and
``N_KK - N_KJ W = 0 mod p``: then ``det(N_JJ) S = 0 mod p`` for each, hence
exactly.  (Matrices with long distinct denominators have no short integer
form; the elimination in reduced rationals decides them.)

This module imports only the standard library and ``flint``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from fractions import Fraction
from operator import mul

import flint

fmpq = flint.fmpq
fmpz = flint.fmpz
fmpq_mat = flint.fmpq_mat
fmpz_mat = flint.fmpz_mat
nmod_mat = flint.nmod_mat

#: Grid of the entry-wise rounding: ``2^-GRID_K`` (the grid of ``R R^T`` for
#: a factor on ``2^-62``).
GRID_K = 124

#: A common denominator is formed only while it has at most this many bits
#: beyond twice the longest entry denominator (binary64 witnesses: one power
#: of two; long distinct denominators: their product, refused).
COMMON_SLACK_BITS = 64


def common_denominator(M: fmpq_mat) -> fmpz | None:
    """The least common denominator of the entries of ``M``, or None when
    it would exceed twice the longest entry denominator by more than
    :data:`COMMON_SLACK_BITS` bits (it is then not formed at all: the loop
    stops as soon as the bound is passed).

    Parameters
    ----------
    M : fmpq_mat
        The matrix.

    Returns
    -------
    fmpz or None
        ``lcm`` of the denominators, or None beyond the budget.
    """
    return lcm_within_budget({x.q for x in M.entries()})


def lcm_within_budget(qs: set[fmpz] | frozenset[fmpz]) -> fmpz | None:
    """The least common multiple of the denominators ``qs``, or None when it
    exceeds twice the longest by more than :data:`COMMON_SLACK_BITS` bits
    (see :func:`common_denominator`)."""
    if not qs:
        return fmpz(1)
    budget = 2 * max(int(fmpz(q).bit_length()) for q in qs) + COMMON_SLACK_BITS
    den = fmpz(1)
    for q in qs:
        if q != 1 and den % q != 0:
            den = den * (q // den.gcd(q))
            if den.bit_length() > budget:
                return None
    return den


class Grid:
    """``M_s = T M T`` on the grid ``2^-K``: ``M_s = Rg / 2^K + Delta`` with
    ``|Delta_ij| <= err2_ij / 2^(K+1)``; see the module docstring.

    Built by :meth:`from_exact` (each exact entry rounded: ``err2 = 1``) or
    :meth:`from_balls` (an enclosure's midpoints rounded: ``err2`` also
    covers each ball's radius).

    Attributes
    ----------
    n : int
        The order.
    e : list of int
        The exponents of ``T = diag(2^e_i)``.
    vals : list of int
        ``Rg`` row-major (symmetric).
    err2 : list of int or None
        ``2^(K+1)`` times a bound on ``|Delta_ij|``, row-major; None means
        every entry is ``1`` (exact entries, rounded to nearest).
    """

    def __init__(self, n: int, e: Sequence[int], vals: list[int], err2: list[int] | None = None) -> None:
        self.n, self.e, self.vals, self.err2 = n, list(e), vals, err2

    @classmethod
    def from_exact(cls, M: fmpq_mat, e: Sequence[int]) -> Grid:
        """Each entry of ``T M T`` rounded to the nearest point of ``2^-K``."""
        n = M.nrows()
        e = list(e)
        K = GRID_K
        ent = M.entries()
        vals = [0] * (n * n)
        for i in range(n):
            ei = e[i] + K
            base = i * n
            for j in range(i, n):
                x = ent[base + j]
                if x == 0:
                    continue
                p, q = int(x.p), int(x.q)
                sh = ei + e[j]
                if sh >= 0:
                    r = ((p << (sh + 1)) + q) // (q << 1)        # round(p 2^sh / q), ties up
                else:
                    r = ((p << 1) + (q << -sh)) // (q << (1 - sh))
                vals[base + j] = vals[j * n + i] = r
        return cls(n, e, vals)

    @classmethod
    def from_balls(cls, B: flint.arb_mat) -> Grid | None:
        """The grid of an enclosure ``B`` (an ``arb_mat``: every entry of
        the matrix lies in its ball) of a symmetric matrix: midpoints of the
        upper triangle rounded, radii added to ``err2``; ``T`` from the
        diagonal.  None when a diagonal ball is not positive."""
        n = B.nrows()
        K = GRID_K
        rows = B.tolist()
        e = []
        man: int | flint.fmpz          # man_exp's fmpz here, Python ints in the loop below
        exp: int | flint.fmpz
        for i in range(n):
            x = rows[i][i]
            if not x > 0:        # arb comparison: True only when the whole ball is > 0
                return None
            man, exp = x.mid().man_exp()
            e.append(-(int(man).bit_length() + int(exp)) // 2)
        vals = [0] * (n * n)
        err2 = [0] * (n * n)
        for i in range(n):
            for j in range(i, n):
                x = rows[i][j]
                sh = K + e[i] + e[j]
                man, exp = (int(v) for v in x.mid().man_exp())
                t = exp + sh
                if man == 0:
                    r, err = 0, 0
                elif t >= 0:
                    r, err = man << t, 0
                else:
                    r = (man + (1 << (-t - 1))) >> -t           # nearest, ties up
                    err = 1
                rman, rexp = (int(v) for v in x.rad().mid().man_exp())
                if rman:
                    u = rexp + sh + 1                            # 2^(K+1) rad, rounded up
                    err += rman << u if u >= 0 else -((-rman) >> -u)
                vals[i * n + j] = vals[j * n + i] = r
                err2[i * n + j] = err2[j * n + i] = err
        return cls(n, e, vals, err2)

    def floats(self) -> list[list[float]] | None:
        """``Rg / 2^K`` as rows of floats (None when an entry overflows)."""
        n, K = self.n, GRID_K
        try:
            a = [[math.ldexp(float(v), -K) for v in self.vals[i * n:(i + 1) * n]] for i in range(n)]
        except OverflowError:
            return None
        if not all(math.isfinite(x) for row in a for x in row):
            return None
        return a

    def integer(self) -> fmpz_mat:
        """``Rg`` as an ``fmpz_mat``."""
        return fmpz_mat(self.n, self.n, self.vals)

    def _err_norm_ceil(self) -> int:
        """An integer ``>= 2^(K+1) ||Delta||_F``."""
        if self.err2 is None:
            return self.n   # sqrt(n^2 * 1)
        total = sum(v * v for v in self.err2)
        t = math.isqrt(total)
        return t if t * t == total else t + 1

    def bound(self, L: list[list[float]], shift: float) -> fmpq | None:
        """A proven lower bound on ``lambda_min(M_s)`` from the factor ``L``
        of ``M_s - shift I`` (rounded to ``2^-62``), or None."""
        n, k = self.n, GRID_K // 2
        R = fmpz_mat(n, n, [round(math.ldexp(L[i][j], k)) if j <= i else 0
                            for i in range(n) for j in range(n)])
        S = math.floor(math.ldexp(shift, GRID_K))
        t = self._err_norm_ceil()          # ||Delta||_F <= t / 2^(K+1)
        if 2 * S <= t:
            return None
        RRt = R * R.transpose()
        for i in range(n):
            RRt[i, i] += S
        E = self.integer() - RRt        # E' = Rg - S I - R R^T, in units 2^-K
        norm_sq = sum(int(x) * int(x) for x in E.entries())
        # ||E||_F <= (||E'||_F + t/2) / 2^K < S / 2^K  iff  4 ||E'||^2 < (2S - t)^2
        if not 4 * norm_sq < (2 * S - t) ** 2:
            return None
        # lambda_min(M_s) >= s - ||E||_F >= (S - t/2 - ||E'||_F) / 2^K
        r = Fraction(_sqrt_upper_int(norm_sq))
        margin = Fraction(2 * S - t, 2) - r
        if not margin > 0:
            return None
        margin /= 1 << GRID_K
        return fmpq(margin.numerator, margin.denominator)

    def quad_upper(self, x: Sequence[int]) -> Fraction:
        """An upper bound on ``x^T M_s x`` for an integer vector ``x``:
        ``(2 x^T Rg x + |x|^T Err2 |x|) / 2^(K+1)``."""
        n = self.n
        X = fmpz_mat(n, 1, list(x))
        q = int((X.transpose() * self.integer() * X)[0, 0])
        if self.err2 is None:
            l1 = sum(abs(v) for v in x)
            err = l1 * l1
        else:
            ax = fmpz_mat(n, 1, [abs(v) for v in x])
            err = int((ax.transpose() * fmpz_mat(n, n, self.err2) * ax)[0, 0])
        return Fraction(2 * q + err, 1 << (GRID_K + 1))


def _sqrt_upper_int(n: int) -> float:
    """A float upper bound on ``sqrt(n)`` for a non-negative integer ``n``:
    ``ceil(sqrt(n))`` rounded up to a float (exact roots stay exact; else
    within one unit of the root, which the bound's margin absorbs)."""
    if n == 0:
        return 0.0
    t = math.isqrt(n)
    if t * t != n:
        t += 1
    x = float(t) if t.bit_length() <= 1000 else math.inf
    if x != math.inf and Fraction(x) < t:
        x = math.nextafter(x, math.inf)
    return x


def negative_direction(a: list[list[float]]) -> tuple[list[int], int] | None:
    """An integer vector along which the float Cholesky factorization of
    ``a`` broke down (see the module docstring) and the row where it did, or
    None when it did not break down or produced no finite vector.
    Untrusted: the caller checks the vector exactly."""
    n = len(a)
    L: list[list[float]] = []
    for i, ai in enumerate(a):
        Li: list[float] = []
        for j in range(i):
            Lj = L[j]
            Li.append((ai[j] - sum(map(mul, Li, Lj))) / Lj[j])
        dval = ai[i] - sum(map(mul, Li, Li))
        if dval > 0.0 and math.isfinite(dval):
            Li.append(math.sqrt(dval))
            L.append(Li)
            continue
        if not math.isfinite(dval):
            return None
        y = [0.0] * i                    # L_11^T y = l
        for r in range(i - 1, -1, -1):
            y[r] = (Li[r] - sum(L[c][r] * y[c] for c in range(r + 1, i))) / L[r][r]
        x = [-v for v in y] + [1.0] + [0.0] * (n - i - 1)
        top = max(abs(v) for v in x)
        if not math.isfinite(top):
            return None
        scale = 52 - math.frexp(top)[1]
        return [round(math.ldexp(v, scale)) for v in x], i
    return None


def _primes(count_bits: int) -> list[int]:
    """Word-size primes below ``2^62`` (descending) whose product has more
    than ``count_bits`` bits."""
    out: list[int] = []
    bits = 0
    c = (1 << 62) - 57
    while bits <= count_bits:
        if fmpz(c).is_prime():
            out.append(c)
            bits += 61
        c -= 2
    return out


def _submatrix(N: fmpz_mat, rows: Sequence[int], cols: Sequence[int]) -> fmpz_mat:
    t = N.tolist()
    return fmpz_mat(len(rows), len(cols), [t[i][j] for i in rows for j in cols])


def _hadamard_bits(rows: list[list[fmpz]], J: Sequence[int], K: Sequence[int]) -> int:
    """Bits of an upper bound on every ``|det N[J+i, J+j]|`` (``i, j`` in
    ``K``): Hadamard's inequality with the full rows' norms, each rounded up
    to a power of two."""
    half_bits = [(int(sum(int(x) * int(x) for x in row)).bit_length() + 1) // 2 + 1 for row in rows]
    return sum(half_bits[l] for l in J) + max(half_bits[i] for i in K) + 2


def schur_work(N: fmpz_mat, J: Sequence[int]) -> int:
    """The estimated word operations of :func:`schur_is_zero`: the number of
    primes times ``r^3 + 2 r^2 k + r k^2`` (``r = |J|``, ``k = n - r``)."""
    n, r = N.nrows(), len(J)
    k = n - r
    if k == 0:
        return 0
    Jset = set(J)
    K = [i for i in range(n) if i not in Jset]
    primes = _hadamard_bits(N.tolist(), J, K) // 61 + 2
    return primes * (r ** 3 + 2 * r * r * k + r * k * k)


def elimination_work(M: fmpq_mat, rational: bool) -> int:
    """The estimated word operations of the exact elimination of ``M``:
    ``n^3/6`` steps on numbers of up to ``L = 1 + n b / 64`` words (``b`` the
    bits of the longest entry: of ``delta M`` for the fraction-free form, of
    numerator and denominator for the rational one), each costing
    ``L^1.5`` (and four times that with the rational form's gcds)."""
    n = M.nrows()
    if rational:
        b = max((int(x.p.bit_length()) + int(x.q.bit_length()) for x in M.entries()), default=1)
    else:
        N, _ = M.numer_denom()
        b = max((int(x.bit_length()) for x in N.entries()), default=1)
    words = 1 + n * b // 64
    return int(n ** 3 / 6 * words ** 1.5 * (4 if rational else 1)) + 1


def schur_is_zero(N: fmpz_mat, J: Sequence[int]) -> bool | None:
    """Whether ``S = N_KK - N_KJ N_JJ^-1 N_JK`` (``K`` the complement of
    ``J``) is exactly zero, proven modulo primes (module docstring), for an
    integer symmetric ``N`` with ``N_JJ`` nonsingular.

    Returns
    -------
    bool or None
        True: ``S = 0`` exactly.  False: ``S != 0`` exactly (some prime
        shows ``det(N_JJ) S != 0``).  None: ``N_JJ`` is singular modulo every
        prime tried (so nothing is shown).
    """
    n = N.nrows()
    J = list(J)
    Jset = set(J)
    K = [i for i in range(n) if i not in Jset]
    if not K:
        return True
    # Hadamard: |det N[J+i, J+j]| <= prod_{l in J+i} ||row l||_2
    bound_bits = _hadamard_bits(N.tolist(), J, K)
    NJJ = _submatrix(N, J, J)
    NJK = _submatrix(N, J, K)
    NKJ = _submatrix(N, K, J)
    NKK = _submatrix(N, K, K)
    covered = 0
    for p in _primes(bound_bits + 64):
        if covered > bound_bits + 1:
            return True
        Ajj, Ajk = nmod_mat(NJJ, p), nmod_mat(NJK, p)
        try:
            W = Ajj.solve(Ajk)
        except ZeroDivisionError:
            continue          # det(N_JJ) = 0 mod p: this prime shows nothing
        if Ajj * W != Ajk:
            continue          # the solve is checked, not trusted
        if nmod_mat(NKJ, p) * W != nmod_mat(NKK, p):
            return False      # det(N_JJ) S != 0 mod p
        covered += 61
    return True if covered > bound_bits + 1 else None


def modular_pivots(N: fmpz_mat) -> list[int]:
    """The pivot columns of ``N`` reduced modulo one word-size prime
    (untrusted: a hint for :func:`schur_is_zero`; for a positive
    semidefinite ``N`` whose rank the prime preserves, ``N_JJ > 0``)."""
    R, rank = nmod_mat(N, (1 << 62) - 57).rref()
    rows = R.tolist()
    out = []
    for i in range(int(rank)):
        row = rows[i]
        out.append(next(j for j, x in enumerate(row) if int(x) != 0))
    return out
