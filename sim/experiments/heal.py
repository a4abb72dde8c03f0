"""Self-healing (Protoswarm issue 16): the rounds to first converge and the rounds to heal after a
source fails, for the library's distance-to (the self-healing gradient, docs/language.md section
11) against the paper's text (paper-distance-to), as the hops grow; gradcast and elect-leader
(whose leader fails with the source) beside them.

The swarm: standing SwarmBots at random, ten per m² (a square of side sqrt(robots / 10) m), a
1 m range, the two robots nearest opposite corners renumbered 0 and 1 and made the sources,
`(< (id) 2)`. One swarm runs all five programs side by side (the same radio, the same losses):
distance-to, paper-distance-to, gradcast of the source's id, elect-leader and distance-to the
leader. Once every one has converged, robot 0 fails (the failures variant: a fifth of the others
too, never robot 1), which is a source failing and, robot 0 being the least id, the leader
failing; every survivor must settle on its distance to robot 1 (the least surviving id of its
group: the new leader), and gradcast on robot 1's id. The size sets the hops: from 100 to 3,000
robots the longest shortest path after the failure is 5 to 34 hops.

Modes: "sync" (lockstep rounds, a perfect radio) and "async" (the SwarmBot setting,
sim/experiments/setting.py: own clocks, 5% loss, 2 cm noise), with the variants of the setting in
async (loss, noise) and failures in both. The truth is sim/experiments/truth.py's, over the live
robots: Dijkstra over their neighbour graph from the live sources (the least live id of each
component for elect-leader), its owner for gradcast. A round is right for a program when:
lockstep, every robot that reaches a source is within REL of its distance (gradcast: holds its
nearest source's id; elect-leader: exactly the least ids lead, and the distance to them within
REL); asynchronously, ASYNC_RIGHT of them are within REL plus ABS ranges, both grown with the
noise (gradcast: of the robots whose nearest source wins by a clear margin under the noise, as in
the gradcast experiment; the leaders still exactly). A program has converged at the first right round that the
SETTLE rounds after it are right too (benchmarks/heal.py's rule), counted from the start, and has
healed at the first such round counted from the failure.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from .. import layouts
from ..world import World
from . import gradcast as gc
from . import plots, setting
from .runner import Run
from .truth import Graph, bfs_hops, components, dijkstra, neighbour_graph, second_nearest

TITLE = "Self-healing: rounds to converge and to heal after a source fails, against the hops"
CLAIM = ("After a source fails the library's distance-to settles on the survivors' distances within twice "
         "the rounds its first convergence took (lockstep), where the paper's text climbs a neighbour "
         "distance at a time (the rising-value problem).")
SOURCE = "(< (id) 2)"
# the output columns, in the program's order
PROGRAMS = ("distance", "paper", "gradcast", "leader")
PROGRAM = (f"(tup (distance-to {SOURCE}) (paper-distance-to {SOURCE}) (gradcast {SOURCE} (id))"
           f" (elect-leader (id)) (distance-to (elect-leader (id))))")
LABEL = {"distance": "distance-to", "paper": "paper-distance-to", "gradcast": "gradcast",
         "leader": "elect-leader"}
VARIANTS = ("swarmbot", "loss", "noise", "failures")
SEEDS, QUICK_SEEDS = 3, 1
SIZES, QUICK_SIZES = (100, 300, 1000, 3000), (100, 300)
PARAMS: dict[str, Any] = {"robots": 1000, "mode": "sync"}
DENSITY = 10.0      # robots per m²: about 31 neighbours at a 1 m range
RANGE = 1.0
SETTLE = 10         # right rounds after the first one that count it converged
REL = 0.05          # of the true distance
# asynchronously: 99% of the robots within REL plus ABS ranges (benchmarks/heal.py's), both grown
# with the noise beyond the setting's 2 cm: min-hood takes the least of some 30 noisy sums, so the
# estimates sit low in proportion to the distance and the noise (measured at 1,000 and 3,000
# robots: 2.5% at the median and 4-5% at the 1st percentile at 2 cm, 9% and 12-14% at 5 cm, where
# the tolerance is 12.5% + 0.125 m), and a robot strays for a round now and then
ASYNC_RIGHT, ABS = 0.99, 0.05
FIRST_CAP = 300     # rounds allowed to first converge; then the failure comes regardless
# after the failure: until every program has healed, or the paper's text's rising-value bound
# (lockstep; the hops + 1 + the largest rise of a true distance over the shortest edge) times
# AFTER_FACTOR, plus AFTER_EXTRA rounds (elect-leader's successor stands in the far corner)
AFTER_FACTOR, AFTER_EXTRA = 2, 100
# "far slower": FAR times the library's healing rounds, in every run of FAR_FROM robots or more.
# Smaller swarms are a few hops across (100 robots: 5-6), where the whole rise is a few metres and
# both heal in a handful of rounds: the effect grows with the width, so it is claimed where visible
FAR, FAR_FROM = 2.0, 300
RADIO_VARIANTS = ("loss", "noise")   # a lockstep radio is perfect: asynchronous points only


def points(quick: bool) -> list[dict[str, Any]]:
    return [{"robots": n, "mode": m} for n in (QUICK_SIZES if quick else SIZES) for m in ("sync", "async")]


def applies(params: dict[str, Any], variant: str) -> bool:
    return params["mode"] == "async" or variant not in RADIO_VARIANTS


# the swarm and its truth ---------------------------------------------------------------------


def layout(n: int, seed: int) -> np.ndarray:
    """n standing SwarmBots at random, DENSITY per m², no two overlapping; the robots nearest the
    lower-left and upper-right corners renumbered 0 and 1 (swapped with those ids)."""
    side = math.sqrt(n / DENSITY)
    r = setting.SWARMBOT["radius"]
    pos = layouts.random(n, seed=seed, arena=(0.0, 0.0, side, side), margin=r, clearance=2 * r)
    for k, corner in enumerate(((0.0, 0.0), (side, side))):
        far = int(np.argmin(np.hypot(*(pos[k:] - corner).T))) + k
        pos[[k, far]] = pos[[far, k]]
    return pos


def failing(n: int, seed: int, variant: str) -> np.ndarray:
    """Who fails: robot 0 (a source and the leader); the failures variant also a FAIL_FRACTION of
    the others, chosen by the seed, never robot 1 (the other source)."""
    if variant != "failures":
        return np.array([0])
    rng = np.random.default_rng([seed, 16])
    k = round(setting.FAIL_FRACTION * n)
    return np.r_[0, 2 + np.sort(rng.choice(n - 2, size=k, replace=False))]


def truth(pos: np.ndarray, alive: np.ndarray) -> dict[str, Any]:
    """Over the live robots: the distance to the live sources (robots 0 and 1), its owner, the next
    source's distance, the hops; each component's least id and the distance to it."""
    g = neighbour_graph(pos, RANGE, alive)
    srcs = np.flatnonzero(alive[:2])
    p = dijkstra(g, srcs)
    comp = components(g)
    leaders = alive & (comp == np.arange(len(pos)))
    lead = dijkstra(g, np.flatnonzero(leaders))
    reach = np.isfinite(p.dist)
    return {"graph": g, "dist": p.dist, "owner": p.owner, "hops": p.hops, "reach": reach,
            "second": second_nearest(g, srcs, p.owner), "leaders": leaders, "lead_dist": lead.dist,
            "alive": alive.copy(), "path_hops": int(p.hops[reach].max()), "ecc": int(bfs_hops(g, srcs)[reach].max())}


def tolerance(noise: float | None) -> tuple[float, float]:
    """How far a distance may be off its truth: a fraction of it, plus metres (noise None: lockstep)."""
    if noise is None:
        return REL, 0.0
    grow = max(1.0, noise / setting.SWARMBOT["noise"])
    return REL * grow, ABS * RANGE * grow


def right(out: np.ndarray, t: dict[str, Any], noise: float | None) -> dict[str, float]:
    """Per program, the fraction of the counted robots right this round (noise None: lockstep,
    exact criteria); elect-leader's is 0 unless exactly the least ids lead."""
    reach, alive = t["reach"], t["alive"]
    rel, tol_abs = tolerance(noise)

    def near(col: int, want: np.ndarray, who: np.ndarray) -> float:
        got = out[who, col].astype(np.float64)
        ok = np.abs(got - want[who]) <= rel * want[who] + tol_abs
        return float(ok.mean()) if ok.size else 1.0

    if noise is None:
        held = reach
    else:
        _, _, held = gc.margins({k: t[k] for k in ("dist", "second", "hops")}, noise)
    ids = out[held, 2]
    leaders_ok = bool(np.array_equal(out[alive, 3] != 0, t["leaders"][alive]))
    return {"distance": near(0, t["dist"], reach), "paper": near(1, t["dist"], reach),
            "gradcast": float((ids == t["owner"][held]).mean()) if held.any() else 1.0,
            "leader": near(4, t["lead_dist"], alive & np.isfinite(t["lead_dist"])) if leaders_ok else 0.0}


def wrong(out: np.ndarray, t: dict[str, Any], noise: float | None) -> dict[str, float]:
    """For the figure: each gradient's fraction of the reachable robots off their true distance by
    more than the tolerance."""
    reach = t["reach"]
    want = t["dist"][reach]
    rel, tol_abs = tolerance(noise)
    return {k: float((np.abs(out[reach, c].astype(np.float64) - want) > rel * want + tol_abs).mean())
            for k, c in (("distance", 0), ("paper", 1))}


def settled(marks: list[bool]) -> int | None:
    """The first round (1-based) that is right with the SETTLE rounds after it (None: none is)."""
    run = 0
    for i, ok in enumerate(marks):
        run = run + 1 if ok else 0
        if run > SETTLE:
            return i - SETTLE + 1
    return None


def rising_bound(before: dict[str, Any], after: dict[str, Any]) -> tuple[float, float, int]:
    """The lockstep bound on the paper's text's healing (sim/experiments/scaling.py's): a robot
    whose shortest path ran through the dead holds a distance too short, which rises by at least
    the shortest edge a round (two robots holding each other up add their edge each round) until
    the true one, along the survivors' shortest paths in their hops + 1, takes over. The largest
    rise, the shortest edge and the bound."""
    g: Graph = after["graph"]
    c = after["reach"]
    rise = float((after["dist"][c] - before["dist"][c]).max())
    edge = float(g.w.min())
    return rise, edge, after["path_hops"] + 1 + math.ceil(rise / edge)


# the runs ------------------------------------------------------------------------------------


def world(pos: np.ndarray, run: Run) -> World:
    """The setting at a 1 m range, standing robots, lockstep or not; the variant's radio and the
    sweep on top. The failures are this experiment's own (robot 0 and, failures, a fifth), made
    once every program has converged, so not the variant's timed World event."""
    return World(layout=pos, **{**setting.SWARMBOT, "comm_range": RANGE, "max_speed": 0.0, "threads": 1,
                                "sync": run.params["mode"] == "sync", **setting.VARIANTS[run.variant], **run.world})


def run(run: Run) -> list[dict[str, Any]]:
    n, seed, sync = int(run.params["robots"]), run.seed, run.params["mode"] == "sync"
    pos = layout(n, seed)
    w = world(pos, run)
    noise = None if w.sync else float(w.noise)
    swarm = setting.swarm(PROGRAM, w, seed)
    before = truth(pos, np.ones(n, bool))
    marks: dict[str, list[bool]] = {p: [] for p in PROGRAMS}
    enough = 1.0 if sync else ASYNC_RIGHT
    first: dict[str, int | None] = dict.fromkeys(PROGRAMS)
    while swarm.round < FIRST_CAP and any(v is None for v in first.values()):
        swarm.run(rounds=1)
        for p, f in right(swarm.outputs, before, noise).items():
            marks[p].append(f >= enough)
        first = {p: settled(m) for p, m in marks.items()}
    fail_round = swarm.round
    dead = failing(n, seed, run.variant)
    swarm.fail(dead)
    alive = np.ones(n, bool)
    alive[dead] = False
    after = truth(pos, alive)
    rise, edge, bound = rising_bound(before, after)
    cap = AFTER_FACTOR * bound + AFTER_EXTRA
    marks = {p: [] for p in PROGRAMS}
    heal: dict[str, int | None] = dict.fromkeys(PROGRAMS)
    trace: list[dict[str, float]] = []
    while swarm.round - fail_round < cap and any(v is None for v in heal.values()):
        swarm.run(rounds=1)
        for p, f in right(swarm.outputs, after, noise).items():
            marks[p].append(f >= enough)
        trace.append(wrong(swarm.outputs, after, noise))
        heal = {p: settled(m) for p, m in marks.items()}
    row: dict[str, Any] = {"fail_round": fail_round, "failed": len(dead), "reachable_after": int(after["reach"].sum()),
                           "components_after": int(after["leaders"].sum()),
                           "path_hops_before": before["path_hops"], "path_hops_after": after["path_hops"],
                           "hop_ecc_before": before["ecc"], "hop_ecc_after": after["ecc"],
                           "rise_max": rise, "edge_min": edge, "rising_bound": bound, "rounds_after": len(trace)}
    for p in PROGRAMS:
        f, h = first[p], heal[p]
        row[f"first_{p}"] = math.nan if f is None else f
        row[f"heal_{p}"] = math.nan if h is None else h
        row[f"ratio_{p}"] = h / f if f is not None and h is not None else math.nan
    row["_trace"] = {k: np.array([t[k] for t in trace]) for k in (trace[0] if trace else {})}
    return [row]


# the summary ---------------------------------------------------------------------------------


def _group(rows: list[dict[str, Any]], variant: str, mode: str, n: int | None = None) -> list[dict[str, Any]]:
    return [r for r in rows if r["variant"] == variant and r["mode"] == mode and (n is None or r["robots"] == n)]


def _vals(rs: list[dict[str, Any]], key: str) -> list[float]:
    return [float(r[key]) for r in rs]


def _all_finite(rs: list[dict[str, Any]], key: str) -> bool:
    return all(math.isfinite(r[key]) for r in rs)


def summarise(rows: list[dict[str, Any]]) -> dict[str, Any]:
    by: dict[str, Any] = {}
    for variant in VARIANTS:
        for mode in ("sync", "async"):
            for n in sorted({r["robots"] for r in rows}):
                rs = _group(rows, variant, mode, n)
                if not rs:
                    continue
                s: dict[str, Any] = {"runs": len(rs), "path_hops_before": setting.stats(_vals(rs, "path_hops_before")),
                                     "path_hops_after": setting.stats(_vals(rs, "path_hops_after")),
                                     "fail_round_max": max(r["fail_round"] for r in rs)}
                for p in PROGRAMS:
                    s[p] = {**{k: setting.stats(_vals(rs, f"{k}_{p}")) for k in ("first", "heal", "ratio")},
                            "converged": sum(math.isfinite(r[f"first_{p}"]) for r in rs),
                            "healed": sum(math.isfinite(r[f"heal_{p}"]) for r in rs)}
                lib, paper = _vals(rs, "heal_distance"), _vals(rs, "heal_paper")
                s["paper_over_library"] = setting.stats([b / a if a > 0 else math.nan for a, b in zip(lib, paper)])
                if mode == "sync":
                    s["rising_bound_max"] = max(r["rising_bound"] for r in rs)
                    s["paper_within_rising_bound"] = all(r["heal_paper"] <= r["rising_bound"] for r in rs)
                    s["same_first"] = all(r["first_distance"] == r["first_paper"] for r in rs)
                by[f"{variant} {mode} n={n}"] = s
    return {"variants_summary": by, "claims": _claims(rows), "checks": _checks(rows)}


def _ratio_text(rows: list[dict[str, Any]], p: str) -> str:
    sizes = sorted({r["robots"] for r in rows})
    parts = []
    for n in sizes:
        rs = [r for r in rows if r["robots"] == n]
        f, h, q = (setting.stats(_vals(rs, f"{k}_{p}")) for k in ("first", "heal", "ratio"))
        parts.append(f"{n:,} robots {f['mean']:.1f} -> {h['mean']:.1f} rounds ({q['min']:.2f}-{q['max']:.2f}x)")
    return f"{LABEL[p]}, first convergence -> healing (healing / first, least-most): " + "; ".join(parts)


def _slower(r: dict[str, Any]) -> float:
    """How many times the library's healing rounds the paper's text took (inf: it never healed)."""
    return r["heal_paper"] / r["heal_distance"] if math.isfinite(r["heal_paper"]) else math.inf


def _far_slower(rs: list[dict[str, Any]]) -> bool:
    """In every run from FAR_FROM robots, the library healed and the paper's text took FAR times as long."""
    return all(math.isfinite(r["heal_distance"]) and _slower(r) >= FAR for r in rs if r["robots"] >= FAR_FROM)


def _slower_text(rs: list[dict[str, Any]]) -> str:
    parts = []
    for n in sorted({r["robots"] for r in rs}):
        at = [r for r in rs if r["robots"] == n]
        ratio = setting.stats(_slower(r) for r in at if math.isfinite(r["heal_distance"]))
        unhealed = sum(not math.isfinite(r["heal_paper"]) for r in at)
        parts.append(f"{n:,} robots {setting.stats(_vals(at, 'heal_paper'))['mean']:.1f} against "
                     f"{setting.stats(_vals(at, 'heal_distance'))['mean']:.1f} rounds "
                     f"({ratio['min']:.1f}-{ratio['max']:.1f}x{f', {unhealed} unhealed' if unhealed else ''})")
    return "paper-distance-to against distance-to healing: " + "; ".join(parts)


def _within(rs: list[dict[str, Any]], p: str, factor: float) -> bool:
    """Every run converged and healed, in no more than factor times its first convergence."""
    return bool(rs) and all(math.isfinite(r[f"ratio_{p}"]) and r[f"ratio_{p}"] <= factor for r in rs)


def _claims(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    claims = []
    for variant in VARIANTS:
        for mode in ("sync", "async"):
            rs = _group(rows, variant, mode)
            if not rs:
                continue
            where = f"{variant}, {'lockstep' if mode == 'sync' else 'SwarmBot setting'}"
            what = "lockstep" if mode == "sync" else "the SwarmBot setting (issue 16's goal)"
            claims.append({"claim": f"distance-to heals within 2x its first convergence, {what}",
                           "variant": f"{variant} {mode}", "holds": _within(rs, "distance", 2.0),
                           "ours": f"{_ratio_text(rs, 'distance')} ({where})"})
            if any(r["robots"] >= FAR_FROM for r in rs):
                claims.append({"claim": f"the paper's text heals far slower: at least {FAR:g}x the library's "
                                        f"rounds from {FAR_FROM} robots up",
                               "variant": f"{variant} {mode}", "holds": _far_slower(rs),
                               "ours": f"{_slower_text(rs)} ({where})"})
            if variant == "swarmbot":
                for p in ("gradcast", "leader"):
                    claims.append({"claim": f"{LABEL[p]} heals within 2x its first convergence, {what} "
                                            "(docs/language.md section 11)",
                                   "variant": f"{variant} {mode}", "holds": _within(rs, p, 2.0),
                                   "ours": f"{_ratio_text(rs, p)} ({where})"})
    return claims


def _checks(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """What the lockstep numbers must be by construction (tests/test_experiment_heal.py asserts
    them): both gradients are Bellman-Ford to the same fixed point, so they first converge in the
    same round, no later than the longest shortest path's hops + 1; the paper's text heals within
    the rising-value bound."""
    rs = [r for r in rows if r["mode"] == "sync"]
    if not rs:
        return []
    first_ok = all(r["first_distance"] == r["first_paper"] <= r["path_hops_before"] + 1 for r in rs)
    bound_ok = all(r["heal_paper"] <= r["rising_bound"] for r in rs)
    return [{"check": "lockstep: both gradients first converge in the same round, within the longest shortest "
                      "path's hops + 1",
             "ours": f"{sum(r['first_distance'] == r['first_paper'] for r in rs)} of {len(rs)} runs the same round",
             "holds": first_ok},
            {"check": "lockstep: the paper's text heals within the rising-value bound "
                      "(hops + 1 + rise / shortest edge)",
             "ours": f"at most {max(r['heal_paper'] / r['rising_bound'] for r in rs):.2f} of the bound",
             "holds": bound_ok}]


# the figure ----------------------------------------------------------------------------------


COLOUR = {"distance": "tab:blue", "paper": "tab:orange", "gradcast": "tab:green", "leader": "tab:red"}


def plot(rows: list[dict[str, Any]], summary: dict[str, Any], path: Path) -> None:
    fig, axes = plots.figure(3, 2, width=5.2, height=4.2)
    # top row: rounds against hops, lockstep and SwarmBot setting; and the ratio
    for ax, mode, what in ((axes[0], "sync", "lockstep"), (axes[1], "async", "SwarmBot setting")):
        rs = _group(rows, "swarmbot", mode)
        for p, marker in (("distance", "o"), ("paper", "s")):
            for kind, hops, style in (("first", "path_hops_before", "--"), ("heal", "path_hops_after", "-")):
                _line(ax, rs, hops, f"{kind}_{p}", COLOUR[p], marker, style,
                      f"{LABEL[p]}, {'first convergence' if kind == 'first' else 'healing'}")
        ax.set_xlabel("hops (longest shortest path: before the failure for the first convergence, after for healing)",
                      fontsize=7)
        ax.set_ylabel("rounds")
        ax.set_title(f"{what}: rounds to converge (dashed) and to heal (solid)", fontsize=9)
        ax.legend(fontsize=6)
        ax.grid(True, linewidth=0.3)
    ax = axes[2]
    for mode, style in (("sync", "-"), ("async", "--")):
        rs = _group(rows, "swarmbot", mode)
        for p in ("distance", "gradcast", "leader"):
            _line(ax, rs, "path_hops_after", f"ratio_{p}", COLOUR[p], "o" if mode == "sync" else "s", style,
                  f"{LABEL[p]}, {'lockstep' if mode == 'sync' else 'SwarmBot'}")
    ax.axhline(2.0, color="black", linewidth=0.8, linestyle=":")
    ax.text(ax.get_xlim()[0], 2.0, " 2x", fontsize=7, va="bottom")
    ax.set_xlabel("hops after the failure")
    ax.set_ylabel("healing rounds / first convergence rounds")
    ax.set_title("the self-healing library: healing over first convergence", fontsize=9)
    ax.legend(fontsize=6)
    ax.grid(True, linewidth=0.3)
    # bottom row: the error after the failure at the largest size, lockstep and SwarmBot; the variants
    n = max(r["robots"] for r in rows)
    for ax, mode, what in ((axes[3], "sync", "lockstep"), (axes[4], "async", "SwarmBot setting")):
        rs = sorted(_group(rows, "swarmbot", mode, n), key=lambda r: r["seed"])
        for p in ("distance", "paper"):
            for k, r in enumerate(rs):
                tr = r["_trace"]
                if not tr:
                    continue
                x = np.arange(1, len(tr[p]) + 1)
                ax.plot(x, 100 * tr[p], color=COLOUR[p], linewidth=1, alpha=1 if k == 0 else 0.4,
                        label=LABEL[p] if k == 0 else None)
        ax.set_xscale("log")
        ax.set_xlabel("rounds after robot 0 fails")
        ax.set_ylabel("% of robots off their true distance")
        ax.set_title(f"{what}, {n:,} robots: robots wrong after the failure (each seed)", fontsize=9)
        ax.legend(fontsize=7)
        ax.grid(True, linewidth=0.3)
    ax = axes[5]
    names = [(v, m) for v in VARIANTS for m in ("sync", "async") if _group(rows, v, m, n)]
    x = np.arange(len(names))
    width = 0.2
    for k, (p, kind) in enumerate((("distance", "first"), ("distance", "heal"), ("paper", "heal"))):
        vals = [setting.stats(_vals(_group(rows, v, m, n), f"{kind}_{p}"))["mean"] for v, m in names]
        bars = ax.bar(x + (k - 1) * width, vals, width, color=COLOUR[p], alpha=0.5 if kind == "first" else 1.0,
                      label=f"{LABEL[p]}, {'first convergence' if kind == 'first' else 'healing'}")
        ax.bar_label(bars, [f"{v:.0f}" for v in vals], fontsize=6, padding=1)
    ax.set_xticks(x, [f"{v}\n{'lockstep' if m == 'sync' else 'async'}" for v, m in names], fontsize=7)
    ax.set_ylabel(f"rounds, mean over seeds ({n:,} robots)")
    ax.set_title("every variant: first convergence and healing", fontsize=9)
    ax.legend(fontsize=6)
    plots.save(fig, path, TITLE)


def _line(ax: Any, rs: list[dict[str, Any]], xkey: str, ykey: str, colour: str, marker: str, style: str,
          label: str) -> None:
    """Each run a faint point; the mean over seeds per size a line, at the mean hops."""
    ok = [r for r in rs if math.isfinite(r[ykey])]
    ax.scatter([r[xkey] for r in ok], [r[ykey] for r in ok], s=8, color=colour, alpha=0.35, marker=marker,
               linewidths=0)
    sizes = sorted({r["robots"] for r in ok})
    xs = [np.mean([r[xkey] for r in ok if r["robots"] == n]) for n in sizes]
    ys = [np.mean([r[ykey] for r in ok if r["robots"] == n]) for n in sizes]
    ax.plot(xs, ys, style, marker=marker, color=colour, markersize=4, linewidth=1.2, label=label)


def record(path: Path, quick: bool) -> None:
    """1,000 robots (quick: 300) in the SwarmBot setting, robot 0 failing at 5 s: column 0, the
    library's distance-to, heals from the far corner."""
    n = 300 if quick else 1000
    w = World(layout=layout(n, 0), **{**setting.SWARMBOT, "comm_range": RANGE, "max_speed": 0.0,
                                      "events": [(5.0, "fail", [0])]})
    setting.record(setting.swarm(PROGRAM, w, 0), path, seconds=10.0 if quick else 20.0)
