"""psc experiment heal --quick: the library's distance-to against the paper's text, first
convergence and healing after robot 0 (a source, and the leader) fails, at 100 and 300 robots,
lockstep and in the SwarmBot setting. The rounds are checked against what the truth
(sim/experiments/truth.py, itself tests/test_experiment_truth.py's) says they must be, and each
claim against the rows it is computed from."""

from __future__ import annotations

import math

import numpy as np
from test_experiments import run_quick

from protoswarm.sim.experiments import heal
from protoswarm.sim.experiments.truth import bfs_hops, neighbour_graph


def numbers(row: dict[str, str]) -> dict[str, object]:
    out: dict[str, object] = {}
    for k, v in row.items():
        try:
            out[k] = float(v)
        except ValueError:
            out[k] = v
    return out


def test_heal_quick_rounds_follow_the_truth_and_the_claims_follow_the_rows(tmp_path):
    table, doc = run_quick(tmp_path, "heal")
    rows = [numbers(r) for r in table]
    assert sorted((r["variant"], r["mode"], int(r["robots"])) for r in rows) == sorted(
        (v, m, n) for n in (100, 300) for m in ("sync", "async") for v in heal.VARIANTS
        if m == "async" or v not in ("loss", "noise"))
    for r in rows:
        n = int(r["robots"])
        # robot 0 fails (failures: a fifth of the others too); its corner is now farther from a source
        assert r["failed"] == (1 + round(0.2 * n) if r["variant"] == "failures" else 1)
        assert r["path_hops_after"] > r["path_hops_before"] >= r["hop_ecc_before"] >= 3
        if r["variant"] != "failures":
            assert r["reachable_after"] == n - 1 and r["components_after"] == 1
        for p in heal.PROGRAMS:   # every program converged and healed in every run
            assert math.isfinite(r[f"first_{p}"]) and math.isfinite(r[f"heal_{p}"])
            assert r["fail_round"] >= r[f"first_{p}"] + heal.SETTLE
        assert r["heal_paper"] > r["heal_distance"]   # the rising-value problem, everywhere
    for r in (r for r in rows if r["mode"] == "sync"):
        # Bellman-Ford, a hop a round: no robot hears of a source before its BFS hops, and both
        # gradients settle by the longest shortest path's hops + 1, in the same round
        assert r["hop_ecc_before"] <= r["first_distance"] == r["first_paper"] <= r["path_hops_before"] + 1
        assert r["heal_distance"] <= 2 * r["first_distance"]
        assert r["heal_paper"] <= r["rising_bound"] and r["heal_paper"] >= 2 * r["heal_distance"]
    for r in (r for r in rows if r["mode"] == "sync" and r["variant"] == "swarmbot"):
        # gradcast: a robot that held robot 0's id takes robot 1's from a neighbour holding it, a hop
        # a round, so no sooner than its hops from robot 1's side of the swarm
        pos = heal.layout(int(r["robots"]), int(r["seed"]))
        owner = heal.truth(pos, np.ones(len(pos), bool))["owner"]
        alive = np.arange(len(pos)) > 0
        hops = bfs_hops(neighbour_graph(pos, heal.RANGE, alive), owner == 1)
        assert r["heal_gradcast"] >= hops[alive & (owner == 0)].max() >= 3
    # each claim is what its rows say
    assert len(doc["claims"]) == 2 * 6 + 4
    for c in doc["claims"]:
        variant, mode = c["variant"].split()
        rs = [r for r in rows if r["variant"] == variant and r["mode"] == mode]
        if c["claim"].startswith("distance-to heals within 2x"):
            assert c["holds"] == all(r["heal_distance"] <= 2 * r["first_distance"] for r in rs)
        elif c["claim"].startswith("the paper's text"):
            assert c["holds"] == all(r["heal_paper"] >= 2 * r["heal_distance"] for r in rs if r["robots"] >= 300)
    lockstep = [c for c in doc["claims"] if c["variant"] == "swarmbot sync"]
    assert len(lockstep) == 4 and all(c["holds"] for c in lockstep)
    # and gradcast and elect-leader in the SwarmBot setting (its false leaders made the latter fail)
    setting_claims = [c for c in doc["claims"] if c["variant"] == "swarmbot async" and "elect-leader" in c["claim"]]
    assert len(setting_claims) == 1 and setting_claims[0]["holds"]
    assert all(c["holds"] for c in doc["checks"]) and len(doc["checks"]) == 2


def test_the_claims_can_fail():
    row = {"variant": "swarmbot", "mode": "sync", "robots": 300, "seed": 0, "fail_round": 40, "path_hops_before": 8,
           "path_hops_after": 10, "rising_bound": 60, **{f"first_{p}": 10.0 for p in heal.PROGRAMS},
           **{f"heal_{p}": 15.0 for p in heal.PROGRAMS}, "heal_paper": 50.0, "first_paper": 10.0}
    row.update({f"ratio_{p}": row[f"heal_{p}"] / row[f"first_{p}"] for p in heal.PROGRAMS})
    held = {c["claim"]: c["holds"] for c in heal.summarise([row])["claims"]}
    assert all(held.values())
    slow = {**row, "heal_distance": 30.0, "ratio_distance": 3.0}     # healing in 3x its first convergence
    held = {c["claim"]: c["holds"] for c in heal.summarise([slow])["claims"]}
    assert not held["distance-to heals within 2x its first convergence, lockstep"]
    assert not held["the paper's text heals far slower: at least 2x the library's rounds from 300 robots up"]
    small = heal.summarise([{**slow, "robots": 100}])["claims"]     # too few hops to claim it at all
    assert not [c for c in small if c["claim"].startswith("the paper's text")]
    never = {**row, "heal_leader": math.nan, "ratio_leader": math.nan}
    assert not [c for c in heal.summarise([never])["claims"] if "elect-leader" in c["claim"]][0]["holds"]


def test_the_sources_stand_in_opposite_corners_at_the_density():
    pos = heal.layout(300, 3)
    side = math.sqrt(300 / heal.DENSITY)
    assert pos.min() >= 0 and pos.max() <= side
    assert np.argmin(np.hypot(*pos.T)) == 0 and np.argmin(np.hypot(*(pos - side).T)) == 1
    g = neighbour_graph(pos, heal.RANGE)
    assert bfs_hops(g, [0])[1] >= 6    # about 7.7 m corner to corner at a 1 m range


def test_settled_is_the_first_of_settle_plus_one_right_rounds():
    s = heal.SETTLE
    assert heal.settled([True] * s) is None
    assert heal.settled([True] * (s + 1)) == 1
    assert heal.settled([False, True, False] + [True] * (s + 1) + [False]) == 4
