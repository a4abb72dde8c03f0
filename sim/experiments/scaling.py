"""Scaling: the same programs at 40, 1,000, 10,000 and 100,000 robots (one per m² at random, a
2 m range): the rounds until every robot's output stops changing and equals the ground truth, the
hop diameter of the neighbour graph beside them, the simulator's speed (robot-rounds per second,
one thread, one run) and its memory per robot.

Programs: distance-to from robot 0 (Dijkstra), gradcast from five sources chosen by the seed
(Dijkstra's owner), and elect-leader (the least id of each component), with the library's
default 5 s news timeout and with 60 s. Modes: "sync" (lockstep rounds, a perfect radio: exact
convergence rounds, compared with the hops of the shortest paths) and "async" (the SwarmBot
setting at a 2 m range: own clocks, 5% loss, 2 cm noise; converged once 99% of the robots are
within a tolerance of the truth, every robot for the leader, in every later round), the latter to
10,000 robots only (100,000 asynchronous robots run at under 1 M robot-rounds/s: minutes a
program). The runner's variants are the world's setting; here the mode is a point of the grid.
"""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from ..world import World
from . import gradcast as gc
from . import plots, setting
from .runner import Run
from .truth import Graph, bfs_hops, components, dijkstra, hop_diameter, neighbour_graph, second_nearest

TITLE = "Scaling: convergence rounds and the simulator's speed from 40 to 100,000 robots"
CLAIM = ("We tested program fragments on 40 to 10000 in simulation ... the resulting behaviors were robust and "
         "scalable.")
PROGRAMS = {"distance": "(distance-to (= (id) 0))", "gradcast": None,   # gradcast: its sources by the seed
            "leader": "(elect-leader (id))", "leader-60s": "(elect-leader (id) 60)"}
SIZES, QUICK_SIZES = (40, 1000, 10_000, 100_000), (40, 1000)
ASYNC_MAX = 10_000
# the runner crosses points with setting.VARIANTS: one variant here, the world's mode is a point
VARIANTS = ("swarmbot",)
SEEDS, QUICK_SEEDS = 3, 2
PARAMS: dict[str, Any] = {"robots": 1000, "program": "distance", "mode": "sync", "sources": 5}
RANGE = 2.0
# A run ends QUIET rounds after the outputs last changed (sync) or were last under ASYNC_RIGHT
# right (async), but not before twice (sync) or once (async) the longest shortest path's hops plus
# QUIET: a false leader can sit unchallenged for tens of rounds while nothing else changes
QUIET = 20
# async: the fraction of robots right that counts as converged; a leader is one robot, so all
ASYNC_RIGHT = {"distance": 0.99, "gradcast": 0.99, "leader": 1.0, "leader-60s": 1.0}
# async distance tolerance: a quarter of the range plus 2% (noise biases min-hood low by ~0.6%;
# a neighbour dropping out for a round sends a robot along its second-best path for that round)
TOL_ABS, TOL_REL = 0.25 * RANGE, 0.02
SPEED_ROBOT_ROUNDS = 5e6   # the timed block after convergence


def points(quick: bool) -> list[dict[str, Any]]:
    return [{"robots": n, "program": p, "mode": m} for n in (QUICK_SIZES if quick else SIZES) for p in PROGRAMS
            for m in ("sync", "async") if m == "sync" or n <= ASYNC_MAX]


def source(program: str, srcs: np.ndarray) -> str:
    if program == "gradcast":
        return f"(gradcast {gc.source_expr(srcs)} (id))"
    return PROGRAMS[program]


def truth(program: str, g: Graph, srcs: np.ndarray) -> dict[str, Any]:
    """The program's right answer per robot, which robots count, and the hops that bound the
    convergence: the sources' hop eccentricity (the last robot's hops from its nearest source)
    and the hops of the longest shortest path (lockstep Bellman-Ford settles in that many)."""
    if program == "distance":
        p = dijkstra(g, [0])
        return {"value": p.dist, "count": np.isfinite(p.dist), "ecc": int(bfs_hops(g, [0]).max()),
                "depth": int(p.hops.max()), "sources": 1}
    if program == "gradcast":
        p = dijkstra(g, srcs)
        reach = np.isfinite(p.dist)
        return {"value": p.owner.astype(np.float64), "count": reach, "ecc": int(bfs_hops(g, srcs)[reach].max()),
                "depth": int(p.hops[reach].max()), "sources": len(srcs),
                "t": {"owner": p.owner, "dist": p.dist, "hops": p.hops, "second": second_nearest(g, srcs, p.owner)}}
    comp = components(g)
    leaders = np.unique(comp)
    ecc = int(bfs_hops(g, leaders).max())   # the least id's news settles the election: no other path
    return {"value": (comp == np.arange(g.n)).astype(np.float64), "count": np.ones(g.n, bool),
            "ecc": ecc, "depth": ecc, "sources": len(leaders)}


def right(program: str, mode: str, out: np.ndarray, t: dict[str, Any], noise: float) -> np.ndarray:
    """Which counted robots hold the right answer (async: within tolerance; gradcast: the robots
    whose nearest source wins by a clear margin under this noise, as in the gradcast experiment)."""
    v = t["value"]
    c = t["count"]
    if program == "gradcast" and mode == "async":
        _, _, clear = gc.margins(t["t"], noise)
        return out[clear] == v[clear]
    if program == "distance":
        o = out[c].astype(np.float64)
        if mode == "sync":
            return np.isclose(o, v[c], rtol=2e-5, atol=1e-5)
        return np.abs(o - v[c]) <= TOL_ABS + TOL_REL * v[c]
    return out[c] == v[c]


def run(run: Run) -> list[dict[str, Any]]:
    n, seed, program, mode = int(run.params["robots"]), run.seed, run.params["program"], run.params["mode"]
    pos = setting.scattered(n, seed)
    srcs = gc.sources(n, int(run.params["sources"]), seed)
    world = World(layout=pos, **{**setting.SWARMBOT, "comm_range": RANGE, "sync": mode == "sync", "threads": 1,
                                 **run.overrides()})
    clock = time.perf_counter()
    g = neighbour_graph(pos, world.comm_range)
    t = truth(program, g, srcs)
    diameter = hop_diameter(g)
    truth_seconds = time.perf_counter() - clock
    swarm = setting.swarm(source(program, srcs), world, seed)
    noise = 0.0 if mode == "sync" else float(world.noise)
    least = (2 if mode == "sync" else 1) * t["depth"] + QUIET
    cap = max(3 * diameter + 50, least + QUIET)
    enough = ASYNC_RIGHT[program]
    count = t["count"]
    prev = swarm.outputs[:, 0].copy()
    last_change = np.zeros(n, np.int64)
    fractions: list[float] = []
    quiet = 0
    clock = time.perf_counter()
    while swarm.round < cap and (quiet < QUIET or swarm.round < least):
        swarm.run(rounds=1)
        k = swarm.round
        out = swarm.outputs[:, 0]
        if mode == "sync":
            changed = (out != prev) & ~(np.isnan(out) & np.isnan(prev))
            last_change[changed] = k
            prev = out.copy()
            quiet = quiet + 1 if not changed[count].any() else 0
        else:
            ok = right(program, mode, out, t, noise)
            fractions.append(float(ok.mean()) if ok.size else 1.0)
            quiet = quiet + 1 if fractions[-1] >= enough else 0
    loop_seconds = time.perf_counter() - clock
    ok = right(program, mode, swarm.outputs[:, 0], t, noise)
    row: dict[str, Any] = {"robots_counted": int(count.sum()), "hop_diameter": diameter, "hop_ecc": t["ecc"],
                           "path_hops": t["depth"], "sources_truth": t["sources"], "rounds_run": int(swarm.round),
                           "right_end": float(ok.mean()) if ok.size else 1.0, "wrong_end": int((~ok).sum()),
                           "truth_seconds": truth_seconds, "loop_seconds": loop_seconds}
    if program.startswith("leader"):
        row["leaders"] = int(np.count_nonzero(swarm.outputs[:, 0]))
    if mode == "sync":
        # converged: quiet for QUIET rounds with every counted robot right; the round is the last change
        conv = quiet >= QUIET and bool(ok.all())
        row.update(converged=conv, rounds=int(last_change[count].max()) if conv else float("nan"))
    else:
        f = np.array(fractions)
        bad = np.flatnonzero(f < enough)
        conv = quiet >= QUIET
        first = int(bad[-1]) + 2 if len(bad) else 1   # rounds are 1-based: fractions[i] is round i + 1
        all_bad = np.flatnonzero(f < 1.0)
        row.update(converged=conv, rounds=first if conv else float("nan"),
                   rounds_all=(int(all_bad[-1]) + 2 if len(all_bad) else 1) if conv and f[-1] == 1.0 else float("nan"),
                   right_after=float(f[first - 1:].mean()) if conv else float("nan"))
    # the simulator's speed: a block of rounds in one call, after the run (nothing read between)
    block = max(10, math.ceil(SPEED_ROBOT_ROUNDS / n / (10 if run.quick else 1)))
    clock = time.perf_counter()
    swarm.run(rounds=block)
    sim = time.perf_counter() - clock
    mem = swarm.memory_breakdown()
    row.update(speed_rounds=block, speed_seconds=sim, robot_rounds_per_s=n * block / sim,
               bytes_per_robot=mem["total"], vm_bytes=mem["vm"], radio_bytes=mem["radio"],
               neighbour_bytes=mem["neighbours"], degree_mean=len(g.nbr) / n)
    return [row]


def summarise(rows: list[dict[str, Any]]) -> dict[str, Any]:
    by: dict[str, Any] = {}
    claims = []
    for mode in ("sync", "async"):
        for program in PROGRAMS:
            for n in sorted({r["robots"] for r in rows}):
                rs = [r for r in rows if r["mode"] == mode and r["program"] == program and r["robots"] == n]
                if not rs:
                    continue
                conv = [r for r in rs if r["converged"]]

                def mean(k: str, rs: list[dict[str, Any]] = rs) -> float:
                    v = [r[k] for r in rs if k in r and not (isinstance(r[k], float) and math.isnan(r[k]))]
                    return float(np.mean(v)) if v else float("nan")

                s = {"runs": len(rs), "converged": len(conv), "rounds_mean": mean("rounds"),
                     "rounds_max": max((r["rounds"] for r in conv), default=float("nan")),
                     "hop_diameter_mean": mean("hop_diameter"), "hop_ecc_mean": mean("hop_ecc"),
                     "path_hops_mean": mean("path_hops"), "right_end_min": min(r["right_end"] for r in rs),
                     "robot_rounds_per_s": mean("robot_rounds_per_s"), "bytes_per_robot": mean("bytes_per_robot"),
                     "vm_bytes": mean("vm_bytes"), "degree_mean": mean("degree_mean")}
                if mode == "sync" and conv:
                    # lockstep: no later than the longest shortest path's hops + 1, and a value
                    # travels a hop a round, so no sooner than the sources' eccentricity (but a
                    # robot stops thinking itself the leader once it hears any lesser id)
                    low = 0 if program.startswith("leader") else 1
                    s["within_hops"] = all(low * r["hop_ecc"] <= r["rounds"] <= r["path_hops"] + 1 for r in conv)
                if program.startswith("leader"):
                    s["leaders_max"] = max(r["leaders"] for r in rs)
                    s["components_max"] = max(r["sources_truth"] for r in rs)
                if mode == "async":
                    s["right_after_mean"] = mean("right_after")
                key = f"{mode} {program} n={n}"
                by[key] = s
                holds = s["converged"] == s["runs"] and s.get("within_hops", True)
                how = (f"{s['rounds_mean']:.1f} rounds (hop eccentricity {s['hop_ecc_mean']:.1f}, path hops "
                       f"{s['path_hops_mean']:.1f}, diameter {s['hop_diameter_mean']:.1f})" if conv else "never")
                extra = (f"; {s['leaders_max']} leaders for {s['components_max']} components at most"
                         if program.startswith("leader") else "")
                claims.append({"claim": CLAIM, "variant": key, "holds": holds, "ours": (
                    f"{s['converged']} of {s['runs']} runs converged, {how}{extra}; "
                    f"{s['robot_rounds_per_s'] / 1e6:.2f} M robot-rounds/s, {s['bytes_per_robot']:.0f} B per robot")})
    return {"variants_summary": by, "claims": claims}


STYLE = {"distance": "tab:blue", "gradcast": "tab:green", "leader": "tab:red", "leader-60s": "tab:purple"}


def plot(rows: list[dict[str, Any]], summary: dict[str, Any], path: Path) -> None:
    fig, (conv_ax, speed_ax) = plots.figure(2, width=6.0)
    sizes = sorted({r["robots"] for r in rows})
    by = summary["variants_summary"]
    for mode, marker, dash in (("sync", "o", "-"), ("async", "s", "--")):
        for program, colour in STYLE.items():
            got = [(n, by[k]) for n in sizes if (k := f"{mode} {program} n={n}") in by]
            if not got:
                continue
            ns = [n for n, s in got]
            conv_ax.plot(ns, [s["rounds_mean"] for _, s in got], dash, marker=marker, color=colour, markersize=4,
                         label=f"{program}, {mode}")
            never = [n for n, s in got if s["converged"] < s["runs"]]
            if never:
                conv_ax.scatter(never, [1.0] * len(never), marker="x", color=colour, s=50, zorder=3)
            speed_ax.plot(ns, [s["robot_rounds_per_s"] for _, s in got], dash, marker=marker, color=colour,
                          markersize=4, label=f"{program}, {mode}")
    diam = [np.mean([r["hop_diameter"] for r in rows if r["robots"] == n]) for n in sizes]
    conv_ax.plot(sizes, diam, ":", color="black", marker="^", markersize=5, label="hop diameter")
    for ax in (conv_ax, speed_ax):
        ax.set_xscale("log")
        ax.set_xlabel("robots")
        ax.grid(True, which="major", linewidth=0.3)
    conv_ax.set_yscale("log")
    conv_ax.set_ylabel("rounds to converge (mean over seeds)")
    conv_ax.set_title("convergence (x at 1: some run never converged)", fontsize=9)
    conv_ax.legend(fontsize=6, ncol=2)
    speed_ax.set_yscale("log")
    speed_ax.set_ylabel("robot-rounds per second (one thread)")
    speed_ax.set_title("the simulator's speed (a single timed run each)", fontsize=9)
    speed_ax.legend(fontsize=6, ncol=2)
    plots.save(fig, path, TITLE)


def record(path: Path, quick: bool) -> None:
    n = 1000
    world = World(layout=setting.scattered(n, 0), **{**setting.SWARMBOT, "comm_range": RANGE})
    setting.record(setting.swarm(PROGRAMS["distance"], world, 0), path, seconds=5.0 if quick else 10.0)
