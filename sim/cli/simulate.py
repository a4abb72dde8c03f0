"""`psc sim`: run a program on a simulated swarm and report each robot's result.

bindings/psc.py owns the parser and the program argument (SRC.proto, OUT.psb or -e EXPR); it
calls add_arguments(parser) for the options below and run(args, program_bytes), with
program_bytes None when only a scenario names the program. The options are sim/cli/options.py's,
the reports sim/cli/report.py's; this runs the world between them.

A scenario's metrics (or --metric's) are sim/metrics.py's: the summary, the JSON
(--json), the CSV time series (--csv) and a rerun recording all report the values they return.
Those files are opened before the world is built (open_outputs, bindings/outputs.py) and written
whole or not at all. A round that fails (its budget, its call depth) is in all of them: each
robot's `status` and the counts at the JSON's top (failures); --strict makes it exit status 3.

--backend emulated runs the same world on emulated SwarmBots (firmware_port/emulated.py: the firmware
image for --target under unicorn, inside the same C world) and writes the same JSON, the same
recording: every world option applies to it. A neighbour capacity the board cannot hold is an
error naming the board's limit.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from typing import Any

import numpy as np

from ...errors import PscError, UsageError
from ...outputs import Output
from .. import recording
from .. import scenario as scn
from ..rules import FieldError
from ..swarm import Swarm
from ..world import World
from . import progress, record
from .options import DEFAULT_ROUNDS, Metrics, blame, check_metrics, fields_of, metrics_of, world_of
from .report import (
    Series,
    failures,
    finite_line,
    instruction_report,
    json_number,
    metrics_json,
    metrics_now,
    results,
    summary,
    wrote,
)


def make_swarm(program: bytes, world: World, seed: int) -> tuple[Swarm, str]:
    """The swarm running `program` in `world`, and its mode ("sync" or "async")."""
    try:
        return Swarm(program, world, seed=seed), "sync" if world.sync else "async"
    except MemoryError as e:
        raise PscError(str(e) or "no memory for the swarm") from None


def make_emulated(program: bytes, world: World, seed: int, args: argparse.Namespace) -> tuple[Swarm, str]:
    """The EmulatedSwarm running `program` in `world` on args.target, counting instructions
    unless --quiet, and its mode; PscError if the firmware cannot be built or does not start."""
    from ...firmware.build import BuildError
    from ...firmware.emulated import EmulatedSwarm, FirmwareHalted

    target = args.target or "swarmbot"
    try:
        swarm = EmulatedSwarm(program, world, seed=seed, target=target, count=not args.quiet)
    except (BuildError, FirmwareHalted) as e:
        raise PscError(f"--backend emulated, {target} firmware: {e}") from None
    return swarm, "sync" if world.sync else "async"


# running ------------------------------------------------------------------------------------

def _run(swarm: Any, fields: dict[str, Any], period: float, bar: progress.Progress, every: int | None,
         on_snapshot: Any, samplers: list[recording.Recorder | Series]) -> None:
    """Run for the fields' rounds or seconds, calling bar.update, on_snapshot (every K rounds) and
    each sampler, the CSV series and the rerun recorder (which write their due rounds)."""
    seconds = fields.get("seconds")
    total = bar.total
    step = progress.every(total) if bar.enabled else None
    for k in (every, *(s.every for s in samplers)):
        if k is not None:
            step = k if step is None else math.gcd(step, k)
    last_snap = [0]

    def callback(s: Any) -> None:
        bar.update(s.round)
        if every is not None and s.round >= last_snap[0] + every:
            last_snap[0] = s.round - s.round % every
            on_snapshot(s)
        for sampler in samplers:
            sampler.record(s)

    kw: dict[str, Any] = {"seconds": seconds} if seconds is not None else {
        "rounds": fields.get("rounds", DEFAULT_ROUNDS)}
    if step is not None:  # every counts rounds with rounds=, seconds with seconds=
        kw.update(every=step if seconds is None else step * period, callback=callback)
    swarm.run(**kw)


def run(args: argparse.Namespace, program_bytes: bytes | None) -> int:
    """Run the options' world; what the user got wrong is a PscError (bindings/psc.py's main
    reports it), a program that does not compile CompileErrors."""
    fields, sc = fields_of(args)
    metrics = metrics_of(args, sc)
    if program_bytes is None:
        program_bytes = sc.program_bytes() if sc is not None else None
        if program_bytes is None:
            where = f"{sc.path} names no program ('program' or 'expr')" if sc else "no program"
            raise PscError(f"{where}: give SRC.proto, OUT.psb or -e EXPR")
    seed = fields.get("seed", 0)
    emulated = getattr(args, "backend", "native") == "emulated"
    if not emulated and getattr(args, "target", None) is not None:
        raise UsageError("--target is the firmware target of --backend emulated; add --backend emulated")
    outs = open_outputs(args)
    try:
        return _simulate(args, program_bytes, fields, sc, metrics, seed, emulated, outs)
    finally:
        for out in outs.values():
            out.discard()  # what was not committed: the run did not end well


def open_outputs(args: argparse.Namespace) -> dict[str, Output]:
    """--json, --csv and --rerun's files, opened before anything is built or run, so a path that
    cannot be written fails at once naming its option (bindings/outputs.py). Each is committed
    when it is written whole: the JSON at the end, the CSV and the recording when the run ends
    or is interrupted (Ctrl-C, SIGTERM, stdout closed), with the rounds up to there."""
    outs: dict[str, Output] = {}
    try:
        for key, flag in (("json", "--json"), ("csv", "--csv"), ("rerun", "--rerun")):
            path = getattr(args, key, None)
            if path is not None and not (key == "json" and path == "-"):
                outs[key] = Output(path, flag)
    except BaseException:
        for out in outs.values():
            out.discard()
        raise
    return outs


def _simulate(args: argparse.Namespace, program_bytes: bytes, fields: dict[str, Any], sc: scn.Scenario | None,
              metrics: Metrics, seed: int, emulated: bool, outs: dict[str, Output]) -> int:
    try:
        world = world_of(fields)
        if emulated:
            swarm, mode = make_emulated(program_bytes, world, seed, args)
        else:
            swarm, mode = make_swarm(program_bytes, world, seed)
        swarm.span(**({"seconds": fields["seconds"]} if "seconds" in fields else
                      {"rounds": fields.get("rounds", DEFAULT_ROUNDS)}))  # a run past the clock's end
    except FieldError as e:  # the rules that join fields, or robot ids beyond the count
        raise blame(e, args, sc) from None
    period = world.period if isinstance(world.period, (int, float)) else float(np.mean(world.period))
    total = (round(fields["seconds"] / period) if "seconds" in fields
             else fields.get("rounds", DEFAULT_ROUNDS))
    quiet = args.quiet or args.json == "-"
    bar = progress.Progress(total, enabled=False if quiet else None)
    snapshots: list[dict[str, Any]] = []
    every = fields.get("every")

    def on_snapshot(s: Any) -> None:
        if args.json is not None:
            snap = {"round": s.round, "results": results(s)}
            snap["seconds"] = json_number(s.time)
            snap.update(failures(s))
            if metrics:
                snap["metrics"] = metrics_json(s, metrics)
            snapshots.append(snap)
        else:
            values = ", ".join(f"{k} {v:.6g}" for k, v in metrics_now(s, metrics).items())
            bar.write(f"round {s.round}: {finite_line(s)}" + (f"; {values}" if values else ""), sys.stdout)

    check_metrics(metrics, swarm, args, sc)  # a probe the program lacks fails now, not after the run
    samplers: list[recording.Recorder | Series] = []  # closed (their last round written) when the run ends
    try:
        if "csv" in outs:
            samplers.append(Series(outs["csv"], swarm, metrics, every or 1))
        rec = record.attach(swarm, args, metrics=metrics, output=outs.get("rerun"))
        if rec is not None:
            samplers.append(rec)
        for sampler in samplers:
            sampler.record(swarm)  # the state before the first round
        if every is not None:
            on_snapshot(swarm)     # and so do the snapshots: round 0 first
        start = np.array(swarm.positions, np.float64)  # the summary says where the robots went
        with bar:
            _run(swarm, fields, period, bar, every, on_snapshot, samplers)
    except (KeyboardInterrupt, BrokenPipeError):  # stopped by the user: the rounds so far, whole
        for sampler in samplers:
            sampler.close(swarm)
        raise
    except BaseException:  # a write that failed, or a bug: nothing half-written is left
        for sampler in samplers:
            sampler.discard()
        raise
    for sampler in samplers:
        sampler.close(swarm)
    report = instruction_report(swarm) if emulated and not args.quiet else None
    if args.json is None:
        summary(swarm, mode, metrics, sys.stdout, start)
        if report:
            print(report, file=sys.stdout)
        wrote(outs, args)
        return strict(args, swarm)
    if report:
        print(report, file=sys.stderr)
    layout = fields.get("layout", "random")
    doc: dict[str, Any] = {"robots": swarm.n, "rounds": swarm.round, "seed": seed, "mode": mode,
                           "comm_range": world.comm_range,
                           "layout": layout if isinstance(layout, str) else "positions", "order": world.order}
    doc["seconds"] = json_number(swarm.time)
    doc.update(failures(swarm))
    if sc is not None:
        doc["scenario"] = str(sc.path)
    if metrics:
        doc["metrics"] = metrics_json(swarm, metrics)
    doc["results"] = results(swarm)
    if every is not None:
        doc["snapshots"] = snapshots
    text = json.dumps(doc, separators=(",", ":"))
    if args.json == "-":
        sys.stdout.write(text + "\n")
    else:
        outs["json"].write(text + "\n")
        outs["json"].commit()
    wrote(outs, args)
    return strict(args, swarm)


class RoundsFailed(PscError):
    """--strict, and robots' rounds failed: exit status 3, after every output is written."""

    status = 3


def strict(args: argparse.Namespace, swarm: Any) -> int:
    """0, or with --strict RoundsFailed (exit status 3) if any robot's round failed during the run."""
    if not getattr(args, "strict", False) or not swarm.failed_rounds:
        return 0
    latest = ", ".join(f"{k} x{v}" for k, v in failures(swarm)["errors"].items())
    now = f"; the latest round failed on {swarm.failed} robots ({latest})" if swarm.failed else ""
    raise RoundsFailed(f"--strict: {swarm.failed_rounds} robot-round{'s' if swarm.failed_rounds != 1 else ''} "
                       f"failed during the run{now}")
