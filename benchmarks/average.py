"""average and swarm-average, measured: their sizes, and the rounds to converge on the mean and to
converge again after a fifth of the robots fail, in lockstep on 1,000 robots; the library's
definitions against the ones it had before (two or three self-healing gradients: distance-to for
the tree, gradcast for the broadcast back, elect-leader for swarm-average's source), given here as
user definitions.

The swarm of benchmarks/heal.py: 1,000 robots at random, ten per m², a 1 m range; values
(mod (* (id) 37) 101). average's source is robot 0; swarm-average elects one per connected group.
After FAIL_AT rounds a fifth of the robots fail (the same ones for both; average spares its
source, swarm-average loses robot 0, its leader). The truth is each component's mean over the live
robots (average: robot 0's component). A round is right when every robot of those components holds
its mean to 1e-5 relative (float32); converged at the first right round from which the next SETTLE
rounds are all right too. No thresholds: it measures.

    python benchmarks/average.py [--seeds 3] [--robots 1000]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import protoswarm
from protoswarm.sim.experiments.truth import components, neighbour_graph

DENSITY, RANGE = 10.0, 1.0
SETTLE, FAIL_AT, AFTER = 10, 100, 200
V = "(mod (* (id) 37) 101)"
OLD = """(def old-average (src v)
  (let ((s (tree-sum (distance-to src) (tup v 1) (tup 0 0))))
    (gradcast src (/ (1st s) (2nd s)))))
(def old-swarm-average (v (timeout 5)) (old-average (elect-leader (id) timeout) v))
"""
PROGRAMS = {
    "average": (f"(average (= (id) 0) {V})", True),
    "swarm-average": (f"(swarm-average {V})", False),
    "old average": (OLD + f"(old-average (= (id) 0) {V})", True),
    "old swarm-average": (OLD + f"(old-swarm-average {V})", False),
}


def layout(n: int, seed: int) -> np.ndarray:
    side = (n / DENSITY) ** 0.5
    return protoswarm.layouts.random(n, seed=seed, arena=(0, 0, side, side))


def want(pos: np.ndarray, alive: np.ndarray, sourced: bool) -> np.ndarray:
    """Each live robot's component mean (nan where not measured)."""
    comp = components(neighbour_graph(pos, RANGE, alive))
    v = np.mod(np.arange(len(pos)) * 37, 101).astype(np.float64)
    out = np.full(len(pos), np.nan)
    for c in np.unique(comp[alive]):
        m = (comp == c) & alive
        if not sourced or m[0]:
            out[m] = v[m].mean()
    return out


def settled(marks: list[bool]) -> int | None:
    for i in range(len(marks) - SETTLE):
        if all(marks[i:i + SETTLE + 1]):
            return i + 1
    return None


def measure(program: str, sourced: bool, pos: np.ndarray, seed: int) -> tuple[int | None, int | None]:
    world = protoswarm.World(layout=pos, sync=True, comm_range=RANGE, period=0.1)
    s = protoswarm.Swarm(protoswarm.compile(program), world, seed=seed)
    n = len(pos)
    fail = np.random.default_rng(seed).choice(np.arange(1, n), size=n // 5 - 1, replace=False)
    fail = fail if sourced else np.append(fail, 0)
    alive = np.ones(n, bool)
    marks: tuple[list[bool], list[bool]] = ([], [])
    for r in range(FAIL_AT + AFTER):
        if r == FAIL_AT:
            s.fail(fail)
            alive[fail] = False
        if r in (0, FAIL_AT):
            w = want(pos, alive, sourced)
            ok = np.isfinite(w)
        s.run(1)
        got = s.outputs[:, 0].astype(np.float64)
        marks[r >= FAIL_AT].append(bool(np.all(np.abs(got[ok] - w[ok]) <= 1e-5 * w[ok])))
    assert s.failed == 0, s.errors()
    return settled(marks[0]), settled(marks[1])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--robots", type=int, default=1000)
    args = ap.parse_args(argv)
    print(f"{args.robots} robots, {DENSITY:g} per m², range {RANGE:g} m, lockstep; a fifth fail after {FAIL_AT}"
          f" rounds; rounds to converge / to converge again (None: not within the rounds), seeds 1..{args.seeds}")
    for label, (program, sourced) in PROGRAMS.items():
        bc = protoswarm.compile(program).bytecode
        size = len(bc.stripped().to_bytes())
        t0 = time.time()
        rows = [measure(program, sourced, layout(args.robots, seed), seed) for seed in range(1, args.seeds + 1)]
        first = " ".join(str(f) for f, _ in rows)
        again = " ".join(str(h) for _, h in rows)
        print(f"{label:18} {size:5} B ({len(bc.code)} code), {bc.nexport:2} exports ({15 + 4 * bc.nexport} B packet)"
              f"  first {first:12} after the failures {again:14} ({time.time() - t0:.0f} s)", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
