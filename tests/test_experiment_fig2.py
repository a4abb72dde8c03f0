"""psc experiment fig2 in --quick form: dilate against Dijkstra over the neighbour graph (exact
over a perfect radio; over the SwarmBot's, wrong only near the threshold) and against the ideal
0.5 m region (smaller: the graph's distance starts at the lit robots, inside the disks)."""

from __future__ import annotations

import math

import pytest
from test_experiments import num, run_quick

from protoswarm.sim.experiments import fig2
from protoswarm.sim.experiments.runner import Run


def test_fig2_quick_dilates_along_the_graph_and_short_of_the_ideal(tmp_path):
    rows, doc = run_quick(tmp_path, "fig2")
    assert {r["variant"] for r in rows} == {"swarmbot", "loss", "noise", "failures"}
    assert {r["robots"] for r in rows} == {"100", "1000"} and len(rows) == doc["runs"] == 16
    for r in rows:
        n = num(r, "robots")
        assert num(r, "lit") > 0 and num(r, "green") >= num(r, "lit")  # a lit robot is green
        # a perfect radio: green exactly where Dijkstra's distance from the lit robots is < 0.5 m
        assert num(r, "exact_wrong") == 0 and num(r, "exact_rounds") <= 3
        # the SwarmBot's radio: wrong only within the noise's reach of the threshold, and few
        # (the self-healing distance-to may have a robot clearly wrong in the last round: one that
        # lost its support to the noise and rises until its news comes; docs/experiments.md)
        assert num(r, "graph_wrong_clear") <= max(1, 0.005 * n) and num(r, "rounds") <= 4
        assert num(r, "wrong_fraction") <= 0.25 and num(r, "graph_wrong") <= 0.1 * num(r, "graph_true") + 5
        # the ideal region: a good part of it missed, as the graph starts at the lit robots (a
        # quarter to two fifths of it among 1,000 robots; a 100-robot swarm has few lit robots)
        missed = num(r, "ideal_missed") / num(r, "ideal_true")
        assert 0.25 <= missed <= 0.45 if n == 1000 else 0.1 <= missed <= 0.9
        assert num(r, "ideal_extra") <= 1 and num(r, "ideal_true") > num(r, "graph_true")
        # every robot the perfect dilation misses has no lit robot within 0.5 m (the range is 1 m,
        # so a lit robot that near is a neighbour): the gap is all of it
        assert num(r, "ideal_missed_by_graph") == num(r, "ideal_no_lit_robot_near")
        assert 0 < num(r, "gap_mean") <= num(r, "overestimate_mean") + 1e-9
        if r["variant"] == "failures":
            assert num(r, "alive") == 0.8 * n
            assert num(r, "rounds_after_failure") <= 6 and num(r, "exact_rounds_after_failure") <= 3
        else:
            assert num(r, "alive") == n and 7 < num(r, "degree") < 11 and math.isnan(num(r, "rounds_after_failure"))
    assert doc["claims"] and all(c["holds"] for c in doc["claims"])


@pytest.mark.parametrize("program", ["(green (dilate (is-light) 0.6))", "(green (is-light))",
                                     "(green (dilate (is-light) 0.4))"])
def test_fig2_catches_a_wrong_dilation(monkeypatch, program):
    monkeypatch.setattr(fig2, "PROGRAM", program)
    (row,) = fig2.run(Run("fig2", "swarmbot", 0, True, {**fig2.PARAMS, "robots": 1000}))
    assert row["exact_wrong"] > 5 and row["graph_wrong"] > 5


@pytest.mark.parametrize("n", [100, 1000])
def test_lit_disks_keep_their_rings_inside_and_apart(n):
    side = fig2.square(n)[2]
    for seed in range(20):
        disks = fig2.disks(n, seed)
        assert len(disks) == (2 if n == 100 else 6)
        for k, (_, x, y, r) in enumerate(disks):
            assert r + fig2.RAD < min(x, y, side - x, side - y)
            assert all(math.hypot(x - x2, y - y2) >= 2 * (r + fig2.RAD) for _, x2, y2, _ in disks[k + 1:])
