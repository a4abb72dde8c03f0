"""psc experiment fig5 in --quick form: distance-to the elected leader against the straight line
(an overestimate, below it only by what the position noise allows), against Dijkstra over the
neighbour graph (bit for bit on a perfect radio), the emulated SwarmBots in the SwarmBot setting
bit for bit the native simulator, and the longest path in hops; and the ground truth itself on a
hand layout."""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_experiments import num, run_quick

from protoswarm.sim.experiments import fig5, setting
from protoswarm.sim.experiments.runner import Run

SIGMA = {"swarmbot": 0.02, "loss": 0.02, "failures": 0.02, "noise": 0.05, "emulated": 0.02}


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    out = tmp_path_factory.mktemp("fig5")
    return out, *run_quick(out, "fig5")


def test_fig5_quick_outputs_and_variants(quick):
    out, rows, doc = quick
    assert {r["variant"] for r in rows} == set(SIGMA) and doc["runs"] == 10
    assert {r["backend"] for r in rows if r["variant"] == "emulated"} == {"emulated"}
    assert doc["setting"]["noise"] == SIGMA["swarmbot"] and setting.VARIANTS["noise"]["noise"] == SIGMA["noise"]
    for v in SIGMA:  # every robot but the leader, each seed; a fifth fewer where they failed
        assert len([r for r in rows if r["variant"] == v]) == (2 * 31 if v == "failures" else 2 * 39)


def test_fig5_never_underestimates_beyond_the_noise_and_overestimates_a_little(quick):
    _, rows, doc = quick
    for r in rows:
        sigma, h = SIGMA[r["variant"]], int(r["hops_tree"])
        assert 1 <= int(r["hops_bfs"]) <= h
        assert num(r, "graph") >= num(r, "true") - 1e-9          # the graph's path is never shorter
        # below the straight line only by the noise: 5 sigma sqrt(hops) (measured: up to 4.3)
        assert num(r, "true") - num(r, "est_min") <= 5 * sigma * math.sqrt(h) + 1e-5
        assert int(r["unreached"]) == 0 and math.isfinite(num(r, "est_max"))
        # close to the graph distance on average (the noise pulls it down a little; a lost
        # neighbour pushes it up a moment)
        assert abs(num(r, "est_mean") - num(r, "graph")) <= 0.05 + 0.05 * num(r, "graph")
    for v, s in doc["variants_summary"].items():
        assert 1.0 < s["graph_ratio_mean"] < 1.1 and 1.0 < s["ratio_mean"] < 1.1, v
        assert abs(s["vs_graph_mean"]) < 0.03 and s["under_within_bound"], v
        assert 1.0 < s["k_max"] < 5.0, v
        assert all(4 <= h <= 7 for h in s["longest_tree_hops"]), v
        assert all(3 <= b <= t for b, t in zip(s["longest_bfs_hops"], s["longest_tree_hops"])), v
        assert s["moved_max"] == 0.0  # nobody moves: the positions are the ground truth's
    assert doc["variants_summary"]["failures"]["survivors_min"] == 32
    assert doc["variants_summary"]["failures"]["runs_leader_failed"] == 0  # seeds 0 and 1 spare robot 0
    names = {c["claim"][:30] for c in doc["claims"]}
    assert len(names) == 3 and len(doc["claims"]) == 3 * len(SIGMA)


def test_fig5_emulated_equals_native_and_a_perfect_radio_is_dijkstra_bit_for_bit(quick):
    _, rows, doc = quick
    emulated = [r for r in rows if r["variant"] == "emulated"]
    # the emulated SwarmBots run the SwarmBot setting: their estimates move with the noise, every
    # round equal to the native simulator's on the same world and seed
    assert all(r["native_equal"] == "1" for r in emulated)
    assert sum(num(r, "est_min") < num(r, "est_max") for r in emulated) > len(emulated) / 2
    # beside them, native robots in lockstep over a perfect radio settle to Dijkstra's float32 sum
    assert all(r["exact"] == "1" and 0.5 <= num(r, "converged_at") <= 2.0 for r in emulated)
    assert all(c["holds"] for c in doc["checks"])
    assert all(r["exact"] == "" for r in rows if r["variant"] != "emulated")


def test_fig5_ground_truth_on_a_hand_layout():
    # 0 -- 1 -- 2: a detour (0 and 2 are 1.4 m apart, out of range); 3 far away, alone
    pos = np.array([[0.0, 0.0], [0.7, 0.6], [1.4, 0.0], [5.0, 5.0]])
    gt = fig5.truth(pos, np.ones(4, bool), 1.0)
    assert gt["leader"].tolist() == [0, 0, 0, 3]
    assert gt["true"][2] == pytest.approx(1.4) and gt["graph"][2] == pytest.approx(2 * math.hypot(0.7, 0.6))
    assert gt["bfs"].tolist() == [0, 1, 2, 0] and gt["tree"].tolist() == [0, 1, 2, 0]
    r = np.float32(np.sqrt(np.float32(0.7) ** 2 + np.float32(0.6) ** 2))
    assert gt["graph32"][2] == np.float32(r + r)
    # robot 1 fails: robot 2 leads itself
    gt = fig5.truth(pos, np.array([True, False, True, True]), 1.0)
    assert gt["leader"].tolist() == [0, -1, 2, 3] and gt["graph"][2] == 0.0


@pytest.mark.parametrize("program", [
    "(rep d (inf) (mux (elect-leader (id)) 0 (min-hood (+ (nbr d) 0.4))))",   # hops x 0.4 m, not ranges
    "(rep d (inf) (mux (elect-leader (id)) 0 (max-hood (+ (nbr d) (nbr-range)))))",
])
def test_fig5_catches_a_wrong_distance(monkeypatch, program):
    monkeypatch.setattr(fig5, "PROGRAM", program)
    rows = fig5.run(Run("fig5", "swarmbot", 0, True, {**fig5.PARAMS, "window": 1.0}))
    s = fig5.summarise([{**r, "variant": "swarmbot", "seed": 0} for r in rows])["variants_summary"]["swarmbot"]
    assert not s["under_within_bound"] or not 1.0 < s["ratio_mean"] < 1.1 or s["vs_graph_abs_mean"] > 0.1


def test_fig5_a_failed_leader_is_replaced_and_measured_against_the_survivors():
    # seed 2 fails robot 0, the leader, at 4 s: elect-leader drops it after its 5 s timeout
    rows = fig5.run(Run("fig5", "failures", 2, True, {**fig5.PARAMS, "window": 2.0}))
    s = fig5.summarise([{**r, "variant": "failures", "seed": 2} for r in rows])["variants_summary"]["failures"]
    assert s["runs_leader_failed"] == 1 and {r["leader"] for r in rows} == {1} and s["survivors_min"] == 32
    assert s["under_within_bound"] and s["unreached_samples"] == 0
    assert all(abs(r["est_mean"] - r["graph"]) < 0.1 for r in rows) and abs(s["vs_graph_mean"]) < 0.02
