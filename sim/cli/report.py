"""What `psc sim` reports: the summary on stdout, the JSON (--json), the CSV time series (--csv),
the failed rounds' counts, and one line for each file written. A scenario's metrics (or
--metric's) are sim/metrics.py's, and every report prints the values they return. Numbers in the
JSON are JSON numbers, infinities and NaN included (docs/simulator.md, "Numbers in the JSON").
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

from ...errors import PscError
from ...native import status_word
from ...outputs import Output
from .. import positions, recording
from ..metrics import live
from ..metrics import values as metric_values
from ..swarm import Swarm
from .options import Metrics


def instruction_report(swarm: Any) -> str | None:
    """Instructions per robot per round, and the round time they imply at the target's clock."""
    n = swarm.instructions()
    rounds = int(n["rounds"].sum())
    if not rounds:
        return None
    hz, period_ms = swarm.cpu_hz, swarm.period_us / 1e3
    mean, i = float(n["total"].sum()) / rounds, int(n["most"].argmax())
    most = int(n["most"][i])
    return (f"emulated {swarm.target}: {mean:,.0f} instructions per robot per round on average, {most:,} at most "
            f"(robot {i}, its round {int(n['most_round'][i])}); at {hz / 1e6:g} MHz and one instruction a cycle "
            f"that is {mean / hz * 1e3:.3g} ms and {most / hz * 1e3:.3g} ms of the {period_ms:g} ms round "
            f"(a round's budget: {swarm.round_budget:,} VM instructions)")


# output -------------------------------------------------------------------------------------

def json_number(x: float) -> float:
    """A float32 as JSON: its shortest round-tripping decimal. Infinities and NaN stay floats, which
    json.dumps writes as the bare numbers `Infinity`, `-Infinity` and `NaN` (docs/simulator.md)."""
    if not math.isfinite(x):
        return x
    return float(str(np.float32(x)))


def _jsonable(v: Any) -> Any:
    if isinstance(v, list):
        return [_jsonable(x) for x in v]
    if isinstance(v, float):
        return json_number(v)
    return v


def _shown(v: Any) -> str:
    """A robot's value for the summary: as in the JSON, but infinity and NaN as `inf` and `nan`."""
    if isinstance(v, list):
        return "[" + ", ".join(_shown(x) for x in v) + "]"
    return repr(json_number(v)) if isinstance(v, float) else str(v)


def _probes(swarm: Swarm) -> dict[str, np.ndarray]:
    """Each probe's (N, width) values (none on the emulated backend)."""
    return {p: np.asarray(swarm.probe(p)) for p in swarm.probe_names}


def _probe_json(row: np.ndarray) -> float | list[float]:
    """One robot's probe: a number for a probe of width 1, else a list."""
    values = [json_number(float(x)) for x in row]
    return values[0] if len(values) == 1 else values


def results(swarm: Swarm) -> list[dict[str, Any]]:
    """Each robot's entry in the JSON; its `status` is how its latest round ended, in the VM's
    words ("ok", "budget", "depth": native.status_word), its `value` that round's output (or,
    when the round failed, the output it kept from the round before)."""
    pos, rgb, alive, status = swarm.positions, swarm.rgb, swarm.alive, swarm.status
    probes = _probes(swarm)
    words = {int(k): status_word(int(k)) for k in np.unique(status)}
    out = []
    for i in range(swarm.n):
        r = {"id": i, "position": [json_number(float(pos[i, 0])), json_number(float(pos[i, 1]))],
             "value": _jsonable(swarm.value(i)), "rgb": [json_number(float(c)) for c in rgb[i]],
             "alive": bool(alive[i]), "status": words[int(status[i])]}
        if probes:
            r["probes"] = {p: _probe_json(v[i]) for p, v in probes.items()}
        out.append(r)
    return out


def _fmt(v: np.ndarray) -> str:
    return " ".join(f"{x:.4g}" for x in v)


def _finite_stats(swarm: Swarm, values: np.ndarray) -> str | None:
    """'K; min .., mean .., max ..' over the K robots that are alive (not failed by an event) and
    whose columns are all finite, or None when there are none."""
    v = np.asarray(values)[np.asarray(swarm.alive, bool)]
    finite = v[np.isfinite(v).all(axis=1)]
    if not len(finite):
        return None
    return (f"{len(finite)}; min {_fmt(finite.min(axis=0))}, mean {_fmt(finite.mean(axis=0))}, "
            f"max {_fmt(finite.max(axis=0))}")


def finite_line(swarm: Any) -> str:
    stats = _finite_stats(swarm, swarm.outputs)
    return f"finite outputs: {stats}" if stats else "no finite outputs"


def motion_line(start: np.ndarray, swarm: Any) -> str | None:
    """Where the robots went, if any moved: the live robots' spread (radius of gyration) and
    connected groups at the comm range, at the start and now, and how far they moved (None when
    no robot moved)."""
    now = np.asarray(swarm.positions, np.float64)
    ok = live(swarm)
    step = np.hypot(*(now - start).T)[ok]
    if not step.size or not step.max() > 0:
        return None
    r = swarm.world.comm_range
    before = (positions.spread(start, ok), positions.groups(start, r, ok))
    after = (positions.spread(now, ok), positions.groups(now, r, ok))
    return (f"robots moved: spread {before[0]:.3g} m -> {after[0]:.3g} m, groups at the comm range "
            f"{before[1]} -> {after[1]}; each moved {step.mean():.3g} m on average, {step.max():.3g} m at most")


def metrics_now(swarm: Any, metrics: Metrics) -> dict[str, float]:
    return metric_values(metrics, swarm)  # a FieldError (a PscError) names the metric


def metrics_json(swarm: Any, metrics: Metrics) -> dict[str, float]:
    """The metrics as JSON: float64 as they are (they are not a float32 VM's)."""
    return metrics_now(swarm, metrics)


def summary(swarm: Any, mode: str, metrics: Metrics, out: Any, start: np.ndarray) -> None:
    o = swarm.outputs
    print(f"{swarm.n} robots, {swarm.round} rounds ({mode}), {swarm.time:.4g} s simulated, output width "
          f"{o.shape[1]}", file=out)
    print(f"memory: {swarm.nbytes / swarm.n:.0f} bytes a robot, {swarm.nbytes / 1e6:.4g} MB", file=out)
    moved = motion_line(start, swarm)
    if moved:
        print(moved, file=out)
    alive = swarm.alive
    if not np.all(alive):
        print(f"failed robots: {swarm.n - int(np.count_nonzero(alive))}", file=out)
    if swarm.failed:
        errs = ", ".join(f"{k} x{v}" for k, v in swarm.errors().items())
        print(f"robots whose last round failed: {swarm.failed} ({errs})", file=out)
    if swarm.failed_rounds:
        print(f"robot-rounds that failed during the run: {swarm.failed_rounds}", file=out)
    if swarm.process_drops:
        print(f"processes refused for want of room (spawn's capacity), robot-rounds: {swarm.process_drops}", file=out)
    finite = o[np.isfinite(o).all(axis=1)]
    if len(finite):
        print(finite_line(swarm), file=out)
    if len(finite) < swarm.n:
        print(f"non-finite outputs: {swarm.n - len(finite)}", file=out)
    for i in range(min(swarm.n, 5)):
        print(f"  robot {i}: {_shown(swarm.value(i))}", file=out)
    if swarm.n > 5:
        print(f"  ... ({swarm.n - 5} more; --json for all)", file=out)
    for name, value in metrics_now(swarm, metrics).items():
        print(f"metric {name}: {value:.6g}", file=out)
    for name, values in _probes(swarm).items():
        stats = _finite_stats(swarm, values)
        print(f"probe {name}: finite {stats}" if stats else f"probe {name}: no finite values", file=out)


def _stat_names(name: str, width: int) -> list[str]:
    """The CSV columns of recording.summary's [mean, min, max] per column: NAME_mean, ... for one
    column, NAME_mean_0, NAME_min_0, NAME_max_0, NAME_mean_1, ... for several."""
    stats = ("mean", "min", "max")
    return [f"{name}_{s}" for s in stats] if width == 1 else [f"{name}_{s}_{k}" for k in range(width) for s in stats]


class Series:
    """The --csv time series: a row for round 0, every `every` rounds after, and the last round,
    written to `out` (an Output opened before the run: committed by close(), when every row is
    written, else nothing is left at its path)."""

    def __init__(self, out: Output, swarm: Any, metrics: Metrics, every: int) -> None:
        self.metrics, self.every, self.out = metrics, every, out
        self.probes = list(swarm.probe_names)
        header = ["round", "seconds", "failed", "alive", *metrics,
                  *_stat_names("output", np.asarray(swarm.outputs).shape[1])]
        for p in self.probes:
            header += _stat_names(f"probe.{p}", swarm.probe(p).shape[1])
        clash = sorted({h for h in header if header.count(h) > 1})
        if clash:
            raise PscError(f"--csv: metric {clash[0]!r} is also the name of another column; rename it")
        self.file = out.open()
        self.writer = csv.writer(self.file)
        self._row(header)
        self.last: int | None = None  # the last round written

    def _row(self, row: list[Any]) -> None:
        try:
            self.writer.writerow(row)
        except OSError as e:  # a full disk, a file size limit: the run stops here
            raise self.out.error(e) from None

    def record(self, swarm: Any) -> None:
        """Write the swarm's row if its round is due."""
        rnd = int(swarm.round)
        if self.last is None or rnd >= self.last - self.last % self.every + self.every:
            self._write(swarm)

    def _write(self, swarm: Any) -> None:
        ok = live(swarm)
        row: list[Any] = [int(swarm.round), round(float(swarm.time), 6), int(swarm.failed),
                          int(np.count_nonzero(swarm.alive)),
                          *metrics_now(swarm, self.metrics).values(),
                          *recording.summary(np.asarray(swarm.outputs)[ok])]
        for p in self.probes:
            row += recording.summary(np.asarray(swarm.probe(p))[ok])
        self._row(row)
        self.last = int(swarm.round)

    def close(self, swarm: Any) -> None:
        """Write the last round's row if it is not written yet, and commit the file."""
        if self.out.done:
            return
        try:
            if self.last != int(swarm.round):
                self._write(swarm)
            self.out.commit()
        finally:
            self.out.discard()  # when a row could not be written (after commit(): nothing to do)

    def discard(self) -> None:
        self.out.discard()


def wrote(outs: dict[str, Output], args: argparse.Namespace) -> None:
    """One line on stderr for each file the run wrote (not with --quiet): `wrote run.json (2,345 bytes)`."""
    if args.quiet:
        return
    for key in ("json", "csv", "rerun"):
        if key in outs and outs[key].done:
            print(f"wrote {outs[key].path} ({_size(outs[key].path)})", file=sys.stderr)


def _size(path: Path) -> str:
    try:
        n = path.stat().st_size
    except OSError:  # written in place to a device (/dev/stdout): no size to speak of
        return "written in place"
    return f"{n:,} bytes" if n < 10_000 else f"{n / 1e3:,.0f} kB" if n < 10_000_000 else f"{n / 1e6:,.0f} MB"


def failures(swarm: Any) -> dict[str, Any]:
    """What the JSON says at its top of the rounds that failed: `failed`, the robots whose latest
    round failed (each robot's `status` says how), `failed_rounds`, the robot-rounds that failed
    during the whole run, `errors`, the latest rounds' failures by status, and `process_drops`, the
    processes robots refused for want of room in a spawn's table (once a round for each)."""
    codes, counts = np.unique(np.asarray(swarm.status)[np.asarray(swarm.status) != 0], return_counts=True)
    return {"failed": int(swarm.failed), "failed_rounds": int(swarm.failed_rounds),
            "errors": {status_word(int(c)): int(k) for c, k in zip(codes, counts)},
            "process_drops": int(swarm.process_drops)}
