"""`psc sim`'s metrics and probes (sim/cli/simulate.py): in the summary, the JSON (--json) and the CSV time
series (--csv), all from the same recording.metric functions; --metric on the command line."""

from __future__ import annotations

import argparse
import csv
import json
from pathlib import Path

import numpy as np
import pytest

import protoswarm
from protoswarm.psc import handled
from protoswarm.sim.cli import options
from protoswarm.sim.cli import simulate as cli

EXAMPLES = Path(__file__).parent.parent / "examples"

# a 3 x 3 grid, 1 m apart: robot i at distance (i // 3) + (i % 3) hops from robot 0, the far corner
# (robot 8, 4 hops) settling in round 5
SCENARIO = {"expr": "(probe 'd (distance-to (= (id) 0)))", "robots": 9, "layout": "grid", "comm_range": 1.01,
            "sync": True, "rounds": 10,
            "metrics": {"sources": {"count": "output", "equals": 0}, "far": {"count": "d", "equals": 4}}}
HOPS = [0, 1, 2, 1, 2, 3, 2, 3, 4]


def sim(argv: list[str], program: bytes | None = None) -> int:
    parser = argparse.ArgumentParser()
    options.add_arguments(parser)
    return handled(cli.run, parser.parse_args(argv), program)  # as psc sim reports errors


@pytest.fixture
def scenario(tmp_path: Path) -> Path:
    f = tmp_path / "grid.json"
    f.write_text(json.dumps(SCENARIO))
    return f


def run_json(capsys, argv: list[str], program: bytes | None = None) -> dict:
    assert sim([*argv, "--json", "-"], program) == 0, capsys.readouterr().err
    return json.loads(capsys.readouterr().out)


def read_csv(path: Path) -> tuple[list[str], list[dict[str, float]]]:
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], [dict(zip(rows[0], map(float, r))) for r in rows[1:]]


def test_json_has_the_metrics_and_each_robots_probes(capsys, scenario):
    doc = run_json(capsys, ["--scenario", str(scenario)])
    assert doc["metrics"] == {"sources": 1, "far": 1}
    assert [r["value"] for r in doc["results"]] == HOPS
    assert [r["probes"] for r in doc["results"]] == [{"d": h} for h in HOPS]
    # without metrics or probes, neither key
    doc = run_json(capsys, ["--robots", "2", "--rounds", "1"], protoswarm.compile("(id)").to_bytes())
    assert "metrics" not in doc and "probes" not in doc["results"][0]


def test_snapshots_carry_the_metrics_of_their_round(capsys, scenario):
    doc = run_json(capsys, ["--scenario", str(scenario), "--every", "4"])
    assert [s["round"] for s in doc["snapshots"]] == [0, 4, 8]
    # round 0 is the state before the first round: every output 0, so all nine count as sources
    assert [s["metrics"] for s in doc["snapshots"]] == [{"sources": 9, "far": 0}, {"sources": 1, "far": 0},
                                                        {"sources": 1, "far": 1}]
    assert [r["probes"]["d"] for r in doc["snapshots"][2]["results"]] == HOPS


def test_summary_ends_with_the_metrics_and_probes(capsys, scenario):
    assert sim(["--scenario", str(scenario)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[-3:] == ["metric sources: 1", "metric far: 1", "probe d: finite 9; min 0, mean 2, max 4"]
    assert sim(["--scenario", str(scenario), "--every", "4"]) == 0
    assert "round 4: finite outputs: 8; min 0, mean 1.75, max 3; sources 1, far 0" in capsys.readouterr().out


def test_csv_a_row_per_round_with_the_json_values(tmp_path, capsys, scenario):
    path = tmp_path / "sub" / "series.csv"  # its folder is created
    doc = run_json(capsys, ["--scenario", str(scenario), "--csv", str(path)])
    header, rows = read_csv(path)
    assert header == ["round", "seconds", "failed", "alive", "sources", "far", "output_mean", "output_min",
                      "output_max", "probe.d_mean", "probe.d_min", "probe.d_max"]
    assert [r["round"] for r in rows] == list(range(11))  # round 0 (before the first) to the last
    assert [r["seconds"] for r in rows] == pytest.approx([k / 10 for k in range(11)])
    assert all(r["failed"] == 0 and r["alive"] == 9 for r in rows)
    last = rows[-1]
    values = np.array([r["value"] for r in doc["results"]], np.float64)
    assert last["output_mean"] == pytest.approx(values.mean()) and (last["output_min"], last["output_max"]) == (0, 4)
    assert (last["probe.d_mean"], last["probe.d_min"], last["probe.d_max"]) == (
        last["output_mean"], last["output_min"], last["output_max"])
    assert {m: last[m] for m in ("sources", "far")} == doc["metrics"]
    # the far corner is 4 hops away: it hears of the source in round 5
    assert [r["far"] for r in rows[1:]] == [0, 0, 0, 0, 1, 1, 1, 1, 1, 1]
    assert rows[0]["sources"] == 9 and rows[0]["output_mean"] == 0  # before the first round: all outputs 0
    assert np.isnan(rows[0]["probe.d_mean"])  # a probe is NaN until set


def test_csv_with_every_matches_the_snapshots(tmp_path, capsys, scenario):
    path = tmp_path / "series.csv"
    doc = run_json(capsys, ["--scenario", str(scenario), "--every", "4", "--csv", str(path)])
    _, rows = read_csv(path)
    assert [r["round"] for r in rows] == [0, 4, 8, 10]  # every 4th, and always the last
    for snap, row in zip(doc["snapshots"], rows):
        assert {m: row[m] for m in snap["metrics"]} == snap["metrics"]
        v = np.array([r["value"] for r in snap["results"]], np.float64)
        assert row["output_mean"] == pytest.approx(v[np.isfinite(v)].mean())


def test_wide_outputs_and_probes_have_a_column_each(tmp_path, capsys):
    path = tmp_path / "wide.csv"
    prog = protoswarm.compile("(probe 'p (tup (id) 1))").to_bytes()
    doc = run_json(capsys, ["--robots", "4", "--sync", "--rounds", "2", "--csv", str(path)], prog)
    assert [r["probes"]["p"] for r in doc["results"]] == [[i, 1] for i in range(4)]
    header, rows = read_csv(path)
    assert header[4:] == [f"{w}_{s}_{k}" for w in ("output", "probe.p") for k in (0, 1) for s in ("mean", "min", "max")]
    assert [rows[-1][c] for c in ("output_mean_0", "output_max_0", "probe.p_mean_1")] == [1.5, 3, 1]


def test_failures_example_leaders_drop_and_come_back(tmp_path, capsys):
    path = tmp_path / "failures.csv"
    assert sim(["--scenario", str(EXAMPLES / "failures.json"), "--csv", str(path), "--quiet"]) == 0
    assert "metric leaders: 1" in capsys.readouterr().out
    header, rows = read_csv(path)
    assert header[4:6] == ["leaders", "mean_distance"] and len(rows) == 301  # rounds 0..300 of 0.1 s

    def at(t0: float, t1: float) -> list[dict[str, float]]:
        return [r for r in rows if t0 <= r["seconds"] < t1]

    assert all(r["leaders"] == 1 and r["alive"] == 100 for r in at(5, 10))
    # robot 0 fails at 10 s: no live leader until the survivors find robot 0's news has stopped (the
    # self-healing elect-leader: a few rounds), then a few candidates, then the least surviving id
    assert at(10.1, 10.2)[0]["leaders"] == 0 and all(r["alive"] == 80 for r in at(10.1, 20))
    assert any(r["leaders"] > 1 for r in at(10.1, 11))
    assert all(r["leaders"] == 1 for r in at(11.5, 20))
    assert all(r["leaders"] == 1 and r["alive"] == 100 for r in at(25, 31))  # robot 0 again, after its reboot
    assert all(r["mean_distance"] == r["output_mean"] for r in rows)  # one rule: the mean of live finite outputs


def test_metric_option_replaces_the_scenarios(capsys, scenario):
    doc = run_json(capsys, ["--scenario", str(scenario), "--metric", 'mid={"count": "d", "equals": 2}'])
    assert doc["metrics"] == {"mid": 3}
    doc = run_json(capsys, ["--robots", "9", "--layout", "grid", "--comm-range", "1.01", "--sync", "--rounds", "10",
                            "--metric", 'leaders={"count":"output","equals":0}', "--metric", 'm={"mean":"output"}'],
                   protoswarm.compile("(distance-to (= (id) 0))").to_bytes())
    assert doc["metrics"] == {"leaders": 1, "m": 2}


@pytest.mark.parametrize("argv, message", [
    (["--metric", "x"], "--metric must be NAME=SPEC"),
    (["--metric", "x={"], "--metric x: SPEC is not JSON"),
    (["--metric", "x=3"], "--metric x=3: metric 'x' must be an object, got 3"),
    (["--metric", 'a b={"mean":"output"}'], "metric name 'a b': use letters"),
    (["--metric", 'x={"median":"output"}'], "metric 'x': must be {'count': PROBE"),
    (["--metric", 'x={"mean":"q"}'], "metric 'x': no probe named 'q' (the program's probes: d)"),
    (["--metric", 'round={"mean":"d"}', "--csv", "TMP/s.csv"],
     "--csv: metric 'round' is also the name of another column"),
    (["--csv", "TMP/file/x.csv"], "--csv: cannot write TMP/file/x.csv: TMP/file is not a directory"),
])
def test_bad_metrics_and_csv_paths_fail_before_the_run(tmp_path, capsys, monkeypatch, scenario, argv, message):
    (tmp_path / "file").write_text("")
    argv = [a.replace("TMP", str(tmp_path)) for a in argv]

    def no_run(*args: object) -> None:
        raise AssertionError("the run started")

    monkeypatch.setattr(cli, "_run", no_run)
    assert sim(["--scenario", str(scenario), *argv]) == 1
    err = capsys.readouterr().err
    assert message.replace("TMP", str(tmp_path)) in err, err
    assert err.count("\n") == 1 and "Traceback" not in err
