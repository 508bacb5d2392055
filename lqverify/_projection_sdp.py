r"""The SDP casting of the projections onto ``Omega`` (private).

What a projection *means* -- the set ``Omega`` (``equ:def_Omega``), the
metrics of ``equ:def_proj_GD``, ``equ:def_proj_NG``, ``equ:def_proj_GN``,
the optimality check and the polish -- lives in :mod:`lqverify.projections`.
This module only casts the problem into cones and calls Clarabel through
cvxpy, as cvxpy keeps ``atoms/lambda_max.py`` apart from its
canonicalization.

The cast.  With ``Q - zeta I = V diag(q) V^T`` (eigenvalues ascending) the
constraint ``Q - L^T Rv L >= zeta I`` is, by a Schur complement
(``Rv^{-1} > 0``), the LMI

.. math::

    \Phi(L) = \begin{bmatrix} Q - \zeta I & L^T \\ L & R_v^{-1}\end{bmatrix}
    \succeq 0 .

It is imposed in the eigenbasis of ``Q - zeta I``: the orthogonal
congruence ``blkdiag(V, I)^T Phi(L) blkdiag(V, I)`` has ``diag(q)`` in its
top-left block and ``X = L V`` off the diagonal.  Eigenvalues ``q_i`` that
are zero (``zeta = lambda_min(Q)``) force the matching columns of ``X`` to
vanish, so the caller passes only the columns ``V1`` of the non-zero ones
and the variable is ``X = L V1`` of shape ``(m2, r)``; this keeps a strictly
feasible point (``X = 0``), which the interior-point method needs.  The
objective ``tr(M (L - L~) S (L - L~)^T) = ||M^{1/2} (L - L~) S^{1/2}||_F^2``
is a sum of squares of the affine map
``vec(X) -> (S^{1/2} V1 kron M^{1/2}) vec(X) - vec(M^{1/2} L~ S^{1/2})``
(column-major ``vec``), divided by ``scale`` so that the solver's relative
tolerances refer to a quantity of order one.

The problem is built once per shape ``(m2, d, r)`` with cvxpy
``Parameter`` objects (it is DPP), so repeated solves skip
canonicalization.  The cache is not thread safe.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass
from functools import lru_cache

import clarabel
import cvxpy as cp
import numpy as np

__all__ = [
    "SDPSolution",
    "CLARABEL_SETTINGS",
    "FALLBACK_SETTINGS",
    "SOLVER_NAME",
    "OPTIMAL",
    "solve_projection_sdp",
]

#: The only status accepted as solved (cvxpy's; ``optimal_inaccurate`` is not).
OPTIMAL = cp.OPTIMAL

#: Clarabel settings (names of ``clarabel.DefaultSettings``).  The solver
#: only has to land near the projection -- the polish in
#: :mod:`lqverify.projections` takes it to rounding level -- but it must
#: land reliably: at 1e-12 Clarabel stops with ``AlmostSolved``
#: (cvxpy ``optimal_inaccurate``) on small well-posed instances, at 1e-9 it
#: reports ``Solved`` with ``L`` accurate to about 1e-6.  Chordal
#: decomposition is off: the LMI in the eigenbasis has an arrow sparsity
#: pattern, which Clarabel splits into ``r`` small cones, and the split
#: problem ended ``AlmostSolved`` in about a quarter of random instances
#: (none without it, in 360 instances with condition numbers up to 100).
CLARABEL_SETTINGS = {
    "tol_gap_abs": 1e-9,
    "tol_gap_rel": 1e-9,
    "tol_feas": 1e-9,
    "tol_ktratio": 1e-7,
    "max_iter": 200,
    "chordal_decomposition_enable": False,
}

#: Changes to :data:`CLARABEL_SETTINGS` tried in turn when a solve does not
#: end ``Solved``.  At 1e-9 Clarabel ends ``AlmostSolved`` in about 1 of
#: 2500 random instances (a step at the end loses primal feasibility);
#: each of these changes alone solved the instances seen.  A solve that is
#: not optimal is discarded, never used.
FALLBACK_SETTINGS = (
    {"tol_gap_abs": 1e-8, "tol_gap_rel": 1e-8, "tol_feas": 1e-8},  # Clarabel's defaults
    {"equilibrate_enable": False},
    {"max_step_fraction": 0.95},
)

#: ``"CLARABEL <version>"``, reported with each result.
SOLVER_NAME = f"CLARABEL {clarabel.__version__}"


@dataclass(frozen=True, eq=False)
class SDPSolution:
    """What the SDP solve returns, before any checking.

    Attributes
    ----------
    L : ndarray, shape (m2, d), or None
        The primal solution ``X V1^T`` (``None`` unless the status is optimal).
    Z : ndarray, shape (d + m2, d + m2), or None
        The multiplier of ``Phi(L) >= 0`` in the original coordinates and
        the unscaled objective, ``blkdiag(V1, I) Z_r blkdiag(V1, I)^T``
        (``None`` unless the status is optimal).
    status : str
        The cvxpy status of the last attempt (``cp.OPTIMAL`` is
        ``"optimal"``).
    solver : str
        The solver and its version, :data:`SOLVER_NAME`.
    solve_time : float
        Wall-clock seconds of the cvxpy calls, all attempts together.
    attempts : tuple of str
        The status of each attempt (see :data:`FALLBACK_SETTINGS`).
    """

    L: np.ndarray | None
    Z: np.ndarray | None
    status: str
    solver: str
    solve_time: float
    attempts: tuple[str, ...] = ()


@lru_cache(maxsize=32)
def _cached_problem(m2: int, d: int, r: int):
    """The parametrized problem for one shape (see the module docstring)."""
    X = cp.Variable((m2, r))
    q = cp.Parameter(r, nonneg=True)
    Rv_inv = cp.Parameter((m2, m2), symmetric=True)
    K = cp.Parameter((m2 * d, m2 * r))
    c = cp.Parameter(m2 * d)
    lmi = cp.bmat([[cp.diag(q), X.T], [X, Rv_inv]]) >> 0
    objective = cp.Minimize(cp.sum_squares(K @ cp.vec(X, order="F") - c))
    problem = cp.Problem(objective, [lmi])
    return problem, X, lmi, {"q": q, "Rv_inv": Rv_inv, "K": K, "c": c}


def solve_projection_sdp(
    q: np.ndarray,
    V1: np.ndarray,
    Rv_inv: np.ndarray,
    M_half: np.ndarray,
    S_half: np.ndarray,
    L_tilde: np.ndarray,
    *,
    scale: float,
) -> SDPSolution:
    r"""Solve ``min ||M^{1/2} (L - L~) S^{1/2}||_F^2 / scale`` s.t. ``Phi(L) >= 0``.

    Parameters
    ----------
    q : ndarray, shape (r,)
        The positive eigenvalues of ``Q - zeta I``.
    V1 : ndarray, shape (d, r)
        Their orthonormal eigenvectors; ``L`` is restricted to
        ``L = X V1^T``.
    Rv_inv : ndarray, shape (m2, m2)
        ``Rv^{-1}``, symmetric positive definite.
    M_half : ndarray, shape (m2, m2)
        ``M^{1/2}`` of the metric (``I`` or ``W^{1/2}``).
    S_half : ndarray, shape (d, d)
        ``S^{1/2}`` of the metric (``I`` or ``Sigma^{1/2}``).
    L_tilde : ndarray, shape (m2, d)
        The point projected.
    scale : float
        Positive normalisation of the objective.

    Returns
    -------
    SDPSolution
        The first optimal solve, trying :data:`CLARABEL_SETTINGS` and then
        each of :data:`FALLBACK_SETTINGS`; if none is optimal, the last
        attempt.  Whether the status is acceptable is decided by the caller.
    """
    m2, d = L_tilde.shape
    r = q.shape[0]
    problem, X, lmi, par = _cached_problem(m2, d, r)
    root = np.sqrt(scale)
    par["q"].value = np.array(q, dtype=float)
    par["Rv_inv"].value = (Rv_inv + Rv_inv.T) / 2.0
    par["K"].value = np.kron(S_half @ V1, M_half) / root
    par["c"].value = (M_half @ L_tilde @ S_half).ravel(order="F") / root
    attempts: list[str] = []
    start = time.perf_counter()
    for change in ({}, *FALLBACK_SETTINGS):
        try:
            with warnings.catch_warnings():
                # cvxpy warns on an inaccurate solution; the caller turns
                # the status into an exception instead, and nothing is printed.
                warnings.simplefilter("ignore")
                problem.solve(solver=cp.CLARABEL, warm_start=False,
                              **{**CLARABEL_SETTINGS, **change})
            status = str(problem.status)
        except cp.SolverError as exc:
            status = f"{cp.SOLVER_ERROR} ({exc})"
        attempts.append(status)
        if status == OPTIMAL:
            break
    elapsed = time.perf_counter() - start
    if status != OPTIMAL or X.value is None or lmi.dual_value is None:
        # Nothing from a solve that is not optimal is passed on.
        return SDPSolution(None, None, status, SOLVER_NAME, elapsed, tuple(attempts))
    L = np.asarray(X.value) @ V1.T
    G = np.zeros((d + m2, r + m2))
    G[:d, :r] = V1
    G[d:, r:] = np.eye(m2)
    Zr = np.asarray(lmi.dual_value)
    Z = scale * (G @ ((Zr + Zr.T) / 2.0) @ G.T)
    return SDPSolution(L, (Z + Z.T) / 2.0, status, SOLVER_NAME, elapsed, tuple(attempts))
