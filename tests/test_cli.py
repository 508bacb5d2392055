"""The command line: output, exit codes, one-line errors."""

import json
import subprocess
import sys

import numpy as np
import pytest

from lqverify.cli import main
from lqverify.game import game_to_dict, paper_case

from tests.bad_games import BAD_GAME_FILES, case1_dict


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def assert_one_line_error(err):
    assert "Traceback" not in err
    assert len(err.strip().splitlines()) == 1, err


@pytest.mark.parametrize("make, message", [c[1:] for c in BAD_GAME_FILES],
                         ids=[c[0] for c in BAD_GAME_FILES])
def test_bad_game_files_exit_2(tmp_path, capsys, make, message):
    path = tmp_path / "bad.json"
    path.write_text(make(case1_dict()))
    code, out, err = run(capsys, "solve", str(path))
    assert code == 2
    assert_one_line_error(err)
    assert message in err
    assert out == ""


def test_missing_game_file_exit_2(tmp_path, capsys):
    code, _, err = run(capsys, "solve", str(tmp_path / "none.json"))
    assert code == 2 and "no game file" in err and "case1, case2" in err
    assert_one_line_error(err)


@pytest.mark.parametrize("argv, message", [
    ([], "a command is required"),
    (["solve"], "the following arguments are required: GAME"),
    (["solve", "case1", "--bogus"], "unrecognized arguments: --bogus"),
    (["frobnicate"], "invalid choice: 'frobnicate'"),
])
def test_usage_errors_exit_2(capsys, argv, message):
    code, _, err = run(capsys, *argv)
    assert code == 2 and message in err
    assert_one_line_error(err)


def test_solve_case1_human(capsys):
    code, out, err = run(capsys, "solve", "case1")
    assert code == 0 and err == ""
    assert "23.765824" in out and "(ii) holds" in out and "0.8739" in out


def test_solve_json_keys(capsys):
    code, out, _ = run(capsys, "solve", "case2", "--json")
    assert code == 0
    data = json.loads(out)
    for key in ("P", "K", "L", "value", "spectral_radius", "riccati_residual", "assumption"):
        assert key in data
    a = data["assumption"]
    assert a["i"] is True and a["ii"] is False
    assert round(a["Q_minus_LtRvL_min_eig"], 4) == -0.0011
    assert a["P_min_eig"] > 0 and a["Rv_minus_CtPC_min_eig"] > 0
    np.testing.assert_array_equal(np.round(data["P"], 4)[0], [6.0173, 5.6702, -0.0071])


def _write(tmp_path, game, name="g.json"):
    path = tmp_path / name
    path.write_text(json.dumps(game_to_dict(game)))
    return path


def test_small_Rv_exits_1_naming_condition(tmp_path, capsys):
    path = _write(tmp_path, paper_case(1).replace(Rv=[[1e-5]]))
    code, out, err = run(capsys, "solve", str(path))
    assert code == 1
    assert_one_line_error(err)
    assert "Assumption 1 (i) fails: Rv - C^T P* C is not positive definite" in err
    assert "lambda_min = -8.6" in err  # by how much
    code, out, _ = run(capsys, "solve", str(path), "--json")
    assert code == 1 and json.loads(out)["assumption"]["i"] is False


def test_non_stabilizable_exits_1(tmp_path, capsys):
    from lqverify import ZeroSumLQGame

    game = ZeroSumLQGame(A=np.diag([2.0, 0.5]), B=[[0.0], [1.0]], C=[[0.0], [1.0]],
                         Q=np.eye(2), Ru=[[1.0]], Rv=[[1.0]])
    code, out, err = run(capsys, "solve", str(_write(tmp_path, game)))
    assert code == 1 and out == ""
    assert_one_line_error(err)
    assert "no stabilizing solution" in err and "stabilizable" in err


def test_cases_list_and_write(tmp_path, capsys):
    code, out, _ = run(capsys, "cases")
    assert code == 0 and "case1" in out and "case2" in out
    target = tmp_path / "games"
    code, out, _ = run(capsys, "cases", "--write", str(target))
    assert code == 0 and (target / "case1.json").exists()
    code, out, _ = run(capsys, "solve", str(target / "case2.json"))
    assert code == 0
    # Never overwrite what is there without being asked.
    (target / "case1.json").write_text("mine")
    code, _, err = run(capsys, "cases", "--write", str(target))
    assert code == 2 and "refusing to overwrite" in err and "--force" in err
    assert (target / "case1.json").read_text() == "mine"
    code, _, _ = run(capsys, "cases", "--write", str(target), "--force")
    assert code == 0 and json.loads((target / "case1.json").read_text())["name"] == "case1"


def test_console_script_runs():
    proc = subprocess.run([sys.executable, "-m", "lqverify", "solve", "case1", "--json"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["assumption"]["ii"] is True
    proc = subprocess.run([sys.executable, "-m", "lqverify", "solve", "/nonexistent.json"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr


def test_run_writes_json_and_plot(tmp_path, capsys):
    js, png = tmp_path / "run.json", tmp_path / "run.png"
    code, out, err = run(capsys, "run", "case1", "--method", "gda", "--update", "npg",
                         "--seed", "3", "--json", str(js), "--plot", str(png))
    assert code == 0, err
    assert "converged" in out
    data = json.loads(js.read_text())
    for key in ("converged", "iterations", "K", "L", "history"):
        assert key in data
    assert isinstance(data["history"]["cost"], list) and len(data["history"]["cost"]) > 1
    assert data["options"]["seed"] == 3
    assert png.read_bytes().startswith(b"\x89PNG")
    # Never overwrite without being asked.
    code, _, err = run(capsys, "run", "case1", "--json", str(js))
    assert code == 2 and "refusing to overwrite" in err
    assert json.loads(js.read_text())["method"] == "gda"


def test_run_failure_exits_1(capsys):
    code, out, err = run(capsys, "run", "case1", "--method", "gda", "--update", "pg",
                         "--max-iter", "2")
    assert code == 1 and "max_iterations" in out
    assert_one_line_error(err)
    assert "stopped after max_iter = 2" in err


@pytest.mark.parametrize("argv, message, expected", [
    (["run", "case1", "--method", "gda", "--inner", "exact"], "--inner applies to --method nested", 2),
    (["run", "case1", "--method", "gda", "--inner-steps", "3"], "--inner-steps applies to --method alternating", 2),
    (["run", "case1", "--eta", "-1"], "expected a positive number", 2),
    (["run", "case1", "--update", "adam"], "invalid choice: 'adam'", 2),
    (["run", "case1", "--max-iter", "0"], "expected a positive integer", 2),
    # Case 2 fails Assumption 1 (ii): a requirement of the projection (exit 1).
    (["run", "case2", "--projection"], "no default zeta", 1),
])
def test_run_usage_errors(capsys, argv, message, expected):
    code, _, err = run(capsys, *argv)
    assert code == expected and message in err
    assert_one_line_error(err)
