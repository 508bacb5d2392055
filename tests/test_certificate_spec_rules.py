"""The rules docs/certificates.md settles (issue 25, item 5 and must-show 2),
one row each: top-level fields, the byte-order mark and U+FEFF inside
strings, the symmetry of every witness said to be symmetric (nonconvexity's
``Y`` included), and each hypothesis the attenuation and no-attenuation
claims check.

Every row states the exit status of the checker's ``main()`` (0 valid, 1 a
check fails, 2 malformed) and a fragment of its output, so each rule can
fail in both directions: a valid twin beside every rejected file.
"""

from __future__ import annotations

import copy
import json
from pathlib import Path

import pytest

from lqverify.certificates import seal
from lqverify.certificates.checker import main, verify

from tests.test_certificate_checker import nonconvexity_cert, stabilizing_cert


def _run(tmp_path: Path, data: bytes, capsys) -> tuple[int, str]:
    path = tmp_path / "cert.json"
    path.write_bytes(data)
    code = main([str(path)])
    out = capsys.readouterr()
    return code, out.out + out.err


def _bytes(cert: dict) -> bytes:
    return json.dumps(cert, ensure_ascii=False).encode("utf-8")


def _resealed(cert: dict, edit) -> dict:
    """``cert`` edited, then sealed again: only the rule can reject it."""
    out = copy.deepcopy(cert)
    edit(out)
    return seal(out)


BOM = b"\xef\xbb\xbf"


def _valid() -> dict:
    return stabilizing_cert()


# ---------------------------------------------------------------- top-level fields and U+FEFF

def _text_rows():
    good = _bytes(_valid())
    body = good.decode("utf-8")
    with_statement = _valid()
    with_statement["statement"] = "proved \ufeff here"   # not covered by the fingerprints
    key_bom = body.replace('"statement"', '"\ufeffstatement"', 1)
    number_bom = _valid()   # (seal refuses it too; the number is read before the fingerprints)
    number_bom["witness"]["X"][0][0] = "\ufeff1"
    return [
        ("plain", good, 0, "VALID"),
        ("leading BOM ignored", BOM + good, 0, "VALID"),
        ("two leading BOMs", BOM + BOM + good, 2, "not valid JSON"),
        ("BOM after whitespace", b" " + BOM + good, 2, "not valid JSON"),
        ("BOM between tokens", body.replace(",", ",\ufeff", 1).encode("utf-8"), 2, "not valid JSON"),
        ("U+FEFF inside statement kept", _bytes(with_statement), 0, "proved \\ufeff here"),
        ("U+FEFF inside a key", key_bom.encode("utf-8"), 2, "statement"),
        ("U+FEFF inside a number string", _bytes(number_bom), 2, "witness.X[0][0]"),
        ("UTF-16 text", json.dumps(_valid()).encode("utf-16"), 2, "not UTF-8"),
    ]


def _field_rows():
    def drop(key):
        return lambda c: c.pop(key)

    def put(key, value):
        return lambda c: c.__setitem__(key, value)

    rows = []
    for key in ("statement", "producer"):
        cert = _valid()
        drop(key)(cert)
        rows.append((f"missing {key}", _bytes(cert), 2, f"missing field {key}"))
    for name, edit, code, fragment in [
        ("unknown top-level key", put("comment", "hi"), 2, "unexpected field 'comment'"),
        ("misspelt witness", lambda c: c.__setitem__("witnes", c.pop("witness")), 2, "witnes"),
        ("statement a number", put("statement", 3), 2, "statement must be a string"),
        ("statement null", put("statement", None), 2, "statement must be a string"),
        ("statement empty", put("statement", ""), 0, "VALID"),
        ("producer a list", put("producer", []), 2, "producer must be an object"),
        ("producer any object", put("producer", {"anything": [1, None, {"x": True}]}), 0, "VALID"),
    ]:
        cert = _valid()
        edit(cert)
        rows.append((name, _bytes(cert), code, fragment))
    return rows


@pytest.mark.parametrize("name,data,code,fragment", _text_rows() + _field_rows(),
                         ids=[r[0] for r in _text_rows() + _field_rows()])
def test_file_rules(tmp_path, capsys, name, data, code, fragment):
    got, output = _run(tmp_path, data, capsys)
    assert got == code, (name, output[-400:])
    assert fragment in output, (name, output[-400:])


def test_statement_and_producer_are_outside_the_fingerprints():
    """Editing them changes neither hash: the file still verifies unsealed."""
    cert = _valid()
    cert["statement"] = "anything at all"
    cert["producer"] = {"edited": True}
    report = verify(cert)
    assert report.valid and report.statement == "anything at all"
    # broken twin: the same edit to the witness is caught by the fingerprint
    bad = _valid()
    bad["witness"]["X"][0][0] = 2
    with pytest.raises(Exception, match="content_sha256 mismatch"):
        verify(bad)


# ---------------------------------------------------------------- symmetric witnesses

def test_nonconvexity_Y_must_be_exactly_symmetric():
    """The rule holds even when z^T Y z < 0 survives the asymmetry."""
    good = nonconvexity_cert()
    assert verify(good).valid

    def skew(c):
        Y = c["witness"]["Y"]
        assert Y[1][0] != 12345
        Y[0][1] = 12345   # Y[1][0] unchanged

    bad = _resealed(good, skew)
    report = verify(bad)
    checks = {c.name: c for c in report.checks}
    assert not report.valid and not checks["Y_symmetric"].passed
    assert "Y[0][1]" in checks["Y_symmetric"].detail


# ---------------------------------------------------------------- the H-infinity claims' hypotheses

def _game1(**over):
    game = {"A": [[0]], "B": [[1]], "C": [[1]], "Q": [[1]], "Ru": [[1]], "Rv": [[1]], "Sigma0": [[1]]}
    game.update(over)
    return game


def _h_inf(claim: str, game: dict, parameters: dict, witness: dict) -> dict:
    return seal({"format": "lqverify-certificate", "version": 1, "claim": claim, "statement": "",
                 "game": game, "parameters": parameters, "witness": witness, "producer": {}})


#: Z = (e_x + e_Q)(e_x + e_Q)^T + (e_v + e_x+)(e_v + e_x+)^T, rows (x, v, x+, Q, Ru)
Z_STAR = [[1, 0, 0, 1, 0], [0, 1, 1, 0, 0], [0, 1, 1, 0, 0], [1, 0, 0, 1, 0], [0, 0, 0, 0, 0]]


H_INF_ROWS = [
    # (id, claim, game, parameters, witness, valid, failing checks)
    ("attenuation at gamma* = 1", "attenuation", _game1(), {"K": [[0]], "gamma": 1}, {"P": [[1]]}, True, []),
    ("no-attenuation at gamma* = 1", "no-attenuation", _game1(), {"gamma": 1}, {"Z": Z_STAR}, True, []),
    ("no-attenuation above gamma*", "no-attenuation", _game1(), {"gamma": "1001/1000"}, {"Z": Z_STAR},
     False, ["sign"]),
    ("attenuation below gamma*", "attenuation", _game1(), {"K": [[0]], "gamma": "999/1000"},
     {"P": [[1]]}, False, ["bounded_real_lmi"]),
    ("attenuation with Rv0 = 0", "attenuation", _game1(C=[[0]], Rv=[[0]]), {"K": [[0]], "gamma": 1},
     {"P": [[1]]}, False, ["game_Rv_pd"]),
    ("no-attenuation with Rv0 = 0, C = 0", "no-attenuation", _game1(C=[[0]], Rv=[[0]]), {"gamma": 1000},
     {"Z": [[1 if i == j == 1 else 0 for j in range(5)] for i in range(5)]}, False, ["game_Rv_pd"]),
    ("no-attenuation with Q = 0: sign not evaluated", "no-attenuation", _game1(Q=[[0]]), {"gamma": 1},
     {"Z": Z_STAR}, False, ["game_Q_pd", "sign"]),
    ("no-attenuation with Ru = 0: sign not evaluated", "no-attenuation", _game1(Ru=[[0]]), {"gamma": 1},
     {"Z": Z_STAR}, False, ["game_Ru_pd", "sign"]),
    ("attenuation with gamma = 0", "attenuation", _game1(), {"K": [[0]], "gamma": 0}, {"P": [[1]]}, False,
     ["gamma_positive", "bounded_real_lmi"]),
    ("attenuation with Q = 0", "attenuation", _game1(Q=[[0]]), {"K": [[0]], "gamma": 1}, {"P": [[1]]},
     False, ["game_Q_pd"]),   # the LMI diag(-1, 0) <= 0 holds: only Q > 0 fails
]


@pytest.mark.parametrize("name,claim,game,parameters,witness,valid,failing", H_INF_ROWS,
                         ids=[r[0] for r in H_INF_ROWS])
def test_h_infinity_claims_check_every_hypothesis(name, claim, game, parameters, witness, valid, failing):
    report = verify(_h_inf(claim, game, parameters, witness))
    assert report.valid is valid, (name, [c.name for c in report.failed_checks()])
    assert sorted(c.name for c in report.failed_checks()) == sorted(failing), name
    if "sign" in failing and ("game_Q_pd" in failing or "game_Ru_pd" in failing):
        sign = {c.name: c for c in report.checks}["sign"]
        assert sign.detail.startswith("not evaluated") and "dual_value" not in report.derived
    if valid and claim == "no-attenuation":
        assert report.derived["dual_value"] == "0"   # tr(Z F0) = 1 - gamma^2 = 0 at gamma*
        assert "gamma <= gamma*" in report.conclusion
    if valid and claim == "attenuation":
        assert "gamma* <= gamma" in report.conclusion
