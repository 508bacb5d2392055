"""pytest set-up shared by ``tests/`` and ``property_tests/``: the order and
number of a mutant's tests in ``make mutation`` (tools/mutation.py).  A no-op
otherwise.

mutmut runs each mutant's tests with ``-x`` in collection order, so a mutant
that only a late test kills first pays for every earlier test.  Here, when a
mutant is under test (mutmut's ``MUTANT_UNDER_TEST``), its tests run

1. first the tests that killed other mutants of the same function (most
   kills first; at most ``KILLERS``): a function's mutants tend to fall to
   the same test, which is often not a fast one;
2. then the rest, fastest first, by the durations of mutmut's own stats run
   (``mutmut-stats.json`` in the mutants folder).

The set of tests is mutmut's (the tests that reach the mutated function), so
without a budget a verdict is the same in any order: only the time to a kill
changes (the suites already run in any order: pytest-xdist spreads them over
workers).  With a budget (``tools/mutation.py run --budget B``) the tests of
step 2 stop once their durations add up to ``B`` seconds: a kill is a kill
whatever the budget; a survivor is one "within the budget", which a run
without one may still kill.  Two logs in the mutants folder, appended to by
the parallel mutants (small appends are atomic): ``mutmut-budget.log`` (per
run of a mutant, the budget its tests were cut to, 0 if all ran) and
``mutmut-killers.log`` (per killed mutant, the test that failed).
"""

import json
import os
from collections import Counter
from functools import lru_cache
from pathlib import Path

#: The most sibling-killing tests run first for a mutant.
KILLERS = 3

_ROOT: list[Path] = []  # the mutants folder, once collection has seen it


@lru_cache(maxsize=1)
def _durations(stats: Path, mtime: float) -> dict[str, float]:
    return json.loads(stats.read_text()).get("duration_by_test", {})


def _function(mutant: str) -> str:
    return mutant.rsplit("__mutmut_", 1)[0]


def _killers(log: Path, function: str) -> Counter:
    kills: Counter = Counter()
    if log.is_file():
        for line in log.read_text().splitlines():
            name, _, test = line.partition("\t")
            if _function(name) == function and test:
                kills[test] += 1
    return kills


def _mutant() -> str:
    mutant = os.environ.get("MUTANT_UNDER_TEST", "")
    return mutant if "__mutmut_" in mutant else ""  # not mutmut's stats, clean or fail runs


def pytest_collection_modifyitems(session, config, items):
    mutant = _mutant()
    if not mutant:  # make test, and mutmut's own runs of the unmutated code
        return
    root = Path(config.rootpath)
    _ROOT[:] = [root]
    stats = root / "mutmut-stats.json"
    durations = _durations(stats, stats.stat().st_mtime) if stats.is_file() else {}
    unknown = max(durations.values(), default=0.0)
    kills = _killers(root / "mutmut-killers.log", _function(mutant))
    first = [t for t, _ in kills.most_common(KILLERS)]
    rank = {t: i for i, t in enumerate(first)}
    items.sort(key=lambda item: (rank.get(item.nodeid, len(first)),
                                 durations.get(item.nodeid, unknown)))
    budget = float(os.environ.get("LQVERIFY_MUTATION_BUDGET", "0") or 0)
    cut = False
    if budget > 0:
        n_first = sum(item.nodeid in rank for item in items)
        spent, keep = 0.0, n_first
        for item in items[n_first:]:
            spent += durations.get(item.nodeid, unknown)
            if keep and spent > budget:
                break
            keep += 1
        cut = keep < len(items)
        if cut:
            config.hook.pytest_deselected(items=items[keep:])
            del items[keep:]
    with (root / "mutmut-budget.log").open("a") as log:
        log.write(f"{mutant}\t{budget if cut else 0.0}\n")


def pytest_runtest_logreport(report):
    mutant = _mutant()
    if mutant and report.failed and _ROOT:
        with (_ROOT[0] / "mutmut-killers.log").open("a") as log:
            log.write(f"{mutant}\t{report.nodeid}\n")
