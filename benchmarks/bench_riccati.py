"""Riccati benchmarks: the GARE, the best response K(L), nested Gauss-Newton,
scipy's DAREX cases, and ``lqverify solve`` on a loaded machine.

Each timing is lqverify against scipy's ``solve_discrete_are`` on the same
matrices in this process (:func:`_harness.time_pair`); python-control's
``dare`` is timed on the GARE too, for information.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np
import scipy.linalg

from lqverify import ZeroSumLQGame, save_game, solve_gare
from lqverify._darex import CASES
from lqverify.algorithms import nested_gradient
from lqverify.riccati import best_response_K, dare_residual, solve_dare

try:  # the package is a dependency; its import is kept optional for the runner
    import control
except ImportError:  # pragma: no cover
    control = None

from _harness import Row, best_time, time_pair

__all__ = ["run", "user_scale_game"]


def user_scale_game(d: int, seed: int = 0) -> ZeroSumLQGame:
    """The issue's random games: ``A`` Gaussian scaled to ``rho = 0.9``,
    ``m1 = d/10``, ``m2 = d/20`` (at least 1), ``Q = I``, ``Ru = I``,
    ``Rv = 100 I``, ``B``, ``C`` Gaussian with variance ``1/d``; ``C`` is
    halved until Assumption 1 (i) holds."""
    rng = np.random.default_rng(seed)
    m1, m2 = max(1, d // 10), max(1, d // 20)
    A = rng.standard_normal((d, d))
    A *= 0.9 / np.max(np.abs(np.linalg.eigvals(A)))
    B = rng.standard_normal((d, m1)) / np.sqrt(d)
    C = rng.standard_normal((d, m2)) / np.sqrt(d)
    for _ in range(30):
        game = ZeroSumLQGame(A=A, B=B, C=C, Q=np.eye(d), Ru=np.eye(m1), Rv=100 * np.eye(m2),
                             name=f"user-scale d={d}")
        try:
            if solve_gare(game).status == "solved":
                return game
        except ArithmeticError:
            pass
        C = C / 2
    raise RuntimeError("no game with a value")  # pragma: no cover


def _stacked(game: ZeroSumLQGame):
    G = np.hstack([game.B, game.C])
    R = scipy.linalg.block_diag(game.Ru, -game.Rv)
    return G, R


def _scipy_dare(A, B, Q, R):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return scipy.linalg.solve_discrete_are(A, B, Q, R)


def gare_rows(quick: bool) -> list[Row]:
    rows = []
    targets = {3: 1.0, 30: None, 100: 1 / 5, 400: 1 / 10}
    for d, target in targets.items():
        if quick and d > 100:
            continue
        game = user_scale_game(d)
        G, R = _stacked(game)
        repeat = 20 if d <= 30 else (5 if d <= 100 else 2)
        t_lq, t_sp, sol, P_sp = time_pair(lambda: solve_gare(game),
                                          lambda: _scipy_dare(game.A, G, game.Q, R),
                                          repeat=repeat, min_time=0.5 if d <= 30 else 0.0)
        res_sp = dare_residual(game.A, G, game.Q, R, P_sp)
        diff = float(np.linalg.norm(sol.P - P_sp) / np.linalg.norm(P_sp))
        ok = sol.riccati_residual <= 1e-12 and (res_sp > 1e-13 or diff <= 1e-10)
        extra = {"method": sol.method, "scipy_residual": res_sp, "P_rel_diff": diff}
        notes = f"method {sol.method}; scipy residual {res_sp:.1e}; ||P - P_scipy||/||P|| = {diff:.1e}"
        if control is not None:
            t_ct, _ = best_time(lambda: control.dare(game.A, G, game.Q, R), repeat=repeat)
            extra["control_dare_s"] = t_ct
            notes += f"; control.dare {t_ct * 1e3:.3g} ms (lqverify/control = {t_lq / t_ct:.2f})"
        ratio = t_lq / t_sp
        rows.append(Row("solve_gare", f"d={d}, m1={game.m1}, m2={game.m2}", t_lq,
                        "scipy solve_discrete_are", t_sp,
                        "ratio <= %.2g" % target if target else "(no target)",
                        ok and (target is None or ratio <= target), sol.riccati_residual,
                        notes, extra))
    return rows


def best_response_rows(quick: bool) -> list[Row]:
    d = 100 if quick else 200
    game = user_scale_game(d)
    L = 0.5 * solve_gare(game).L
    A_L = game.A - game.C @ L
    Q_L = game.Q - L.T @ game.Rv @ L
    t_lq, t_sp, br, P_sp = time_pair(lambda: best_response_K(game, L),
                                     lambda: _scipy_dare(A_L, game.B, Q_L, game.Ru), repeat=3)
    diff = float(np.linalg.norm(br.P - P_sp) / np.linalg.norm(P_sp))
    ratio = t_lq / t_sp
    return [Row("best_response_K", f"d={d}, L = L*/2", t_lq, "scipy solve_discrete_are (same LQR)",
                t_sp, "ratio <= 0.2", ratio <= 0.2 and br.residual <= 1e-12, br.residual,
                f"method {br.method}; ||P - P_scipy||/||P|| = {diff:.1e}", {"method": br.method})]


def nested_rows(quick: bool) -> list[Row]:
    d = 100
    game = user_scale_game(d)
    G, R = _stacked(game)
    L0 = np.zeros((game.m2, d))

    def run():
        return nested_gradient(game, update="gn", inner="exact", tol=1e-10, L0=L0)

    t_lq, t_sp, out, _ = time_pair(run, lambda: _scipy_dare(game.A, G, game.Q, R), repeat=3)
    ratio = t_lq / t_sp
    ok = out.status == "converged"
    return [Row("nested GN (exact inner)", f"d={d}, tol=1e-10, L0=0, incl. the exact solution",
                t_lq, "one scipy solve_discrete_are of the GARE", t_sp, "ratio <= 3",
                ok and ratio <= 3, None, f"{out.status} in {out.iterations} iterations")]


def _disturbed(q, r, a, b):
    """C with C^T P C = 0.01 for the LQR's P (a small disturbance input)."""
    P = solve_dare(a, b, q, r).P
    c = np.ones((a.shape[0], 1))
    return c * (0.1 / np.sqrt((c.T @ P @ c).item()))


def darex_rows(quick: bool) -> list[Row]:
    rows = []
    for name, a, b, q, r, scipy_tol in CASES:
        a, b, q, r = (np.asarray(x, dtype=float) for x in (a, b, q, r))
        try:  # a game only when the game's validator accepts Q and R as positive definite
            ZeroSumLQGame(A=a, B=b, C=np.zeros((a.shape[0], 1)), Q=q, Ru=r, Rv=np.eye(1))
            as_game = True
        except ValueError:
            as_game = False
        variants = []
        if as_game:
            zero = np.zeros((a.shape[0], 1))
            variants = [("game, C = 0", zero), ("game, small C", _disturbed(q, r, a, b))]
        else:
            variants = [("DARE layer (Q or R not positive definite: not a game)", None)]
        for label, C in variants:
            if C is not None:
                game = ZeroSumLQGame(A=a, B=b, C=C, Q=q, Ru=r, Rv=np.eye(1), name=name)
                G, R = _stacked(game)
                f_lq = lambda: solve_gare(game)  # noqa: E731
                f_sp = lambda: _scipy_dare(a, G, q, R)  # noqa: E731
            else:
                G, R = b, r
                f_lq = lambda: solve_dare(a, b, q, r)  # noqa: E731
                f_sp = lambda: _scipy_dare(a, b, q, r)  # noqa: E731
            try:
                t_lq, t_sp, sol, P_sp = time_pair(f_lq, f_sp, repeat=3)
            except ArithmeticError as exc:
                rows.append(Row("darex", f"{name} ({label})", float("nan"), "scipy", None,
                                "residual <= 1e-12", False, None, f"refused: {exc}"))
                continue
            res = sol.riccati_residual if C is not None else sol.residual
            res_sp = dare_residual(a, G, q, R, P_sp)
            rows.append(Row("darex", f"{name} ({label})", t_lq, "scipy solve_discrete_are", t_sp,
                            "residual <= 1e-12", bool(res <= 1e-12), res,
                            f"method {sol.method}; scipy residual {res_sp:.1e} (its test allows "
                            f"{scipy_tol:.1e} absolute)", {"method": sol.method}))
    return rows


_LOAD = "import numpy as np\nx = np.random.rand(600, 600)\nwhile True:\n    x @ x\n"


def cli_under_load_rows(quick: bool) -> list[Row]:
    """``lqverify solve`` on a d = 100 game, default settings, while another
    process keeps both cores busy (numpy matmul on its default 2 BLAS threads)."""
    game = user_scale_game(100)
    exe = str(Path(sys.executable).with_name("lqverify"))
    env = {k: v for k, v in os.environ.items() if not k.endswith("_NUM_THREADS")}
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "g100.json")
        save_game(game, path)

        def solve() -> float:
            t0 = time.perf_counter()
            out = subprocess.run([exe, "solve", path, "--json"], env=env, capture_output=True,
                                 text=True)
            dt = time.perf_counter() - t0
            if out.returncode != 0:
                raise RuntimeError(out.stderr)
            json.loads(out.stdout)
            return dt

        idle = min(solve() for _ in range(2))
        load = subprocess.Popen([sys.executable, "-c", _LOAD], env=env)
        try:
            time.sleep(1.0)
            loaded = min(solve() for _ in range(3))
        finally:
            load.kill()
            load.wait()
    return [Row("lqverify solve (CLI)", "d=100, default threads, both cores busy", loaded,
                "the same command on the idle machine", idle, "<= 1 s wall", loaded <= 1.0, None,
                "wall time of the whole process (start-up, imports, solve, JSON output)")]


def run(*, quick: bool = False) -> list[Row]:
    rows = []
    for part in (gare_rows, best_response_rows, nested_rows, darex_rows):
        rows += part(quick)
    return rows


if __name__ == "__main__":
    from threadpoolctl import threadpool_limits

    with threadpool_limits(1, user_api="blas"):
        for row in run(quick="--quick" in sys.argv):
            print(row.as_dict())
    for row in cli_under_load_rows(False):
        print(row.as_dict())
