"""batch gamma: the optimal attenuation of many games, with the rows,
resume, fault tolerance and exit codes of the other batch actions."""

import csv
import json
import os

import pytest

from lqverify import batch as B
from lqverify import cli, paper_case, save_game
from lqverify.engineer_games import engineer_game
from lqverify.robust import has_value

FAMILIES = ("tiny-c", "marginal", "wide-input")


def _games(folder, families=FAMILIES, d=3):
    folder.mkdir(exist_ok=True)
    for i, fam in enumerate(families):
        save_game(engineer_game(i, family=fam, d=d).replace(name=f"g{i:02d}"),
                  folder / f"g{i:02d}.json")
    return folder


def test_rows_bracket_gamma_star_of_each_game(tmp_path):
    folder = _games(tmp_path / "in")
    res = B.run_batch("gamma", folder, tmp_path / "out", workers=1, certify=False, rtol=1e-6)
    assert [r["name"] for r in res.rows] == ["g00", "g01", "g02"] and res.ok
    for i, r in enumerate(res.rows):
        assert r["outcome"] == "ok" and r["exit"] == 0 and r["command"] == "gamma"
        assert 0 < r["gamma_lo"] < r["gamma_hi"]
        assert r["relative_gap"] == pytest.approx(r["gamma_hi"] / r["gamma_lo"] - 1)
        assert r["relative_gap"] <= 1e-6
        assert r["upper_status"] == r["lower_status"] == "not requested"
        assert r["upper_certificate"] is None and r["lower_certificate"] is None
        assert r["seconds"] > 0
        # ... checked apart from the batch: a value at gamma_hi, none at gamma_lo.
        g = engineer_game(i, family=FAMILIES[i], d=3)
        assert has_value(g, r["gamma_hi"]) and not has_value(g, r["gamma_lo"])
    assert res.rows[0]["gamma_hi"] < 1e-3  # tiny-c: a tiny gamma*
    # The tables: the CSV has the gamma columns, summary.md a table of them.
    with open(tmp_path / "out" / "results.csv", newline="") as fh:
        table = list(csv.DictReader(fh))
    assert [float(t["gamma_hi"]) for t in table] == [r["gamma_hi"] for r in res.rows]
    summary = (tmp_path / "out" / "summary.md").read_text()
    assert "| input | outcome | gamma_lo | gamma_hi | relative gap | upper | lower | seconds |" \
        in summary
    assert summary.count("| not requested | not requested |") == 3
    assert not list((tmp_path / "out").glob("*attenuation.json"))


def test_a_rerun_recomputes_nothing_unless_an_option_changed(tmp_path):
    folder = _games(tmp_path / "in")
    out = tmp_path / "out"
    first = B.run_batch("gamma", folder, out, workers=1, certify=False)
    again = B.run_batch("gamma", folder, out, workers=1, certify=False)
    assert again.ran == 0 and again.skipped == 3 and again.rows == first.rows
    # Another rtol or certify is another result; other commands' options are not.
    assert B.run_batch("gamma", folder, out, workers=1, certify=False, rtol=1e-3).ran == 3
    assert B.run_batch("gamma", folder, out, workers=1, certify=False, rtol=1e-3,
                       seed=5).ran == 0


def test_certificates_are_written_verified_and_guard_the_resume(tmp_path):
    folder = tmp_path / "in"
    folder.mkdir()
    save_game(paper_case(1).replace(name="case1"), folder / "case1.json")
    out = tmp_path / "out"
    res = B.run_batch("gamma", folder, out, workers=1, rtol=1e-4)
    (r,) = res.rows
    assert r["outcome"] == "ok" and r["upper_status"] == r["lower_status"] == "certified"
    assert r["upper_certificate"] == "case1.attenuation.json"
    assert r["lower_certificate"] == "case1.no-attenuation.json"
    for field in ("upper", "lower"):
        assert B._sha256((out / r[f"{field}_certificate"]).read_bytes()) == r[f"{field}_sha256"]
    assert json.loads((out / "case1.attenuation.json").read_text())["claim"] == "attenuation"
    # The output folder verifies as a batch (its certificates, not its tables).
    assert cli.main(["batch", "verify", str(out), "-o", str(tmp_path / "v"), "--workers", "1",
                     "--no-progress"]) == 0
    # A tampered certificate is redone by a rerun; an intact one is not.
    assert B.run_batch("gamma", folder, out, workers=1, rtol=1e-4).ran == 0
    (out / "case1.no-attenuation.json").write_text("{}")
    again = B.run_batch("gamma", folder, out, workers=1, rtol=1e-4)
    assert again.ran == 1
    assert B._sha256((out / "case1.no-attenuation.json").read_bytes()) == r["lower_sha256"]


def test_a_malformed_or_unsolvable_game_is_a_row_and_the_batch_finishes(tmp_path):
    folder = _games(tmp_path / "in")
    (folder / "g00b.json").write_text('{"A": [[1]],')
    (folder / "g01b.json").write_text(  # not stabilizable: no controller attenuates
        '{"A": [[1.5]], "B": [[0]], "C": [[1]], "Q": 1, "Ru": 1, "Rv": 1}')
    res = B.run_batch("gamma", folder, tmp_path / "out", workers=1, certify=False)
    by = {r["name"]: r for r in res.rows}
    assert len(res.rows) == 5 and res.failed == 2
    assert by["g00b"]["outcome"] == "invalid" and by["g00b"]["exit"] == 2
    assert "not valid JSON" in by["g00b"]["message"]
    assert by["g01b"]["outcome"] == "fails" and by["g01b"]["exit"] == 1
    assert "not stabilizable" in by["g01b"]["message"]
    assert all(by[n]["outcome"] == "ok" for n in ("g00", "g01", "g02"))
    # summary.md: the reason, cut at a word boundary and marked.
    line = next(x for x in (tmp_path / "out" / "summary.md").read_text().splitlines()
                if x.startswith("| g01b | fails: "))
    cell = line.split(" | ")[1].replace("\\|", "|")  # (markdown escapes a '|')
    assert cell.endswith(" ...") and len(cell) <= len("fails: ") + 60
    assert by["g01b"]["message"].startswith(cell[len("fails: "):-4])


def test_a_crash_or_a_timeout_in_one_item_is_its_row(tmp_path, monkeypatch):
    folder = _games(tmp_path / "in")
    real = B._TASKS["gamma"]

    def crash_on_g01(item, options):
        if item.name == "g01":
            raise RuntimeError("a bug")
        return real(item, options)

    monkeypatch.setitem(B._TASKS, "gamma", crash_on_g01)
    res = B.run_batch("gamma", folder, tmp_path / "out", workers=1, certify=False)
    assert [r["outcome"] for r in res.rows] == ["ok", "error", "ok"]
    assert "internal error: RuntimeError: a bug" in res.rows[1]["message"]
    monkeypatch.setitem(B._TASKS, "gamma", real)
    # A game too large for the timeout (d = 60: about 2 s), in its child process.
    save_game(engineer_game(0, family="tiny-c", d=60).replace(name="g01"), folder / "g01.json",
              overwrite=True)
    res = B.run_batch("gamma", folder, tmp_path / "out", workers=1, certify=False, timeout=0.3)
    assert [r["outcome"] for r in res.rows] == ["ok", "timeout", "ok"]
    assert res.ran == 1 and res.rows[1]["exit"] == 124   # the others were done


def test_short_statuses():
    assert B._short_status("certified") == "certified"
    long = ("numerical: the finite-horizon game at gamma = 0.999458961 stays well posed for "
            "2^62 stages: no conjugate point; Farkas multiplier: the dual SDP failed")
    short = B._short_status(long)
    assert short.endswith(" ...") and len(short) <= 60 and long.startswith(short[:-4])
    assert B._short_status("numerical: no multiplier; more") == "numerical: no multiplier"


def test_options_digest_of_the_other_commands_is_unchanged():
    """Adding gamma's options must not make old solve/certify batches rerun."""
    opts = {"claim": "nash", "seed": 0, "budget": 2000, "rtol": None, "certify": None}
    old = B._sha256(json.dumps(["certify", {"claim": "nash", "seed": 0, "budget": 2000}],
                               sort_keys=True).encode())[:16]
    assert B._options_digest("certify", opts) == old


# --- the CLI ---------------------------------------------------------------------

def test_cli_exit_codes(tmp_path, capsys):
    folder = _games(tmp_path / "in")
    argv = ["batch", "gamma", str(folder), "-o", str(tmp_path / "out"), "--workers", "1",
            "--no-progress", "--no-certify", "--rtol", "1e-4"]
    assert cli.main(argv) == 0
    out = capsys.readouterr().out
    assert out.startswith("batch gamma: 3 rows (3 ok); 3 run on serial, 0 already done")
    rows = json.loads((tmp_path / "out" / "results.json").read_text())
    assert all(r["relative_gap"] <= 1e-4 for r in rows)
    (folder / "zz.json").write_text("{")
    assert cli.main(argv) == 1
    captured = capsys.readouterr()
    assert "1 run on serial, 3 already done" in captured.out
    assert "1 of 4 not ok" in captured.err


@pytest.mark.parametrize("argv, fragment", [
    ("batch solve {tmp} -o {tmp}/o --rtol 1e-3", "apply to batch gamma only"),
    ("batch certify {tmp} -o {tmp}/o --claim nash --no-certify", "apply to batch gamma only"),
    ("batch gamma {tmp} -o {tmp}/o --rtol 2", "--rtol must lie in (0, 1)"),
    ("batch gamma {tmp} -o {tmp}/o --rtol 0", "positive"),
    ("batch gamma {tmp} -o {tmp}/o --claim nash", "--claim applies to batch certify only"),
])
def test_cli_gamma_options_are_checked_before_any_work(tmp_path, capsys, argv, fragment):
    before = sorted(os.listdir(tmp_path))
    assert cli.main(argv.format(tmp=tmp_path).split()) == 2
    err = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert len(err) == 1 and err[0].startswith("lqverify batch") and fragment in err[0], err
    assert sorted(os.listdir(tmp_path)) == before


def test_run_batch_refuses_gamma_options_for_other_commands(tmp_path):
    with pytest.raises(B.InvalidOptionError, match="batch gamma only"):
        B.run_batch("solve", tmp_path, tmp_path / "o", rtol=1e-3, workers=1)
    with pytest.raises(B.InvalidOptionError, match="rtol"):
        B.run_batch("gamma", tmp_path, tmp_path / "o", rtol=1.5, workers=1)
    assert not (tmp_path / "o").exists()
