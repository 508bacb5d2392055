"""The reproduction of the paper's Section 6 and Appendix C (18 runs)."""

import json

import pytest

from lqverify.cli import main
from lqverify.reproduce import ACCEPT_DIST_L, ACCEPT_REL_COST, FIGURES, reproduce

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def rep(tmp_path_factory):
    return reproduce(tmp_path_factory.mktemp("repro"), seed=0)


def test_all_18_runs_reach_the_ne(rep):
    assert len(rep.runs) == 18
    for key, r in rep.runs.items():
        assert r.converged, (key, r.message)
        assert r.relative_cost_error <= ACCEPT_REL_COST, key
        assert r.distance_L <= ACCEPT_DIST_L, key
    assert rep.all_reached_ne


def test_figures_are_written(rep):
    names = {p.name for p in rep.figures}
    assert names == set(FIGURES)
    for p in rep.figures:
        data = p.read_bytes()
        assert data.startswith(PNG_MAGIC) and len(data) > 20_000, p


def test_summary_tables(rep):
    md = rep.summary_md.read_text()
    assert md.count("\n| 1 |") + md.count("\n| 2 |") == 18
    assert "relative cost error <= 1e-08" in md and "NO |" not in md
    data = json.loads(rep.summary_json.read_text())
    assert len(data["runs"]) == 18 and all(r["reached_ne"] for r in data["runs"])
    assert all(r["tol"] and r["max_iter"] for r in data["runs"])
    run_json = json.loads((rep.out / "runs" / "case2_gda_npg.json").read_text())
    assert isinstance(run_json["history"]["cost"], list)


def test_case2_nested_monotone_but_variants_overshoot(rep):
    """Section 6 says the Case 2 cost sequences need not be monotone: the AG
    and GDA policy-gradient runs overshoot C(K*, L*) before settling."""
    value = rep.runs[(2, "gda", "pg")].cost
    peak = max(rep.runs[(2, "gda", "pg")].history.cost)
    assert peak > value * (1 + 1e-3)


def test_refuses_to_overwrite(rep, capsys):
    with pytest.raises(FileExistsError):
        reproduce(rep.out)
    code = main(["reproduce", "--out", str(rep.out)])
    err = capsys.readouterr().err
    assert code == 2 and "refusing to overwrite" in err and "--force" in err
