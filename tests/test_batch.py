"""Batches (issue 12): inputs, rows, resume, faults, determinism, the sweep,
and the CLI's checks before any work."""

import json
import os
import signal
import time

import numpy as np
import pytest

from lqverify import paper_case, save_game, solve_gare
from lqverify import batch as B
from lqverify import cli
from lqverify.generators import random_game


def _games(folder, n, d=3, seed0=0):
    folder.mkdir(exist_ok=True)
    for i in range(n):
        g, _ = random_game(seed0 + i, d=d)
        save_game(g.replace(name=f"g{i:02d}"), folder / f"g{i:02d}.json")
    return folder


def _certs(outdir):
    return {p.name: p.read_bytes() for p in sorted(outdir.glob("*.nash.json"))}


# --- the sweep (must-show 3) ---------------------------------------------------

def test_sweep_of_case1_brackets_where_the_value_appears(tmp_path):
    res = B.run_batch("solve", "case1", tmp_path / "sw", sweep="Rv=0.01:1:40", workers=1)
    rows = res.rows
    assert len(rows) == 40 and [r["factor"] for r in rows] == sorted(r["factor"] for r in rows)
    assert rows[0]["factor"] == 0.01 and rows[-1]["factor"] == 1.0
    np.testing.assert_allclose(np.diff(np.log([r["factor"] for r in rows])), np.log(100) / 39)
    # Each point says whether the game has a value, or which condition fails.
    for r in rows:
        assert r["condition"] == "value" if r["outcome"] == "ok" else r["condition"] != "value"
    # The value exists from one grid point on, and not at the one before it:
    ok = [r["outcome"] == "ok" for r in rows]
    k = ok.index(True)
    assert all(ok[k:]) and not any(ok[:k])
    lo, hi = rows[k - 1]["factor"], rows[k]["factor"]
    # ... checked independently of the batch: the game at both ends.
    g = paper_case(1)
    assert solve_gare(g.replace(Rv=hi * g.Rv)).status == "solved"
    try:
        assert solve_gare(g.replace(Rv=lo * g.Rv)).status != "solved"
    except ArithmeticError:
        pass  # no stabilizing solution at all: also no value
    summary = (tmp_path / "sw" / "summary.md").read_text()
    assert f"Rv x {lo:.6g}" in summary and f"Rv x {hi:.6g} (value)" in summary
    assert (tmp_path / "sw" / "sweep.png").stat().st_size > 10_000
    # Per point an output file with the solution, as lqverify solve --json has it.
    sol = json.loads((tmp_path / "sw" / rows[-1]["output"]).read_text())
    np.testing.assert_allclose(sol["P"], solve_gare(g).P, rtol=1e-12)


def test_linear_sweep_and_other_matrices():
    key, f = B.parse_sweep("Q=1:3:3", linear=True)
    assert key == "Q" and f == [1.0, 2.0, 3.0]
    for bad in ("Rv=1:0.1:4", "Rv=0:1:4", "X=1:2:3", "Rv=1:2", "Rv=a:b:3", "Rv=1:2:1"):
        with pytest.raises(B.InvalidOptionError, match="--sweep"):
            B.parse_sweep(bad)


# --- a folder with bad inputs (must-show 5) ------------------------------------

def test_bad_inputs_in_a_folder_are_rows_and_the_exit_status_counts_them(tmp_path, capsys):
    folder = _games(tmp_path / "in", 4)
    (folder / "g01b.json").write_text('{"A": [[1]],')  # malformed
    (folder / "g02b.json").write_text(  # not stabilizable
        '{"A": [[1.5]], "B": [[0]], "C": [[0]], "Q": 1, "Ru": 1, "Rv": 1}')
    (folder / "notes.txt").write_text("not an input")
    code = cli.main(["batch", "certify", str(folder), "-o", str(tmp_path / "out"), "--claim",
                     "nash", "--workers", "1", "--no-progress"])
    out, err = capsys.readouterr()
    assert code == 1 and "2 of 6 not ok" in err
    rows = json.loads((tmp_path / "out" / "results.json").read_text())
    assert [r["name"] for r in rows] == ["g00", "g01", "g01b", "g02", "g02b", "g03"]
    by = {r["name"]: r for r in rows}
    assert by["g01b"]["outcome"] == "invalid" and by["g01b"]["exit"] == 2
    assert "not valid JSON" in by["g01b"]["message"] and by["g01b"]["output"] is None
    assert by["g02b"]["outcome"] == "fails" and by["g02b"]["exit"] == 1
    assert "no stabilizing solution" in by["g02b"]["message"]
    for name in ("g00", "g01", "g02", "g03"):
        assert by[name]["outcome"] == "ok" and (tmp_path / "out" / f"{name}.nash.json").is_file()
    csv_lines = (tmp_path / "out" / "results.csv").read_text().splitlines()
    assert len(csv_lines) == 7 and csv_lines[0].startswith("name,source,command,claim")
    summary = (tmp_path / "out" / "summary.md").read_text()
    assert "| ok | 4 |" in summary and "| fails | 1 |" in summary and "| invalid | 1 |" in summary
    # The certificates verify, as a batch too.
    assert cli.main(["batch", "verify", str(tmp_path / "out"), "-o", str(tmp_path / "v"),
                     "--workers", "1", "--no-progress"]) == 0


# --- resume --------------------------------------------------------------------

def test_rerun_resumes_and_redoes_only_what_changed(tmp_path):
    folder = _games(tmp_path / "in", 3)
    out = tmp_path / "out"
    first = B.run_batch("certify", folder, out, claim="stabilizing", workers=1)
    assert first.ran == 3 and first.skipped == 0
    again = B.run_batch("certify", folder, out, claim="stabilizing", workers=1)
    assert again.ran == 0 and again.skipped == 3 and again.rows == first.rows
    # An edited input, a tampered output and a missing row file are redone; nothing else.
    g, _ = random_game(99, d=3)
    save_game(g.replace(name="g00"), folder / "g00.json", overwrite=True)
    (out / "g01.stabilizing.json").write_text("{}")
    (out / "rows" / "g02.stabilizing.json").unlink()
    third = B.run_batch("certify", folder, out, claim="stabilizing", workers=1)
    assert third.ran == 3 and third.skipped == 0
    assert json.loads((out / "g01.stabilizing.json").read_text())["claim"] == "stabilizing"
    # Another claim is another task.
    assert B.run_batch("certify", folder, out, claim="nash", workers=1).ran == 3


def test_writes_are_atomic(tmp_path, monkeypatch):
    target = tmp_path / "f.json"
    target.write_text("old")

    def broken(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(B.os, "replace", broken)
    with pytest.raises(OSError):
        B._atomic_write(target, "new")
    assert target.read_text() == "old" and os.listdir(tmp_path) == ["f.json"]  # no temp left


# --- timeouts --------------------------------------------------------------------

def test_a_timeout_is_a_row_and_the_batch_goes_on(tmp_path):
    """A task over --timeout is stopped (its process killed), is its row's
    outcome, and the batch goes on; a rerun retries it.  The slow input is
    real work (a nash certificate at d = 60, seconds; the others d = 3,
    milliseconds), run in the child process a user's batch would use."""
    folder = _games(tmp_path / "in", 3)
    big, _ = random_game(1, d=60)
    save_game(big.replace(name="g01"), folder / "g01.json", overwrite=True)
    res = B.run_batch("certify", folder, tmp_path / "out", claim="nash", workers=1, timeout=0.5)
    by = {r["name"]: r for r in res.rows}
    assert by["g01"]["outcome"] == "timeout" and "0.5 s" in by["g01"]["message"]
    assert by["g01"]["exit"] == 124 and by["g01"]["output"] is None
    assert by["g00"]["outcome"] == by["g02"]["outcome"] == "ok"
    # A timeout is retried by a rerun (it is not final) ...
    again = B.run_batch("certify", folder, tmp_path / "out", claim="nash", workers=1, timeout=120)
    rerun = {r["name"]: r for r in again.rows}["g01"]
    assert again.ran == 1 and rerun["outcome"] == "ok"
    # ... and the task really needed longer than the timeout, which stopped it
    # (the first task's seconds include the fork server's start).
    assert rerun["seconds"] > 0.5 and by["g01"]["seconds"] < 0.5 + 3.0


def test_an_internal_error_is_a_row(tmp_path, monkeypatch):
    def boom(item, options):
        raise RuntimeError("a bug")

    monkeypatch.setitem(B._TASKS, "solve", boom)
    res = B.run_batch("solve", _games(tmp_path / "in", 2), tmp_path / "out", workers=1)
    assert [r["outcome"] for r in res.rows] == ["error", "error"]
    assert "internal error: RuntimeError: a bug" in res.rows[0]["message"]


def test_json_lines_input(tmp_path):
    lines = []
    for i in range(2):
        g, _ = random_game(i, d=2)
        d = {k: v.tolist() for k, v in g.matrices().items()}
        d["name"] = f"line-game-{i}"
        lines.append(json.dumps(d))
    lines.insert(1, "not json")
    (tmp_path / "games.jsonl").write_text("\n".join(lines) + "\n")
    res = B.run_batch("solve", tmp_path / "games.jsonl", tmp_path / "out", workers=1)
    assert [(r["name"], r["outcome"]) for r in res.rows] == [
        ("line-game-0", "ok"), ("games-00002", "invalid"), ("line-game-1", "ok")]
    assert res.rows[1]["source"].endswith("games.jsonl:2")


# --- Dask: determinism and a killed worker (must-shows 1, 2, 4) ----------------

def test_certificates_are_the_same_bytes_serially_and_on_two_workers(tmp_path):
    pytest.importorskip("distributed")
    folder = _games(tmp_path / "in", 6, d=4)
    one = B.run_batch("certify", folder, tmp_path / "w1", claim="nash", workers=1)
    two = B.run_batch("certify", folder, tmp_path / "w2", claim="nash", workers=2)
    assert one.engine == "serial" and "2 workers" in two.engine
    assert _certs(tmp_path / "w1") == _certs(tmp_path / "w2") and len(_certs(tmp_path / "w1")) == 6


def test_a_killed_worker_loses_nothing(tmp_path):
    """A worker process killed mid-batch: its tasks are retried elsewhere,
    every input gets exactly one row and one output, and a rerun does no
    work."""
    distributed = pytest.importorskip("distributed")
    import logging

    def slow_tasks():  # run on each worker: its solve task sleeps first
        real = B._TASKS["solve"]

        def slow(item, options):
            time.sleep(0.4)
            return real(item, options)

        B._TASKS["solve"] = slow

    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                       dashboard_address="127.0.0.1:0",
                                       silence_logs=logging.CRITICAL)
    client = distributed.Client(cluster)
    client.run(slow_tasks)
    pids = sorted(client.run(os.getpid).values())
    killed = []

    def kill_one(row):  # after the first row, with ten tasks still to run
        if not killed:
            os.kill(pids[0], signal.SIGKILL)
            killed.append(pids[0])

    try:
        res = B.run_batch("solve", "case1", tmp_path / "out", sweep="Rv=0.1:1:12", client=client,
                          on_row=kill_one)
    finally:
        client.close()
        cluster.close()
    assert killed
    names = [r["name"] for r in res.rows]
    assert len(names) == 12 and len(set(names)) == 12
    assert all(r["outcome"] in ("ok", "fails") for r in res.rows), [r["message"] for r in res.rows]
    outputs = sorted(p.name for p in (tmp_path / "out").glob("*.solution.json"))
    assert outputs == sorted(r["output"] for r in res.rows)
    assert len(list((tmp_path / "out" / "rows").glob("*.json"))) == 12
    again = B.run_batch("solve", "case1", tmp_path / "out", sweep="Rv=0.1:1:12", workers=1)
    assert again.ran == 0 and again.skipped == 12


# --- the CLI checks before any work ---------------------------------------------

@pytest.mark.parametrize("argv, fragment", [
    ("batch certify {tmp} -o {tmp}/o", "needs --claim"),
    ("batch solve {tmp} -o {tmp}/o --claim nash", "--claim applies to batch certify only"),
    ("batch solve case1 -o {tmp}/o --sweep Rv=1:0:3", "--sweep needs 0 < LO < HI"),
    ("batch solve {tmp} -o {tmp}/o --linear", "--linear applies to --sweep only"),
    ("batch solve {tmp} -o {tmp}/nodir/o", "does not exist"),
    ("batch solve {tmp}/missing -o {tmp}/o --workers 1", "does not exist"),
    ("batch solve {tmp}/empty -o {tmp}/o --workers 1", "holds no .json files"),
    ("batch solve {tmp} -o {tmp}/o --workers 0", "positive integer"),
    ("batch solve {tmp} -o {tmp}/o --timeout -1", "positive number"),
    ("batch solve {tmp} -o {tmp}/o --scheduler tcp://x:1 --workers 2", "--workers applies"),
    ("batch verify case1 -o {tmp}/o --sweep Rv=0.1:1:3 --workers 1", "verify takes certificate"),
])
def test_batch_options_are_checked_before_any_work(tmp_path, capsys, argv, fragment):
    (tmp_path / "empty").mkdir()
    before = sorted(os.listdir(tmp_path))
    assert cli.main(argv.format(tmp=tmp_path).split()) == 2
    err = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert len(err) == 1 and err[0].startswith("lqverify batch:") and fragment in err[0], err
    assert sorted(os.listdir(tmp_path)) == before


def test_a_bad_start_method_is_refused_before_any_work(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("LQVERIFY_START_METHOD", "frok")
    assert cli.main(["batch", "solve", "case1", "-o", str(tmp_path / "o"), "--sweep",
                     "Rv=0.1:1:3", "--workers", "1", "--timeout", "5"]) == 2
    err = capsys.readouterr().err
    assert "LQVERIFY_START_METHOD must be one of" in err and "frok" in err, err
    assert not (tmp_path / "o").exists()


def test_without_dask_the_message_says_what_to_install(tmp_path, capsys, monkeypatch):
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name, *a: None if name == "distributed" else real(name, *a))
    assert cli.main(["batch", "solve", str(tmp_path), "-o", str(tmp_path / "o"),
                     "--workers", "2"]) == 2
    err = capsys.readouterr().err
    assert "pip install 'lqverify[dask]'" in err and "--workers 1" in err
    assert not (tmp_path / "o").exists()


def test_tasks_carry_their_input_so_workers_need_no_shared_files(tmp_path):
    """The client reads the inputs; a task runs from the bytes it was given
    (a worker on another machine has no access to the user's folder)."""
    import shutil

    folder = _games(tmp_path / "in", 1)
    bad = folder / "broken.json"
    bad.write_bytes(b"\xff\xfe not utf-8")
    items = B.collect_inputs("solve", folder)
    shutil.rmtree(folder)
    rows = [B.run_item("solve", it, {"claim": None}) for it in items]
    assert [(r["name"], r["outcome"]) for r in rows] == [("broken", "invalid"), ("g00", "ok")]
    assert "not UTF-8" in rows[0]["message"] and str(bad) in rows[0]["message"]


def test_an_existing_cluster_by_its_scheduler_address(tmp_path):
    """--scheduler ADDRESS: the batch connects to a running cluster (here a
    LocalCluster started by the test, as `dask scheduler` + `dask worker`
    would be) and does not shut it down."""
    distributed = pytest.importorskip("distributed")
    import logging

    cluster = distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                                       dashboard_address="127.0.0.1:0",
                                       silence_logs=logging.CRITICAL)
    try:
        folder = _games(tmp_path / "in", 3)
        res = B.run_batch("solve", folder, tmp_path / "out", scheduler=cluster.scheduler_address)
        assert res.engine == f"dask ({cluster.scheduler_address})"
        assert [r["outcome"] for r in res.rows] == ["ok"] * 3
        with distributed.Client(cluster.scheduler_address) as client:
            assert len(client.scheduler_info()["workers"]) == 1  # still running
    finally:
        cluster.close()


def test_condition_labels_are_cut_at_a_word_boundary():
    """summary.md showed 'Rv is lar': a long failure is cut between words and
    marked as cut (issue 26, item 7)."""
    from lqverify.batch import _condition

    long = ("Rv is large enough for the inner problem but the outer maximization has no "
            "stabilizing saddle point at this weight")
    label = _condition(long)
    assert len(label) <= 60 and label.endswith(" ...") and long.startswith(label[:-4])
    assert long[len(label) - 4] == " "   # the cut is at a word boundary
    assert _condition("short reason") == "short reason"
    assert _condition("P* is not positive definite (mode 2)") == "P* not > 0"
