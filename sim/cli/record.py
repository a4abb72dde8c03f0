"""python -m protoswarm.sim.cli.record SRC.proto -o RUN.rrd, and psc sim's recording options:
the command line's side of sim/recording.py."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

from ...errors import Parser, handled
from ..recording import Recorder, RecordingError, record


def add_arguments(parser: argparse.ArgumentParser) -> None:
    g = parser.add_argument_group("recording (rerun; docs/recording.md)")
    g.add_argument("--rerun", metavar="PATH.rrd", default=None, help="record the run to a rerun file")
    g.add_argument("--rerun-spawn", action="store_true", help="show the run live in a rerun viewer it opens")
    g.add_argument("--rerun-every", metavar="K", default=None, help="record every K-th round (default 1)")
    g.add_argument("--rerun-links", action="store_true", help="also record the radio links (robots in range)")


def attach(swarm: Any, args: argparse.Namespace, **options: Any) -> Recorder | None:
    """The Recorder the options ask for (or None). Call it after every round (it records only the
    due ones), then close(swarm). Bad options raise RecordingError with a one-line message."""
    path, spawn = getattr(args, "rerun", None), bool(getattr(args, "rerun_spawn", False))
    every_text = getattr(args, "rerun_every", None)
    if path is None and not spawn:
        for flag, given in (("--rerun-every", every_text is not None),
                            ("--rerun-links", bool(getattr(args, "rerun_links", False)))):
            if given:
                raise RecordingError(f"{flag} needs --rerun PATH or --rerun-spawn")
        return None
    every = 1
    if every_text is not None:
        try:
            every = int(str(every_text), 10)
        except ValueError:
            raise RecordingError(f"--rerun-every must be a whole number, got {every_text!r}") from None
        if every < 1:
            raise RecordingError(f"--rerun-every must be at least 1, got {every}")
    output = options.pop("output", None)  # --rerun's file, opened before the run (simulate.open_outputs)
    return Recorder(swarm, path=output or path, spawn=spawn, every=every,
                    links=bool(getattr(args, "rerun_links", False)), **options)


def main(argv: list[str] | None = None) -> int:
    """python -m protoswarm.sim.cli.record SRC.proto -o RUN.rrd: run a program on a random layout
    (the world `psc sim --robots N --comm-range R --seed S` builds) and record it; prints what
    recording cost per recorded round. Errors are psc's (bindings/errors.py's handled reports
    them, the parser's too)."""
    return handled(_parse_and_record, argv)


def _parse_and_record(argv: list[str] | None) -> int:
    p = Parser(prog="python -m protoswarm.sim.cli.record", description=main.__doc__)
    p.add_argument("program", nargs="?", metavar="SRC.proto")
    p.add_argument("-e", dest="expr", metavar="EXPR", help="the program as an expression")
    p.add_argument("-o", dest="output", metavar="RUN.rrd", required=True)
    p.add_argument("--robots", type=int, default=40)
    p.add_argument("--rounds", type=int, default=60)
    p.add_argument("--comm-range", type=float, default=2.0)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--sync", action="store_true", help="lockstep rounds and a perfect radio")
    p.add_argument("--every", type=int, default=1)
    p.add_argument("--links", action="store_true")
    args = p.parse_args(argv)
    if (args.program is None) == (args.expr is None):
        p.error("give a program file or -e EXPR")
    return _record_demo(args)


def _record_demo(args: argparse.Namespace) -> int:
    from ... import compile as compile_source
    from ... import compile_file
    from ..swarm import Swarm
    from ..world import World

    program = compile_file(args.program) if args.expr is None else compile_source(args.expr)
    world = World(layout="random", robots=args.robots, comm_range=args.comm_range, sync=args.sync)
    swarm = Swarm(program, world, seed=args.seed)
    start = time.perf_counter()
    rec = record(swarm, args.output, rounds=args.rounds, every=args.every, links=args.links)
    total = time.perf_counter() - start
    k = len(rec.rounds)
    size = Path(args.output).stat().st_size
    print(f"wrote {args.output}: {k} rounds of {swarm.n} robots, {size} bytes; per recorded round "
          f"{size / k:,.0f} bytes and {rec.seconds / k * 1e3:.1f} ms recording "
          f"(the run took {total - rec.seconds:.2f} s)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
