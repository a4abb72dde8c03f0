"""Scaling: the same programs at 40, 1,000, 10,000 and 100,000 robots (one per m² at random, a
2 m range): the rounds until every robot's output stops changing and equals the ground truth, the
hop diameter of the neighbour graph beside them, the simulator's speed (robot-rounds per second,
one thread, one run) and its memory per robot.

Programs: distance-to from robot 0 (Dijkstra), gradcast from five sources chosen by the seed
(Dijkstra's owner), and elect-leader (the least id of each component), with the library's
default 5 s cap on news age and with 60 s; all three heal (the library's heal-gradient). Modes:
"sync" (lockstep rounds, a perfect radio: exact convergence rounds, compared with the hops of the
shortest paths) and "async" (the SwarmBot setting at a 2 m range: own clocks, 5% loss, 2 cm noise;
converged once 99% of the robots are right in every later round: distance within a tolerance of
the truth; the leader's output the truth, and every component's true leader holding it in every
such round, the tolerance being for false leaders: asynchronously a follower now and then thinks
itself the leader for a round or a few, which the run measures after convergence and reports,
false_*), the latter to 10,000 robots only (100,000 asynchronous robots run at under 1 M robot-rounds/s: minutes a
program). The mode is a point of the grid; the runner's variants change the world on top of it:
10% loss and 5 cm noise (asynchronous points only: a lockstep radio is perfect), and failures
(both modes): once every run has converged, 20% of the robots fail (an event of the World, chosen
by the seed; distance-to's spare its source, elect-leader's include the leader: failing), and the
run goes on until the outputs settle on the survivors' ground truth (their neighbour graph, live
sources only), against a bound on the rounds that takes (after_failure): for the leader, the
failure's news down the old leader's tree and the new leader's news across its group, a hop a
round each, plus the radio's timeout and elect-leader's patience; never its news cap.
The simulator's speed is timed in the swarmbot variant only.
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
VARIANTS = ("swarmbot", "loss", "noise", "failures")
SEEDS, QUICK_SEEDS = 3, 2
PARAMS: dict[str, Any] = {"robots": 1000, "program": "distance", "mode": "sync", "sources": 5}
RANGE = 2.0
# the radio variants change nothing in lockstep (a perfect radio): asynchronous points only
RADIO_VARIANTS = ("loss", "noise")
# the 5 s leader never settles in lockstep beyond 1,000 robots: its cap on news age is 50 hops
# there (news ages a period a hop) and the groups are wider (at 10,000, seed 0: right at round 50,
# 7 false leaders from round 100 on): no failures there, where there is no convergence to recover
LEADER_SYNC_MAX = 1000
# elect-leader's patience (compiler/library.proto: rounds without support before a robot is its
# own candidate again), a term of the bound on re-election
PATIENCE = 2
# async leader: rounds watched after convergence (at least) to count the false leaders
WATCH = 100
# A run ends QUIET rounds after the outputs last changed (sync) or were last under ASYNC_RIGHT
# right (async), but not before twice (sync) or once (async) the longest shortest path's hops plus
# QUIET: a false leader can sit unchallenged for tens of rounds while nothing else changes
QUIET = 20
# async: the fraction of robots right that counts as converged (the leader: and every true leader
# holding it, the one robot whose output a (re-)election changes)
ASYNC_RIGHT = 0.99
# async distance tolerance: a quarter of the range plus 2% (noise biases min-hood low by ~0.6%;
# a neighbour dropping out for a round sends a robot along its second-best path for that round),
# the 2% growing with the noise beyond the setting's 2 cm (min-hood takes the least of noisier
# sums: at 10,000 robots 0.5% low at the median and 1.1% at the 1st percentile at 2 cm, 2.0% and
# 3.2% at 5 cm, so 5% there)
TOL_ABS, TOL_REL = 0.25 * RANGE, 0.02
SPEED_ROBOT_ROUNDS = 5e6   # the timed block after convergence


def points(quick: bool) -> list[dict[str, Any]]:
    return [{"robots": n, "program": p, "mode": m} for n in (QUICK_SIZES if quick else SIZES) for p in PROGRAMS
            for m in ("sync", "async") if m == "sync" or n <= ASYNC_MAX]


def applies(params: dict[str, Any], variant: str) -> bool:
    """Whether a variant runs at a point: loss and noise asynchronously, failures wherever the
    program converges without them."""
    if variant in RADIO_VARIANTS:
        return params["mode"] == "async"
    if variant == "failures":
        return not (params["program"] == "leader" and params["mode"] == "sync" and params["robots"] > LEADER_SYNC_MAX)
    return True


def source(program: str, srcs: np.ndarray) -> str:
    if program == "gradcast":
        return f"(gradcast {gc.source_expr(srcs)} (id))"
    return PROGRAMS[program]


def truth(program: str, g: Graph, srcs: np.ndarray) -> dict[str, Any]:
    """The program's right answer per robot, which robots count, and the hops that bound the
    convergence: the sources' hop eccentricity (the last robot's hops from its nearest source)
    and the hops of the longest shortest path (lockstep Bellman-Ford settles in that many). Over
    the live robots of g (srcs: live sources only); robots not alive never count."""
    if program == "distance":
        p = dijkstra(g, srcs)
        return {"value": p.dist, "count": np.isfinite(p.dist), "ecc": int(bfs_hops(g, srcs).max()),
                "depth": int(p.hops.max()), "sources": len(srcs)}
    if program == "gradcast":
        p = dijkstra(g, srcs)
        reach = np.isfinite(p.dist)
        return {"value": p.owner.astype(np.float64), "count": reach, "ecc": int(bfs_hops(g, srcs)[reach].max()),
                "depth": int(p.hops[reach].max()), "sources": len(srcs),
                "t": {"owner": p.owner, "dist": p.dist, "hops": p.hops, "second": second_nearest(g, srcs, p.owner)}}
    comp = components(g)
    leaders = np.unique(comp[comp >= 0])
    ecc = int(bfs_hops(g, leaders).max())   # the least id's news settles the election: no other path
    # tree: the hops of the leaders' shortest-path trees, down which the news of their failure goes
    tree = int(dijkstra(g, leaders).hops.max())
    return {"value": (comp == np.arange(g.n)).astype(np.float64), "count": g.alive.copy(),
            "ecc": ecc, "depth": ecc, "sources": len(leaders), "comp": comp, "tree": tree,
            "lead": comp == np.arange(g.n)}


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
        rel = TOL_REL * max(1.0, noise / setting.SWARMBOT["noise"])
        return np.abs(o - v[c]) <= TOL_ABS + rel * v[c]
    return out[c] == v[c]


def settle(swarm: Any, program: str, mode: str, t: dict[str, Any], noise: float, least: int, cap: int,
           end: int | None = None, strict: bool = False) -> dict[str, Any]:
    """Run round by round until the outputs settle, not before round `least` nor after `cap` (or,
    given `end`, to round `end` exactly): in lockstep, until no counted robot's output has changed
    for QUIET rounds (strict: and every one is right); asynchronously, until ASYNC_RIGHT of them have
    been right (the leader: and every true leader leads) for QUIET rounds. Whether it converged and
    in how many rounds from the start (sync: the last change; async: the first round of the right
    run to the end); the leader asynchronously: its false leaders in the rounds from then on."""
    start, count, sync = swarm.round, t["count"], mode == "sync"
    enough = 1.0 if sync else ASYNC_RIGHT
    leader = program.startswith("leader")
    prev = swarm.outputs[:, 0].copy()
    last, quiet = start, 0
    fractions: list[float] = []
    false: list[np.ndarray] = []    # the leader, async: each round's false leaders
    while swarm.round < end if end is not None else swarm.round < cap and (quiet < QUIET or swarm.round < least):
        swarm.run(rounds=1)
        out = swarm.outputs[:, 0]
        if sync:
            changed = bool(((out != prev) & ~(np.isnan(out) & np.isnan(prev)))[count].any())
            last = swarm.round if changed else last
            prev = out.copy()
            quiet = quiet + 1 if not changed and (not strict or right(program, mode, out, t, noise).all()) else 0
        else:
            ok = right(program, mode, out, t, noise)
            # the leader: a round short of a true leader counts as no robot right
            led = not leader or bool((out[t["lead"]] == 1).all())
            fractions.append((float(ok.mean()) if ok.size else 1.0) if led else 0.0)
            if leader:
                false.append(count & (t["value"] == 0) & (out == 1))
            quiet = quiet + 1 if fractions[-1] >= enough else 0
    ok = right(program, mode, swarm.outputs[:, 0], t, noise)
    got: dict[str, Any] = {"right_end": float(ok.mean()) if ok.size else 1.0, "wrong_end": int((~ok).sum())}
    if sync:
        # converged: quiet for QUIET rounds with every counted robot right; the round is the last change
        conv = quiet >= QUIET and bool(ok.all())
        return {**got, "converged": conv, "rounds": last - start if conv else math.nan}
    f = np.array(fractions)
    bad = np.flatnonzero(f < enough)
    conv = quiet >= QUIET
    first = int(bad[-1]) + 2 if len(bad) else 1   # rounds count from 1: fractions[i] is round start + i + 1
    if leader and conv:
        # the election is over at the first round every robot is right (99% come far sooner: a
        # robot stops leading once it hears any lesser id); from then on, the tolerance
        whole_rounds = np.flatnonzero(f[first - 1:] == 1.0)
        conv = len(whole_rounds) > 0
        first += int(whole_rounds[0]) if conv else 0
    all_bad = np.flatnonzero(f < 1.0)
    got.update(converged=conv, rounds=first if conv else math.nan,
               rounds_all=(int(all_bad[-1]) + 2 if len(all_bad) else 1) if conv and f[-1] == 1.0 else math.nan,
               right_after=float(f[first - 1:].mean()) if conv else math.nan)
    if leader:
        watched = false[first - 1:] if conv else []
        got.update(false_leaders_end=int(false[-1].sum()) if false else 0, **flicker(watched, int(count.sum())))
    return got


def flicker(false: list[np.ndarray], counted: int) -> dict[str, Any]:
    """The false leaders of the rounds given (async, once converged): the rounds watched, the
    fraction of them with any, the most in one round, the false leader-rounds per robot-round,
    and the most rounds in a row one robot was a false leader (within the rounds given)."""
    if not false:
        return {"false_watched": 0, "false_rounds": math.nan, "false_max": 0, "false_rate": math.nan,
                "false_spell": 0}
    m = np.array(false)
    run_len, spell = np.zeros(m.shape[1], np.int64), 0
    for row in m:
        run_len = (run_len + 1) * row
        spell = max(spell, int(run_len.max()))
    per = m.sum(axis=1)
    return {"false_watched": len(m), "false_rounds": float((per > 0).mean()), "false_max": int(per.max()),
            "false_rate": float(per.mean() / max(counted, 1)), "false_spell": spell}


def failing(program: str, n: int, seed: int) -> np.ndarray | None:
    """Who fails: the seed's FAIL_FRACTION of the robots (gradcast: the World's own fraction event,
    None here); distance-to's spare its only source (robot 0), whose death leaves no finite
    distance to converge to; elect-leader's include the leader (robot 0, the least id), so that
    every run measures a re-election."""
    if program == "gradcast":
        return None
    rng = np.random.default_rng([seed, 100])
    k = round(setting.FAIL_FRACTION * n)
    others = 1 + np.sort(rng.choice(n - 1, size=k if program == "distance" else k - 1, replace=False))
    return others if program == "distance" else np.r_[0, others]


def run(run: Run) -> list[dict[str, Any]]:
    n, seed, program, mode = int(run.params["robots"]), run.seed, run.params["program"], run.params["mode"]
    failures = run.variant == "failures"
    pos = setting.scattered(n, seed)
    srcs = gc.sources(n, int(run.params["sources"]), seed)
    # the setting and the sweep; the variant on top, below (failures: once the truth says when)
    plain = World(layout=pos, **{**setting.SWARMBOT, "comm_range": RANGE, "sync": mode == "sync", "threads": 1,
                                 **run.world})
    clock = time.perf_counter()
    g = neighbour_graph(pos, plain.comm_range)
    t = truth(program, g, srcs if program == "gradcast" else np.array([0]))
    diameter = hop_diameter(g)
    truth_seconds = time.perf_counter() - clock
    # failures: once the lockstep bound (the longest shortest path's hops + 1) and twice QUIET
    # rounds have passed, by when every run has converged and stayed so for QUIET rounds
    fail_round = t["depth"] + 1 + 2 * QUIET if failures else None
    fail_at = fail_round * float(plain.period) if fail_round is not None else None
    world = plain.replace(**run.overrides(fail_at))
    if failures and (ids := failing(program, n, seed)) is not None:
        world = world.replace(events=[(fail_at, "fail", ids)])
    swarm = setting.swarm(source(program, srcs), world, seed)
    noise = 0.0 if mode == "sync" else float(world.noise)
    least = (2 if mode == "sync" else 1) * t["depth"] + QUIET
    least += WATCH if program.startswith("leader") and mode == "async" else 0
    clock = time.perf_counter()
    got = settle(swarm, program, mode, t, noise, least, max(3 * diameter + 50, least + QUIET), end=fail_round)
    row: dict[str, Any] = {"robots_counted": int(t["count"].sum()), "hop_diameter": diameter, "hop_ecc": t["ecc"],
                           "path_hops": t["depth"], "sources_truth": t["sources"], **got}
    if program.startswith("leader"):
        lead = swarm.outputs[:, 0] == 1
        row.update(leaders=int(lead.sum()), leaders_true=int(lead[t["lead"]].sum()))
    if failures:
        # before the failure, as the other variants; after it, against the survivors' truth
        row.update(converged_before=row["converged"], right_end_before=row.pop("right_end"),
                   wrong_end_before=row.pop("wrong_end"))
        row.update(after_failure(swarm, program, mode, t, noise, pos, srcs, world, fail_round))
        row["converged"] = row["converged_before"] and row["converged_after"]
    row.update(rounds_run=int(swarm.round), truth_seconds=truth_seconds, loop_seconds=time.perf_counter() - clock)
    mem = swarm.memory_breakdown()
    row.update(bytes_per_robot=mem["total"], vm_bytes=mem["vm"], radio_bytes=mem["radio"],
               neighbour_bytes=mem["neighbours"], degree_mean=len(g.nbr) / n)
    if run.variant == "swarmbot":
        # the simulator's speed: a block of rounds in one call, after the run (nothing read between)
        block = max(10, math.ceil(SPEED_ROBOT_ROUNDS / n / (10 if run.quick else 1)))
        clock = time.perf_counter()
        swarm.run(rounds=block)
        sim = time.perf_counter() - clock
        row.update(speed_rounds=block, speed_seconds=sim, robot_rounds_per_s=n * block / sim)
    return [row]


def after_failure(swarm: Any, program: str, mode: str, t: dict[str, Any], noise: float, pos: np.ndarray,
                  srcs: np.ndarray, world: World, fail_round: int) -> dict[str, Any]:
    """The failures variant once its robots have failed: the survivors' ground truth (live sources
    only), the bound on the rounds to settle on it, and the rounds it took."""
    alive = np.asarray(swarm.alive, bool)
    clock = time.perf_counter()
    g = neighbour_graph(pos, world.comm_range, alive)
    live = srcs[alive[srcs]] if program == "gradcast" else np.array([0])
    t2 = truth(program, g, live)
    diameter = hop_diameter(g)
    seconds = time.perf_counter() - clock
    row: dict[str, Any] = {
        "fail_round": fail_round, "alive_after": int(alive.sum()), "robots_counted_after": int(t2["count"].sum()),
        "hop_diameter_after": diameter, "hop_ecc_after": t2["ecc"], "path_hops_after": t2["depth"],
        "sources_truth_after": t2["sources"], "truth_after_seconds": seconds}
    if program.startswith("leader"):
        # survivors in a group of two or more whose least id changed (all: the leader fails) re-elect.
        # The healing elect-leader: the dead leader's neighbours drop it after the radio's timeout,
        # lose their support and refuse its news; that news of the failure goes down its old
        # shortest-path tree a hop a round (tree: its hops); a robot left without support for
        # PATIENCE rounds is its own candidate, and the new least id's news crosses its group a hop a
        # round (its hop eccentricity). In lockstep nothing changes before the radio drops the dead
        # and the new leader goes PATIENCE rounds unsupported first; asynchronously news crosses
        # several hops a round, so no lower bound, and a round more for the robots' phases. The
        # news cap (`timeout`) plays no part: a last resort, not reached here (docs/language.md 11).
        comp = t2["comp"]
        sizes = np.bincount(comp[alive], minlength=len(alive))
        row["reelect"] = int((alive & (comp != t["comp"]) & (sizes[np.maximum(comp, 0)] > 1)).sum())
        sync = mode == "sync"
        radio = round(float(world.timeout if world.timeout is not None else world.period * (1 if sync else 3))
                      / float(world.period))
        row.update(radio_rounds=radio, tree_hops=t["tree"],
                   bound_low=radio + PATIENCE if sync and row["reelect"] else 0,
                   bound_after=radio + t["tree"] + PATIENCE + t2["ecc"] + 1 + (0 if sync else 1))
    else:
        # the rising-value bound: the robots whose shortest path went through the dead (or from a
        # dead source) hold distances too short, which rise by at least the shortest edge a round
        # (two robots holding each other's stale distance add their edge each round) until the
        # true ones, found along the survivors' shortest paths in their hops + 1, take over
        d0 = t["value"] if program == "distance" else t["t"]["dist"]
        d1 = t2["value"] if program == "distance" else t2["t"]["dist"]
        c = t2["count"]
        rise, edge = (float((d1[c] - d0[c]).max()) if c.any() else 0.0), float(g.w.min())
        row.update(live_sources=len(live), rise_max=rise, edge_min=edge, bound_low=0,
                   bound_after=t2["depth"] + 1 + math.ceil(rise / edge))
    least = fail_round + t2["depth"] + QUIET
    got = settle(swarm, program, mode, t2, noise, least, fail_round + row["bound_after"] + 2 * QUIET + 50, strict=True)
    row.update(converged_after=got["converged"], rounds_after_failure=got["rounds"],
               right_end=got["right_end"], wrong_end=got["wrong_end"])
    if program.startswith("leader"):
        lead = swarm.outputs[:, 0] == 1
        row.update(leaders_after=int(lead[alive].sum()), leaders_true_after=int(lead[t2["lead"]].sum()),
                   **{f"{k}_after": v for k, v in got.items() if k.startswith("false_")})
    if mode == "async":
        row.update(rounds_all_after_failure=got["rounds_all"], right_after_failure=got["right_after"])
    return row


def _mean(rs: list[dict[str, Any]], k: str) -> float:
    v = [r[k] for r in rs if k in r and not (isinstance(r[k], float) and math.isnan(r[k]))]
    return float(np.mean(v)) if v else float("nan")


def _group(rows: list[dict[str, Any]], variant: str, mode: str, program: str, n: int) -> list[dict[str, Any]]:
    return [r for r in rows if r["variant"] == variant and r["mode"] == mode and r["program"] == program
            and r["robots"] == n]


def summarise(rows: list[dict[str, Any]]) -> dict[str, Any]:
    by: dict[str, Any] = {}
    claims = []
    for variant in VARIANTS:
        for mode in ("sync", "async"):
            for program in PROGRAMS:
                for n in sorted({r["robots"] for r in rows}):
                    rs = _group(rows, variant, mode, program, n)
                    if not rs:
                        continue
                    key = f"{variant} {mode} {program} n={n}"
                    by[key] = s = _summary(rs, variant, mode, program)
                    claims.append(_claim(s, key, variant, program))
    return {"variants_summary": by, "claims": claims}


def _summary(rs: list[dict[str, Any]], variant: str, mode: str, program: str) -> dict[str, Any]:
    conv = [r for r in rs if r["converged"]]
    before = [r for r in rs if r.get("converged_before", r["converged"])]
    s: dict[str, Any] = {"runs": len(rs), "converged": len(conv), "rounds_mean": _mean(before, "rounds"),
                         "rounds_max": max((r["rounds"] for r in before), default=float("nan")),
                         "hop_diameter_mean": _mean(rs, "hop_diameter"), "hop_ecc_mean": _mean(rs, "hop_ecc"),
                         "path_hops_mean": _mean(rs, "path_hops"), "right_end_min": min(r["right_end"] for r in rs),
                         "bytes_per_robot": _mean(rs, "bytes_per_robot"), "vm_bytes": _mean(rs, "vm_bytes"),
                         "degree_mean": _mean(rs, "degree_mean")}
    if variant == "swarmbot":
        s["robot_rounds_per_s"] = _mean(rs, "robot_rounds_per_s")
    if mode == "sync" and before:
        # lockstep: no later than the longest shortest path's hops + 1, and a value travels a hop
        # a round, so no sooner than the sources' eccentricity (but a robot stops thinking itself
        # the leader once it hears any lesser id)
        low = 0 if program.startswith("leader") else 1
        s["within_hops"] = all(low * r["hop_ecc"] <= r["rounds"] <= r["path_hops"] + 1 for r in before)
    if program.startswith("leader"):
        s["leaders_max"] = max(r["leaders"] for r in rs)
        s["components_max"] = max(r["sources_truth"] for r in rs)
        # every true leader leads at the end (lockstep: and no other robot)
        s["leaders_right"] = all(r["leaders_true"] == r["sources_truth"] and
                                 (mode == "async" or r["leaders"] == r["sources_truth"]) for r in rs)
        if mode == "async":
            s.update(_false(rs, ""))
    if mode == "async":
        s["right_after_mean"] = _mean(rs, "right_after")
    if variant == "failures":
        after = [r for r in rs if r["converged_after"]]
        s.update(converged_before=len(before), converged_after=len(after),
                 rounds_after_mean=_mean(after, "rounds_after_failure"),
                 rounds_after_min=min((r["rounds_after_failure"] for r in after), default=float("nan")),
                 rounds_after_max=max((r["rounds_after_failure"] for r in after), default=float("nan")),
                 bound_low_min=min(r["bound_low"] for r in rs), bound_after_max=max(r["bound_after"] for r in rs),
                 within_bound=all(r["bound_low"] <= r["rounds_after_failure"] <= r["bound_after"] for r in after),
                 alive_min=min(r["alive_after"] for r in rs), path_hops_after_mean=_mean(rs, "path_hops_after"),
                 hop_diameter_after_mean=_mean(rs, "hop_diameter_after"))
        if program.startswith("leader"):
            s.update(reelect_min=min(r["reelect"] for r in rs), leaders_after_max=max(r["leaders_after"] for r in rs),
                     components_after_max=max(r["sources_truth_after"] for r in rs),
                     tree_hops_mean=_mean(rs, "tree_hops"), hop_ecc_after_mean=_mean(rs, "hop_ecc_after"))
            s["leaders_right"] = s["leaders_right"] and all(
                r["leaders_true_after"] == r["sources_truth_after"] and
                (mode == "async" or r["leaders_after"] == r["sources_truth_after"]) for r in rs)
            if mode == "async":
                s.update({f"{k}_after": v for k, v in _false(rs, "_after").items()})
        else:
            s.update(live_sources_min=min(r["live_sources"] for r in rs),
                     rise_max=max(r["rise_max"] for r in rs), edge_min=min(r["edge_min"] for r in rs))
    return s


def _false(rs: list[dict[str, Any]], after: str) -> dict[str, Any]:
    """The async leader's false leaders over its runs' watched rounds (after: after the failure)."""
    watched = sum(r[f"false_watched{after}"] for r in rs)
    return {"false_watched": watched,
            "false_rounds": sum(r[f"false_rounds{after}"] * r[f"false_watched{after}"] for r in rs
                                if r[f"false_watched{after}"]) / watched if watched else math.nan,
            "false_max": max(r[f"false_max{after}"] for r in rs),
            "false_spell": max(r[f"false_spell{after}"] for r in rs),
            "false_rate": _mean(rs, f"false_rate{after}")}


def _claim(s: dict[str, Any], key: str, variant: str, program: str) -> dict[str, Any]:
    how = (f"{s['rounds_mean']:.1f} rounds (hop eccentricity {s['hop_ecc_mean']:.1f}, path hops "
           f"{s['path_hops_mean']:.1f}, diameter {s['hop_diameter_mean']:.1f})" if s["converged"] else "never")
    extra = (f"; {s['leaders_max']} leaders for {s['components_max']} components at most at the end, "
             f"every true leader leading: {s['leaders_right']}" if program.startswith("leader") else "")
    if "false_watched" in s:
        extra += (f"; false leaders in {s['false_rounds']:.1%} of the {s['false_watched']} rounds watched once "
                  f"converged, at most {s['false_max']} at once and {s['false_spell']} rounds in a row, "
                  f"{s['false_rate']:.2e} of the robot-rounds")
    holds = s["converged"] == s["runs"] and s.get("within_hops", True) and s.get("leaders_right", True)
    if variant == "swarmbot":
        ours = (f"{s['converged']} of {s['runs']} runs converged, {how}{extra}; "
                f"{s['robot_rounds_per_s'] / 1e6:.2f} M robot-rounds/s, {s['bytes_per_robot']:.0f} B per robot")
    elif variant != "failures":
        ours = f"{s['converged']} of {s['runs']} runs converged, {how}{extra} ({variant})"
    else:
        holds = holds and s["within_bound"]
        ours = (f"{s['converged_before']} of {s['runs']} runs converged before the failure ({how}), "
                f"{s['converged_after']} re-converged on the {s['alive_min']}+ survivors' truth "
                f"{s['rounds_after_mean']:.1f} rounds after it ({s['rounds_after_min']}-{s['rounds_after_max']}; "
                f"bound {s['bound_low_min']}-{s['bound_after_max']}, within it: {s['within_bound']}); at the "
                f"end at least {s['right_end_min']:.4f} of them right{extra}")
        if "false_watched_after" in s:
            ours += (f"; after it false leaders in {s['false_rounds_after']:.1%} of the {s['false_watched_after']} "
                     f"rounds watched once re-converged, at most {s['false_max_after']} at once")
    return {"claim": CLAIM, "variant": key, "holds": holds, "ours": ours}


STYLE = {"distance": "tab:blue", "gradcast": "tab:green", "leader": "tab:red", "leader-60s": "tab:purple"}
HATCH = {"swarmbot": "", "loss": "//", "noise": "..", "failures": "xx"}


def plot(rows: list[dict[str, Any]], summary: dict[str, Any], path: Path) -> None:
    from matplotlib.patches import Patch

    fig, (conv_ax, speed_ax, var_ax, fail_ax) = plots.figure(2, 2, width=6.5)
    sizes = sorted({r["robots"] for r in rows})
    by = summary["variants_summary"]
    for mode, marker, dash in (("sync", "o", "-"), ("async", "s", "--")):
        for program, colour in STYLE.items():
            got = [(n, by[k]) for n in sizes if (k := f"swarmbot {mode} {program} n={n}") in by]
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
            # after the failure: the rounds to re-converge, and the bound
            got = [(n, by[k]) for n in sizes if (k := f"failures {mode} {program} n={n}") in by]
            if got:
                ns = [n for n, s in got]
                mean = np.array([s["rounds_after_mean"] for _, s in got])
                spread = [mean - [s["rounds_after_min"] for _, s in got],
                          [s["rounds_after_max"] for _, s in got] - mean]
                fail_ax.errorbar(ns, mean, yerr=spread, fmt=dash, marker=marker, color=colour, markersize=4,
                                 capsize=2, linewidth=1, label=f"{program}, {mode}")
                fail_ax.plot(ns, [s["bound_after_max"] for _, s in got], ":", color=colour, linewidth=0.8)
    diam = [np.mean([r["hop_diameter"] for r in rows if r["robots"] == n]) for n in sizes]
    conv_ax.plot(sizes, diam, ":", color="black", marker="^", markersize=5, label="hop diameter")
    for ax in (conv_ax, speed_ax, fail_ax):
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("robots")
        ax.grid(True, which="major", linewidth=0.3)
    conv_ax.set_ylabel("rounds to converge (mean over seeds)")
    conv_ax.set_title("convergence, swarmbot (x at 1: some run never converged)", fontsize=9)
    conv_ax.legend(fontsize=6, ncol=2)
    speed_ax.set_ylabel("robot-rounds per second (one thread)")
    speed_ax.set_title("the simulator's speed (a single timed run each)", fontsize=9)
    speed_ax.legend(fontsize=6, ncol=2)
    fail_ax.set_ylabel("rounds to re-converge after the failure (mean)")
    fail_ax.set_title("20% of the robots fail once converged: mean, min-max; dotted: the bound", fontsize=9)
    fail_ax.legend(fontsize=6, ncol=2)
    # asynchronous convergence per variant, side by side (failures: before the failure)
    groups = [(program, n) for n in sizes for program in PROGRAMS if f"swarmbot async {program} n={n}" in by]
    width = 0.8 / len(VARIANTS)
    for k, variant in enumerate(VARIANTS):
        vals = [by.get(f"{variant} async {p} n={n}", {}).get("rounds_mean", np.nan) for p, n in groups]
        var_ax.bar(np.arange(len(groups)) + (k - (len(VARIANTS) - 1) / 2) * width, vals, width,
                   color=[STYLE[p] for p, _ in groups], hatch=HATCH[variant], edgecolor="white", linewidth=0.3,
                   label=variant)
    var_ax.set_xticks(np.arange(len(groups)), [f"{p}\n{n:,}" for p, n in groups], fontsize=5.5)
    var_ax.set_ylabel("rounds to converge, asynchronous (mean)")
    var_ax.set_title("the SwarmBot setting, 10% loss, 5 cm noise, failures (before them)", fontsize=9)
    var_ax.legend(handles=[Patch(facecolor="grey", edgecolor="white", hatch=HATCH[v], label=v) for v in VARIANTS],
                  fontsize=6)
    var_ax.grid(True, axis="y", linewidth=0.3)
    plots.save(fig, path, TITLE)


def record(path: Path, quick: bool) -> None:
    n = 1000
    world = World(layout=setting.scattered(n, 0), **{**setting.SWARMBOT, "comm_range": RANGE})
    setting.record(setting.swarm(PROGRAMS["distance"], world, 0), path, seconds=5.0 if quick else 10.0)
