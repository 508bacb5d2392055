"""The theorem-check report: run the property checks and the reproduction,
then write ``theorem-checks.md`` with per-result statistics and figures.

``lqverify report [--out DIR] [--profile ci|thorough]`` runs
``pytest property_tests`` with the chosen hypothesis profile and with
``LQVERIFY_REPORT_DIR`` set, so each property test records what it observed
(``property_tests/_record.py``); it then runs the paper reproduction
(:mod:`lqverify.reproduce`) and writes, in ``DIR``:

* ``theorem-checks.md`` -- per result of the paper: the statement and how it
  is checked (from the test module's docstring), instances tried and passed,
  deliberately broken variants and whether each was rejected, the worst
  observed margin, the largest observed ratio, fitted rates;
* ``figures/theorem-*.png`` -- instances per result, all observed margins,
  worst margins, observed ratios, fitted rates;
* ``theorem-checks-data/`` -- the raw records (``observations/*.jsonl``),
  the pytest JUnit XML and the reproduction (results and figures).

``lqverify report --out docs --profile thorough --force`` regenerates the
committed ``docs/theorem-checks.md``.

The property tests are the ``property_tests`` folder of the checkout; a
wheel ships the same files as the subpackage ``lqverify._property_tests``
(see ``pyproject.toml``), so ``lqverify report`` also runs from an install
with the test extra (``pip install 'lqverify[test]'``, for pytest).  Run
from an install, pytest runs isolated from the folders around the
environment and writes nothing into site-packages (:func:`_pytest_invocation`).
"""

from __future__ import annotations

import ast
import json
import math
import os
import re
import shutil
import subprocess
import sys
import time
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, TextIO

from .errors import InvalidOptionError

__all__ = ["RESULTS", "ResultSummary", "run_report", "find_property_tests"]

#: The paper's results (numbering of the compiled paper), their labels and
#: the property-test module of each; a result with a second module (the
#: code it rests on checked against its definitions, issue 14) has an entry
#: per module, named in parentheses (its observations are recorded under
#: the result's own name).
RESULTS: tuple[tuple[str, str, str], ...] = (
    ("Assumption 1", "assum:invertibility", "test_assumption1_invertibility.py"),
    ("Assumption 1 (game data)", "assum:invertibility", "test_assumption1_game_data.py"),
    ("Assumption 1 (report)", "assum:invertibility", "test_assumption1_report.py"),
    ("Assumption 1 (boundaries)", "assum:invertibility", "test_assumption1_boundaries.py"),
    ("Lemma 1", "lemma:saddle_point_formal", "test_lemma01_saddle_point.py"),
    ("Lemma 1 (GARE cross-check scale)", "lemma:saddle_point_formal",
     "test_lemma01_gare_cross_check_scale.py"),
    ("Lemma 1 (certificate claims)", "lemma:saddle_point_formal", "test_lemma01_certificate_claims.py"),
    ("Lemma 2", "lemma:nonconvex_nonconcave", "test_lemma02_nonconvex_nonconcave.py"),
    ("Lemma 2 (exact definiteness)", "lemma:nonconvex_nonconcave", "test_lemma02_exact_definiteness.py"),
    ("Lemma 2 (exact rounding bound)", "lemma:nonconvex_nonconcave", "test_lemma02_exact_rounding.py"),
    ("Lemma 2 (exact helpers)", "lemma:nonconvex_nonconcave", "test_lemma02_exact_helpers.py"),
    ("Lemma 2 (bound shifts)", "lemma:nonconvex_nonconcave", "test_lemma02_exact_bound_shift.py"),
    ("Lemma 2 (exact scan)", "lemma:nonconvex_nonconcave", "test_lemma02_exact_scan.py"),
    ("Lemma 3", "lemma:policy_grad", "test_lemma03_policy_grad.py"),
    ("Lemma 3 (policy evaluation)", "lemma:policy_grad", "test_lemma03_policy_evaluation.py"),
    ("Lemma 4", "lemma:stationary_point", "test_lemma04_stationary_point.py"),
    ("Lemma 5", "lemma:convex_Omega", "test_lemma05_convex_omega.py"),
    ("Proposition 1", "prop:inner_full_grad_conv", "test_prop1_inner_full_grad_conv.py"),
    ("Theorem 1", "thm:full_grad_conv", "test_thm1_full_grad_conv.py"),
    ("Theorem 1 (step directions)", "thm:full_grad_conv", "test_thm1_step_directions.py"),
    ("Theorem 2", "thm:full_grad_conv_local", "test_thm2_full_grad_conv_local.py"),
    ("Lemma 6", "lemma:Cost_Diff", "test_lemma06_cost_difference.py"),
    ("Lemma 7", "lemma:optim_of_KL", "test_lemma07_optim_of_KL.py"),
    ("Lemma 7 (DARE)", "lemma:optim_of_KL", "test_lemma07_dare.py"),
    ("Lemma 7 (DARE decisions)", "lemma:optim_of_KL", "test_lemma07_dare_decisions.py"),
    ("Lemma 7 (inner-bound twins)", "lemma:optim_of_KL", "test_lemma07_inner_bound_twins.py"),
    ("Lemma 7 (Newton polish)", "lemma:optim_of_KL", "test_lemma07_newton_polish_steps.py"),
    ("Lemma 7 (DARE steps)", "lemma:optim_of_KL", "test_lemma07_dare_steps.py"),
    ("Lemma 8", "lemma:proj_prop", "test_lemma08_proj_prop.py"),
    ("Lemma 8 (solvers)", "lemma:proj_prop", "test_lemma08_proj_solvers.py"),
    ("Lemma 8 (numerics)", "lemma:proj_prop", "test_lemma08_proj_numerics.py"),
    ("Lemma 8 (paths)", "lemma:proj_prop", "test_lemma08_proj_paths.py"),
    ("Lemma 8 (candidates)", "lemma:proj_prop", "test_lemma08_proj_candidates.py"),
    ("Lemma 8 (multipliers)", "lemma:proj_prop", "test_lemma08_proj_multipliers.py"),
    ("Lemma 8 (KKT infeasibility)", "lemma:proj_prop", "test_lemma08_kkt_primal.py"),
    ("Lemma 8 (into Omega)", "lemma:proj_prop", "test_lemma08_into_omega.py"),
    ("Lemma 8 (secular Newton)", "lemma:proj_prop", "test_lemma08_secular_newton.py"),
    ("Lemma 8 (polish fallback)", "lemma:proj_prop", "test_lemma08_polish_fallback.py"),
    ("Lemma 8 (polish Newton)", "lemma:proj_prop", "test_lemma08_polish_newton.py"),
    ("Lemma 8 (dual Newton steps)", "lemma:proj_prop", "test_lemma08_dual_newton_steps.py"),
    ("Lemma 8 (polish recurrences)", "lemma:proj_prop", "test_lemma08_polish_recurrences.py"),
    ("Lemma 8 (ball Jacobian)", "lemma:proj_prop", "test_lemma08_ball_jacobian.py"),
    ("Lemma 8 (projection helpers)", "lemma:proj_prop", "test_lemma08_proj_helpers.py"),
    ("Lemma 9", "lemma:conti_PLs", "test_lemma09_conti_PLs.py"),
    ("Lemma 10", "lemma:conti_Sigma", "test_lemma10_conti_Sigma.py"),
    ("Lemma 11", "lemma:bound_P_L_Sigma_L", "test_lemma11_bound_P_L_Sigma_L.py"),
    ("Lemma 12", "lemma:Cost_Diff3", "test_lemma12_cost_diff3.py"),
    ("Lemma 13", "lemma:perturb_Sigma_L", "test_lemma13_perturb_Sigma_L.py"),
    ("Lemma 14", "lemma:bnd_gradient_mapping_norm", "test_lemma14_bnd_gradient_mapping_norm.py"),
    ("Proposition 2", "prop:P_L_Perturb", "test_prop2_P_L_perturb.py"),
    ("Lemma 15", "lemma:K_L_Perturb", "test_lemma15_K_L_perturb.py"),
    ("Lemma 16", "lemma:T_L_norm_bnd", "test_lemma16_T_L_norm_bnd.py"),
    ("Lemma 17", "lemma:pert_F_L", "test_lemma17_pert_F_L.py"),
    ("Lemma 18", "lemma:lemma_20_ge_rong", "test_lemma18_lemma_20_ge_rong.py"),
    ("Lemma 19", "lemma:dist_compact", "test_lemma19_dist_compact.py"),
)

PROFILES = ("ci", "thorough")
#: The subpackage that holds the property tests in an installed wheel
#: (``pyproject.toml`` maps the checkout's ``property_tests/`` to it).
INSTALLED_TESTS = "_property_tests"
#: The pytest configuration of a run outside a checkout (passed with ``-c``).
PYTEST_INI = "_report_pytest.ini"
#: Sub-folder of the report's folder for its raw data.
DATA_DIR = "theorem-checks-data"


class _Extremes:
    """``worst_margin`` and ``max_ratio`` from ``margins`` and ``ratios``."""

    if TYPE_CHECKING:
        # What the subclasses provide: fields (CheckSummary) or read-only
        # properties (ResultSummary), so declared here as read-only.
        @property
        def margins(self) -> list[float]: ...

        @property
        def ratios(self) -> list[float]: ...

    @property
    def worst_margin(self) -> float | None:
        return min(self.margins) if self.margins else None

    @property
    def max_ratio(self) -> float | None:
        return max(self.ratios) if self.ratios else None


@dataclass
class CheckSummary(_Extremes):
    """The instances of one check of a result (one ``check`` name in its
    observations): margins and ratios are in that check's own units."""

    instances: int = 0
    instances_passed: int = 0
    margins: list[float] = field(default_factory=list)
    ratios: list[float] = field(default_factory=list)
    rates: list[float] = field(default_factory=list)

    def add(self, passed: bool, margin: float | None, ratio: float | None,
            rate: float | None) -> None:
        self.instances += 1
        self.instances_passed += 1 if passed else 0
        for values, x in ((self.margins, margin), (self.ratios, ratio), (self.rates, rate)):
            if x is not None:
                values.append(x)


@dataclass
class ResultSummary(_Extremes):
    """What the report says about one result of the paper.

    Built by :func:`run_report` from the JUnit XML of the property tests
    and the observations they recorded.

    Attributes
    ----------
    result : str
        The result's name in the compiled paper, e.g. ``"Lemma 3"``.
    label : str
        Its LaTeX label, e.g. ``"lemma:policy_grad"``.
    module : str
        The file name of its property-test module in ``property_tests``.
    docstring : str, default ""
        That module's docstring (the statement and how it is checked).
    tests_passed : int, default 0
        Test functions of the module that passed.
    tests_failed : int, default 0
        Test functions that failed or errored.
    broken : int, default 0
        Observations of deliberately broken variants.
    broken_rejected : int, default 0
        Those of them the check rejected.
    per_check : dict of str to CheckSummary
        The checked instances, per check name.
    failures : list of str
        ``"test name: message"`` per failed test.
    counterexamples : list of (str, str, bool)
        Explicit counterexamples to the paper's statement.
    unchecked : dict of str to int
        Instances on which a check could not be made, per check.
    instances : int
        Instances checked, over all checks (a property).
    instances_passed : int
        Those that passed (a property).
    margins : list of float
        Every observed margin, over all checks (a property).
    ratios : list of float
        Every observed ratio, over all checks (a property).
    rates : list of float
        Every fitted rate, over all checks (a property).
    ok : bool
        Whether the result is fully confirmed (a property; see :attr:`ok`).
    """

    result: str
    label: str
    module: str
    docstring: str = ""
    tests_passed: int = 0
    tests_failed: int = 0
    broken: int = 0
    broken_rejected: int = 0
    #: The checked instances, per check; the result-level numbers below are
    #: taken over all checks (they mix the units of different checks).
    per_check: dict[str, CheckSummary] = field(default_factory=dict)
    failures: list[str] = field(default_factory=list)
    #: Explicit counterexamples to the paper's statement: ``(check,
    #: instance, whether the paper's statement failed there)``.
    counterexamples: list[tuple[str, str, bool]] = field(default_factory=list)
    #: Instances on which a check could not be made, per check.
    unchecked: dict[str, int] = field(default_factory=dict)

    def _all(self, attr: str) -> list[Any]:
        return [x for c in self.per_check.values() for x in getattr(c, attr)]

    @property
    def instances(self) -> int:
        """Instances checked, summed over the checks."""
        return sum(c.instances for c in self.per_check.values())

    @property
    def instances_passed(self) -> int:
        """Instances that passed, summed over the checks."""
        return sum(c.instances_passed for c in self.per_check.values())

    @property
    def margins(self) -> list[float]:
        """Every observed margin, over all checks (their units mix)."""
        return self._all("margins")

    @property
    def ratios(self) -> list[float]:
        """Every observed ratio, over all checks (their units mix)."""
        return self._all("ratios")

    @property
    def rates(self) -> list[float]:
        """Every fitted rate, over all checks."""
        return self._all("rates")

    @property
    def ok(self) -> bool:
        """Some test ran, none failed, every instance passed and every
        broken variant was rejected."""
        return (self.tests_failed == 0 and self.tests_passed > 0
                and self.instances_passed == self.instances
                and self.broken_rejected == self.broken)


def find_property_tests() -> Path:
    """The property tests that ``lqverify report`` runs.

    In this order: the ``property_tests`` folder of the checkout the package
    runs from (next to the ``lqverify`` folder: a checkout, an editable
    install); the copy a wheel installs (``lqverify/_property_tests``); a
    ``property_tests`` folder in the current directory.  A folder counts if
    it holds ``conftest.py`` (which registers the hypothesis profiles).

    Returns
    -------
    pathlib.Path
        The first such folder.

    Raises
    ------
    InvalidOptionError
        None exists, with how to get one.
    """
    pkg = Path(__file__).resolve().parent
    candidates = (pkg.parent / "property_tests", pkg / INSTALLED_TESTS,
                  Path.cwd() / "property_tests")
    for d in candidates:
        if (d / "conftest.py").is_file():
            return d
    raise InvalidOptionError(
        f"no property tests to run: this lqverify has none in {pkg / INSTALLED_TESTS} (where a "
        f"wheel built from the repository puts them), and there is no property_tests folder of "
        f"a checkout next to {pkg} or in the current directory; reinstall lqverify from the "
        f"repository (pip install '<checkout>[test]', or a wheel built from it), or run it "
        f"from a checkout of the lqverify repository (its root holds property_tests/)"
    )


def _xdist_workers(workers: int | str | None) -> str | None:
    """The ``-n`` argument for pytest-xdist, or None to run serially."""
    import importlib.util

    if workers is None or workers == 1:
        return None
    have = importlib.util.find_spec("xdist") is not None
    if workers == "auto":
        return "auto" if have else None
    if not (isinstance(workers, int) and not isinstance(workers, bool) and workers >= 1):
        raise InvalidOptionError(f"workers must be a positive integer or 'auto'; got {workers!r}")
    if not have:
        raise InvalidOptionError(
            f"workers = {workers} runs the property tests with pytest-xdist, which is not "
            f"installed: {sys.executable} -m pip install 'lqverify[test]'")
    return str(workers)


def _require_pytest() -> None:
    """pytest is a test extra: say so (exit 2) instead of reporting every
    result as failed."""
    import importlib.util

    if importlib.util.find_spec("pytest") is None:
        raise InvalidOptionError(
            "the property tests run with pytest, which is not installed here; install the test "
            f"extra into this environment: {sys.executable} -m pip install 'lqverify[test]'")


def _module_docstring(path: Path) -> str:
    try:
        return ast.get_docstring(ast.parse(path.read_text(encoding="utf-8"))) or ""
    except (OSError, SyntaxError):
        return ""


def _rst_to_md(text: str) -> str:
    """The test modules' docstrings are reST; make their roles and math
    blocks read as Markdown (GitHub renders ```` ```math ```` blocks)."""
    import re

    text = re.sub(r":(?:func|class|mod|meth|attr|data):`~?([^`]+)`", r"`\1`", text)
    out: list[str] = []
    lines = text.splitlines()
    i = 0
    while i < len(lines):
        line = lines[i]
        m = re.match(r"^(\s*)\.\. math::\s*(.*)$", line)
        if not m:
            out.append(line)
            i += 1
            continue
        body = [m.group(2)] if m.group(2) else []
        i += 1
        while i < len(lines) and (not lines[i].strip() or lines[i].startswith(m.group(1) + " ")):
            if lines[i].strip():
                body.append(lines[i].strip())
            elif body and i + 1 < len(lines) and not lines[i + 1].startswith(m.group(1) + " "):
                break
            i += 1
        out += ["```math", *body, "```"]
    return "\n".join(out)


def _fmt(x: float | None) -> str:
    return "—" if x is None else f"{x:.3g}"


def _summaries(tests_dir: Path, obs_dir: Path, junit: Path) -> list[ResultSummary]:
    per_module: dict[str, list[tuple[str, bool, str]]] = {}
    if junit.exists():
        for case in ET.parse(junit).iter("testcase"):
            mod = case.get("classname", "").split(".")[-1] + ".py"
            bad = case.find("failure") is not None or case.find("error") is not None
            msg = ""
            if bad:
                node = case.find("failure") if case.find("failure") is not None else case.find("error")
                assert node is not None  # bad: a failure or an error element
                msg = (node.get("message") or "")[:300]
            per_module.setdefault(mod, []).append((case.get("name", ""), bad, msg))
    out = []
    for result, label, module in RESULTS:
        s = ResultSummary(result, label, module)
        path = tests_dir / module
        s.docstring = _module_docstring(path) if path.exists() else ""
        for name, bad, msg in per_module.get(module, []):
            if bad:
                s.tests_failed += 1
                s.failures.append(f"{name}: {msg}")
            else:
                s.tests_passed += 1
        obs = obs_dir / (result.replace(" ", "_").lower() + ".jsonl")
        if obs.exists():
            for line in obs.read_text(encoding="utf-8").splitlines():
                row = json.loads(line)
                if row.get("checked") is False:
                    s.unchecked[row["check"]] = s.unchecked.get(row["check"], 0) + 1
                    continue
                if row.get("counterexample"):
                    s.counterexamples.append((row["check"], row.get("instance") or "",
                                              not row["passed"]))
                    continue
                if row.get("broken"):
                    s.broken += 1
                    s.broken_rejected += 0 if row["passed"] else 1
                    continue
                m, r, rate = (None if row.get(k) is None else float(row[k])
                              for k in ("margin", "ratio", "rate"))
                s.per_check.setdefault(row["check"], CheckSummary()).add(
                    bool(row["passed"]), m, r, rate)
        out.append(s)
    return out


def _fmt_rate(r: float) -> str:
    """A rate with enough digits to tell it from 1 (``0.99998``, not ``1``)."""
    if 0.0 < r < 1.0 and 1.0 - r < 1e-3:
        return f"{r:.{int(-math.log10(1.0 - r)) + 2}g}"
    return f"{r:.3g}"


def _fmt_rates(rates: list[float]) -> str:
    """The range of fitted rates, or a dash."""
    return "—" if not rates else f"{_fmt_rate(min(rates))} … {_fmt_rate(max(rates))}"


def _md_cell(text: str) -> str:
    """Text safe inside a Markdown table cell."""
    return text.replace("|", "\\|").replace("\n", " ")


def _figures(summaries: list[ResultSummary], fig_dir: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    fig_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    names = [s.result for s in summaries]
    inst = [s.instances for s in summaries]
    fig, ax = plt.subplots(figsize=(11, 4), constrained_layout=True)
    ax.bar(names, inst, color=["tab:green" if s.ok else "tab:red" for s in summaries])
    ax.set_ylabel("instances checked")
    ax.set_title("Instances per result (green: all passed and every broken variant rejected)")
    ax.tick_params(axis="x", rotation=60)
    p = fig_dir / "theorem-instances.png"
    fig.savefig(p, dpi=110)
    plt.close(fig)
    paths.append(p)
    with_m = [s for s in summaries if s.worst_margin is not None]
    if with_m:
        fig, ax = plt.subplots(figsize=(11, 4), constrained_layout=True)
        vals = np.array([s.worst_margin for s in with_m])
        ax.bar([s.result for s in with_m], np.abs(vals) + 1e-300,
               color=["tab:blue" if v >= 0 else "tab:red" for v in vals])
        ax.set_yscale("log")
        ax.set_ylabel("|worst margin| (red: negative)")
        ax.set_title("Worst observed margin per result (how far inside its inequality the "
                     "tightest instance was)")
        ax.tick_params(axis="x", rotation=60)
        p = fig_dir / "theorem-worst-margins.png"
        fig.savefig(p, dpi=110)
        plt.close(fig)
        paths.append(p)
        # Every observed margin, per result: where the instances sit
        # relative to the boundary of each inequality.
        fig, ax = plt.subplots(figsize=(11, 4.5), constrained_layout=True)
        rng = np.random.default_rng(0)
        for i, s in enumerate(with_m):
            v = np.array(s.margins)
            ax.scatter(i + rng.uniform(-0.25, 0.25, v.size), v, s=8, alpha=0.5,
                       color=np.where(v >= 0, "tab:blue", "tab:red"))
        ax.set_yscale("symlog", linthresh=1e-6)
        ax.axhline(0.0, color="black", lw=0.8)
        ax.set_xticks(range(len(with_m)), [s.result for s in with_m], rotation=60)
        ax.set_ylabel("margin (symlog; < 0 would be a violation)")
        ax.set_title("All observed margins per result")
        p = fig_dir / "theorem-margins.png"
        fig.savefig(p, dpi=110)
        plt.close(fig)
        paths.append(p)
    with_q = [s for s in summaries if any(np.isfinite(s.ratios)) and s.ratios]
    if with_q:
        fig, ax = plt.subplots(figsize=(11, 4.5), constrained_layout=True)
        rng = np.random.default_rng(1)
        for i, s in enumerate(with_q):
            v = np.array([r for r in s.ratios if np.isfinite(r) and r > 0])
            if v.size:
                ax.scatter(i + rng.uniform(-0.25, 0.25, v.size), v, s=8, alpha=0.5)
        ax.set_yscale("log")
        ax.set_xticks(range(len(with_q)), [s.result for s in with_q], rotation=60)
        ax.set_ylabel("observed ratio (log)")
        ax.set_title("Observed ratios per result (Lipschitz quotient growth, bound / actual, "
                     "residuals; see each result's checks)")
        p = fig_dir / "theorem-ratios.png"
        fig.savefig(p, dpi=110)
        plt.close(fig)
        paths.append(p)
    with_r = [s for s in summaries if s.rates]
    if with_r:
        fig, ax = plt.subplots(figsize=(8, 4), constrained_layout=True)
        for i, s in enumerate(with_r):
            ax.scatter(np.full(len(s.rates), i), s.rates, alpha=0.6)
        ax.axhline(1.0, color="black", ls=":", lw=1)
        ax.set_xticks(range(len(with_r)), [s.result for s in with_r])
        ax.set_ylabel("fitted rate per iteration")
        ax.set_title("Fitted linear rates (below 1: geometric convergence)")
        p = fig_dir / "theorem-rates.png"
        fig.savefig(p, dpi=110)
        plt.close(fig)
        paths.append(p)
    return paths


def _markdown(summaries, profile, elapsed, repro, figs, pytest_tail) -> str:
    ok = sum(s.ok for s in summaries)
    lines = [
        "# Theorem checks",
        "",
        f"Generated by `lqverify report --profile {profile}` in {elapsed:.0f} s. Each result of "
        "Zhang, Yang & Başar (NeurIPS 2019) has a hypothesis property-test module in "
        "`property_tests/`; the numbers below are what those tests observed (instances are "
        "recorded per checked instance; *broken* are deliberately wrong inputs that the same "
        "check must reject). *Worst margin* is the smallest slack an instance had in its "
        "inequality, in the units its module states (mostly relative); values of order "
        "−1e−16 are rounding and lie inside the check's stated tolerance. *Max ratio* is the "
        "largest observed ratio (Lipschitz-quotient growth, observed/bound, residual, …). "
        "This table takes both over all checks of a result; the section of each result "
        "breaks them down per check, where each has one meaning. Seeds: hypothesis prints a "
        "reproduction blob on failure; the settings of each profile are in `property_tests/conftest.py`.",
        "",
        f"**{ok} of {len(summaries)} results pass** (all tests green, every instance passed, "
        "every broken variant rejected).",
        "",
    ]
    cex = [s for s in summaries if any(failed for _, _, failed in s.counterexamples)]
    if cex:
        lines += [
            "**Counterexamples to the paper's statements** (kept as explicit examples; the "
            "property tests check a corrected statement, see each result): "
            + ", ".join(s.result for s in cex) + ".",
            "",
        ]
    lines += [
        "| result | label | module | tests | instances (passed) | broken rejected | "
        "worst margin | max ratio | fitted rates | counterexamples |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for s in summaries:
        rates = _fmt_rates(s.rates)
        tests = f"{s.tests_passed} passed" + (f", **{s.tests_failed} failed**" if s.tests_failed else "")
        lines.append(
            f"| {s.result} | `{s.label}` | `{s.module}` | {tests} | {s.instances} "
            f"({s.instances_passed}) | {s.broken_rejected}/{s.broken} | {_fmt(s.worst_margin)} | "
            f"{_fmt(s.max_ratio)} | {rates} | "
            f"{sum(f for _, _, f in s.counterexamples) or '—'} |")
    lines += ["", "## Figures", ""]
    for p in figs:
        lines.append(f"![{p.stem}](figures/{p.name})")
    lines += ["", "## Results", ""]
    for s in summaries:
        lines += [f"### {s.result} (`{s.label}`)", ""]
        if s.docstring:
            lines += [_rst_to_md(s.docstring.strip()), ""]
        else:
            lines += ["*No property-test module.*", ""]
        if s.per_check:
            lines += ["| check | instances (passed) | worst margin | max ratio | fitted rates |",
                      "|---|---|---|---|---|"]
            for name, c in s.per_check.items():
                lines.append(f"| {_md_cell(name)} | {c.instances} ({c.instances_passed}) | "
                             f"{_fmt(c.worst_margin)} | {_fmt(c.max_ratio)} | {_fmt_rates(c.rates)} |")
            lines.append("")
        lines.append(f"Instances: {s.instances} ({s.instances_passed} passed); broken variants "
                     f"rejected: {s.broken_rejected}/{s.broken}; worst margin "
                     f"{_fmt(s.worst_margin)}; max ratio {_fmt(s.max_ratio)}"
                     + (f"; fitted rates {_fmt_rate(min(s.rates))} to {_fmt_rate(max(s.rates))}"
                        if s.rates else "")
                     + ".")
        if s.unchecked:
            lines.append("Not checked (the check could not be made on these instances): "
                         + "; ".join(f"{k} ({v})" for k, v in s.unchecked.items()))
            lines.append("")
        for f in s.failures:
            lines.append(f"- **failure**: {f}")
        for check, inst, failed in s.counterexamples:
            verdict = "statement fails" if failed else "statement holds here"
            lines.append(f"- **counterexample to the paper** ({verdict}): {check} — {inst}")
        lines.append("")
    if repro is not None:
        lines += ["## Reproduction of Section 6 and Appendix C", "",
                  f"All 18 runs reached the NE: {'yes' if repro.all_reached_ne else 'NO'} "
                  f"(see `{DATA_DIR}/reproduction/summary.md`).", ""]
        for p in repro.figures:
            lines.append(f"![{p.stem}]({DATA_DIR}/reproduction/{p.name})")
        lines.append("")
    lines += ["## pytest", "", "Outcome of the run (every test is in the JUnit XML "
              f"`{DATA_DIR}/property-tests.xml` that the run writes; git ignores it):", "",
              "```", pytest_tail.strip(), "```", ""]
    return "\n".join(lines)


#: A pytest ``-v`` line that reports one finished test.
_TEST_LINE = re.compile(r"^(\S+::\S+)\s+(PASSED|FAILED|ERROR|SKIPPED|XFAIL|XPASS)\b.*?(\[\s*\d+%\])?\s*$")
#: The same line from pytest-xdist: ``[gw0] [ 42%] PASSED path::test``.
_XDIST_LINE = re.compile(
    r"^\[gw\d+\]\s+(\[\s*\d+%\])\s+(PASSED|FAILED|ERROR|SKIPPED|XFAIL|XPASS)\s+(\S+::\S+)")


def _test_line(line: str) -> tuple[str, str, str] | None:
    """``(test, outcome, "[ nn%]")`` of a verbose pytest line, with or
    without pytest-xdist; None for other lines."""
    m = _TEST_LINE.match(line)
    if m:
        return m.group(1), m.group(2), m.group(3) or ""
    m = _XDIST_LINE.match(line)
    if m:
        return m.group(3), m.group(2), m.group(1)
    return None


def _pytest_invocation(tests_dir: Path, junit: Path, workdir: Path,
                       workers: str | None = None) -> tuple[list[str], Path, dict[str, str]]:
    """The pytest command line for ``tests_dir``, its working directory and
    the environment variables it adds.

    In a checkout (``pyproject.toml`` next to ``tests_dir``) pytest runs from
    the checkout's root with the project's configuration, as ``make test``
    does.  Anywhere else -- the copy a wheel installs in site-packages -- the
    run is isolated from what is around it and writes nothing next to the
    tests:

    * ``-c lqverify/_report_pytest.ini`` and ``--rootdir``/``--confcutdir``
      ``tests_dir``: no ``pytest.ini``, ``pyproject.toml``, ``setup.cfg``,
      ``tox.ini`` or ``conftest.py`` of the folders around the environment
      applies, only ``tests_dir/conftest.py`` (the hypothesis profiles);
    * the working directory is ``workdir`` (the report's data folder), where
      hypothesis keeps its example database (``.hypothesis/``, profile
      ``thorough``);
    * ``PYTHONDONTWRITEBYTECODE=1``: pytest does not cache its rewritten test
      modules in ``__pycache__`` next to them;

    and, in both cases, ``-p no:cacheprovider``: no ``.pytest_cache``.
    """
    cmd = [sys.executable, "-m", "pytest", "-v", "-p", "no:cacheprovider"]
    if workers is not None:
        cmd += ["-n", workers]  # pytest-xdist
    if (tests_dir.parent / "pyproject.toml").is_file():
        return cmd + [str(tests_dir), f"--junitxml={junit}"], tests_dir.parent, {}
    cmd += ["-c", str(Path(__file__).resolve().parent / PYTEST_INI), f"--rootdir={tests_dir}",
            f"--confcutdir={tests_dir}", str(tests_dir), f"--junitxml={junit}"]
    return cmd, workdir, {"PYTHONDONTWRITEBYTECODE": "1"}


def _run_pytest(tests_dir: Path, junit: Path, env: dict[str, str],
                progress: TextIO | None, workers: str | None = None) -> list[str]:
    """Run pytest on ``tests_dir``; echo each finished test to ``progress``.

    Returns pytest's output lines (the report quotes its summary).
    """
    cmd, cwd, extra = _pytest_invocation(tests_dir, junit, junit.parent, workers)
    # pytest names each test relative to its working directory: outside a
    # checkout that is "../../venv/lib/.../_property_tests/test_x.py::...";
    # announce it relative to the tests' parent, as in a checkout.
    long, short = os.path.relpath(tests_dir, cwd) + os.sep, tests_dir.name + os.sep
    lines: list[str] = []
    start = time.perf_counter()
    with subprocess.Popen(cmd, cwd=cwd, env=dict(env, **extra), stdout=subprocess.PIPE,
                          stderr=subprocess.STDOUT, text=True, bufsize=1) as proc:
        assert proc.stdout is not None
        for line in proc.stdout:
            lines.append(line)
            m = _test_line(line)
            if progress is not None and m:
                test, outcome, pct = m[0], m[1], m[2].strip()
                test = short + test[len(long):] if test.startswith(long) else test
                progress.write(f"lqverify report: {pct} {test} {outcome} "
                               f"({time.perf_counter() - start:.0f} s)\n")
                progress.flush()
    return lines


def _pytest_outcome(lines: list[str], *, max_lines: int = 40) -> str:
    """pytest's outcome: the short summary of failures (if any) and the
    final count line, without the warnings summary that precedes them."""
    text = [line.rstrip("\n") for line in lines if line.strip()]
    start = next((i for i in range(len(text) - 1, -1, -1)
                  if "short test summary info" in text[i]), len(text) - 1)
    out = text[max(start, 0):]
    if len(out) > max_lines:  # keep the final count line
        out = out[:max_lines - 2] + ["..."] + out[-1:]
    return "\n".join(out)


def run_report(out: str | os.PathLike[str], *, profile: str = "ci", overwrite: bool = False,
               reproduction: bool = True,
               tests_dir: str | os.PathLike[str] | None = None,
               progress: TextIO | None = None,
               workers: int | str | None = "auto") -> tuple[Path, list[ResultSummary]]:
    """Run the property checks (and the reproduction) and write the report.

    Writes ``out/theorem-checks.md``, its figures ``out/figures/theorem-*.png``
    and the raw data under ``out/theorem-checks-data/`` (observations,
    the pytest JUnit XML, the reproduction's results and figures), so that
    ``--out docs`` puts the report next to the other documentation.

    Parameters
    ----------
    out : str or os.PathLike
        The report's folder (created if needed).  Its
        ``theorem-checks-data/observations`` is emptied first.
    profile : {"ci", "thorough"}, default "ci"
        The hypothesis profile of the property tests (``HYPOTHESIS_PROFILE``).
    overwrite : bool, default False
        Replace an existing ``out/theorem-checks.md``.
    reproduction : bool, default True
        Also run the paper reproduction (:func:`lqverify.reproduce.reproduce`)
        into ``out/theorem-checks-data/reproduction`` (replacing it).
    tests_dir : str, os.PathLike or None, default None
        The property-test folder; ``None`` is :func:`find_property_tests` (the
        checkout's ``property_tests``, else the installed copy).
    progress : file or None, default None
        A text stream (the CLI passes stderr) on which each finished test
        and each reproduction run is announced as one line: the thorough
        profile takes about 20 minutes.  ``None`` announces nothing.
    workers : int, "auto" or None, default "auto"
        pytest-xdist processes (``-n``): ``"auto"`` one per core when
        pytest-xdist is installed (else serial), ``None`` or 1 serial.  The
        ci profile is derandomized, so the examples are the same either way.

    Returns
    -------
    path : pathlib.Path
        The path of ``theorem-checks.md``.
    summaries : list of ResultSummary
        One per entry of :data:`RESULTS`, in that order.

    Raises
    ------
    FileExistsError
        If ``out/theorem-checks.md`` exists and ``overwrite`` is false.
    InvalidOptionError
        Unknown profile, pytest (or, for ``workers > 1``, pytest-xdist) not
        installed, a bad ``workers``, or no property tests.
    """
    if profile not in PROFILES:
        raise InvalidOptionError(f"profile must be one of {', '.join(PROFILES)}; got {profile!r}")
    n = _xdist_workers(workers)
    # absolute before anything runs: pytest runs in the checkout's root (or
    # the data folder), and a relative --out is the caller's, not theirs
    out = Path(out).absolute()
    md = out / "theorem-checks.md"
    if md.exists() and not overwrite:
        raise FileExistsError(f"refusing to overwrite {str(md)!r} (use --force)")
    _require_pytest()
    tests_dir = find_property_tests() if tests_dir is None else Path(tests_dir).absolute()
    data = out / DATA_DIR
    obs_dir = data / "observations"
    if obs_dir.exists():
        shutil.rmtree(obs_dir)
    obs_dir.mkdir(parents=True)
    junit = data / "property-tests.xml"
    # Unbuffered, so that each finished test reaches the progress stream at once.
    env = dict(os.environ, HYPOTHESIS_PROFILE=profile, LQVERIFY_REPORT_DIR=str(obs_dir),
               PYTHONUNBUFFERED="1")
    start = time.perf_counter()
    lines = _run_pytest(tests_dir, junit, env, progress, n)
    tail = _pytest_outcome(lines)
    repro = None
    if reproduction:
        from .reproduce import reproduce

        def announce(label: str) -> None:
            if progress is not None:
                progress.write(f"lqverify report: reproduction {label} "
                               f"({time.perf_counter() - start:.0f} s)\n")
                progress.flush()

        repro = reproduce(data / "reproduction", overwrite=True, progress=announce)
    elapsed = time.perf_counter() - start
    summaries = _summaries(tests_dir, obs_dir, junit)
    figs = _figures(summaries, out / "figures")
    text = _markdown(summaries, profile, elapsed, repro, figs, tail)
    md.write_text(text + _kept_sections(md), encoding="utf-8")
    return md, summaries


#: Sections of ``theorem-checks.md`` written by other tools (the mutation
#: scores of ``tools/mutation.py``), kept when the report is regenerated.
KEPT_SECTIONS = (("<!-- mutation:begin -->", "<!-- mutation:end -->"),)


def _kept_sections(md: Path) -> str:
    if not md.exists():
        return ""
    old = md.read_text(encoding="utf-8")
    kept = ""
    for begin, end in KEPT_SECTIONS:
        i, j = old.find(begin), old.find(end)
        if 0 <= i < j:
            kept += "\n" + old[i:j + len(end)] + "\n"
    return kept


def _as_json(summaries: list[ResultSummary]) -> list[dict[str, Any]]:
    return [dict(result=s.result, label=s.label, module=s.module, ok=s.ok,
                 instances=s.instances, instances_passed=s.instances_passed, broken=s.broken,
                 broken_rejected=s.broken_rejected, worst_margin=s.worst_margin,
                 max_ratio=s.max_ratio, rates=s.rates,
                 checks={name: dict(instances=c.instances, instances_passed=c.instances_passed,
                                    worst_margin=c.worst_margin, max_ratio=c.max_ratio,
                                    rates=c.rates) for name, c in s.per_check.items()})
            for s in summaries]
