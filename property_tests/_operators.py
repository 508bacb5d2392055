"""Operators shared by the tests of Lemmas 13, 16, 17 and 18.

``T_L*(X) = sum_t A_cl^t X (A_cl^t)^T`` (Lemma 16) and its norm, and the
difference ``F_{L'}* - F_L*`` of two congruences ``F(X) = A X A^T`` (Lemma 17)
with its norm computed from below; points of ``Omega`` for pairs ``L != L'``.
Each test module's docstring says how it uses them.
"""

import numpy as np
import scipy.optimize

from lqverify.riccati import solve_stein

__all__ = ["n2", "T_apply", "T_norm", "F_diff_apply", "F_diff_norm", "F_diff_lower",
           "boundary_point", "distinct_second_member"]


def n2(M):
    return float(np.linalg.norm(M, 2))


def T_apply(A_cl, X):
    """``T(X) = sum_t A_cl^t X (A_cl^t)^T``: the solution of ``Y = A_cl Y A_cl^T + X``."""
    return solve_stein(A_cl, (X + X.T) / 2.0)


def T_norm(A_cl):
    """The induced spectral norm of ``T``: ``||T(I)||_2`` (``T`` is a positive map)."""
    return n2(T_apply(A_cl, np.eye(A_cl.shape[0])))


def F_diff_apply(Dm, S, X):
    """``A1 X A1^T - A2 X A2^T = (Dm X S^T + S X Dm^T) / 2`` with ``Dm = A1 - A2``,
    ``S = A1 + A2`` (no cancellation when ``A1`` and ``A2`` are close)."""
    return (Dm @ X @ S.T + S @ X @ Dm.T) / 2.0


def _h_grad(u, Dm, S):
    # h(u) = |Dm^T u|^2 |S^T u|^2 / |u|^4  (= (|a|^2 + |b|^2)^2 - 4 (a.b)^2 at unit u,
    # a = A1^T u, b = A2^T u) and its gradient.
    e, f = Dm.T @ u, S.T @ u
    n, p, q = float(u @ u), float(e @ e), float(f @ f)
    h = p * q / n**2
    g = 2.0 * ((Dm @ e) * q + p * (S @ f)) / n**2 - 4.0 * h * u / n
    return h, g


def F_diff_norm(A1, A2, *, diff=None, starts=8, seed=0):
    """``sup_{X sym, ||X||_2 <= 1} ||A1 X A1^T - A2 X A2^T||_2`` (from below) and ``X*``.

    Maximizes ``|(A1 - A2)^T u| |(A1 + A2)^T u|`` (which equals
    ``sqrt((|a|^2 + |b|^2)^2 - 4 (a.b)^2)``) over unit ``u`` by BFGS with the
    analytic gradient, on ``Dm / ||Dm||`` and ``S / ||S||`` (so that the
    stopping rule does not depend on the scale of ``Dm = A1 - A2``,
    ``S = A1 + A2``), from the eigenvectors of ``Dm Dm^T``, ``S S^T`` and
    ``starts`` random directions (a fixed ``seed``: the same matrices give
    the same answer).  ``diff``, if given, is ``A1 - A2`` computed without
    cancellation by the caller.  Returns ``(value, X*)`` with
    ``X* = sign(a a^T - b b^T)`` at the best ``u``, which attains the value;
    ``value`` is the objective at that ``u``, so a lower bound of the norm.
    """
    d = A1.shape[0]
    Dm = A1 - A2 if diff is None else diff
    S = A1 + A2
    cD, cS = n2(Dm), n2(S)
    if cD == 0.0 or cS == 0.0:
        return 0.0, np.eye(d)
    Dn, Sn = Dm / cD, S / cS
    rng = np.random.default_rng(seed)
    cands = [np.linalg.eigh(M)[1].T for M in (Dn @ Dn.T, Sn @ Sn.T)]
    cands = list(np.vstack(cands)) + list(rng.standard_normal((starts, d)))
    best, best_u = -1.0, np.ones(d) / np.sqrt(d)
    for u0 in cands:
        if d == 1:
            u = np.ones(1)
        else:
            res = scipy.optimize.minimize(lambda u: tuple(-t for t in _h_grad(u, Dn, Sn)), u0,
                                          jac=True, method="BFGS", options={"gtol": 1e-10})
            u = res.x if np.all(np.isfinite(res.x)) and np.any(res.x) else u0
        val = _h_grad(u, Dn, Sn)[0]
        if val > best:
            best, best_u = val, u / np.linalg.norm(u)
    e, s_ = Dm.T @ best_u, S.T @ best_u
    w, U = np.linalg.eigh((np.outer(e, s_) + np.outer(s_, e)) / 2.0)   # a a^T - b b^T
    X = (U * np.sign(w)) @ U.T
    return float(np.sqrt(max(best, 0.0)) * cD * cS), X


def F_diff_lower(A1, A2, *, diff=None):
    """``(max(value, attained), value, attained)``: :func:`F_diff_norm`'s value and
    ``||(F_1 - F_2)(X*)||_2`` at its feasible ``X*``, both lower bounds of the norm."""
    Dm = A1 - A2 if diff is None else diff
    value, X = F_diff_norm(A1, A2, diff=Dm)
    attained = n2(F_diff_apply(Dm, A1 + A2, X))
    return max(value, attained), value, attained


def boundary_point(game, zeta, G):
    """The point of ``Omega``'s boundary along ``G`` (``omega_members`` with ``u = 1``)."""
    S = game.Q - zeta * np.eye(game.d)
    n = n2(np.linalg.cholesky(game.Rv).T @ G @ np.linalg.inv(np.linalg.cholesky(S).T))
    return G / n


def distinct_second_member(game, zeta, L, L1):
    """``L1``, or if it equals ``L`` a boundary point of ``Omega`` different from ``L``."""
    if not np.array_equal(L1, L):
        return L1
    L1 = boundary_point(game, zeta, np.ones_like(L))
    return -L1 if np.array_equal(L1, L) else L1
