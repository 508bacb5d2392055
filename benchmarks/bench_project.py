"""Benchmark: ``lqverify.projections.project`` against a plain cvxpy + Clarabel
SDP of the same projection (issue 9).

The projection ``P(L~) = argmin_{Q - L^T Rv L >= zeta I} tr(M (L - L~) S (L - L~)^T)``
with ``(M, S) = (I, I)`` (``"gd"``), ``(I, Sigma)`` (``"ng"``), ``(W, Sigma)``
(``"gn"``), for ``m2 x d = 1 x 3`` and ``10 x 60``.  The data are those the
projected nested-gradient methods project: a game from
:func:`lqverify.generators.random_game` (Assumption 1 holds), ``zeta`` from
:func:`lqverify.projections.default_zeta`, ``Sigma = Sigma_{K(L*),L*}`` and
``W = W_{L*}`` from :func:`lqverify.riccati.solve_inner`, and the point
``L~ = L* + 3 D / sqrt(lambda)`` with ``D`` Gaussian and ``D / sqrt(lambda)``
on the boundary of ``Omega`` (so ``L~`` is outside, the constraint active).

The reference is the SDP as one would write it in cvxpy without lqverify:
the Schur-complement LMI ``[[Q - zeta I, X^T], [X, Rv^{-1}]] >> 0``, the
objective ``sum_squares(M^{1/2} (X - L~) S^{1/2}) / f(0)``, a new problem
built and solved by Clarabel (default settings) on each call.  Both are
timed warm on the same inputs by :func:`_harness.time_pair` (one warm-up
call each, then interleaved rounds, best of each).

The targets are absolute (the issue states them): at most 2 ms warm for
``1 x 3`` and 50 ms for ``10 x 60``; ``passed`` also needs the KKT residual
of ``project``'s certificate (``residual``) at most 1e-11.  ``extra``
records which path produced the result (``"newton"``: the certified dual
Newton, no SDP), its iterations and relative duality gap, and the relative
difference to the reference's solution (the reference is an interior-point
point, accurate to about 1e-6, so that difference measures the reference).

Run on its own:  .venv/bin/python benchmarks/bench_project.py [--quick]
(with one BLAS thread, as ``benchmarks/run.py`` runs it).
"""

from __future__ import annotations

import sys
from pathlib import Path

import cvxpy as cp
import numpy as np
import scipy.linalg

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _harness import Row, time_pair  # noqa: E402

from lqverify.generators import random_game  # noqa: E402
from lqverify.projections import KINDS, default_zeta, in_omega, project  # noqa: E402
from lqverify.riccati import solve_inner  # noqa: E402

#: ``(m2, d)`` and the warm-time target in seconds for each (issue 9).
CASES = (((1, 3), 2e-3), ((10, 60), 50e-3))
#: ``project``'s certificate must have a KKT residual at most this.
KKT_TOL = 1e-11
#: The seed of the game, the direction ``D`` and nothing else.
SEED = 0


def projection_data(m2: int, d: int, seed: int = SEED):
    """``(game, zeta, Sigma, W, L_tilde)`` of an active projection (see the
    module docstring)."""
    game, sol = random_game(seed, d=d, m1=max(1, m2 // 2), m2=m2)
    zeta = default_zeta(game, solution=sol)
    inner = solve_inner(game, sol.L)
    D = np.random.default_rng(seed).standard_normal((m2, d))
    lam = scipy.linalg.eigh(D.T @ game.Rv @ D, game.Q - zeta * np.eye(d), eigvals_only=True)[-1]
    L_tilde = sol.L + 3.0 / np.sqrt(lam) * D
    assert not in_omega(game, L_tilde, zeta)
    return game, zeta, inner.Sigma, inner.W, L_tilde


def metric(kind: str, Sigma: np.ndarray, W: np.ndarray, m2: int, d: int):
    """``(M, S)`` of ``kind``."""
    return {"gd": (np.eye(m2), np.eye(d)), "ng": (np.eye(m2), Sigma), "gn": (W, Sigma)}[kind]


def reference_sdp(game, zeta: float, M: np.ndarray, S: np.ndarray,
                  L_tilde: np.ndarray) -> np.ndarray:
    """The projection as a plain cvxpy problem, solved by Clarabel."""
    m2, d = L_tilde.shape
    M_half = np.real(scipy.linalg.sqrtm(M))
    S_half = np.real(scipy.linalg.sqrtm(S))
    Qz = game.Q - zeta * np.eye(d)
    Rv_inv = np.linalg.inv(game.Rv)
    X = cp.Variable((m2, d))
    f0 = float(np.sum((M_half @ L_tilde @ S_half) ** 2))
    lmi = cp.bmat([[(Qz + Qz.T) / 2, X.T], [X, (Rv_inv + Rv_inv.T) / 2]]) >> 0
    problem = cp.Problem(cp.Minimize(cp.sum_squares(M_half @ (X - L_tilde) @ S_half) / f0), [lmi])
    problem.solve(solver=cp.CLARABEL)
    if problem.status != cp.OPTIMAL:
        raise RuntimeError(f"reference SDP: status {problem.status}")
    return np.asarray(X.value)


def run(*, quick: bool = False) -> list[Row]:
    """One row per kind and size: warm ``project`` vs the plain SDP.

    ``quick`` times one round after the warm-up instead of 50 (``1 x 3``:
    a millisecond target needs many rounds for its best to be free of the
    machine's noise) or 3 (``10 x 60``, where one reference solve takes
    seconds).
    """
    rows = []
    for (m2, d), target in CASES:
        game, zeta, Sigma, W, L_tilde = projection_data(m2, d)
        repeat = 1 if quick else (50 if m2 * d < 100 else 3)
        for kind in KINDS:
            M, S = metric(kind, Sigma, W, m2, d)
            t_lq, t_ref, res, X_ref = time_pair(
                lambda: project(game, L_tilde, zeta=zeta, kind=kind, Sigma=Sigma, W=W),
                lambda: reference_sdp(game, zeta, M, S, L_tilde),
                repeat=repeat,
            )
            ratio = t_lq / t_ref
            rows.append(Row(
                benchmark="project",
                case=f"{kind} {m2}x{d}",
                lqverify_s=t_lq,
                reference="cvxpy+Clarabel SDP",
                reference_s=t_ref,
                target=f"<= {target * 1e3:g} ms warm",
                passed=bool(t_lq <= target and res.kkt_residual <= KKT_TOL and res.converged),
                residual=res.kkt_residual,
                notes=(f"path {res.method!r} ({res.polish_iterations} iterations), relative gap "
                       f"{res.relative_gap:.1e}; {1.0 / ratio:.0f}x faster than the reference; "
                       f"passed also needs the KKT residual <= {KKT_TOL:g}"),
                extra={"m2": m2, "d": d, "kind": kind, "method": res.method,
                       "iterations": res.polish_iterations, "relative_gap": res.relative_gap,
                       "converged": res.converged,
                       "reference_L_rel_diff": float(np.linalg.norm(res.L - X_ref)
                                                     / np.linalg.norm(X_ref))},
            ))
    return rows


if __name__ == "__main__":
    from threadpoolctl import threadpool_limits

    with threadpool_limits(1, user_api="blas"):
        for row in run(quick="--quick" in sys.argv[1:]):
            print(f"{row.case:<10} lqverify {row.lqverify_s * 1e3:8.2f} ms  reference "
                  f"{row.reference_s * 1e3:9.1f} ms  target {row.target:<15} KKT "
                  f"{row.residual:.1e}  {row.extra['method']:<10} "
                  f"{'pass' if row.passed else 'FAIL'}", flush=True)
