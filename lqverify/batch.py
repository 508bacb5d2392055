r"""Batches: solve, certify, verify or find the optimal attenuation of many
games (or certificates), on Dask.

A batch is a list of inputs, each run by one task that never raises: its
outcome, message and numbers become one *row*, its product (the solution,
the certificate, the verification report) one output file.  Inputs come
from

* a folder: every ``*.json`` file in it (game files, or certificates for
  ``verify``), in name order, except ``results.json`` (a batch's table);
* a JSON-lines file (``.jsonl``/``.ndjson``): one game object per line;
* a *sweep*: a base game and a grid over one scale factor of one matrix
  (``Rv=0.01:1:40``: 40 factors from 0.01 to 1, log-spaced unless
  ``linear``), each point the game with that matrix multiplied by the
  factor: how one finds the smallest disturbance weight with a value.

The tasks run on Dask (``distributed``): by default an embedded
``LocalCluster`` of ``workers`` processes with one thread each and BLAS
pinned to one thread, or an existing cluster given by its scheduler
address.  ``workers=1`` runs serially in this process, without Dask.

Bookkeeping, so that nothing is lost or repeated:

* every finished task's row is written at once to ``OUTDIR/rows/`` and its
  output to ``OUTDIR``, atomically (a temporary file, then a rename);
* a rerun of the same command skips the inputs whose row says *done* for
  the same input bytes and options and whose output file still has the
  recorded SHA-256 (resume); timeouts and internal errors are retried;
* a task's error or timeout (``timeout`` seconds, enforced by running it in
  a child process that is killed) is its row's outcome; a killed worker's
  tasks are rescheduled by Dask;
* a certificate is the same bytes whatever the worker count and order
  (certificates carry no timings; BLAS runs single-threaded in every task).

``gamma`` brackets each game's optimal H-infinity attenuation ``gamma*`` with
:func:`lqverify.robust.attenuation` (``rtol``, ``certify``); its row has
``gamma_lo``, ``gamma_hi``, ``relative_gap`` and the two ends' statuses, and
its outputs are the two certificates, ``NAME.attenuation.json`` and
``NAME.no-attenuation.json``, when they were obtained (so ``batch verify
OUTDIR`` checks them all).

At the end ``results.csv``, ``results.json`` and ``summary.md`` (counts per
outcome; for a sweep, where the outcome changes along the grid and a plot
``sweep.png`` of the outcome and the Assumption 1 margins against the
factor; for ``gamma``, a table of the brackets) are written from all rows,
old and new.
"""

from __future__ import annotations

import csv
import dataclasses
import hashlib
import io
import itertools
import json
import math
import multiprocessing
import os
import re
import sys
import tempfile
import textwrap
import time
import traceback
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .certificates._schema import GAME_CLAIMS
from .errors import InvalidOptionError, LQVerifyError

__all__ = [
    "COMMANDS",
    "OUTCOMES",
    "BatchItem",
    "BatchResult",
    "parse_sweep",
    "collect_inputs",
    "run_item",
    "run_batch",
]

COMMANDS = ("solve", "certify", "verify", "gamma")
#: ``ok``: done and holds; ``fails``: done, a condition fails (the CLI's exit
#: 1); ``invalid``: bad input (exit 2); ``timeout``; ``error``: an internal
#: error (exit 3).  The first three are final; a rerun retries the others.
OUTCOMES = ("ok", "fails", "invalid", "timeout", "error")
FINAL_OUTCOMES = ("ok", "fails", "invalid")
EXIT_CODES = {"ok": 0, "fails": 1, "invalid": 2, "error": 3, "timeout": 124}
#: The claims a batch certifies (``all``: the four that are about the game;
#: ``nonconvexity`` searches each game for a witness).
BATCH_CLAIMS = GAME_CLAIMS
SWEEP_KEYS = ("A", "B", "C", "Q", "Ru", "Rv", "Sigma0")
#: Relative cost of a claim's task (measured at d = 30: inner-bound 1.6 s,
#: nash 0.23 s, projection and stabilizing 0.1 s), for the order of submission.
_CLAIM_COST = {"inner-bound": 3, "nash": 2, "projection": 1, "stabilizing": 1}

#: The row fields that name an output file, and the fields of their SHA-256:
#: ``output`` for solve, certify and verify, the two certificates for gamma.
_OUTPUT_FIELDS = {"output": "output_sha256", "upper_certificate": "upper_sha256",
                  "lower_certificate": "lower_sha256"}
_COMMAND_OUTPUTS = {"gamma": ("upper_certificate", "lower_certificate")}
#: The options a command's result depends on (a rerun with others redoes it).
_DIGEST_KEYS = {"gamma": ("rtol", "certify")}
_DEFAULT_DIGEST_KEYS = ("claim", "seed", "budget")

_NAME_OK = re.compile(r"[^A-Za-z0-9._=+-]+")


def _safe_name(text: str) -> str:
    return _NAME_OK.sub("_", text).strip("._") or "game"


def _sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


@dataclass(frozen=True)
class BatchItem:
    """One input of a batch.

    Attributes
    ----------
    name : str
        Unique within the batch and safe as a file name; outputs and rows
        are named after it.
    source : str
        Where it came from (a path, ``FILE:line N``, or the sweep point).
    path : str or None
        The file it came from (folder inputs), for messages and suffixes:
        the task reads ``content``, so no worker needs the file.
    content : bytes or None
        The file's bytes (folder inputs).
    data : dict or None
        The game as a JSON-ready mapping (JSON-lines and sweep inputs).
    factor : float or None
        The sweep factor.
    digest : str
        SHA-256 of the input's bytes: a rerun redoes an input that changed.
    """

    name: str
    source: str
    path: str | None = None
    content: bytes | None = None
    data: dict | None = None
    factor: float | None = None
    digest: str = ""


@dataclass(frozen=True)
class BatchResult:
    """What a batch did.

    Attributes
    ----------
    rows : list of dict
        One per input (and claim), in input order, old (resumed) and new.
    counts : dict
        Rows per outcome.
    ran, skipped : int
        Tasks run now, and inputs skipped because a valid output existed.
    elapsed : float
        Seconds.
    outdir : pathlib.Path
        Where the outputs, rows and tables are.
    engine : str
        ``"serial"``, ``"local Dask cluster (N workers)"``, ``"dask
        (ADDRESS)"`` or ``"dask (given client)"``.
    failed : int, default 0
        Rows whose outcome is not ``ok`` (the CLI's exit status is 1 when
        there are any).
    """

    rows: list[dict]
    counts: dict[str, int]
    ran: int
    skipped: int
    elapsed: float
    outdir: Path
    engine: str
    failed: int = field(default=0)

    @property
    def ok(self) -> bool:
        """Every row's outcome is ``ok``."""
        return self.failed == 0


# ---------------------------------------------------------------------------
# Inputs
# ---------------------------------------------------------------------------


def parse_sweep(spec: str, *, linear: bool = False) -> tuple[str, list[float]]:
    """Parse ``KEY=LO:HI:N`` into the matrix name and the ``N`` factors.

    Parameters
    ----------
    spec : str
        E.g. ``"Rv=0.01:1:40"``: ``N >= 2`` factors from ``LO`` to ``HI``
        (both included, ``0 < LO < HI``).
    linear : bool, default False
        Even spacing instead of logarithmic (keyword-only).

    Returns
    -------
    key : str
        One of ``A, B, C, Q, Ru, Rv, Sigma0``.
    factors : list of float
        Increasing.

    Raises
    ------
    InvalidOptionError
        A malformed spec.
    """
    m = re.fullmatch(r"\s*(\w+)\s*=\s*([^:]+):([^:]+):([^:]+)\s*", spec)
    if not m:
        raise InvalidOptionError(f"--sweep must be KEY=LO:HI:N (e.g. Rv=0.01:1:40); got {spec!r}")
    key = m.group(1)
    if key not in SWEEP_KEYS:
        raise InvalidOptionError(f"--sweep: {key!r} is not a matrix of the game "
                                 f"({', '.join(SWEEP_KEYS)})")
    try:
        lo, hi, n = float(m.group(2)), float(m.group(3)), int(m.group(4))
    except ValueError:
        raise InvalidOptionError(f"--sweep: LO and HI must be numbers and N an integer; "
                                 f"got {spec!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo < hi and 2 <= n <= 100_000):
        raise InvalidOptionError(f"--sweep needs 0 < LO < HI and 2 <= N <= 100000; got {spec!r}")
    if linear:
        factors = [lo + (hi - lo) * i / (n - 1) for i in range(n)]
    else:
        factors = [lo * (hi / lo) ** (i / (n - 1)) for i in range(n)]
    factors[0], factors[-1] = lo, hi
    return key, factors


def collect_inputs(command: str, source: str | os.PathLike[str], *, sweep: str | None = None,
                   linear: bool = False) -> list[BatchItem]:
    """The inputs of a batch, in order.

    Parameters
    ----------
    command : {"solve", "certify", "verify", "gamma"}
        ``verify`` takes certificate files (a folder or one file).
    source : str or os.PathLike
        A folder, a JSON-lines file, or (with ``sweep``) the base game (a
        file or a built-in name).
    sweep : str or None, default None
        ``KEY=LO:HI:N`` (see :func:`parse_sweep`).
    linear : bool, default False
        Even spacing of the sweep.

    Returns
    -------
    list of BatchItem

    Raises
    ------
    InvalidOptionError
        A missing or empty input, a sweep with ``verify``, a malformed sweep.
    GameFileError
        The sweep's base game cannot be read.
    InvalidGameError
        The sweep's base game is invalid.
    """
    from .game import game_to_dict, load_game

    if command not in COMMANDS:
        raise InvalidOptionError(f"command must be one of {', '.join(COMMANDS)}; got {command!r}")
    if sweep is not None:
        if command == "verify":
            raise InvalidOptionError("--sweep makes games; verify takes certificate files")
        key, factors = parse_sweep(sweep, linear=linear)
        base = load_game(source)
        data = game_to_dict(base)
        stem = _safe_name(base.name or Path(str(source)).stem)
        items = []
        for i, f in enumerate(factors):
            point = dict(data)
            point[key] = [[f * x for x in row] for row in data[key]]
            point["name"] = f"{stem}-{key}-{i:03d}"
            text = json.dumps(point, sort_keys=True).encode()
            items.append(BatchItem(name=point["name"], source=f"{source} with {key} x {f:.6g}",
                                   data=point, factor=f, digest=_sha256(text)))
        return items
    path = Path(source)
    if not path.exists():
        raise InvalidOptionError(f"input {str(path)!r} does not exist (a folder of "
                                 f"{'certificates' if command == 'verify' else 'game files'}, a "
                                 "JSON-lines file, or a base game with --sweep)")
    if path.is_dir():
        # (results.json is a batch's own table, not an input: a batch's
        # output folder can be verified as it is.)
        files = sorted(p for p in path.iterdir() if p.suffix == ".json" and p.is_file()
                       and not p.name.startswith(".") and p.name != "results.json")
        if not files:
            raise InvalidOptionError(f"input folder {str(path)!r} holds no .json files")
        return _unique([_file_item(p) for p in files])
    if path.suffix in (".jsonl", ".ndjson"):
        if command == "verify":
            raise InvalidOptionError("verify takes certificate files (a folder or one .json "
                                     "file), not JSON lines")
        items = []
        for n, line in enumerate(path.read_text(encoding="utf-8").splitlines(), start=1):
            if not line.strip():
                continue
            try:
                data = json.loads(line)
            except json.JSONDecodeError as exc:
                data = {"_unparsable": f"line {n} is not valid JSON: {exc.msg}"}
            label = data.get("name") if isinstance(data, dict) else None
            name = _safe_name(label if isinstance(label, str) and label else f"{path.stem}-{n:05d}")
            items.append(BatchItem(name=name, source=f"{path}:{n}",
                                   data=data if isinstance(data, dict) else {"_unparsable":
                                   f"line {n} is not a JSON object"},
                                   digest=_sha256(line.encode())))
        if not items:
            raise InvalidOptionError(f"{str(path)!r} holds no games")
        return _unique(items)
    if command == "verify" and path.suffix == ".json":
        return [_file_item(path)]
    raise InvalidOptionError(f"input {str(path)!r} is neither a folder nor a .jsonl file "
                             "(for one game use lqverify solve/certify, or --sweep)")


def _file_item(p: Path) -> BatchItem:
    data = p.read_bytes()
    return BatchItem(name=_safe_name(p.stem), source=str(p), path=str(p), content=data,
                     digest=_sha256(data))


def _unique(items: list[BatchItem]) -> list[BatchItem]:
    seen: dict[str, int] = {}
    out = []
    for it in items:
        k = seen.get(it.name, 0)
        seen[it.name] = k + 1
        out.append(it if k == 0 else dataclasses.replace(it, name=f"{it.name}-{k + 1}"))
    return out


# ---------------------------------------------------------------------------
# One task
# ---------------------------------------------------------------------------


def _outcome_of(exc: BaseException) -> str:
    """The CLI's exit-code rule: a failed condition (ArithmeticError) is
    ``fails``, other bad input (ValueError, unreadable file) ``invalid``."""
    if isinstance(exc, ArithmeticError):
        return "fails"
    if isinstance(exc, (ValueError, OSError, json.JSONDecodeError)):
        return "invalid"
    return "error"


def _load(item: BatchItem):
    from .game import game_from_bytes, game_from_dict

    if item.content is not None:
        return game_from_bytes(item.content, origin=item.path or item.source,
                               name=Path(item.path or item.name).stem)
    assert item.data is not None  # an item holds a file's content or the game's data
    if "_unparsable" in item.data:
        from .errors import GameFileError

        raise GameFileError(item.data["_unparsable"])
    return game_from_dict(item.data, name=item.name)


def _solve(item: BatchItem, options: dict) -> tuple[dict, str | None]:
    from .errors import AssumptionError, NoStabilizingSolutionError
    from .riccati import solve_gare

    game = _load(item)
    try:
        sol = solve_gare(game)
    except (NoStabilizingSolutionError, AssumptionError) as exc:
        label = ("(Q, A) not detectable" if "detectable" in str(exc)
                 else "no stabilizing GARE solution")
        return {"d": game.d, "condition": label, "outcome": "fails",
                "message": " ".join(str(exc).split())}, None
    rep = sol.assumption
    fails = rep.failures()
    i_fails = [f for f in fails if "(ii)" not in f]
    row = {"d": game.d, "status": sol.status, "value": sol.value,
           "P_min_eig": rep.P_min_eig, "Rv_minus_CtPC_min_eig": rep.Rv_minus_CtPC_min_eig,
           "spectral_radius": rep.spectral_radius,
           "Q_minus_LtRvL_min_eig": rep.Q_minus_LtRvL_min_eig,
           "assumption_i": rep.i, "assumption_ii": rep.ii,
           "condition": "value" if not i_fails else _condition(i_fails[0]),
           "residual": sol.riccati_residual}
    out = {"game": game.name, "status": sol.status, "message": sol.message,
           "P": sol.P.tolist(), "K": sol.K.tolist(), "L": sol.L.tolist(), "value": sol.value,
           "assumption": rep.as_dict(), "riccati_residual": sol.riccati_residual,
           "method": sol.method, "warnings": list(sol.warnings)}
    row["outcome"] = "ok" if sol.status == "solved" else "fails"
    row["message"] = sol.message
    return row, json.dumps(out, sort_keys=True, indent=1) + "\n"


def _condition(failure: str) -> str:
    """A short label of an Assumption 1 failure message."""
    for needle, label in (("P* is not positive definite", "P* not > 0"),
                          ("Rv - C^T P* C", "Rv - C'P*C not > 0"),
                          ("not stabilizing", "(K*, L*) not stabilizing")):
        if needle in failure:
            return label
    return _shorten(failure)


def _shorten(text: str, width: int = 60) -> str:
    """``text`` cut at a word boundary to ``width`` characters, marked as
    cut ("Rv is lar" read as a word)."""
    return textwrap.shorten(str(text), width=width, placeholder=" ...")


def _short_status(status: str) -> str:
    """An end's status for a row: ``certified``, ``not requested``, ``no
    lower end``, or the reason's first clause (up to its first ``;``),
    shortened at a word boundary; the row's message keeps it all."""
    return _shorten(re.split(r";\s", str(status), maxsplit=1)[0])


def _certify(item: BatchItem, options: dict) -> tuple[dict, str | None]:
    from .certificates.producer import certify_claim

    game = _load(item)
    claim = options["claim"]
    res = certify_claim(game, claim, seed=options.get("seed", 0),
                        budget=options.get("budget", 2000))
    text = res.dumps()
    row = {"d": game.d, "claim": claim, "margin": res.margin,
           "verifications": res.verifications, "valid": res.report.valid,
           "outcome": "ok", "message": f"{claim}: certified"}
    derived = res.report.derived
    for key in ("eps", "gap", "lower", "upper"):
        if f"{key}_float" in derived:
            row[key] = derived[f"{key}_float"]
    return row, text


def _verify(item: BatchItem, options: dict) -> tuple[dict, str | None]:
    from .certificates import verify

    report = verify(item.content)
    failed = [c.name for c in report.failed_checks()]
    row = {"claim": report.claim, "valid": report.valid,
           "checks": len(report.checks), "failed_checks": " ".join(failed),
           "outcome": "ok" if report.valid else "fails",
           "message": "valid" if report.valid else f"INVALID: fails {', '.join(failed)}"}
    return row, json.dumps(report.to_dict(), sort_keys=True, indent=1) + "\n"


def _gamma(item: BatchItem, options: dict) -> tuple[dict, dict[str, str] | None]:
    from .robust import attenuation

    game = _load(item)
    res = attenuation(game, rtol=options["rtol"], certify=options["certify"])
    gap = res.residual
    row = {"d": game.d, "status": res.status, "converged": res.converged,
           "gamma_lo": res.gamma_lo, "gamma_hi": res.gamma_hi,
           "relative_gap": gap if math.isfinite(gap) else None,
           "iterations": res.iterations, "upper_status": _short_status(res.upper_status),
           "lower_status": _short_status(res.lower_status)}
    # As lqverify gamma: a requested upper certificate that could not be made
    # fails; a numerical lower end is reported, not a failure.
    upper_failed = res.upper is None and res.upper_status != "not requested"
    row["outcome"] = "fails" if upper_failed else "ok"
    notes = [f"{side} end: {status}" for side, status in
             (("upper", res.upper_status), ("lower", res.lower_status))
             if status not in ("certified", "not requested", "no lower end")]
    row["message"] = " ".join("; ".join([res.message, *notes]).split())
    texts = {field: cert.dumps() if hasattr(cert, "dumps") else json.dumps(cert)
             for field, cert in (("upper_certificate", res.upper),
                                 ("lower_certificate", res.lower)) if cert is not None}
    return row, texts or None


_TASKS: dict[str, Callable[[BatchItem, dict], tuple[dict, Any]]] = {
    "solve": _solve, "certify": _certify, "verify": _verify, "gamma": _gamma}


def _work(command: str, item: BatchItem, options: dict) -> tuple[dict, Any]:
    """The task proper, single-threaded BLAS, numerical warnings kept."""
    import warnings

    from ._threads import single_blas_thread

    with single_blas_thread(), warnings.catch_warnings():
        warnings.simplefilter("ignore")  # kept in the results' own .warnings
        try:
            return _TASKS[command](item, options)
        except LQVerifyError as exc:
            return {"outcome": _outcome_of(exc), "message": " ".join(str(exc).split())}, None
        except (ValueError, OSError) as exc:
            return {"outcome": "invalid", "message": f"{type(exc).__name__}: {exc}"}, None


def _child(conn: Any, command: str, item: BatchItem, options: dict) -> None:
    try:
        conn.send(("done", _work(command, item, options)))
    except BaseException as exc:  # noqa: BLE001 - reported to the parent as the row's error
        conn.send(("error", f"{type(exc).__name__}: {exc}"))
    finally:
        conn.close()


#: What a task imports, loaded once by the fork server (see `_mp_context`):
#: lqverify imports scipy.linalg inside its functions (a fast CLI start), so
#: without it here every child would spend 0.4 s importing scipy.
_PRELOAD = ["scipy.linalg", "lqverify.batch", "lqverify.riccati", "lqverify.robust",
            "lqverify.certificates.producer", "lqverify.certificates.checker"]


def _start_method() -> str:
    """``LQVERIFY_START_METHOD`` if set (checked), else ``forkserver`` where
    the platform has it, else ``spawn``."""
    from .validation import check_choice

    methods = tuple(multiprocessing.get_all_start_methods())
    default = "forkserver" if "forkserver" in methods else "spawn"
    return check_choice("LQVERIFY_START_METHOD",
                        os.environ.get("LQVERIFY_START_METHOD", default), methods)


def _mp_context(*extra_preload: str) -> Any:
    """The multiprocessing context of task children and local Dask workers.

    ``forkserver`` where the platform has it: children are forked from a
    single-threaded server process that imported ``_PRELOAD`` once, so they
    start in milliseconds with lqverify loaded, and never inherit the locks
    of other threads (a plain ``fork`` of this process, which runs Dask's
    event loop, tqdm's monitor or a test runner's threads, can deadlock in
    the child; Python 3.14 makes ``forkserver`` the default for this
    reason).  ``spawn`` elsewhere.  ``LQVERIFY_START_METHOD`` overrides it.

    Parameters
    ----------
    *extra_preload : str
        More modules for the fork server to import (e.g. ``distributed``).

    Returns
    -------
    multiprocessing.context.BaseContext
        The context.
    """
    method = _start_method()
    ctx = multiprocessing.get_context(method)
    if method == "forkserver":  # effective until the server starts (once per process)
        ctx.set_forkserver_preload([*extra_preload, *_PRELOAD])
    return ctx


#: After a child has sent its row, how long it may take to exit.
_EXIT_GRACE = 5.0


def _with_timeout(command: str, item: BatchItem, options: dict, timeout: float
                  ) -> tuple[dict, Any]:
    """Run the task in a child process and kill it after ``timeout`` s."""
    ctx = _mp_context()
    recv, send = ctx.Pipe(duplex=False)
    try:
        proc = ctx.Process(target=_child, args=(send, command, item, options))
        proc.start()
    except AssertionError:  # a daemonic Dask worker may not have children: no hard timeout
        recv.close()
        send.close()
        t0 = time.perf_counter()
        row, text = _work(command, item, options)
        if time.perf_counter() - t0 > timeout:
            row = {"outcome": "timeout", "message": f"took longer than --timeout {timeout:g} s "
                   "(this worker cannot start processes, so it was not stopped early; start "
                   "workers with DASK_DISTRIBUTED__WORKER__DAEMON=False)"}
            text = None
        return row, text
    send.close()
    try:
        if not recv.poll(timeout):
            proc.kill()
            return {"outcome": "timeout", "message": f"stopped after --timeout {timeout:g} s"}, None
        try:
            kind, value = recv.recv()
        except EOFError:
            proc.join(_EXIT_GRACE)
            return {"outcome": "error", "message": f"the task's process died "
                    f"(exit code {proc.exitcode})"}, None
        if kind == "error":
            return {"outcome": "error", "message": value}, None
        return value
    finally:
        recv.close()
        proc.join(_EXIT_GRACE)  # every wait is bounded: a child stuck on exit is killed
        if proc.is_alive():
            proc.kill()
            proc.join()


def run_item(command: str, item: BatchItem, options: dict) -> dict:
    """Run one input; never raises.

    Parameters
    ----------
    command : {"solve", "certify", "verify", "gamma"}
        What to do.
    item : BatchItem
        The input.
    options : dict
        ``claim`` (certify), ``timeout`` (seconds or None), ``seed``,
        ``budget`` (nonconvexity search), ``rtol``, ``certify`` (gamma).

    Returns
    -------
    dict
        The row: ``name``, ``source``, ``outcome``, ``exit``, ``message``,
        ``seconds``, the command's numbers, and ``_output`` (the output
        file's text, or None; for gamma a dict from ``upper_certificate``
        and ``lower_certificate`` to the certificates' texts), which the
        caller writes and removes.
    """
    t0 = time.perf_counter()
    try:
        timeout = options.get("timeout")
        if timeout:
            row, text = _with_timeout(command, item, options, float(timeout))
        else:
            row, text = _work(command, item, options)
    except BaseException as exc:  # noqa: BLE001 - the promise is: a row, never a raise
        tb = traceback.format_exception_only(type(exc), exc)[-1].strip()
        row, text = {"outcome": "error", "message": f"internal error: {tb}"}, None
    out: dict[str, Any] = {"name": item.name, "source": item.source, "command": command}
    if command == "certify":
        out["claim"] = options["claim"]
    if item.factor is not None:
        out["factor"] = item.factor
    out.update(row)
    out["exit"] = EXIT_CODES[out["outcome"]]
    out["seconds"] = time.perf_counter() - t0
    out["input_sha256"] = item.digest
    out["_output"] = text
    return out


# ---------------------------------------------------------------------------
# Files
# ---------------------------------------------------------------------------


def _atomic_write(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file and a rename, so
    that a reader (or a resumed batch) never sees half a file."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="") as fh:
            fh.write(text)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


def _output_name(command: str, item: BatchItem, claim: str | None,
                 field: str = "output") -> str:
    if command == "gamma":
        kind = "attenuation" if field == "upper_certificate" else "no-attenuation"
        return f"{item.name}.{kind}.json"
    if command == "certify":
        return f"{item.name}.{claim}.json"
    return f"{item.name}.{'solution' if command == 'solve' else 'verification'}.json"


def _options_digest(command: str, options: dict) -> str:
    keep = {k: options.get(k) for k in _DIGEST_KEYS.get(command, _DEFAULT_DIGEST_KEYS)}
    return _sha256(json.dumps([command, keep], sort_keys=True).encode())[:16]


def _resumable(row_path: Path, outdir: Path, item: BatchItem, opt_digest: str) -> dict | None:
    """The stored row if it is final, for the same input and options, and
    its output (if any) is intact."""
    try:
        row = json.loads(row_path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError):
        return None
    if (row.get("input_sha256") != item.digest or row.get("options") != opt_digest
            or row.get("outcome") not in FINAL_OUTCOMES):
        return None
    for out_field, sha_field in _OUTPUT_FIELDS.items():
        if row.get(out_field):
            try:
                data = (outdir / row[out_field]).read_bytes()
            except OSError:
                return None
            if _sha256(data) != row.get(sha_field):
                return None
    return row


CSV_FIELDS = ("name", "source", "command", "claim", "factor", "outcome", "exit", "message",
              "seconds", "d", "status", "condition", "value", "P_min_eig",
              "Rv_minus_CtPC_min_eig", "spectral_radius", "Q_minus_LtRvL_min_eig",
              "assumption_i", "assumption_ii", "margin", "eps", "valid", "failed_checks",
              "output", "output_sha256", "input_sha256", "gamma_lo", "gamma_hi",
              "relative_gap", "upper_status", "lower_status", "upper_certificate",
              "lower_certificate")


def _tables(outdir: Path, rows: list[dict], *, command: str, sweep_key: str | None,
            elapsed: float, engine: str, ran: int, skipped: int) -> None:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=CSV_FIELDS, extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: r.get(k, "") for k in CSV_FIELDS})
    _atomic_write(outdir / "results.csv", buf.getvalue())
    _atomic_write(outdir / "results.json", json.dumps(rows, indent=1, sort_keys=True) + "\n")
    counts = {o: sum(r["outcome"] == o for r in rows) for o in OUTCOMES}
    lines = [f"# Batch {command}", "",
             f"{len(rows)} rows ({ran} run now, {skipped} resumed) on {engine} in {elapsed:.1f} s.",
             "", "| outcome | rows |", "|---|---|"]
    lines += [f"| {o} | {counts[o]} |" for o in OUTCOMES if counts[o]]
    bad = [r for r in rows if r["outcome"] != "ok"]
    if bad:
        lines += ["", "## Not ok", "", "| input | outcome | message |", "|---|---|---|"]
        lines += [f"| {r['name']} | {r['outcome']} | {_md(r['message'])[:200]} |" for r in bad]
    if command == "gamma":
        lines += ["", "## Optimal attenuation", ""] + _gamma_lines(rows)
    if sweep_key is not None:
        lines += ["", f"## Sweep over {sweep_key}", ""] + _sweep_lines(rows, sweep_key)
        if _sweep_plot(outdir / "sweep.png", rows, sweep_key, command):
            lines += ["", "![sweep](sweep.png)"]
    _atomic_write(outdir / "summary.md", "\n".join(lines) + "\n")


def _md(text: str) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def _pair_text(lo: float, hi: float) -> tuple[str, str]:
    """``lo`` and ``hi`` with as many significant digits (6 to 17) as they
    need to read differently."""
    for digits in range(6, 18):
        a, b = f"{lo:.{digits}g}", f"{hi:.{digits}g}"
        if a != b:
            break
    return a, b


def _gamma_lines(rows: list[dict]) -> list[str]:
    """The gamma table: one line per row; a row without a bracket shows its
    outcome and reason, cut at a word boundary."""
    def bracketed(r: dict) -> bool:
        return isinstance(r.get("gamma_hi"), (int, float))

    have = [r for r in rows if bracketed(r)]
    up = sum(r.get("upper_status") == "certified" for r in have)
    low = sum(r.get("lower_status") == "certified" for r in have)
    out = [f"{len(have)} of {len(rows)} games bracketed; upper end certified for {up}, lower "
           f"end for {low}.", "",
           "| input | outcome | gamma_lo | gamma_hi | relative gap | upper | lower | seconds |",
           "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        secs = f"{r['seconds']:.2f}" if isinstance(r.get("seconds"), (int, float)) else "—"
        if bracketed(r):
            lo, hi = _pair_text(r["gamma_lo"], r["gamma_hi"])
            gap = r.get("relative_gap")
            cells = [r["outcome"], lo, hi, "—" if gap is None else f"{gap:.2g}",
                     _md(r.get("upper_status", "")), _md(r.get("lower_status", ""))]
        else:
            cells = [f"{r['outcome']}: {_md(_shorten(r.get('message', '')))}", "—", "—", "—",
                     "—", "—"]
        out.append(f"| {r['name']} | " + " | ".join(cells) + f" | {secs} |")
    return out


def _sweep_label(r: dict) -> str:
    return r.get("condition") or r["outcome"]


def _sweep_lines(rows: list[dict], key: str) -> list[str]:
    pts = sorted((r for r in rows if r.get("factor") is not None), key=lambda r: r["factor"])
    out = []
    for a, b in itertools.pairwise(pts):
        if _sweep_label(a) != _sweep_label(b):
            out.append(f"- between {key} x {a['factor']:.6g} ({_sweep_label(a)}) and "
                       f"{key} x {b['factor']:.6g} ({_sweep_label(b)})")
    if not out:
        return [f"The outcome is the same at all {len(pts)} points: {_sweep_label(pts[0])}."] \
            if pts else []
    return ["The outcome changes (adjacent grid points):", ""] + out


def _sweep_plot(path: Path, rows: list[dict], key: str, command: str) -> bool:
    pts = sorted((r for r in rows if r.get("factor") is not None), key=lambda r: r["factor"])
    if not pts:
        return False
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 6), sharex=True, constrained_layout=True)
    labels = sorted({_sweep_label(r) for r in pts}, key=lambda s: (s != "value", s))
    ys = [labels.index(_sweep_label(r)) for r in pts]
    f = [r["factor"] for r in pts]
    ax1.scatter(f, ys, c=["tab:green" if _sweep_label(r) in ("value", "ok") else "tab:red"
                          for r in pts], s=18)
    ax1.set_yticks(range(len(labels)), labels)
    ax1.set_title(f"{command} over {key} x factor: outcome")
    for name, lab in (("Rv_minus_CtPC_min_eig", r"$\lambda_{\min}(R^v - C^T P^* C)$"),
                      ("Q_minus_LtRvL_min_eig", r"$\lambda_{\min}(Q - L^{*T} R^v L^*)$"),
                      ("P_min_eig", r"$\lambda_{\min}(P^*)$")):
        xs = [r["factor"] for r in pts if isinstance(r.get(name), (int, float))]
        vs = [r[name] for r in pts if isinstance(r.get(name), (int, float))]
        if xs:
            ax2.plot(xs, vs, marker=".", label=lab)
    ax2.axhline(0.0, color="k", lw=0.8)
    ax2.set_xscale("log")
    ax2.set_xlabel(f"{key} factor")
    ax2.set_ylabel("Assumption 1 margins")
    ax2.set_yscale("symlog", linthresh=1e-3)
    if ax2.lines:
        ax2.legend(fontsize=8)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return True


# ---------------------------------------------------------------------------
# The batch
# ---------------------------------------------------------------------------


def _dask_client(workers: int, scheduler: str | None):
    try:
        import dask
        import distributed
    except ImportError:
        raise InvalidOptionError(
            "batches on more than one worker run on Dask, which is not installed: "
            f"{sys.executable} -m pip install 'lqverify[dask]' (or --workers 1 runs serially "
            "without it)") from None
    if scheduler is not None:
        return distributed.Client(scheduler, timeout="20s"), None, f"dask ({scheduler})"
    import logging

    from distributed.utils import get_mp_context

    # Workers start from the fork server of `_mp_context` (distributed and
    # the task modules imported once): 0.2 s each instead of 1.5 s for a fresh
    # interpreter (on a 2-core machine that start-up is a third of a 40-game
    # batch), and without inheriting this process's threads' locks.
    method = _start_method()
    blas1 = {v: "1" for v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")}
    # The workers' statistical profiler samples every task's stack every
    # 10 ms; for these CPU-bound tasks it cost a quarter of the throughput.
    # The system monitor (psutil, every 0.5 s in each of the five processes),
    # the blocked-loop watchdog (every 20 ms) and work stealing (tasks are
    # queued at the scheduler, so there is little to steal) take the GIL from
    # the task in the worker and CPU from the two cores, so they are slowed
    # or off.  (On the shared 2-core machine the gain was within its noise:
    # one build's runs of 40 games x 4 claims varied from 35 to 47 s.)
    with dask.config.set({"distributed.worker.daemon": False,
                          "distributed.scheduler.allowed-failures": 3,
                          "distributed.worker.profile.enabled": False,
                          "distributed.admin.system-monitor.interval": "5s",
                          "distributed.admin.tick.interval": "1s",
                          "distributed.scheduler.work-stealing": False,
                          "distributed.worker.multiprocessing-method": method}):
        get_mp_context()  # distributed sets its fork-server preload here, once ...
        _mp_context("distributed")  # ... and ours replaces it (until the server starts)
        # The scheduler's HTTP routes on a free loopback port (the default 8787
        # warns when another cluster holds it); no dashboard.
        cluster = distributed.LocalCluster(n_workers=workers, threads_per_worker=1,
                                           processes=True, dashboard_address="127.0.0.1:0",
                                           silence_logs=logging.CRITICAL, env=blas1)
    return distributed.Client(cluster), cluster, f"local Dask cluster ({workers} workers)"


def run_batch(command: str, source: str | os.PathLike[str], outdir: str | os.PathLike[str], *,
              claim: str | None = None, sweep: str | None = None, linear: bool = False,
              workers: int | None = None, scheduler: str | None = None, client: Any = None,
              timeout: float | None = None, seed: int = 0, budget: int = 2000,
              rtol: float | None = None, certify: bool | None = None,
              progress: Any = None, on_row: Callable[[dict], None] | None = None) -> BatchResult:
    """Run a batch (see the module docstring).

    Parameters
    ----------
    command : {"solve", "certify", "verify", "gamma"}
        What each input gets (gamma: the optimal attenuation, see
        :func:`lqverify.robust.attenuation`).
    source : str or os.PathLike
        A folder, a JSON-lines file, or the base game of ``sweep``.
    outdir : str or os.PathLike
        Outputs, ``rows/``, ``results.csv``, ``results.json``,
        ``summary.md`` (created if missing; its parent must exist).
    claim : str or None, default None
        For ``certify``: one of ``stabilizing``, ``nash``, ``inner-bound``,
        ``projection``, ``nonconvexity`` (a seeded search on each game), or
        ``all`` (the first four); one row and one certificate per input and
        claim.
    sweep : str or None, default None
        ``KEY=LO:HI:N``.
    linear : bool, default False
        Even spacing of the sweep (else logarithmic).
    workers : int or None, default None
        Processes of the embedded cluster; ``None`` is the core count; ``1``
        runs serially here without Dask.
    scheduler : str or None, default None
        Address of an existing Dask scheduler (``tcp://host:8786``); then
        ``workers`` is not used.
    client : distributed.Client or None, default None
        An existing client to submit to (for callers that manage their own
        cluster).
    timeout : float or None, default None
        Seconds per task; a task over it is stopped and its row says
        ``timeout``.
    seed : int, default 0
        The nonconvexity search's seed.
    budget : int, default 2000
        The nonconvexity search's trials.
    rtol : float or None, default None
        For ``gamma``: the relative width of each bracket, in ``(0, 1)``;
        ``None`` is ``1e-6``.
    certify : bool or None, default None
        For ``gamma``: produce the two certificates; ``None`` is ``True``.
    progress : object or None, default None
        A :class:`lqverify.progress.CountProgress` (or anything with
        ``update(row)`` and ``close()``); ``None`` shows nothing.
    on_row : callable or None, default None
        Called with each new row as it is written.

    Returns
    -------
    BatchResult

    Raises
    ------
    InvalidOptionError
        A bad command, claim, option, input or output folder; ``rtol`` or
        ``certify`` for a command other than ``gamma``; Dask missing for
        ``workers > 1``.

    Notes
    -----
    With more than one worker, call it from a script under
    ``if __name__ == "__main__":``: the workers start from a fork server,
    which imports the main module (as ``spawn`` does).
    """
    if command not in COMMANDS:
        raise InvalidOptionError(f"command must be one of {', '.join(COMMANDS)}; got {command!r}")
    claims: Sequence[str | None] = [None]
    if command == "certify":
        if claim == "all":
            claims = BATCH_CLAIMS[:4]
        elif claim in BATCH_CLAIMS:
            claims = [claim]
        else:
            raise InvalidOptionError(f"certify needs --claim, one of {', '.join(BATCH_CLAIMS)} "
                                     f"or all; got {claim!r}")
    elif claim is not None:
        raise InvalidOptionError("--claim applies to batch certify only")
    if command == "gamma":
        from .validation import check_bool, check_real

        rtol = 1e-6 if rtol is None else check_real("rtol", rtol, gt=0.0, lt=1.0)
        certify = True if certify is None else check_bool("certify", certify)
    elif rtol is not None or certify is not None:
        raise InvalidOptionError("rtol and certify (--rtol, --no-certify) apply to batch gamma "
                                 "only")
    if timeout is not None and not (isinstance(timeout, (int, float)) and timeout > 0):
        raise InvalidOptionError(f"timeout must be a positive number of seconds; got {timeout!r}")
    if workers is not None and not (isinstance(workers, int) and workers >= 1):
        raise InvalidOptionError(f"workers must be a positive integer; got {workers!r}")
    _start_method()  # a bad LQVERIFY_START_METHOD is refused before any work
    out = Path(outdir)
    if out.exists() and not out.is_dir():
        raise InvalidOptionError(f"-o: {str(out)!r} exists and is not a directory")
    if not out.exists() and not out.parent.is_dir():
        raise InvalidOptionError(f"-o: the parent folder of {str(out)!r} does not exist")
    items = collect_inputs(command, source, sweep=sweep, linear=linear)
    sweep_key = parse_sweep(sweep, linear=linear)[0] if sweep else None
    out.mkdir(exist_ok=True)
    rows_dir = out / "rows"
    rows_dir.mkdir(exist_ok=True)

    t0 = time.perf_counter()
    tasks, done = [], {}
    for item in items:
        for c in claims:
            options: dict[str, Any] = {"claim": c, "timeout": timeout, "seed": seed,
                                       "budget": budget, "rtol": rtol, "certify": certify}
            key = item.name if c is None else f"{item.name}.{c}"
            dig = _options_digest(command, options)
            old = _resumable(rows_dir / f"{key}.json", out, item, dig)
            if old is not None:
                done[key] = old
            else:
                tasks.append((key, item, options, dig))
    skipped = len(done)
    if progress is not None:
        progress.start(len(tasks))

    def finish(key: str, item: BatchItem, options: dict, dig: str, row: dict) -> None:
        text = row.pop("_output", None)
        row["options"] = dig
        fields = ("output", *_COMMAND_OUTPUTS.get(command, ()))
        for f in fields:
            row[f], row[_OUTPUT_FIELDS[f]] = None, None
        texts = text if isinstance(text, dict) else {} if text is None else {"output": text}
        for f, body in texts.items():
            name = _output_name(command, item, options["claim"], f)
            _atomic_write(out / name, body)
            row[f], row[_OUTPUT_FIELDS[f]] = name, _sha256(body.encode("utf-8"))
        _atomic_write(rows_dir / f"{key}.json", json.dumps(row, sort_keys=True, indent=1) + "\n")
        done[key] = row
        if progress is not None:
            progress.update(row)
        if on_row is not None:
            on_row(row)

    n_workers = (os.cpu_count() or 1) if workers is None else workers
    engine = "serial"
    if tasks and (client is not None or scheduler is not None or n_workers > 1):
        own = client is None
        cluster = None
        if own:
            client, cluster, engine = _dask_client(n_workers, scheduler)
        else:
            engine = "dask (given client)"
        try:
            from distributed import as_completed

            futures = {}
            # Longest first (by claim), so the batch does not end on one long
            # task while the other workers idle; rows keep the input order.
            for key, item, options, dig in sorted(
                    tasks, key=lambda t: -_CLAIM_COST.get(t[2]["claim"], 0)):
                fut = client.submit(run_item, command, item, options, key=f"lqverify-{key}-{dig}",
                                    pure=False, retries=2)
                futures[fut] = (key, item, options, dig)
            for fut in as_completed(futures):
                key, item, options, dig = futures[fut]
                try:
                    row = fut.result()
                except Exception as exc:  # noqa: BLE001 - e.g. KilledWorker after the retries
                    row = {"name": item.name, "source": item.source, "command": command,
                           "outcome": "error", "exit": EXIT_CODES["error"],
                           "message": f"the task failed on the cluster: {type(exc).__name__}: "
                                      f"{exc}", "seconds": None, "input_sha256": item.digest,
                           "_output": None}
                    if options["claim"] is not None:
                        row["claim"] = options["claim"]
                    if item.factor is not None:
                        row["factor"] = item.factor
                finish(key, item, options, dig, row)
        finally:
            if own:
                client.close()
                if cluster is not None:
                    cluster.close()
    else:
        for key, item, options, dig in tasks:
            finish(key, item, options, dig, run_item(command, item, options))
    if progress is not None:
        progress.close()

    order = [item.name if c is None else f"{item.name}.{c}" for item in items for c in claims]
    rows = [done[k] for k in order]
    elapsed = time.perf_counter() - t0
    _tables(out, rows, command=command, sweep_key=sweep_key, elapsed=elapsed, engine=engine,
            ran=len(tasks), skipped=skipped)
    counts = {o: sum(r["outcome"] == o for r in rows) for o in OUTCOMES}
    return BatchResult(rows=rows, counts=counts, ran=len(tasks), skipped=skipped,
                       elapsed=elapsed, outdir=out, engine=engine,
                       failed=sum(r["outcome"] != "ok" for r in rows))
