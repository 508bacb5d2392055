"""Benchmark: produce and verify ``stabilizing`` and ``nash`` certificates at
user scale (issue 10, must-show 1).

Random games ``random_game(0, d, m1=2, m2=2)`` for d = 10, 50, 100, 200, 500.
Each production and each verification runs in its own fresh Python process
(``python benchmarks/bench_certificates.py --worker ...``) so that its peak
memory (``ru_maxrss``) is its own; the time is measured inside the process
around the call (``certify_*`` includes the producer's one exact
verification; ``verify`` is the checker alone, reading the file).  The
goals are absolute here, as the issue states them: verify <= 10 s at
d = 200 and <= 60 s at d = 500, produce nash <= 30 s at d = 200.

The table is also written into ``docs/certificates.md`` (between the
``bench:certificates`` markers) by ``benchmarks/run.py``.

Run on its own:  .venv/bin/python benchmarks/bench_certificates.py [--quick]
"""

from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _harness import Row  # noqa: E402

DIMS = (10, 50, 100, 200, 500)
QUICK_DIMS = (10, 50)
CLAIMS = ("stabilizing", "nash")
#: (claim, d, stage) -> seconds, the issue's goals.
GOALS = {("stabilizing", 200, "verify"): 10.0, ("nash", 200, "verify"): 10.0,
         ("stabilizing", 500, "verify"): 60.0, ("nash", 500, "verify"): 60.0,
         ("nash", 200, "produce"): 30.0}
MARKER_BEGIN = "<!-- bench:certificates -->"
MARKER_END = "<!-- /bench:certificates -->"


def _peak_mb() -> float:
    """This process's peak resident memory.  ``VmHWM`` (Linux) is the high-water
    mark of this process's own memory map; ``ru_maxrss`` is not usable here:
    Linux carries it across ``exec``, so a worker would report the peak of
    the runner it was forked from."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024.0  # kB
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _worker(argv: list[str]) -> None:
    """``--worker produce CLAIM D PATH`` or ``--worker verify PATH``: one
    timed call, then one JSON line on stdout."""
    stage = argv[0]
    if stage == "produce":
        claim, d, path = argv[1], int(argv[2]), argv[3]
        from lqverify.certificates.producer import certify_nash, certify_stabilizing
        from lqverify.generators import random_game

        game, sol = random_game(0, d=d, m1=2, m2=2)
        t0 = time.perf_counter()
        if claim == "stabilizing":
            res = certify_stabilizing(game, sol.K, sol.L)
        else:
            res = certify_nash(game, solution=sol)
        seconds = time.perf_counter() - t0
        Path(path).write_text(res.dumps())
        eps = res.report.derived.get("eps_float")
        upper = res.report.derived.get("upper_float")
        out = {"seconds": seconds, "valid": res.report.valid, "margin": res.margin,
               "verifications": res.verifications,
               "eps_rel": None if eps is None else eps / abs(upper),
               "methods": sorted({c.method for c in res.report.checks if c.method})}
    else:
        path = argv[1]
        from lqverify.certificates.checker import verify

        t0 = time.perf_counter()
        report = verify(Path(path))
        seconds = time.perf_counter() - t0
        out = {"seconds": seconds, "valid": report.valid,
               "methods": sorted({c.method for c in report.checks if c.method})}
    out["peak_mb"] = _peak_mb()
    print(json.dumps(out))


def _spawn(*args: str) -> dict:
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1", MKL_NUM_THREADS="1")
    proc = subprocess.run([sys.executable, __file__, "--worker", *args], capture_output=True,
                          text=True, env=env)
    if proc.returncode != 0:
        raise RuntimeError(f"worker {args} failed: {proc.stderr.strip()[-500:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def run(*, quick: bool = False) -> list[Row]:
    """Two rows (produce, verify) per claim and ``d``."""
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for d in QUICK_DIMS if quick else DIMS:
            for claim in CLAIMS:
                path = str(Path(tmp) / f"{claim}-{d}.json")
                prod = _spawn("produce", claim, str(d), path)
                size_mb = Path(path).stat().st_size / 2**20
                ver = _spawn("verify", path)
                for stage, res in (("produce", prod), ("verify", ver)):
                    goal = GOALS.get((claim, d, stage))
                    notes = f"peak memory {res['peak_mb']:.0f} MB; decided by {', '.join(res['methods'])}"
                    if stage == "produce":
                        notes += f"; file {size_mb:.1f} MB"
                        if res.get("eps_rel") is not None:
                            notes += f"; eps/value {res['eps_rel']:.2g} at margin {res['margin']:g}"
                        notes += f"; {res['verifications']} verification(s)"
                    rows.append(Row(
                        benchmark=f"certify {claim}" if stage == "produce" else f"verify {claim}",
                        case=f"d={d}, m1=m2=2",
                        lqverify_s=res["seconds"],
                        reference="(absolute goal)",
                        reference_s=None,
                        target="-" if goal is None else f"<= {goal:g} s",
                        passed=bool(res["valid"] and (goal is None or res["seconds"] <= goal)),
                        residual=None,
                        notes=notes,
                        extra={"d": d, "claim": claim, "stage": stage, "peak_mb": res["peak_mb"],
                               "file_mb": size_mb, **({"eps_rel": res.get("eps_rel")}
                                                      if stage == "produce" else {})},
                    ))
    return rows


def table(rows: list[Row]) -> list[str]:
    """The markdown table written into docs/certificates.md."""
    by = {}
    for r in rows:
        by.setdefault((r.extra["claim"], r.extra["d"]), {})[r.extra["stage"]] = r
    lines = ["| claim | d | produce (s) | verify (s) | peak memory produce / verify (MB) | "
             "file (MB) | eps / value | goals met |", "|---|---|---|---|---|---|---|---|"]
    for (claim, d), st in by.items():
        p, v = st["produce"], st["verify"]
        eps = p.extra.get("eps_rel")
        goals = [r for r in (p, v) if r.target != "-"]
        met = "—" if not goals else ("yes" if all(r.passed for r in goals) else "**no**")
        lines.append(f"| {claim} | {d} | {p.lqverify_s:.2f} | {v.lqverify_s:.2f} | "
                     f"{p.extra['peak_mb']:.0f} / {v.extra['peak_mb']:.0f} | {p.extra['file_mb']:.1f} | "
                     f"{'' if eps is None else f'{eps:.1e}'} | {met} |")
    return lines


def write_doc(rows: list[Row], doc: Path, header: str) -> None:
    """Replace the text between the markers of ``doc`` with the table."""
    text = doc.read_text()
    if MARKER_BEGIN not in text or MARKER_END not in text:
        return
    head, rest = text.split(MARKER_BEGIN, 1)
    _, tail = rest.split(MARKER_END, 1)
    body = "\n".join([MARKER_BEGIN, header, "", *table(rows), MARKER_END])
    doc.write_text(head + body + tail)


if __name__ == "__main__":
    if sys.argv[1:2] == ["--worker"]:
        _worker(sys.argv[2:])
    else:
        result = run(quick="--quick" in sys.argv[1:])
        print("\n".join(table(result)))
