"""The engineer-family batch (issue 26, must-show 2 and 6): read the rows of
``lqverify batch gamma`` over games written by ``benchmarks/engineer_games.py``,
check every bracket against an independent gamma* (a bisection on scipy's
DARE, where that computation is reliable), count the ends certified per
family and name the rest, certify ``nash`` at ``Rv = (1.5 gamma*)^2 Rv0`` on
the first ``--nash`` games, and write the table and a figure into
``docs/robust.md`` (between the ``robust:engineer`` markers) and
``docs/figures/engineer-gamma.png``.

Run (about 10 + 30 minutes on 2 cores):

    .venv/bin/python benchmarks/engineer_games.py games --count 334 --d 4
    .venv/bin/lqverify batch gamma games -o gamma-out --rtol 1e-8 --timeout 120
    .venv/bin/python benchmarks/engineer_report.py games gamma-out --nash 200
"""

from __future__ import annotations

import argparse
import collections
import json
import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _harness import write_between  # noqa: E402

HERE = Path(__file__).resolve().parent
DOC = HERE.parent / "docs" / "robust.md"
FIG = HERE.parent / "docs" / "figures" / "engineer-gamma.png"
BEGIN, END = "<!-- robust:engineer -->", "<!-- /robust:engineer -->"


def scipy_gamma(game, lo: float, hi: float) -> float | None:
    """gamma* by bisection on scipy's DARE to 1e-9, or None where that
    computation is not reliable (scipy returned a non-solution at one of the
    bisection's probes: ``robust_plants.scipy_gamma(details=True)``)."""
    sys.path.insert(0, str(HERE))
    from robust_plants import scipy_gamma as bisect

    try:
        g, reliable = bisect(game, lo, hi, rtol=1e-9, details=True)
    except Exception:  # noqa: BLE001 - scipy's DARE raised outside its probes: not reliable
        return None
    return g if reliable and math.isfinite(g) and g > 0 else None


def family_of(name: str) -> str:
    return name.rsplit("-", 1)[0]


def main(argv: list[str] | None = None) -> int:
    from lqverify import load_game
    from lqverify.certificates import verify
    from lqverify.certificates._numbers import to_fraction
    from lqverify.certificates.producer import certify_nash

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("games", help="the folder of game files")
    p.add_argument("out", help="the batch's output folder")
    p.add_argument("--nash", type=int, default=200, help="games for the nash claim")
    p.add_argument("--verify", type=int, default=100,
                   help="certificates re-verified from their files (a sample)")
    args = p.parse_args(argv)
    rows = [json.loads(f.read_text()) for f in sorted(Path(args.out, "rows").glob("*.json"))]
    fam = collections.defaultdict(lambda: collections.Counter())
    failures: list[str] = []
    agree, reliable, outside = 0, 0, []
    swept, in_sweep, sweep_out = 0, 0, []
    sys.path.insert(0, str(HERE))
    from robust_plants import sweep_norm
    widths, ratios = [], []
    for r in rows:
        f = family_of(r["name"])
        c = fam[f]
        c["games"] += 1
        c[f"outcome {r['outcome']}"] += 1
        if r["outcome"] not in ("ok", "fails"):
            failures.append(f"{r['name']}: {r['outcome']}: {r.get('message', '')[:120]}")
            continue
        up, lo = r.get("upper_status") == "certified", r.get("lower_status") == "certified"
        c["upper"] += up
        c["lower"] += lo
        c["both"] += up and lo
        if not (up and lo):
            failures.append(f"{r['name']}: upper {r.get('upper_status')}; lower "
                            f"{r.get('lower_status')}")
        if r.get("gamma_lo") and r.get("gamma_hi"):
            game = load_game(Path(args.games) / f"{r['name']}.json")
            g = scipy_gamma(game, r["gamma_lo"], r["gamma_hi"])
            widths.append(r["gamma_hi"] / r["gamma_lo"] - 1)
            if r.get("upper_certificate"):
                cert = json.loads((Path(args.out) / r["upper_certificate"]).read_text())
                K = np.array([[float(to_fraction(x)) for x in row]
                              for row in cert["parameters"]["K"]])
                norm = sweep_norm(game, K, n=2000)
                swept += 1
                if r["gamma_lo"] * (1 - 1e-9) <= norm <= r["gamma_hi"] * (1 + 1e-9):
                    in_sweep += 1
                else:
                    sweep_out.append(f"{r['name']}: sweep {norm:.10g} vs [{r['gamma_lo']:.10g}, "
                                     f"{r['gamma_hi']:.10g}]")
            if g is not None:
                reliable += 1
                ratios.append(g / r["gamma_hi"])
                # the independent bisection stops within 1e-9; its DARE's own accuracy
                # near the boundary is ~1e-8 (it is the uncertified side)
                if r["gamma_lo"] * (1 - 1e-7) <= g <= r["gamma_hi"] * (1 + 1e-7):
                    agree += 1
                else:
                    outside.append(f"{r['name']}: scipy {g:.10g} vs [{r['gamma_lo']:.10g}, "
                                   f"{r['gamma_hi']:.10g}]")
    # re-verify a sample of the files (the batch's producer verified each once)
    sample = [r for r in rows if r.get("upper_certificate")][: args.verify]
    reverified = sum(verify(Path(args.out) / r["upper_certificate"]).valid
                     and (not r.get("lower_certificate")
                          or verify(Path(args.out) / r["lower_certificate"]).valid)
                     for r in sample)
    # nash at 1.5 gamma*: the first games of each family in turn
    by_fam = collections.defaultdict(list)
    for r in rows:
        if r.get("gamma_hi"):
            by_fam[family_of(r["name"])].append(r)
    picks, k = [], 0
    while len(picks) < args.nash and any(k < len(v) for v in by_fam.values()):
        for v in by_fam.values():
            if k < len(v) and len(picks) < args.nash:
                picks.append(v[k])
        k += 1
    nash_ok, nash_classes, nash_fail = 0, collections.Counter(), []
    for r in picks:
        game = load_game(Path(args.games) / f"{r['name']}.json")
        g15 = 1.5 * r["gamma_hi"]
        try:
            res = certify_nash(game.replace(Rv=g15 * g15 * game.Rv))
            ok = verify(res.dumps()).valid
        except Exception as exc:  # noqa: BLE001 - named in the report
            ok, why = False, str(exc)[:160]
        else:
            why = "" if ok else "rejected"
        nash_ok += ok
        if ok:
            nash_classes[res.certificate["parameters"].get("deviations", "all-causal")] += 1
        else:
            nash_fail.append(f"{r['name']}: {why}")
    n = len(rows)
    both = sum(c["both"] for c in fam.values())
    lines = [BEGIN, "", f"{n} games ({', '.join(sorted(fam))}; d = 4), `lqverify batch gamma "
             f"--rtol 1e-8`:", "",
             "| family | games | crashes/timeouts | upper certified | lower certified | both |",
             "|---|---|---|---|---|---|"]
    for f in sorted(fam):
        c = fam[f]
        bad = c["outcome error"] + c["outcome timeout"] + c["outcome invalid"]
        lines.append(f"| {f} | {c['games']} | {bad} | {c['upper']} | {c['lower']} | {c['both']} |")
    conv = sum(bool(r.get("converged")) for r in rows)
    tightened = sum("decided by the certificates" in (r.get("message") or "") for r in rows)
    widest = max((r.get('relative_gap') or 0) for r in rows)
    lines += ["", f"- Both ends certified: {both} of {n} ({100 * both / max(n, 1):.1f}%); the "
              f"certified bracket within rtol = 1e-8 on {conv}"
              + (f" (the others are certified further out, at most {widest:.2g} wide, and say "
                 "so)" if conv < n else f" (the widest {widest:.2g})")
              + "; where the binary64 GARE test misjudged gamma*, the last bisection steps "
              f"were decided by the certificates ({tightened} games).",
              f"- An independent gamma* (bisection on scipy's `solve_discrete_are`) was "
              f"reliable (no probe answered by a non-solution) on {reliable} games; it lies in "
              f"the bracket (to 1e-7, that computation's own accuracy near the boundary) on "
              f"{agree}."
              + (f" Outside: {'; '.join(outside[:5])}." if outside else ""),
              f"- The frequency sweep (2,000 points and a bounded refinement; no Riccati "
              f"equation) of the closed loop of the certified `K(gamma_hi)` lies in "
              f"`[gamma_lo, gamma_hi]` (to 1e-9) on {in_sweep} of {swept}."
              + (f" Outside: {'; '.join(sweep_out[:5])}." if sweep_out else ""),
              f"- Certificates re-verified from their files: {reverified} of {len(sample)} "
              "(a sample; the batch's producer verifies every file once).",
              f"- nash at `Rv = (1.5 gamma*)^2 Rv0`: {nash_ok} of {len(picks)} certified and "
              f"verified ({', '.join(f'{v} {k}' for k, v in sorted(nash_classes.items()))})."
              + (f" Not: {'; '.join(nash_fail[:5])}." if nash_fail else "")]
    if failures:
        lines += ["", "Not certified (every one named):", ""]
        lines += [f"- {x}" for x in failures[:40]]
        if len(failures) > 40:
            lines.append(f"- ... and {len(failures) - 40} more (see the batch's summary.md)")
    lines += ["", "![brackets](figures/engineer-gamma.png)", "",
              "Made by `benchmarks/engineer_report.py`.", "", END]
    _figure(widths, ratios)
    write_between(DOC, BEGIN, END, lines, heading="### Engineer families")
    print("\n".join(lines))
    return 0


def _figure(widths: list[float], ratios: list[float]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 3.6), constrained_layout=True)
    a1.hist(np.log10(np.maximum(widths, 1e-17)), bins=40)
    a1.set_xlabel("log10(gamma_hi / gamma_lo - 1)")
    a1.set_ylabel("games")
    a1.set_title("certified bracket widths (rtol 1e-8)")
    a2.hist(np.log10(np.maximum(np.abs(np.asarray(ratios) - 1), 1e-17)), bins=40, color="tab:orange")
    a2.set_xlabel("log10 |gamma*_scipy / gamma_hi - 1|")
    a2.set_title("independent gamma* (scipy DARE bisection)")
    FIG.parent.mkdir(exist_ok=True)
    fig.savefig(FIG, dpi=100)
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(main())
