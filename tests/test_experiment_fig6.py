"""psc experiment fig6 in --quick form: dilate around a leader driven round a loop; P(inside)
near 1 close to the leader and near 0 far from it, the transition at the 0.8 m radius (within
range of the leader the estimate is the measured range, so a perfect radio makes it a step),
the leader on its script, failures only among the standing robots; and the loop, the script
and the crossings themselves."""

from __future__ import annotations

import numpy as np
import pytest
from test_experiments import num, run_quick

from protoswarm.sim.experiments import fig6, setting
from protoswarm.sim.experiments.runner import Run

VARIANTS = {"swarmbot", "loss", "noise", "failures", "emulated"}


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    out = tmp_path_factory.mktemp("fig6")
    return out, *run_quick(out, "fig6")


def test_fig6_quick_transition_at_the_radius(quick):
    out, rows, doc = quick
    assert {r["variant"] for r in rows} == VARIANTS and len(rows) == doc["runs"] == 20
    assert {r["backend"] for r in rows if r["variant"] == "emulated"} == {"emulated"}
    assert {(r["variant"], r["comm_range"]) for r in rows} == {(v, c) for v in VARIANTS for c in ("1.0", "0.7")}
    for r in rows:
        assert num(r, "track_max") < 0.01            # the leader keeps to its script: nothing blocks it
        assert num(r, "p_near") > 0.98 and num(r, "p_far") < 0.02
        assert num(r, "r90") < num(r, "r50") < num(r, "r10")
        assert num(r, "failed") == (8 if r["variant"] == "failures" else 0)
        # at 0.7 m a fifth failing cuts robots off the leader's group (9% of the samples measured)
        assert num(r, "samples") > 2000
        assert num(r, "excluded") <= (0.15 if r["variant"] == "failures" else 0.02) * num(r, "samples")
        if r["comm_range"] == "1.0":
            # measured 0.80; a perfect radio at the same places 0.80 (a step, found to within the
            # bins either side, and a sparse bin is left out)
            assert 0.75 <= num(r, "r50") <= 0.85 and abs(num(r, "graph_r50") - fig6.RADIUS) <= 0.03
            # a transition, not a step: the noise and the leader's motion (0.05 to 0.16 m measured)
            assert num(r, "graph_width") <= num(r, "width") <= 0.25 and num(r, "agree_ideal") > 0.97
        else:
            # a range shorter than the radius: the region's edge is two hops out, and the crossing
            # moves in (0.70 m measured), as a perfect radio at the same places predicts
            assert 0.66 <= num(r, "r50") <= 0.74 and abs(num(r, "r50") - num(r, "graph_r50")) <= 0.02
            assert num(r, "graph_width") > 2 * fig6.BIN and num(r, "agree_graph") > 0.97
    width = {r["variant"]: num(r, "width") for r in rows if r["seed"] == "0" and r["comm_range"] == "1.0"}
    assert width["noise"] > width["swarmbot"] + 0.04


def test_fig6_quick_summary_curves(quick):
    _, _, doc = quick
    label = "speed 0.2 m/s, range 1 m"
    for v in VARIANTS:
        s = doc["variants_summary"][v][label]
        d, p = np.array(s["curve"]["distance"]), np.array(s["curve"]["p_inside"])
        n = np.array(s["curve"]["samples"])
        assert (p[(d < 0.7) & (n >= 20)] > 0.95).all() and (p[(d > 0.95) & (n >= 20)] < 0.05).all(), v
        assert 0.75 <= s["r50"] <= 0.85 and s["p_near"] > 0.98 and s["p_far"] < 0.01, v
    # every variant's two claims at each range: within one hop (1 m) the estimate is the range, so
    # no shift and no voids (unlike the paper); at 0.7 m both hold, as the paper says
    assert len(doc["claims"]) == 2 * 2 * len(VARIANTS)
    assert sorted((c["variant"], "range 0.7 m" in c["ours"]) for c in doc["claims"] if c["holds"]) == \
        sorted((v, True) for v in VARIANTS for _ in range(2))
    assert doc["claims_count"]["held"] == 2 * len(VARIANTS)


def test_fig6_failures_spare_the_leader():
    rows = fig6.run(Run("fig6", "failures", 3, True, {**fig6.PARAMS, "drive": 8.0, "fail_at": 6.0}))
    snap = rows[0]["_snap"]
    assert rows[0]["failed"] == 8 and snap["alive"][0] and (~snap["alive"]).sum() == 8


@pytest.mark.parametrize("seed", range(8))
def test_the_loop_clears_the_robots_and_the_script_keeps_the_speed(seed):
    world = setting.world_40(seed)
    _, pts, way = fig6.driven(world, 0.25, 5.0, 30.0)
    standing = np.asarray(world.layout)[1:]
    gap = np.hypot(*(pts[:, None] - standing[None]).transpose(2, 0, 1)).min()
    assert gap >= 2 * world.radius + 0.02 - 1e-9
    assert np.hypot(*np.diff(pts, axis=0).T).max() < 0.1                  # no jumps
    assert (way[1, 1:] == way[0, 1:]).all() and way[1, 0] == 5.0          # standing until settle
    speed = np.hypot(*np.diff(way[1:, 1:], axis=0).T) / np.diff(way[1:, 0])
    np.testing.assert_allclose(speed, 0.25)
    assert way[-1, 0] >= 35.0


def test_crossings_of_a_known_curve():
    n = np.full(len(fig6.MIDS), 100)
    p = 1 / (1 + np.exp((fig6.MIDS - 0.7) / 0.02))       # r50 0.7, 10-90% width 2 * 0.02 * ln 9
    c = fig6.curve(n, np.round(p * n).astype(int))
    assert c["r50"] == pytest.approx(0.7, abs=0.005)
    assert c["width"] == pytest.approx(2 * 0.02 * np.log(9), abs=fig6.BIN / 2)
    assert np.isnan(fig6.crossing(np.ones(len(n)), n, 0.5))


def test_fig6_catches_a_wrong_radius(monkeypatch):
    monkeypatch.setattr(fig6, "PROGRAM", "(dilate (elect-leader (id)) 0.5)")
    (row,) = fig6.run(Run("fig6", "swarmbot", 0, True, {**fig6.PARAMS, "drive": 8.0}))
    assert not 0.75 <= row["r50"] <= 0.85 and row["agree_ideal"] < 0.97
