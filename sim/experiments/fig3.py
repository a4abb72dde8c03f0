"""Figure 3 (section III-B): the vector fields of `(cluster-to (is-light))` (left: towards the lit
region) and `(contour-field (distance-to (is-light)) 0.5)` (right: orbit 0.5 m around it) on 500
standing robots around a lit disk, each robot's output turned from its own frame into the world's
by its heading. Against the geometry: the fraction of robots whose cluster-to arrow points towards
the disk; where contour-field's arrow pushes out (inside the 0.5 m contour of distance-to), pulls
in (outside) and runs along the contour (near it). And the claim itself, on robots that follow
contour-field with mov: where they are after a minute, and whether they circle."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from ..world import World
from . import plots, setting
from .runner import Run
from .truth import dijkstra, neighbour_graph

TITLE = "Figure 3: cluster-to and contour-field vector fields on 500 robots"
CLAIM = ("\"The left picture of Figure 3 shows the vector field produced by (cluster-to (is-light)) where the "
         "vectors points towards lit regions.\"")
CLAIM_CONTOUR = ("\"(contour-field (distance-to (is-light)) 0.5) produces a vector field causing points to orbit at "
                 "0.5 meter around the lit region.\"")
LEVEL = 0.5
CLUSTER = "(cluster-to (is-light))"
CONTOUR = f"(contour-field (distance-to (is-light)) {LEVEL})"
FIELDS = {"cluster-to": CLUSTER, "contour-field": CONTOUR, "orbit": f"(mov {CONTOUR})"}
VARIANTS = ("swarmbot", "loss", "noise", "failures")
SEEDS, QUICK_SEEDS = 10, 2
# robots; seconds the standing fields run (distance-to crosses the 12 m square in about 1.5 s);
# seconds the moving robots follow contour-field (from 7 m away at 0.3 m/s, most of it across
# the field); when the failures variant fails a fifth of the robots
PARAMS: dict[str, Any] = {"robots": 500, "seconds": 5.0, "orbit_seconds": 60.0, "fail_at": 2.0}
DISK = 1.5   # the lit disk's radius, m, in the middle of the square
DENSITY = setting.DENSITY_40  # robots per m²: the 40-robot world's, as the paper's SwarmBots stood


def square(n: int) -> tuple[float, float, float, float]:
    """The square n robots fill at DENSITY."""
    return setting.square(n, DENSITY)
NEAR = 0.25  # "near the contour": distance-to within this of LEVEL; beyond it, inside or outside
TAIL = 20.0  # seconds at the end of the moving run over which circling is measured
TOWARDS = 0.95      # cluster-to holds where at least this fraction points towards the light in every run
ORBIT_SLACK = 0.15  # contour-field holds where the moving robots' median distance from the edge is LEVEL +- this
CIRCLING = 0.9      # ... and at least this fraction circles


def points(quick: bool) -> list[dict[str, Any]]:
    return [{"orbit_seconds": 40.0}] if quick else [{}]  # 40 s: most have reached the contour


def light(n: int) -> tuple[str, float, float, float]:
    side = square(n)[2]
    return ("disk", side / 2, side / 2, DISK)


def world_frame(swarm: Any) -> np.ndarray:
    """Each robot's output, a vector in its own frame, turned into the world's by its heading."""
    o = np.asarray(swarm.outputs, np.float64)
    h = np.asarray(swarm.heading, np.float64)
    return np.stack([np.cos(h) * o[:, 0] - np.sin(h) * o[:, 1], np.sin(h) * o[:, 0] + np.cos(h) * o[:, 1]], axis=1)


def _unit(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    n = np.hypot(v[:, 0], v[:, 1])
    return v / np.where(n > 0, n, 1.0)[:, None], n


def _frac(mask: np.ndarray) -> float:
    return float(mask.mean()) if mask.size else math.nan


def _mean(x: np.ndarray) -> float:
    return float(x.mean()) if x.size else math.nan


def _angles(swarm: Any, seconds: float, centre: np.ndarray) -> np.ndarray:
    """Run `swarm` for `seconds`, each robot's bearing from `centre` every second."""
    out: list[np.ndarray] = []

    def look(s: Any) -> None:
        rel = np.asarray(s.positions, np.float64) - centre
        out.append(np.arctan2(rel[:, 1], rel[:, 0]))

    swarm.run(seconds=seconds, every=1.0, callback=look)
    return np.unwrap(np.array(out), axis=0)


def _cluster(v: np.ndarray, length: np.ndarray, radial: np.ndarray, m: np.ndarray) -> dict[str, Any]:
    cos = -(v * radial).sum(axis=1)[m]  # towards the disk
    return {"measured": int(m.sum()), "towards": _frac(cos > 0), "cos_mean": _mean(cos),
            "cos_median": float(np.median(cos)) if cos.size else math.nan, "zero": int((length[m] == 0).sum())}


def _contour(v: np.ndarray, radial: np.ndarray, d: np.ndarray, m: np.ndarray) -> dict[str, Any]:
    cos = (v * radial).sum(axis=1)
    tangent = v[:, 0] * -radial[:, 1] + v[:, 1] * radial[:, 0]  # along outward turned by +pi/2: anticlockwise
    inside, outside = m & (d < LEVEL - NEAR), m & (d > LEVEL + NEAR)
    near = m & (np.abs(d - LEVEL) <= NEAR)
    return {"measured": int(m.sum()), "inside": int(inside.sum()), "outside": int(outside.sum()),
            "near": int(near.sum()), "out_inside": _frac(cos[inside] > 0), "in_outside": _frac(cos[outside] < 0),
            "radial_inside": _mean(cos[inside]), "radial_outside": _mean(cos[outside]),
            "radial_near": _mean(cos[near]), "tangent_near": _mean(np.abs(tangent[near])),
            "anticlockwise_near": _frac(tangent[near] > 0)}


def _orbit(start: np.ndarray, r: np.ndarray, turn: np.ndarray, m: np.ndarray, radius: float) -> dict[str, Any]:
    e0, e = np.hypot(*start.T) - DISK, r - DISK
    m = m & (e0 > 0)  # the robots that started unlit (and hear the light now)
    swept = (turn[-1] - turn[max(0, len(turn) - 1 - round(TAIL))])[m]  # turn: one row a second
    # the narrowest band about the contour these robots fit in, packed hexagonally: a quarter of
    # its width is the least mean |e - LEVEL| any arrangement of them could reach
    band = m.sum() * math.sqrt(3) / 2 * (2 * radius) ** 2 / (2 * math.pi * (DISK + LEVEL))
    return {"measured": int(m.sum()), "start_off": _mean(np.abs(e0[m] - LEVEL)),
            "edge_median": float(np.median(e[m])) if m.any() else math.nan, "edge_mean": _mean(e[m]),
            "off_mean": _mean(np.abs(e[m] - LEVEL)), "within": _frac(np.abs(e[m] - LEVEL) < NEAR),
            "entered": int((m & (e < 0)).sum()), "packing_off": float(band / 4), "anticlockwise": _frac(swept > 0),
            "turn_rate": _mean(swept) / TAIL}


def run(run: Run) -> list[dict[str, Any]]:
    n = int(run.params["robots"])
    lamp = light(n)
    centre = np.array(lamp[1:3])
    world = World(layout=setting.scattered(n, run.seed, square(n)), arena=square(n), lights=[lamp],
                  **{**setting.SWARMBOT, **run.overrides(float(run.params["fail_at"]))})
    rows = []
    for field, program in FIELDS.items():
        swarm = setting.swarm(program, world, run.seed)
        start = np.array(swarm.positions, np.float64) - centre
        if field == "orbit":
            turn = _angles(swarm, float(run.params["orbit_seconds"]), centre)
        else:
            swarm.run(seconds=float(run.params["seconds"]))
        pos = np.array(swarm.positions, np.float64)
        alive = np.asarray(swarm.alive, bool)
        lit = (np.asarray(swarm.light) > 0.5) & alive
        d = dijkstra(neighbour_graph(pos, world.comm_range, alive), lit).dist
        reach = np.isfinite(d) & alive
        r = np.hypot(*(pos - centre).T)
        radial = (pos - centre) / np.where(r > 0, r, 1.0)[:, None]  # outward: away from the nearest lit point
        row: dict[str, Any] = {"field": field, "alive": int(alive.sum()), "lit": int(lit.sum()),
                               "reachable": int(reach.sum()), "_pos": pos, "_alive": alive, "_light": lamp}
        if field == "orbit":
            row.update(_orbit(start, r, turn, reach, world.radius))
        else:
            v, length = _unit(world_frame(swarm))
            if field == "cluster-to":
                row.update(_cluster(v, length, radial, reach & ~lit))
            else:  # a lit robot among lit robots has no gradient, so no arrow
                row.update(_contour(v, radial, d, reach & (length > 0)),
                           zero_unlit=int((reach & ~lit & (length == 0)).sum()))
            row["_vec"] = v
        rows.append(row)
    return rows


KEYS = {"cluster-to": ("measured", "towards", "cos_mean", "cos_median", "zero"),
        "contour-field": ("measured", "inside", "outside", "near", "out_inside", "in_outside", "radial_inside",
                          "radial_outside", "radial_near", "tangent_near", "anticlockwise_near", "zero_unlit"),
        "orbit": ("measured", "start_off", "edge_median", "edge_mean", "off_mean", "within", "entered", "packing_off",
                  "anticlockwise", "turn_rate")}


def summarise(rows: list[dict[str, Any]]) -> dict[str, Any]:
    by: dict[str, Any] = {}
    for variant in VARIANTS:
        rs = [r for r in rows if r["variant"] == variant]
        if rs:
            by[variant] = {f: {"runs": sum(r["field"] == f for r in rs),
                               **{k: setting.stats(r[k] for r in rs if r["field"] == f) for k in keys}}
                           for f, keys in KEYS.items()}
    claims = []
    seconds = rows[0]["orbit_seconds"] if rows else PARAMS["orbit_seconds"]
    for variant, s in by.items():
        c = s["cluster-to"]
        claims.append({"claim": CLAIM, "variant": variant,
                       "ours": f"{variant}: {c['towards']['mean']:.3f} of the reachable unlit robots point towards "
                               f"the lit disk (least {c['towards']['min']:.3f}), mean cosine "
                               f"{c['cos_mean']['mean']:.2f}",
                       "holds": c["towards"]["min"] >= TOWARDS})
        f, o = s["contour-field"], s["orbit"]
        claims.append({"claim": CLAIM_CONTOUR, "variant": variant,
                       "ours": f"{variant}: standing, {f['in_outside']['mean']:.2f} of the arrows outside the contour "
                               f"pull in, {f['out_inside']['mean']:.2f} inside push out, near it |cos| with the "
                               f"tangent {f['tangent_near']['mean']:.2f}; moving, after {seconds:g} s: "
                               f"median distance from the disk's edge {o['edge_median']['mean']:.2f} m (from "
                               f"{o['start_off']['mean']:.2f} m off the contour to {o['off_mean']['mean']:.2f}), "
                               f"{o['anticlockwise']['mean']:.2f} circling anticlockwise",
                       "holds": abs(o["edge_median"]["mean"] - LEVEL) <= ORBIT_SLACK
                       and o["anticlockwise"]["min"] >= CIRCLING})
    return {"variants_summary": by, "claims": claims}



def plot(rows: list[dict[str, Any]], summary: dict[str, Any], path: Path) -> None:
    from matplotlib.patches import Circle

    fig, (left, right) = plots.figure(2, width=6.0, height=6.0)
    base = [r for r in rows if r["variant"] == "swarmbot" and r["seed"] == 0] or rows
    for ax, field in ((left, "cluster-to"), (right, "contour-field")):
        r = next(x for x in base if x["field"] == field)
        lamp = r["_light"]
        plots.world(ax, square(int(r["robots"])), [lamp])
        pos, vec, alive = r["_pos"], r["_vec"], r["_alive"]
        ax.scatter(*pos[alive].T, s=3, color="lightgrey", zorder=1)
        ax.quiver(pos[alive, 0], pos[alive, 1], vec[alive, 0], vec[alive, 1], angles="xy", scale_units="xy",
                  scale=1 / 0.35, width=0.0025, color="black", zorder=2)
        if field == "contour-field":
            ax.add_patch(Circle(lamp[1:3], lamp[3] + LEVEL, fill=False, linestyle="--", edgecolor="darkorange"))
        s = summary["variants_summary"][r["variant"]][field]
        title = (f"(cluster-to (is-light)): {s['towards']['mean']:.1%} point towards the light" if field == "cluster-to"
                 else f"(contour-field (distance-to (is-light)) 0.5); dashed: 0.5 m from the disk\n"
                      f"outside {s['in_outside']['mean']:.0%} pull in, inside {s['out_inside']['mean']:.0%} push out, "
                      f"near it |cos| to the tangent {s['tangent_near']['mean']:.2f}")
        ax.set_title(f"{title} ({r['variant']}, seed {r['seed']})", fontsize=8)
    plots.save(fig, path, TITLE)


def record(path: Path, quick: bool) -> None:
    n = PARAMS["robots"]
    world = World(layout=setting.scattered(n, 0, square(n)), arena=square(n), lights=[light(n)], **setting.SWARMBOT)
    swarm = setting.swarm(FIELDS["orbit"], world, 0)
    setting.record(swarm, path, seconds=10.0 if quick else PARAMS["orbit_seconds"], every=5)  # every half second
