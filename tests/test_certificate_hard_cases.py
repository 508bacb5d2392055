"""Hard certificates (``tests/certificate_hard_cases.py``) through the
checker's command line, each in a fresh process, with its exit status, its
verdict, its wall time and its peak memory.

One row per certificate: what it is, the exit status it must get (0 valid,
1 a check fails, 2 malformed or beyond the limits; never 3, an internal
error) and a fragment of the verdict, the last line of the output (stdout
for 0 and 1, the one-line message on stderr for 2).  Each row writes its
file under ``tmp_path`` and runs ``python -m lqverify.certificates.checker
FILE`` in a new interpreter, reaped with :func:`os.wait4` so that the
child's own peak resident set size is measured (``ru_maxrss``, KiB on
Linux).  Every row must end within ``SECONDS`` of wall time (interpreter
start-up included) and ``MAX_RSS_KIB`` of memory; a run longer than
``TIMEOUT`` is killed and reported as a timeout.

The child runs without ``LQVERIFY_DEFINITENESS_CROSS_CHECK`` (which
``tests/conftest.py`` sets for the suite): the limits are on the checker as
shipped, not on the test suite's doubled decisions.  Set
``LQVERIFY_HARD_CASES_ROOT`` to a checkout to run that checkout's checker
(its directory is put first on ``PYTHONPATH`` and is the child's working
directory); the builders always come from this one.

``python tests/test_certificate_hard_cases.py [ROW_ID ...]`` prints the
table of measurements without pytest.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

if __package__ in (None, ""):  # run as a script: make ``tests`` importable
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import pytest

from lqverify.certificates import seal
from tests import certificate_hard_cases as hard
from tests._time_scale import TIME_SCALE

REPO = Path(__file__).resolve().parents[1]
SECONDS = 20.0 * TIME_SCALE
TIMEOUT = 180.0 * TIME_SCALE
MAX_RSS_KIB = 1024 * 1024  # 1 GiB
BUILD_SECONDS = 120.0 * TIME_SCALE  # a bound on the builders (not the checker), against a runaway
CROSS_CHECK_ENV = "LQVERIFY_DEFINITENESS_CROSS_CHECK"


@dataclass(frozen=True)
class Row:
    """One hard certificate and what the checker must say about it.

    Attributes
    ----------
    id : str
        The test id.
    build : callable
        Returns the sealed certificate.
    code : int
        The exit status required.
    fragment : str
        Required in the last line of the output.
    why : str
        Why that is the right outcome.
    seconds : float
        The wall-time bound (default ``SECONDS``, the issue's 20 s; larger
        only for the files at the checker's limits, whose time docs/certificates.md
        states).
    """

    id: str
    build: Callable[[], dict]
    code: int
    fragment: str
    why: str
    seconds: float = 20.0


def _pair(key: str) -> Callable[[], dict]:
    return lambda: hard.gamma_star_pair()[key]


ROWS = [
    # -- no-attenuation with a singular disturbance weight: false claims
    Row("zero-weight-channel", hard.zero_weight_channel, 1, "game_Rv_pd",
        "Case 1 plus an unused, unweighted disturbance attenuates like Case 1; Rv0 is singular"),
    Row("rv-zero-c-zero", hard.rv_zero_c_zero, 1, "game_Rv_pd",
        "the disturbance does nothing (C = 0, Rv = 0): attenuation holds at every gamma"),
    # -- both sides of gamma* = 1
    Row("gamma-star-attenuation", _pair("attenuation"), 0, "VALID: all",
        "K = 0, P = 1 at gamma = 1: the bounded-real LMI is the zero matrix"),
    Row("gamma-star-no-attenuation", _pair("no_attenuation"), 0, "VALID: all",
        "tr(Z F0) = 1 - gamma^2 = 0 at gamma* = 1"),
    Row("gamma-above-no-attenuation", _pair("no_attenuation_above"), 1, "failed check(s): sign",
        "gamma = 1001/1000 > gamma*: tr(Z F0) < 0"),
    Row("gamma-below-attenuation", _pair("attenuation_below"), 1, "failed check(s): bounded_real_lmi",
        "gamma = 999/1000 < gamma*: C'PC - gamma^2 > 0"),
    # -- hex exponents with 5,000 leading zeros
    Row("hex-exponent-5000-zeros", hard.hex_exponent, 0, "VALID: all", "X = 0x1p+0...01 = 2"),
    Row("hex-exponent-5000-zeros-negative", lambda: hard.hex_exponent(exponent="-1"), 0, "VALID: all",
        "X = 0x1p-0...01 = 1/2"),
    Row("hex-exponent-5000-zeros-beyond-range", lambda: hard.hex_exponent(exponent="+2000"), 2,
        "larger than any finite binary64 value", "X = 2^2000 is not a binary64 value"),
    # -- no-attenuation with singular Q or Ru: failed checks, not a crash
    Row("singular-Q-no-attenuation", hard.singular_q_no_attenuation, 1, "failed check(s): game_Q_pd",
        "Q = diag(1, 0) is not positive definite (and Q^-1 does not exist)"),
    Row("singular-Ru-no-attenuation", hard.singular_ru_no_attenuation, 1, "failed check(s): game_Ru_pd",
        "Ru = 0 is not positive definite (and Ru^-1 does not exist)"),
    # -- 40-digit denominators everywhere
    Row("big-rational-stabilizing-40", lambda: hard.big_rational_stabilizing(40), 0, "VALID: all",
        "||A|| < 1/2, X = I + E with ||E|| < 1/4: X - A X A^T >= 7/16 I"),
    Row("big-rational-stabilizing-60", lambda: hard.big_rational_stabilizing(60), 0, "VALID: all",
        "as for n = 40"),
    Row("big-rational-stabilizing-40-false", lambda: hard.big_rational_stabilizing(40, valid=False), 1,
        "failed check(s): stein_X", "A = 3/2 I + small is unstable"),
    Row("big-rational-stabilizing-60-false", lambda: hard.big_rational_stabilizing(60, valid=False), 1,
        "failed check(s): stein_X", "as for n = 40"),
    # -- nash whose PSD checks are singular
    Row("singular-psd-nash-40", lambda: hard.singular_psd_nash(40), 0, "VALID: all",
        "Sigma0 = D G G^T D, diag(S, 1) and diag(-S, -1) are singular and semidefinite, 80-digit "
        "distinct denominators: the elimination in reduced rationals decides"),
    Row("singular-psd-nash-40-false", lambda: hard.singular_psd_nash(40, valid=False), 1,
        "game_Sigma0_psd", "z = D^-1 (e_0 - e_39) gives z^T Sigma0 z = -10^-30 / d_0^2"),
    Row("singular-psd-nash-40-rational-factor", lambda: hard.singular_psd_nash(40, rational_factor=True), 2,
        "max_exact_work", "G of 40-digit rationals: entries of 3,000 digits; the elimination (about 30 s) "
        "is refused before it starts, naming the check"),
    Row("singular-psd-nash-600-dyadic", lambda: hard.singular_psd_nash(600, big_denominators=False), 2,
        "max_exact_work", "rank 300 of 600: the rank split's 76 primes (about 7 s per check) are refused "
        "before they start, naming the check"),
    Row("singular-psd-nash-600-dyadic-rank-2",
        lambda: hard.singular_psd_nash(600, big_denominators=False, rank=2), 0, "VALID: all",
        "rank 2 of 600 (a few initial states): the rank split decides"),
    Row("singular-psd-nash-600-dyadic-false",
        lambda: hard.singular_psd_nash(600, big_denominators=False, valid=False), 1, "game_Sigma0_psd",
        "z = e_0 - e_599 gives z^T Sigma0 z = -2^-30: a refuting vector, before any exact work"),
    Row("singular-psd-nash-600-dyadic-false-tiny",
        lambda: hard.singular_psd_nash(600, big_denominators=False, valid=False, tiny=True), 2,
        "max_exact_work", "z^T Sigma0 z = -2^-100 is below what floats resolve: only the elimination "
        "(about 1e12 word operations) could refute it, refused before it starts"),
    # -- the largest default dimension
    Row("diagonal-stabilizing-2000", hard.diagonal_stabilizing, 0, "VALID: all",
        "A = I/2, X = I: X - A X A^T = 3/4 I"),
    # -- at max_bytes: the peak memory docs/certificates.md states
    Row("dense-stabilizing-at-max-bytes", hard.dense_stabilizing, 0, "VALID: all",
        "63 MB of JSON floats (d = 840): the documented peak memory at the byte limit", seconds=90.0),
    Row("big-rational-stabilizing-at-max-bytes", lambda: hard.big_rational_stabilizing(300), 0, "VALID: all",
        "59 MB of 40-digit rationals (d = 300): the enclosures decide", seconds=60.0),
    Row("wide-diagonal-stabilizing-at-max-bytes", lambda: hard.diagonal_stabilizing(wide=True), 0,
        "VALID: all", "d = m1 = 2000, seven square matrices (56 MB): the most exact matrices per byte",
        seconds=60.0),
]


@dataclass(frozen=True)
class Measurement:
    """What one run of the checker did.

    Attributes
    ----------
    code : int or None
        The exit status (None when it was killed at ``TIMEOUT``, or by a
        signal).
    seconds : float
        Wall time from start to exit.
    rss_mib : float
        The child's peak resident set size, MiB.
    last_line : str
        The last non-empty line of stdout (of stderr when stdout is empty).
    timed_out : bool
        Killed at ``TIMEOUT``.
    build_seconds : float
        Time to build and write the file.
    size_bytes : int
        The file's size.
    stderr : str
        The end of stderr.
    """

    code: int | None
    seconds: float
    rss_mib: float
    last_line: str
    timed_out: bool
    build_seconds: float
    size_bytes: int
    stderr: str


def _checker_root() -> Path:
    return Path(os.environ.get("LQVERIFY_HARD_CASES_ROOT", str(REPO))).resolve()


def _child_env(root: Path) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k != CROSS_CHECK_ENV}
    env["PYTHONPATH"] = os.pathsep.join([str(root), *filter(None, [env.get("PYTHONPATH")])])
    return env


def _last_line(text: str) -> str:
    lines = [line for line in text.splitlines() if line.strip()]
    return lines[-1] if lines else ""


def measure(row: Row, directory: Path) -> Measurement:
    """Build ``row``'s certificate under ``directory`` and run the checker
    on it in a fresh process.

    Parameters
    ----------
    row : Row
        The row.
    directory : Path
        Where the file and the captured output go.

    Returns
    -------
    Measurement
        Exit status, wall time, peak memory and verdict.
    """
    t0 = time.perf_counter()
    path = hard.write(row.build(), directory / f"{row.id}.json")
    build_seconds = time.perf_counter() - t0
    root = _checker_root()
    out_path, err_path = directory / f"{row.id}.stdout", directory / f"{row.id}.stderr"
    with open(out_path, "wb") as out, open(err_path, "wb") as err:
        start = time.perf_counter()
        proc = subprocess.Popen([sys.executable, "-m", "lqverify.certificates.checker", str(path)],
                                stdout=out, stderr=err, stdin=subprocess.DEVNULL, cwd=root,
                                env=_child_env(root))
        timed_out = False
        while True:
            pid, status, usage = os.wait4(proc.pid, os.WNOHANG)
            if pid:
                break
            if time.perf_counter() - start > TIMEOUT:
                proc.kill()
                pid, status, usage = os.wait4(proc.pid, 0)
                timed_out = True
                break
            time.sleep(0.005)
        seconds = time.perf_counter() - start
    proc.returncode = os.waitstatus_to_exitcode(status)  # reaped here, not by Popen
    code = None if timed_out or proc.returncode < 0 else proc.returncode
    stdout, stderr = out_path.read_text(errors="replace"), err_path.read_text(errors="replace")
    return Measurement(
        code=code,
        seconds=seconds,
        rss_mib=usage.ru_maxrss / 1024,
        last_line=_last_line(stdout) or _last_line(stderr),
        timed_out=timed_out,
        build_seconds=build_seconds,
        size_bytes=path.stat().st_size,
        stderr=stderr[-500:],
    )


def _problems(row: Row, m: Measurement) -> list[str]:
    problems = []
    if m.timed_out:
        problems.append(f"timed out after {TIMEOUT:.0f} s")
    elif m.code != row.code:
        problems.append(f"exit {m.code}, expected {row.code}")
    if m.code == 3:
        problems.append("internal error (exit 3)")
    if row.fragment not in m.last_line:
        problems.append(f"{row.fragment!r} not in the last line")
    if m.seconds > row.seconds * TIME_SCALE:
        problems.append(f"{m.seconds:.1f} s > {row.seconds * TIME_SCALE:.0f} s")
    if m.rss_mib * 1024 > MAX_RSS_KIB:
        problems.append(f"peak RSS {m.rss_mib:.0f} MiB > {MAX_RSS_KIB // 1024} MiB")
    if m.build_seconds > BUILD_SECONDS:
        problems.append(f"building took {m.build_seconds:.1f} s > {BUILD_SECONDS:.0f} s (the builder's or seal()'s cost)")
    return problems


def _summary(row: Row, m: Measurement) -> str:
    code = "timeout" if m.timed_out else str(m.code)
    return (f"{row.id}: exit {code} (expected {row.code}), {m.seconds:.2f} s, {m.rss_mib:.0f} MiB, "
            f"{m.size_bytes / 1e6:.2f} MB built in {m.build_seconds:.2f} s; last line: {m.last_line[:200]}")


#: Rows of many megabytes or seconds: marked ``heavy``, so that ``make test``
#: runs them one at a time after the parallel suite (their times are bounds
#: on the checker, not on the other tests sharing its cores).
HEAVY = {"singular-psd-nash-40-rational-factor", "singular-psd-nash-600-dyadic",
         "singular-psd-nash-600-dyadic-rank-2", "singular-psd-nash-600-dyadic-false",
         "singular-psd-nash-600-dyadic-false-tiny", "diagonal-stabilizing-2000",
         "dense-stabilizing-at-max-bytes", "big-rational-stabilizing-at-max-bytes",
         "wide-diagonal-stabilizing-at-max-bytes"}


@pytest.mark.parametrize("row", [pytest.param(r, marks=pytest.mark.heavy) if r.id in HEAVY else r for r in ROWS],
                         ids=[r.id for r in ROWS])
def test_hard_certificate(row: Row, tmp_path, record_property):
    m = measure(row, tmp_path)
    for key in ("code", "seconds", "rss_mib", "size_bytes", "build_seconds", "last_line"):
        record_property(key, getattr(m, key))
    print(_summary(row, m))
    problems = _problems(row, m)
    assert not problems, f"{row.why}: " + "; ".join(problems) + f"\n{_summary(row, m)}\nstderr: {m.stderr}"


@pytest.mark.parametrize("build", [
    lambda: hard.diagonal_stabilizing(5),
    lambda: hard.singular_psd_nash(6, big_denominators=False),
    lambda: hard.singular_psd_nash(6, big_denominators=False, valid=False),
], ids=["diagonal", "nash-dyadic", "nash-dyadic-false"])
def test_the_fast_seal_gives_the_fingerprints_of_seal(build):
    """The builders that seal a faster twin (floats for integers and
    ``"p/q"`` strings) get the fingerprints ``seal`` gives the certificate
    itself, which also parses."""
    cert = build()
    again = seal(cert, limits=hard.WIDE)
    assert (again["game_sha256"], again["content_sha256"]) == (cert["game_sha256"], cert["content_sha256"])


def test_the_builders_are_deterministic():
    for build in (lambda: hard.big_rational_stabilizing(3, seed=5), lambda: hard.singular_psd_nash(4, seed=5)):
        assert build() == build()
    assert hard.big_rational_stabilizing(3, seed=5) != hard.big_rational_stabilizing(3, seed=6)


def _main(ids: list[str]) -> int:
    import tempfile

    rows = [r for r in ROWS if not ids or r.id in ids]
    print(f"checker: {_checker_root()}")
    print("| row | expected | exit | wall s | peak RSS MiB | file MB | build s | last line |")
    print("|---|---|---|---|---|---|---|---|")
    failures = 0
    with tempfile.TemporaryDirectory() as tmp:
        for row in rows:
            m = measure(row, Path(tmp))
            problems = _problems(row, m)
            failures += bool(problems)
            code = "timeout" if m.timed_out else m.code
            line = m.last_line.replace("|", "\\|")[:160]
            print(f"| {row.id} | {row.code} | {code} | {m.seconds:.2f} | {m.rss_mib:.0f} | "
                  f"{m.size_bytes / 1e6:.2f} | {m.build_seconds:.2f} | {line} |"
                  + (f" **{'; '.join(problems)}**" if problems else ""), flush=True)
            for leftover in Path(tmp).iterdir():
                leftover.unlink()
    return 1 if failures else 0


if __name__ == "__main__":
    raise SystemExit(_main(sys.argv[1:]))
