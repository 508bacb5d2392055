"""Bad options and output paths are refused before any work (issue 11,
group 1): exit 2, one line on stderr starting with ``lqverify COMMAND:``,
no computation (a spy on the game loader and on the heavy entry points),
nothing created or overwritten."""

import os
import sys
from pathlib import Path

import numpy as np
import pytest

from lqverify import cli


class Spy:
    def __init__(self):
        self.calls = []

    def __call__(self, *args, **kwargs):
        self.calls.append(args)
        raise AssertionError("work started before the options were checked")


@pytest.fixture
def spied(monkeypatch):
    spy = Spy()
    monkeypatch.setattr(cli, "load_game", spy)
    monkeypatch.setattr(cli, "solve_gare", spy)
    import lqverify.reproduce
    import lqverify.report

    monkeypatch.setattr(lqverify.reproduce, "reproduce", spy)
    monkeypatch.setattr(lqverify.report, "run_report", spy)
    return spy


#: (argv with {tmp} for the test's folder, setup, fragment of the message)
CASES = [
    ("run case1 --plot {tmp}/nodir/x.png", None, "directory"),
    ("run case1 --plot {tmp}/run.xyz", None, "unsupported extension"),
    ("run case1 --plot {tmp}/run", None, "unsupported extension"),
    ("run case1 --seed -5", None, "non-negative integer"),
    ("run case1 --seed x", None, "non-negative integer"),
    ("run case1 --json {tmp}/nodir/r.json", None, "does not exist"),
    ("run case1 --json {tmp}/exists.json", "file:exists.json", "refusing to overwrite"),
    ("run case1 --json {tmp}/adir", "dir:adir", "is a directory"),
    ("run case1 --json {tmp}/same.png --plot {tmp}/same.png", None, "same file"),
    ("run case1 --eta -1", None, "positive number"),
    ("run case1 --max-iter 0", None, "positive integer"),
    ("run case1 --method gda --inner-steps 3", None, "--inner-steps"),
    ("run case1 --method gda --zeta 0.1", None, "--zeta applies"),
    ("run case1 --zeta 0.1", None, "add --projection"),
    ("run case1 --alpha 0.1", None, "iterative inner solver"),
    ("run case1 --inner-tol 1e-9", None, "iterative inner solver"),
    ("run case1 --method gda --backtracking", None, "--backtracking applies to --method nested"),
    ("run case1 --method model-free --update gn", None, "no model-free version"),
    ("run case1 --method model-free --tol 1e-3", None, "--tol applies"),
    ("run case1 --method model-free --samples 0", None, "positive integer"),
    ("run case1 --method nested --horizon 50", None, "--horizon applies to --method model-free"),
    ("run case1 --method model-free --estimator three", None, "invalid choice"),
    ("certify case1 --claim nash -o {tmp}/nodir/n.json", None, "does not exist"),
    ("certify case1 --claim nash -o {tmp}/exists.json", "file:exists.json", "refusing to overwrite"),
    ("certify case1 --claim all -o {tmp}/exists.json", "file:exists.json", "not a directory"),
    ("certify case1 --claim all -o {tmp}/nodir/sub", None, "does not exist"),
    ("certify case1 --claim nash -o {tmp}/adir", "dir:adir", "is a directory"),
    ("certify case1 --claim nonsense -o {tmp}/c.json", None, "invalid choice"),
    ("certify case1 --claim nash --digits 0 -o {tmp}/c.json", None, "positive integer"),
    ("certify case1 --claim nonconvexity --seed -1 -o {tmp}/c.json", None, "non-negative"),
    ("certify case1 --claim nonconvexity -o {tmp}/c.json", None, "needs --search"),
    ("certify case1 --claim nonconvexity --search --canonical -o {tmp}/c.json", None, "exclude"),
    ("cases --write {tmp}/nodir/sub", None, "does not exist"),
    ("cases --write {tmp}/exists.json", "file:exists.json", "not a directory"),
    ("reproduce --out {tmp}/nodir/sub", None, "does not exist"),
    ("reproduce --out {tmp}/exists.json", "file:exists.json", "not a directory"),
    ("reproduce --seed -2", None, "non-negative"),
    ("report --out {tmp}/nodir/sub", None, "does not exist"),
    ("verify {tmp}/missing.json", None, "missing.json"),
    ("verify {tmp}/c.json --max-bytes 0", None, "positive integer"),
    ("solve", None, "required"),
]


@pytest.mark.parametrize("argv, setup, fragment", CASES, ids=[c[0].split(" {")[0] + f" #{i}"
                                                          for i, c in enumerate(CASES)])
def test_bad_option_or_path_exits_2_before_any_work(tmp_path, capsys, spied, argv, setup, fragment):
    if setup:
        kind, name = setup.split(":")
        if kind == "file":
            (tmp_path / name).write_text("keep me")
        else:
            (tmp_path / name).mkdir()
    before = sorted(os.listdir(tmp_path))
    contents = {p: (tmp_path / p).read_text() for p in before if (tmp_path / p).is_file()}
    code = cli.main(argv.format(tmp=tmp_path).split())
    out, err = capsys.readouterr()
    assert code == 2, (argv, err)
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1, err
    command = argv.split()[0]
    assert lines[0].startswith(f"lqverify {command}:"), lines[0]
    assert fragment in lines[0], lines[0]
    assert spied.calls == []  # nothing was computed
    assert sorted(os.listdir(tmp_path)) == before  # nothing created
    for p, text in contents.items():
        assert (tmp_path / p).read_text() == text  # nothing overwritten


def test_save_game_into_a_missing_folder_names_it(tmp_path):
    from lqverify import paper_case, save_game

    with pytest.raises(FileNotFoundError, match="does not exist"):
        save_game(paper_case(1), tmp_path / "nodir" / "g.json")
    assert not (tmp_path / "nodir").exists()


def test_good_outputs_are_still_written(tmp_path, capsys):
    out = tmp_path / "new"  # created: the last component of --write
    assert cli.main(["cases", "--write", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["case1.json", "case2.json"]
    assert cli.main(["run", "case1", "--max-iter", "3", "--json", str(tmp_path / "r.json"),
                     "--plot", str(tmp_path / "r.pdf")]) in (0, 1)
    assert (tmp_path / "r.json").exists() and (tmp_path / "r.pdf").exists()


def test_every_option_has_help_text():
    import argparse

    parser = cli.build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    missing = []
    for name, p in sub.choices.items():
        for action in p._actions:
            if isinstance(action, argparse._HelpAction):
                continue
            if not action.help:
                missing.append(f"{name} {'/'.join(action.option_strings) or action.dest}")
    assert missing == []


def test_solve_json_is_compact_and_parses(tmp_path, capsys):
    import json

    from lqverify import save_game
    from lqverify.generators import random_game

    game, _ = random_game(1, d=20, m1=2, m2=2)
    path = tmp_path / "g.json"
    save_game(game, path)
    assert cli.main(["solve", str(path), "--json"]) == 0
    text = capsys.readouterr().out
    data = json.loads(text)
    assert len(data["P"]) == 20 and len(data["P"][0]) == 20
    # one line per matrix row (P: 20, K: 2, L: 2), not one per number
    assert len(text.splitlines()) < 120


def test_numerical_warnings_are_one_line_not_a_leak(monkeypatch, capsys):
    import warnings

    from scipy.linalg import LinAlgWarning

    real = cli.solve_gare

    def noisy(*args, **kwargs):
        for _ in range(18):
            warnings.warn("Ill-conditioned matrix (rcond=1e-17): result may not be accurate.",
                          LinAlgWarning)
        return real(*args, **kwargs)

    monkeypatch.setattr(cli, "solve_gare", noisy)
    assert cli.main(["solve", "case1"]) == 0
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "18 numerical warning(s)" in lines[0] and "LinAlgWarning" in lines[0]
    assert "site-packages" not in err and lines[0].startswith("lqverify solve: note:")


def test_report_without_pytest_or_property_tests_says_what_to_install(tmp_path, capsys, monkeypatch):
    import importlib.util

    import lqverify.report as report

    real_find_spec = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name, *a: None if name == "pytest" else real_find_spec(name, *a))
    assert cli.main(["report", "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    # the exact command for this environment
    assert f"{sys.executable} -m pip install 'lqverify[test]'" in err
    assert len(err.strip().splitlines()) == 1 and err.startswith("lqverify report: ")
    assert not (tmp_path / "r").exists()
    monkeypatch.setattr(importlib.util, "find_spec", real_find_spec)
    # an installed package without the property tests (not from a wheel of
    # this repository): no lqverify/_property_tests, no property_tests
    # beside the package nor in the cwd
    monkeypatch.setattr(report, "__file__", str(tmp_path / "site" / "lqverify" / "report.py"))
    monkeypatch.chdir(tmp_path)
    assert cli.main(["report", "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    assert "no property tests to run" in err and "_property_tests" in err and "checkout" in err
    assert len(err.strip().splitlines()) == 1
    assert not (tmp_path / "r").exists()


def test_run_on_a_game_without_value_gives_the_game_level_reason(tmp_path, capsys):
    import numpy as np

    from lqverify import ZeroSumLQGame, save_game

    g = ZeroSumLQGame(A=0.9 * np.eye(2), B=np.eye(2)[:, :1], C=3 * np.ones((2, 1)), Q=np.eye(2),
                      Ru=1.0, Rv=0.01)
    path = tmp_path / "g.json"
    save_game(g, path)
    assert cli.main(["run", str(path)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no saddle point" in err[0] and "Assumption 1 (i) fails" in err[0]
    assert "Gauss-Newton" not in err[0] and "preconditioner" not in err[0]


def test_top_level_entry_points_are_lazy_and_exported():
    import subprocess
    import sys

    code = ("import sys, lqverify; assert 'cvxpy' not in sys.modules; "
            "from lqverify import project, run, verify; "
            "import lqverify.projections, lqverify.algorithms, lqverify.certificates; "
            "assert project is lqverify.projections.project and run is lqverify.algorithms.run "
            "and verify is lqverify.certificates.verify; "
            "assert set(['project', 'run', 'verify']) <= set(lqverify.__all__); print('ok')")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.stdout.strip() == "ok", out.stderr


def test_run_model_free_from_the_cli_is_algorithm_3_with_the_same_seed(tmp_path, capsys):
    """`lqverify run --method model-free` runs model_free_nested with the
    flags mapped to its options; same seed, same result as the API."""
    import json

    from lqverify import paper_case
    from lqverify.algorithms import model_free_nested

    out = tmp_path / "mf.json"
    argv = ("run case1 --method model-free --max-iter 2 --inner-steps 2 --samples 8 "
            f"--horizon 40 --seed 3 --no-progress --json {out}").split()
    assert cli.main(argv) == 0  # no stopping test: completing the iterations is success
    text = capsys.readouterr().out
    assert text.startswith("model-free/npg on case1: max_iterations after 2 iterations")
    assert "rollouts simulated" in text
    saved = json.loads(out.read_text())
    api = model_free_nested(paper_case(1), update="npg", iterations=2, inner_iterations=2,
                            n_samples=8, horizon=40, seed=3)
    assert saved["method"] == "model_free_nested"
    assert saved["L"] == api.L.tolist() and saved["K"] == api.K.tolist()


def test_numerical_warnings_are_kept_in_the_result_and_summarized_once(monkeypatch, capsys):
    """Warnings raised inside solve_gare are the result's diagnostics
    (sol.warnings, and "warnings" in solve --json), summarized by one
    NumericalWarning, and one stderr line in the CLI."""
    import json
    import warnings

    from scipy.linalg import LinAlgWarning

    import lqverify.riccati.gare as gare
    from lqverify import paper_case, solve_gare
    from lqverify.errors import NumericalWarning

    real = gare.solve_dare

    def noisy(*args, **kwargs):
        for _ in range(5):
            warnings.warn("Ill-conditioned matrix (rcond=1e-17)", LinAlgWarning)
        warnings.warn("overflow encountered in matmul", RuntimeWarning)
        return real(*args, **kwargs)

    monkeypatch.setattr(gare, "solve_dare", noisy)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        sol = solve_gare(paper_case(1))
    assert sol.warnings == ("LinAlgWarning: Ill-conditioned matrix (rcond=1e-17) (x5)",
                            "RuntimeWarning: overflow encountered in matmul")
    assert [w.category for w in caught] == [NumericalWarning]
    assert "6 numerical warning(s)" in str(caught[0].message)
    assert cli.main(["solve", "case1", "--json"]) == 0
    out, err = capsys.readouterr()
    assert json.loads(out)["warnings"] == list(sol.warnings)
    assert len(err.strip().splitlines()) == 1 and "numerical warning" in err
    # A clean solve has none, and emits none.
    monkeypatch.setattr(gare, "solve_dare", real)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert solve_gare(paper_case(1)).warnings == ()


@pytest.mark.parametrize("runner, options", [
    ("nested_gradient", dict(max_iter=2)),
    ("alternating_gradient", dict(max_iter=2)),
    ("gradient_descent_ascent", dict(max_iter=2)),
    ("model_free_nested", dict(iterations=1, inner_iterations=1, n_samples=4, horizon=20)),
])
def test_every_run_keeps_its_warnings(runner, options):
    import warnings

    import lqverify.algorithms as algorithms
    from lqverify import paper_case
    from lqverify.errors import NumericalWarning

    def callback(i, row):
        warnings.warn(f"step {i} lost precision", RuntimeWarning)

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        r = getattr(algorithms, runner)(paper_case(1), callback=callback, **options)
    assert r.warnings and r.warnings[0] == "RuntimeWarning: step 0 lost precision"
    assert r.to_dict()["warnings"] == list(r.warnings)
    assert [w.category for w in caught] == [NumericalWarning]


#: Inputs a command must load before it can judge them (groups 4 and 7): a
#: file that is not a JSON game is bad input (exit 2); a valid game that
#: fails a condition is reported as such (exit 1); one line either way, and
#: no output file is created.  (file name, content, argv, exit, fragment)
INPUT_CASES = [
    ("g.yaml", "A: [[0.9]]\n", "solve {g}", 2, "is a YAML file: lqverify reads only JSON"),
    ("g.npz", b"PK\x03\x04\xff\xfe", "run {g} --json {tmp}/r.json", 2, "reads only JSON game files"),
    ("g.json", '{"A": [[1]],}', "certify {g} --claim nash -o {tmp}/c.json", 2, "not valid JSON"),
    ("g.json", '{"A": 0.5, "B": 1, "C": 1, "Q": -1, "Ru": 1, "Rv": 1}', "solve {g}", 2,
     "Q must be positive semidefinite"),
    ("g.json", '{"A": [[1.2, 0], [0, 0.5]], "B": [1, 1], "C": [0.1, 0.1], '
               '"Q": [[0, 0], [0, 1]], "Ru": 1, "Rv": 10}', "run {g} --json {tmp}/r.json", 1,
     "(Q, A) is not detectable"),
    ("g.json", '{"A": [[0.9, 0], [0, 0.9]], "B": [1, 0], "C": [3, 3], "Q": [[1, 0], [0, 1]], '
               '"Ru": 1, "Rv": 0.01}', "run {g} --plot {tmp}/r.png", 1, "no saddle point"),
    ("g.json", '{"A": [[1.5]], "B": [[0]], "C": [[0]], "Q": 1, "Ru": 1, "Rv": 1}',
     "certify {g} --claim stabilizing -o {tmp}/c.json", 1, "no stabilizing solution"),
    ("g.json", '{"A": 0.5, "B": 1, "C": 1, "Q": 1, "Ru": 1, "Rv": 1}',
     "certify {g} --claim nash --K [[3]] -o {tmp}/c.json", 1, "does not stabilize A - B K"),
]


@pytest.mark.parametrize("name, content, argv, code, fragment", INPUT_CASES,
                         ids=[f"{c[2].split()[0]} #{i}" for i, c in enumerate(INPUT_CASES)])
def test_bad_or_failing_games_are_one_line(tmp_path, capsys, name, content, argv, code, fragment):
    game = tmp_path / name
    game.write_bytes(content if isinstance(content, bytes) else content.encode())
    before = sorted(os.listdir(tmp_path))
    assert cli.main(argv.format(g=game, tmp=tmp_path).split()) == code
    err = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert len(err) == 1 and err[0].startswith(f"lqverify {argv.split()[0]}:"), err
    assert fragment in err[0], err[0]
    assert sorted(os.listdir(tmp_path)) == before


# -- issue 27, "Also seen": each row failed on the behaviour before the fix ------

_UNSTABILIZABLE_BY_U = ('{"A": [[1.5, 0], [0, 0.5]], "B": [[0], [1]], "C": [[0.1], [0.1]], '
                        '"Q": [[1, 0], [0, 1]], "Ru": 1, "Rv": 10}')
_UNSTABILIZABLE = '{"A": [[1.5]], "B": [[0]], "C": [[0]], "Q": 1, "Ru": 1, "Rv": 1}'


def _near_boundary_game(tmp):
    from lqverify import save_game
    from lqverify.engineer_games import engineer_game

    # its GARE is solved (residual 4e-16) while Newton from the LQR start
    # does not reach a solution: the cross-check is inconclusive
    return str(save_game(engineer_game(4, family="near-boundary"), tmp / "nb.json"))


#: (id, game file content or a callable writing one, argv, exit, must contain, must not contain)
ALSO_SEEN = [
    ("cross-check-inconclusive", _near_boundary_game, "solve {g} --cross-check", 0,
     ["cross-check: inconclusive", "neither confirms nor contradicts P*"], ["did not converge"]),
    ("solve-names-the-mode-u", _UNSTABILIZABLE_BY_U, "solve {g}", 1,
     ["the mode 1.5 of A", "cannot be moved by u"], []),
    ("solve-names-the-mode-uv", _UNSTABILIZABLE, "solve {g}", 1,
     ["the mode 1.5 of A", "moved by neither u nor v"],
     ["no stabilizing solution (no stabilizing solution"]),
    ("option-before-command", None, "--json solve case1", 2,
     ["options go after the command: lqverify solve case1 --json"], []),
    ("verify-shows-what-the-number-is", None, "verify {tmp}/nash.json", 0,
     ["L_in_Omega_underline", "lambda_min(M) >= ", "proven by the rounding-error bound"],
     ["(L in Omega_underline)  margin"]),
    ("continuous-time-file", '{"A": [[-1.0]], "B": [[1]], "C": [[1]], "Q": 1, "Ru": 1, "Rv": 1, '
     '"dt": 0}', "solve {g}", 2, ["continuous-time system", "control.c2d"], []),
]


@pytest.mark.parametrize("content, argv, code, present, absent", [r[1:] for r in ALSO_SEEN],
                         ids=[r[0] for r in ALSO_SEEN])
def test_also_seen_messages(tmp_path, capsys, content, argv, code, present, absent):
    game = ""
    if callable(content):
        game = content(tmp_path)
    elif content is not None:
        game = str(tmp_path / "g.json")
        Path(game).write_text(content)
    if "nash.json" in argv:
        assert cli.main(["certify", "case1", "--claim", "nash", "-o",
                         str(tmp_path / "nash.json")]) == 0
        capsys.readouterr()
    assert cli.main(argv.format(g=game, tmp=tmp_path).split()) == code
    out = capsys.readouterr()
    text = out.out + out.err
    for fragment in present:
        assert fragment in text, (fragment, text)
    for fragment in absent:
        assert fragment not in text, (fragment, text)


def test_solve_json_keys_are_the_documented_ones(capsys):
    """docs/index.md listed 11 of solve --json's 18 keys (issue 27)."""
    import json
    import re

    assert cli.main(["solve", "case1", "--json", "--cross-check"]) == 0
    data = json.loads(capsys.readouterr().out)
    doc = (Path(__file__).resolve().parent.parent / "docs" / "index.md").read_text()
    para = doc[doc.index("`--json` prints one object"):]
    para = para[:para.index("\n\n")]
    named = set(re.findall(r"`([A-Za-z_0-9]+)`", para))
    keys = set(data) | set(data["assumption"]) | set(data["cross_check"])
    assert keys <= named, sorted(keys - named)


def test_game_files_keep_their_sample_time(tmp_path):
    """to_statespace() lost the sample time and a file could not carry one (issue 27)."""
    import control

    from lqverify import ZeroSumLQGame, load_game, save_game

    sys_d = control.c2d(control.ss([[0.0, 1.0], [-1.0, -0.2]], [[0.0, 0.0], [1.0, 0.3]],
                                   np.eye(2), 0), 0.05)
    g = ZeroSumLQGame.from_statespace(sys_d, m1=1, Q=np.eye(2), Ru=1.0, Rv=10.0)
    assert g.dt == 0.05 and g.to_statespace().dt == 0.05
    path = save_game(g, tmp_path / "g.json")
    h = load_game(path)
    assert h.dt == 0.05 and h == g and h.to_statespace().dt == 0.05
    text = path.read_text()
    assert text.count("\n") == 15, text      # one row per line (it was one number per line)
    assert ZeroSumLQGame.from_statespace(h.to_statespace(), m1=1, Q=h.Q, Ru=h.Ru, Rv=h.Rv) == g
    # without a sample time, dt stays unspecified (python-control's dt=True)
    assert load_game("case1").dt is None and load_game("case1").to_statespace().dt is True
