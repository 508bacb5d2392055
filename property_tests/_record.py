"""Recording what each property check observed, for ``lqverify report``.

A property test calls :func:`record` once per instance it checks.  When the
environment variable ``LQVERIFY_REPORT_DIR`` is set (``lqverify report``
sets it), each call appends one JSON line to ``<dir>/<result>.jsonl``;
otherwise it does nothing, so plain ``pytest`` runs are unaffected.

Fields: ``result`` (e.g. ``"Lemma 3"``), ``label`` (paper label),
``check`` (which statement of the result), ``passed`` (bool), and
optionally ``margin`` (how far inside the inequality the instance was; the
report shows the worst), ``ratio`` (observed constant, e.g. a Lipschitz
ratio or bound/actual), ``rate`` (a fitted convergence rate), ``broken``
(True for a deliberately broken variant, which is expected to fail),
``checked`` (False for an instance on which the check could not be made,
e.g. no perturbation inside a proof's radius; the report counts these
separately, neither as passes nor as failures), ``counterexample`` (True for an explicit counterexample to a statement *of
the paper*, kept as an example: ``passed=False`` there means the paper's
statement fails on it, and the report lists it separately), and
``instance`` (a short description of the instance).
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

__all__ = ["record"]


def _clean(value: Any) -> Any:
    try:
        import numpy as np

        if isinstance(value, np.generic):
            return value.item()
        if isinstance(value, np.ndarray):
            return value.tolist()
    except ImportError:  # pragma: no cover
        pass
    return value


def record(result: str, label: str, check: str, *, passed: bool, margin: float | None = None,
           ratio: float | None = None, rate: float | None = None, broken: bool = False,
           checked: bool = True, counterexample: bool = False,
           instance: str | None = None) -> None:
    """Append one observation (see the module docstring)."""
    out = os.environ.get("LQVERIFY_REPORT_DIR")
    if not out:
        return
    row = {"result": result, "label": label, "check": check, "passed": bool(passed),
           "margin": _clean(margin), "ratio": _clean(ratio), "rate": _clean(rate),
           "broken": bool(broken), "checked": bool(checked),
           "counterexample": bool(counterexample),
           "instance": instance}
    path = Path(out) / (result.replace(" ", "_").lower() + ".jsonl")
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("a", encoding="utf-8") as fh:
        fh.write(json.dumps(row) + "\n")
