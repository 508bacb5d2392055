"""pytest set-up shared by ``tests/`` and ``property_tests/``: the order and
number of a mutant's tests in ``make mutation`` (tools/mutation.py).  A no-op
otherwise.

mutmut runs each mutant's tests with ``-x`` in collection order, so a mutant
that only a late test kills first pays for every earlier test.  Here, when a
mutant is under test (mutmut's ``MUTANT_UNDER_TEST``), its tests run

1. first the tests that killed other mutants of the same function, then
   those that killed most mutants of its module (most kills first; at most
   ``KILLERS`` of each): a function's mutants tend to fall to the same
   test, which is often not a fast one, and a module's strongest tests
   (those that check its formulas against their definitions) kill beyond
   the crashes any test sees;
2. then the rest, the most targeted first -- those that reach the fewest
   functions of the core, by mutmut's own stats run (``mutmut-stats.json``
   in the mutants folder): a test written for a function (its formula, its
   messages, its boundaries) reaches little else, while one that draws
   whole games reaches everything and mostly sees crashes -- and among
   equally targeted tests the fastest first (the stats run's durations).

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

#: The most sibling-killing tests of the function, and of the module, run first.
KILLERS = 3

_ROOT: list[Path] = []  # the mutants folder, once collection has seen it


@lru_cache(maxsize=1)
def _stats(stats: Path, mtime: float) -> tuple[dict[str, float], dict[str, int]]:
    """The stats run's durations, and per test the number of functions it reaches."""
    data = json.loads(stats.read_text())
    reach: Counter = Counter()
    for tests in data.get("tests_by_mangled_function_name", {}).values():
        reach.update(tests)
    return data.get("duration_by_test", {}), dict(reach)


def _function(mutant: str) -> str:
    return mutant.rsplit("__mutmut_", 1)[0]


def _module(mutant: str) -> str:
    return mutant.split(".x_")[0].split(".xǁ")[0]


def _killers(log: Path, mutant: str) -> list[str]:
    """The tests that killed most other mutants of the mutant's function, then
    of its module (``KILLERS`` of each), most kills first."""
    by_function: Counter = Counter()
    by_module: Counter = Counter()
    if log.is_file():
        function, module = _function(mutant), _module(mutant)
        for line in log.read_text().splitlines():
            name, _, test = line.partition("\t")
            if test and _module(name) == module:
                by_module[test] += 1
                if _function(name) == function:
                    by_function[test] += 1
    first = [t for t, _ in by_function.most_common(KILLERS)]
    return first + [t for t, _ in by_module.most_common(KILLERS + len(first)) if t not in first][:KILLERS]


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
    durations, reach = _stats(stats, stats.stat().st_mtime) if stats.is_file() else ({}, {})
    unknown = max(durations.values(), default=0.0)
    wide = max(reach.values(), default=0)
    first = _killers(root / "mutmut-killers.log", mutant)
    rank = {t: i for i, t in enumerate(first)}
    items.sort(key=lambda item: (rank.get(item.nodeid, len(first)), reach.get(item.nodeid, wide),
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
