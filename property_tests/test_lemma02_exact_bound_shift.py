r"""Lemma 2 (``lemma:nonconvex_nonconcave``), the exact arithmetic behind its
certificates: the rounding-error bound of :mod:`lqverify.certificates.exact`
takes the shifts its module docstring names, and what it returns is a
proven lower bound on ``lambda_min``.

The bound factors ``M_s - s I`` in floating point (``M_s = T M T``, the
diagonal scaled by powers of 4 into ``[1/4, 32)``) and bounds the error of
the rounded factor exactly.  The docstring's shifts: first ``s =
2^-44 (n + 8)``; if that fails, ``lambda^ / 4``, then ``lambda^ / 64``,
with ``lambda^`` the inverse-iteration estimate of ``lambda_min(M_s)``
from the unshifted factor.  The bound is the exact ``s - r`` of that
shift, times ``(1/4)^max(e)`` (back from ``M_s`` to ``M``).

Here on a well-conditioned integer matrix ``G G^T + n I`` the first shift
must be the one used, and on ``delta I + (1 - delta)/n 1 1^T`` (under a
signed permutation; ``lambda_min = delta`` exactly, ``2^-44`` or
``2^-43``, below the first shift) the second, giving a bound within a
factor 8 of ``delta``.  Each bound is checked to be positive and at most
``lambda_min(M)`` by exact elimination of ``M - bound I``.

Broken inputs, rejected: a "bound" a relative ``2^-20`` above ``delta``
is refuted by the elimination that checks each bound.
"""

import math

from flint import fmpq, fmpq_mat
from hypothesis import given
from hypothesis import strategies as st

from lqverify.certificates import exact

from ._record import record

RESULT, LABEL = "Lemma 2", "lemma:nonconvex_nonconcave"


def _shifted(M, s):
    n = M.nrows()
    return fmpq_mat(n, n, [M[i, j] - (s if i == j else 0) for i in range(n) for j in range(n)])


def _parts(M):
    N_s, ints, den, e = exact._scaled(M)
    n = M.nrows()
    a = [[ints[i * n + j] / den for j in range(n)] for i in range(n)]
    return N_s, den, e, a


def _bound_at(M, shift):
    """The docstring's bound at ``shift``: exact ``s - r`` times ``(1/4)^max(e)``."""
    N_s, den, e, a = _parts(M)
    L = exact._float_cholesky(a, shift)
    margin = None if L is None else exact._exact_bound(N_s, den, L, shift)
    return None if margin is None else margin * fmpq(1, 4) ** max(e)


def _is_lower_bound(M, b):
    return b > 0 and exact._ldl_scan(_shifted(M, b), strict=False)[0]


@given(st.integers(1, 6), st.lists(st.integers(-9, 9), min_size=36, max_size=36))
def test_a_well_conditioned_matrix_takes_the_first_shift(n, entries):
    G = fmpq_mat(n, n, entries[: n * n])
    M = G * G.transpose() + fmpq_mat(n, n, [n if i == j else 0 for i in range(n) for j in range(n)])
    out = exact._bound_test(M)
    assert out is not None, M
    bound, shift = out
    assert shift == math.ldexp(n + 8, -44)
    assert bound == _bound_at(M, shift)
    assert _is_lower_bound(M, bound)
    record(RESULT, LABEL, "a well-conditioned matrix takes the first shift", passed=True,
           instance=f"n={n}")


@given(st.integers(2, 4), st.sampled_from([-44, -43]), st.permutations(range(4)),
       st.lists(st.booleans(), min_size=4, max_size=4))
def test_a_nearly_singular_matrix_takes_the_estimate_over_four(n, k, perm, signs):
    delta = fmpq(2) ** k
    c = (1 - delta) / n
    p = [i for i in perm if i < n]
    sg = [-1 if s else 1 for s in signs[:n]]
    # P D (delta I + c 1 1^T) D P^T: lambda_min = delta (n - 1 times), and 1
    M = fmpq_mat(n, n, [(delta if p[i] == p[j] else 0) + c * sg[p[i]] * sg[p[j]]
                        for i in range(n) for j in range(n)])
    N_s, den, e, a = _parts(M)
    assert 4 ** max(e) * delta < fmpq(n + 8, 2 ** 44)  # lambda_min(M_s) is below the first shift
    out = exact._bound_test(M)
    assert out is not None, M
    bound, shift = out
    lam = exact._lambda_min_estimate(exact._float_cholesky(a, 0.0))
    assert shift == lam / 4
    assert bound == _bound_at(M, shift)
    assert _is_lower_bound(M, bound) and bound <= delta and 8 * bound >= delta, (bound, delta)
    # broken: a "bound" just above lambda_min = delta is refuted by the elimination
    assert not _is_lower_bound(M, delta * (1 + fmpq(1, 2 ** 20)))
    record(RESULT, LABEL, "a nearly singular matrix takes the estimate over four", passed=True,
           ratio=float(bound / delta), instance=f"n={n} delta=2^{k}")


@given(st.integers(1, 5), st.lists(st.integers(-9, 9), min_size=25, max_size=25),
       st.integers(-8, 2), st.lists(st.integers(0, 6), min_size=5, max_size=5),
       st.integers(0, 4))
def test_the_scaling_is_the_congruence_of_its_docstring(n, entries, offset, spread, zero):
    """``M_s = T M T = N_s / den`` exactly for ``T = diag(2^e_i)``, with the
    scaled diagonal in ``[1/4, 32)``; the bound of ``D M D`` (``D = diag(2^k_i)``,
    diagonals of very different sizes) is still a lower bound; a zero
    diagonal entry (broken: not positive definite) gives None."""
    G = fmpq_mat(n, n, entries[: n * n])
    # diagonal entries 4^k_i apart: both scalings (one exponent, or one per
    # entry when they differ by more than 2), with exponents of either sign
    k = [offset - s for s in spread]
    D = fmpq_mat(n, n, [fmpq(2) ** k[i] if i == j else 0 for i in range(n) for j in range(n)])
    M = D * (G * G.transpose() + fmpq_mat(n, n, [n if i == j else 0 for i in range(n)
                                                 for j in range(n)])) * D
    N_s, ints, den, e = exact._scaled(M)
    T = fmpq_mat(n, n, [fmpq(2) ** e[i] if i == j else 0 for i in range(n) for j in range(n)])
    M_s = T * M * T
    assert [int(x) for x in N_s.entries()] == ints
    assert fmpq_mat(N_s) / den == M_s
    assert all(fmpq(1, 4) <= M_s[i, i] < 32 for i in range(n)), (e, M_s)
    out = exact._bound_test(M)
    assert out is not None and _is_lower_bound(M, out[0])
    assert out[0] == _bound_at(M, out[1])
    # broken: a zero diagonal entry
    i = zero % n
    Z = fmpq_mat(n, n, [0 if i in (r, c) else M[r, c] for r in range(n) for c in range(n)])
    assert exact._scaled(Z) is None and exact._bound_test(Z) is None
    record(RESULT, LABEL, "the scaling is the congruence of its docstring", passed=True,
           instance=f"n={n} e={e}")
