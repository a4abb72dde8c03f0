"""Robot-rounds per second of the simulator against a hand-written C loop, and memory per robot.

For the paper's distance-to (the gradient the hand-written loop and MIT Proto compute:
paper-distance-to), the library's self-healing distance-to (heal), gradcast and disperse at
1,000 .. 1,000,000 robots, one robot per m² (uniform
in a sqrt(N) square, layouts.random) with a comm range of sqrt(30/pi) m, so about 30
neighbours each, in a sync world (lockstep rounds, a perfect radio), on one thread and on all:
robot-rounds per second, nanoseconds per robot-round and bytes per robot. In the same run, and
interleaved with the simulator's timed runs so both see the same machine state, it times the
hand-written C distance-to of benchmarks/baseline.c over the world's own neighbour lists (no VM, no
radio, no clocks: the floor any simulator pays) and reports the simulator's cost over it.

disperse runs with max_speed 0: the program computes its velocity goal and actuates every
round, but robots stay put, so the neighbour lists stay cached as for the other two (a moving
world rebuilds its grid every tick: that cost is movement's, not the round's).

Then robots that move and compute, (2nd (tup (mov (brownian 0.5)) (paper-distance-to (= (id) 0)))),
as points and as disks of 5 cm that slide and never overlap (motion.c's contact, read from the
neighbour grid): the rates of each and what contact costs.

It ends with the MIT Proto comparison: Proto's simulator runs distance-to at about 13,600
device-rounds/s with 10,000 devices of ~31 neighbours (16,000 with 1,000 of ~50) on this kind
of machine; the line gives our multiple of it. No thresholds: it measures.

    python benchmarks/bench_sim.py                 # 1k, 10k, 100k, 1M; 1 thread and all
    python benchmarks/bench_sim.py --quick         # 1k and 10k, shorter timings
    python benchmarks/bench_sim.py --sizes 10000 --programs dist --threads 1 --reps 5
    python benchmarks/bench_sim.py --no-million    # leave the million out
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import statistics
import sys
import time

import numpy as np

import protoswarm
from protoswarm.sim import Swarm, World, layouts

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import baseline_build  # noqa: E402  (beside this file)

BASELINE = baseline_build.load()

PROGRAMS = {
    "dist": "(paper-distance-to (= (id) 0))",   # the loop's (and MIT Proto's) gradient, instruction for instruction
    "heal": "(distance-to (= (id) 0))",         # the library's: the same fixed point, healing after a loss
    "grad": "(gradcast (= (id) 0) (id))",
    "disp": "(mov (disperse))",
}
NEIGHBOURS = 30
PROTO_RATE = 13_600       # MIT Proto: distance-to, 10,000 devices of ~31 neighbours, device-rounds/s
PROTO_RATE_1K = 16_000    # 1,000 devices of ~50 neighbours
CHECK_MAX = 100_000       # the most robots whose distance-to is checked against the loop's


def comm_range(neighbours: float) -> float:
    return math.sqrt(neighbours / math.pi)  # at one robot per m²


def cpu_model() -> str:
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def b_ptr(ctype: str, a: np.ndarray):  # noqa: ANN201
    """A numpy array as a pointer of the baseline module's (another cffi module than the simulator's)."""
    return BASELINE.ffi.cast(ctype, a.ctypes.data)


class Baseline:
    """The hand-written distance-to over a swarm's CSR lists, on its own pool of `threads`."""

    def __init__(self, swarm: Swarm, threads: int) -> None:
        a = swarm._a
        if not swarm._w.csr_valid:
            raise RuntimeError("the swarm's neighbour lists are not built (run a tick first)")
        self.n = swarm.n
        self.cap = swarm.nbr_capacity
        self.start, self.list, self.range = a["csr_start"], a["csr_list"], a["csr_range"]
        self.source = np.zeros(self.n, np.uint8)
        self.source[0] = 1
        self.a = np.full(self.n, np.inf, np.float32)
        self.b = np.full(self.n, np.inf, np.float32)
        self.pool = BASELINE.lib.ps_pool_create(threads) if threads > 1 else BASELINE.ffi.NULL
        self.threads = threads

    def run(self, rounds: int) -> None:
        b = BASELINE.lib
        b.ps_baseline_run(self.pool, self.n, b_ptr("uint32_t *", self.start), b_ptr("uint32_t *", self.list),
                          b_ptr("float *", self.range), self.cap, b_ptr("uint8_t *", self.source),
                          b_ptr("float *", self.a), b_ptr("float *", self.b), rounds)

    def result(self, rounds_done: int) -> np.ndarray:
        return self.a if rounds_done % 2 == 0 else self.b

    def close(self) -> None:
        if self.pool != BASELINE.ffi.NULL:
            BASELINE.lib.ps_pool_destroy(self.pool)
            self.pool = BASELINE.ffi.NULL


def timed(fn, rounds: int) -> float:
    t0 = time.perf_counter()
    fn(rounds)
    return time.perf_counter() - t0


def calibrate(fn, n: int, seconds: float) -> int:
    """Rounds that take about `seconds` (at least 1)."""
    rounds = 1
    while True:
        dt = timed(fn, rounds)
        if dt >= seconds / 4 or rounds * n >= 2e9:
            return max(1, int(rounds * seconds / max(dt, 1e-9)))
        rounds *= 4


def measure(program: str, source: str, n: int, threads: int, pos: np.ndarray, args: argparse.Namespace,
            neighbours: float = NEIGHBOURS) -> dict:
    world = World(layout=pos, sync=True, comm_range=comm_range(neighbours), max_speed=0.0, heading="zero",
                  threads=threads)
    t0 = time.perf_counter()
    swarm = Swarm(program, world, seed=1)
    build = time.perf_counter() - t0
    swarm.run(rounds=2)  # builds the lists (first tick), warms caches
    sim = swarm.run
    base = Baseline(swarm, swarm.threads)
    try:
        sim_rounds = calibrate(lambda k: sim(rounds=k), n, args.seconds)
        base_rounds = calibrate(base.run, n, args.seconds)
        base_done = 0
        sim_t, base_t = [], []
        for _ in range(args.reps):  # interleaved, so each pair sees the same machine state
            sim_t.append(timed(lambda k: sim(rounds=k), sim_rounds) / sim_rounds)
            base_t.append(timed(base.run, base_rounds) / base_rounds)
            base_done += base_rounds
        # the loop computes what the VM does: checked once both have converged, which takes
        # ~2 sqrt(N) rounds (minutes at a million robots, so up to 100,000 only)
        if source == "dist" and args.check and n <= CHECK_MAX:
            deep = max(64, int(2 * math.sqrt(n)))
            swarm.run(rounds=deep)
            base.run(deep)
            base_done += deep
            want = base.result(base_done)
            got = swarm.outputs[:, 0]
            ok = np.isfinite(want)
            if not np.allclose(got[ok], want[ok], rtol=1e-4, atol=1e-4) or np.isfinite(got[~ok]).any():
                raise AssertionError(f"the baseline and the VM disagree at {n} robots")
    finally:
        base.close()
    ratios = [s / b for s, b in zip(sim_t, base_t)]
    sim_s, base_s = statistics.median(sim_t), statistics.median(base_t)
    mem = swarm.memory_breakdown()
    degree = float(swarm._a["csr_start"][-1]) / n
    return {"program": source, "robots": n, "threads": swarm.threads, "degree": degree, "cap": swarm.nbr_capacity,
            "rate": n / sim_s, "ns": sim_s / n * 1e9, "base_rate": n / base_s,
            "ratio": statistics.median(ratios), "ratio_lo": min(ratios), "ratio_hi": max(ratios),
            "bytes": mem["total"], "vm": mem["vm"], "radio": mem["radio"], "nbrs": mem["neighbours"],
            "world_b": mem["world"], "build": build, "failed": swarm.failed}


MOVING = "(2nd (tup (mov (brownian 0.5)) (paper-distance-to (= (id) 0))))"  # moving robots: a grid every tick
MOVERS = {"brownian+dist": MOVING, "disperse": "(mov (disperse))"}
MOVING_ROBOTS = 10_000    # the moving table's robots, when the sizes include it (else the smallest)


def measure_contact(n: int, threads: int, pos: np.ndarray, args: argparse.Namespace) -> dict:
    """Robots that move, as points (radius 0) and as disks that slide and never overlap (radius
    0.05 m): rates of each, timed interleaved, and what contact costs."""
    swarms = {}
    for radius in (0.0, 0.05):
        world = World(layout=pos, sync=True, comm_range=comm_range(NEIGHBOURS), max_speed=0.5, radius=radius,
                      threads=threads)
        swarms[radius] = Swarm(protoswarm.compile(MOVING), world, seed=1)
        swarms[radius].run(rounds=2)
    rounds = {r: calibrate(lambda k, s=s: s.run(rounds=k), n, args.seconds) for r, s in swarms.items()}
    times: dict[float, list[float]] = {0.0: [], 0.05: []}
    for _ in range(args.reps):
        for r, s in swarms.items():
            times[r].append(timed(lambda k, s=s: s.run(rounds=k), rounds[r]) / rounds[r])
    ratios = [c / p for c, p in zip(times[0.05], times[0.0])]
    return {"robots": n, "threads": swarms[0.0].threads, "points": n / statistics.median(times[0.0]),
            "disks": n / statistics.median(times[0.05]), "ratio": statistics.median(ratios),
            "lo": min(ratios), "hi": max(ratios), "bumped": float(np.mean(swarms[0.05].bump))}


class NaiveFloor:
    """Hand-written distance-to over robots that all move every round (benchmarks/baseline.c's
    ps_baseline_moving_run): a step of 0.05 m (0.5 m/s for a 0.1 s round), the cell grid rebuilt,
    the robots within range read through it; one thread."""

    def __init__(self, pos: np.ndarray, range_: float) -> None:
        f = BASELINE.ffi
        self.n = len(pos)
        self.pos = np.ascontiguousarray(pos, np.float32).copy()
        lo, hi = self.pos.min(axis=0) - 2 * range_, self.pos.max(axis=0) + 2 * range_
        cols, rows = (int(np.ceil((hi[k] - lo[k]) / range_)) for k in (0, 1))
        self.arrays = {"cell_start": np.zeros(cols * rows + 1, np.uint32), "fill": np.zeros(cols * rows, np.uint32),
                       "order": np.zeros(self.n, np.uint32), "cell_of": np.zeros(self.n, np.uint32)}
        g = self.grid = f.new("ps_moving_grid *")
        g.cols, g.rows, g.x0, g.y0, g.cell = cols, rows, float(lo[0]), float(lo[1]), range_
        for k, v in self.arrays.items():
            setattr(g, k, b_ptr("uint32_t *", v))
        self.range = range_
        self.source = np.zeros(self.n, np.uint8)
        self.source[0] = 1
        self.a = np.full(self.n, np.inf, np.float32)
        self.b = np.full(self.n, np.inf, np.float32)

    def run(self, rounds: int) -> None:
        BASELINE.lib.ps_baseline_moving_run(self.grid, self.n, b_ptr("float *", self.pos), 0.05, self.range,
                                            b_ptr("uint8_t *", self.source), b_ptr("float *", self.a),
                                            b_ptr("float *", self.b), rounds)


def measure_moving(n: int, pos: np.ndarray, args: argparse.Namespace) -> list[dict]:
    """Each moving program on one thread: its robots still (max_speed 0), moving with the lists
    (the default skin), moving with no lists (skin 0: the grid every round), and, for distance-to,
    the naive floor in C; rates from interleaved runs."""
    out = []
    r = comm_range(NEIGHBOURS)
    for name, src in MOVERS.items():
        runs = {}
        for label, speed, skin in (("still", 0.0, None), ("moving", 0.5, None), ("no lists", 0.5, 0.0)):
            world = World(layout=pos, sync=True, comm_range=r, max_speed=speed, skin=skin, threads=1)
            sw = Swarm(protoswarm.compile(src), world, seed=1)
            sw.run(rounds=2)
            runs[label] = (lambda k, sw=sw: sw.run(rounds=k))
        if name == "brownian+dist":
            runs["C floor"] = NaiveFloor(pos, r).run
        rounds = {k: calibrate(fn, n, args.seconds) for k, fn in runs.items()}
        times: dict[str, list[float]] = {k: [] for k in runs}
        for _ in range(args.reps):
            for k, fn in runs.items():
                times[k].append(timed(fn, rounds[k]) / rounds[k])
        rate = {k: n / statistics.median(v) for k, v in times.items()}
        out.append({"program": name, "robots": n, **rate,
                    "of_still": statistics.median([s / m for s, m in zip(times["still"], times["moving"])])})
    return out


HEADER = (f"{'program':<5} {'robots':>9} {'thr':>3} {'nbrs':>5} {'robot-rounds/s':>15} {'ns/rr':>7} "
          f"{'C loop rr/s':>13} {'x loop':>6} {'(range)':>11} {'B/robot':>8} {'vm':>4} {'radio':>5} "
          f"{'nbr':>5} {'build s':>7}")


def row(r: dict) -> str:
    return (f"{r['program']:<5} {r['robots']:>9,} {r['threads']:>3} {r['degree']:>5.1f} {r['rate']:>15,.0f} "
            f"{r['ns']:>7.1f} {r['base_rate']:>13,.0f} {r['ratio']:>6.2f} "
            f"{'(' + format(r['ratio_lo'], '.2f') + '-' + format(r['ratio_hi'], '.2f') + ')':>11} "
            f"{r['bytes']:>8.0f} {r['vm']:>4.0f} {r['radio']:>5.0f} {r['nbrs']:>5.0f} {r['build']:>7.2f}")


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="1k and 10k robots, shorter timings")
    ap.add_argument("--sizes", help="robot counts, comma separated (default 1000,10000,100000,1000000)")
    ap.add_argument("--no-million", action="store_true", help="leave out 1,000,000 robots")
    ap.add_argument("--programs", default="dist,heal,grad,disp", help="of dist, heal, grad, disp")
    ap.add_argument("--threads", help="thread counts, comma separated (default 1 and all cores)")
    ap.add_argument("--seconds", type=float, help="seconds per timed run (default 0.3; quick 0.1)")
    ap.add_argument("--reps", type=int, help="interleaved timed runs per row (default 5; quick 3)")
    ap.add_argument("--no-check", dest="check", action="store_false",
                    help="skip checking the VM's distance-to against the loop's (done up to 100,000 robots)")
    ap.add_argument("--no-contact", dest="contact", action="store_false",
                    help="skip the moving robots' table (points against disks that touch)")
    args = ap.parse_args(argv)
    cores = os.cpu_count() or 1
    if args.sizes:
        sizes = [int(s) for s in args.sizes.split(",")]
    else:
        sizes = [1_000, 10_000] if args.quick else [1_000, 10_000, 100_000, 1_000_000]
    if args.no_million:
        sizes = [s for s in sizes if s < 1_000_000]
    threads = [int(t) for t in args.threads.split(",")] if args.threads else sorted({1, cores})
    args.seconds = args.seconds or (0.1 if args.quick else 0.3)
    args.reps = args.reps or (3 if args.quick else 5)
    programs = [p for p in args.programs.split(",") if p]

    print(f"machine: {cores} cores, {cpu_model()}; python {platform.python_version()}")
    print(f"command: python benchmarks/bench_sim.py {' '.join(argv)}".rstrip())
    print(f"sync world, one robot per m², comm range {comm_range(NEIGHBOURS):.3f} m (~{NEIGHBOURS} neighbours), "
          f"max_speed 0; {args.reps} interleaved runs of ~{args.seconds:g} s per row, medians")
    print("x loop: the simulator's time per round over the hand-written C distance-to's (benchmarks/baseline.c) "
          "on the same lists and threads")
    print(HEADER)
    results = []
    for n in sizes:
        pos = layouts.random(n, seed=1)
        for name in programs:
            prog = protoswarm.compile(PROGRAMS[name])
            for t in threads:
                r = measure(prog, name, n, t, pos, args)
                results.append(r)
                print(row(r), flush=True)
    if "dist" in programs and 1_000 in sizes:  # Proto's second figure: 1,000 devices of ~50 neighbours
        pos = layouts.random(1_000, seed=1)
        r = measure(protoswarm.compile(PROGRAMS["dist"]), "dist50", 1_000, 1, pos, args, neighbours=50)
        results.append(r)
        print(row(r), flush=True)

    if args.contact:
        print()
        print(f"moving robots: {MOVING} (max_speed 0.5), sync, ~{NEIGHBOURS} neighbours; points (radius 0) "
              "against disks (radius 0.05 m: contact, sliding), interleaved")
        print(f"{'robots':>9} {'thr':>3} {'points rr/s':>13} {'disks rr/s':>13} {'x points':>8} {'(range)':>11} "
              f"{'bumped':>7}")
        for n in sizes:
            pos = layouts.random(n, seed=1)
            for t in threads:
                c = measure_contact(n, t, pos, args)
                print(f"{c['robots']:>9,} {c['threads']:>3} {c['points']:>13,.0f} {c['disks']:>13,.0f} "
                      f"{c['ratio']:>8.2f} {'(' + format(c['lo'], '.2f') + '-' + format(c['hi'], '.2f') + ')':>11} "
                      f"{c['bumped']:>7.3f}", flush=True)

    if args.contact:
        print()
        print(f"robots that move (max_speed 0.5, sync, ~{NEIGHBOURS} neighbours, one thread), interleaved: still "
              "(max_speed 0), moving with neighbour lists (skin comm_range/5), moving with no lists (skin 0), "
              "and the naive floor in C (all move, the grid rebuilt every round)")
        print(f"{'program':<14} {'robots':>7} {'still rr/s':>12} {'moving rr/s':>12} {'of still':>8} "
              f"{'no lists':>11} {'C floor':>11}")
        for n in [s for s in sizes if s == MOVING_ROBOTS] or sizes[:1]:
            for m in measure_moving(n, layouts.random(n, seed=1), args):
                floor = f"{m['C floor']:>11,.0f}" if "C floor" in m else f"{'':>11}"
                print(f"{m['program']:<14} {n:>7,} {m['still']:>12,.0f} {m['moving']:>12,.0f} {m['of_still']:>8.2f} "
                      f"{m['no lists']:>11,.0f} {floor}", flush=True)

    print()
    for r in results:
        if r["program"] == "dist" and r["robots"] == 10_000 and r["threads"] == 1:
            print(f"MIT Proto: {PROTO_RATE:,} device-rounds/s (distance-to, 10,000 devices, ~31 neighbours); "
                  f"ours on one thread {r['rate']:,.0f}: {r['rate'] / PROTO_RATE:,.0f}x")
        if r["program"] == "dist50":
            print(f"MIT Proto: {PROTO_RATE_1K:,} device-rounds/s (distance-to, 1,000 devices, ~50 neighbours); "
                  f"ours on one thread ({r['degree']:.0f} neighbours) {r['rate']:,.0f}: "
                  f"{r['rate'] / PROTO_RATE_1K:,.0f}x")
    for r in results:
        if r["program"] == "dist" and r["threads"] == 1:
            verdict = "within" if r["ratio"] <= 3 else "NOT within"
            print(f"distance-to, {r['robots']:,} robots, one thread: {r['ratio']:.2f}x the hand-written loop "
                  f"({verdict} 3x)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
