r"""Lemma 8 (``lemma:proj_prop``): the projection onto the spectral-norm ball
and the element of its B-Jacobian that the polish uses, at the kinks.

``ball(Y) = U min(Sigma, 1) V^T`` (``Y = U Sigma V^T``); with ``tau > 0``
singular values in ``[1 - tau, 1]`` are also moved to 1.  Its Jacobian,
by the Daleckii-Krein formula for ``ball(Y) = h(Y Y^T) Y``,
``h(lam) = min(1, lam^{-1/2})``:

.. math::

    D[E] = h(YY^T) E + U (H \circ (U^T (E Y^T + Y E^T) U)) U^T Y,

``YY^T = U diag(lam) U^T``, ``H_ij = (h_i - h_j)/(lam_i - lam_j)`` for
``lam_i != lam_j`` and ``H_ii = h'_i``; the docstring's choice at the kink:
with ``tau = 0`` the side ``lam <= 1`` (``h' = 0`` at ``lam = 1``), with
``tau > 0`` every singular value ``>= 1 - tau`` gets ``h' = h'(1+) = -1/2``
(``h = 1`` there still).

The matrices here have orthogonal rows with exact squared norms (signed
permutations of a diagonal, or rows like ``(1, 2^-13, 2^-14)``), so
``YY^T`` is diagonal, its eigenvalues are known exactly (and the SVD and
``eigh`` return them exactly, checked), and the formula is evaluated here
with ``U = I``, the divided differences of ``lam^{-1/2}`` in the
cancellation-free form ``-1/(a b (a + b))`` (``a, b`` the square roots).
The formula itself is checked against central differences of ``ball``
where the map is smooth.

Checked: ``ball`` at ``s = 1 - tau`` exactly (moved to 1, also as the
largest singular value); the Jacobian at ``s = 1`` exactly with
``tau = 0`` (inactive side), at ``s = 1 - tau`` exactly (on the sphere), at
``s`` between ``(1 - tau)^{3/2}`` and ``1 - tau`` (inactive); eigenvalues of
``YY^T`` ``2^-26 lam`` apart (the code's threshold for coincident
eigenvalues, where the divided difference is its derivative to O(dl^2)) and
one ``1 + 1.25 2^-26`` next to 1 (a genuine difference quotient across the
kink): equal to the formula to rounding.

Broken inputs, rejected: the identity (the Jacobian inside the ball) at a
singular value on the sphere by ``tau``; a singular value just below
``1 - tau`` is not moved.
"""

import numpy as np
import pytest

import lqverify.projections as proj

from ._record import record

RESULT, LABEL = "Lemma 8", "lemma:proj_prop"
EPS = float(np.finfo(float).eps)


def _signed_permuted_diagonal(s, m, r, seed):
    rng = np.random.default_rng(seed)
    D = np.zeros((m, r))
    D[np.arange(len(s)), np.arange(len(s))] = s
    Pm = np.eye(m)[rng.permutation(m)] * rng.choice([-1.0, 1.0], m)
    Pr = np.eye(r)[rng.permutation(r)] * rng.choice([-1.0, 1.0], r)
    return Pm, D, Pr


def _dk(Y, h, dh):
    """The Daleckii-Krein formula for ``YY^T`` diagonal (``U = I``), ``lam``
    its diagonal, given ``h_i`` and the derivatives ``dh_i``; divided
    differences of ``lam^{-1/2}`` (both ``h`` that branch) in the form
    ``-1/(a b (a + b))``, of equal ``h`` zero."""
    m, r = Y.shape
    lam = np.einsum("ij,ij->i", Y, Y)
    assert np.array_equal(Y @ Y.T, np.diag(lam))
    H = np.empty((m, m))
    for i in range(m):
        for j in range(m):
            if lam[i] == lam[j]:
                H[i, j] = dh[i]
            elif h[i] == h[j] == 1.0:
                H[i, j] = 0.0
            else:
                a, b = np.sqrt(lam[i]), np.sqrt(lam[j])
                assert h[i] in (1.0, 1.0 / a) and h[j] in (1.0, 1.0 / b)
                if h[i] == 1.0 / a and h[j] == 1.0 / b:
                    H[i, j] = -1.0 / (a * b * (a + b))
                else:  # one on each side of the kink: a plain quotient
                    H[i, j] = (h[i] - h[j]) / (lam[i] - lam[j])
    n = m * r
    J = np.empty((n, n))
    for k in range(n):
        E = np.zeros(n)
        E[k] = 1.0
        E = E.reshape(m, r)
        J[:, k] = (h[:, None] * E + (H * (E @ Y.T + Y @ E.T)) @ Y).ravel()
    return J


def _h(lam, on_sphere):
    h = np.where(lam > 1.0, 1.0 / np.sqrt(np.maximum(lam, 1.0)), 1.0)
    dh = np.where(on_sphere, -0.5 * np.maximum(lam, 1.0) ** -1.5, 0.0)
    return h, dh


def test_the_formula_is_the_derivative_where_the_ball_is_smooth():
    for s in ((2.0, 0.5), (1.5, 1.25), (0.75, 0.5), (4.0, 2.0)):
        Pm, D, Pr = _signed_permuted_diagonal(s, 2, 3, 7)
        Y = D  # rows orthogonal
        lam = np.asarray(s) ** 2
        J = _dk(Y, *_h(lam, lam > 1.0))
        hstep, n = 1e-6, Y.size
        fd = np.empty((n, n))
        for k in range(n):
            E = np.zeros(n)
            E[k] = hstep
            E = E.reshape(Y.shape)
            fd[:, k] = ((proj._ball(Y + E) - proj._ball(Y - E)) / (2 * hstep)).ravel()
        assert np.allclose(J, fd, rtol=0, atol=1e-7), np.abs(J - fd).max()
        assert np.allclose(proj._ball_jacobian(Y), J, rtol=0, atol=1e-13)
    record(RESULT, LABEL, "the Daleckii-Krein formula is the derivative of ball", passed=True,
           instance="2x3, 4 sets of singular values")


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_ball_moves_singular_values_at_one_minus_tau_exactly(seed):
    tau = 1.0 / 16.0
    for s, want in (((15 / 16, 0.5), (1.0, 0.5)),      # the largest at 1 - tau
                    ((1.5, 15 / 16), (1.0, 1.0)),      # another at 1 - tau
                    ((15 / 16, 15 / 16), (1.0, 1.0))):
        Pm, D, Pr = _signed_permuted_diagonal(s, 2, 3, seed)
        Y = Pm @ D @ Pr
        assert np.array_equal(np.linalg.svd(Y, compute_uv=False), np.asarray(s))
        Dw = D.copy()
        Dw[np.arange(2), np.arange(2)] = want
        assert np.allclose(proj._ball(Y, tau), Pm @ Dw @ Pr, rtol=0, atol=1e-15)
        # broken: just below 1 - tau nothing moves (returned as is)
        below = np.where(np.asarray(s) == 15 / 16, 15 / 16 - 2.0**-20, s)
        Pm2, D2, Pr2 = _signed_permuted_diagonal(below, 2, 3, seed)
        Y2 = Pm2 @ D2 @ Pr2
        if below.max() < 1.0 - tau:
            assert proj._ball(Y2, tau) is Y2
        else:
            D2w = D2.copy()
            D2w[np.arange(2), np.arange(2)] = np.minimum(below, 1.0)
            assert np.allclose(proj._ball(Y2, tau), Pm2 @ D2w @ Pr2, rtol=0, atol=1e-15)
    record(RESULT, LABEL, "ball moves singular values at 1 - tau exactly", passed=True,
           instance=f"seed {seed}")


@pytest.mark.parametrize("seed", [0, 1])
def test_the_jacobian_at_the_kinks_is_the_element_its_docstring_chooses(seed):
    tau = 1.0 / 16.0
    cases = [
        # (singular values, tau, which are "on the sphere")
        ((1.0, 0.5), 0.0, (False, False)),        # s = 1, tau = 0: side lam <= 1
        ((2.0, 1.0), 0.0, (True, False)),
        ((15 / 16, 0.5), tau, (True, False)),     # s = 1 - tau: on the sphere
        ((1.5, 15 / 16), tau, (True, True)),
        ((0.92, 0.5), tau, (False, False)),       # (1 - tau)^1.5 < 0.92 < 1 - tau
        ((1.0, 0.92), tau, (True, False)),
    ]
    for s, t, on in cases:
        Pm, D, Pr = _signed_permuted_diagonal(s, 2, 3, seed)
        Y = Pm @ D @ Pr
        assert np.array_equal(np.linalg.eigh(Y @ Y.T)[0], np.sort(np.asarray(s) ** 2))
        lam = np.asarray(s) ** 2
        J_diag = _dk(D, *_h(lam, np.asarray(on)))
        # back from the frame of D: vec(Pm X Pr) = kron(Pm, Pr^T) vec(X)
        K = np.kron(Pm, Pr.T)
        want = K @ J_diag @ K.T
        got = proj._ball_jacobian(Y, t)
        assert np.allclose(got, want, rtol=0, atol=1e-14), (s, t, np.abs(got - want).max())
        # broken: the identity is not it when a singular value is on the sphere
        if any(on):
            assert not np.allclose(want, np.eye(Y.size), rtol=0, atol=1e-3)
        else:
            assert np.allclose(want, np.eye(Y.size), rtol=0, atol=0)
    record(RESULT, LABEL, "the ball's Jacobian at the kinks is its docstring's element",
           passed=True, instance=f"seed {seed}, {len(cases)} cases")


def test_the_jacobian_at_close_eigenvalues_is_the_formula():
    # lam = (4, 4 - 2^-24): 2^-26 lam_max apart, the code's coincidence threshold
    a = 2.0 - 2.0**-25 - 2.0**-52
    Y1 = np.array([[2.0, 0.0, 0.0], [0.0, a, 2.0**-12]])
    # lam = (1, 1 + 1.25 2^-26), tau = 0: across the kink
    Y2 = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 2.0**-13, 2.0**-14]])
    # tolerance: O(dl^2) for the derivative at coincident eigenvalues; the
    # rounding of a difference quotient, about eps / dl, across the kink
    for Y, lam_want, tol in ((Y1, (4.0, 4.0 - 2.0**-24), 1e-12),
                             (Y2, (1.0, 1.0 + 1.25 * 2.0**-26), 1e-7)):
        lam = np.einsum("ij,ij->i", Y, Y)
        assert tuple(lam) == lam_want
        assert np.array_equal(np.linalg.eigh(Y @ Y.T)[0], np.sort(lam))
        J = _dk(Y, *_h(lam, lam > 1.0))
        got = proj._ball_jacobian(Y)
        assert np.allclose(got, J, rtol=0, atol=tol), (lam, np.abs(got - J).max())
    assert lam_want[1] - lam_want[0] > np.sqrt(EPS) * lam_want[1]  # Y2: not coincident
    # broken: across the kink the mean of the one-sided derivatives (-1/4) is
    # not the divided difference (about -1/2)
    lam = np.einsum("ij,ij->i", Y2, Y2)
    h, dh = _h(lam, lam > 1.0)
    assert abs(0.5 * (dh[0] + dh[1]) - (h[1] - h[0]) / (lam[1] - lam[0])) > 0.2
    record(RESULT, LABEL, "the ball's Jacobian at close eigenvalues is the formula", passed=True,
           instance="lam 2^-26 apart at 4; 1.25 2^-26 apart across 1")


def test_into_ball_leaves_a_point_on_the_sphere_as_it_is():
    for s in ((1.0, 0.5), (1.0,)):
        Pm, D, Pr = _signed_permuted_diagonal(s, len(s), 3, 4)
        N = Pm @ D @ Pr
        assert np.array_equal(proj._into_ball(N), N)
        # broken: just outside, it is scaled onto the sphere
        N2 = N * (1.0 + 2.0**-20)
        out = proj._into_ball(N2)
        assert not np.array_equal(out, N2) and np.allclose(out, N, rtol=0, atol=1e-15)
    record(RESULT, LABEL, "_into_ball leaves a point on the sphere as it is", passed=True,
           instance="2x3 and 1x3")
