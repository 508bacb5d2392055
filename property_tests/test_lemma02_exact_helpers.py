r"""Lemma 2 (``lemma:nonconvex_nonconcave``), the exact arithmetic behind its
certificates: the helpers of :mod:`lqverify.certificates.exact` against
their definitions, at the edges their docstrings name.

* ``to_float`` is the correctly rounded float (``float(Fraction)``, itself
  correctly rounded), ``+-inf`` past the float range (with the sign);
* ``sqrt_upper(q)`` is a float ``x`` with ``x^2 >= q`` exactly, at most one
  ulp above the correctly rounded root, and the root itself when ``q`` is
  the square of a float;
* ``matrix`` takes ``ncols`` from the first row unless given (then every
  row must have it; ``r x 0`` and ``0 x c`` shapes), ``asymmetry`` names
  the first asymmetric entry or ``(-1, -1)`` for a non-square matrix,
  ``block`` and ``trace_product`` refuse shapes that do not fit (each
  condition alone), ``to_fmpq`` refuses bools and floats by name;
* ``definiteness`` of an empty matrix holds, its bound path reports no
  detail, and the bound alone (``method="bound"``) says ``holds=False``
  when inconclusive.

Broken inputs, rejected: each shape error above, and a float or a bool
where an exact rational is required.
"""

import math
from fractions import Fraction

import pytest
from flint import fmpq, fmpq_mat
from hypothesis import given
from hypothesis import strategies as st

from lqverify.certificates import exact

from ._record import record

RESULT, LABEL = "Lemma 2", "lemma:nonconvex_nonconcave"

rationals = st.fractions(max_denominator=10**30).filter(lambda q: q != 0)


@given(rationals, st.integers(-400, 400))
def test_to_float_and_sqrt_upper_are_their_definitions(q, e):
    q = q * Fraction(10) ** e
    x = exact.to_float(q)
    try:
        ref = float(q)
    except OverflowError:
        ref = math.inf if q > 0 else -math.inf
    assert x == ref and math.copysign(1.0, x) == math.copysign(1.0, ref) or x == ref == 0.0
    a = abs(q)
    r = exact.sqrt_upper(a)
    if math.isinf(r):
        assert a > Fraction(2) ** 2046  # past the float range only
    else:
        assert Fraction(r) ** 2 >= a  # an upper bound, exactly
        below = math.nextafter(r, 0.0)
        assert r == 0.0 or Fraction(math.nextafter(below, 0.0)) ** 2 < a  # <= 1 ulp above
    # the square of a float: its root exactly
    f = abs(exact.to_float(q))
    if 0.0 < f < 1e150 and f > 1e-150:
        assert exact.sqrt_upper(Fraction(f) ** 2) == f
    # broken: past the range with either sign
    assert exact.to_float(Fraction(10) ** 400) == math.inf
    assert exact.to_float(-Fraction(10) ** 400) == -math.inf
    record(RESULT, LABEL, "to_float and sqrt_upper are their definitions", passed=True,
           instance=f"e={e}")


@given(st.integers(0, 3), st.integers(0, 3), st.data())
def test_the_matrix_helpers_check_their_shapes(r, c, data):
    rows = [[data.draw(st.integers(-9, 9)) for _ in range(c)] for _ in range(r)]
    M = exact.matrix(rows, ncols=c)
    assert (M.nrows(), M.ncols()) == (r, c)
    if r:
        N = exact.matrix(rows)
        assert (N.nrows(), N.ncols()) == (r, c) and N == M
    else:
        E = exact.matrix([])
        assert (E.nrows(), E.ncols()) == (0, 0)
    # broken: a row of another length, or ncols not the rows' length
    if r:
        with pytest.raises(ValueError, match="rows of unequal length"):
            exact.matrix(rows, ncols=c + 1)
    if r >= 2:
        with pytest.raises(ValueError, match="rows of unequal length"):
            exact.matrix(rows[:-1] + [rows[-1] + [1]])
    # asymmetry: the first asymmetric entry, (-1, -1) for a non-square matrix
    if r == c:
        S = exact.matrix([[rows[min(i, j)][max(i, j)] for j in range(c)] for i in range(r)],
                         ncols=c)
        assert exact.asymmetry(S) is None
        if r >= 2:
            T = [row[:] for row in [[rows[min(i, j)][max(i, j)] for j in range(c)]
                                    for i in range(r)]]
            T[r - 1][0] += 1
            assert exact.asymmetry(exact.matrix(T)) == (0, r - 1)
    else:
        assert exact.asymmetry(M) == (-1, -1)
    # block and trace_product: each shape condition alone is refused
    A = fmpq_mat(2, 2, [1, 2, 3, 4])
    B, C, D = fmpq_mat(2, 1, [5, 6]), fmpq_mat(1, 2, [7, 8]), fmpq_mat(1, 1, [9])
    assert exact.block(A, B, C, D) == fmpq_mat(3, 3, [1, 2, 5, 3, 4, 6, 7, 8, 9])
    for args in ((A, fmpq_mat(3, 1, [0] * 3), C, D), (A, B, C, fmpq_mat(2, 1, [0] * 2))):
        with pytest.raises(ValueError, match="block rows have unequal heights"):
            exact.block(*args)
    for args in ((A, B, fmpq_mat(1, 3, [0] * 3), D), (A, B, C, fmpq_mat(1, 2, [0] * 2))):
        with pytest.raises(ValueError, match="block columns have unequal widths"):
            exact.block(*args)
    X = fmpq_mat(2, 3, [1, 2, 3, 4, 5, 6])
    assert exact.trace_product(X, X.transpose()) == fmpq(91)
    for Y in (fmpq_mat(3, 3, [0] * 9), fmpq_mat(2, 2, [0] * 4)):  # one condition fails each
        with pytest.raises(ValueError, match=r"trace_product needs A \(r x c\) and B \(c x r\)"):
            exact.trace_product(X, Y)
    # to_fmpq: exact rationals only, the type named
    with pytest.raises(TypeError, match="^a bool is not a rational number$"):
        exact.to_fmpq(True)
    with pytest.raises(TypeError, match="^cannot convert float to an exact rational$"):
        exact.to_fmpq(0.5)
    record(RESULT, LABEL, "the matrix helpers check their shapes", passed=True,
           instance=f"{r}x{c}")


@given(st.integers(1, 4), st.integers(1, 5))
def test_definiteness_reports_on_every_path(n, k):
    # empty: holds vacuously, for every kind, and in the elimination itself
    for kind in ("pd", "psd", "nd", "nsd"):
        assert exact.definiteness(fmpq_mat(0, 0), kind).holds is True
    assert exact._ldl_scan(fmpq_mat(0, 0), strict=True)[0] is True
    # a dense PD matrix (I + k J / n, J = ones): the bound decides, with no detail
    M = fmpq_mat(n, n, [fmpq(int(i == j)) + fmpq(k, n) for i in range(n) for j in range(n)])
    res = exact.definiteness(M, "pd")
    assert res.holds is True and res.detail == "" and res.method in ("bound", "diagonal")
    neg = exact.definiteness(-M, "nd")
    assert neg.holds is True and neg.detail == ""
    # singular (J alone, n >= 2): the bound alone is inconclusive -- holds is False
    if n >= 2:
        J = fmpq_mat(n, n, [fmpq(1)] * (n * n))
        inc = exact.definiteness(J, "pd", method="bound")
        assert inc.holds is False and inc.method == "bound"
        assert inc.detail.startswith("the rounding-error bound is inconclusive")
        assert exact.definiteness(J, "psd").holds is True  # the elimination decides
    record(RESULT, LABEL, "definiteness reports on every path", passed=True,
           instance=f"n={n} k={k}")
