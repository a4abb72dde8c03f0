"""Position metrics (sim/positions.py, recording's {"position": KIND} metrics): each against a
brute-force or analytic truth, and through psc sim's JSON, CSV and summary."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import protoswarm
from protoswarm.compiler.psc import main as psc
from protoswarm.sim import positions as ps
from protoswarm.sim.scenario import metric_of


def brute_nearest(p: np.ndarray) -> np.ndarray:
    d = np.hypot(p[:, None, 0] - p[None, :, 0], p[:, None, 1] - p[None, :, 1])
    np.fill_diagonal(d, np.inf)
    return d.min(axis=1)


def brute_groups(p: np.ndarray, r: float) -> int:
    d = np.hypot(p[:, None, 0] - p[None, :, 0], p[:, None, 1] - p[None, :, 1]) <= r
    seen, count = np.zeros(len(p), bool), 0
    for s in range(len(p)):
        if seen[s]:
            continue
        count += 1
        todo = [s]
        seen[s] = True
        while todo:
            i = todo.pop()
            for j in np.flatnonzero(d[i] & ~seen):
                seen[j] = True
                todo.append(j)
    return count


@pytest.mark.parametrize("seed", range(4))
def test_nearest_and_groups_match_brute_force(seed):
    rng = np.random.default_rng(seed)
    clumps = rng.uniform(0, 30, (6, 2))
    p = np.concatenate([clumps[rng.integers(0, 6, 400)] + rng.normal(0, 0.8, (400, 2)),
                        [[200.0, -50.0]]])                         # one robot far from all others
    assert np.allclose(ps.nearest(p), brute_nearest(p))
    for r in (0.3, 1.0, 3.0):
        assert ps.groups(p, r) == brute_groups(p, r), r
    alive = rng.random(len(p)) < 0.7
    assert np.allclose(ps.nearest(p, alive), brute_nearest(p[alive]))
    assert ps.groups(p, 1.0, alive) == brute_groups(p[alive], 1.0)


def test_a_line_of_robots_one_apart():
    p = np.stack([np.arange(10.0), np.zeros(10)], axis=1)
    assert ps.spread(p) == pytest.approx(math.sqrt(np.var(np.arange(10.0))))
    assert (ps.nearest(p) == 1).all()
    assert ps.groups(p, 1.0) == 1 and ps.groups(p, 0.99) == 10
    assert ps.distance(p, 2, 7) == 5
    assert ps.nearest(p[:1]).tolist() == [math.inf] and math.isnan(ps.spread(p[:0]))


def test_polarisation_is_the_length_of_the_mean_heading():
    assert ps.polarisation(np.full(50, 1.3)) == pytest.approx(1.0)
    assert ps.polarisation(np.linspace(-math.pi, math.pi, 64, endpoint=False)) == pytest.approx(0.0, abs=1e-12)
    assert ps.polarisation(np.array([0.0, math.pi / 2])) == pytest.approx(math.sqrt(0.5))


def test_lit_regions_and_shapes():
    # a disk of level 1 lights its disk; a point source of level 2.5 and r 1 is above 0.5 where
    # 2.5 / (1 + d^2) > 0.5, d < 2; a level-0.4 source lights nothing
    disks = ps.lit_disks([("disk", 0, 0, 1, 1.0), ("point", 10, 0, 1, 2.5), ("point", 50, 50, 9, 0.4)])
    assert np.allclose(disks, [[0, 0, 1], [10, 0, 2]])
    p = np.array([[0.5, 0], [3, 0], [10, 3], [6, 0]])
    assert np.allclose(ps.to_lit(p, disks), [0, 2, 1, 2])
    assert ps.to_lit(p, ps.lit_disks([])).tolist() == [math.inf] * 4
    assert ps.inside(p, (0, 0, 3)).tolist() == [True, True, False, False]
    assert ps.inside(p, (5, -1, 10, 3)).tolist() == [False, False, True, True]


def run_json(capsys, argv):
    assert psc(["sim", *argv, "--json", "-"]) == 0
    return json.loads(capsys.readouterr().out)


def test_position_metrics_in_the_json_agree_with_the_positions(capsys):
    specs = {"spread": {"position": "spread"}, "nn": {"position": "nearest-mean"},
             "nnmin": {"position": "nearest-min"}, "groups": {"position": "groups"},
             "g3": {"position": "groups", "range": 3}, "pol": {"position": "polarisation"},
             "d05": {"position": "distance", "between": [0, 5]},
             "lit": {"position": "light"}, "in": {"position": "inside", "shape": ["circle", 5, 5, 3]}}
    argv = ["-e", "(mov (tup 0.2 0))", "--robots", "100", "--layout", "random", "--rounds", "30",
            "--light", "disk:5,5,2", "--fail", "1:0.1", "--seed", "3"]
    for name, spec in specs.items():
        argv += ["--metric", f"{name}={json.dumps(spec)}"]
    doc = run_json(capsys, argv)
    m = doc["metrics"]
    alive = np.array([r["alive"] for r in doc["results"]], bool)
    p = np.array([r["position"] for r in doc["results"]], np.float64)[alive]
    assert alive.sum() == 90
    assert m["spread"] == pytest.approx(math.sqrt(((p - p.mean(axis=0)) ** 2).sum(axis=1).mean()), rel=1e-5)
    assert m["nn"] == pytest.approx(brute_nearest(p).mean(), rel=1e-5)
    assert m["nnmin"] == pytest.approx(brute_nearest(p).min(), rel=1e-5)
    assert m["groups"] == brute_groups(p, doc["comm_range"]) and m["g3"] == brute_groups(p, 3.0)
    everyone = np.array([r["position"] for r in doc["results"]], np.float64)
    assert m["d05"] == pytest.approx(float(np.hypot(*(everyone[0] - everyone[5]))), rel=1e-5)
    assert m["lit"] == pytest.approx(np.maximum(np.hypot(*(p - 5).T) - 2, 0).mean(), rel=1e-4)
    assert m["in"] == pytest.approx((np.hypot(*(p - 5).T) <= 3).mean())
    assert 0 <= m["pol"] <= 1 and m["groups"] >= 1


def test_the_summary_says_where_robots_went_only_when_they_moved(capsys):
    argv = ["--robots", "30", "--layout", "grid", "--rounds", "40"]
    assert psc(["sim", "-e", "(mov (tup 0.3 0))", *argv, "--heading", "zero", "--quiet"]) == 0
    lines = [x for x in capsys.readouterr().out.splitlines() if x.startswith("robots moved")]
    assert len(lines) == 1 and "groups at the comm range" in lines[0] and "m at most" in lines[0]
    assert psc(["sim", "-e", "(distance-to (= (id) 0))", *argv, "--quiet"]) == 0
    assert "robots moved" not in capsys.readouterr().out


@pytest.mark.parametrize("spec, says", [
    ({"position": "grops"}, "must be one of spread, nearest-mean"),
    ({"position": "distance"}, "give 'between', two robot ids"),
    ({"position": "distance", "between": [1]}, "two robot ids, got [1]"),
    ({"position": "inside"}, "give its 'shape'"),
    ({"position": "inside", "shape": [0, 0, -1]}, "radius >= 0"),
    ({"position": "groups", "range": -1}, "range must be"),
    ({"position": "spread", "range": 2}, "takes no other key, not 'range'"),
])
def test_bad_position_metrics_are_named(spec, says):
    with pytest.raises(protoswarm.sim.world.FieldError, match="metric") as e:
        metric_of("m", spec)
    assert says in str(e.value)


def test_a_distance_to_a_robot_beyond_the_count_is_an_error_before_the_run(capsys):
    assert psc(["sim", "-e", "1", "--robots", "4", "--metric", 'd={"position":"distance","between":[0,9]}']) == 1
    assert "robot 9, but there are 4 robots" in capsys.readouterr().err
