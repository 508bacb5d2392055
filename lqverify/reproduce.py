"""Reproduction of the paper's Section 6 and Appendix C experiments.

For Case 1 and Case 2, the three nested-gradient methods, the three
alternating-gradient (AG) and the three gradient-descent-ascent (GDA)
methods -- 18 runs, all from the same seeded random stabilizing start per
case, without projection (as in the paper), with each method's default
step sizes -- then the figure panels and a summary table.

Figures written:

* ``fig1_case1_nested.png`` -- Figure 1: Case 1, NG methods: cost,
  gradient-mapping norm squared, ``lambda_min(Q~_L)``;
* ``fig2_case2_cost.png`` -- Figure 2: Case 2, the cost of NG, AG, GDA;
* ``figC_case{1,2}_{AG,GDA}.png`` -- the Appendix C figures (three panels each).
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from .algorithms import METHODS, UPDATES, RunResult, run
from .game import paper_case
from .plots import METHOD_LABELS, plot_costs, plot_runs
from .riccati import solve_gare

__all__ = ["Reproduction", "reproduce", "ACCEPT_REL_COST", "ACCEPT_DIST_L", "FIGURES"]

#: What "converged to the NE" means in the summary (the issue's bounds).
ACCEPT_REL_COST = 1e-8
ACCEPT_DIST_L = 1e-6

FIGURES = (
    "fig1_case1_nested.png",
    "fig2_case2_cost.png",
    "figC_case1_AG.png",
    "figC_case2_AG.png",
    "figC_case1_GDA.png",
    "figC_case2_GDA.png",
)


@dataclass(frozen=True)
class Reproduction:
    """What :func:`reproduce` made.

    Attributes
    ----------
    runs : dict
        ``(case, method, update) -> RunResult``.
    out : Path
        The output directory.
    figures : list of Path
        The PNG files written, in the order of :data:`FIGURES`.
    summary_md, summary_json : Path
        The summary table (``summary.md``) and its data with the
        acceptance bounds (``summary.json``).
    all_reached_ne : bool
        Every run converged with relative cost error ``<= 1e-8`` and
        ``||L - L*||_F <= 1e-6``.
    """

    runs: dict[tuple[int, str, str], RunResult]
    out: Path
    figures: list[Path]
    summary_md: Path
    summary_json: Path
    all_reached_ne: bool


def _reached(r: RunResult) -> bool:
    return bool(r.converged and r.relative_cost_error is not None
                and r.relative_cost_error <= ACCEPT_REL_COST
                and r.distance_L is not None and r.distance_L <= ACCEPT_DIST_L)


def _summary_rows(runs):
    rows = []
    for (case, method, update), r in runs.items():
        rows.append(dict(case=case, method=method, update=update, converged=r.converged,
                         status=r.status, iterations=r.iterations,
                         relative_cost_error=r.relative_cost_error, distance_K=r.distance_K,
                         distance_L=r.distance_L, time_s=r.elapsed, eta=r.options.get("eta"),
                         alpha=r.options.get("alpha"), tol=r.options.get("tol"),
                         max_iter=r.options.get("max_iter"), reached_ne=_reached(r)))
    return rows


def _markdown(rows, seed: int) -> str:
    lines = [
        "# Reproduction of Section 6 and Appendix C",
        "",
        f"Seeded random stabilizing start (seed {seed}, the same for every run of a case), "
        "no projection (as in the paper), default step sizes. A run *reaches the NE* when it "
        f"converged (relative stationarity <= tol) with relative cost error <= {ACCEPT_REL_COST:g} "
        f"and ||L - L*||_F <= {ACCEPT_DIST_L:g}.",
        "",
        "| case | method | update | converged | iterations (cap) | rel. cost error | "
        "‖K−K*‖_F | ‖L−L*‖_F | η | α | tol | time (s) | reached NE |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        alpha = "—" if r["alpha"] is None else f"{r['alpha']:.4g}"
        lines.append(
            f"| {r['case']} | {r['method']} | {r['update']} | {r['converged']} | "
            f"{r['iterations']} ({r['max_iter']}) | {r['relative_cost_error']:.2e} | "
            f"{r['distance_K']:.2e} | {r['distance_L']:.2e} | {r['eta']:.4g} | {alpha} | "
            f"{r['tol']:g} | {r['time_s']:.2f} | {'yes' if r['reached_ne'] else 'NO'} |"
        )
    return "\n".join(lines) + "\n"


def reproduce(out: str | os.PathLike[str], *, seed: int = 0, overwrite: bool = False,
              progress: Callable[[str], Callable | None] | None = None) -> Reproduction:
    """Run the 18 experiments and write figures, per-run JSON and the summary.

    Parameters
    ----------
    out : str or os.PathLike
        Output directory (created).  Existing output files are replaced only
        with ``overwrite=True``.
    seed : int, default 0
        Seed of the random stabilizing start, the same for every run of a
        case.
    overwrite : bool, default False
        Replace existing figures, ``summary.md``, ``summary.json`` and the
        files of ``runs/``.
    progress : callable or None, default None
        ``progress(label)`` returns a run callback (or ``None``) for each
        run; a callback with a ``close`` method is closed after its run.

    Returns
    -------
    Reproduction
        The runs, the files written and whether every run reached the
        NE (:data:`ACCEPT_REL_COST`, :data:`ACCEPT_DIST_L`).

    Raises
    ------
    FileExistsError
        If an output file exists and ``overwrite`` is false.
    """
    out = Path(out)
    targets = [out / f for f in FIGURES] + [out / "summary.md", out / "summary.json",
                                            out / "runs"]
    clash = [str(p) for p in targets if p.exists()]
    if clash and not overwrite:
        raise FileExistsError(f"refusing to overwrite {', '.join(clash[:3])}"
                              f"{' ...' if len(clash) > 3 else ''} (use --force)")
    (out / "runs").mkdir(parents=True, exist_ok=True)
    runs: dict[tuple[int, str, str], RunResult] = {}
    values = {}
    for case in (1, 2):
        game = paper_case(case)
        sol = solve_gare(game)
        values[case] = sol.value
        for method in METHODS:
            for update in UPDATES:
                label = f"case{case} {method}/{update}"
                cb = progress(label) if progress is not None else None
                r = run(game, method=method, update=update, seed=seed, solution=sol, callback=cb)
                if cb is not None and hasattr(cb, "close"):
                    cb.close()
                runs[(case, method, update)] = r
                (out / "runs" / f"case{case}_{method}_{update}.json").write_text(
                    json.dumps(r.to_dict()) + "\n")

    def group(case, method):
        return [runs[(case, method, u)] for u in UPDATES]

    figs = [
        plot_runs(group(1, "nested"), out / FIGURES[0], value=values[1],
                  title="Figure 1 - Case 1 (Assumption 1 (ii) holds): nested-gradient methods, "
                        "run without projection as in the paper"),
        plot_costs([(METHOD_LABELS[m], group(2, m)) for m in METHODS], out / FIGURES[1],
                   value=values[2],
                   title="Figure 2 - Case 2 (Assumption 1 (ii) fails): cost of NG, AG and GDA"),
    ]
    for name, method in (("AG", "alternating"), ("GDA", "gda")):
        for case in (1, 2):
            holds = "holds" if case == 1 else "fails"
            figs.append(plot_runs(group(case, method), out / f"figC_case{case}_{name}.png",
                                  value=values[case], cost_label=r"$\mathcal{C}(K_t,L_t)$",
                                  title=f"Appendix C - Case {case} (Assumption 1 (ii) {holds}): "
                                        f"{METHOD_LABELS[method]} methods"))
    rows = _summary_rows(runs)
    md = out / "summary.md"
    md.write_text(_markdown(rows, seed))
    js = out / "summary.json"
    js.write_text(json.dumps({"seed": seed, "accept_relative_cost_error": ACCEPT_REL_COST,
                              "accept_distance_L": ACCEPT_DIST_L, "runs": rows}, indent=1) + "\n")
    return Reproduction(runs, out, figs, md, js, all(_reached(r) for r in runs.values()))
