"""A minimal progress line for long runs (no extra dependency).

It draws only when its stream is a terminal, so logs and CI output stay
clean; ``Progress(...)`` is a run callback (``callback(t, row)``).
"""

from __future__ import annotations

import sys
import time
from typing import Any, TextIO

__all__ = ["Progress"]


class Progress:
    """Show ``label  t/total  cost  |G|^2`` on one refreshed line.

    Parameters
    ----------
    label : str
    total : int
        The iteration cap (the bar fills towards it).
    stream : file, default sys.stderr
    enabled : bool, optional
        Default: whether ``stream`` is a terminal.
    min_interval : float, default 0.1
        Seconds between redraws.
    """

    def __init__(self, label: str, total: int, *, stream: TextIO | None = None,
                 enabled: bool | None = None, min_interval: float = 0.1):
        self.label, self.total = label, max(1, int(total))
        self.stream = sys.stderr if stream is None else stream
        isatty = getattr(self.stream, "isatty", lambda: False)
        self.enabled = bool(isatty()) if enabled is None else enabled
        self.min_interval = min_interval
        self._last = 0.0
        self._drawn = False

    def __call__(self, t: int, row: dict[str, Any]) -> None:
        if not self.enabled:
            return
        now = time.monotonic()
        if now - self._last < self.min_interval and t > 0:
            return
        self._last = now
        frac = min(1.0, (t + 1) / self.total)
        bar = "#" * int(20 * frac)
        self.stream.write(f"\r{self.label} [{bar:<20}] t={t:>6} cost={row['cost']:.10g} "
                          f"|G|^2={row['grad_mapping_sq']:.2e}   ")
        self.stream.flush()
        self._drawn = True

    def close(self) -> None:
        """End the progress line."""
        if self.enabled and self._drawn:
            self.stream.write("\n")
            self.stream.flush()
