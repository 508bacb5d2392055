r"""Lemma 8 (``lemma:proj_prop``), the dual Newton of the projection for
``p > 1`` rows, piece by piece and step by step (``_DualNewton``).

In the eigenbasis of ``B`` (eigenvalues ``b``, ``G U_B`` with columns
``g_j``) the projection's dual is
``phi(Gamma) = -sum_j g_j^T K_j^{-1} g_j - tr Gamma``, ``K_j = b_j A +
Gamma``, with the Lagrangian's minimizer ``n_j = K_j^{-1} g_j``, gradient
``N N^T - I`` and Hessian ``H[D] = -sum_j (K_j^{-1} D n_j n_j^T + n_j n_j^T
D K_j^{-1})``.  Here every one of these is computed from its definition
(one ``numpy.linalg.solve`` per column, operators applied to the basis
``E_ii``, ``(E_ij + E_ji)/sqrt 2`` built here) and compared with the
class's pieces: the coordinates ``Bs``, ``minimizer`` (and the margin
``-b_min/2`` below which it refuses), ``hessian`` (also against central
differences of the gradient), ``kron_sym``, ``natural_map``,
``psd_jacobian`` (the Daleckii-Krein element its docstring names, exact
zero eigenvalues, near-ties and a pair exactly at the coincidence
threshold included, and central differences of the PSD projection away
from ties), ``psi``, ``c0`` and ``barrier_start``; the start
``_dual_start``; ``_dual_newton`` as the composition of the phases, and for
one row the secular Newton itself.

Then both phases are run with a cut (``max_iter = j`` of the barrier
phase, ``n_iter = j`` of Newton on the natural map) for each ``j`` and
compared with their docstrings' recurrences, recomputed here from the
definitions above: the barrier phase's ``mu`` schedule, Newton step,
decrement, centring test, start at 0.99 of the step to the boundary of
``Gamma > 0`` and Armijo backtracking; the natural map's weights ``c0``
then ``max(c0, ||Gamma||_2)``, stopping test (with its weight of at least
half of ``||Gamma||_2``), one extra step, Newton direction and
backtracking.  Each ``j``-th point, ``mu``, iteration count and
convergence flag (a ``bool``) must agree, for as many leading iterations as
every comparison of the recurrence was decided by more than rounding (late
in the barrier phase the increments of ``psi`` are below its rounding, and
the stopping test of the natural map compares ``||F||`` at rounding level:
past such a comparison the paths may split by rounding alone; the report
says how many iterations were compared).

Broken inputs, rejected: the Hessian's operator with its second term
dropped; the Daleckii-Krein element with ``h'(0) = 1``; the barrier
phase's line search started at the boundary step itself (1, not 0.99) and
Newton on the natural map without its line search, each wherever it
changes a step.
"""

import warnings
from unittest import mock

import numpy as np
import scipy.linalg
from hypothesis import example, given
from hypothesis import strategies as st

import lqverify.projections as proj

from ._record import record

RESULT, LABEL = "Lemma 8", "lemma:proj_prop"
EPS = float(np.finfo(float).eps)


# ---------------------------------------------------------------- definitions

def _basis(p):
    out = []
    for i in range(p):
        for j in range(i, p):
            E = np.zeros((p, p))
            if i == j:
                E[i, i] = 1.0
            else:
                E[i, j] = E[j, i] = np.sqrt(0.5)
            out.append(E)
    return out


def _mat(op, basis):
    """The matrix of a linear operator on the symmetric matrices."""
    return np.array([[float(np.sum(Ek * op(El))) for El in basis] for Ek in basis])


def _from(x, basis):
    return sum(c * E for c, E in zip(x, basis))


def _coords(D, basis):
    return np.array([float(np.sum(E * D)) for E in basis])


def _columns(A, b, Gt, Gam):
    """(K_j^{-1}, n_j) for every column, one solve each."""
    Ks = [np.linalg.inv(bj * A + Gam) for bj in b]
    N = np.column_stack([np.linalg.solve(bj * A + Gam, Gt[:, j]) for j, bj in enumerate(b)])
    return Ks, N


def _H(A, b, Gt, Gam):
    Ks, N = _columns(A, b, Gt, Gam)

    def op(D):
        return -sum(K @ D @ np.outer(n, n) + np.outer(n, n) @ D @ K for K, n in zip(Ks, N.T))
    return op


def _phi(A, b, Gt, Gam):
    _, N = _columns(A, b, Gt, Gam)
    return -float(np.sum(Gt * N)) - float(np.trace(Gam))


def _proj_psd(Y):
    lam, U = np.linalg.eigh(Y)
    return (U * np.maximum(lam, 0.0)) @ U.T


def _dk(lam, U, D, h1_zero=0.0):
    """The Daleckii-Krein element of the docstring (h'(0) = h1_zero)."""
    h = np.maximum(lam, 0.0)
    dh = np.where(lam > 0, 1.0, np.where(lam == 0, h1_zero, 0.0))
    tol = np.sqrt(EPS) * max(float(np.max(np.abs(lam))), EPS)
    p = lam.size
    Hd = np.empty((p, p))
    for i in range(p):
        for k in range(p):
            if abs(lam[i] - lam[k]) <= tol:
                Hd[i, k] = 0.5 * (dh[i] + dh[k])
            else:
                Hd[i, k] = (h[i] - h[k]) / (lam[i] - lam[k])
    return U @ (Hd * (U.T @ D @ U)) @ U.T


def _gen_min(X, A):
    """lambda_min of A^{-1/2} X A^{-1/2}, as a generalized eigenvalue."""
    return float(scipy.linalg.eigh(X, A, eigvals_only=True)[0])


def _natural(A, b, Gt, Gam, c):
    _, N = _columns(A, b, Gt, Gam)
    Y = Gam + c * (N @ N.T - np.eye(len(Gam)))
    return Gam - _proj_psd(Y), Y


# ---------------------------------------------------------------- strategies

@st.composite
def duals(draw, *, p_max=3, r_max=4):
    """(A, b, Gt): A SPD p x p (condition 1 to 1e3), b > 0 (r values),
    Gt putting the unconstrained minimizer 1.5 to 30 times outside."""
    p = draw(st.integers(2, p_max))
    r = draw(st.integers(p, r_max))
    seed = draw(st.integers(0, 2**32 - 1))
    cond = draw(st.sampled_from([1.0, 10.0, 1e3]))
    scale = draw(st.sampled_from([1e-2, 1.0, 1e2]))
    size = draw(st.sampled_from([1.5, 4.0, 30.0]))
    rng = np.random.default_rng(seed)
    Q, _ = np.linalg.qr(rng.standard_normal((p, p)))
    A = scale * (Q * np.geomspace(1.0, cond, p)) @ Q.T
    A = 0.5 * (A + A.T)
    b = np.sort(rng.uniform(0.1, 1.0, r) * np.geomspace(1.0, cond, r))
    Gt = rng.standard_normal((p, r))
    N0 = np.column_stack([np.linalg.solve(bj * A, Gt[:, j]) for j, bj in enumerate(b)])
    Gt = Gt * (size / np.linalg.norm(N0, 2))
    return A, b, Gt


def _spd(rng, p, lo=0.1):
    X = rng.standard_normal((p, p))
    return X @ X.T + lo * np.eye(p)


# ---------------------------------------------------------------- the pieces

@given(duals(), st.integers(0, 2**32 - 1))
def test_each_piece_of_the_dual_newton_is_its_formula(q, seed):
    A, b, Gt = q
    p = A.shape[0]
    rng = np.random.default_rng(seed)
    dual = proj._DualNewton(A, b, Gt)
    E = _basis(p)
    Bs = dual.Bs
    # Bs: orthonormal coordinates of the symmetric matrices (row-major vec)
    assert np.allclose(Bs.T @ Bs, np.eye(len(E)), atol=1e-15)
    for D in E:
        assert np.allclose(Bs @ (Bs.T @ D.ravel()), D.ravel(), atol=1e-15)

    def c(D):  # the class's coordinates of a symmetric D
        return Bs.T @ D.ravel()

    Gam = _spd(rng, p) * float(np.mean(b) * np.trace(A)) / p
    sol = dual.minimizer(Gam)
    Ks, N = _columns(A, b, Gt, Gam)
    assert np.allclose(sol[2], N, rtol=1e-10, atol=1e-12 * np.abs(N).max())
    D = rng.standard_normal((p, p))
    D = D + D.T
    X = rng.standard_normal((p, p))
    X = X + X.T
    # the Hessian: the derivative of N N^T - I, two ways
    Hop = _H(A, b, Gt, Gam)
    HD = Hop(D)
    got = dual.hessian(sol) @ c(D)
    assert np.allclose(got, c(HD), rtol=1e-9, atol=1e-9 * np.abs(c(HD)).max())
    hstep = 1e-5 * np.linalg.norm(Gam, 2) / np.linalg.norm(D, 2)
    _, Np = _columns(A, b, Gt, Gam + hstep * D)
    _, Nm = _columns(A, b, Gt, Gam - hstep * D)
    fd = (Np @ Np.T - Nm @ Nm.T) / (2 * hstep)
    assert np.linalg.norm(fd - HD) <= 1e-5 * np.linalg.norm(HD) + 1e-12
    # broken: the operator without its second (transposed) term
    half = -sum(K @ D @ np.outer(n, n) for K, n in zip(Ks, N.T))
    assert not np.allclose(got, c(half), rtol=1e-3, atol=1e-6 * np.abs(c(HD)).max())
    # kron_sym: D -> X D X
    assert np.allclose(dual.kron_sym(X) @ c(D), c(X @ D @ X), rtol=1e-12,
                       atol=1e-12 * np.abs(X).max() ** 2 * np.abs(D).max())
    # the natural map
    cw = float(rng.uniform(0.1, 10.0))
    F, lam, U, Y = dual.natural_map(Gam, sol[2], cw)
    F_def, Y_def = _natural(A, b, Gt, Gam, cw)
    assert np.allclose(Y, Y_def, rtol=1e-10, atol=1e-10 * np.abs(Y_def).max())
    assert np.allclose(F, F_def, rtol=1e-9, atol=1e-9 * np.abs(Y_def).max())
    assert np.allclose((U * lam) @ U.T, Y, atol=1e-12 * np.abs(Y).max())
    # psi: phi + mu log det
    mu = float(rng.uniform(0.01, 1.0))
    w = np.linalg.eigvalsh(Gam)
    psi_def = _phi(A, b, Gt, Gam) + mu * float(np.linalg.slogdet(Gam)[1])
    assert abs(dual.psi(sol[2], w, mu) - psi_def) <= 1e-10 * (1.0 + abs(psi_def))
    # c0 = 1 / ||H(0)||_2, from the operator's matrix at 0
    H0 = _mat(_H(A, b, Gt, np.zeros((p, p))), E)
    assert abs(dual.c0 - 1.0 / float(np.linalg.eigvalsh(-H0)[-1])) <= 1e-10 * dual.c0
    record(RESULT, LABEL, "the dual Newton's pieces are their formulas", passed=True,
           instance=f"p={p} r={b.size}")


def test_c0_is_one_where_the_hessian_at_zero_vanishes():
    A, b = np.diag([1.0, 2.0]), np.array([0.5, 3.0, 7.0])
    assert proj._DualNewton(A, b, np.zeros((2, 3))).c0 == 1.0  # H(0) = 0
    Gt = np.array([[1e-3, 0.0, 0.0], [0.0, 0.0, 0.0]])
    dual = proj._DualNewton(A, b, Gt)
    H0 = _mat(_H(A, b, Gt, np.zeros((2, 2))), _basis(2))
    # ||H(0)||_2 = 4 g^2 / (b^3 a^2) < 1 here: c0 = 1/||H(0)|| > 1
    assert dual.c0 == 1.0 / float(np.linalg.eigvalsh(-H0)[-1]) and dual.c0 > 1.0


@given(st.integers(2, 3), st.sampled_from([0.25, 1.0, 4.0]), st.integers(0, 2**32 - 1))
def test_the_minimizer_refuses_below_half_of_b_min(p, b_min, seed):
    """With A = I (so A^{-1/2} = I exactly), Gamma = -t I: defined exactly
    when t < b_min / 2 (at t = b_min / 2 exactly: refused); one negative
    direction is enough to refuse."""
    A = np.eye(p)
    b = np.array([b_min, 2.0 * b_min + 1.0, 5.0 * b_min + 3.0])
    Gt = np.random.default_rng(seed).standard_normal((p, 3))
    dual = proj._DualNewton(A, b, Gt)
    assert np.array_equal(dual.A_ihalf, np.eye(p))
    half = 0.5 * b_min
    assert dual.minimizer(-half * np.eye(p)) is None  # the boundary itself
    assert dual.minimizer(-np.nextafter(half, 0.0) * np.eye(p)) is not None
    assert dual.minimizer(-0.75 * b_min * np.eye(p)) is None
    one = np.diag([-half] + [b_min] * (p - 1))  # only the least eigenvalue at it
    assert dual.minimizer(one) is None
    sol = dual.minimizer(np.diag([-0.4 * b_min] + [-half * 0.9] * (p - 1)))
    assert sol is not None
    # broken: below -b_min (a K_j not definite) is never accepted
    assert dual.minimizer(-1.5 * b_min * np.eye(p)) is None


@given(st.integers(2, 4), st.integers(0, 2**32 - 1),
       st.sampled_from(["separated", "zeros", "ties", "tie"]))
@example(2, 1, "zeros")  # every shape whatever the draws (ci draws 15)
@example(4, 2, "zeros")
@example(3, 3, "ties")
@example(3, 4, "tie")
@example(3, 5, "separated")
def test_the_psd_jacobian_is_the_daleckii_krein_element(p, seed, shape):
    rng = np.random.default_rng(seed)
    if shape == "tie":
        p = max(p, 3)  # the largest |lam| (1) is not one of the pair
    U, _ = np.linalg.qr(rng.standard_normal((p, p)))
    if shape == "separated":
        lam = np.sort(rng.uniform(0.2, 3.0, p) * rng.choice([-1.0, 1.0], p))
        lam = np.sort(lam + np.arange(p))  # gaps >= ~0.2 ... keep distinct
    elif shape == "zeros":
        lam = np.sort(np.concatenate([[0.0, 0.0], rng.uniform(0.5, 3.0, p - 2)]))
        lam[-1] = max(lam[-1], 1.0)
    elif shape == "tie":  # |lam_1 - lam_0| exactly at the coincidence threshold
        # sqrt(eps) max|lam| = 2^-26: a pair across 0 that far apart takes
        # the mean of the derivatives (1/2), not the quotient (3/4)
        lam = np.array([-2.0**-28, 3 * 2.0**-28] + [1.0] * (p - 2))
    else:  # a near-tie across 0 and one among the positive values
        big = float(rng.uniform(2.0, 1e3))
        lam = np.array([-2e-9 * big, 5e-9 * big] + [big, big * (1 + 1e-10)][:p - 2])
        lam = np.sort(lam)
    dual = proj._DualNewton(np.eye(p), np.ones(p), np.ones((p, p)))
    Bs = dual.Bs
    V = dual.psd_jacobian(lam, U)
    D = rng.standard_normal((p, p))
    D = D + D.T
    want = _dk(lam, U, D)
    assert np.allclose(V @ (Bs.T @ D.ravel()), Bs.T @ want.ravel(), atol=1e-12 * np.abs(D).max())
    if shape == "separated" and np.min(np.abs(lam)) > 0.1 and np.min(np.diff(lam)) > 0.1:
        Y = (U * lam) @ U.T
        hs = 1e-6
        fd = (_proj_psd(Y + hs * D) - _proj_psd(Y - hs * D)) / (2 * hs)
        assert np.allclose(want, fd, atol=1e-6 * np.abs(D).max())
    if shape == "tie":
        assert lam[1] - lam[0] == np.sqrt(EPS) * 1.0  # exactly at the threshold
        Hd01 = float((U.T @ _dk(lam, U, U[:, [0]] @ U[:, [1]].T + U[:, [1]] @ U[:, [0]].T) @ U)[0, 1])
        assert abs(Hd01 - 0.5) <= 1e-12  # the mean, not the quotient 3/4
    if shape == "zeros":
        # broken: h'(0) = 1 (the active side) is another element, not this one
        other = _dk(lam, U, D, h1_zero=1.0)
        assert not np.allclose(V @ (Bs.T @ D.ravel()), Bs.T @ other.ravel(), atol=1e-6)
    record(RESULT, LABEL, "the PSD Jacobian is the Daleckii-Krein element", passed=True,
           instance=f"p={p} {shape}")


@given(duals())
def test_the_barrier_starts_inside_by_its_formula(q):
    A, b, Gt = q
    p = A.shape[0]
    dual = proj._DualNewton(A, b, Gt)
    G0 = proj._dual_start(A, b, Gt, dual.sol0[2])
    t = 1e-2 * float(np.linalg.norm(G0, 2))
    assert np.allclose(dual.barrier_start(G0), G0 + t * np.eye(p), rtol=1e-13, atol=0)
    small = G0 * (0.5 / max(float(np.linalg.norm(G0, 2)), 1e-300))  # ||.||_2 = 1/2
    assert np.allclose(dual.barrier_start(small), small + 5e-3 * np.eye(p), rtol=1e-12, atol=0)
    t0 = 1e-3 * float(np.median(b)) * float(np.mean(np.linalg.eigvalsh(A)))
    Z = dual.barrier_start(np.zeros((p, p)))
    assert np.allclose(Z, t0 * np.eye(p), rtol=1e-12, atol=0) and t0 > 0


# ---------------------------------------------------------------- step by step

class _Decisions:
    """The comparisons a recurrence makes, each checked for being decided
    by more than rounding (a relative margin): ``decided`` counts the
    leading iterations whose every comparison was.  Past those the code's
    path may split from the one recomputed here by rounding alone (late in
    the barrier phase the increments of ``psi`` are below its rounding)."""

    def __init__(self):
        self.decided, self._clear, self._all = 0, True, True

    def near(self, x, y, rtol, atol=0.0):
        if abs(x - y) <= max(rtol * max(abs(x), abs(y), 1e-300), atol):
            self.unclear()

    def unclear(self):
        self._clear = False

    def end_iteration(self):
        self._all = self._all and self._clear
        self.decided += self._all
        self._clear = True


def _barrier_path(A, b, Gt, Gam, steps, start_fraction=0.99):
    """The barrier phase of the docstring, recomputed: the (Gam, mu) after
    each iteration, the iteration at which it returned, and the number of
    leading iterations decided by more than rounding."""
    p = A.shape[0]
    E = _basis(p)
    # the same float as the code's: mu <= mu_end after 8 shrinks by 0.1 is
    # a tie that rounding decides, the same way for the same mu_0
    mu = proj.BARRIER_MU0 * proj._sym_norm2(Gam)
    mu_end = proj.BARRIER_END * mu
    dn = _Decisions()

    def psi_of(X, m):
        return _phi(A, b, Gt, X) + m * float(np.linalg.slogdet(X)[1])

    psi = psi_of(Gam, mu)
    path = []
    for it in range(1, steps + 1):
        _, N = _columns(A, b, Gt, Gam)
        Gi = np.linalg.inv(Gam)
        H = _H(A, b, Gt, Gam)
        M = _mat(lambda D: mu * Gi @ D @ Gi - H(D), E)
        g = _coords(N @ N.T - np.eye(p) + mu * Gi, E)
        s = np.linalg.solve(M, g)
        dec = float(g @ s)
        dn.near(dec, 0.5 * mu, 1e-6)
        centred = dec <= 0.5 * mu
        if centred and mu <= mu_end:
            dn.end_iteration()
            return path, it, dn.decided
        dG = _from(s, E)
        lo = _gen_min(dG, Gam)
        if lo == 0.0:
            dn.unclear()
        if lo < 0:
            dn.near(start_fraction / -lo, 1.0, 1e-9)
        alpha = min(1.0, start_fraction / -lo) if lo < 0 else 1.0
        moved = False
        while alpha >= proj.NEWTON_MIN_STEP ** 2:
            trial = Gam + alpha * dG
            w_t = np.linalg.eigvalsh(trial)
            if abs(w_t[0]) <= 1e-9 * abs(w_t[-1]):
                dn.unclear()
            if w_t[0] > 0:
                psi_t = psi_of(trial, mu)
                gain, need = psi_t - psi, 1e-4 * alpha * dec
                if abs(gain - need) <= 1e-10 * (abs(psi) + abs(psi_t)):
                    dn.unclear()
                if gain >= need:
                    moved = True
                    break
            alpha *= 0.5
        dn.end_iteration()
        if not moved:
            return path, it, dn.decided
        Gam, psi = trial, psi_t
        if centred:
            mu *= proj.BARRIER_SHRINK
            psi = psi_of(Gam, mu)
        path.append((Gam, mu))
    return path, steps, dn.decided


def _close(X, Y, rtol=1e-7):
    return float(np.linalg.norm(X - Y)) <= rtol * max(float(np.linalg.norm(Y)), 1e-300)


@given(duals(p_max=3, r_max=3))
def test_the_barrier_phase_is_its_recurrence_step_by_step(q):
    A, b, Gt = q
    dual = proj._DualNewton(A, b, Gt)
    G0 = dual.barrier_start(proj._dual_start(A, b, Gt, dual.sol0[2]))
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no numerical warning leaks (log of a negative)
        Gam, sol, mu, its = dual.barrier(G0, dual.minimizer(G0))
    path, its_def, decided = _barrier_path(A, b, Gt, G0, proj.BARRIER_MAX_ITER)
    if decided >= its_def:  # every decision clear: the same return
        assert its == its_def, (its, its_def)
    n = min(decided, len(path))
    code = {}
    for j in sorted(set(list(range(1, min(n, 12) + 1)) + list(range(12, n + 1, 4)) + [n]) - {0}):
        Gj, _, mu_j, its_j = dual.barrier(G0, dual.minimizer(G0), max_iter=j)
        code[j] = Gj
        assert its_j == j and _close(Gj, path[j - 1][0]), (j, n)
        assert mu_j == path[j - 1][1], (j, mu_j, path[j - 1][1])
    # at the end: Gamma > 0, N N^T < I, and either centred (the decrement of
    # the docstring, recomputed here, at most mu / 2 up to rounding) at
    # mu <= mu_end, or stopped early because no step was found (seen on
    # ill-conditioned draws of the thorough profile), not by the cap
    E = _basis(A.shape[0])
    _, N_end = _columns(A, b, Gt, Gam)
    Gi = np.linalg.inv(Gam)
    H = _H(A, b, Gt, Gam)
    g_end = _coords(N_end @ N_end.T - np.eye(A.shape[0]) + mu * Gi, E)
    dec_end = float(g_end @ np.linalg.solve(_mat(lambda D: mu * Gi @ D @ Gi - H(D), E), g_end))
    centred = mu <= proj.BARRIER_END * _mu0(G0) and dec_end <= 0.5 * mu * (1 + 1e-3)
    assert centred or its < proj.BARRIER_MAX_ITER, (dec_end, mu, its)
    assert np.linalg.eigvalsh(Gam)[0] > 0 and np.linalg.norm(sol[2], 2) < 1.0
    # broken: starting the line search at the boundary step itself (1, not
    # 0.99): where a step is limited by the boundary its path differs, and
    # the comparison above rejects it
    other, _, _ = _barrier_path(A, b, Gt, G0, min(n, 12), start_fraction=1.0)
    split = [j for j in code if j <= len(other) and not _close(other[j - 1][0], path[j - 1][0], 1e-5)]
    assert all(not _close(code[j], other[j - 1][0]) for j in split)
    record(RESULT, LABEL, "the barrier phase is its recurrence, step by step", passed=True,
           instance=f"p={A.shape[0]} {its} steps, {n} compared, boundary-limited={bool(split)}, "
                    f"{'centred' if centred else 'no step'} at the end")


def _mu0(G0):
    return proj.BARRIER_MU0 * proj._sym_norm2(G0)


def _natural_path(A, b, Gt, Gam, c0, n_iter, c=None):
    """Newton on the natural map of the docstring, recomputed: the points
    after each step, the (iterations, converged) it returns, and the number
    of leading iterations decided by more than rounding."""
    p = A.shape[0]
    E = _basis(p)
    b_min = float(np.min(b))
    dn = _Decisions()
    path = []

    def stops(F, Y, cw, G):
        thr = proj.POLISH_STOP_ULPS * EPS * (np.linalg.norm(G) + np.linalg.norm(Y) + cw * np.sqrt(p))
        dn.near(float(np.linalg.norm(F)), thr, 0.75)  # ||F|| at rounding level: within 4x
        return float(np.linalg.norm(F)) <= thr

    at_tol = False
    for it in range(1, n_iter + 1):
        g_norm = proj._sym_norm2(Gam)
        cw = c if c is not None else (c0 if it == 1 else max(c0, g_norm))
        F, Y = _natural(A, b, Gt, Gam, cw)
        rn = float(np.linalg.norm(F))
        dn.near(cw, 0.5 * g_norm, 1e-9)
        if cw >= 0.5 * g_norm:
            done = stops(F, Y, cw, Gam)
        else:
            F_w, Y_w = _natural(A, b, Gt, Gam, g_norm)
            done = stops(F_w, Y_w, g_norm, Gam)
        if done:
            if at_tol:
                dn.end_iteration()
                return path, it - 1, True, dn.decided
            at_tol = True
        lam, U = np.linalg.eigh(Y)
        H = _H(A, b, Gt, Gam)
        J = _mat(lambda D: D - _dk(lam, U, D + cw * H(D)), E)
        dG = _from(np.linalg.solve(J, -_coords(F, E)), E)
        alpha, moved = 1.0, False
        while alpha >= proj.NEWTON_MIN_STEP:
            trial = Gam + alpha * dG
            lo = _gen_min(trial, A)
            dn.near(lo, -0.5 * b_min, 1e-9)
            if lo > -0.5 * b_min:
                r_t = float(np.linalg.norm(_natural(A, b, Gt, trial, cw)[0]))
                need = (1.0 - 1e-4 * alpha) * rn
                # ||F|| is computed to about eps (||Gamma|| + ||Y|| + c): a
                # comparison within 1e3 times that is rounding's to decide
                noise = 1e3 * EPS * (np.linalg.norm(trial) + np.linalg.norm(Y) + cw * np.sqrt(p))
                if not at_tol:  # (the extra step's search: either way the same return)
                    dn.near(r_t, need, 1e-6, noise)
                if r_t < need:
                    moved = True
                    break
            alpha *= 0.5
        dn.end_iteration()
        if not moved:
            return path, it, at_tol, dn.decided
        Gam = trial
        if not at_tol:  # the extra step's point is rounding's: not compared
            path.append(Gam)
    return path, n_iter, False, dn.decided


@given(duals(p_max=3, r_max=4), st.sampled_from(["start", "shrunk", "weighted", "far"]))
def test_newton_on_the_natural_map_is_its_recurrence_step_by_step(q, start):
    A, b, Gt = q
    p = A.shape[0]
    dual = proj._DualNewton(A, b, Gt)
    G0 = proj._dual_start(A, b, Gt, dual.sol0[2])
    c = None
    if start == "shrunk":  # a third of the start's multiplier: a longer path
        G0 = G0 / 3.0
    elif start == "far":  # far off: the line search may find no step at once
        G0 = 10.0 * G0 + float(np.linalg.norm(G0, 2)) * np.eye(p)
    elif start == "weighted":
        c = max(dual.c0, float(np.linalg.norm(G0, 2)))
    n_iter = 40
    Gam, sol, its, ok = dual.natural(G0, dual.minimizer(G0), n_iter, c=c)
    path, its_def, ok_def, decided = _natural_path(A, b, Gt, G0, dual.c0, n_iter, c=c)
    assert isinstance(ok, bool)
    if decided >= min(its_def + ok_def, n_iter):  # every decision clear: the same return
        assert (its, ok) == (its_def, ok_def), ((its, ok), (its_def, ok_def))
    n = min(decided, len(path))
    backtracked = 0
    for j in range(1, n + 1):
        Gj, _, its_j, ok_j = dual.natural(G0, dual.minimizer(G0), j, c=c)
        assert _close(Gj, path[j - 1], 1e-6), j
        # a run cut at j steps reports j, not converged, unless it stopped
        assert its_j == j and ok_j is False, (j, its_j, ok_j)
    # broken: a step without its line search (alpha = 1 always) is another
    # point wherever the search cut the step; the comparison above rejects it
    for j in range(1, n + 1):
        prev = G0 if j == 1 else path[j - 2]
        cw = c if c is not None else (dual.c0 if j == 1 else max(dual.c0, proj._sym_norm2(prev)))
        with mock.patch.object(proj, "NEWTON_MIN_STEP", 1.0):  # only alpha = 1 tried
            full, _, _, _ = _natural_path(A, b, Gt, prev, dual.c0, 1, c=cw)
        if not (full and _close(full[0], path[j - 1], 1e-9)):
            backtracked += 1
            assert not (full and _close(full[0], dual.natural(G0, dual.minimizer(G0), j, c=c)[0], 1e-6))
    if ok:
        F, _, _, _ = dual.natural_map(Gam, sol[2], max(dual.c0, float(np.linalg.norm(Gam, 2))))
        assert float(np.linalg.norm(F)) <= 1e3 * EPS * (1.0 + float(np.linalg.norm(Gam)))
    record(RESULT, LABEL, "Newton on the natural map is its recurrence, step by step", passed=True,
           instance=f"p={p} {start} {its} steps, {n} compared, {backtracked} cut, converged={ok}")


# ---------------------------------------------------------------- the start and the whole

def _start_by_docstring(A, b, Gt, N0, tol=1e-3):
    """Gamma_0 of _dual_start's docstring: per direction u_i of N0 N0^T
    outside the ball, Newton on its own secular equation from 0, all
    directions stopped together at the first step with |step| <= 1e-3
    gamma_i in every one (at most 30 steps)."""
    s2, U0 = np.linalg.eigh(N0 @ N0.T)
    gam = np.zeros(s2.size)
    out = np.flatnonzero(s2 > 1.0)
    for _ in range(30):
        steps = []
        for i in out:
            k = (U0[:, i] @ A @ U0[:, i]) * b
            n = (U0[:, i] @ Gt) / (k + gam[i])
            nn = float(np.sqrt(n @ n))
            steps.append(nn * nn * (nn - 1.0) / float(n @ (n / (k + gam[i]))))
        gam[out] += steps
        if all(abs(s) <= tol * gam[i] for s, i in zip(steps, out)):
            break
    return (U0 * gam) @ U0.T


@given(duals(p_max=4, r_max=5))
def test_the_dual_start_is_its_docstrings_secular_roots(q):
    A, b, Gt = q
    dual = proj._DualNewton(A, b, Gt)
    N0 = dual.sol0[2]
    G0 = proj._dual_start(A, b, Gt, N0)
    want = _start_by_docstring(A, b, Gt, N0)
    assert _close(G0, want, 1e-10), (G0, want)
    # each direction outside is (to 1e-3) on its sphere; inside: gamma = 0
    s2, U0 = np.linalg.eigh(N0 @ N0.T)
    for i in range(s2.size):
        gi = float(U0[:, i] @ G0 @ U0[:, i])
        if s2[i] <= 1.0:
            assert abs(gi) <= 1e-12 * max(float(np.linalg.norm(G0, 2)), 1e-300)
        else:
            k = (U0[:, i] @ A @ U0[:, i]) * b
            n = (U0[:, i] @ Gt) / (k + gi)
            assert gi > 0 and abs(float(np.sqrt(n @ n)) - 1.0) <= 2e-3
    # broken: the roots to rounding (no early stop: 30 steps) are another
    # point wherever the stop at 1e-3 came first, and the check rejects them
    tight = _start_by_docstring(A, b, Gt, N0, tol=0.0)
    early = not _close(tight, want, 1e-10)
    if early:
        assert not _close(G0, tight, 1e-10)
    record(RESULT, LABEL, "the dual start is its secular roots", passed=True,
           instance=f"p={A.shape[0]} outside={int(np.sum(s2 > 1.0))} stopped early={early}")


@given(duals(p_max=3, r_max=4), st.booleans(), st.booleans())
def test_the_dual_newton_composes_its_phases(q, diagonal, forced):
    """_dual_newton = Newton on the natural map from the dual start; if it
    does not converge, the barrier phase from barrier_start and Newton
    again with the weight max(c0, ||Gamma||_2); iterations added.  A
    diagonal B (the "gd" metric) is used as its own eigenbasis (no
    eigendecomposition); another B is diagonalized once."""
    A, b, Gt = q
    p, r = Gt.shape
    rng = np.random.default_rng(int(1e6 * b[0]) % 2**32)
    UB = np.eye(r) if diagonal else np.linalg.qr(rng.standard_normal((r, r)))[0]
    B = (UB * b) @ UB.T
    if not diagonal:
        B = 0.5 * (B + B.T)
        b, UB = proj._eigh(B)
    G = Gt @ UB.T
    calls = []
    real_eigh = proj._eigh
    def counted(*a, **k):
        calls.append(1)
        return real_eigh(*a, **k)

    with mock.patch.object(proj, "_eigh", side_effect=counted), \
            mock.patch.object(proj, "NATURAL_FIRST_ITER", 0 if forced else proj.NATURAL_FIRST_ITER):
        N, its, ok = proj._dual_newton(A, B, G, max_iter=proj.NEWTON_MAX_ITER)
        assert len(calls) == (0 if diagonal else 1)
        Gt_ = G @ UB
        dual = proj._DualNewton(A, b, Gt_)
        G0 = proj._dual_start(A, b, Gt_, dual.sol0[2])
        Gam, sol, its1, ok1 = dual.natural(G0, dual.minimizer(G0), proj.NATURAL_FIRST_ITER)
        if ok1:
            want, its_w, ok_w = sol[2] @ UB.T, its1, True
        else:
            Gb = dual.barrier_start(G0)
            Gb, solb, _, its_b = dual.barrier(Gb, dual.minimizer(Gb))
            Gn, soln, its_n, ok_n = dual.natural(Gb, solb, proj.NEWTON_MAX_ITER,
                                                 c=max(dual.c0, proj._sym_norm2(Gb)))
            want, its_w, ok_w = soln[2] @ UB.T, its1 + its_b + its_n, ok_n
    assert np.array_equal(N, want) and (its, ok) == (its_w, ok_w)
    # the transpose: more rows than columns is the same problem transposed
    if p < r:
        NT, itsT, okT = proj._dual_newton(B, A, G.T, max_iter=proj.NEWTON_MAX_ITER)
        assert _close(NT.T, N, 1e-8) and okT == ok
    record(RESULT, LABEL, "the dual Newton composes its phases", passed=True,
           instance=f"p={p} r={r} diagonal={diagonal} barrier={not ok1}")


@given(st.integers(1, 5), st.integers(0, 2**32 - 1), st.booleans())
def test_one_row_is_the_secular_equation(r, seed, transposed):
    """p = 1 (one row, or one column): the dual is the secular equation of a
    trust-region step, solved by _secular_newton in B's eigenbasis."""
    rng = np.random.default_rng(seed)
    a = float(rng.uniform(0.1, 10.0))
    X = rng.standard_normal((r, r))
    B = X @ X.T + 0.1 * np.eye(r)
    G = rng.standard_normal((1, r)) * float(rng.choice([0.1, 3.0, 30.0]))
    b, UB = proj._eigh(B) if r > 1 else (np.diagonal(B).copy(), np.eye(1))
    n, its_s, ok_s = proj._secular_newton(a * b, (G @ UB)[0], max_iter=proj.NEWTON_MAX_ITER)
    want = (n @ UB.T)[None, :]
    if transposed:
        N, its, ok = proj._dual_newton(B, np.array([[a]]), G.T, max_iter=proj.NEWTON_MAX_ITER)
        N = N.T
    else:
        N, its, ok = proj._dual_newton(np.array([[a]]), B, G, max_iter=proj.NEWTON_MAX_ITER)
    assert np.array_equal(N, want) and (its, ok) == (its_s, ok_s)
    record(RESULT, LABEL, "one row is the secular equation", passed=True,
           instance=f"r={r} transposed={transposed} {its} steps")
