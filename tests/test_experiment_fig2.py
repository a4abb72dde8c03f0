"""psc experiment fig2 in --quick form: dilate against Dijkstra over the neighbour graph (exact
over a perfect radio; over the SwarmBot's, wrong only near the threshold), the green halo in the
0.5 m ring round the disks (what the graph reaches there turns green, and it is most of the ring
at this density), and the ideal 0.5 m region (smaller: the graph's distance starts at the lit
robots, inside the disks)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from test_experiments import num, run_quick

from protoswarm.sim.experiments import fig2, setting
from protoswarm.sim.experiments.runner import Run
from protoswarm.sim.experiments.truth import dijkstra, distance_to_disks, neighbour_graph


def test_fig2_quick_dilates_along_the_graph_into_the_ring(tmp_path):
    rows, doc = run_quick(tmp_path, "fig2")
    assert {r["variant"] for r in rows} == {"swarmbot", "loss", "noise", "failures"}
    assert {r["robots"] for r in rows} == {"100", "1000"} and len(rows) == doc["runs"] == 16
    for r in rows:
        n = num(r, "robots")
        assert num(r, "lit") > 0 and num(r, "green") >= num(r, "lit")  # a lit robot is green
        # a perfect radio: green exactly where Dijkstra's distance from the lit robots is < 0.5 m
        assert num(r, "exact_wrong") == 0 and num(r, "exact_rounds") <= 3
        # the SwarmBot's radio: wrong only within the noise's reach of the threshold, and few
        # (clearly wrong in none of the last two rounds; in the last one, none in these runs)
        assert num(r, "graph_wrong_held") == 0 and num(r, "graph_wrong_clear") == 0 and num(r, "rounds") <= 4
        assert num(r, "wrong_fraction") <= 0.25 and num(r, "graph_wrong") <= 0.2 * num(r, "graph_true") + 5
        # the halo: of the ring's robots within 0.5 m of a lit robot by the graph, all green over a
        # perfect radio and nearly all over this one; and they are most of the ring (measured
        # 0.68-0.83 in these runs; at the 3.3 robots/m² of Figures 5-7, 0.36-0.45)
        assert num(r, "ring") > 30 and num(r, "exact_ring_green") == num(r, "ring_reached")
        assert num(r, "ring_green_share") >= 0.95 and num(r, "ring_share") >= fig2.RING_SHARE
        # the ideal region: a part of it missed, as the graph starts at the lit robots (measured
        # 6-25%); the 5 cm noise's short ranges turn a few robots beyond it green
        missed = num(r, "ideal_missed") / num(r, "ideal_true")
        assert 0.03 <= missed <= 0.35 and num(r, "ideal_true") > num(r, "graph_true")
        assert num(r, "ideal_extra") <= (0.05 * num(r, "ideal_true") if r["variant"] == "noise" else 1)
        # every robot the perfect dilation misses has no lit robot within 0.5 m (the range is 1 m,
        # so a lit robot that near is a neighbour): the gap is all of it
        assert num(r, "ideal_missed_by_graph") == num(r, "ideal_no_lit_robot_near")
        assert 0 < num(r, "gap_mean") <= num(r, "overestimate_mean") + 1e-9
        if r["variant"] == "failures":
            assert num(r, "alive") == 0.8 * n
            # measured 4 exact rounds on the healing gradient's final rules (support from any neighbour)
            assert num(r, "rounds_after_failure") <= 6 and num(r, "exact_rounds_after_failure") <= 4
        else:  # 25 robots/m²: about 78 in range away from the walls
            assert num(r, "alive") == n and 40 < num(r, "degree") < 80 and math.isnan(num(r, "rounds_after_failure"))
    assert len(doc["claims"]) == 8 and all(c["holds"] for c in doc["claims"])


@pytest.mark.parametrize("program", ["(green (dilate (is-light) 0.6))", "(green (is-light))",
                                     "(green (dilate (is-light) 0.4))"])
def test_fig2_catches_a_wrong_dilation(monkeypatch, program):
    monkeypatch.setattr(fig2, "PROGRAM", program)
    (row,) = fig2.run(Run("fig2", "swarmbot", 0, True, {**fig2.PARAMS, "robots": 1000}))
    assert row["exact_wrong"] > 5 and row["graph_wrong"] > 5
    ring = [c for c in fig2.summarise([{**row, "variant": "swarmbot", "robots": 1000, "seed": 0}])["claims"]
            if c["claim"] == fig2.CLAIM_RING]
    # the halo's claim fails where the dilation falls short of 0.5 m, or does nothing
    assert ring[0]["holds"] == (program == "(green (dilate (is-light) 0.6))")
    if program == "(green (is-light))":
        assert row["ring_green"] == 0 and row["ring_reached"] > 100


@pytest.mark.parametrize("n", [100, 1000])
def test_lit_disks_keep_their_rings_inside_and_apart(n):
    side = fig2.square(n)[2]
    for seed in range(20):
        disks = fig2.disks(n, seed)
        assert len(disks) == (1 if n == 100 else 4)
        assert sum(math.pi * r**2 for *_, r in disks) == pytest.approx(fig2.LIT * side**2)
        for k, (_, x, y, r) in enumerate(disks):
            assert r + fig2.RAD < min(x, y, side - x, side - y)
            assert all(math.hypot(x - x2, y - y2) >= 2 * (r + fig2.RAD) for _, x2, y2, _ in disks[k + 1:])


@pytest.mark.parametrize(("n", "seeds"), [(100, range(5)), (1000, [0])])
def test_the_example_scenarios_show_the_halo(n, seeds, tmp_path, capsys):
    """examples/dilate-light-N.json: fig2's density, range and seed-0 disks; whatever the seed
    places, most of the ring turns green (at the old 1 robot per m², none of it in 4 of 5 seeds)."""
    from protoswarm.psc import main as psc

    path = Path(__file__).parent.parent / "examples" / f"dilate-light-{n}.json"
    doc = json.loads(path.read_text())
    side = doc["arena"][2]
    assert n / side**2 == pytest.approx(fig2.DENSITY, rel=0.01) and doc["comm_range"] == setting.SWARMBOT["comm_range"]
    want = fig2.disks(n, 0)
    assert [d[0] for d in doc["lights"]] == [d[0] for d in want]
    np.testing.assert_allclose([d[1:] for d in doc["lights"]], [d[1:] for d in want], atol=0.01)
    for seed in seeds:
        assert psc(["sim", "--scenario", str(path), "--seed", str(seed), "--json", "-"]) == 0
        res = json.loads(capsys.readouterr().out)["results"]
        pos = np.array([r["position"] for r in res], np.float64)
        green = np.array([r["rgb"][1] > 0 for r in res])
        lit = distance_to_disks(pos, doc["lights"]) == 0
        d = dijkstra(neighbour_graph(pos, doc["comm_range"]), lit).dist
        e = distance_to_disks(pos, doc["lights"])
        ring = (e > 0) & (e < fig2.RAD)
        reached = ring & (d < fig2.RAD)
        halo = (reached & green).sum()
        assert halo >= 0.9 * reached.sum() and halo >= fig2.RING_SHARE * ring.sum()
