"""Every method x update of the paper with default options on games the
project's own generators do not draw (issue 27, must-show 1): the table of
docs/algorithms.md between the ``algorithms:defaults`` markers.

The games are :func:`lqverify.engineer_games.assumption_game` of the six
engineer families (badly scaled, low-rank ``Q`` with a ridge, marginal ``A``,
tiny ``C``, near the least ``gamma`` of Assumption 1, ``m > d``), each run in
its own process with a wall-clock cap (a run past it is a "timeout", counted
apart).  "Converged to the NE": ``L`` within 1e-6 of ``solve_gare``'s,
relative.  Flagged ``converged`` away from it is counted as a defect.

Run (about 20 minutes on 2 cores):

    .venv/bin/python benchmarks/algorithm_defaults.py --per-family 34 --out runs.json
    .venv/bin/python benchmarks/algorithm_defaults.py --table runs.json
"""

from __future__ import annotations

import argparse
import collections
import json
import multiprocessing as mp
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _harness import write_between  # noqa: E402

HERE = Path(__file__).resolve().parent
DOC = HERE.parent / "docs" / "algorithms.md"
BEGIN, END = "<!-- algorithms:defaults -->", "<!-- /algorithms:defaults -->"
RUNS = [("nested", u) for u in ("gn", "npg", "pg")] + \
       [("alternating", u) for u in ("gn", "npg", "pg")] + \
       [("gda", u) for u in ("gn", "npg", "pg")]
NE_RTOL = 1e-6


def _one(game, sol, method: str, update: str, queue) -> None:
    import numpy as np

    from lqverify.algorithms import (alternating_gradient, gradient_descent_ascent,
                                     nested_gradient)

    run = {"nested": nested_gradient, "alternating": alternating_gradient,
           "gda": gradient_descent_ascent}[method]
    t0 = time.perf_counter()
    try:
        r = run(game, update=update, solution=sol)
    except Exception as exc:  # noqa: BLE001 - a crash is what this table counts
        queue.put({"outcome": "crash", "error": f"{type(exc).__name__}: {exc}"[:300],
                   "seconds": time.perf_counter() - t0})
        return
    dL = float(np.linalg.norm(r.L - sol.L) / max(np.linalg.norm(sol.L), 1e-300))
    queue.put({"outcome": "ok", "status": r.status, "converged": r.converged,
               "at_ne": dL <= NE_RTOL, "distance_L": dL, "iterations": r.iterations,
               "seconds": time.perf_counter() - t0, "message": r.message[:300]})


def run_all(per_family: int, timeout: float, workers: int, only: str | None = None) -> list[dict]:
    from lqverify import solve_gare
    from lqverify.engineer_games import ENGINEER_FAMILIES, assumption_game

    games = {}
    for f in ENGINEER_FAMILIES:
        for s in range(per_family):
            g = assumption_game(s, family=f)
            games[f, s] = (g, solve_gare(g))
    jobs = [(f, s, m, u) for (f, s) in games for m, u in RUNS
            if only is None or f"{m} {u}" == only]
    rows, active = [], []
    ctx = mp.get_context("fork")  # the children start with lqverify imported
    while jobs or active:
        while jobs and len(active) < workers:
            job = jobs.pop(0)
            q = ctx.Queue()
            p = ctx.Process(target=_one, args=(*games[job[:2]], *job[2:], q))
            p.start()
            active.append((job, p, q, time.perf_counter()))
        time.sleep(0.01)
        for item in list(active):
            job, p, q, t0 = item
            row = None
            try:
                row = q.get_nowait()
                p.join()
            except Exception:  # noqa: BLE001 - queue.Empty: still running
                if not p.is_alive() and q.empty():
                    row = {"outcome": "crash", "error": f"exit code {p.exitcode}",
                           "seconds": time.perf_counter() - t0}
                elif time.perf_counter() - t0 > timeout:
                    p.terminate()
                    p.join()
                    row = {"outcome": "timeout", "seconds": timeout}
            if row is not None:
                f, s, m, u = job
                rows.append({"family": f, "seed": s, "method": m, "update": u, **row})
                active.remove(item)
                print(f"{len(rows)}: {f}-{s} {m} {u}: {row.get('status', row['outcome'])} "
                      f"{'NE' if row.get('at_ne') else ''} {row['seconds']:.2f}s", flush=True)
    return rows


def table(rows: list[dict], timeout: float) -> str:
    games = sorted({(r["family"], r["seed"]) for r in rows})
    families = sorted({f for f, _ in games})
    lines = [f"{len(games)} games ({len(families)} families: {', '.join(families)}; d = 4, "
             "`lqverify.engineer_games.assumption_game`), every method with default options, one "
             f"process per run capped at {timeout:g} s. Converged: `L` within {NE_RTOL:g} of "
             "`solve_gare`'s (relative).", "",
             "| run | converged to the NE | flagged converged away from it | stopped (status: "
             "count) | crashes | timeouts | median s | max s |", "|---|---|---|---|---|---|---|---|"]
    for m, u in RUNS:
        sel = [r for r in rows if r["method"] == m and r["update"] == u]
        if not sel:
            continue
        ok = [r for r in sel if r["outcome"] == "ok"]
        at_ne = sum(r["at_ne"] for r in ok)
        false = sum(r["converged"] and not r["at_ne"] for r in ok)
        stops = collections.Counter(r["status"] for r in ok if not r["at_ne"])
        secs = [r["seconds"] for r in sel]
        lines.append(
            f"| {m} {u} | {at_ne} of {len(sel)} | {false} | "
            f"{', '.join(f'{k}: {v}' for k, v in sorted(stops.items())) or '-'} | "
            f"{sum(r['outcome'] == 'crash' for r in sel)} | "
            f"{sum(r['outcome'] == 'timeout' for r in sel)} | {statistics.median(secs):.2f} | "
            f"{max(secs):.2f} |")
    misses = collections.Counter(f"{r['method']} {r['update']} on {r['family']}" for r in rows
                                 if not r.get("at_ne"))
    slow = [r for r in rows if r.get("status") in ("stalled", "max_iterations")
            or r["outcome"] == "timeout"]
    lines += ["", "Runs not at the NE, by run and family: "
              + ("; ".join(f"{k}: {v}" for k, v in sorted(misses.items())) or "none") + ".",
              f"The longest run that stopped without converging took "
              f"{max((r['seconds'] for r in slow), default=0):.1f} s; "
              f"{sum(r['seconds'] >= 60 for r in rows)} runs took 60 s or more.",
              "", "Made by `benchmarks/algorithm_defaults.py`."]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--per-family", type=int, default=34)
    p.add_argument("--timeout", type=float, default=60.0)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--only", help="one run, e.g. 'gda npg'")
    p.add_argument("--out", help="write the rows as JSON")
    p.add_argument("--table", help="read rows from this JSON and write the docs table")
    args = p.parse_args(argv)
    if args.table:
        rows = json.loads(Path(args.table).read_text())
        text = table(rows, args.timeout)
        print(text)
        write_between(DOC, BEGIN, END, [BEGIN, "", text, "", END])
        return 0
    rows = run_all(args.per_family, args.timeout, args.workers, args.only)
    if args.out:
        Path(args.out).write_text(json.dumps(rows, indent=1))
    print(table(rows, args.timeout))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
