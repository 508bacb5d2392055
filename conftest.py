"""pytest set-up shared by ``tests/`` and ``property_tests/``: the order of a
mutant's tests in ``make mutation`` (tools/mutation.py).  A no-op otherwise.

mutmut runs each mutant's tests with ``-x`` in collection order, so a mutant
that only a late test kills first pays for every earlier test.  Here, when a
mutant is under test (mutmut's ``MUTANT_UNDER_TEST``), the tests run fastest
first by the durations of mutmut's own stats run (``mutmut-stats.json`` in
the mutants folder).  The set of tests is mutmut's (the tests that reach the
mutated function), so a verdict is the same in either order: only the time
to a kill changes (the suites already run in any order: pytest-xdist
spreads them over workers).  With a budget (below), only the fastest of
them run.
"""

import json
import os
from functools import lru_cache
from pathlib import Path


@lru_cache(maxsize=1)
def _durations(stats: Path, mtime: float) -> dict[str, float]:
    return json.loads(stats.read_text()).get("duration_by_test", {})


def pytest_collection_modifyitems(session, config, items):
    mutant = os.environ.get("MUTANT_UNDER_TEST", "")
    if "__mutmut_" not in mutant:  # not a mutant (make test, mutmut's stats and clean runs)
        return
    stats = Path(config.rootpath) / "mutmut-stats.json"
    if not stats.is_file():
        return
    durations = _durations(stats, stats.stat().st_mtime)
    unknown = max(durations.values(), default=0.0)
    items.sort(key=lambda item: durations.get(item.nodeid, unknown))
    # ``tools/mutation.py run --budget B``: only the fastest tests whose
    # stats-run durations add up to B seconds (at least one).  A kill is a
    # kill whatever the budget; a survivor is one "within the budget", which
    # a run without one (--budget 0) may still kill.
    budget = float(os.environ.get("LQVERIFY_MUTATION_BUDGET", "0") or 0)
    cut = False
    if budget > 0:
        spent, keep = 0.0, 0
        for item in items:
            spent += durations.get(item.nodeid, unknown)
            if keep and spent > budget:
                break
            keep += 1
        cut = keep < len(items)
        if cut:
            config.hook.pytest_deselected(items=items[keep:])
            del items[keep:]
    # One line per run of a mutant (the last one counts): the budget its
    # tests were cut to, 0 if all of them ran.  (Small appends to one file
    # are atomic, so the parallel mutants do not interleave.)
    with (Path(config.rootpath) / "mutmut-budget.log").open("a") as log:
        log.write(f"{mutant}\t{budget if cut else 0.0}\n")
