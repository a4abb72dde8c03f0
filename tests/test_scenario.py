"""Scenario files (sim/scenario.py, docs/scenarios.md): loading, the program relative to the file,
every key checked with an error naming the file and the key; and the examples/*.json scenarios."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import pytest

from protoswarm.psc import handled
from protoswarm.sim import scenario as scn
from protoswarm.sim.cli import options
from protoswarm.sim.cli import simulate as cli

EXAMPLES = Path(__file__).parent.parent / "examples"


def write(tmp_path: Path, doc: object, name: str = "s.json") -> Path:
    f = tmp_path / name
    f.write_text(json.dumps(doc) if not isinstance(doc, str) else doc)
    return f


def test_load_a_full_scenario(tmp_path):
    (tmp_path / "progs").mkdir()
    (tmp_path / "progs" / "d.proto").write_text("(distance-to (= (id) 0))\n")
    (tmp_path / "pos.csv").write_text("0,0\n1,0\n")
    f = write(tmp_path, {
        "description": "everything", "program": "progs/d.proto", "seed": 3, "seconds": 2.5, "every": 5,
        "layout": "pos.csv", "robots": 2, "comm_range": 1.5, "period": 0.2, "phase": "zero", "jitter": 0.1,
        "drift": 0.01, "tick": 0.05, "sync": False, "loss": 0.3, "loss_growth": 0.2, "delay": 0.01,
        "noise": 0.02, "timeout": 1, "history": 4, "arena": [0, 0, 10, 5],
        "obstacles": [[5, 2, 1], [1, 1, 2, 2]], "lights": [["disk", 5, 5, 2], ["point", 0, 0, 1, 0.5]],
        "buttons": [[1, 0.5, [0, 1]]], "events": [[1, "fail", 0.2], [2, "revive", [3, 4]]],
        "radius": 0.05, "max_speed": 0.2, "turn_rate": 1.5, "heading": "random", "nbr_capacity": 8, "budget": 5000,
        "threads": 2})
    sc = scn.load(f)
    assert sc.program == tmp_path / "progs" / "d.proto" and sc.description == "everything"
    fl = sc.fields
    assert fl["layout"] == str(tmp_path / "pos.csv")  # relative to the scenario
    assert fl["lights"] == (("disk", 5, 5, 2, 1.0), ("point", 0, 0, 1, 0.5))
    assert fl["obstacles"] == ((5, 2, 1), (1, 1, 2, 2)) and fl["arena"] == (0, 0, 10, 5)
    assert fl["events"] == ((1, "fail", 0.2), (2, "revive", (3, 4)))
    assert fl["buttons"] == ((1, 0.5, (0, 1)),) and fl["sync"] is False and fl["phase"] == "zero"
    assert fl["turn_rate"] == 1.5
    assert isinstance(sc.program_bytes(), bytes)
    np.testing.assert_array_equal(scn.layout_of(fl), [[0, 0], [1, 0]])


def test_expr_and_inline_positions(tmp_path):
    sc = scn.load(write(tmp_path, {"expr": "(id)", "layout": [[0, 0], [2, 1]]}))
    assert sc.program is None and sc.program_bytes()
    np.testing.assert_array_equal(scn.layout_of(sc.fields), [[0, 0], [2, 1]])
    assert scn.load(write(tmp_path, {"robots": 3})).program_bytes() is None


@pytest.mark.parametrize("doc, message", [
    ("{", r"s\.json:1:2: not JSON"),
    ("[1]", r"s\.json: a scenario is one JSON object, got list"),
    ({"lose": 0.3}, r"s\.json: unknown key 'lose' \(did you mean 'loss'\?\)"),
    ({"zzz": 1}, r"s\.json: unknown key 'zzz' \(keys: program, expr"),
    ({"loss": 1.5}, r"s\.json: 'loss' must be a non-negative finite number at most 1, got 1\.5"),
    ({"loss": "0.3"}, r"'loss' must be a non-negative finite number at most 1, got '0\.3'"),
    ({"robots": 0}, r"'robots' must be a whole number from 1 to 4294967294, got 0"),
    ({"robots": 2.5}, r"'robots' must be a whole number from 1 to 4294967294, got 2\.5"),
    ({"robots": True}, r"'robots' must be a whole number from 1 to 4294967294, got true"),
    ({"period": 0}, r"'period' must be a positive finite number"),
    ({"jitter": 1}, r"'jitter' must be a non-negative finite number below 1"),
    ({"sync": 1}, r"'sync' must be true or false, got 1"),
    ({"phase": "late"}, r"'phase' must be random, zero or a non-negative number"),
    ({"arena": [0, 0, 1]}, r"'arena' must be four numbers"),
    ({"arena": [0, 0, -1, 1]}, r"'arena' must have x0 < x1"),
    ({"obstacles": [[1, 2]]}, r"'obstacles' item 0 must be a circle \[x, y, r\] or a rectangle"),
    ({"obstacles": [[1, 2, 3], [1, 2, -1]]}, r"'obstacles' item 1 must have a radius >= 0"),
    ({"obstacles": {"x": 1}}, r"'obstacles' must be a list"),
    ({"lights": [["spot", 1, 2, 3]]}, r"'lights' item 0 must be \[\"disk\" or \"point\""),
    ({"lights": [["disk", 1, 2, -3]]}, r"'lights' item 0 must have a positive radius"),
    ({"buttons": [[1, 0, [2]]]}, r"'buttons' item 0 must have a duration that is a positive "
                                          r"finite number of seconds up to 9\.0072e\+09, got 0"),
    ({"buttons": [[1, 1, "some"]]}, r"'buttons' item 0 must name its robots as an id, a list of ids"),
    ({"events": [[1, "explode", 0.5]]}, r"'events' item 0 must be \[time, \"fail\"\|\"revive\"\|\"arrive\""),
    ({"events": [[1, "fail", 2.5]]}, r"'events' item 0 must name its robots as an id, a list of ids, \"all\" or a "
                                     r"fraction in \[0, 1\], got 2\.5"),
    ({"events": [[-1, "fail", 0.5]]}, r"'events' item 0 must have a time that is a non-negative "
                                      r"finite number of seconds up to 9\.0072e\+09, got -1"),
    ({"layout": "hexagonal"}, r"'layout' must be random, grid, hex, line, disk, a \.csv file"),
    ({"layout": [[0, 0], [1]]}, r"'layout' must be a list of \[x, y\] positions"),
    ({"program": 3}, r"'program' must be a non-empty string"),
    ({"program": "a.proto", "expr": "(id)"}, r"give 'program' \(a file\) or 'expr'"),
    ({"rounds": 3, "seconds": 1}, r"give 'rounds' or 'seconds', not both"),
])
def test_bad_scenarios_name_the_file_and_the_key(tmp_path, doc, message):
    with pytest.raises(scn.ScenarioError, match=message):
        scn.load(write(tmp_path, doc))


def test_missing_files(tmp_path):
    with pytest.raises(scn.ScenarioError, match=r"nope\.json: cannot read"):
        scn.load(tmp_path / "nope.json")
    sc = scn.load(write(tmp_path, {"program": "gone.proto"}))
    with pytest.raises(scn.ScenarioError, match=r"s\.json: 'program': no such file .*gone\.proto"):
        sc.program_bytes()
    (tmp_path / "bad.psb").write_bytes(b"PS\x01junk")
    with pytest.raises(scn.ScenarioError, match=r"s\.json: 'program': .*bad\.psb"):
        scn.load(write(tmp_path, {"program": "bad.psb"})).program_bytes()


def sim(argv: list[str], program: bytes | None = None) -> int:
    parser = argparse.ArgumentParser()
    options.add_arguments(parser)
    return handled(cli.run, parser.parse_args(argv), program)  # as psc sim reports errors


def test_cli_runs_a_scenario_and_options_override_it(tmp_path, capsys):
    (tmp_path / "p.proto").write_text("(distance-to (= (id) 0))")
    f = write(tmp_path, {"program": "p.proto", "layout": "line", "robots": 5, "comm_range": 1.01,
                         "rounds": 10, "seed": 2, "sync": True})
    assert sim(["--scenario", str(f), "--json", "-"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert (doc["robots"], doc["rounds"], doc["seed"], doc["scenario"]) == (5, 10, 2, str(f))
    assert [r["value"] for r in doc["results"]] == [0, 1, 2, 3, 4]
    assert sim(["--scenario", str(f), "--robots", "3", "--rounds", "2", "--spacing", "0.5", "--json", "-"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert (doc["robots"], doc["rounds"]) == (3, 2)
    assert [r["value"] for r in doc["results"]] == [0, 0.5, 1.0]
    # a program on the command line wins over the scenario's
    assert sim(["--scenario", str(f), "--rounds", "1", "--json", "-"], cli_program("(+ 7 (id))")) == 0
    assert [r["value"] for r in json.loads(capsys.readouterr().out)["results"]] == [7, 8, 9, 10, 11]


def cli_program(src: str) -> bytes:
    import protoswarm

    return protoswarm.compile(src).to_bytes()


def test_cli_scenario_errors_exit_1(tmp_path, capsys):
    f = write(tmp_path, {"robots": 3})
    assert sim(["--scenario", str(f)]) == 1
    assert "s.json names no program" in capsys.readouterr().err
    (tmp_path / "bad.proto").write_text("(+ 1")
    f = write(tmp_path, {"program": "bad.proto"})
    assert sim(["--scenario", str(f)]) == 1
    err = capsys.readouterr().err
    assert "bad.proto" in err and "Traceback" not in err
    f = write(tmp_path, {"program": "bad.proto", "noise": -1})
    assert sim(["--scenario", str(f)]) == 1
    assert "s.json: 'noise' must be a non-negative" in capsys.readouterr().err


SCENARIOS = sorted(EXAMPLES.glob("*.json"))


@pytest.mark.parametrize("path", SCENARIOS, ids=[p.stem for p in SCENARIOS])
def test_example_scenarios_load(path):
    sc = scn.load(path)
    assert sc.description and sc.program is not None and sc.program.is_file()
    assert sc.program_bytes()


@pytest.mark.parametrize("path", SCENARIOS, ids=[p.stem for p in SCENARIOS])
def test_example_scenarios_run(path, capsys):
    assert sim(["--scenario", str(path), "--seconds", "0.5", "--json", "-"]) == 0
    doc = json.loads(capsys.readouterr().out)
    sc = scn.load(path)
    assert doc["robots"] == sc.fields["robots"] and doc["mode"] == ("sync" if sc.fields.get("sync") else "async")
    assert doc["rounds"] == 5 and len(doc["results"]) == doc["robots"]


def test_metrics_are_plain_data_checked_on_load(tmp_path):
    sc = scn.from_dict({"expr": "(distance-to (= (id) 0))", "metrics": {
        "sources": {"count": "output", "equals": 0}, "mean": {"mean": "output"}}}, tmp_path / "m.json")

    class Fake:  # what a metric reads of a swarm
        n = 4
        outputs = np.array([[0.0], [1.5], [np.inf], [0.0]], np.float32)
        alive = np.array([True, True, True, False])
        status = np.zeros(4, np.int32)

    assert sc.metrics["sources"](Fake()) == 1.0  # robot 3 reads 0 but is dead
    assert sc.metrics["mean"](Fake()) == pytest.approx(0.75)
    for bad, message in [({"x y": {"mean": "output"}}, "metric name"), ({"m": {"median": "output"}}, "metric 'm'"),
                         ({"m": 3}, "must be an object"), ([1], "'metrics' must be an object")]:
        with pytest.raises(scn.ScenarioError, match=message):
            scn.from_dict({"expr": "1", "metrics": bad}, tmp_path / "m.json")
