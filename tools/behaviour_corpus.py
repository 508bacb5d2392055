"""Record what lqverify produces on a fixed corpus, to show that a change of
the house (issue 28: packages, modules, names) leaves the behaviour alone.

``record OUT`` writes, with the lqverify that ``python`` imports,

* every claim's certificate on Case 1 and on ten generated games
  (``lqverify certify GAME --claim all``, plus ``attenuation`` at
  ``1.2 gamma_hi`` and the H-infinity pair of ``lqverify gamma``);
* the standard output, standard error and exit code of a list of CLI
  commands (solve, run, gamma, hinfnorm, verify, bad input), with the run's
  timings removed;

and ``compare A B`` says which files differ (exit 1 if any).  Run it on the
commit before the change (a ``git worktree`` of it, with the same venv) and
after, in one session:

    git worktree add /tmp/before <commit>
    (cd /tmp/before && PYTHONPATH=. ../main/.venv/bin/python tools/behaviour_corpus.py record /tmp/c-before)
    .venv/bin/python tools/behaviour_corpus.py record /tmp/c-after
    .venv/bin/python tools/behaviour_corpus.py compare /tmp/c-before /tmp/c-after
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
from pathlib import Path

#: Generated games: seed, family (lqverify.engineer_games.assumption_game; the
#: last two from random_game).
GAMES = [(0, "marginal"), (1, "badly-scaled"), (2, "low-rank-q"), (3, "tiny-c"),
         (4, "near-boundary"), (5, "wide-input"), (6, "marginal"), (7, "badly-scaled")]
RANDOM = [(11, 3), (12, 5)]
#: Numbers that are timings, not behaviour: "seconds": 0.1, elapsed = 2, (0.01 s).
_TIMING = re.compile(r'("?(?:seconds|elapsed|time|wall)[a-z_]*"?\s*[:=]\s*)[0-9.e+-]+'
                     r'|(\()[0-9.]+( s\))', re.IGNORECASE)


def _games(root: Path) -> list[Path]:
    from lqverify import paper_case, save_game
    from lqverify.engineer_games import assumption_game
    from lqverify.generators import random_game

    root.mkdir(parents=True, exist_ok=True)
    paths = [save_game(paper_case(1), root / "case1.json", overwrite=True)]
    for seed, family in GAMES:
        paths.append(save_game(assumption_game(seed, family=family),
                               root / f"{family}-{seed}.json", overwrite=True))
    for seed, d in RANDOM:
        paths.append(save_game(random_game(seed, d=d)[0].replace(name=f"random-{seed}"),
                               root / f"random-{seed}.json", overwrite=True))
    return paths


def _run(out: Path, name: str, argv: list[str]) -> None:
    # in OUT, with paths relative to it: the record does not name its folder
    proc = subprocess.run([sys.executable, "-m", "lqverify", *argv], capture_output=True,
                          text=True, cwd=out, env={**os.environ, "PYTHONHASHSEED": "0"})
    text = (f"$ lqverify {' '.join(argv)}\nexit {proc.returncode}\n--- stdout\n{proc.stdout}"
            f"--- stderr\n{proc.stderr}")
    (out / "cli" / f"{name}.txt").write_text(
        _TIMING.sub(lambda m: f"{m.group(1) or m.group(2)}<t>{m.group(3) or ''}", text))


def record(out: Path) -> None:
    out = out.absolute()
    out.mkdir(parents=True, exist_ok=True)
    (out / "cli").mkdir(exist_ok=True)
    (out / "certificates").mkdir(exist_ok=True)
    games = [f"games/{p.name}" for p in _games(out / "games")]
    for g in games:
        stem = Path(g).stem
        _run(out, f"certify-all-{stem}",
             ["certify", g, "--claim", "all", "-o", f"certificates/{stem}", "--force"])
        _run(out, f"gamma-{stem}", ["gamma", g, "--rtol", "1e-6", "--at", "1.2", "-o",
                                    f"certificates/{stem}-gamma", "--json"])
        _run(out, f"solve-{stem}", ["solve", g, "--json", "--cross-check"])
    case1 = games[0]
    for name, argv in [
        ("solve-case1-text", ["solve", "case1"]),
        ("run-nested-npg", ["run", case1, "--method", "nested", "--update", "npg"]),
        ("run-gda-gn", ["run", case1, "--method", "gda", "--update", "gn"]),
        ("run-alternating-pg", ["run", case1, "--method", "alternating", "--update", "pg",
                                "--max-iter", "300"]),
        ("verify-nash", ["verify", "certificates/case1/nash.json"]),
        ("hinfnorm", ["hinfnorm", case1, "--K", json.dumps([[0.0, 0.0, 0.0]]), "--json"]),
        ("bad-option", ["solve", case1, "--no-such-option"]),
        ("bad-file", ["solve", "missing.json"]),
        ("option-first", ["--json", "solve", "case1"]),
    ]:
        _run(out, name, argv)


def compare(a: Path, b: Path) -> int:
    files_a = {p.relative_to(a) for p in a.rglob("*") if p.is_file()}
    files_b = {p.relative_to(b) for p in b.rglob("*") if p.is_file()}
    only = sorted(files_a ^ files_b)
    changed = [rel for rel in sorted(files_a & files_b)
               if (a / rel).read_bytes() != (b / rel).read_bytes()]
    for rel in only:
        print(f"only in {'the first' if rel in files_a else 'the second'}: {rel}")
    for rel in changed:
        print(f"differs: {rel}")
    print(f"{len(files_a & files_b) - len(changed)} of {len(files_a | files_b)} files identical")
    return 1 if only or changed else 0


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True)
    sub.add_parser("record").add_argument("out", type=Path)
    c = sub.add_parser("compare")
    c.add_argument("a", type=Path)
    c.add_argument("b", type=Path)
    args = p.parse_args(argv)
    if args.command == "record":
        record(args.out)
        return 0
    return compare(args.a, args.b)


if __name__ == "__main__":
    raise SystemExit(main())
