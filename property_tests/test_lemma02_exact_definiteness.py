r"""The exact arithmetic the Lemma 2 counterexamples (and every certificate)
rest on: each field of :func:`lqverify.certificates.exact.definiteness` is
its definition, and the rounding-error bound's parts are theirs.
(``test_lemma02_nonconvex_nonconcave`` checks the verdict ``holds``
against Sylvester's law of inertia.)

For ``M = P L diag(D) L^T P^T`` (drawn as there) and each kind:

* ``method="ldl"``: ``margin`` is the smallest pivot of symmetric Gaussian
  elimination without pivoting (recomputed here in ``Fraction``) up to the
  verdict, ``index`` the pivot that refutes the property (negative; zero
  for a strict kind; zero with a non-zero remaining column for ``psd``),
  ``detail`` names it (and "the negated matrix" for ``nd``/``nsd``);
* ``method="auto"``: a refuting diagonal entry decides first
  (``"diagonal"``, margin the first such entry), then a diagonal matrix
  (its smallest entry), then the bound: ``0 < margin <= lambda_min``
  (checked exactly: ``M - margin I`` is positive semidefinite), else the
  elimination;
* ``margin_float`` is ``margin`` correctly rounded; ``index`` is ``None``
  and ``detail`` empty exactly when the property holds.

The bound's parts: :func:`sqrt_upper` is at most one ulp above the root and
never below it; ``_scaled`` is the congruence ``T M T`` with its diagonal
in ``[1/4, 2)`` (``[1/4, 32)`` with one exponent); ``_exact_bound`` is
``s - ||M_s - s I - R R^T||_F`` rounded down by at most the root's ulp;
``_lambda_min_estimate`` bounds ``lambda_min(L L^T)`` from above and,
with a clear eigengap, is within ``1e-6`` of it.

Broken inputs: a wrong pivot list (the last pivot halved) and a bound
above ``lambda_min`` (``margin + 1e-3``) are rejected by the same checks;
with the cross-check variable set, an elimination that disagrees with the
bound raises.
"""

import math
import os
from fractions import Fraction
from unittest import mock

import numpy as np
from hypothesis import assume, event, given
from hypothesis import strategies as st

import lqverify.certificates.exact as ex
from lqverify.certificates.exact import (definiteness, fmpq, matrix, rational_str, sqrt_upper,
                                         to_float)

from ._record import record
from .test_lemma02_nonconvex_nonconcave import _expected, _inertia_matrices

RESULT, LABEL = "Lemma 2", "lemma:nonconvex_nonconcave"
KINDS = ("pd", "psd", "nd", "nsd")


def _congruent(args):
    """``(M, D, n)`` with ``M = P L diag(D) L^T P^T`` from a draw of
    ``_inertia_matrices`` (as in ``test_lemma02_nonconvex_nonconcave``)."""
    Lrows, D, perm = args
    n = len(D)
    Pm = matrix([[Fraction(int(perm[i] == j)) for j in range(n)] for i in range(n)])
    Lm = matrix(Lrows)
    Dm = matrix([[D[i] if i == j else Fraction(0) for j in range(n)] for i in range(n)])
    return Pm * Lm * Dm * Lm.transpose() * Pm.transpose(), D, n


def _frac_rows(M):
    return [[Fraction(int(M[i, j].p), int(M[i, j].q)) for j in range(M.ncols())]
            for i in range(M.nrows())]


def _pivots(a, strict):
    """Symmetric elimination without pivoting on the Fraction rows ``a``:
    ``(holds, pivots up to the verdict, index, zero_pivot_with_column)``."""
    a = [row[:] for row in a]
    n = len(a)
    piv = []
    for k in range(n):
        p = a[k][k]
        piv.append(p)
        if p < 0 or (strict and p == 0):
            return False, piv, k, False
        if p == 0:
            if any(a[k][j] != 0 for j in range(k + 1, n)):
                return False, piv, k, True
            continue
        for i in range(k + 1, n):
            f = a[i][k] / p
            for j in range(k, n):
                a[i][j] -= f * a[k][j]
    return True, piv, None, False


def _psd_minus(rows, m):
    """Whether ``rows - m I`` is positive semidefinite (exact)."""
    n = len(rows)
    shifted = [[rows[i][j] - (m if i == j else 0) for j in range(n)] for i in range(n)]
    return _pivots(shifted, strict=False)[0]


@given(_inertia_matrices())
def test_each_field_of_definiteness_is_its_definition(args):
    M, D, n = _congruent(args)
    rows = _frac_rows(M)
    for kind in KINDS:
        negated, strict = kind in ("nd", "nsd"), kind in ("pd", "nd")
        target = [[-x for x in r] for r in rows] if negated else rows
        truth = _expected(D, kind)
        holds, piv, index, zero_col = _pivots(target, strict)
        assert holds == truth
        suffix_ldl = " (elimination of the negated matrix)" if negated else ""
        # the exact elimination alone
        r = definiteness(M, kind, method="ldl")
        assert (r.kind, r.holds, r.symmetric, r.method) == (kind, truth, True, "ldl")
        assert Fraction(int(r.margin.p), int(r.margin.q)) == min(piv), (kind, piv, r.margin)
        assert r.margin_float == to_float(r.margin) == float(min(piv))
        assert r.index == index
        if truth:
            assert r.detail == ""
        else:
            assert r.detail.endswith(suffix_ldl) and f"pivot {index} " in r.detail, r.detail
            word = "is zero but its column" if zero_col else (
                "is negative" if piv[-1] < 0 else "is zero")
            assert word in r.detail and rational_str(r.margin) in r.detail or zero_col, r.detail
        # broken: the last pivot halved is not the elimination's (unless 0)
        if piv[-1] != 0 and piv[-1] == min(piv):
            assert Fraction(int(r.margin.p), int(r.margin.q)) != min(piv[:-1] + [piv[-1] / 2])
        # auto: the diagonal, then a diagonal matrix, then the bound, then the elimination
        a = definiteness(M, kind)
        assert (a.kind, a.holds, a.symmetric) == (kind, truth, True)
        diag = [target[i][i] for i in range(n)]
        refute = [i for i in range(n) if diag[i] < 0 or (strict and diag[i] == 0)]
        suffix = " (of the negated matrix)" if negated else ""
        if refute:
            i = refute[0]
            assert a.method == "diagonal" and a.index == i and a.margin == fmpq(diag[i].numerator,
                                                                               diag[i].denominator)
            word = "negative" if diag[i] < 0 else "zero"
            assert a.detail == (f"diagonal entry [{i}][{i}] is {word} ({rational_str(a.margin)}), "
                                f"so e_{i}^T M e_{i} {'<' if diag[i] < 0 else '='} 0{suffix}")
        elif all(target[i][j] == 0 for i in range(n) for j in range(n) if i != j):
            assert a.method == "diagonal" and a.holds and a.index is None and a.detail == ""
            assert a.margin == fmpq(min(diag).numerator, min(diag).denominator)
        elif a.method == "bound" and not all(diag):
            # zero rows and columns dropped, the rest proven positive definite:
            # lambda_min = 0 exactly, and the margin says so
            assert a.holds and not strict and a.index is None and a.detail == "" and a.margin == 0
            assert _psd_minus(target, Fraction(0)) and not _psd_minus(target, Fraction(1, 2**60))
            event("zero rows dropped, the rest decided by the bound")
        elif a.method == "bound":
            assert a.holds and a.index is None and a.detail == ""
            m = Fraction(int(a.margin.p), int(a.margin.q))
            assert m > 0 and _psd_minus(target, m), (kind, m)  # 0 < margin <= lambda_min
            assert not _psd_minus(target, m + Fraction(1, 1000) + min(diag))  # broken: above it
            event("decided by the rounding-error bound")
        elif a.method == "vector":
            # refuted by a vector: the margin is a Rayleigh quotient's upper bound, so
            # lambda_min <= margin < 0, i.e. target - margin I is not positive definite
            m = Fraction(int(a.margin.p), int(a.margin.q))
            assert not truth and m < 0 and a.detail.startswith("y^T M y < 0"), (kind, a)
            assert not _pivots([[target[i][j] - (m if i == j else 0) for j in range(n)]
                                for i in range(n)], strict=True)[0]
            event("refuted by a vector")
        elif a.method == "rank":
            # singular and positive semidefinite: psd holds, pd fails, margin lambda_min = 0
            assert a.margin == 0 and truth is (not strict), (kind, a)
            assert _pivots(target, strict=False)[0] and not _pivots(target, strict=True)[0]
            event("decided by the rank split")
        elif a.method == "diagonal" and not strict and not truth:
            # a zero diagonal entry with a non-zero entry in its row
            i = a.index
            assert diag[i] == 0 and a.margin == 0 and any(target[i][j] != 0 for j in range(n))
            assert a.detail.startswith(f"diagonal entry [{i}][{i}] is zero but entry [{i}][")
        else:
            # the bound is inconclusive: not definite (singular, or indefinite)
            assert a.method == "ldl" and (not truth or not strict), (kind, a.method, truth)
            if all(diag):  # no zero row was dropped before the elimination
                assert (a.margin, a.index, a.detail) == (r.margin, r.index, r.detail)
        if a.margin is not None:
            assert a.margin_float == to_float(a.margin)
        assert (a.index is None) is truth and (a.detail == "") is truth
        # the bound alone: never a wrong "holds"; inconclusive says so
        b = definiteness(M, kind, method="bound")
        assert not b.holds or truth
        if not b.holds and b.method == "bound":
            assert b.margin is None and b.index is None
            assert b.detail.startswith("the rounding-error bound is inconclusive"), b.detail
            assert b.detail.endswith("the exact elimination decides" + suffix), b.detail
    record(RESULT, LABEL, "definiteness: each field is its definition", passed=True,
           instance=f"n={n}")


def test_definiteness_of_degenerate_shapes_and_bad_options():
    for kind in KINDS:
        r = definiteness(ex.fmpq_mat(2, 3), kind)
        assert (r.kind, r.holds, r.symmetric, r.margin, r.margin_float, r.index, r.method) == (
            kind, False, False, None, None, None, "none")
        assert r.detail == "matrix is not square (2 x 3)"
        e = definiteness(ex.fmpq_mat(0, 0), kind)
        assert (e.kind, e.holds, e.symmetric, e.margin, e.margin_float, e.index, e.detail,
                e.method) == (kind, True, True, None, None, None, "", "none")
        s = definiteness(matrix([[1, 2], [3, 1]]), kind)
        assert (s.kind, s.holds, s.symmetric, s.margin, s.index, s.method) == (
            kind, False, False, None, None, "none")
        assert s.detail == "matrix is not symmetric: entry [0][1] = 2 but [1][0] = 3"
    for bad, what in ((dict(kind="posdef"), "kind must be one of ['nd', 'nsd', 'pd', 'psd']; "
                                            "got 'posdef'"),
                      (dict(kind="pd", method="chol"), "method must be 'auto', 'bound' or 'ldl'; "
                                                       "got 'chol'")):
        try:
            definiteness(matrix([[1]]), **bad)
        except ValueError as err:
            assert str(err) == what
        else:
            raise AssertionError(f"{bad} accepted")


def test_the_cross_check_raises_when_the_elimination_disagrees():
    """With the cross-check variable set (as the suites set it), every
    ``auto`` decision is also made by the elimination; a disagreement raises."""
    M = matrix([[2, 1], [1, 2]])  # decided by the bound
    D = matrix([[2, 0], [0, 3]])  # decided by the diagonal
    R = matrix([[-1, 0], [0, 3]])  # refuted by the diagonal
    wrong = mock.patch.object(ex, "_ldl_scan", lambda target, strict: (False, None, None, ""))
    wrong_true = mock.patch.object(ex, "_ldl_scan", lambda target, strict: (True, None, None, ""))
    for value, raises in (("1", True), ("yes", True), ("0", False), ("", False)):
        with mock.patch.dict(os.environ, {ex.CROSS_CHECK_ENV: value}):
            for X, patch, how in ((M, wrong, "rounding-error bound"), (D, wrong, "diagonal"),
                                  (R, wrong_true, "diagonal")):
                with patch:
                    try:
                        r = definiteness(X, "pd")
                    except AssertionError as err:
                        assert raises, (value, how)
                        holds = X is not R
                        assert str(err) == (
                            f"definiteness: the {how} test says positive definite is {holds} but "
                            f"the exact elimination says {not holds} (n = 2): a bug in one of them")
                    else:
                        assert not raises, (value, how)
                        assert r.holds is (X is not R)
                    # method="bound" and "ldl" are not cross-checked
                    definiteness(X, "pd", method="bound")
    with mock.patch.dict(os.environ, {}, clear=False):
        os.environ.pop(ex.CROSS_CHECK_ENV, None)
        with wrong:
            assert definiteness(M, "pd").holds  # unset: no cross-check


@given(st.fractions(min_value=0, max_value=10**6, max_denominator=10**6)
       | st.integers(0, 2**80).map(Fraction)
       | st.integers(1, 2**70).map(lambda k: Fraction(k * k, 1)))
def test_sqrt_upper_is_the_root_rounded_up_by_at_most_one_ulp(q):
    x = sqrt_upper(q)
    assert Fraction(x) ** 2 >= q  # never below the root
    if q == 0:
        assert x == 0.0
    else:
        below = math.nextafter(x, 0.0)
        # at most one ulp above the correctly rounded root
        assert Fraction(math.nextafter(below, 0.0)) ** 2 < q, (q, x)
        r = math.isqrt(q.numerator * q.denominator)
        if r * r == q.numerator * q.denominator and q.denominator == 1:  # an exact root stays exact
            if r < 2**53:
                assert x == float(r)
    try:
        sqrt_upper(Fraction(-1, 3))
    except ValueError as err:
        assert str(err) == "sqrt_upper needs q >= 0; got -1/3"
    else:
        raise AssertionError("a negative q accepted")


@given(_inertia_matrices())
def test_the_bounds_parts_are_their_definitions(args):
    M, D, n = _congruent(args)
    assume(all(x > 0 for x in D))  # positive definite: the bound's domain
    rows = _frac_rows(M)
    sc = ex._scaled(M)
    assert sc is not None
    N_s, ints, den, e = sc
    # M_s = T M T = N_s / den, T = diag(2^e), its diagonal in [1/4, 2), or
    # [1/4, 32) with one exponent (the largest of e_i within 2 of each other)
    for i in range(n):
        for j in range(n):
            want = rows[i][j] * Fraction(2) ** (e[i] + e[j])
            assert Fraction(int(N_s[i, j]), den) == want == Fraction(ints[i * n + j], den)
    hi = 32 if len(set(e)) == 1 else 2
    assert all(Fraction(1, 4) <= Fraction(int(N_s[i, i]), den) < hi for i in range(n)), e
    # _exact_bound: s - r, r >= ||M_s - s I - R R^T||_F, within sqrt_upper's rounding
    a = [[ints[i * n + j] / den for j in range(n)] for i in range(n)]
    shift = math.ldexp(n + 8, -44)
    L = ex._float_cholesky(a, shift)
    assert L is not None
    Lnp = np.linalg.cholesky(np.array(a) - shift * np.eye(n))
    assert np.allclose(np.array([row + [0.0] * (n - len(row)) for row in L]), Lnp,
                       rtol=1e-12, atol=1e-14)
    margin = ex._exact_bound(N_s, den, L, shift)
    k = ex._GRID_BITS
    R = [[Fraction(round(math.ldexp(L[i][j], k)), 2**k) if j <= i else Fraction(0)
          for j in range(n)] for i in range(n)]
    s = Fraction(math.floor(math.ldexp(shift, 2 * k)), 2 ** (2 * k))
    E2 = sum((Fraction(int(N_s[i, j]), den) - (s if i == j else 0)
              - sum(R[i][t] * R[j][t] for t in range(n))) ** 2 for i in range(n) for j in range(n))
    if E2 < s * s:
        assert margin is not None
        m = Fraction(int(margin.p), int(margin.q))
        assert m <= s and (s - m) ** 2 >= E2  # sound
        assert s - m <= Fraction(sqrt_upper(E2)) and m > 0  # and only sqrt_upper's rounding
    else:
        assert margin is None
    # the float Cholesky refuses a shift above lambda_min
    lam = float(np.linalg.eigvalsh(np.array(a))[0])
    assert ex._float_cholesky(a, 2.0 * lam) is None
    # _lambda_min_estimate: from above (a Rayleigh quotient), close with a gap
    Lu = ex._float_cholesky(a, 0.0)
    est = ex._lambda_min_estimate(Lu)
    w = np.linalg.eigvalsh(np.array(a))
    assert est >= w[0] * (1 - 1e-9), (est, w)
    if n > 1 and w[0] <= 0.01 * w[1]:
        assert est <= w[0] * (1 + 1e-6), (est, w)  # 8 steps at ratio 1e-2: converged
    # _bound_test: the margin is a proven lower bound, scaled back by T
    bt = ex._bound_test(M)
    if bt is not None:
        m = Fraction(int(bt[0].p), int(bt[0].q))
        assert m > 0 and _psd_minus(rows, m)
    record(RESULT, LABEL, "the rounding-error bound's parts are their definitions", passed=True,
           instance=f"n={n}")
