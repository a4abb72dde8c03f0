"""Ten million robots: how long a still world of distance-to takes to build, how long each of its
first rounds takes on all cores, and the memory a robot, with the layout's numbering of the robots
and with the spatial one (World.order), through Swarm and through `psc sim`.

The world is the issue's: a random layout at one robot per m², comm range 3.1 m (~30 neighbours),
sync, max_speed 0. Each measurement runs in its own process, so that its peak resident memory is
its own; `psc sim` is timed for 1 round and for 1 + 10 rounds, and a round is the difference
over 10. It needs about 5 GB per process. No thresholds: it measures.

    python benchmarks/bench_big.py [--robots 10000000] [--rounds 4] [--orders layout,spatial] [--no-psc]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import subprocess
import sys
import time

PROGRAM = "(paper-distance-to (= (id) 0))"  # the plain gradient, as in every earlier measurement
COMM_RANGE = 3.1
PSC_ROUNDS = 10     # psc sim's rounds after the first: a build varies by seconds, so a round needs several


def one(robots: int, rounds: int, order: str) -> dict:
    """Build and run in this process: the build's seconds, each round's, bytes a robot."""
    import protoswarm

    prog = protoswarm.compile(PROGRAM)
    world = protoswarm.World(robots=robots, comm_range=COMM_RANGE, sync=True, max_speed=0.0, order=order)
    t = time.perf_counter()
    swarm = protoswarm.Swarm(prog, world, seed=1)
    build = time.perf_counter() - t
    times = []
    for _ in range(rounds):
        t = time.perf_counter()
        swarm.run(1)
        times.append(time.perf_counter() - t)
    return {"build": build, "rounds": times, "bytes": swarm.nbytes / robots, "threads": swarm.threads,
            "rss": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024 / robots}


def psc_seconds(robots: int, rounds: int, order: str) -> tuple[float, str]:
    """Wall seconds of a whole `psc sim` run of `rounds` rounds, and the memory its summary reports."""
    psc = os.path.join(os.path.dirname(sys.executable), "psc")
    argv = [psc, "sim", "-e", PROGRAM, "--robots", str(robots), "--comm-range", str(COMM_RANGE), "--sync",
            "--max-speed", "0", "--rounds", str(rounds), "--order", order, "--seed", "1", "--quiet"]
    t = time.perf_counter()
    out = subprocess.run(argv, check=True, capture_output=True, text=True).stdout
    wall = time.perf_counter() - t
    return wall, next(line for line in out.splitlines() if line.startswith("memory: "))


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--robots", type=int, default=10_000_000)
    ap.add_argument("--rounds", type=int, default=4, help="rounds timed after the build")
    ap.add_argument("--orders", default="layout,spatial", help="of layout, spatial")
    ap.add_argument("--no-psc", dest="psc", action="store_false", help="leave out the psc sim runs")
    ap.add_argument("--one", help=argparse.SUPPRESS)  # ORDER: measure in this process, print JSON
    args = ap.parse_args(argv)
    if args.one:
        print(json.dumps(one(args.robots, args.rounds, args.one)))
        return 0
    print(f"machine: {os.cpu_count()} cores; python {platform.python_version()}")
    print(f"{args.robots:,} robots, {PROGRAM}, random layout, comm range {COMM_RANGE} m, sync, still, all cores")
    print("Swarm: the build's seconds and each round's; psc sim: the seconds of a whole run of one round (the "
          "build, the round, the summary) and of a round after it")
    print(f"{'how':<18} {'order':<8} {'build s':>8} {'rounds s':>24} {'B/robot':>8} {'RSS B/robot':>11}")
    for order in args.orders.split(","):
        out = subprocess.run([sys.executable, __file__, "--robots", str(args.robots), "--rounds", str(args.rounds),
                              "--one", order], check=True, capture_output=True, text=True).stdout
        r = json.loads(out)
        rounds = " ".join(f"{t:.3g}" for t in r["rounds"])
        print(f"{'Swarm':<18} {order:<8} {r['build']:>8.3g} {rounds:>24} {r['bytes']:>8.0f} {r['rss']:>11.0f}",
              flush=True)
        if args.psc:
            first, memory = psc_seconds(args.robots, 1, order)
            more, _ = psc_seconds(args.robots, 1 + PSC_ROUNDS, order)
            per = (more - first) / PSC_ROUNDS
            print(f"{'psc sim':<18} {order:<8} {f'{first:.1f}':>8} {f'{per:.2f} a round after':>24}  ({memory})",
                  flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
