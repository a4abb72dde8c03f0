"""Figure 6 (section V-B): dilate around the elected leader while the leader is driven around
40 standing SwarmBots; the probability that a robot considers itself inside the 0.8 m region
against its true distance to the leader, beside the ideal step at 0.8 m.

The leader is robot 0 (the least id) on a script (World.drive): it stands at its first waypoint
while elect-leader settles, then drives a loop of radius LOOP about the arena's centre at
`speed`, bent to pass clear of the standing robots so that it never waits behind one. Every
round after that each live robot of the leader's connected group gives a sample (its true
distance to the leader now, its output); samples are binned by distance. Beside the robots'
curve is the curve a perfect radio would settle to at each sample's positions (graph distance
< 0.8 over the neighbour graph of that moment), which separates the network's overestimate
from the noise and the lag of distance-to behind the moving leader.

Failures: FAIL_FRACTION of the standing robots (never the driven leader: the figure is the
region around the robot being driven; a failed leader's replacement is Figure 5's failures
variant) fail at fail_at, chosen by the seed.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from . import plots, setting
from .runner import WORLD_FIELDS, Run
from .truth import components, dijkstra, neighbour_graph

TITLE = "Figure 6: dilate around the leader as it is driven around"
CLAIM = ("The black line shows the probability of a neighboring robot considering itself part of the dilation "
         "region. The transition point is shifted to smaller radii because distance-to is an overestimate of the "
         "actual distance. We suspect that the slope of the transition is caused by the voids in the network and "
         "the convergence speed of distance-to relative to the speed of the robot.")
RADIUS = 0.8
PROGRAM = f"(dilate (elect-leader (id)) {RADIUS})"
VARIANTS = ("swarmbot", "loss", "noise", "failures", "emulated")
SEEDS, QUICK_SEEDS = 5, 2
# speed: the leader's, m/s (the SwarmBot's max_speed is 0.3); comm_range: the robots' (the
# setting's by default; below RADIUS the region's edge is more than one hop from the leader);
# settle: seconds standing before the drive; drive: seconds driven (emulated_drive on the slow
# emulated SwarmBots); fail_at: when the failures variant fails its robots.
PARAMS: dict[str, Any] = {"speed": 0.2, "comm_range": setting.SWARMBOT["comm_range"], "settle": 5.0,
                          "drive": 30.0, "emulated_drive": 10.0, "fail_at": 10.0}
LOOP = 1.0                   # the loop's radius about the arena's centre, metres
BIN = 0.02                   # metres
BINS = np.arange(0.0, 5.0 + BIN, BIN)
MIDS = BINS[:-1] + BIN / 2
MIN_SAMPLES = 20             # a bin with fewer samples is left out of the crossings
PERIOD = setting.SWARMBOT["period"]
NEAR, FAR = 0.6, 1.0         # P(inside) closer than NEAR, P(inside) beyond FAR


def points(quick: bool) -> list[dict[str, Any]]:
    if quick:  # the 1 m range, and the 0.7 m one, where the paper's shift and voids show
        return [{"drive": 10.0, "emulated_drive": 6.0}, {"comm_range": 0.7, "drive": 10.0, "emulated_drive": 6.0}]
    return [{}, {"speed": 0.1}, {"speed": 0.3}, {"comm_range": 0.7}]


def _default(p: dict[str, Any]) -> bool:
    return p["speed"] == PARAMS["speed"] and p["comm_range"] == PARAMS["comm_range"]


def loop(standing: np.ndarray, clear: float, centre: tuple[float, float], n: int = 720) -> np.ndarray:
    """A closed loop about centre (n points, the last the first): the circle of radius LOOP, its
    radius at each angle moved just enough to pass `clear` (centre to centre) of every standing
    robot: outside the robots within the circle, inside those beyond it. The radius is a
    continuous function of the angle, so the loop has no jumps."""
    a = np.linspace(0.0, 2 * np.pi, n)
    v = standing - np.asarray(centre)
    r, phi = np.hypot(v[:, 0], v[:, 1]), np.arctan2(v[:, 1], v[:, 0])
    along, across = r * np.cos(a[:, None] - phi), r * np.sin(a[:, None] - phi)
    near = (np.abs(across) < clear) & (along > 0)
    half = np.sqrt(np.clip(clear**2 - across**2, 0.0, None))
    lo = np.where(near & (r < LOOP), along + half, 0.0).max(1)      # robots within: pass outside them
    hi = np.where(near & (r >= LOOP), along - half, np.inf).min(1)  # robots beyond: pass inside them
    rho = np.where(lo <= hi, np.clip(LOOP, lo, hi), (lo + hi) / 2)  # hemmed in: between the two
    pts = np.c_[centre[0] + rho * np.cos(a), centre[1] + rho * np.sin(a)]
    pts[-1] = pts[0]
    return pts


def script(pts: np.ndarray, speed: float, settle: float, drive: float) -> np.ndarray:
    """Timed waypoints (t, x, y): standing at the loop's start until settle, then round the loop
    at `speed` (as many laps as drive takes)."""
    seg = np.hypot(*np.diff(pts, axis=0).T)
    lap = float(seg.sum())
    laps = max(1, int(np.ceil(speed * drive / lap)))
    s = np.r_[0.0, np.cumsum(np.tile(seg, laps))]
    xy = np.r_[pts[:1], np.tile(pts[1:], (laps, 1))]
    return np.c_[np.r_[0.0, settle + s / speed], np.r_[pts[:1], xy]]


def driven(world: Any, speed: float, settle: float, drive: float) -> tuple[Any, np.ndarray, np.ndarray]:
    """The world with robot 0 on its script; the loop and the waypoints."""
    arena = setting.arena_40()
    standing = np.asarray(world.layout, np.float64)[1:]
    pts = loop(standing, 2 * world.radius + 0.02, ((arena[0] + arena[2]) / 2, (arena[1] + arena[3]) / 2))
    way = script(pts, speed, settle, drive)
    return world.replace(drive=[(0, way.tolist())]), pts, way


def crossing(p: np.ndarray, n: np.ndarray, q: float) -> float:
    """Where the probability curve first falls below q going out from the leader (bin centres,
    linear between the two bins either side; bins with fewer than MIN_SAMPLES left out)."""
    ok = n >= MIN_SAMPLES
    c, pk = MIDS[ok], p[ok]
    below = np.flatnonzero(pk < q)
    if not below.size:
        return float("nan")
    k = int(below[0])
    if k == 0:
        return float(c[0])
    return float(c[k - 1] + (pk[k - 1] - q) / (pk[k - 1] - pk[k]) * (c[k] - c[k - 1]))


def _share(n: np.ndarray, k: np.ndarray, where: np.ndarray) -> float:
    """P(inside) over the bins where `where` holds."""
    return float(k[where].sum() / max(int(n[where].sum()), 1))


def curve(n: np.ndarray, k: np.ndarray) -> dict[str, Any]:
    p = np.divide(k, n, out=np.full(len(n), np.nan), where=n > 0)
    r90, r50, r10 = (crossing(p, n, q) for q in (0.9, 0.5, 0.1))
    return {"p": p, "r50": r50, "r90": r90, "r10": r10, "width": r10 - r90}


def run(run: Run) -> list[dict[str, Any]]:
    p = run.params
    emulated = run.backend == "emulated"
    drive = p["emulated_drive"] if emulated else p["drive"]
    overrides = {**run.overrides(p["fail_at"]), "comm_range": p["comm_range"]}
    fail: list[int] = []
    if run.variant == "failures":  # the standing robots only: the leader is driven throughout
        n_fail = round(setting.FAIL_FRACTION * 40)
        fail = sorted(int(i) for i in np.random.default_rng(run.seed).choice(np.arange(1, 40), n_fail, replace=False))
        overrides["events"] = [(p["fail_at"], "fail", fail)]
    world, pts, way = driven(setting.world_40(run.seed, **overrides), p["speed"], p["settle"], drive)
    swarm = setting.swarm(PROGRAM, world, run.seed, run.backend)
    period = float(world.period)
    n_bins = len(BINS) - 1
    counts = {k: np.zeros(n_bins, np.int64) for k in ("n", "in", "graph_in")}
    excluded = agree = agree_graph = total = 0
    track = 0.0
    snap: dict[str, Any] = {}
    end = p["settle"] + drive
    while swarm.time < end - 1e-9:
        swarm.run(rounds=1) if emulated else swarm.run(seconds=period)
        if swarm.time < p["settle"] - 1e-9:
            continue
        pos = np.array(swarm.positions, np.float64)
        alive = np.asarray(swarm.alive, bool)
        inside = np.asarray(swarm.outputs[:, 0]) > 0.5
        t = swarm.time
        aim = np.array([np.interp(t, way[:, 0], way[:, 1]), np.interp(t, way[:, 0], way[:, 2])])
        track = max(track, float(np.hypot(*(pos[0] - aim))))
        g = neighbour_graph(pos, world.comm_range, alive)
        group = components(g) == 0
        group[0] = False
        excluded += int(alive.sum()) - 1 - int(group.sum())
        d = np.hypot(*(pos - pos[0]).T)
        graph = dijkstra(g, [0]).dist
        b = np.minimum(np.digitize(d[group], BINS) - 1, n_bins - 1)
        np.add.at(counts["n"], b, 1)
        np.add.at(counts["in"], b, inside[group])
        np.add.at(counts["graph_in"], b, graph[group] < RADIUS)
        total += int(group.sum())
        agree += int((inside[group] == (d[group] < RADIUS)).sum())
        agree_graph += int((inside[group] == (graph[group] < RADIUS)).sum())
        if not snap and t >= p["settle"] + drive / 2:
            snap = {"pos": pos, "inside": inside, "alive": alive, "time": t}
    n, k = counts["n"], counts["in"]
    mine, ideal = curve(n, k), curve(n, counts["graph_in"])
    return [{"samples": total, "excluded": excluded, "failed": len(fail), "track_max": track,
             "lap": float(np.hypot(*np.diff(pts, axis=0).T).sum()),
             "r50": mine["r50"], "r90": mine["r90"], "r10": mine["r10"], "width": mine["width"],
             "graph_r50": ideal["r50"], "graph_width": ideal["width"],
             "p_near": _share(n, k, MIDS < NEAR), "p_far": _share(n, k, MIDS > FAR),
             "agree_ideal": agree / max(total, 1), "agree_graph": agree_graph / max(total, 1),
             "_counts": counts, "_snap": snap, "_path": pts}]


# the summary ---------------------------------------------------------------------------------


def _group(r: dict[str, Any]) -> str:
    """The range and any World field swept: the points whose speeds are compared."""
    swept = "".join(f", {k} {r[k]:g}" if isinstance(r[k], float) else f", {k} {r[k]}"
                    for k in sorted(r) if k in WORLD_FIELDS and k not in PARAMS)
    return f"range {r['comm_range']:g} m{swept}"


def _label(r: dict[str, Any]) -> str:
    """A point of the grid: the speed, the range and any World field swept."""
    return f"speed {r['speed']:g} m/s, {_group(r)}"


def _pool(rs: list[dict[str, Any]]) -> dict[str, Any]:
    n = sum(r["_counts"]["n"] for r in rs)
    k = sum(r["_counts"]["in"] for r in rs)
    g = sum(r["_counts"]["graph_in"] for r in rs)
    mine, graph = curve(n, k), curve(n, g)
    ok = n > 0
    return {"speed": rs[0]["speed"], "comm_range": rs[0]["comm_range"], "group": _group(rs[0]), "runs": len(rs),
            "samples": int(n.sum()), "excluded": sum(r["excluded"] for r in rs),
            "r50": mine["r50"], "r90": mine["r90"], "r10": mine["r10"], "width": mine["width"],
            "r50_runs": [r["r50"] for r in rs], "width_runs": [r["width"] for r in rs],
            "graph_r50": graph["r50"], "graph_width": graph["width"],
            "p_near": _share(n, k, MIDS < NEAR), "p_far": _share(n, k, MIDS > FAR),
            "agree_ideal": float(np.mean([r["agree_ideal"] for r in rs])),
            "agree_graph": float(np.mean([r["agree_graph"] for r in rs])),
            "track_max": max(r["track_max"] for r in rs),
            "curve": {"distance": MIDS[ok].round(3).tolist(), "samples": n[ok].tolist(),
                      "p_inside": mine["p"][ok].round(4).tolist(), "p_graph": graph["p"][ok].round(4).tolist()}}


def summarise(rows: list[dict[str, Any]]) -> dict[str, Any]:
    by: dict[str, Any] = {}
    for variant in VARIANTS:
        rs = [r for r in rows if r["variant"] == variant]
        # a --sweep of speed or comm_range over the points' own values runs some runs twice (the
        # same seed and settings): each is counted once
        once: dict[tuple[Any, ...], dict[str, Any]] = {}
        for r in rs:
            once.setdefault((r["seed"], *sorted((k, r[k]) for k in r if k in PARAMS or k in WORLD_FIELDS)), r)
        labels = list(dict.fromkeys(_label(r) for r in once.values()))
        if rs:
            by[variant] = {label: _pool([r for r in once.values() if _label(r) == label]) for label in labels}
    claims = []
    for v, points_ in by.items():
        for label, s in points_.items():
            claims.append({"claim": "The transition point is shifted to smaller radii because distance-to is an "
                                    "overestimate of the actual distance.", "variant": v,
                           "ours": f"P(inside) crosses 0.5 at {s['r50']:.3f} m (a perfect radio at the same places: "
                                   f"{s['graph_r50']:.3f} m), {label} ({v})",
                           "holds": s["r50"] < RADIUS - 2 * BIN})
            claims.append({"claim": "the slope of the transition is caused by the voids in the network", "variant": v,
                           "ours": f"10-90% width {s['width']:.3f} m, a perfect radio at the same places "
                                   f"{s['graph_width']:.3f} m (bins of {BIN} m); P(inside) {s['p_near']:.3f} within "
                                   f"{NEAR} m, {s['p_far']:.4f} beyond {FAR} m, {label} ({v})",
                           "holds": s["graph_width"] > 2 * BIN})
        # the same range at several speeds: does the width follow the leader's speed?
        for group in dict.fromkeys(s["group"] for s in points_.values()):
            at = sorted(((s["speed"], s) for s in points_.values() if s["group"] == group), key=lambda x: x[0])
            if len(at) < 2:
                continue
            (slow, s0), (fast, s1) = at[0], at[-1]
            claims.append({"claim": "the slope of the transition is caused by the convergence speed of distance-to "
                                    "relative to the speed of the robot", "variant": v,
                           "ours": "10-90% width " + ", ".join(f"{w['width']:.3f} m at {sp:g} m/s" for sp, w in at)
                                   + f" ({s1['width'] - s0['width']:+.3f} m; the leader moves {slow * PERIOD:.2f} to "
                                     f"{fast * PERIOD:.2f} m a round), {group} ({v})",
                           "holds": fast > slow and all(a[1]["width"] < b[1]["width"] for a, b in zip(at, at[1:]))})
    return {"variants_summary": by, "claims": claims}


# the figure ----------------------------------------------------------------------------------


def _ideal(ax: Any) -> None:
    ax.fill_between([0, RADIUS], 0, 1, color="red", alpha=0.08, linewidth=0, label=f"ideal: inside {RADIUS} m")
    ax.set_xlim(0, 1.6)
    ax.set_ylim(-0.03, 1.03)
    ax.set_xlabel("true distance to the leader (m)")
    ax.set_ylabel("P(robot considers itself inside)")


def plot(rows: list[dict[str, Any]], summary: dict[str, Any], path: Path) -> None:
    from matplotlib.patches import Circle

    fig, (left, mid, right) = plots.figure(3, width=4.8, height=4.8)
    base = [r for r in rows if r["variant"] == "swarmbot" and _default(r)] or rows
    r0 = base[0]
    snap = r0["_snap"]
    plots.world(left, setting.arena_40())
    left.plot(*r0["_path"].T, color="tab:blue", linewidth=0.8, label="leader's path")
    if snap:
        pos, inside, alive = snap["pos"], snap["inside"], snap["alive"]
        left.add_patch(Circle(pos[0], RADIUS, fill=False, linestyle="--", edgecolor="green", linewidth=1))
        live = alive.copy()
        live[0] = False
        left.scatter(*pos[live & inside].T, s=25, color="tab:green", label="inside")
        left.scatter(*pos[live & ~inside].T, s=25, color="lightgrey", edgecolor="grey", label="outside")
        if (~alive).any():
            left.scatter(*pos[~alive].T, s=25, marker="x", color="black", label="failed")
        left.plot(*pos[0], "*", color="red", markersize=13, label="leader")
        left.set_title(f"seed {r0['seed']} at {snap['time']:.1f} s (dashed: {RADIUS} m about the leader)", fontsize=9)
    left.legend(fontsize=6, loc="lower right", framealpha=0.85)
    by = summary["variants_summary"]
    _ideal(mid)
    for k, v in enumerate(by):  # swarmbot last, black (the paper's black line), over the others
        for label, s in by[v].items():
            if _default(s) and v != "swarmbot":
                mid.plot(s["curve"]["distance"], s["curve"]["p_inside"], color=f"C{k}", linewidth=1,
                         label=f"{v}{label[len(_label(PARAMS)):]}: r50 {s['r50']:.2f}, width {s['width']:.2f}")
    for label, s in by.get("swarmbot", {}).items():
        if _default(s):
            mid.plot(s["curve"]["distance"], s["curve"]["p_graph"], ":", color="grey",
                     label="perfect radio, same places")
            mid.plot(s["curve"]["distance"], s["curve"]["p_inside"], color="black", linewidth=1.6,
                     label=f"swarmbot{label[len(_label(PARAMS)):]}: r50 {s['r50']:.2f}, width {s['width']:.2f}")
    mid.set_title(f"{_label(PARAMS)}: each variant (m)", fontsize=9)
    mid.legend(fontsize=7, loc="upper right")
    _ideal(right)
    for k, (label, s) in enumerate(by.get("swarmbot", {}).items()):
        right.plot(s["curve"]["distance"], s["curve"]["p_inside"], color=f"C{k}", linewidth=1,
                   label=f"{label}: r50 {s['r50']:.2f}, width {s['width']:.2f}")
        if s["comm_range"] < RADIUS:
            right.plot(s["curve"]["distance"], s["curve"]["p_graph"], ":", color=f"C{k}",
                       label=f"range {s['comm_range']:g} m, perfect radio")
    right.set_title("swarmbot: the leader's speed, and a shorter comm range", fontsize=9)
    right.legend(fontsize=6, loc="lower left")
    plots.save(fig, path, TITLE)


def record(path: Path, quick: bool) -> None:
    drive = 10.0 if quick else PARAMS["drive"]
    world, _, _ = driven(setting.world_40(0), PARAMS["speed"], PARAMS["settle"], drive)
    setting.record(setting.swarm(PROGRAM, world, 0), path, seconds=PARAMS["settle"] + drive)
