"""The theorem-check report (lqverify.report, ``lqverify report``), run end
to end on a small stand-in for ``property_tests``."""

import io
import json
import textwrap

import pytest

from lqverify.cli import main
from lqverify.report import DATA_DIR, RESULTS, _pytest_outcome, _rst_to_md, run_report

PASSING = '''
r"""Lemma 3 stand-in: the gradient identity.

.. math:: \\nabla C = 2 E \\Sigma

How it is checked: :func:`lqverify.gradcheck.check_gradient`.
"""
import json, os
from pathlib import Path


def _rec(**row):
    out = os.environ.get("LQVERIFY_REPORT_DIR")
    if out:
        row.setdefault("result", "Lemma 3")
        with (Path(out) / "lemma_3.jsonl").open("a") as fh:
            fh.write(json.dumps(row) + "\\n")


def test_holds():
    _rec(check="identity", passed=True, margin=0.5, ratio=2.0)
    _rec(check="identity", passed=True, margin=1e-3, ratio=3.0, rate=0.9)
    _rec(check="step factor", passed=True, margin=0.2, ratio=1e6)


def test_broken_is_rejected():
    _rec(check="broken: wrong sign", passed=False, broken=True)


def test_not_checkable():
    _rec(check="within the radius: not checked (radius 0)", passed=False, checked=False)


def test_counterexample_to_the_paper():
    _rec(check="paper's constant as stated", passed=False, counterexample=True,
         instance="Sigma0 = 1e4")
'''

FAILING = '''
"""Lemma 6 stand-in whose check fails."""
import json, os
from pathlib import Path


def test_fails():
    out = os.environ.get("LQVERIFY_REPORT_DIR")
    with (Path(out) / "lemma_6.jsonl").open("a") as fh:
        fh.write(json.dumps({"check": "identity", "passed": False, "margin": -0.25}) + "\\n")
        fh.write(json.dumps({"check": "broken", "passed": True, "broken": True}) + "\\n")
    assert False, "the identity does not hold"
'''


@pytest.fixture
def fake_tests(tmp_path):
    d = tmp_path / "property_tests"
    d.mkdir()
    (d / "test_lemma03_policy_grad.py").write_text(textwrap.dedent(PASSING))
    (d / "test_lemma06_cost_difference.py").write_text(textwrap.dedent(FAILING))
    return d


def test_report_summarizes_passing_failing_and_missing_modules(tmp_path, fake_tests):
    md, summaries = run_report(tmp_path / "out", tests_dir=fake_tests, reproduction=False)
    by = {s.result: s for s in summaries}
    assert [s.result for s in summaries] == [r[0] for r in RESULTS]
    l3, l6, l1 = by["Lemma 3"], by["Lemma 6"], by["Lemma 1"]
    assert l3.ok and (l3.tests_passed, l3.instances, l3.broken, l3.broken_rejected) == (4, 3, 1, 1)
    assert l3.unchecked == {"within the radius: not checked (radius 0)": 1}
    assert l3.counterexamples == [("paper's constant as stated", "Sigma0 = 1e4", True)]
    assert l3.worst_margin == pytest.approx(1e-3) and l3.max_ratio == 1e6 and l3.rates == [0.9]
    # Per check, the margins and ratios are not mixed across checks.
    ident, step = l3.per_check["identity"], l3.per_check["step factor"]
    assert (ident.instances, ident.worst_margin, ident.max_ratio, ident.rates) == (2, 1e-3, 3.0, [0.9])
    assert (step.instances, step.worst_margin, step.max_ratio, step.rates) == (1, 0.2, 1e6, [])
    # A failing test, a failed instance and an accepted broken variant each make it fail.
    assert not l6.ok and l6.tests_failed == 1 and l6.instances_passed == 0
    assert l6.broken == 1 and l6.broken_rejected == 0 and l6.worst_margin == -0.25
    assert "the identity does not hold" in l6.failures[0]
    assert not l1.ok and l1.tests_passed == 0  # no module: not a pass
    text = md.read_text()
    assert f"**1 of {len(RESULTS)} results pass**" in text
    assert "```math" in text and ":func:" not in text  # the docstring rendered as Markdown
    assert "*No property-test module.*" in text
    # The pytest section shows the outcome: the failed test and the count line.
    outcome = text.split("## pytest", 1)[1]
    assert "short test summary info" in outcome and "FAILED" in outcome
    assert "1 failed, 4 passed" in outcome
    assert "| identity | 2 (2) | 0.001 | 3 | 0.9 … 0.9 |" in text
    assert "| step factor | 1 (1) | 0.2 | 1e+06 | — |" in text
    assert "**Counterexamples to the paper's statements**" in text and "Sigma0 = 1e4" in text
    for name in ("theorem-instances", "theorem-margins", "theorem-worst-margins", "theorem-rates"):
        assert (tmp_path / "out" / "figures" / f"{name}.png").stat().st_size > 1000
        assert f"(figures/{name}.png)" in text
    assert (tmp_path / "out" / DATA_DIR / "observations" / "lemma_3.jsonl").exists()


def test_report_announces_each_finished_test(tmp_path, fake_tests):
    stream = io.StringIO()
    run_report(tmp_path, tests_dir=fake_tests, reproduction=False, progress=stream)
    lines = stream.getvalue().splitlines()
    assert len(lines) == 5  # the four Lemma 3 tests and the one Lemma 6 test
    assert all(line.startswith("lqverify report: [") for line in lines)
    # named relative to the tests' parent folder, not pytest's working directory
    assert sum(" property_tests/test_lemma06_cost_difference.py::test_fails FAILED" in line
               for line in lines) == 1
    assert sum(" PASSED (" in line for line in lines) == 4


def test_report_refuses_to_overwrite(tmp_path, fake_tests):
    run_report(tmp_path, tests_dir=fake_tests, reproduction=False)
    with pytest.raises(FileExistsError, match="--force"):
        run_report(tmp_path, tests_dir=fake_tests, reproduction=False)
    # the mutation section (tools/mutation.py) survives a regenerated report, once
    md = tmp_path / "theorem-checks.md"
    block = "<!-- mutation:begin -->\n## Mutation testing\n| a | b |\n<!-- mutation:end -->"
    md.write_text(md.read_text() + "\n" + block + "\n")
    run_report(tmp_path, tests_dir=fake_tests, reproduction=False, overwrite=True)
    assert md.read_text().count(block) == 1 and md.read_text().startswith("# ")


def test_cli_report_refuses_existing_report_and_unknown_profile(tmp_path, capsys):
    (tmp_path / "theorem-checks.md").write_text("mine")
    assert main(["report", "--out", str(tmp_path)]) == 2
    assert (tmp_path / "theorem-checks.md").read_text() == "mine"
    assert "refusing to overwrite" in capsys.readouterr().err
    assert main(["report", "--profile", "quick"]) == 2
    assert "invalid choice: 'quick'" in capsys.readouterr().err


def test_pytest_outcome_drops_warnings_and_keeps_the_count_line():
    lines = ["== warnings summary ==\n", "x.py: LinAlgWarning\n", "\n", "== 3 passed in 1s ==\n"]
    assert _pytest_outcome(lines) == "== 3 passed in 1s =="
    long = ["== short test summary info ==\n"] + [f"FAILED t{i}\n" for i in range(50)] + ["== 50 failed ==\n"]
    out = _pytest_outcome(long).splitlines()
    assert len(out) == 40 and out[0].startswith("== short") and out[-2:] == ["...", "== 50 failed =="]


def test_rst_math_block_becomes_fenced_math():
    text = _rst_to_md("Intro :class:`X`\n\n.. math:: a \\le b\n          c\n\nAfter.")
    assert text.splitlines() == ["Intro `X`", "", "```math", "a \\le b", "c", "```", "", "After."]


def test_cli_report_json_lists_every_result(tmp_path, fake_tests, monkeypatch, capsys):
    import lqverify.report as report

    monkeypatch.setattr(report, "find_property_tests", lambda: fake_tests)
    code = main(["report", "--out", str(tmp_path), "--no-reproduction"])
    out, err = capsys.readouterr()
    assert code == 1 and f"1 of {len(RESULTS)} results pass" in out and "Lemma 6" in out
    rows = json.loads((tmp_path / DATA_DIR / "theorem-checks.json").read_text())
    assert len(rows) == len(RESULTS) and sum(r["ok"] for r in rows) == 1
    lemma3 = next(r for r in rows if r["result"] == "Lemma 3")
    assert lemma3["checks"]["step factor"] == dict(instances=1, instances_passed=1,
                                                   worst_margin=0.2, max_ratio=1e6, rates=[])
    assert "lqverify report: [" in err  # progress goes to stderr, the summary to stdout


def test_xdist_progress_lines_are_parsed_and_workers_are_checked(monkeypatch):
    """`lqverify report --workers N` runs pytest-xdist: its verbose lines
    ("[gw0] [ 42%] PASSED path::test") are announced like serial ones, and
    N > 1 without pytest-xdist is refused with what to install."""
    import importlib.util

    from pathlib import Path

    from lqverify import report as R
    from lqverify.errors import InvalidOptionError

    assert R._test_line("[gw1] [ 42%] PASSED property_tests/test_a.py::test_b ") == (
        "property_tests/test_a.py::test_b", "PASSED", "[ 42%]")
    assert R._test_line("property_tests/test_a.py::test_b PASSED   [ 7%]") == (
        "property_tests/test_a.py::test_b", "PASSED", "[ 7%]")
    assert R._test_line("collected 78 items") is None
    assert R._xdist_workers(None) is None and R._xdist_workers(1) is None
    assert R._xdist_workers(3) == "3"
    cmd, _, _ = R._pytest_invocation(R.find_property_tests(), Path("j.xml"), Path("."), "3")
    assert cmd[cmd.index("-n") + 1] == "3"
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name, *a: None if name == "xdist" else real(name, *a))
    assert R._xdist_workers("auto") is None  # serial when xdist is missing
    with pytest.raises(InvalidOptionError, match="pytest-xdist, which is not installed"):
        R._xdist_workers(2)
    with pytest.raises(InvalidOptionError, match="workers must be"):
        R._xdist_workers(0)


def test_report_out_is_relative_to_the_callers_folder(tmp_path, monkeypatch):
    """`lqverify report --out rel/dir` from outside the checkout (issue 27): pytest
    runs in the checkout's root, so a relative --out handed to it put the XML
    and the observations there and the summary found none ("0 of N results
    pass").  Now everything lands under the caller's folder and the checkout
    is left as it was."""
    checkout = tmp_path / "checkout"
    tests = checkout / "property_tests"
    tests.mkdir(parents=True)
    (checkout / "pyproject.toml").write_text("[tool.pytest.ini_options]\n")
    (tests / "test_lemma03_policy_grad.py").write_text(textwrap.dedent(PASSING))
    before = sorted(p.relative_to(checkout) for p in checkout.rglob("*"))
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    md, summaries = run_report("rel/dir", tests_dir=tests, reproduction=False)
    assert md.resolve() == (elsewhere / "rel" / "dir" / "theorem-checks.md").resolve()
    assert {s.result: s for s in summaries}["Lemma 3"].ok
    assert "**1 of" in md.read_text()
    assert (elsewhere / "rel" / "dir" / DATA_DIR / "property-tests.xml").exists()
    after = sorted(p.relative_to(checkout) for p in checkout.rglob("*")
                   if "__pycache__" not in p.parts)
    assert after == before, set(after) - set(before)
