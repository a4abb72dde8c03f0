"""Figure 2 (section III-A): `(green (dilate (is-light) 0.5))` on 100 and 1,000 standing robots
among lit disks. A robot lights green where its distance-to the lit robots, measured along the
neighbour graph, is under 0.5 m. The green set is compared with two truths: Dijkstra over the
neighbour graph from the lit robots, which is what dilate computes (equal up to float ties over a
perfect radio, and outside the noise's reach of the threshold over the SwarmBot's), and the ideal
region, within 0.5 m of a lit disk, which the graph's distance misses where it overestimates. The
figure's halo is the ring 0.5 m wide round each disk: how much of it the graph reaches within
0.5 m and how much of that turns green. And how many rounds the green set takes to settle, and to
settle again after failures."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from ..world import World
from . import plots, setting
from .runner import Run
from .truth import dijkstra, distance_to_disks, nearest, neighbour_graph

TITLE = "Figure 2: dilation of lit regions on 100 and 1,000 robots"
CLAIM = ("(green (dilate (is-light) 0.5)) lights the robots within 0.5 m of the lit regions: \"Dilation "
         "simulation example with 100 and 1000 robots, where the orange disks represent lit regions.\"")
RAD = 0.5
PROGRAM = f"(green (dilate (is-light) {RAD}))"
VARIANTS = ("swarmbot", "loss", "noise", "failures")
SEEDS, QUICK_SEEDS = 20, 2
# seconds run; when the failures variant fails a fifth of the robots (the green set has long
# settled by then: it takes a few rounds)
PARAMS: dict[str, Any] = {"robots": 100, "seconds": 5.0, "fail_at": 2.5}
# Robots per m²: the paper gives no density for Figure 2, whose green halo stands out round the
# disks. distance-to starts at the lit robots, so a robot of the ring turns green only where a lit
# robot stands within 0.5 m of it: at the 3.3/m² of Figures 5-7 the graph reaches 36-45% of the
# ring, at 10/m² 61-65%, at 25/m² 72-82% (a third of the floor under robots, about 70 in range;
# random placement jams not far above). docs/experiments.md has the measurements.
DENSITY = 25.0
LIT = 0.1        # the share of the square lit
CLAIM_RING = ("The green halo: the robots of the 0.5 m ring round a lit disk that are within 0.5 m of a lit robot "
              "along the neighbour graph turn green, and at this density they are most of the ring.")
RING_GREEN = 0.95  # of the ring's robots the graph reaches within 0.5 m, the least share green (over a size's runs)
RING_SHARE = 0.6   # of the ring, the least share reached and green (mean over a size's runs)
TIE = 1e-5       # metres: float32 sums of a few ranges against float64 Dijkstra
NOISE_REACH = 4  # a noisy distance estimate strays up to about this many noise sigmas
HOLD = 2         # rounds: a robot clearly wrong in each of the last HOLD rounds is wrong at the end


def points(quick: bool) -> list[dict[str, Any]]:
    return [{"robots": 100}, {"robots": 1000}]


def square(n: int) -> tuple[float, float, float, float]:
    """The square n robots fill at DENSITY."""
    return setting.square(n, DENSITY)


def disks(n: int, seed: int) -> list[tuple[str, float, float, float]]:
    """Lit disks for n robots, placed by the seed: a tenth (LIT) of the square lit whatever n (1
    disk of 0.36 m for 100 robots, 4 of 0.56 m for 1,000), each with its whole 0.5 m ring inside
    the square and apart from the others' rings, so every ring is an annulus of robots."""
    k = max(1, round(n / 250))
    side = square(n)[2]
    r = math.sqrt(LIT * side**2 / (k * math.pi))
    lo, hi = r + RAD + 0.1, side - r - RAD - 0.1
    rng = np.random.default_rng([seed, 2])  # a stream apart from the layout's
    for _ in range(1000):  # a fresh set when the first disks leave no room for the rest
        centres: list[np.ndarray] = []
        for _ in range(100 * k):
            c = rng.uniform(lo, hi, 2)
            if all(math.hypot(*(c - o)) >= 2 * (r + RAD) + 0.2 for o in centres):
                centres.append(c)
                if len(centres) == k:
                    return [("disk", float(x), float(y), r) for x, y in centres]
    raise ValueError(f"no room for {k} lit disks of {r:.2f} m among {n} robots")


def _watch(swarm: Any, seconds: float) -> tuple[np.ndarray, np.ndarray]:
    """Run `swarm` for `seconds`, the time and who is green at every round boundary."""
    times: list[float] = []
    greens: list[np.ndarray] = []

    def look(s: Any) -> None:
        times.append(s.time)
        greens.append(np.asarray(s.rgb)[:, 1] != 0)

    swarm.run(seconds=seconds, every=float(swarm.world.period), callback=look)
    return np.array(times), np.array(greens)


def _first(times: np.ndarray, wrong: np.ndarray, t0: float, t1: float, period: float) -> float:
    """Rounds from t0 to the first sample in [t0, t1) with nothing wrong (nan if none)."""
    at = np.flatnonzero((times >= t0 - 1e-9) & (times < t1 - 1e-9) & ~wrong.any(axis=1))
    return round((times[at[0]] - t0) / period) if len(at) else math.nan


def run(run: Run) -> list[dict[str, Any]]:
    n, seconds, fail_at = int(run.params["robots"]), float(run.params["seconds"]), float(run.params["fail_at"])
    lights = disks(n, run.seed)
    world = World(layout=setting.scattered(n, run.seed, square(n)), arena=square(n), lights=lights,
                  **{**setting.SWARMBOT, **run.overrides(fail_at)})
    swarm = setting.swarm(PROGRAM, world, run.seed)
    times, greens = _watch(swarm, seconds)
    # the same robots, failures and seed in lockstep rounds over a perfect radio: dilate exactly
    twin = setting.swarm(PROGRAM, world.replace(sync=True), run.seed)
    twin_times, twin_greens = _watch(twin, seconds)
    pos = np.asarray(swarm.positions)
    lit = np.asarray(swarm.light) > 0.5
    alive = np.asarray(swarm.alive, bool)
    assert np.array_equal(alive, np.asarray(twin.alive, bool))
    failures = run.variant == "failures"
    # a robot within `band` of the threshold may flicker with the noise: the variant settles when
    # every robot beyond it agrees with the truth; the perfect radio, when every robot does
    period, band = float(world.period), max(TIE, NOISE_REACH * float(world.noise))
    graph = neighbour_graph(pos, world.comm_range, alive)
    d = dijkstra(graph, lit & alive).dist

    def wrong(g: np.ndarray, dist: np.ndarray, live: np.ndarray, margin: float) -> np.ndarray:
        return (g != (dist < RAD)) & live & (np.abs(dist - RAD) > margin)

    # the phases the green set settles in, each against its truth: from the start, over everyone
    # (before the failure) or the survivors, and (failures) from the failure, over the survivors
    phases = [(0.0, math.inf, alive, d)]
    if failures:
        everyone = np.ones(n, bool)
        phases = [(0.0, fail_at, everyone, dijkstra(neighbour_graph(pos, world.comm_range), lit).dist),
                  (fail_at, math.inf, alive, d)]
    rounds = [_first(times, wrong(greens, dist, live, band), t0, t1, period) for t0, t1, live, dist in phases]
    exact = [_first(twin_times, wrong(twin_greens, dist, live, TIE), t0, t1, period) for t0, t1, live, dist in phases]
    # settled: from the round the green set last converged to the end
    t_settled = phases[-1][0] + rounds[-1] * period
    settled = times >= t_settled - 1e-9 if math.isfinite(t_settled) else np.zeros(len(times), bool)
    miss = wrong(greens[settled], d, alive, 0.0)
    margins = np.abs(d - RAD)[np.nonzero(miss)[1]]
    green, twin_green = greens[-1], twin_greens[-1]
    truth = d < RAD
    e = distance_to_disks(pos, lights)
    ideal = (e < RAD) & alive
    near = ideal & np.isfinite(d)
    # distance-to starts at the lit robots, which stand inside the disks: the gap to the nearest
    # one is where the graph's distance overestimates (within 0.5 m of a lit robot, one hop is the
    # shortest path, as the range is 1 m)
    e_lit = nearest(pos, pos[lit & alive])
    # the halo: the ring round the disks, the robots of it the graph reaches within 0.5 m, and those
    # green at the end (over this radio, and over the perfect one)
    ring = (e > 0) & (e < RAD) & alive
    reached = ring & truth
    return [{
        "disks": len(lights), "disk_radius": lights[0][3], "side": square(n)[2], "alive": int(alive.sum()),
        "lit": int((lit & alive).sum()), "reachable": int((np.isfinite(d) & alive).sum()),
        "degree": float(np.mean(graph.degrees()[alive])),
        "green": int((green & alive).sum()), "graph_true": int((truth & alive).sum()),
        "graph_accuracy": float((green == truth)[alive].mean()),
        "graph_wrong": int(wrong(green, d, alive, TIE).sum()),
        "graph_wrong_clear": int(wrong(green, d, alive, band).sum()), "band": band,
        "graph_wrong_held": int(wrong(greens[-HOLD:], d, alive, band).all(axis=0).sum()),
        "wrong_per_round": float(miss.sum(axis=1).mean()) if settled.any() else math.nan,
        "wrong_fraction": float(miss.sum(axis=1).mean() / max(1, (truth & alive).sum())) if settled.any() else math.nan,
        "wrong_margin_max": float(margins.max()) if len(margins) else 0.0,
        "rounds": rounds[0], "rounds_after_failure": rounds[1] if failures else math.nan,
        "exact_accuracy": float((twin_green == truth)[alive].mean()),
        "exact_wrong": int(wrong(twin_green, d, alive, TIE).sum()),
        "exact_ties": int(((twin_green != truth) & alive & (np.abs(d - RAD) <= TIE)).sum()),
        "exact_rounds": exact[0], "exact_rounds_after_failure": exact[1] if failures else math.nan,
        "ideal_true": int(ideal.sum()), "ideal_accuracy": float((green == (e < RAD))[alive].mean()),
        "ideal_missed": int((ideal & ~green).sum()), "ideal_extra": int((green & ~(e < RAD) & alive).sum()),
        "ideal_missed_by_graph": int((ideal & ~truth).sum()),
        "ideal_no_lit_robot_near": int((ideal & (e_lit >= RAD)).sum()),
        "ring": int(ring.sum()), "ring_reached": int(reached.sum()), "ring_green": int((reached & green).sum()),
        "ring_green_any": int((ring & green).sum()), "exact_ring_green": int((reached & twin_green).sum()),
        "ring_share": float((reached & green).sum() / max(1, ring.sum())),
        "ring_green_share": float((reached & green).sum() / max(1, reached.sum())),
        # how much farther the graph puts the ideal region's robots than they are from a disk, and
        # how much of that is the gap from the disk's edge to the nearest lit robot
        "overestimate_mean": float((d - e)[near].mean()) if near.any() else math.nan,
        "gap_mean": float((e_lit - e)[near].mean()) if near.any() else math.nan,
        "_pos": pos.copy(), "_green": green & alive, "_alive": alive, "_lights": lights}]


def summarise(rows: list[dict[str, Any]]) -> dict[str, Any]:
    by: dict[str, Any] = {}
    for variant in VARIANTS:
        for n in sorted({r["robots"] for r in rows}):
            rs = [r for r in rows if r["variant"] == variant and r["robots"] == n]
            if not rs:
                continue
            s: dict[str, Any] = {"runs": len(rs)}
            for key in ("graph_accuracy", "exact_accuracy", "ideal_accuracy", "rounds", "exact_rounds",
                        "rounds_after_failure", "exact_rounds_after_failure", "wrong_per_round", "wrong_fraction",
                        "wrong_margin_max", "overestimate_mean", "gap_mean", "degree", "ring_share",
                        "ring_green_share"):
                s[key] = setting.stats(r[key] for r in rs)
            for key in ("graph_wrong", "graph_wrong_clear", "graph_wrong_held", "exact_wrong", "exact_ties",
                        "ideal_extra"):
                s[key + "_max"] = max(r[key] for r in rs)
            for key in ("lit", "green", "graph_true", "ideal_true", "ideal_missed", "ideal_missed_by_graph",
                        "ideal_no_lit_robot_near", "ring", "ring_reached", "ring_green", "exact_ring_green"):
                s[key + "_mean"] = float(np.mean([r[key] for r in rs]))
            s["band"] = rs[0]["band"]
            by.setdefault(variant, {})[str(n)] = s
    claims = []
    for variant, sizes in by.items():
        # dilate is exact over a perfect radio, and over this variant's radio errs, at the end, only
        # within the noise's reach of the threshold (a round may also err where a lit neighbour's
        # messages were lost three times running: wrong_per_round counts those; and, under 5 cm
        # noise, one robot in a last round: the self-healing distance-to lets a robot that lost its
        # support to the noise rise for a round until its news comes back, so "at the end" is the
        # last HOLD rounds)
        exact = all(s["exact_wrong_max"] == 0 for s in sizes.values())
        near = all(s["graph_wrong_held_max"] == 0 for s in sizes.values())
        parts = [f"{n} robots: perfect radio {s['exact_wrong_max']} wrong in {s['runs']} runs; {variant} "
                 f"{s['wrong_per_round']['mean']:.1f} of {s['graph_true_mean']:.1f} wrong per round, "
                 f"{s['graph_wrong_held_max']} beyond the noise's reach in the last {HOLD} rounds (in the last "
                 f"round at most {s['graph_wrong_clear_max']}), settled in {s['rounds']['mean']:.1f} rounds"
                 for n, s in sizes.items()]
        claims.append({"claim": CLAIM, "variant": variant, "ours": f"{variant}: " + "; ".join(parts),
                       "holds": exact and near})
    for variant, sizes in by.items():
        # fails if dilate did nothing (no robot of the ring is lit) or fell short of the graph's
        # distance, and (the second part) at a density whose lit robots stand too sparse to show it
        parts = [f"{n} robots: {s['ring_green_mean']:.1f} of {s['ring_reached_mean']:.1f} ring robots within 0.5 m "
                 f"of a lit robot by the graph green ({s['ring_green_mean'] / max(s['ring_reached_mean'], 1):.3f}; "
                 f"least {s['ring_green_share']['min']:.3f} in a run), {s['ring_share']['mean']:.3f} of the ring's "
                 f"{s['ring_mean']:.1f}" for n, s in sizes.items()]
        claims.append({"claim": CLAIM_RING, "variant": variant, "ours": f"{variant}: " + "; ".join(parts),
                       "holds": all(s["ring_green_mean"] >= RING_GREEN * s["ring_reached_mean"] > 0
                                    and s["ring_share"]["mean"] >= RING_SHARE for s in sizes.values())})
    return {"variants_summary": by, "claims": claims}


def plot(rows: list[dict[str, Any]], summary: dict[str, Any], path: Path) -> None:
    sizes = sorted({r["robots"] for r in rows})
    fig, axes = plots.figure(len(sizes), width=5.5, height=5.5)
    from matplotlib.patches import Circle

    for ax, n in zip(axes if len(sizes) > 1 else [axes], sizes):
        rs = [r for r in rows if r["variant"] == "swarmbot" and r["robots"] == n] or \
             [r for r in rows if r["robots"] == n]
        r = rs[0]
        plots.world(ax, square(n), r["_lights"])
        for _, x, y, rad in r["_lights"]:
            ax.add_patch(Circle((x, y), rad + RAD, fill=False, linestyle="--", edgecolor="darkorange", linewidth=1))
        pos, green, alive = r["_pos"], r["_green"], r["_alive"]
        size = 16 if n <= 200 else 4
        ax.scatter(*pos[alive & ~green].T, s=size, color="lightgrey")
        ax.scatter(*pos[green].T, s=size, color="tab:green")
        if (~alive).any():
            ax.scatter(*pos[~alive].T, s=size, marker="x", color="black", linewidth=0.6)
        ax.set_title(f"{n} robots ({r['variant']}, seed {r['seed']}): {r['green']} green, {r['graph_wrong']} differ "
                     f"from the graph's truth;\nthe 0.5 m ring (dashed): {r['ring_green']} of its {r['ring']} green, "
                     f"{r['ring_reached']} within 0.5 m of a lit robot by the graph", fontsize=8)
    plots.save(fig, path, TITLE)


def record(path: Path, quick: bool) -> None:
    n = 100
    world = World(layout=setting.scattered(n, 0, square(n)), arena=square(n), lights=disks(n, 0), **setting.SWARMBOT)
    setting.record(setting.swarm(PROGRAM, world, 0), path, seconds=3.0 if quick else PARAMS["seconds"])
