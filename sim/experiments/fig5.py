"""Figure 5 (section V-A): elect-leader then distance-to on 40 standing SwarmBots; each robot's
estimate of its distance to the leader against the true (straight-line) distance, against the
shortest path over the neighbour graph (Dijkstra), and the longest path in hops.

Ground truth is computed from the positions, independently of the library (sim/experiments/truth.py):
the neighbour graph (robots within comm_range, by the simulator's float32 rule), Dijkstra over it
from each connected group's leader (its least live id), BFS hops and the hops of Dijkstra's tree. The
estimate may fall below the true distance only by the position noise: with sigma per axis a
measured range is |v + n| >= r + n_par, n_par ~ N(0, sigma^2), so along a path of h hops the
estimate is at least its true length (itself >= the straight line) plus a sum of h such draws,
N(0, h sigma^2) for a fixed path; min-hood picks the luckiest neighbour at each hop, which
shifts that sum downward a little. BOUND_K sigma sqrt(h) (h: the hops of Dijkstra's tree) is the
bound asserted; the largest k measured is reported beside it.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from . import plots, setting
from .runner import Run
from .truth import bfs_hops, components, dijkstra, neighbour_graph

TITLE = "Figure 5: elect-leader then distance-to: estimated against actual distance"
CLAIM = ("The distance estimate is accurate over the entire workspace. Because the paths for messages are "
         "constrained to only travel over the communication graph, the distance estimate will be an "
         "overestimate of the actual path. The longest path through the network was four communications hops.")
PROGRAM = "(distance-to (elect-leader (id)))"
VARIANTS = ("swarmbot", "loss", "noise", "failures", "emulated")
SEEDS, QUICK_SEEDS = 10, 2
# settle: seconds before measuring (failures fail at fail_at; a failed leader is replaced after
# elect-leader's 5 s timeout and distance-to has settled by about fail_at + 6 s); window: seconds
# measured, every round (emulated_settle and emulated_window on the slow emulated SwarmBots).
PARAMS: dict[str, Any] = {"settle": 12.0, "window": 10.0, "fail_at": 4.0,
                          "emulated_settle": 2.0, "emulated_window": 1.0}
BOUND_K = 5.0     # the underestimate allowed: BOUND_K * noise * sqrt(tree hops), plus float32 rounding
FLOAT_SLACK = 1e-5


def points(quick: bool) -> list[dict[str, Any]]:
    return [{"window": 3.0, "emulated_window": 0.5}] if quick else [{}]


# ground truth --------------------------------------------------------------------------------


def truth(pos: np.ndarray, alive: np.ndarray, comm_range: float) -> dict[str, np.ndarray]:
    """Per robot: its group's leader, the straight-line and graph distances to it (float64 and the
    robots' float32 sums), its BFS and shortest-path-tree hops, its tree predecessor."""
    g = neighbour_graph(pos, comm_range, alive)
    lead = components(g)
    leaders = np.unique(lead[lead >= 0])
    # this figure's float64 distances are sqrt(dx² + dy²), which differs from the graph's hypot
    # in the last bit for a few pairs in a hundred: kept, so that its numbers stay as they were
    p = np.asarray(pos, np.float32).astype(np.float64)
    i, j = g.edges()
    tree = dijkstra(g, leaders, w=np.sqrt(((p[i] - p[j]) ** 2).sum(-1)))
    true = np.where(lead >= 0, np.sqrt(((p - p[np.maximum(lead, 0)]) ** 2).sum(-1)), np.nan)
    return {"leader": lead, "true": true, "graph": tree.dist, "graph32": dijkstra(g, leaders, w=g.w32).dist,
            "pred": tree.pred, "bfs": bfs_hops(g, leaders), "tree": tree.hops}


# the runs ------------------------------------------------------------------------------------


def _bits(a: Any) -> np.ndarray:
    return np.ascontiguousarray(a, np.float32).view(np.uint32)


def run(run: Run) -> list[dict[str, Any]]:
    p = run.params
    emulated = run.backend == "emulated"
    world = setting.world_40(run.seed, **run.overrides(p["fail_at"]))
    swarm = setting.swarm(PROGRAM, world, run.seed, run.backend)
    # the emulated swarm beside a native one on the same world and seed, compared every round; and
    # (what no radio of the setting can show) native robots in lockstep over a perfect radio, which
    # settle to the float32 Dijkstra distance
    twin = setting.swarm(PROGRAM, world, run.seed) if emulated else None
    perfect = setting.swarm(PROGRAM, world.replace(sync=True), run.seed) if emulated else None
    period = float(world.period)
    settle, window = (p["emulated_settle"], p["emulated_window"]) if emulated else (p["settle"], p["window"])
    start = np.array(swarm.positions, np.float64)
    gt0 = truth(start, np.ones(len(start), bool), world.comm_range)
    samples: list[np.ndarray] = []
    exact_samples: list[np.ndarray] = []
    native_equal, converged_at = True, float("nan")
    while swarm.time < settle + window - 1e-9:
        swarm.run(rounds=1) if emulated else swarm.run(seconds=period)
        if twin is not None and perfect is not None:
            twin.run(rounds=1)
            perfect.run(rounds=1)
            native_equal &= bool(np.array_equal(_bits(swarm.outputs), _bits(twin.outputs)))
            if np.isnan(converged_at) and np.array_equal(_bits(perfect.outputs[:, 0]), _bits(gt0["graph32"])):
                converged_at = perfect.time
        if perfect is not None and perfect.time >= settle - 1e-9:
            exact_samples.append(np.array(perfect.outputs[:, 0], np.float32))
        if swarm.time >= settle - 1e-9:
            samples.append(np.array(swarm.outputs[:, 0], np.float32))
    est32 = np.array(samples)
    est = est32.astype(np.float64)
    pos = np.array(swarm.positions, np.float64)
    alive = np.asarray(swarm.alive, bool)
    gt = truth(pos, alive, world.comm_range)
    moved = float(np.hypot(*(pos - start).T).max())
    sigma = 0.0 if world.sync else float(world.noise)
    rows = []
    for i in np.flatnonzero(alive & (gt["leader"] != np.arange(len(pos)))):
        e = est[:, i]
        fin = e[np.isfinite(e)]
        true, graph, h = float(gt["true"][i]), float(gt["graph"][i]), int(gt["tree"][i])
        row: dict[str, Any] = {
            "robot": int(i), "leader": int(gt["leader"][i]), "survivors": int(alive.sum()),
            "true": true, "graph": graph, "hops_bfs": int(gt["bfs"][i]), "hops_tree": h,
            "samples": len(e), "unreached": int(len(e) - len(fin)),
            "est_mean": float(fin.mean()) if fin.size else float("inf"),
            "est_min": float(e.min()), "est_max": float(e.max()), "est_last": float(e[-1]),
            "under_max": true - float(e.min()),                    # how far below the straight line
            "bound": BOUND_K * sigma * math.sqrt(h) + FLOAT_SLACK,
            "k": (true - float(e.min())) / (sigma * math.sqrt(h)) if sigma > 0 else float("nan"),
            "moved": moved, "_pos": pos, "_pred": gt["pred"], "_alive": alive}
        if emulated:
            row["exact"] = bool((_bits(np.array(exact_samples)[:, i]) == _bits(gt["graph32"][i])).all())
            row["native_equal"] = native_equal
            row["converged_at"] = converged_at
        rows.append(row)
    return rows


# the summary ---------------------------------------------------------------------------------


def _finite(x: Any) -> np.ndarray:
    a = np.asarray(x, np.float64)
    return a[np.isfinite(a)]


def _runs(rs: list[dict[str, Any]]) -> list[list[dict[str, Any]]]:
    seeds = sorted({r["seed"] for r in rs})
    return [[r for r in rs if r["seed"] == s] for s in seeds]


def summarise(rows: list[dict[str, Any]]) -> dict[str, Any]:
    by: dict[str, Any] = {}
    for variant in VARIANTS:
        rs = [r for r in rows if r["variant"] == variant]
        if not rs:
            continue
        true = np.array([r["true"] for r in rs])
        graph = np.array([r["graph"] for r in rs])
        mean = np.array([r["est_mean"] for r in rs])
        lo = np.array([r["est_min"] for r in rs])
        hi = np.array([r["est_max"] for r in rs])
        runs = _runs(rs)
        longest_tree = [max(r["hops_tree"] for r in run) for run in runs]
        longest_bfs = [max(r["hops_bfs"] for r in run) for run in runs]
        ks = _finite([r["k"] for r in rs])
        s: dict[str, Any] = {
            "runs": len(runs), "robots": len(rs), "unreached_samples": sum(r["unreached"] for r in rs),
            "survivors_min": min(r["survivors"] for r in rs),
            "over_mean": float(np.mean(mean - true)), "over_max": float(_finite(hi - true).max()),
            "ratio_mean": float(np.mean(mean / true)), "ratio_max": float(_finite(hi / true).max()),
            "graph_over_mean": float(np.mean(graph - true)), "graph_ratio_mean": float(np.mean(graph / true)),
            "vs_graph_mean": float(np.mean(mean - graph)), "vs_graph_abs_mean": float(np.mean(np.abs(mean - graph))),
            "vs_graph_max": float(_finite(np.maximum(hi - graph, graph - lo)).max()),
            "under_max": float(np.max(true - lo)), "bound_k": BOUND_K,
            "k_max": float(ks.max()) if ks.size else float("nan"),
            "under_within_bound": all(r["under_max"] <= r["bound"] for r in rs),
            "longest_tree_hops": longest_tree, "longest_bfs_hops": longest_bfs,
            "moved_max": max(r["moved"] for r in rs),
            "runs_leader_failed": sum(min(r["leader"] for r in run) > 0 for run in runs)}
        if variant == "emulated":
            s["exact"] = all(r["exact"] for r in rs)
            s["native_equal"] = all(r["native_equal"] for r in rs)
            s["converged_at_max"] = max(run[0]["converged_at"] for run in runs)
        by[variant] = s
    claims = []
    for v, s in by.items():
        claims.append({"claim": "The distance estimate is accurate over the entire workspace.", "variant": v,
                       "ours": f"mean estimate {s['ratio_mean']:.3f}x the true distance, {s['over_mean']:+.3f} m on "
                               f"average; {s['robots']} robots, {s['unreached_samples']} samples unreached ({v})",
                       "holds": s["unreached_samples"] == 0 and s["ratio_mean"] < 1.1})
        claims.append({"claim": "the distance estimate will be an overestimate of the actual path", "variant": v,
                       "ours": f"graph distance {s['graph_ratio_mean']:.3f}x the straight line on average; the "
                               f"estimate below the straight line by at most {s['under_max']:.3f} m "
                               f"(k = {s['k_max']:.2f} of {BOUND_K} sigma sqrt(hops)) ({v})",
                       "holds": s["under_within_bound"]})
        claims.append({"claim": "The longest path through the network was four communications hops.", "variant": v,
                       "ours": f"longest path {min(s['longest_tree_hops'])}-{max(s['longest_tree_hops'])} hops along "
                               f"the shortest-path tree, {min(s['longest_bfs_hops'])}-{max(s['longest_bfs_hops'])} "
                               f"by BFS, over {s['runs']} worlds ({v})",
                       "holds": min(s["longest_tree_hops"]) <= 4 <= max(s["longest_tree_hops"])})
    checks = []
    if "emulated" in by:
        e = by["emulated"]
        checks.append({"check": "on a perfect radio (sync) the estimate is the float32 Dijkstra distance bit for bit, "
                                "and the emulated SwarmBots equal the native simulator bit for bit in the SwarmBot "
                                "setting",
                       "ours": f"exact {e['exact']}, native_equal {e['native_equal']}, settled by "
                               f"{e['converged_at_max']:.1f} s", "holds": e["exact"] and e["native_equal"]})
    return {"variants_summary": by, "claims": claims, "checks": checks}


# the figure ----------------------------------------------------------------------------------


def plot(rows: list[dict[str, Any]], summary: dict[str, Any], path: Path) -> None:
    fig, (left, mid, right) = plots.figure(3, width=4.8)
    base = [r for r in rows if r["variant"] == "swarmbot"] or rows
    true = np.array([r["true"] for r in base])
    mean = np.array([r["est_mean"] for r in base])
    err = np.array([[r["est_mean"] - r["est_min"], r["est_max"] - r["est_mean"]] for r in base]).T
    top = float(np.nanmax(np.r_[true, _finite(mean)])) * 1.05
    left.errorbar(true, mean, yerr=np.where(np.isfinite(err), err, 0), fmt="o", markersize=2.5, linewidth=0.5,
                  color="tab:blue", ecolor="lightsteelblue", label=f"swarmbot, {len(base)} robots")
    left.plot([0, top], [0, top], "k--", linewidth=1, label="estimate = true")
    left.set_xlabel("true distance to the leader (m)")
    left.set_ylabel("estimated distance (m)")
    left.set_title("estimate (window mean, min-max bars)", fontsize=9)
    left.legend(fontsize=7, loc="upper left")
    # estimate - true by hop count, each variant, and the noise bound
    variants = [v for v in VARIANTS if any(r["variant"] == v for r in rows)]
    hmax = max(r["hops_tree"] for r in rows)
    for k, v in enumerate(variants):
        rs = [r for r in rows if r["variant"] == v]
        x = np.array([r["hops_tree"] for r in rs]) + (k - (len(variants) - 1) / 2) * 0.13
        mid.scatter(x, [r["est_mean"] - r["true"] for r in rs], s=5, label=v)
        mid.scatter(x, [r["est_min"] - r["true"] for r in rs], s=5, marker="v", color=f"C{k}", alpha=0.4)
    h = np.linspace(1, hmax, 50)
    for sigma in sorted({setting.SWARMBOT["noise"], setting.VARIANTS["noise"]["noise"]}):
        mid.plot(h, -BOUND_K * sigma * np.sqrt(h), ":", color="grey", linewidth=1)
        mid.text(hmax, -BOUND_K * sigma * np.sqrt(hmax), f" -{BOUND_K:g}σ√h, σ={sigma:g}", fontsize=6, va="center")
    mid.axhline(0, color="black", linewidth=0.7)
    mid.set_xlabel("hops along the shortest-path tree")
    mid.set_ylabel("estimate − true (m): o window mean, v window min")
    mid.set_title("overestimate by hops; the noise bound dotted", fontsize=9)
    mid.legend(fontsize=7, loc="upper left", markerscale=2)
    # the world of the first swarmbot run: the shortest-path tree, robots coloured by estimate
    first = [r for r in base if r["seed"] == base[0]["seed"]]
    pos, pred = first[0]["_pos"], first[0]["_pred"]
    plots.world(right, setting.arena_40())
    for i, j in enumerate(pred):
        if j >= 0:
            right.plot(*pos[[i, j]].T, color="grey", linewidth=0.8)
    sc = right.scatter([pos[r["robot"], 0] for r in first], [pos[r["robot"], 1] for r in first],
                       c=[r["est_mean"] for r in first], s=30, cmap="viridis", zorder=3)
    for r in first:
        right.annotate(str(r["hops_tree"]), pos[r["robot"]], fontsize=6, xytext=(3, 3), textcoords="offset points")
    leader = first[0]["leader"]
    right.plot(*pos[leader], "*", color="red", markersize=12, zorder=4)
    fig.colorbar(sc, ax=right, shrink=0.8, label="estimated distance (m)")
    right.set_title(f"seed {first[0]['seed']}: shortest-path tree, hops; * leader", fontsize=9)
    plots.save(fig, path, TITLE)


def record(path: Path, quick: bool) -> None:
    world = setting.world_40(0)
    setting.record(setting.swarm(PROGRAM, world, 0), path, seconds=5.0 if quick else 15.0)
