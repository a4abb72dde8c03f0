"""`psc sim`: run a program on a simulated swarm and report each robot's result.

compiler/psc.py owns the parser and the program argument (SRC.proto, OUT.psb or -e EXPR); it
calls add_arguments(parser) for the options below and run(args, program_bytes). Options are
read as text and checked here, so every bad value gives a one-line message and exit status 1.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

from ..compiler.bytecode import BytecodeError
from . import layouts
from .swarm import Swarm


class CliError(Exception):
    pass


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--robots", metavar="N", help="how many robots (default 100; with a CSV layout, "
                        "the file's count)")
    parser.add_argument("--rounds", metavar="K", default="100", help="rounds to run (default 100)")
    parser.add_argument("--layout", metavar="random|grid|FILE.csv", default="random",
                        help="where robots start: uniform random or a grid in a sqrt(N) m square "
                        "(one robot per m²), or one 'x,y' line per robot (default random)")
    parser.add_argument("--comm-range", metavar="R", default="2.0", help="radio range in metres (default 2)")
    parser.add_argument("--seed", metavar="S", default="0", help="run seed: layout and (rnd) (default 0)")
    parser.add_argument("--period", metavar="SECONDS", default="0.1", help="seconds per round (default 0.1)")
    parser.add_argument("--sync", action="store_true", default=True,
                        help="lockstep rounds, round k seeing round k-1's exports (the default, and "
                        "for now the only mode)")
    parser.add_argument("--json", metavar="PATH|-", help="write the results as JSON to PATH (- for stdout)")


def _int(text: str | None, what: str, lo: int) -> int:
    try:
        value = int(str(text), 10)
    except ValueError:
        raise CliError(f"{what} must be a whole number, got {text!r}") from None
    if value < lo:
        raise CliError(f"{what} must be at least {lo}, got {value}")
    return value


def _float(text: str, what: str, positive: bool = False) -> float:
    try:
        value = float(text)
    except ValueError:
        raise CliError(f"{what} must be a number, got {text!r}") from None
    if not math.isfinite(value) or value < 0 or (positive and value == 0):
        kind = "positive" if positive else "non-negative"
        raise CliError(f"{what} must be a {kind} finite number, got {text!r}")
    return value


def _positions(args: argparse.Namespace, seed: int) -> np.ndarray:
    robots = None if args.robots is None else _int(args.robots, "--robots", 1)
    if args.layout in ("random", "grid"):
        n = 100 if robots is None else robots
        return layouts.random(n, seed) if args.layout == "random" else layouts.grid(n)
    if not args.layout.lower().endswith(".csv") and not Path(args.layout).is_file():
        raise CliError(f"--layout must be random, grid or a .csv file, got {args.layout!r}")
    pos = layouts.from_csv(args.layout)
    if robots is not None and robots != len(pos):
        raise CliError(f"--robots {robots} but {args.layout} places {len(pos)} robots")
    return pos


def json_number(x: float) -> float | str:
    """A float32 as JSON: its shortest round-tripping decimal, or "inf", "-inf", "nan"."""
    if math.isnan(x):
        return "nan"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return float(str(np.float32(x)))


def _jsonable(v: Any) -> Any:
    if isinstance(v, list):
        return [_jsonable(x) for x in v]
    if isinstance(v, float):
        return json_number(v)
    return v


def results(swarm: Swarm) -> list[dict[str, Any]]:
    pos, rgb = swarm.positions, swarm.rgb
    return [{"id": i, "position": [json_number(float(pos[i, 0])), json_number(float(pos[i, 1]))],
             "value": _jsonable(swarm.value(i)), "rgb": [json_number(float(c)) for c in rgb[i]]}
            for i in range(swarm.n)]


def _summary(swarm: Swarm, out: Any) -> None:
    o = swarm.outputs
    print(f"{swarm.n} robots, {swarm.round} rounds (sync), output width {o.shape[1]}", file=out)
    if swarm.failed:
        errs = ", ".join(f"{k} x{v}" for k, v in swarm.errors().items())
        print(f"robots whose last round failed: {swarm.failed} ({errs})", file=out)
    finite = o[np.isfinite(o).all(axis=1)]
    if len(finite):
        def fmt(v: np.ndarray) -> str:
            return " ".join(f"{x:.4g}" for x in v)

        print(f"finite outputs: {len(finite)}; min {fmt(finite.min(axis=0))}, mean "
              f"{fmt(finite.mean(axis=0))}, max {fmt(finite.max(axis=0))}", file=out)
    if len(finite) < swarm.n:
        print(f"non-finite outputs: {swarm.n - len(finite)}", file=out)
    for i in range(min(swarm.n, 5)):
        print(f"  robot {i}: {json.dumps(_jsonable(swarm.value(i)))}", file=out)
    if swarm.n > 5:
        print(f"  ... ({swarm.n - 5} more; --json for all)", file=out)


def run(args: argparse.Namespace, program_bytes: bytes) -> int:
    try:
        seed = _int(args.seed, "--seed", 0)
        rounds = _int(args.rounds, "--rounds", 0)
        comm_range = _float(args.comm_range, "--comm-range")
        period = _float(args.period, "--period", positive=True)
        positions = _positions(args, seed)
        swarm = Swarm(program_bytes, positions, comm_range=comm_range, seed=seed, period=period)
        swarm.run(rounds)
        if args.json is None:
            _summary(swarm, sys.stdout)
            return 0
        doc = {"robots": swarm.n, "rounds": swarm.round, "seed": seed, "mode": "sync",
               "comm_range": comm_range, "layout": args.layout, "results": results(swarm)}
        text = json.dumps(doc, separators=(",", ":"))
        if args.json == "-":
            sys.stdout.write(text + "\n")
        else:
            path = Path(args.json)
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(text + "\n", encoding="utf-8")
        return 0
    except (CliError, layouts.LayoutError, BytecodeError, ValueError, OSError, MemoryError) as e:
        print(f"psc sim: {e}", file=sys.stderr)
        return 1
