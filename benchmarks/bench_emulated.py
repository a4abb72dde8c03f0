"""Robot-rounds per second of emulated SwarmBots (the firmware image under unicorn, inside the
simulator's C world) beside the native simulator, on the same world.

For distance-to and the paper's dilate-leader on 40, 160 and 1,000 robots (random layout, one
robot per m² as layouts.random spreads them, comm range 2 m: ~12 neighbours each), in a sync
world and in the SwarmBot setting (own clocks, 5% loss, 2 cm noise): the emulated rate on one
thread and on two (an emulated world's rounds use the threads however few its robots), the
native one on one thread measured in the same run (interleaved repetitions, the best of each),
and how many times slower emulation is on one thread. A 100 ms round in real time at 1,000 robots is 10,000
robot-rounds a second. Building the swarm (one unicorn engine per robot, each booting the image)
is timed apart. No thresholds: it measures.

    python benchmarks/bench_emulated.py [--sizes 40,160,1000] [--rounds 20] [--reps 3]
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path

import unicorn

import protoswarm
from protoswarm.compiler import compile_source
from protoswarm.firmware.emulated import EmulatedSwarm

ROOT = Path(__file__).resolve().parent.parent
PROGRAMS = {"distance-to": "(distance-to (= (id) 0))",
            "dilate-leader": (ROOT / "examples" / "dilate-leader.proto").read_text()}
WORLDS = {"sync": {"sync": True},
          "swarmbot": {"sync": False, "jitter": 0.1, "drift": 0.01, "loss": 0.05, "noise": 0.02}}


def rate(swarm, rounds: int) -> float:
    t = time.perf_counter()
    swarm.run(rounds)
    return swarm.n * rounds / (time.perf_counter() - t)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sizes", default="40,160,1000")
    p.add_argument("--rounds", type=int, default=20)
    p.add_argument("--reps", type=int, default=3)
    args = p.parse_args(argv)
    cpu = next((ln.split(":", 1)[1].strip() for ln in Path("/proc/cpuinfo").read_text().splitlines()
                if ln.startswith("model name")), platform.processor()) if Path("/proc/cpuinfo").exists() else "?"
    print(f"# emulated swarmbot beside native; {cpu}, {os.cpu_count()} cores, Python "
          f"{platform.python_version()}, unicorn {unicorn.__version__}")
    print("| program | world | robots | build s | emulated robot-rounds/s | emulated, 2 threads | "
          "native robot-rounds/s | x native |")
    print("|---|---|---:|---:|---:|---:|---:|---:|")
    for name, src in PROGRAMS.items():
        data = compile_source(src).to_bytes(strip=True)
        for wname, fields in WORLDS.items():
            for n in (int(s) for s in args.sizes.split(",")):
                world = protoswarm.World(robots=n, layout="random", comm_range=2.0, threads=1, **fields)
                t = time.perf_counter()
                emu = EmulatedSwarm(data, world, seed=1)
                build = time.perf_counter() - t
                two = EmulatedSwarm(data, world.replace(threads=2), seed=1)
                nat = protoswarm.Swarm(data, world, seed=1, nbr_capacity=emu.nbr_capacity)
                for s in (emu, two, nat):
                    s.run(2)
                es, e2, ks = [], [], []
                for _ in range(args.reps):  # interleaved, so all see the same machine
                    es.append(rate(emu, args.rounds))
                    e2.append(rate(two, args.rounds))
                    ks.append(rate(nat, args.rounds * 20))
                e, k = max(es), max(ks)
                print(f"| {name} | {wname} | {n:,} | {build:.1f} | {e:,.0f} | {max(e2):,.0f} | {k:,.0f} "
                      f"| {k / e:,.0f} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
