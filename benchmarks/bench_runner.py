"""Robot-rounds per second of the synchronous runner, and memory per robot.

Runs (distance-to (= (id) 0)) on random layouts of one robot per m² with a comm range giving
about 30 neighbours (pi r² = 30), and prints a table. No thresholds: it measures.
    python benchmarks/bench_runner.py [N ...]
"""

from __future__ import annotations

import math
import sys
import time

import protoswarm
from protoswarm.sim import Swarm, layouts

PROGRAM = "(distance-to (= (id) 0))"
NEIGHBOURS = 30
COMM_RANGE = math.sqrt(NEIGHBOURS / math.pi)  # at one robot per m²


def bench(program: object, n: int, min_seconds: float = 1.0) -> dict[str, float]:
    swarm = Swarm(program, layouts.random(n, seed=1), comm_range=COMM_RANGE)
    swarm.run(2)  # warm up: caches, first-round paths
    rounds, start = 0, time.perf_counter()
    while time.perf_counter() - start < min_seconds or rounds < 3:
        swarm.run(5)
        rounds += 5
    elapsed = time.perf_counter() - start
    degree = sum(len(swarm.neighbours(i)[0]) for i in range(min(n, 500))) / min(n, 500)
    return {"robots": n, "rounds": rounds, "seconds": elapsed, "rate": n * rounds / elapsed,
            "degree": degree, "cap": swarm.nbr_capacity, "vm": swarm.memory_per_robot(),
            "host": swarm.nbytes / n, "failed": swarm.failed}


def main(argv: list[str]) -> int:
    sizes = [int(a) for a in argv] or [1_000, 10_000]
    program = protoswarm.compile(PROGRAM)
    print(f"program {PROGRAM}: {len(program.to_bytes())} bytes; comm range {COMM_RANGE:.2f} m, "
          f"one robot per m²")
    print(f"{'robots':>8} {'rounds':>7} {'robot-rounds/s':>15} {'nbrs':>6} {'cap':>4} "
          f"{'VM B/robot':>11} {'host B/robot':>13} {'failed':>7}")
    for n in sizes:
        r = bench(program, n)
        print(f"{r['robots']:>8} {r['rounds']:>7} {r['rate']:>15,.0f} {r['degree']:>6.1f} {r['cap']:>4} "
              f"{r['vm']:>11} {r['host']:>13.0f} {r['failed']:>7}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
