r"""Lemma 8 (``lemma:proj_prop``): the candidate multipliers of the
projection certificate are least-squares fits, checked against
``numpy.linalg.lstsq``.

For each ``k = 1 .. min(r, m2)`` the certificate fits ``Lam_k = X_k G X_k^T``
with ``X_k`` the eigenvectors of the ``k`` smallest eigenvalues of
``V1^T (Q - zeta I - L^T Rv L) V1`` (mapped back by ``V1``) and ``G``
symmetric, minimizing the stationarity residual ``||M (L - L~) S X_k +
Rv L X_k G||_F`` (complementary slackness puts ``Lam`` on the numerical
kernel), then clips ``G`` to its positive semidefinite part; the first
candidate is ``0``.  The code solves the least squares in closed form
through an SVD of ``Y = Rv L X_k``; here it is solved as the plain linear
system over the ``k (k + 1) / 2`` coordinates of a symmetric ``G``
(``lstsq``, its default cutoff, the minimum-norm solution), including
rank-deficient ``Y`` (``L`` of rank one, or ``L = 0`` where every fit is
``0``) and ``m2 = 3 > k``.

Broken inputs, rejected: a fit left unclipped (``G`` with a negative
eigenvalue) is not a candidate, where the clip matters.
"""

import numpy as np
from hypothesis import assume, given
from hypothesis import strategies as st

import lqverify.projections as proj
from lqverify import ZeroSumLQGame
from lqverify.projections import project

from ._record import record

RESULT, LABEL = "Lemma 8", "lemma:proj_prop"


def _lstsq_fit(Y, C, rcond=None):
    """argmin over symmetric G of ||Y G - C||_F, minimum norm (lstsq, its
    singular values cut at ``rcond`` times the largest)."""
    k = Y.shape[1]
    basis = []
    for i in range(k):
        for j in range(i, k):
            E = np.zeros((k, k))
            E[i, j] = E[j, i] = 1.0 if i == j else np.sqrt(0.5)  # orthonormal coordinates
            basis.append(E)
    Mat = np.stack([(Y @ E).ravel() for E in basis], axis=1)
    coef = np.linalg.lstsq(Mat, C.ravel(), rcond=rcond)[0]
    return sum(c * E for c, E in zip(coef, basis))


def _psd_part(G):
    w, U = np.linalg.eigh((G + G.T) / 2)
    return (U * np.maximum(w, 0.0)) @ U.T


@given(st.integers(2, 4), st.integers(1, 3), st.integers(0, 2**32 - 1),
       st.sampled_from(["projection", "half", "rank one", "zero"]))
def test_each_candidate_multiplier_is_the_clipped_least_squares_fit(d, m2, seed, which):
    rng = np.random.default_rng(seed)
    H = rng.standard_normal((d, d))
    Q = H @ H.T + d * np.eye(d)
    Hr = rng.standard_normal((m2, m2))
    Rv = Hr @ Hr.T + m2 * np.eye(m2)
    game = ZeroSumLQGame(A=0.5 * np.eye(d), B=np.ones((d, 1)), C=np.ones((d, m2)), Q=Q,
                         Ru=np.eye(1), Rv=Rv)
    zeta = 0.5 * float(np.linalg.eigvalsh(Q)[0])
    L_tilde = 3.0 * rng.standard_normal((m2, d))
    Lp = project(game, L_tilde, zeta=zeta).L
    L = {"projection": Lp, "half": 0.5 * Lp, "zero": 0.0 * Lp,
         "rank one": 0.5 * np.outer(rng.standard_normal(m2), rng.standard_normal(d))}[which]
    if which == "rank one":  # scaled into Omega: ||Rv^(1/2) L||_2 <= sqrt(lambda_min(Q) - zeta)
        size = np.linalg.norm(np.linalg.cholesky(Rv).T @ L, 2)
        L = L / max(1.0, 1.01 * size / np.sqrt(float(np.linalg.eigvalsh(Q)[0] - zeta)))
    prob = proj._problem(game, L_tilde, zeta, np.eye(m2), np.eye(d))
    cands = proj._fit_multipliers(prob, L)
    kmax = min(prob.V1.shape[1], m2)
    assert len(cands) == kmax + 1 and not cands[0].any()
    Cm = prob.V1.T @ (prob.Qz - L.T @ Rv @ L) @ prob.V1
    w, X1 = np.linalg.eigh((Cm + Cm.T) / 2)
    R0 = (L - L_tilde)  # M = I, S = I
    scale = float(np.linalg.norm(R0)) * (1.0 + float(np.linalg.norm(L)))
    clipped = []
    for k in range(1, kmax + 1):
        # the fit is defined by the k-dimensional subspace: a clear gap after it
        assume(k == w.size or w[k] - w[k - 1] > 1e-6 * (1.0 + abs(w).max()))
        Xk = prob.V1 @ X1[:, :k]
        Y = Rv @ L @ Xk
        G = _lstsq_fit(Y, -(R0 @ Xk))
        expect = Xk @ _psd_part(G) @ Xk.T
        tol = 1e-8 * max(scale, float(np.abs(expect).max()), 1e-300)
        assert np.abs(cands[k] - expect).max() <= tol, (k, cands[k], expect)
        if which == "zero":
            assert not cands[k].any()
        # broken: the fit without its clip, where the clip removes something
        if np.linalg.eigvalsh((G + G.T) / 2)[0] < -1e-6 * max(1.0, np.abs(G).max()):
            assert np.abs(cands[k] - Xk @ G @ Xk.T).max() > tol
            clipped.append(k)
    record(RESULT, LABEL, "each candidate multiplier is the clipped least-squares fit",
           passed=True, instance=f"d={d} m2={m2} {which} clipped at k={clipped}")
