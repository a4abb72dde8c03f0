"""Figure 7 (section V-C): cluster-to drives the "anti-leader" (the greatest id) to the leader
(the least id) through 40 standing SwarmBots; five paths, each path's efficiency (the shortest
possible path over the actual one), and how many of twenty runs converged."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from . import plots, setting
from .runner import Run

TITLE = "Figure 7: cluster-to drives the anti-leader to the leader"
CLAIM = "In twenty runs, the robot always converged to the source."
PROGRAM = "(mov (mux (elect-leader (- (id))) (cluster-to (elect-leader (id))) (tup 0 0)))"
VARIANTS = ("swarmbot", "loss", "noise", "failures", "emulated")
SEEDS, QUICK_SEEDS = 20, 3
PARAMS: dict[str, Any] = {"limit": 40.0, "fail_at": 2.0}  # seconds to reach contact; when failures fail
PATHS = 5  # drawn in the figure
TOUCH = 0.01  # m: "in contact" is within this of touching (a move stops within a step of it)


def points(quick: bool) -> list[dict[str, Any]]:
    return [{"limit": 25.0}] if quick else [{}]


def _live(alive: np.ndarray) -> tuple[int, int]:
    """The leader and the anti-leader of the live robots: the least id and the greatest."""
    ids = np.flatnonzero(alive)
    return int(ids[0]), int(ids[-1])


def run(run: Run) -> list[dict[str, Any]]:
    world = setting.world_40(run.seed, **run.overrides(run.params["fail_at"]))
    swarm = setting.swarm(PROGRAM, world, run.seed, run.backend)
    contact = 2 * world.radius
    start = np.array(swarm.positions, np.float64)
    path = [start[39].copy()]
    reached: float | None = None
    period = float(world.period)
    leader = anti = 0
    while swarm.time < run.params["limit"] - 1e-9:
        swarm.run(seconds=period) if run.backend == "native" else swarm.run(rounds=1)
        p = np.array(swarm.positions, np.float64)
        leader, anti = _live(np.asarray(swarm.alive, bool))
        path.append(p[anti].copy())
        if np.hypot(*(p[anti] - p[leader])) <= contact + TOUCH:
            reached = swarm.time
            break
    trail = np.array(path)
    length = float(np.hypot(*np.diff(trail, axis=0).T).sum())
    start_distance = float(np.hypot(*(start[anti] - start[leader])))
    shortest = max(start_distance - contact - TOUCH, 0.0)  # straight to where contact counts
    return [{"converged": reached is not None, "seconds": reached if reached is not None else float("nan"),
             "start_distance": start_distance, "shortest": shortest, "path_length": length,
             "efficiency": shortest / length if reached is not None and length > 0 else float("nan"),
             "leader": leader, "anti_leader": anti, "_path": trail, "_start": start}]


def summarise(rows: list[dict[str, Any]]) -> dict[str, Any]:
    by: dict[str, Any] = {}
    for variant in VARIANTS:
        rs = [r for r in rows if r["variant"] == variant]
        if not rs:
            continue
        eff = np.array([r["efficiency"] for r in rs if r["converged"]])
        secs = np.array([r["seconds"] for r in rs if r["converged"]])
        by[variant] = {"runs": len(rs), "converged": sum(r["converged"] for r in rs),
                       "efficiency_mean": float(eff.mean()) if eff.size else float("nan"),
                       "efficiency_min": float(eff.min()) if eff.size else float("nan"),
                       "efficiency_max": float(eff.max()) if eff.size else float("nan"),
                       "seconds_mean": float(secs.mean()) if secs.size else float("nan"),
                       "seconds_max": float(secs.max()) if secs.size else float("nan")}
    claims = [{"claim": CLAIM, "variant": v, "ours": f"{s['converged']} of {s['runs']} runs converged ({v})",
               "holds": s["converged"] == s["runs"]} for v, s in by.items()]
    return {"variants_summary": by, "claims": claims}


def plot(rows: list[dict[str, Any]], summary: dict[str, Any], path: Path) -> None:
    """Small multiples: each of the first PATHS swarmbot paths over its own seed's robots (each seed
    places them anew), and the efficiency of every run."""
    base = [r for r in rows if r["variant"] == "swarmbot"][:PATHS] or rows[:PATHS]
    cols = 3
    fig, axes = plots.figure(cols, -(-(len(base) + 1) // cols), width=3.8, height=3.9)
    for ax in axes[len(base) + 1:]:
        ax.axis("off")
    for k, (ax, r) in enumerate(zip(axes, base)):
        start, trail = r["_start"], r["_path"]
        plots.world(ax, setting.arena_40())
        ax.scatter(*start.T, s=10, color="lightgrey", edgecolor="grey", linewidth=0.4)
        ax.plot(*trail.T, linewidth=1.2, color=f"C{k}")
        ax.plot(*trail[0], "o", color=f"C{k}", markersize=4)
        ax.plot(*start[r["leader"]], "*", color="red", markersize=10)
        took = f"{r['seconds']:.1f} s, efficiency {r['efficiency']:.2f}" if r["converged"] else "did not converge"
        ax.set_title(f"{r['variant']}, seed {r['seed']}: {took}", fontsize=8)
    right = axes[len(base)]
    variants = [v for v in VARIANTS if any(r["variant"] == v for r in rows)]
    for k, v in enumerate(variants):
        rs = [r for r in rows if r["variant"] == v]
        eff = [r["efficiency"] if r["converged"] else 0.0 for r in rs]
        right.scatter(np.full(len(eff), k) + np.linspace(-0.25, 0.25, len(eff)), eff, s=14,
                      color=["tab:blue" if r["converged"] else "tab:red" for r in rs])
    right.set_xticks(range(len(variants)), [f"{v}\n{summary['variants_summary'][v]['converged']}/"
                                            f"{summary['variants_summary'][v]['runs']}" for v in variants], fontsize=7)
    right.set_ylim(0, 1.05)
    right.set_ylabel("path efficiency (shortest / actual)")
    right.set_title("efficiency per run; converged / runs\n(red: did not converge)", fontsize=8)
    plots.save(fig, path, TITLE + " (each path over its own seed's robots: o start, * leader)")


def record(path: Path, quick: bool) -> None:
    world = setting.world_40(0)
    setting.record(setting.swarm(PROGRAM, world, 0), path, seconds=10.0 if quick else 25.0)
