r"""The exact arithmetic behind the Lemma 2 certificates (and every other):
the rounding-error bound on nearly singular matrices, where its first
shift is too large and the second, from an estimate of ``lambda_min``,
decides.  (``test_lemma02_exact_definiteness`` checks the bound's parts on
well-conditioned draws.)

For ``M = [[1, 1], [1, 1 + t]]`` (``lambda_min ~ t / 2``, ``det = t``),
``t = 2^-k``, and for drawn ``2 x 2`` and ``3 x 3`` congruences of such:

* the first shift ``(n + 8) 2^-44`` exceeds ``lambda_min`` for
  ``t <= 2^-41``, so the float Cholesky of ``M_s - s I`` fails and the
  shift becomes ``lam / 4`` (then ``lam / 64``), ``lam`` the inverse
  iteration estimate (8 steps of ``x <- M^-1 x / ||M^-1 x||`` from
  ``1 / sqrt(n)``, Rayleigh quotient ``1 / x^T M^-1 x``, recomputed here);
* the margin returned is a proven lower bound: ``M - margin I >= 0``
  exactly, and positive; ``definiteness(..., method="bound")`` holds;
* for ``t`` so small that no shift certifies, the bound says
  "inconclusive" and the elimination decides (``method="auto"``: "ldl").

Broken input: the estimate doubled is above ``lambda_min``, and its
quarter then fails the exact check the estimate itself passes.
"""

import math
from fractions import Fraction

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

import lqverify.certificates.exact as ex
from lqverify.certificates.exact import definiteness, matrix

from ._record import record
from .test_lemma02_exact_definiteness import _frac_rows, _psd_minus

RESULT, LABEL = "Lemma 2", "lemma:nonconvex_nonconcave"


def _inverse_iteration(a, steps=8):
    n = len(a)
    M = np.array(a)
    x = np.full(n, 1.0 / math.sqrt(n))
    lam = math.inf
    for _ in range(steps):
        z = np.linalg.solve(M, x)
        lam = 1.0 / float(x @ z)
        x = z / np.linalg.norm(z)
    return lam


@given(st.integers(42, 52), st.sampled_from([0, 1, 2]), st.data())
def test_the_second_shift_certifies_nearly_singular_matrices(k, extra, data):
    t = Fraction(1, 2**k)
    rows = [[Fraction(1), Fraction(1)], [Fraction(1), 1 + t]]
    if extra:  # a 3 x 3 congruence: a third, well-separated direction
        c = Fraction(data.draw(st.integers(-3, 3)), 4)
        rows = [[Fraction(1), Fraction(1), c], [Fraction(1), 1 + t, c],
                [c, c, c * c + 2 * extra]]
    M = matrix(rows)
    n = len(rows)
    sc = ex._scaled(M)
    N_s, ints, den, e = sc
    a = [[ints[i * n + j] / den for j in range(n)] for i in range(n)]
    first = ex._float_cholesky(a, math.ldexp(n + 8, -44))
    unshifted = ex._float_cholesky(a, 0.0)
    lam = ex._lambda_min_estimate(unshifted) if unshifted is not None else None
    if lam is not None:
        ref = _inverse_iteration(a)
        assert abs(lam - ref) <= 1e-6 * ref, (lam, ref)  # the same iteration
    bt = ex._bound_test(M)
    r = definiteness(M, "pd", method="bound")
    auto = definiteness(M, "pd")
    assert auto.holds is True
    if bt is not None:
        margin, shift = bt
        m = Fraction(int(margin.p), int(margin.q))
        assert m > 0 and _psd_minus(_frac_rows(M), m), (k, m)
        assert r.holds and r.method == "bound" and r.margin == margin and auto.method == "bound"
        if first is None:  # the second shift decided: lam / 4 or lam / 64
            assert shift in (lam / 4.0, lam / 64.0), (shift, lam)
            # broken: twice the estimate is no lower bound
            assert not _psd_minus(_frac_rows(M), Fraction(2 * lam) * 4 ** max(e) + m)
        else:
            assert shift == math.ldexp(n + 8, -44)
    else:
        assert not r.holds and r.method == "bound" and r.margin is None
        assert r.detail.startswith("the rounding-error bound is inconclusive")
        assert auto.method == "ldl" and auto.margin > 0
    record(RESULT, LABEL, "the second shift certifies nearly singular matrices", passed=True,
           instance=f"t=2^-{k} n={n}")
