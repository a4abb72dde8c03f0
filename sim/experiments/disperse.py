"""Section III-B: disperse, "virtual springs between points with a resting length of d ... This
eventually results a uniform dispersion". SwarmBots packed in a disk (4 robots per m², the
setting's 1 m range) run (mov (disperse)), the library's rest length 0.9 of the range, and
beside it springs of half the range, the library's former default (docs/language.md section 14):
the spread (RMS distance from the centroid), the nearest-neighbour distances (mean, coefficient
of variation: uniformity, min) and the components at the comm range, over time. The figure: the
start and the end of one swarm, spread and nearest-neighbour CV over time.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from .. import layouts
from ..world import World
from . import plots, setting
from .runner import Run
from .truth import components, nearest, neighbour_graph

TITLE = "Section III-B: disperse spreads a packed swarm into a uniform lattice"
CLAIM = "Regions can be dispersed by creating virtual springs ... This eventually results a uniform dispersion."
VARIANTS = ("swarmbot", "loss", "noise", "failures")
SEEDS, QUICK_SEEDS = 10, 2
# rest: the spring's rest length over the comm range (0.9: the library's default, (disperse));
# density: robots per m² at the start; every: seconds between samples
PARAMS: dict[str, Any] = {"robots": 40, "rest": 0.9, "seconds": 90.0, "density": 4.0, "fail_at": 20.0,
                          "every": 2.0}
DEFAULT_REST = 0.9
# what "spreads, connected and uniform" means at the end: the spread grown by SPREAD_MIN (a hex
# lattice 0.87 ranges apart from 4 robots per m² is x1.6-1.7 at the 1 m range), nearest neighbours
# at least NN_MIN ranges apart on average and alike (CV, tests/test_behaviours.py's bound), one
# component at the comm range
SPREAD_MIN, NN_MIN, CV_MAX = 1.3, 0.75, 0.08
CONTRACTED = 0.8   # the other rest lengths: nearest neighbours at the end over those at the start


def points(quick: bool) -> list[dict[str, Any]]:
    # 200 robots take minutes to settle (the middle moves last); quick leaves out their contraction
    if quick:
        return [{"robots": 40, "rest": 0.9, "seconds": 60.0}, {"robots": 40, "rest": 0.5, "seconds": 60.0},
                {"robots": 200, "rest": 0.9, "seconds": 120.0}]
    return [{"robots": 40, "rest": 0.9}, {"robots": 40, "rest": 0.5},
            {"robots": 200, "rest": 0.9, "seconds": 240.0}, {"robots": 200, "rest": 0.5, "seconds": 240.0}]


def program(rest: float) -> str:
    if math.isclose(rest, DEFAULT_REST):
        return "(mov (disperse))"
    return f"(mov (disperse (* {rest:g} (comm-range))))"


def packed(n: int, density: float, seed: int, clearance: float) -> np.ndarray:
    """n robots uniform in a disk at `density` robots per m², centred on the origin, no two centres
    closer than `clearance` (drawn again where they are)."""
    rng = np.random.default_rng(seed)
    rad = math.sqrt(n / density / math.pi)

    def draw(k: int) -> np.ndarray:
        a, r = rng.uniform(0, 2 * math.pi, k), rad * np.sqrt(rng.uniform(0, 1, k))
        return np.c_[r * np.cos(a), r * np.sin(a)]

    pos = draw(n)
    for _ in range(1000):
        todo = np.flatnonzero(layouts.crowded(pos, clearance))
        if not len(todo):
            return pos
        pos[todo] = draw(len(todo))
    raise ValueError(f"no room for {n} robots {clearance} m apart at {density} per m²")


def spread(p: np.ndarray) -> float:
    """The root mean square distance from the centroid."""
    return float(np.sqrt(((p - p.mean(axis=0)) ** 2).sum(axis=1).mean()))


def measure(pos: np.ndarray, alive: np.ndarray, r: float) -> dict[str, Any]:
    """The live robots' spread, nearest neighbours among them and components at range r; the
    closest pair of all robots (the failed are disks too)."""
    every = np.asarray(pos, np.float64)
    p = every[alive]
    nn = nearest(p)
    return {"spread": spread(p), "nn_mean": float(nn.mean()), "nn_over_range": float(nn.mean() / r),
            "nn_cv": float(nn.std() / nn.mean()), "nn_min": float(nn.min()),
            "components": len(np.unique(components(neighbour_graph(p, r)))), "gap_min": float(nearest(every).min())}


def run(run: Run) -> list[dict[str, Any]]:
    n, seed, rest = int(run.params["robots"]), run.seed, float(run.params["rest"])
    pos = packed(n, float(run.params["density"]), seed, 2 * setting.SWARMBOT["radius"])
    world = World(layout=pos, **{**setting.SWARMBOT, **run.overrides(run.params["fail_at"])})
    swarm = setting.swarm(program(rest), world, seed)
    r = float(world.comm_range)
    start = np.array(swarm.positions, np.float64)
    s0, nn0 = spread(start), float(nearest(start).mean())
    rows = []
    every, limit = float(run.params["every"]), float(run.params["seconds"])
    while True:
        alive = np.asarray(swarm.alive, bool)
        m = measure(swarm.positions, alive, r)
        rows.append({"t": round(swarm.time, 6), "alive": int(alive.sum()), **m, "spread_ratio": m["spread"] / s0,
                     "nn_ratio": m["nn_mean"] / nn0, "final": False})
        if swarm.time >= limit - 1e-9:
            break
        swarm.run(seconds=min(every, limit - swarm.time))
    rows[-1].update(final=True, _start=start, _end=np.array(swarm.positions, np.float64), _alive=alive)
    return rows


def summarise(rows: list[dict[str, Any]]) -> dict[str, Any]:
    by: dict[str, Any] = {}
    claims = []
    for rest in sorted({r["rest"] for r in rows}, reverse=True):
        for n in sorted({r["robots"] for r in rows}):
            for variant in VARIANTS:
                rs = [r for r in rows if r["final"] and r["variant"] == variant and r["robots"] == n
                      and r["rest"] == rest]
                if not rs:
                    continue
                key = f"{variant} n={n} rest={rest:g}"
                s = {"runs": len(rs), "robots": n, "rest": rest, "variant": variant, "seconds": rs[0]["t"],
                     **{k: setting.stats(r[k] for r in rs) for k in ("spread_ratio", "spread", "nn_ratio", "nn_mean",
                                                                     "nn_over_range", "nn_cv", "nn_min", "components",
                                                                     "gap_min", "alive")},
                     "connected_runs": sum(r["components"] == 1 for r in rs)}
                by[key] = s
                if math.isclose(rest, DEFAULT_REST):
                    ok = [r["spread_ratio"] > SPREAD_MIN and r["nn_over_range"] > NN_MIN and r["nn_cv"] < CV_MAX
                          and r["components"] == 1 for r in rs]
                    claims.append({"claim": CLAIM, "variant": key, "holds": all(ok), "ours": (
                        f"{sum(ok)} of {len(rs)} runs spread (x{s['spread_ratio']['min']:.2f}-"
                        f"{s['spread_ratio']['max']:.2f}), connected and uniform (nearest neighbours "
                        f"{s['nn_over_range']['mean']:.3f} ranges, CV {s['nn_cv']['mean']:.3f}, max "
                        f"{s['nn_cv']['max']:.3f}) after {s['seconds']:g} s")})
                else:
                    # contracted: the robots end closer together than they started, packed as they
                    # were (200 robots shatter into touching clumps, so the spread need not shrink)
                    shrank = [r["nn_ratio"] < CONTRACTED for r in rs]
                    claims.append({"claim": f"springs of rest length {rest:g} x range contract a packed swarm "
                                            f"(docs/language.md section 14)", "variant": key, "holds": all(shrank),
                                   "ours": f"{sum(shrank)} of {len(rs)} runs contracted (nearest neighbours x"
                                           f"{s['nn_ratio']['min']:.2f}-{s['nn_ratio']['max']:.2f}, "
                                           f"{s['nn_mean']['mean']:.2f} m: touching; spread x"
                                           f"{s['spread_ratio']['min']:.2f}-{s['spread_ratio']['max']:.2f}; "
                                           f"{s['components']['min']:g}-{s['components']['max']:g} components)"})
    return {"variants_summary": by, "claims": claims}


COLOURS = {"swarmbot": "tab:blue", "loss": "tab:orange", "noise": "tab:green", "failures": "tab:red"}


def _series(rows: list[dict[str, Any]], variant: str, n: int, rest: float, key: str) -> tuple[np.ndarray, np.ndarray]:
    """The mean over seeds of `key` at each sample time."""
    rs = [r for r in rows if r["variant"] == variant and r["robots"] == n and r["rest"] == rest]
    ts = np.array(sorted({r["t"] for r in rs}))
    return ts, np.array([np.mean([r[key] for r in rs if r["t"] == t]) for t in ts])


def plot(rows: list[dict[str, Any]], summary: dict[str, Any], path: Path) -> None:
    fig, (pos_ax, spread_ax, cv_ax) = plots.figure(3)
    sizes = sorted({r["robots"] for r in rows})
    n = max(sizes)
    ends = [r for r in rows if r["final"] and r["variant"] == "swarmbot" and r["robots"] == n]
    seed = min((r["seed"] for r in ends), default=0)
    shown = {r["rest"]: r for r in ends if r["seed"] == seed}
    if DEFAULT_REST in shown:
        r = shown[DEFAULT_REST]
        pos_ax.scatter(*r["_start"].T, s=5, color="grey", label="start")
        pos_ax.scatter(*r["_end"].T, s=8, color="tab:blue", label=f"end, rest {DEFAULT_REST} x range")
    for rest, r in shown.items():
        if not math.isclose(rest, DEFAULT_REST):
            pos_ax.scatter(*r["_end"].T, s=8, color="black", marker="+", label=f"end, rest {rest:g} x range")
    plots.world(pos_ax)
    pos_ax.set_title(f"{n} robots (swarmbot, seed {seed}); 1 m range", fontsize=9)
    pos_ax.legend(fontsize=7, loc="upper right")
    rests = sorted({r["rest"] for r in rows}, reverse=True)
    for ax, key, label in ((spread_ax, "spread", "spread: RMS distance from the centroid (m)"),
                           (cv_ax, "nn_cv", "nearest-neighbour distance CV (std / mean)")):
        for variant in VARIANTS:
            for size, style in zip(sizes, ("--", "-")):
                for rest in rests:
                    if not math.isclose(rest, DEFAULT_REST) and variant != "swarmbot":
                        continue
                    t, v = _series(rows, variant, size, rest, key)
                    if not len(t):
                        continue
                    default = math.isclose(rest, DEFAULT_REST)
                    ax.plot(t, v, style, color=COLOURS[variant] if default else "black", linewidth=1.1,
                            label=f"{variant}{' (survivors)' if variant == 'failures' else ''}, {size} robots"
                            + ("" if default else f", rest {rest:g}"))
        ax.set_xlabel("time (s)")
        ax.set_ylabel(label, fontsize=8)
    cv_ax.axhline(CV_MAX, color="grey", linewidth=0.6, linestyle=":")
    cv_ax.set_ylim(0, 0.4)
    spread_ax.set_title("mean over seeds; black: rest half the range", fontsize=9)
    cv_ax.set_title(f"uniformity (dotted: {CV_MAX})", fontsize=9)
    spread_ax.legend(fontsize=6, ncol=2)
    plots.save(fig, path, TITLE)


def record(path: Path, quick: bool) -> None:
    pos = packed(200, PARAMS["density"], 0, 2 * setting.SWARMBOT["radius"])
    world = World(layout=pos, **setting.SWARMBOT)
    setting.record(setting.swarm(program(DEFAULT_REST), world, 0), path, seconds=30.0 if quick else 120.0,
                   every=1 if quick else 5)
