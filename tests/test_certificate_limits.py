"""Hostile inputs to the certificate checker end with exit 0, 1 or 2 within
seconds -- never 3, never a traceback, never a hang (issue 10, item 5 and
must-show 5) -- and the open cases of the number grammar are decided.

One row per input: what it is, the exit code it must get and why, and a
fragment of the one-line message (stderr) or of the report (stdout).  Most
rows run the checker's ``main()`` in process; the rows marked ``cli`` run
``lqverify verify`` (``python -m lqverify``) or the checker as a plain
script in a fresh interpreter.  Every row asserts its exact exit code and
message, so each can fail.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path
from typing import Callable

import pytest

import lqverify.certificates as certificates
from lqverify.certificates import (
    DEFAULT_LIMITS,
    CertificateFormatError,
    CertificateLimitError,
    CheckerLimits,
    parse_certificate,
    seal,
    to_fraction,
)
from lqverify.certificates.checker import main, verify

from tests._time_scale import TIME_SCALE

CERT_DIR = Path(certificates.__file__).resolve().parent
REPO = CERT_DIR.parents[1]
# must-show 5: every row ends within 10 s (measured around the check only),
# stretched under instrumentation (see tests/_time_scale.py).
SECONDS = 10.0 * TIME_SCALE
MB = 1_000_000


# ---------------------------------------------------------------- builders


WIDE = CheckerLimits(max_digits=10**8)  # for building inputs beyond the default max_digits


def _cert(claim: str, game: dict, parameters: dict, witness: dict) -> dict:
    return seal({
        "format": "lqverify-certificate", "version": 1, "claim": claim,
        "statement": "a hostile-input test certificate", "game": game,
        "parameters": parameters, "witness": witness, "producer": {"name": "test_certificate_limits"},
    }, limits=WIDE)


def _game1() -> dict:
    """d = m1 = m2 = 1: A = 0, B = C = Q = Ru = Rv = Sigma0 = 1."""
    return {"A": [[0]], "B": [[1]], "C": [[1]], "Q": [[1]], "Ru": [[1]], "Rv": [[1]], "Sigma0": [[1]]}


def stabilizing_x(x) -> dict:
    """Valid when x > 0: with K = L = 0 the closed loop is A = 0, so the
    checks are X = x > 0 and X - 0 X 0 = x > 0, both with margin x."""
    return _cert("stabilizing", _game1(), {"K": [[0]], "L": [[0]]}, {"X": [[x]]})


def projection_y(y, L_hat=0) -> dict:
    """``kind = gd`` at ``L_tilde = 0``, ``zeta = 1/2``: ``L_hat = 0`` is in
    Omega, ``f(L_hat) = 0`` and ``Z = Y Y^T`` with ``Y = (0, y)`` gives
    ``g(Z) = -y^2 / Rv``: the gap is exactly ``y^2``."""
    return _cert("projection", _game1(), {"L_tilde": [[0]], "zeta": "1/2", "kind": "gd"},
                 {"L_hat": [[L_hat]], "Z_factor": [[0], [y]]})


def dump(cert: dict) -> str:
    """The file text (integers of any size written exactly)."""
    return certificates.dumps_certificate(cert, limits=WIDE)


def huge_int_text(digits: int) -> str:
    return "7" * digits


def resealed_text_with_x(x_literal: str, x_value) -> str:
    """A stabilizing certificate sealed for ``X = x_value`` whose file has
    the JSON text ``x_literal`` (written as is, not through ``json``) for
    that entry: it is valid iff ``x_literal`` is read as ``x_value``."""
    cert = stabilizing_x(x_value)
    cert["witness"] = {"X": [["__X__"]]}
    return json.dumps(cert, indent=1).replace('"__X__"', x_literal)


def projection_from_producer(case1) -> dict:
    """A genuine projection certificate of Case 1 (an inactive projection:
    ``L_tilde = 0.1 L*`` is inside Omega), with its witness edited: ``L_hat``
    set to ``L_tilde`` (so ``f(L_hat) = 0``) and ``Z_factor`` to the single
    column ``(0, 0, 0, 2^-550)`` (``Rv = 1``), so the gap is exactly
    ``2^-1100``; re-sealed."""
    from lqverify import solve_gare
    from lqverify.certificates.producer import certify_projection

    L_tilde = 0.1 * solve_gare(case1).L
    result = certify_projection(case1, L_tilde, zeta=0.1, kind="gd")
    cert = dict(getattr(result, "certificate", result))
    witness = dict(cert["witness"])
    witness["L_hat"] = cert["parameters"]["L_tilde"]
    witness["Z_factor"] = [[0.0]] * case1.d + [["0x1p-550"]]
    cert["witness"] = witness
    return seal(cert)


# ---------------------------------------------------------------- rows


@dataclass(frozen=True)
class Row:
    id: str
    build: Callable[[Path], Path]  # writes the input under the given directory, returns its path
    code: int
    why: str
    stderr: str = ""  # a fragment of the one-line message (exit 2) or "" (then stdout is checked)
    stdout: str = ""
    args: tuple[str, ...] = ()
    runner: str = "main"  # "main" (in process), "cli" (python -m lqverify verify), "script"


def _file(name: str, content: str | bytes) -> Callable[[Path], Path]:
    def build(tmp: Path) -> Path:
        path = tmp / name
        if isinstance(content, bytes):
            path.write_bytes(content)
        else:
            path.write_text(content)
        return path
    return build


def _lazy(name: str, make: Callable[[], str | bytes]) -> Callable[[Path], Path]:
    def build(tmp: Path) -> Path:
        return _file(name, make())(tmp)
    return build


def _padded_valid(size: int) -> bytes:
    text = dump(stabilizing_x(2)).encode()
    return text + b" " * (size - len(text))


def _too_wide_game(size: int) -> bytes:
    """About ``size`` bytes: a game whose ``A`` is 2001 x 2001 (one more
    than the default ``max_dim``), the other matrices padded to fill."""
    d = DEFAULT_LIMITS.max_dim + 1
    row = "[" + ",".join(["0.0"] * d) + "]"
    A = "[" + ",".join([row] * d) + "]"
    pad = " " * max(0, size - 2 * len(A) - 400)
    text = ('{"format": "lqverify-certificate", "version": 1, "claim": "stabilizing", "statement": "",'
            f' "game": {{"A": {A}, "B": [[1]], "C": [[1]], "Q": {A}, "Ru": [[1]], "Rv": [[1]],'
            ' "Sigma0": [[1]]}, "game_sha256": "' + "0" * 64 + '", "parameters": {}, "witness": {},'
            ' "producer": {}, "content_sha256": "' + "0" * 64 + '"}' + pad)
    return text.encode()


def _one_number(size: int) -> bytes:
    return resealed_text_with_x("1" + "0" * size, 1).encode()


def _nested(depth: int) -> bytes:
    return b"[" * depth + b"]" * depth


GAP_2_POW_MINUS_1100 = "1/" + str(2**1100)
BIG = 10**100_000  # 100,001 digits

ROWS = [
    # -- the precision limit: constant work whatever the magnitude
    Row("projection-gap-2^-1100", _lazy("gap.json", lambda: dump(projection_y("0x1p-550"))), 0,
        "valid: gap = 2^-1100 >= 0; sqrt_upper(2^-1100) is a few integer operations, not 2^50 float steps",
        stdout="eps_upper_float = 2.7133285516175262e-166"),  # = 2^-550
    Row("projection-gap-2^-1100-cli", _lazy("gap.json", lambda: dump(projection_y("0x1p-550"))), 0,
        "the same through `lqverify verify`", stdout="VALID", runner="cli"),
    Row("margin-10^5-digit-integer", _lazy("m.json", lambda: dump(stabilizing_x(BIG))), 0,
        "valid: margins X = 10^100000 (100,001 digits; no int-to-str limit on the way out)",
        stdout="VALID: all"),
    Row("derived-gap-2x10^5-digits", _lazy("g.json", lambda: dump(projection_y(certificates.canonical_number(Fraction(1, 3**209_590))))), 0,
        "valid: y = 3^-209590 (100,000-digit denominator), gap = y^2 has 200,000 digits",
        stdout="duality_gap_nonnegative"),
    Row("margin-10^5-digits-cli", _lazy("m.json", lambda: dump(stabilizing_x(BIG))), 0,
        "the same through `lqverify verify --json`", stdout='"valid": true', args=("--json",), runner="cli"),
    # -- integers of any size are numbers (the spec allows any integer)
    Row("json-integer-5000-digits", _lazy("i.json", lambda: resealed_text_with_x("9" * 5000, 10**5000 - 1)), 0,
        "a 5,000-digit JSON integer is read (JSON's int() refuses more than 4,300 digits)", stdout="VALID"),
    Row("string-integer-5000-digits", _lazy("s.json", lambda: dump(stabilizing_x("9" * 5000))), 0,
        "a 5,000-digit 'p' string is read", stdout="VALID"),
    Row("negative-5000-digit-integer", _lazy("n.json", lambda: resealed_text_with_x("-" + "9" * 5000, -(10**5000 - 1))), 1,
        "well formed, X < 0: the checks fail (exit 1, not a crash)", stdout="INVALID: failed check(s): X_pd"),
    Row("version-5000-digit-integer",
        _lazy("v.json", lambda: dump(stabilizing_x(2)).replace('"version": 1', '"version": ' + "9" * 5000)), 2,
        "malformed: an unsupported version, described without printing 5,000 digits",
        stderr="unsupported certificate version an integer of"),
    # -- size: never read more than max_bytes + 1 bytes
    Row("dev-zero", lambda tmp: Path("/dev/zero"), 2,
        "an endless file: read 64 MiB + 1 bytes, then refused", stderr="beyond the checker's limits"),
    Row("dev-zero-cli", lambda tmp: Path("/dev/zero"), 2,
        "the same through `lqverify verify`", stderr="raise with --max-bytes / --max-dim / --max-digits",
        runner="cli"),
    Row("dev-zero-script", lambda tmp: Path("/dev/zero"), 2,
        "the same through `python lqverify/certificates/checker.py`", stderr="max_bytes = 67108864",
        runner="script"),
    Row("50MB-valid-padded", _lazy("pad.json", lambda: _padded_valid(50 * MB)), 0,
        "valid: 50 MB is within max_bytes; trailing whitespace is JSON", stdout="VALID"),
    Row("50MB-over-lowered-max-bytes", _lazy("pad.json", lambda: _padded_valid(50 * MB)), 2,
        "the same file with --max-bytes 10000000: refused unparsed", stderr="more than max_bytes = 10000000",
        args=("--max-bytes", "10000000"), runner="cli"),
    Row("50MB-game-wider-than-max-dim", _lazy("wide.json", lambda: _too_wide_game(50 * MB)), 2,
        "d = 2001 > max_dim: refused before any entry is converted",
        stderr="game.A has 2001 rows, more than max_dim = 2000"),
    Row("50MB-one-integer", _lazy("one.json", lambda: _one_number(50 * MB)), 2,
        "a 50,000,001-digit JSON integer: over max_digits, refused before conversion",
        stderr="a JSON integer has 50000001 characters, more than max_digits = 1000000"),
    Row("50MB-one-number-string", _lazy("str.json", lambda: resealed_text_with_x('"' + "7" * (50 * MB) + '"', 1)), 2,
        "a 50,000,000-digit 'p' string: over max_digits", stderr="witness.X[0][0] has 50000000 characters"),
    Row("50MB-one-float-literal", _lazy("fl.json", lambda: resealed_text_with_x("0." + "1" * (50 * MB), float("0.1111111111111111"))), 0,
        "a 50,000,002-character JSON float literal: read in linear time as the binary64 0.1111111111111111 "
        "(float literals are not limited by max_digits)", stdout="VALID"),
    Row("50MB-float-literal-overflows", _lazy("fo.json", lambda: resealed_text_with_x("1" * (50 * MB) + ".5", 1)), 2,
        "50,000,000 integer digits before the point: the float overflows to infinity, rejected",
        stderr="expected a finite number, found inf"),
    Row("1e6+1-digit-integer", _lazy("d.json", lambda: resealed_text_with_x("1" + "0" * 1_000_000, 1)), 2,
        "one character over the default max_digits", stderr="more than max_digits = 1000000"),
    Row("1e6+1-digit-integer-raised", _lazy("d.json", lambda: resealed_text_with_x("1" + "0" * 1_000_000, 10**1_000_000)),
        0, "--max-digits 2000000: now read, and valid", stdout="VALID", args=("--max-digits", "2000000")),
    Row("max-dim-boundary-inclusive", _lazy("p.json", lambda: dump(projection_y("0x1p-550"))), 0,
        "--max-dim 1: d = m1 = m2 = r = 1 are within it (the limit is inclusive)", stdout="VALID",
        args=("--max-dim", "1")),
    Row("max-dim-lowered-cli", _lazy("p.json", lambda: dump(_cert("projection", _game1(),
        {"L_tilde": [[0]], "zeta": "1/2", "kind": "gd"}, {"L_hat": [[0]], "Z_factor": [[0, 0], [0, "0x1p-550"]]}))),
        2, "--max-dim 1 and a 2-column Z_factor", stderr="witness.Z_factor has 2 columns, more than max_dim = 1",
        args=("--max-dim", "1"), runner="cli"),
    Row("nested-100k", _lazy("deep.json", lambda: _nested(100_000)), 2,
        "100,000 nested lists: a JSON nesting limit, not a RecursionError traceback",
        stderr="nested too deeply"),
    # -- the grammar's open cases
    Row("utf8-bom", _lazy("bom.json", lambda: b"\xef\xbb\xbf" + dump(stabilizing_x(2)).encode()), 0,
        "one leading UTF-8 BOM is ignored (RFC 8259 allows a parser to)", stdout="VALID"),
    Row("utf8-bom-twice", _lazy("bom2.json", lambda: b"\xef\xbb\xbf" * 2 + dump(stabilizing_x(2)).encode()), 2,
        "only one: a second BOM is not JSON", stderr="is not valid JSON"),
    Row("utf16-bom", _lazy("bom16.json", lambda: dump(stabilizing_x(2)).encode("utf-16")), 2,
        "UTF-16 text is not UTF-8", stderr="is not UTF-8 text"),
    Row("hex-without-exponent", _lazy("h.json", lambda: resealed_text_with_x('"0x1.8"', Fraction(3, 2))), 0,
        "'0x1.8' is accepted and means 3/2 (the exponent defaults to p+0)", stdout="VALID"),
    Row("hex-without-exponent-value", _lazy("h2.json", lambda: resealed_text_with_x('"0x1.8"', 1)), 2,
        "sealed for X = 1, but '0x1.8' means 3/2: the fingerprint does not match",
        stderr="content_sha256 mismatch"),
    Row("hex-inexact", _lazy("hx.json", lambda: resealed_text_with_x('"0x1.00000000000001p0"', 1)), 2,
        "57 significant bits: not exactly a binary64 value, rejected",
        stderr="is not exactly a binary64 value"),
    Row("hex-beyond-range", _lazy("hr.json", lambda: resealed_text_with_x('"0x1p1024"', 1)), 2,
        "2^1024 is beyond the float range", stderr="larger than any finite binary64 value"),
    Row("hex-absurd-exponent", _lazy("ha.json", lambda: resealed_text_with_x('"0x1p-' + "9" * 5000 + '"', 1)), 2,
        "a 5,000-digit exponent: decided from its length, no power formed",
        stderr="smaller than any non-zero binary64 value"),
    Row("hex-long-exact", _lazy("hl.json", lambda: resealed_text_with_x('"0x1.8' + "0" * 100_000 + 'p0"', Fraction(3, 2))),
        0, "100,000 trailing zero hex digits: still exactly 3/2", stdout="VALID"),
    Row("leading-plus-string", _lazy("p1.json", lambda: resealed_text_with_x('"+2"', 2)), 2,
        "'+2' is not in the grammar", stderr="'+2' is not a number"),
    Row("leading-plus-hex", _lazy("p2.json", lambda: resealed_text_with_x('"+0x1p1"', 2)), 2,
        "'+0x1p1' is not in the grammar", stderr="'+0x1p1' is not a number"),
    Row("leading-plus-json", _lazy("p3.json", lambda: resealed_text_with_x("+2", 2)), 2,
        "JSON has no '+2'", stderr="is not valid JSON"),
    Row("hex-exponent-plus", _lazy("p4.json", lambda: resealed_text_with_x('"0x1p+1"', 2)), 0,
        "a '+' inside the hex exponent is what float.hex writes", stdout="VALID"),
    Row("long-non-number-string", _lazy("nn.json", lambda: resealed_text_with_x('"' + "a" * 2_000_000 + '"', 1)), 2,
        "not a number; the message shows 40 characters, not 2 MB", stderr="is not a number"),
    Row("not-utf8", _file("bin.json", b"\xff\xfe\x00garbage"), 2,
        "binary garbage", stderr="is not UTF-8 text"),
]


def _run(row: Row, path: Path, capsys) -> tuple[int, str, str, float]:
    argv = [str(path), *row.args]
    if row.runner == "main":
        capsys.readouterr()
        t0 = time.perf_counter()
        code = main(argv)
        elapsed = time.perf_counter() - t0
        out, err = capsys.readouterr()
        return code, out, err, elapsed
    if row.runner == "cli":
        cmd = [sys.executable, "-m", "lqverify", "verify", *argv]
    else:
        cmd = [sys.executable, str(CERT_DIR / "checker.py"), *argv]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=REPO, timeout=120)
    return proc.returncode, proc.stdout, proc.stderr, time.perf_counter() - t0


@pytest.mark.parametrize("row", ROWS, ids=[r.id for r in ROWS])
def test_hostile_input(row: Row, tmp_path, capsys):
    path = row.build(tmp_path)
    code, out, err, elapsed = _run(row, path, capsys)
    assert code == row.code, (row.why, code, err[-500:])
    assert elapsed < SECONDS, (row.why, elapsed)
    assert "Traceback" not in err and "internal error" not in err
    if row.code == 2:
        lines = err.strip().splitlines()
        assert len(lines) == 1 and len(lines[0]) < 600, err[:1000]  # one short line
        assert row.stderr in lines[0], (row.why, lines[0])
        assert out == ""
    else:
        assert row.stdout in out, (row.why, out[-2000:])
        assert row.stderr in err


# ---------------------------------------------------------------- details


def test_the_projection_gap_is_exactly_2_pow_minus_1100():
    report = verify(projection_y("0x1p-550"))
    assert report.valid
    assert report.derived["gap"] == GAP_2_POW_MINUS_1100
    assert report.derived["eps_upper_float"] == 2.0**-550  # the root is exact


def test_a_genuine_projection_certificate_edited_to_gap_2_pow_minus_1100(case1, tmp_path, capsys):
    cert = projection_from_producer(case1)
    path = tmp_path / "genuine.json"
    path.write_text(dump(cert))
    t0 = time.perf_counter()
    assert main([str(path)]) == 0, capsys.readouterr().err
    assert time.perf_counter() - t0 < SECONDS
    report = verify(path)
    assert report.derived["gap"] == GAP_2_POW_MINUS_1100
    assert report.derived["eps_upper_float"] == 2.0**-550


def test_the_10_pow_5_digit_margin_is_reported_exactly():
    report = verify(stabilizing_x(BIG))
    assert report.valid
    margins = {c.name: c.margin_exact for c in report.checks if c.margin_exact is not None}
    assert margins, report.checks
    # whatever method decided, the exact margins are integers of about 10^5 digits
    assert all(len(m) > 90_000 for m in margins.values()), {k: len(v) for k, v in margins.items()}


def test_integers_of_any_size_parse_to_themselves():
    n = 10**5000 - 1
    cert = parse_certificate(resealed_text_with_x("9" * 5000, n))
    assert int(cert.witness["X"][0, 0].p) == n
    assert to_fraction("9" * 5000) == n
    assert certificates.canonical_number(n) == "9" * 5000  # FLINT's conversion, no digit limit
    assert certificates.canonical_number(Fraction(1, n)) == "1/" + "9" * 5000


def test_dumps_writes_integers_beyond_the_int_to_str_limit():
    n = 10**6000 + 7
    cert = stabilizing_x(n)
    text = certificates.dumps_certificate(cert)
    assert parse_certificate(text).witness["X"][0, 0] == n


def test_limits_are_keyword_only_positive_and_applied_by_parse_certificate(tmp_path):
    with pytest.raises(TypeError):
        CheckerLimits(10)  # type: ignore[misc]
    for bad in (0, -1, 1.5, True):
        with pytest.raises(ValueError, match="positive integer"):
            CheckerLimits(max_dim=bad)
    assert DEFAULT_LIMITS == CheckerLimits(max_bytes=64 * 2**20, max_dim=2000, max_digits=10**6)
    text = dump(stabilizing_x(2))
    parse_certificate(text, limits=CheckerLimits(max_dim=1, max_digits=1))
    with pytest.raises(CertificateLimitError, match="max_bytes = 100") as info:
        parse_certificate(text, limits=CheckerLimits(max_bytes=100))
    assert info.value.limit == "max_bytes" and isinstance(info.value, CertificateFormatError)
    with pytest.raises(CertificateLimitError, match=r"witness.X\[0\]\[0\] has 3 characters") as info:
        parse_certificate(stabilizing_x("100"), limits=CheckerLimits(max_digits=2))
    assert info.value.limit == "max_digits" and info.value.path == "witness.X[0][0]"
    with pytest.raises(CertificateLimitError, match="max_digits = 2"):
        parse_certificate(stabilizing_x(100), limits=CheckerLimits(max_digits=2))  # an in-memory int
    with pytest.raises(CertificateLimitError, match="witness.Z_factor has 2 columns, more than max_dim = 1"):
        parse_certificate(_cert("projection", _game1(), {"L_tilde": [[0]], "zeta": "1/2", "kind": "gd"},
                                {"L_hat": [[0]], "Z_factor": [[0, 0], [0, 0]]}),
                          limits=CheckerLimits(max_dim=1))
    with pytest.raises(TypeError, match="CheckerLimits"):
        parse_certificate(text, limits={"max_dim": 3})  # type: ignore[arg-type]
    # the limits of the file reader: at most max_bytes + 1 bytes are read
    path = tmp_path / "c.json"
    path.write_text(text)
    parse_certificate(path, limits=CheckerLimits(max_bytes=len(text.encode())))
    with pytest.raises(CertificateLimitError, match="max_bytes"):
        parse_certificate(path, limits=CheckerLimits(max_bytes=len(text.encode()) - 1))


def test_the_grammar_decisions_at_the_number_level():
    assert to_fraction("0x1.8") == Fraction(3, 2)
    assert to_fraction("-0x.8") == Fraction(-1, 2)
    assert to_fraction("0X1P-1074") == Fraction(1, 2**1074)
    assert to_fraction("007/014") == Fraction(1, 2)
    for bad in ("+1", "+1/2", "+0x1p0", " 1", "1 ", "1_0", "0.5", "1e3", "1/0", "1/-2", "0x", "0x.p1",
                "0x1p", "٣", "0x1.00000000000001p0", "0x1p-1075", "0x3p-1076", "0x1p1024",
                "0x1p99999999999999999999999999"):
        with pytest.raises(CertificateFormatError):
            to_fraction(bad)


def test_the_cli_states_the_default_limits():
    """``lqverify verify --help`` states the defaults without importing FLINT;
    they must be CheckerLimits' defaults."""
    proc = subprocess.run([sys.executable, "-m", "lqverify", "verify", "--help"], capture_output=True,
                          text=True, cwd=REPO, timeout=120)
    assert proc.returncode == 0, proc.stderr
    help_text = " ".join(proc.stdout.split())
    for option, value in (("--max-bytes", DEFAULT_LIMITS.max_bytes), ("--max-dim", DEFAULT_LIMITS.max_dim),
                          ("--max-digits", DEFAULT_LIMITS.max_digits)):
        assert option in help_text and f"default {value}" in help_text, (option, help_text)


def test_bad_limit_options_are_usage_errors(tmp_path, capsys):
    path = tmp_path / "c.json"
    path.write_text(dump(stabilizing_x(2)))
    with pytest.raises(SystemExit) as info:
        main([str(path), "--max-dim", "0"])
    assert info.value.code == 2
    from lqverify.cli import main as cli_main

    assert cli_main(["verify", str(path), "--max-digits", "-3"]) == 2
    assert "positive integer" in capsys.readouterr().err
