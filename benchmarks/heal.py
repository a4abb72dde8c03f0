"""Self-healing, measured: rounds to first converge and to heal after a source (or the leader)
fails, for the library's distance-to and elect-leader against the paper's text, on 1,000 robots.

The swarm of Protoswarm issue 16: 1,000 robots at random, ten per m² (a 10 m square), a 1 m
range, robots 0 and 1 moved to opposite corners. distance-to: (distance-to (< (id) 2)), then
robot 0 fails and every robot must settle on its distance to robot 1. elect-leader:
(distance-to (elect-leader (id))), then robot 0, the leader, fails and robot 1 (the least
surviving id, in the far corner) must be elected and every distance settled on it. The paper's
texts are paper-distance-to and the elect-leader the library had before (news aged by nbr-lag,
dropped after 5 s), given here as user definitions.

Settings: lockstep (sync, a perfect radio) and the SwarmBot setting (sim/experiments/setting.py:
own clocks with 10% jitter and 1% drift, 5% loss, 2 cm noise; robots standing, 13 cm disks that do
not overlap). The truth is Dijkstra over the neighbour graph of the live robots
(sim/experiments/truth.py). A round is right when every live robot is within 5% of its true
distance (SwarmBot setting: 5% plus 0.05 comm ranges, for the noise) and elect-leader's leaders
are exactly the least ids of the components; converged at the first right round from which the
next SETTLE rounds are all right too (noise makes a robot stray for a round now and then; the
paper's text does the same). No thresholds: it measures.

    python benchmarks/heal.py [--seeds 3] [--robots 1000] [--settings sync,swarmbot] [--fraction 1]
                              [--programs distance-to,paper-distance-to,elect-leader,old elect-leader]
"""

from __future__ import annotations

import argparse
import time
from typing import Any

import numpy as np

import protoswarm
from protoswarm.sim.experiments import setting
from protoswarm.sim.experiments.truth import components, dijkstra, neighbour_graph
from protoswarm.sim.world import World

DENSITY = 10.0   # robots per m²
RANGE = 1.0
SETTLE = 10      # right rounds in a row that count as converged
FAIL_AT = 60     # rounds before robot 0 fails (every program has converged by then)
AFTER = 160      # rounds run after the failure
REL, ABS_NOISY = 0.05, 0.05

OLD_ELECT = """(def old-elect-leader (id (timeout 5))
  (= (1st (rep best (tup id 0)
            (let ((heard (min-hood (let* ((b (nbr best)) (age (+ (2nd b) (nbr-lag))))
                                     (tup (mux (< age timeout) (1st b) (inf)) age)))))
              (mux (< (1st heard) id) heard (tup id 0)))))
     id))
"""
PROGRAMS = {
    "distance-to": ("(distance-to (< (id) 2))", "distance"),
    "paper-distance-to": ("(paper-distance-to (< (id) 2))", "distance"),
    "elect-leader": ("(tup (distance-to (elect-leader (id))) (elect-leader (id)))", "leader"),
    "old elect-leader": (OLD_ELECT + "(tup (paper-distance-to (old-elect-leader (id))) (old-elect-leader (id)))",
                         "leader"),
}


def layout(n: int, seed: int) -> np.ndarray:
    side = (n / DENSITY) ** 0.5
    r = setting.SWARMBOT["radius"]
    pos = protoswarm.layouts.random(n, seed=seed, arena=(0, 0, side, side), margin=r, clearance=2 * r)
    pos[0], pos[1] = (2 * r, 2 * r), (side - 2 * r, side - 2 * r)
    return pos


def world(pos: np.ndarray, name: str) -> World:
    if name == "sync":
        return World(layout=pos, sync=True, comm_range=RANGE, period=0.1, max_speed=0.0)
    return World(layout=pos, **{**setting.SWARMBOT, "comm_range": RANGE, "max_speed": 0.0})


def truth(pos: np.ndarray, kind: str, alive: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each live robot's true distance and whether it is a leader (the least id of its component)."""
    g = neighbour_graph(pos, RANGE, alive)
    if kind == "distance":
        return dijkstra(g, np.flatnonzero(alive & (np.arange(len(pos)) < 2))).dist.astype(np.float64), alive
    comp = components(g)
    leaders = alive & (comp == np.arange(len(pos)))
    return dijkstra(g, np.flatnonzero(leaders)).dist.astype(np.float64), leaders


def right(out: np.ndarray, kind: str, want: tuple[np.ndarray, np.ndarray], alive: np.ndarray, noisy: bool,
          fraction: float) -> bool:
    """Whether `fraction` of the live robots hold their true distance (and, for elect-leader, the
    leaders are exactly the least ids of the components)."""
    dist, leaders = want
    got = out[:, 0].astype(np.float64)
    ok = np.isfinite(dist) & alive
    tol = REL * dist[ok] + (ABS_NOISY * RANGE if noisy else 0.0)
    if np.mean(np.abs(got[ok] - dist[ok]) <= tol) < fraction:
        return False
    return kind != "leader" or bool(np.array_equal(out[alive, 1] != 0, leaders[alive]))


def settled(marks: list[bool]) -> int | None:
    """The first round (1-based) that is right with the SETTLE rounds after it."""
    for i in range(len(marks) - SETTLE):
        if all(marks[i:i + SETTLE + 1]):
            return i + 1
    return None


def measure(program: str, kind: str, pos: np.ndarray, name: str, seed: int, fraction: float) -> tuple[Any, Any]:
    s = protoswarm.Swarm(protoswarm.compile(program), world(pos, name), seed=seed)
    alive = np.ones(len(pos), bool)
    before = truth(pos, kind, alive)
    alive[0] = False
    after = truth(pos, kind, alive)
    marks_before, marks_after = [], []
    for r in range(FAIL_AT + AFTER):
        if r == FAIL_AT:
            s.fail(0)
        s.run(1)
        if r < FAIL_AT:
            marks_before.append(right(s.outputs, kind, before, np.ones(len(pos), bool), name != "sync", fraction))
        else:
            marks_after.append(right(s.outputs, kind, after, alive, name != "sync", fraction))
    return settled(marks_before), settled(marks_after)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--robots", type=int, default=1000)
    ap.add_argument("--settings", default="sync,swarmbot")
    ap.add_argument("--fraction", type=float, default=1.0, help="of the robots that must be right (default all)")
    ap.add_argument("--programs", default=",".join(PROGRAMS))
    args = ap.parse_args()
    print(f"{args.robots} robots, {DENSITY:g} per m², range {RANGE:g} m; robot 0 fails after {FAIL_AT} rounds;"
          f" rounds to converge / to heal (None: not within {AFTER} rounds), seeds 1..{args.seeds},"
          f" {args.fraction:.0%} of the robots right")
    for name in args.settings.split(","):
        for label in args.programs.split(","):
            program, kind = PROGRAMS[label]
            t0 = time.time()
            rows = [measure(program, kind, layout(args.robots, seed), name, seed, args.fraction)
                    for seed in range(1, args.seeds + 1)]
            first = " ".join(str(f) for f, _ in rows)
            heal = " ".join(str(h) for _, h in rows)
            print(f"{name:9} {label:18} first {first:14} heal {heal:18} ({time.time() - t0:.0f} s)", flush=True)


if __name__ == "__main__":
    main()
