"""One rule per World field (sim/world.py), whichever way a value comes in: the Python API
(World, replace, assignment, Swarm's overrides), a scenario file (the message names the file and
the key) and psc sim's options (the message names the option). And one error format: every psc
subcommand's user error is the single line `psc: error: ...`, exit status 1 (2 for usage)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

import protoswarm
from protoswarm.errors import PscError, UsageError
from protoswarm.psc import main as psc_main
from protoswarm.sim import layouts, recording
from protoswarm.sim import scenario as scn
from protoswarm.sim.cli import options, view
from protoswarm.sim.cli import simulate as cli
from protoswarm.sim.rules import FieldError
from protoswarm.sim.world import ACTIONS, World

TWO = [[0.0, 0.0], [1.0, 0.0]]  # two robots, so robot ids and per-robot lists can be checked

# (field, the value in Python, in a scenario's JSON, psc sim's options); each refused by one rule
REFUSED = [
    ("drift", 0.7, 0.7, ["--drift", "0.7"]),
    ("drift", -0.1, -0.1, ["--drift=-0.1"]),
    ("loss", 1.5, 1.5, ["--loss", "1.5"]),
    ("comm_range", float("inf"), float("inf"), ["--comm-range", "inf"]),  # JSON's Infinity
    ("period", 0, 0, ["--period", "0"]),
    ("period", 5000, 5000, ["--period", "5000"]),          # above 32-bit microseconds
    ("jitter", 1, 1, ["--jitter", "1"]),
    ("timeout", 0, 0, ["--timeout", "0"]),
    ("history", 0, 0, ["--history", "0"]),
    ("nbr_capacity", 0, 0, ["--nbr-capacity", "0"]),
    ("robots", 0, 0, ["--robots", "0"]),
    ("phase", "late", "late", ["--phase", "late"]),
    ("arena", (0, 0, -1, 1), [0, 0, -1, 1], ["--arena=0,0,-1,1"]),
    ("obstacles", [(1, 1, -0.5)], [[1, 1, -0.5]], ["--obstacle", "circle:1,1,-0.5"]),
    ("obstacles", [(2, 2, 1, 1)], [[2, 2, 1, 1]], ["--obstacle", "rect:2,2,1,1"]),
    ("lights", [("disk", 0, 0, 0)], [["disk", 0, 0, 0]], ["--light", "disk:0,0,0"]),
    ("buttons", [(1, 0, [0])], [[1, 0, [0]]], ["--button", "1:0:0"]),
    ("events", [(-1, "fail", 0.5)], [[-1, "fail", 0.5]], ["--fail=-1:0.5"]),
    ("events", [(1, "revive", 1.5)], [[1, "revive", 1.5]], ["--revive", "1:1.5"]),
    ("events", [(1, "fail", [5])], [[1, "fail", [5]]], ["--fail", "1:5"]),       # robot 5 of 2
    ("drive", [(7, [(0, 0, 0)])], [{"robot": 7, "path": [[0, 0, 0]]}], None),   # --drive reads a file
]
# values the same rules accept, the decisions among them: a circle of radius 0 is a post, a
# rectangle of zero width a wall, a fraction of 0 or an empty list of ids names nobody
ACCEPTED = [
    ("drift", 0.49, 0.49, ["--drift", "0.49"]),
    ("obstacles", [(1, 1, 0)], [[1, 1, 0]], ["--obstacle", "circle:1,1,0"]),
    ("obstacles", [(1, 1, 1, 2)], [[1, 1, 1, 2]], ["--obstacle", "rect:1,1,1,2"]),
    ("events", [(1, "fail", 0.0)], [[1, "fail", 0.0]], ["--fail", "1:0.0"]),
    ("events", [(1, "arrive", [1])], [[1, "arrive", [1]]], ["--arrive", "1:1"]),
    ("timeout", 0.3, 0.3, ["--timeout", "0.3"]),
]


def world_error(field: str, value: object) -> FieldError:
    with pytest.raises(FieldError) as e:
        World(layout=TWO, **{field: value})
    assert e.value.field == field and str(e.value) == f"{field} {e.value.problem}"
    return e.value


def scenario_error(tmp_path: Path, field: str, value: object) -> str:
    path = tmp_path / "s.json"
    path.write_text(json.dumps({"expr": "(id)", "layout": TWO, field: value}))
    with pytest.raises(scn.ScenarioError) as e:
        scn.load(path)
    return str(e.value)


def psc_sim(capsys, argv: list[str]) -> tuple[int, str]:
    capsys.readouterr()
    rc = psc_main(["sim", "-e", "(id)", "--layout", "line", "--robots", "2", "--rounds", "1", *argv])
    return rc, capsys.readouterr().err


@pytest.mark.parametrize("field, value, doc, argv", REFUSED, ids=[f"{r[0]}={r[1]}" for r in REFUSED])
def test_each_front_end_refuses_with_the_worlds_rule(tmp_path, capsys, field, value, doc, argv):
    e = world_error(field, value)
    if field == "robots":  # a layout of positions says its own count
        with pytest.raises(FieldError, match="robots must be a whole number from 1 to 4294967294, got 0"):
            World(robots=0)
    else:
        assert scenario_error(tmp_path, field, doc) == f"{tmp_path / 's.json'}: {field!r} {e.problem}"
    if argv is None:
        return
    rc, err = psc_sim(capsys, argv)
    option = argv[0].split("=")[0]
    if e.problem.startswith("item 0 "):  # a repeatable option: its own text, then the item's problem
        text = argv[1] if len(argv) > 1 else argv[0].split("=", 1)[1]
        assert err == f"psc: error: {option} {text}: {e.problem.removeprefix('item 0 ')}\n"
    else:
        assert err == f"psc: error: {option} {e.problem}\n"
    assert rc == 1


@pytest.mark.parametrize("field, value, doc, argv", ACCEPTED, ids=[f"{r[0]}={r[1]}" for r in ACCEPTED])
def test_each_front_end_accepts_what_the_world_accepts(tmp_path, capsys, field, value, doc, argv):
    World(layout=TWO, **{field: value})
    path = tmp_path / "s.json"
    path.write_text(json.dumps({"expr": "(id)", "layout": TWO, field: doc}))
    assert scn.load(path).fields[field] == World.check(field, value)
    rc, err = psc_sim(capsys, argv)
    assert (rc, err) == (0, "")


def test_the_rules_run_however_a_field_is_set():
    w = World(layout=TWO)
    for set_it in (lambda: World(drift=0.7), lambda: w.replace(drift=0.7), lambda: setattr(w, "drift", 0.7),
                   lambda: protoswarm.Swarm(protoswarm.compile("1"), w, drift=0.7)):
        with pytest.raises(FieldError, match=r"^drift must be a non-negative finite number below 0\.5, got 0\.7$"):
            set_it()
    assert w.drift == 0.0
    assert isinstance(FieldError("drift", "x"), (PscError, ValueError))  # the API's old ValueError still catches it


def test_the_rules_that_join_fields():
    with pytest.raises(FieldError, match="period must be one number in a sync world"):
        World(layout=TWO, sync=True, period=[0.1, 0.2])
    World(layout=TWO, sync=True, period=[0.1, 0.1])
    with pytest.raises(FieldError, match=r"drift must have one value per robot \(2\), got 3"):
        World(layout=TWO, drift=[0.1, 0.2, 0.3])
    with pytest.raises(FieldError, match=r"drift item 1 must be a finite number in \(-0\.5, 0\.5\), got 0\.5"):
        World(layout=TWO, drift=[-0.4, 0.5])
    # a .csv layout's count is known only when the Swarm reads it: the same rule, then
    w = World(layout="pos.csv", events=[(1, "fail", [5])])
    with pytest.raises(FieldError, match=r"events item 0 names robot id 5, but there are 2 robots"):
        w.validate(2)


def test_a_per_robot_value_from_a_scenario(tmp_path):
    path = tmp_path / "s.json"
    path.write_text(json.dumps({"expr": "(id)", "layout": TWO, "sync": True, "period": [0.1, 0.2]}))
    with pytest.raises(scn.ScenarioError, match=r"s\.json: 'period' must be one number in a sync world"):
        scn.load(path)


def test_the_actions_are_one_list():
    assert ACTIONS == ("fail", "revive", "arrive")
    parser = cli.argparse.ArgumentParser()
    options.add_arguments(parser)
    for action in ACTIONS:  # an option per action, none besides
        assert parser.parse_args([f"--{action}", "1:0"]).__dict__[action] == ["1:0"]
    assert {o.dest for o in parser._actions} & {"fail", "revive", "arrive", "explode"} == set(ACTIONS)
    for action in ACTIONS:
        World(events=[(1, action, 0.5)])
    with pytest.raises(FieldError, match=r'events item 0 must be \[time, "fail"\|"revive"\|"arrive", robots\]'):
        World(events=[(1, "explode", 0.5)])


def test_library_errors_are_the_one_type():
    for cls in (scn.ScenarioError, layouts.LayoutError, recording.RecordingError, FieldError):
        assert issubclass(cls, PscError) and issubclass(cls, ValueError)
    assert UsageError.status == 2 and PscError.status == 1
    assert not hasattr(view, "ViewError") and not hasattr(cli, "CliError")


# one line, one format, for every subcommand ----------------------------------------------------

@pytest.fixture
def files(tmp_path: Path) -> Path:
    (tmp_path / "ok.proto").write_text("(id)")
    (tmp_path / "bad.psb").write_bytes(b"PS\x01junk")
    (tmp_path / "bad.rrd").write_text("hello")
    return tmp_path


USER_ERRORS = [  # argv (in the files' folder), exit status, what the line says
    (["compile", "none.proto"], 1, "cannot read none.proto"),
    (["compile", "ok.proto", "-o", "ok.proto/x.psb"], 1,
     "-o: cannot write ok.proto/x.psb: ok.proto is not a directory"),
    (["disasm", "bad.psb"], 1, "bad.psb: truncated"),
    (["sim", "ok.proto", "--drift", "0.7"], 1, "--drift must be a non-negative finite number below 0.5"),
    (["sim", "bad.psb"], 1, "bad.psb: truncated"),
    (["sim", "ok.proto", "-e", "(id)"], 1, "give a program file or -e EXPR, not both"),
    (["sim", "--scenario", "none.json"], 1, "none.json: cannot read"),
    (["sim", "ok.proto", "--robots", "2", "--rounds", "1", "--json", "ok.proto/x.json"], 1, "--json: cannot write"),
    (["sim", "ok.proto", "--target", "swarmbot"], 2, "--target is the firmware target of --backend emulated"),
    (["view", "none.rrd"], 1, "cannot read none.rrd"),
    (["view", "bad.rrd", "--web"], 1, "bad.rrd is not a rerun recording"),
    (["view", "bad.rrd", "--port", "80"], 2, "--port needs --web"),
    (["view", "bad.rrd", "--web", "--port", "http"], 2, "--port must be a whole number"),
    (["experiment", "fig99"], 1, "no experiment 'fig99'"),
    (["experiment", "fig7", "--sweep", "drift"], 1, "--sweep must be KEY=V1,V2,..."),
    (["firmware", "build", "ok.proto", "--target", "swarmbot", "--neighbours", "100000"], 1,
     "ok.proto: the neighbour table holds 1 to 255 neighbours, not 100000"),
]


@pytest.mark.parametrize("argv, status, message", USER_ERRORS, ids=[" ".join(a[:2]) for a, _, _ in USER_ERRORS])
def test_every_subcommands_user_error_is_one_line(files, monkeypatch, capsys, argv, status, message):
    monkeypatch.chdir(files)
    assert psc_main(argv) == status
    captured = capsys.readouterr()
    assert captured.err.startswith(f"psc: error: {message}") and captured.err.count("\n") == 1, captured.err
    assert captured.out == ""


@pytest.mark.parametrize("argv", [["frob"], ["sim", "--robots"], ["view"], ["experiment"], ["firmware", "build"],
                                  ["compile", "x.proto", "--max-depth", "q"]])
def test_usage_errors_end_in_the_same_line_and_exit_2(capsys, argv):
    with pytest.raises(SystemExit) as e:
        psc_main(argv)
    assert e.value.code == 2
    lines = capsys.readouterr().err.splitlines()
    assert lines[0].startswith("usage: psc") and lines[-1].startswith("psc: error: ")


def test_the_recording_script_reports_as_psc_does(tmp_path):
    done = subprocess.run([sys.executable, "-m", "protoswarm.sim.cli.record", "-e", "(id)", "-o", str(tmp_path),
                           "--robots", "2", "--rounds", "1"], capture_output=True, text=True, timeout=120)
    assert done.returncode == 1 and done.stderr == f"psc: error: cannot write {tmp_path}: Is a directory\n"


def test_a_rule_that_joins_fields_names_the_scenario_or_the_option(tmp_path, capsys):
    """A join rule (one period in a sync world) checked once the world is whole: blamed on the
    scenario's key when the scenario set it, on the option when the command line did."""
    doc = tmp_path / "join.json"
    doc.write_text(json.dumps({"expr": "(id)", "robots": 2, "sync": True, "period": [0.1, 0.2], "rounds": 1}))
    capsys.readouterr()
    rc, err = psc_main(["sim", "--scenario", str(doc)]), capsys.readouterr().err
    assert rc == 1 and err == (f"psc: error: {doc}: 'period' must be one number in a sync world (lockstep rounds), "
                               "got one per robot\n")
    rc, err = psc_sim(capsys, ["--sync", "--fail", "0:5"])
    assert rc == 1 and err.startswith("psc: error: --fail 0:5: ") and err.count("\n") == 1, err
