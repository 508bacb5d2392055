"""Write engineer games (:func:`lqverify.engineer_games.engineer_game`) as game
files, as inputs for ``lqverify batch``.

``COUNT`` games of each family, seeds ``SEED0 .. SEED0 + COUNT - 1``, named
``FAMILY-SEED`` (the file ``FAMILY-SEED.json`` in OUTDIR; with ``--jsonl``
one line of ``OUT.jsonl`` each instead, one file for all).  The same
arguments give the same bytes.

    .venv/bin/python benchmarks/engineer_games.py games/ --count 334 --d 4
    lqverify batch gamma games/ -o gamma-out/ --no-certify

``batch`` has no generator input of its own (its inputs are a folder, a
JSON-lines file or a sweep of one base game, each hashed for resume); these
files are what it reads.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from lqverify.game import game_to_dict, save_game
from lqverify.engineer_games import ENGINEER_FAMILIES, engineer_game


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("out", metavar="OUT", help="a folder (created if missing; its parent must "
                   "exist), or with --jsonl the .jsonl file")
    p.add_argument("--count", type=int, default=10, help="games per family (default 10)")
    p.add_argument("--d", type=int, default=4, help="the state dimension (default 4)")
    p.add_argument("--families", default=",".join(ENGINEER_FAMILIES),
                   help=f"comma-separated, of {', '.join(ENGINEER_FAMILIES)} (default all)")
    p.add_argument("--seed0", type=int, default=0, help="the first seed (default 0)")
    p.add_argument("--jsonl", action="store_true", help="write one JSON-lines file")
    p.add_argument("--force", action="store_true", help="replace existing files")
    args = p.parse_args(argv)
    families = [f.strip() for f in args.families.split(",") if f.strip()]
    bad = [f for f in families if f not in ENGINEER_FAMILIES]
    if bad or args.count < 1:
        p.error(f"unknown families {bad} (choose from {', '.join(ENGINEER_FAMILIES)})" if bad
                else "--count must be >= 1")
    out = Path(args.out)
    if args.jsonl and out.exists() and not args.force:
        p.error(f"{out} exists (use --force)")
    if not args.jsonl:
        clash = [f"{fam}-{seed}.json" for fam in families
                 for seed in range(args.seed0, args.seed0 + args.count)
                 if (out / f"{fam}-{seed}.json").exists()]
        if clash and not args.force:
            p.error(f"{len(clash)} files exist in {out}, e.g. {clash[0]} (use --force)")
        out.mkdir(exist_ok=True)
    t0 = time.perf_counter()
    lines, n = [], 0
    for fam in families:
        for seed in range(args.seed0, args.seed0 + args.count):
            g = engineer_game(seed, family=fam, d=args.d)
            if args.jsonl:
                lines.append(json.dumps(game_to_dict(g), sort_keys=True))
            else:
                save_game(g, out / f"{g.name}.json", overwrite=args.force)
            n += 1
    if args.jsonl:
        out.write_text("\n".join(lines) + "\n")
    print(f"wrote {n} games ({args.count} of each of {len(families)} families, d = {args.d}) to "
          f"{out} in {time.perf_counter() - t0:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
