"""Numerical warnings as diagnostics of a result, not as leaked tracebacks.

:func:`records_warnings` wraps a function whose result is a frozen
dataclass with a ``warnings`` field: every warning raised inside (scipy's
``LinAlgWarning`` on an ill-conditioned solve, numpy's overflow in a
diverging run, ...) is recorded, stored in ``result.warnings`` as one line
per distinct message with its count, and summarized by a single
:class:`~lqverify.errors.NumericalWarning`, so a caller (or the CLI, which
turns it into one stderr line) learns that there were some and where to look.
"""

from __future__ import annotations

import dataclasses
import functools
import warnings
from collections import Counter
from collections.abc import Callable
from typing import Any, TypeVar

from .errors import NumericalWarning

F = TypeVar("F", bound=Callable[..., Any])


def summarize(caught: list[warnings.WarningMessage]) -> tuple[str, ...]:
    """``"Category: message"`` per distinct warning, with ``" (xN)"`` when it
    was raised ``N > 1`` times, in order of first appearance."""
    counts = Counter(f"{w.category.__name__}: {' '.join(str(w.message).split())}" for w in caught)
    return tuple(text if n == 1 else f"{text} (x{n})" for text, n in counts.items())


def records_warnings(func: F) -> F:
    """Record the warnings raised inside ``func`` into its result's
    ``warnings`` and re-emit them as one :class:`NumericalWarning`."""

    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        error: BaseException | None = None
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                result = func(*args, **kwargs)
            except BaseException as exc:  # re-raised below, after the warnings are restored
                error = exc
        if error is not None:
            if caught:
                warnings.warn(f"{func.__name__}: {len(caught)} numerical warning(s) before it "
                              f"failed, first: {summarize(caught)[0]}", NumericalWarning,
                              stacklevel=2)
            raise error
        if not caught:
            return result
        lines = summarize(caught)
        result = dataclasses.replace(result, warnings=tuple(result.warnings) + lines)
        warnings.warn(
            f"{func.__name__}: {len(caught)} numerical warning(s), first: {lines[0]}; all in the "
            "result's .warnings (the result was checked as usual)",
            NumericalWarning, stacklevel=2)
        return result

    return wrapper  # type: ignore[return-value]
