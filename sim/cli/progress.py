"""Progress on stderr for long runs: `psc sim`'s rounds and `psc experiment`'s runs, drawn by tqdm.

Drawn only when its stream is a terminal: piped or redirected stderr (logs, CI, tests) gets
nothing, so a bar never ends up in a file. The bar says how many of the total are done, the time
spent and the time left, and the rate. sim/cli/simulate.py updates it from the run callback
every few rounds, sim/experiments/runner.py as each run ends; both close it (one newline) at the
end.
"""

from __future__ import annotations

import sys
from typing import Any, TextIO

from tqdm import tqdm

MIN_ROUNDS = 50     # shorter runs get no bar: they end before it would be read
MIN_INTERVAL = 0.1  # seconds between redraws, whatever the update rate
WIDTH = 30          # characters of bar

tqdm.monitor_interval = 0  # no monitor thread: a bar must not outlive a run, nor meet a signal there


def every(total: int) -> int:
    """How many rounds between callback updates: about 200 updates per run."""
    return max(1, total // 200)


class Progress:
    """`Progress(total)`, then `update(done)` as work completes and `close()` at the end.

    enabled=None decides by the stream (a terminal) and, for rounds, the run's length
    (MIN_ROUNDS; `at_least` gives another floor, 1 for an experiment's runs)."""

    def __init__(self, total: int, stream: TextIO | None = None, enabled: bool | None = None,
                 label: str = "rounds", at_least: int = MIN_ROUNDS) -> None:
        self.total = max(int(total), 0)
        self.stream = sys.stderr if stream is None else stream
        if enabled is None:
            enabled = self.total >= at_least and _isatty(self.stream)
        self.enabled = bool(enabled) and self.total > 0
        self._bar: Any = None
        if self.enabled:
            self._bar = tqdm(total=self.total, file=self.stream, mininterval=MIN_INTERVAL, dynamic_ncols=False,
                             bar_format=f"{{percentage:3.0f}}% |{{bar:{WIDTH}}}| {{n_fmt}}/{{total_fmt}} {label} "
                                        "[{elapsed} so far, {remaining} left, {rate_fmt}]",
                             unit=f" {label}")

    def update(self, done: int) -> None:
        """done: how many are done in all (not since the last update)."""
        if self._bar is not None:
            self._bar.update(min(max(int(done), 0), self.total) - self._bar.n)

    def write(self, line: str, file: TextIO) -> None:
        """Print a line (to stdout, say) without tearing the bar: it is cleared and drawn again."""
        if self._bar is not None:
            tqdm.write(line, file=file)
        else:
            print(line, file=file)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


def _isatty(stream: Any) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):
        return False
