"""A progress bar on stderr for long `psc sim` runs.

Drawn in place with a carriage return, and only when its stream is a terminal: piped or
redirected stderr (logs, CI, tests) gets nothing, so a bar never ends up in a file. sim/cli/simulate.py
updates it from the run callback every few rounds and closes it (one newline) at the end.
"""

from __future__ import annotations

import sys
import time
from typing import Any, TextIO

WIDTH = 30          # characters of bar
MIN_ROUNDS = 50     # shorter runs get no bar: they end before it would be read
MIN_INTERVAL = 0.1  # seconds between redraws, whatever the update rate


def every(total: int) -> int:
    """How many rounds between callback updates: about 200 updates per run."""
    return max(1, total // 200)


class Progress:
    """`Progress(total)`, then `update(done)` as rounds complete and `close()` at the end.

    enabled=None decides by the stream (a TTY) and the run's length (MIN_ROUNDS); the bar shows
    rounds done, the percentage, and the simulated rounds per second of wall time."""

    def __init__(self, total: int, stream: TextIO | None = None, enabled: bool | None = None,
                 label: str = "rounds") -> None:
        self.total = max(int(total), 0)
        self.stream = sys.stderr if stream is None else stream
        if enabled is None:
            enabled = self.total >= MIN_ROUNDS and _isatty(self.stream)
        self.enabled = bool(enabled) and self.total > 0
        self.label = label
        self._start = time.monotonic()
        self._last = -MIN_INTERVAL
        self._drawn = False

    def update(self, done: int) -> None:
        if not self.enabled:
            return
        now = time.monotonic()
        if done < self.total and now - self._last < MIN_INTERVAL:
            return
        self._last = now
        self.stream.write("\r" + self.line(done, now - self._start))
        self.stream.flush()
        self._drawn = True

    def line(self, done: int, elapsed: float) -> str:
        done = min(max(int(done), 0), self.total)
        frac = done / self.total if self.total else 1.0
        full = int(frac * WIDTH)
        bar = "#" * full + "-" * (WIDTH - full)
        rate = f", {done / elapsed:.0f}/s" if elapsed > 0 and done else ""
        return f"[{bar}] {done}/{self.total} {self.label} {100 * frac:3.0f}%{rate}"

    def close(self) -> None:
        if self._drawn:
            self.stream.write("\n")
            self.stream.flush()
            self._drawn = False

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


def _isatty(stream: Any) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):
        return False
