"""Progress of long runs: a tqdm line on a terminal, plain log lines otherwise.

``Progress(...)`` is a run callback (``callback(t, row)``).  On a terminal
it is a tqdm counter (tqdm: a well-kept library, rather than our own
redrawing) with the iteration rate and the current cost and ``|G|^2`` as
postfix; there is no bar to fill, since a run stops on convergence, not at
its iteration cap.  When the stream is not a terminal (a log, CI), it writes
one plain line every ``log_interval`` seconds, so that a long run is never
silent and logs hold no carriage returns.  Runs shorter than ``delay``
seconds show nothing either way.
"""

from __future__ import annotations

import sys
import time
from typing import Any, TextIO

__all__ = ["Progress", "CountProgress"]


class Progress:
    """Progress of a run: ``label  t  cost  |G|^2``.

    Parameters
    ----------
    label : str
        Shown at the start of the line (tqdm's ``desc``).
    total : int or None, default None
        The iteration cap, shown as ``t/cap`` in log lines (kept for the
        callers' signature; nothing is scaled to it).
    stream : file or None, default None
        Where progress is written; ``None`` is ``sys.stderr``.
    enabled : bool, optional
        Default (None) and True: show progress (tqdm on a terminal, log
        lines otherwise); False: nothing.
    delay : float, default 2.0
        Seconds before anything is shown.
    log_interval : float, default 10.0
        Seconds between log lines when ``stream`` is not a terminal.
    """

    def __init__(self, label: str, total: int | None = None, *, stream: TextIO | None = None,
                 enabled: bool | None = None, delay: float = 2.0, log_interval: float = 10.0):
        self.label = label
        self.total = None if total is None else max(1, int(total))
        self.stream = sys.stderr if stream is None else stream
        isatty = getattr(self.stream, "isatty", lambda: False)
        self.tty = bool(isatty())
        self.enabled = True if enabled is None else bool(enabled)
        self.delay, self.log_interval = float(delay), float(log_interval)
        self._start = time.monotonic()
        self._last_log = self._start
        self._bar: Any = None           # a tqdm bar once shown (tqdm has no type information)
        self._t = 0
        self._logged = False

    def _postfix(self, row: dict[str, Any]) -> str:
        return (f"cost={row.get('cost', float('nan')):.10g} "
                f"|G|^2={row.get('grad_mapping_sq', float('nan')):.2e}")

    def __call__(self, t: int, row: dict[str, Any]) -> None:
        if not self.enabled:
            return
        now = time.monotonic()
        self._t = t
        if self.tty:
            if self._bar is None:
                from tqdm import tqdm

                self._bar = tqdm(desc=self.label, total=None, unit="it", file=self.stream,
                                 delay=self.delay, mininterval=0.2, leave=True)
            self._bar.n = t + 1
            self._bar.set_postfix_str(self._postfix(row), refresh=False)
            self._bar.update(0)
            return
        if now - self._start >= self.delay and (not self._logged or
                                                now - self._last_log >= self.log_interval):
            cap = "" if self.total is None else f"/{self.total}"
            self.stream.write(f"{self.label}: t={t}{cap} {self._postfix(row)} "
                              f"({now - self._start:.0f} s)\n")
            self.stream.flush()
            self._last_log, self._logged = now, True

    def close(self) -> None:
        """End the progress display (tqdm's line, or a final log line if any
        was written)."""
        if self._bar is not None:
            self._bar.close()
            self._bar = None
        elif self._logged:
            self.stream.write(f"{self.label}: done after {self._t} iterations "
                              f"({time.monotonic() - self._start:.0f} s)\n")
            self.stream.flush()
            self._logged = False


class CountProgress:
    """Progress of a batch: ``label  done/total  failed  ETA``.

    On a terminal a tqdm bar (which shows the rate and the ETA); otherwise
    one plain line every ``log_interval`` seconds with the same numbers, and
    a last line when it is closed.

    Parameters
    ----------
    label : str
        Shown at the start of the line.
    stream : file or None, default None
        Where progress is written; ``None`` is ``sys.stderr``.
    enabled : bool, default True
        False: nothing.
    log_interval : float, default 10.0
        Seconds between log lines when ``stream`` is not a terminal.
    """

    def __init__(self, label: str, *, stream: TextIO | None = None, enabled: bool = True,
                 log_interval: float = 10.0):
        self.label = label
        self.stream = sys.stderr if stream is None else stream
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.enabled = bool(enabled)
        self.log_interval = float(log_interval)
        self.total = 0
        self.done = 0
        self.failed = 0
        self._bar = None
        self._start = self._last = time.monotonic()

    def start(self, total: int) -> None:
        """Begin counting ``total`` tasks.

        Parameters
        ----------
        total : int
            The number of tasks that will run.
        """
        self.total = int(total)
        self._start = self._last = time.monotonic()
        if self.enabled and self.tty and self.total:
            from tqdm import tqdm

            self._bar = tqdm(desc=self.label, total=self.total, unit="input", file=self.stream,
                             mininterval=0.2, leave=True)
        elif self.enabled and self.total:
            self._write(f"{self.label}: {self.total} inputs to run")

    def _eta(self) -> str:
        if not self.done or self.done >= self.total:
            return ""
        rate = (time.monotonic() - self._start) / self.done
        return f", ETA {rate * (self.total - self.done):.0f} s"

    def _write(self, text: str) -> None:
        self.stream.write(text + "\n")
        self.stream.flush()

    def update(self, row: dict[str, Any]) -> None:
        """Count one finished task.

        Parameters
        ----------
        row : dict
            Its row (``outcome`` other than ``"ok"`` counts as failed).
        """
        self.done += 1
        self.failed += row.get("outcome") != "ok"
        if not self.enabled:
            return
        if self._bar is not None:
            self._bar.set_postfix_str(f"failed={self.failed}", refresh=False)
            self._bar.update(1)
            return
        now = time.monotonic()
        if now - self._last >= self.log_interval:
            self._write(f"{self.label}: {self.done}/{self.total} done, {self.failed} not ok"
                        f"{self._eta()} ({now - self._start:.0f} s)")
            self._last = now

    def close(self) -> None:
        """End the display with a last line (log mode) or tqdm's final bar."""
        if self._bar is not None:
            self._bar.close()
            self._bar = None
        elif self.enabled and self.total:
            self._write(f"{self.label}: {self.done}/{self.total} done, {self.failed} not ok "
                        f"({time.monotonic() - self._start:.0f} s)")
