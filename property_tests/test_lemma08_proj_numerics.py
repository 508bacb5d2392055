r"""Lemma 8 (``lemma:proj_prop``), the numerical parts of the projections
at the sizes and in the cases the other Lemma 8 modules do not reach:

* ``_eigh`` (LAPACK's ``evd``/``evr`` through scipy from
  ``_SCIPY_EIGH_MIN`` on, numpy below) returns the eigen-decomposition,
  all of it or the ``k`` smallest pairs: ``X U = U diag(w)``, ``U``
  orthonormal, ``w`` ascending and equal to numpy's;
* ``_gram_norm2(X)`` is ``||X||_2^2`` from either Gram matrix;
* the solvers say whether they converged truthfully when stopped early
  (``max_iter`` 1 or 2): ``converged`` only at a fixed point of projected
  gradient (``N = Pi(N - t (A N B - G))``);
* ``_into_omega`` when ``Omega = {0}`` (``zeta = lambda_min(Q)`` and
  ``Q = zeta I``): the only feasible multiple of any ``L`` is 0, found by
  the search ladder.

Broken input: a non-converged iterate is rejected by the fixed-point test
(so a solver claiming convergence there would be caught).
"""

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

import lqverify.projections as proj
from lqverify import ZeroSumLQGame
from lqverify.strategies import grid_arrays, spd_matrices

from ._record import record
from .test_lemma08_proj_solvers import _fixed_point_residual, _t, quadratics

RESULT, LABEL = "Lemma 8", "lemma:proj_prop"


@given(st.sampled_from([proj._SCIPY_EIGH_MIN - 1, proj._SCIPY_EIGH_MIN, proj._SCIPY_EIGH_MIN + 3]),
       st.integers(1, 4), st.data())
def test_eigh_is_the_eigendecomposition_at_every_size(n, k, data):
    R = data.draw(grid_arrays((n, n)), label="R")
    X = (R + R.T) / 2 + np.diag(np.arange(n, dtype=float))  # distinct-ish eigenvalues
    w_ref = np.linalg.eigvalsh(X)
    w, U = proj._eigh(X)
    assert w.shape == (n,) and U.shape == (n, n)
    assert np.allclose(w, w_ref, rtol=0, atol=1e-11 * (1 + np.abs(w_ref).max()))
    assert np.allclose(U.T @ U, np.eye(n), atol=1e-12)
    assert np.allclose(X @ U, U * w, atol=1e-10 * (1 + np.abs(w).max()))
    ws, Us = proj._eigh(X, subset=k)
    assert ws.shape == (k,) and Us.shape == (n, k)
    assert np.allclose(ws, w_ref[:k], rtol=0, atol=1e-11 * (1 + np.abs(w_ref).max()))
    assert np.allclose(X @ Us, Us * ws, atol=1e-10 * (1 + np.abs(w).max()))
    assert np.allclose(Us.T @ Us, np.eye(k), atol=1e-12)
    w_all, _ = proj._eigh(X, subset=n)  # "the k smallest" with k = n is all of them
    assert w_all.shape == (n,)
    record(RESULT, LABEL, "eigh is the eigendecomposition", passed=True, instance=f"n={n} k={k}")


@given(st.integers(1, 4), st.integers(1, 4), st.data())
def test_gram_norm2_is_the_squared_spectral_norm(m, r, data):
    X = data.draw(grid_arrays((m, r)), label="X")
    assert abs(proj._gram_norm2(X) - np.linalg.norm(X, 2) ** 2) <= 1e-12 * (1 + np.linalg.norm(X) ** 2)
    assert proj._gram_norm2(np.zeros((m, 0))) == 0.0


@given(quadratics())
def test_the_solvers_stopped_early_say_whether_they_converged(q):
    A, B, G, s, cond = q
    m, r = G.shape
    t = _t(A, B)
    for max_iter in (1, 2):
        for name, (N, its, ok) in (
                ("newton", proj._newton(A, B, G, np.zeros((m, r)), max_iter=max_iter)),
                ("fista", proj._fista(A, B, G, np.zeros((m, r)), max_iter=max_iter)),
                ("dual", proj._dual_newton(A, B, G, max_iter=max_iter))):
            assert its <= max_iter + (proj.NATURAL_FIRST_ITER + proj.BARRIER_MAX_ITER
                                      if name == "dual" else 0), (name, its)
            res = _fixed_point_residual(A, B, G, N, t)
            if ok:
                assert res <= 1e-11, (name, max_iter, res)
            if res > 1e-6:
                assert not ok, (name, max_iter, res)  # broken: not a fixed point
    record(RESULT, LABEL, "the solvers stopped early say whether they converged", passed=True,
           instance=f"m={m} r={r}")


@given(st.integers(1, 3), st.integers(1, 2), st.data())
def test_into_omega_finds_zero_when_omega_is_zero(d, m2, data):
    Rv = data.draw(spd_matrices(m2), label="Rv")
    game = ZeroSumLQGame(A=0.5 * np.eye(d), B=np.ones((d, 1)), C=np.ones((d, m2)),
                         Q=2.0 * np.eye(d), Ru=np.eye(1), Rv=Rv)
    L = data.draw(grid_arrays((m2, d)), label="L") + np.ones((m2, d))
    pb = proj._problem(game, L, 2.0, np.eye(m2), np.eye(d))
    assert pb.q1.size == 0 and pb.nullity == d
    for on_sphere in (False, True):
        out, margin = proj._into_omega(pb, L, on_sphere=on_sphere)
        assert np.array_equal(out, np.zeros_like(L)) and margin == 0.0
    zero = np.zeros_like(L)
    out, margin = proj._into_omega(pb, zero)
    assert out is zero and margin == 0.0
