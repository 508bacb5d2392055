"""Benchmark: the vectorized rollouts of the model-free algorithms against a
per-trajectory Python loop (issue 9, item 4).

``lqverify.algorithms.model_free._rollout`` simulates ``N`` trajectories of
``x_{t+1} = (A - B K_n - C L_n) x_t`` and returns each trajectory's cost
``sum_t x_t^T (Q + K_n^T Ru K_n - L_n^T Rv L_n) x_t`` (and the ``x x^T``
sums).  The gains are those of a two-point gradient estimate at the Nash
pair, as ``estimate_gradient_K`` builds them: ``K_n = K* +- U_i`` with
``||U_i||_F = r`` per trajectory (shape ``(N, m1, d)``) and the shared
``L*`` (shape ``(m2, d)``), ``N = 2 * 200`` (its default ``n_samples``)
and ``horizon = 100`` (the module's default).

The reference is a per-trajectory Python loop producing the same outputs:
for each trajectory, ``for t in range(horizon): cost += x @ Q_n @ x;
S += outer(x, x); x = A_cl_n @ x``.  Both are timed on the same inputs by
:func:`_harness.time_pair`; the costs and ``S`` must agree to 1e-10
relative (``residual``: the larger of the two largest relative
differences; they sum the same terms in a different order).

The loop without ``S`` (costs only, a third less work than the rollout
does) is timed too and its ratio reported in the notes: the first run of
this benchmark used it as the reference, and at ``d = 30`` the rollout is
about 25x faster than it, not 50x.  Against it the floor is the BLAS work
itself: per step, ``(d, d + m) @ (d + m, N)`` for the dynamics and the
rank-``N`` update of ``S``, about 1.1e8 flops at ``d = 30``, which
OpenBLAS does at 10-30 GFlop/s on one core for these shapes (measured:
dynamics 2.6 ms, ``S`` 4 ms, the per-trajectory inputs 2 ms).

Run on its own:  .venv/bin/python benchmarks/bench_rollouts.py [--quick]
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _harness import Row, time_pair  # noqa: E402

from lqverify.algorithms.model_free import _draw_x0, _rollout, _sphere  # noqa: E402
from lqverify.generators import random_game  # noqa: E402

DIMS = (3, 10, 30)
M1 = M2 = 2
HORIZON = 100
#: ``2 * n_samples`` trajectories of a two-point estimate with the default
#: ``n_samples = 200`` of ``estimate_gradient_K``.
N = 400
RADIUS = 0.05
SPEEDUP = 50
#: Relative agreement of the costs: both add the same 100 stage costs
#: ``x^T Q_n x`` (``Q_n`` positive definite near the Nash pair, whose
#: ``Q - L*^T Rv L*`` is) in a different order and association, so they
#: differ by a few ulps of the sum (measured: 2e-15).
RESIDUAL_TOL = 1e-10


def reference_rollout(game, K: np.ndarray, L: np.ndarray, x0: np.ndarray, horizon: int,
                      *, with_S: bool = True) -> tuple[np.ndarray, np.ndarray | None]:
    """Per-trajectory Python loop: the costs and (``with_S``) the
    ``sum x x^T`` that ``_rollout`` returns (one group); ``with_S=False`` is
    the costs-only loop."""
    costs = np.empty(x0.shape[0])
    S = np.zeros((game.d, game.d)) if with_S else None
    for n in range(x0.shape[0]):
        K_n = K[n] if K.ndim == 3 else K
        L_n = L[n] if L.ndim == 3 else L
        A_cl = game.A - game.B @ K_n - game.C @ L_n
        Q_n = game.Q + K_n.T @ game.Ru @ K_n - L_n.T @ game.Rv @ L_n
        x, c = x0[n], 0.0
        for _ in range(horizon):
            c += x @ Q_n @ x
            if with_S:
                S += np.outer(x, x)
            x = A_cl @ x
        costs[n] = c
    return costs, S


def two_point_gains(game, sol, N: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """``K* +- U_i`` per trajectory and the shared ``L*``, as
    ``_estimate_K_batch`` passes them for one pair."""
    U = _sphere(rng, (N // 2, M1, game.d), RADIUS)
    return np.concatenate([sol.K + U, sol.K - U]), sol.L


def run(*, quick: bool = False) -> list[Row]:
    """One row per ``d`` in :data:`DIMS`: ``_rollout`` vs the Python loop.

    ``quick`` keeps the sizes and times one round instead of five (a few
    seconds in all instead of about ten): with fewer trajectories the ratio
    would measure the fixed cost of a vectorized step, not the typical case.
    """
    repeat = 1 if quick else 5
    rows = []
    for d in DIMS:
        game, sol = random_game(d, d=d, m1=M1, m2=M2)
        rng = np.random.default_rng(d)
        K, L = two_point_gains(game, sol, N, rng)
        x0 = _draw_x0(game, rng, (N,))
        t_lq, t_ref, (costs, S), (ref, S_ref) = time_pair(
            lambda: _rollout(game, K, L, x0, HORIZON),
            lambda: reference_rollout(game, K, L, x0, HORIZON),
            repeat=repeat,
        )
        t_lq2, t_costs, _, ref_costs = time_pair(
            lambda: _rollout(game, K, L, x0, HORIZON),
            lambda: reference_rollout(game, K, L, x0, HORIZON, with_S=False)[0],
            repeat=repeat,
        )
        residual = max(float(np.max(np.abs(costs - ref) / np.abs(ref))),
                       float(np.max(np.abs(S[0] - S_ref)) / np.max(np.abs(S_ref))),
                       float(np.max(np.abs(costs - ref_costs) / np.abs(ref_costs))))
        ratio = t_lq / t_ref
        costs_only = min(t_lq, t_lq2) / t_costs
        rows.append(Row(
            benchmark="rollouts",
            case=f"d={d}, N={N}, horizon={HORIZON}",
            lqverify_s=t_lq,
            reference="per-trajectory Python loop (costs and sum x x^T)",
            reference_s=t_ref,
            target=f"ratio <= 1/{SPEEDUP}",
            passed=bool(ratio <= 1.0 / SPEEDUP and residual <= RESIDUAL_TOL),
            residual=residual,
            notes=(f"{1.0 / ratio:.0f}x faster; {1.0 / costs_only:.0f}x faster than a "
                   f"costs-only loop ({t_costs * 1e3:.0f} ms); K (N, {M1}, d) per trajectory, "
                   f"L ({M2}, d) shared (a two-point estimate at the Nash pair); passed also "
                   f"needs costs and S to agree to {RESIDUAL_TOL:g} relative"),
            extra={"d": d, "N": N, "horizon": HORIZON, "m1": M1, "m2": M2,
                   "speedup": 1.0 / ratio, "costs_only_reference_s": t_costs,
                   "speedup_vs_costs_only": 1.0 / costs_only},
        ))
    return rows


if __name__ == "__main__":
    for row in run(quick="--quick" in sys.argv[1:]):
        print(f"{row.case:<28} lqverify {row.lqverify_s * 1e3:8.2f} ms  reference "
              f"{row.reference_s * 1e3:8.1f} ms  ratio 1/{1.0 / row.ratio:5.1f}  costs-only 1/"
              f"{row.extra['speedup_vs_costs_only']:5.1f}  "
              f"residual {row.residual:.1e}  {'pass' if row.passed else 'FAIL'}", flush=True)
