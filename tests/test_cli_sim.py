"""`psc sim`'s options (sim/cli/simulate.py): JSON results, summaries, and clean errors."""

from __future__ import annotations

import argparse
import io
import json
import math
import subprocess
import sys

import numpy as np
import pytest

import protoswarm
from protoswarm.psc import handled
from protoswarm.sim.cli import options, progress
from protoswarm.sim.cli import simulate as cli


def sim(argv: list[str], program: bytes) -> int:
    parser = argparse.ArgumentParser()
    options.add_arguments(parser)
    return handled(cli.run, parser.parse_args(argv), program)  # as psc sim reports errors


@pytest.fixture(scope="module")
def distance() -> bytes:
    return protoswarm.compile("(distance-to (= (id) 0))").to_bytes()


def test_json_results_for_a_grid(tmp_path, distance):
    out = tmp_path / "sub" / "r.json"
    assert sim(["--robots", "9", "--layout", "grid", "--comm-range", "1.01", "--rounds", "20",
                "--seed", "4", "--json", str(out)], distance) == 0
    doc = json.loads(out.read_text())
    assert (doc["robots"], doc["rounds"], doc["seed"]) == (9, 20, 4)
    assert [r["id"] for r in doc["results"]] == list(range(9))
    assert [r["value"] for r in doc["results"]] == [0, 1, 2, 1, 2, 3, 2, 3, 4]
    assert doc["results"][4]["position"] == [1.5, 1.5] and doc["results"][0]["rgb"] == [0, 0, 0]


def test_json_to_stdout_writes_inf_as_a_json_number(capsys, distance):
    # two robots out of range of each other: robot 1 never hears the leader
    assert sim(["--robots", "2", "--layout", "random", "--comm-range", "0", "--rounds", "3", "--json", "-"],
               distance) == 0
    text = capsys.readouterr().out
    assert '"value":Infinity' in text and '"inf"' not in text
    values = np.array([r["value"] for r in json.loads(text)["results"]])
    assert values.dtype == np.float64 and values[0] == 0 and np.isposinf(values[1])


def test_tuple_outputs_nest_as_the_debug_shape_says(capsys):
    prog = protoswarm.compile("(tup (id) (tup (- 0 (inf)) (/ 0 0)) 'here)").to_bytes()
    assert sim(["--robots", "2", "--rounds", "1", "--json", "-"], prog) == 0
    doc = json.loads(capsys.readouterr().out)
    one, (minus_inf, nan), here = doc["results"][1]["value"]
    assert (one, here) == (1, "here") and minus_inf == -math.inf and math.isnan(nan)


def test_flat_list_without_debug_info(capsys):
    prog = protoswarm.compile("(tup (id) 2 (tup 3))").bytecode.stripped().to_bytes()
    assert sim(["--robots", "1", "--rounds", "1", "--json", "-"], prog) == 0
    assert json.loads(capsys.readouterr().out)["results"][0]["value"] == [0, 2, 3]


def test_csv_layout_and_summary(tmp_path, capsys, distance):
    f = tmp_path / "line.csv"
    f.write_text("x,y\n0,0\n1,0\n2,0\n10,0\n")
    assert sim(["--layout", str(f), "--comm-range", "1", "--rounds", "10", "--sync"], distance) == 0
    out = capsys.readouterr().out
    assert "4 robots, 10 rounds (sync)" in out and "non-finite outputs: 1" in out
    assert "robot 2: 2.0" in out


def test_seed_changes_a_random_layout(capsys, distance):
    runs = []
    for seed in ("1", "2", "1"):
        sim(["--robots", "5", "--rounds", "1", "--seed", seed, "--json", "-"], distance)
        runs.append([r["position"] for r in json.loads(capsys.readouterr().out)["results"]])
    assert runs[0] == runs[2] != runs[1]


@pytest.mark.parametrize("argv, message", [
    (["--robots", "0"], "--robots must be a whole number from 1 to 4294967294, got 0"),
    (["--robots", "many"], "--robots must be a whole number from 1 to 4294967294, got 'many'"),
    (["--rounds", "-1"], "--rounds must be a whole number from 0 to 9007199254740992, got -1"),
    (["--comm-range", "-2"], "--comm-range must be a non-negative"),
    (["--comm-range", "nan"], "--comm-range must be a non-negative"),
    (["--period", "0"], "--period must be a positive"),
    (["--seed", "1.5"], "--seed must be a whole number"),
    (["--layout", "hexagonal"], "--layout must be random, grid, hex, line, disk, a .csv file or a list of [x, y]"),
    (["--layout", "missing.csv"], "missing.csv: cannot read"),
])
def test_bad_options_exit_1_with_a_message(capsys, distance, argv, message):
    assert sim(argv, distance) == 1
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


def test_bad_csv_and_count_mismatch(tmp_path, capsys, distance):
    f = tmp_path / "bad.csv"
    f.write_text("1,2\n3,x\n")
    assert sim(["--layout", str(f)], distance) == 1
    assert f"{f}:2:" in capsys.readouterr().err
    f.write_text("1,2\n3,4\n")
    assert sim(["--layout", str(f), "--robots", "3"], distance) == 1
    assert "places 2 robots" in capsys.readouterr().err


def test_bad_bytecode_exits_1(capsys):
    assert sim(["--robots", "2"], b"PS\x01\x00garbage") == 1
    err = capsys.readouterr().err
    assert "PS_ERR_" in err and "Traceback" not in err


def test_psc_sim_end_to_end(tmp_path):
    out = tmp_path / "r.json"
    argv = ["sim", "-e", "(distance-to (= (id) 0))", "--robots", "16", "--layout", "grid",
            "--comm-range", "1.01", "--rounds", "30", "--json", str(out)]
    r = subprocess.run([sys.executable, "-m", "protoswarm.psc", *argv], capture_output=True,
                       text=True)
    assert r.returncode == 0, r.stderr
    values = [x["value"] for x in json.loads(out.read_text())["results"]]
    assert values[0] == 0 and values[15] == 6 and all(not isinstance(v, str) or math.isinf(float(v))
                                                       for v in values)


def world(argv: list[str]) -> protoswarm.World:
    parser = argparse.ArgumentParser()
    options.add_arguments(parser)
    fields, _ = options.fields_of(parser.parse_args(argv))
    return options.world_of(fields)


def test_every_option_reaches_the_world():
    w = world(["--robots", "12", "--layout", "hex", "--spacing", "0.7", "--comm-range", "1.5",
               "--period", "0.2", "--phase", "zero", "--jitter", "0.1", "--drift", "0.02", "--tick", "0.05",
               "--async", "--loss", "0.3", "--loss-growth", "0.2", "--delay", "0.01", "--noise", "0.03",
               "--timeout", "0.9", "--history", "6", "--arena", "0,0,10,5",
               "--obstacle", "circle:5,2,1", "--obstacle", "rect:1,1,2,2",
               "--light", "disk:5,5,2", "--light", "point:0,0,1,0.5", "--button", "1:0.5:0,2-4",
               "--radius", "0.1", "--max-speed", "0.3", "--fail", "2:0.2", "--fail", "3:20%",
               "--revive", "4:1,5", "--arrive", "1:1.0", "--threads", "2", "--budget", "5000",
               "--nbr-capacity", "9"])
    assert (w.robots, w.layout, w.spacing, w.comm_range, w.period, w.phase) == (12, "hex", 0.7, 1.5, 0.2, "zero")
    assert (w.jitter, w.drift, w.tick, w.sync, w.loss, w.loss_growth) == (0.1, 0.02, 0.05, False, 0.3, 0.2)
    assert (w.delay, w.noise, w.timeout, w.history, w.arena) == (0.01, 0.03, 0.9, 6, (0, 0, 10, 5))
    assert w.obstacles == ((5, 2, 1), (1, 1, 2, 2))
    assert w.lights == (("disk", 5, 5, 2, 1.0), ("point", 0, 0, 1, 0.5))
    assert w.buttons == ((1, 0.5, (0, 2, 3, 4)),) and (w.radius, w.max_speed) == (0.1, 0.3)
    assert w.events == ((2, "fail", 0.2), (3, "fail", 0.2), (4, "revive", (1, 5)), (1, "arrive", 1.0))
    assert (w.threads, w.budget, w.nbr_capacity) == (2, 5000, 9)
    assert world(["--sync"]).sync is True


def test_scenario_keys_are_the_worlds_fields():
    import dataclasses

    assert set(cli.scn.WORLD) == {f.name for f in dataclasses.fields(protoswarm.World)}


@pytest.mark.parametrize("argv, message", [
    (["--loss", "2"], "--loss must be a non-negative finite number at most 1, got 2"),
    (["--loss", "lots"], "--loss must be a non-negative finite number at most 1, got 'lots'"),
    (["--jitter", "1"], "--jitter must be a non-negative finite number below 1, got 1"),
    (["--noise", "-0.1"], "--noise must be a non-negative finite number"),
    (["--tick", "0"], "--tick must be a positive finite number"),
    (["--phase", "soon"], "--phase must be random, zero or a non-negative number"),
    (["--arena", "0,0,10"], "--arena must be four numbers x0, y0, x1, y1, got [0, 0, 10]"),
    (["--arena", "0,0,-1,1"], "--arena must have x0 < x1 and y0 < y1"),
    (["--obstacle", "square:1,2,3"], "--obstacle must be circle or rect followed by ':' and numbers"),
    (["--obstacle", "circle:1,2"], "--obstacle circle: takes 3 numbers, got 'circle:1,2'"),
    (["--obstacle", "circle:1,2,-1"], "--obstacle circle:1,2,-1: must have a radius >= 0"),
    (["--obstacle", "rect:1,1,0,0"], "--obstacle rect:1,1,0,0: must have x0 <= x1 and y0 <= y1"),
    (["--light", "disk:1,2,x"], "--light disk:1,2,x: must be"),
    (["--light", "point:1,2,3,4,5"], "--light point: takes 3 or 4 numbers"),
    (["--button", "1:2"], "--button must be TIME:DURATION:IDS"),
    (["--button", "1:0:3"], "--button 1:0:3: must have a duration that is a positive finite number of seconds up to "
     "9.0072e+09, got 0"),
    (["--fail", "5"], "--fail must be TIME:FRACTION or TIME:IDS"),
    (["--fail", "5:1.5"], "--fail 5:1.5: must name its robots as an id, a list of ids"),
    (["--fail", "5:x"], "--fail robot ids are whole numbers or ranges like 5-9, got 'x'"),
    (["--revive", "5:4-2"], "--revive robot ids are whole numbers from 0 or ranges"),
    (["--arrive=-1:0.5"], "--arrive -1:0.5: must have a time that is a non-negative finite number of seconds up to "
     "9.0072e+09, got -1"),
    (["--seconds", "0"], "--seconds must be a positive finite number"),
    (["--seconds", "1", "--rounds", "3"], "give --rounds or --seconds, not both"),
    (["--every", "0"], "--every must be a whole number from 1 to 9007199254740992, got 0"),
    (["--threads", "0"], "--threads must be a whole number from 1 to 4294967295, got 0"),
    (["--spacing", "-1"], "--spacing must be a positive finite number"),
    (["--scenario", "nowhere.json"], "nowhere.json: cannot read"),
])
def test_bad_world_options_exit_1_with_a_message(capsys, distance, argv, message):
    assert sim(argv, distance) == 1
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err and err.count("\n") == 1


def test_seconds_in_lockstep_are_rounds_of_the_period(capsys, distance):
    assert sim(["--robots", "3", "--sync", "--seconds", "2", "--period", "0.25", "--json", "-"], distance) == 0
    assert json.loads(capsys.readouterr().out)["rounds"] == 8


def test_every_writes_snapshots_into_the_json(capsys):
    prog = protoswarm.compile("(rep t 0 (+ t 1))").to_bytes()
    assert sim(["--robots", "2", "--sync", "--rounds", "9", "--every", "3", "--json", "-"], prog) == 0
    doc = json.loads(capsys.readouterr().out)
    assert {"robots", "rounds", "seed", "results"} <= set(doc) and doc["rounds"] == 9
    assert [s["round"] for s in doc["snapshots"]] == [0, 3, 6, 9]  # round 0: the state before the first
    assert [s["results"][0]["value"] for s in doc["snapshots"]] == [0, 3, 6, 9]
    assert sim(["--robots", "2", "--sync", "--rounds", "4", "--every", "2"], prog) == 0
    out = capsys.readouterr().out
    assert "round 2: finite outputs: 2; min 2" in out and "round 4:" in out


class Tty(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_progress_bar_only_on_a_tty_and_not_with_quiet(monkeypatch, capsys, distance):
    argv = ["--robots", "4", "--sync", "--rounds", "120"]
    assert sim(argv, distance) == 0
    assert capsys.readouterr().err == ""  # not a TTY: no bar
    tty = Tty()
    monkeypatch.setattr(sys, "stderr", tty)
    assert sim(argv, distance) == 0
    drawn = tty.getvalue()
    assert drawn.startswith("\r") and "100% |" in drawn and "| 120/120 rounds [" in drawn and drawn.endswith("\n")
    for extra in (["--quiet"], ["--json", "-"]):
        tty.seek(0)
        tty.truncate()
        assert sim(argv + extra, distance) == 0
        assert tty.getvalue() == ""
    capsys.readouterr()


def test_progress_says_done_of_total_and_time_left_and_skips_short_runs():
    tty = Tty()
    with progress.Progress(200, stream=tty) as bar:
        assert bar.enabled
        bar.update(50)
        bar.write("round 50: a line", tty)  # the bar is cleared, the line printed, the bar drawn again
        bar.update(200)
    drawn = tty.getvalue()
    assert "| 50/200 rounds [" in drawn and " left, " in drawn and "round 50: a line\n" in drawn
    assert drawn.endswith("\n") and "| 200/200 rounds [" in drawn.splitlines()[-1]
    assert not progress.Progress(10, stream=tty).enabled  # too short to be worth a bar
    assert progress.Progress(3, stream=tty, at_least=1).enabled  # an experiment's three runs
    assert not progress.Progress(200, stream=io.StringIO()).enabled
    assert progress.every(10) == 1 and progress.every(10_000) == 50


def values(capsys, argv: list[str], src: str) -> tuple[dict, list]:
    assert sim([*argv, "--quiet", "--json", "-"], protoswarm.compile(src).to_bytes()) == 0
    doc = json.loads(capsys.readouterr().out)
    return doc, [r["value"] for r in doc["results"]]


def test_asynchronous_is_the_default_and_sync_is_lockstep(capsys):
    doc, lag = values(capsys, ["--robots", "30", "--rounds", "10"], "(max-hood (nbr-lag))")
    assert doc["mode"] == "async" and len(set(lag)) > 1  # messages of all ages
    doc, lag = values(capsys, ["--robots", "30", "--rounds", "10", "--sync"], "(max-hood (nbr-lag))")
    assert doc["mode"] == "sync" and set(lag) == {0.1}  # lockstep: exactly one period


def test_loss_1_leaves_every_robot_without_neighbours(capsys):
    _, n = values(capsys, ["--robots", "30", "--rounds", "10"], "(sum-hood 1)")
    assert min(n) >= 0 and sum(n) > 0
    _, n = values(capsys, ["--robots", "30", "--rounds", "10", "--loss", "1.0"], "(sum-hood 1)")
    assert set(n) == {0}
    # loss growth alone: certain loss at the edge of the range, none near
    _, n = values(capsys, ["--robots", "30", "--rounds", "10", "--loss-growth", "100"], "(sum-hood 1)")
    _, m = values(capsys, ["--robots", "30", "--rounds", "10"], "(sum-hood 1)")
    assert sum(n) < sum(m)


def test_seconds_run_the_right_number_of_rounds_for_the_period(capsys):
    doc, count = values(capsys, ["--robots", "20", "--seconds", "2", "--period", "0.25", "--phase", "zero"],
                        "(rep t 0 (+ t 1))")
    assert doc["rounds"] == 8 and doc["seconds"] == 2
    assert all(7 <= c <= 9 for c in count)  # each robot's own rounds, give or take the last
    doc, dt = values(capsys, ["--robots", "5", "--seconds", "1", "--period", "0.2"], "(dt)")
    assert doc["rounds"] == 5 and set(dt) == {0.2}


def test_arena_and_obstacles_stop_robots(capsys):
    argv = ["--robots", "40", "--arena", "0,0,5,4", "--radius", "0.1", "--max-speed", "0.5"]
    doc, _ = values(capsys, argv + ["--rounds", "0"], "(id)")
    start = np.array([r["position"] for r in doc["results"]])
    assert start[:, 0].min() >= 0.1 and start[:, 0].max() <= 4.9 and start[:, 1].max() <= 3.9
    doc, bump = values(capsys, argv + ["--seconds", "20"], "(tup (mov (tup 1 0)) (bump))")
    pos = np.array([r["position"] for r in doc["results"]])
    assert pos.min() >= 0.1 - 1e-4 and pos[:, 0].max() <= 4.9 + 1e-4 and pos[:, 1].max() <= 3.9 + 1e-4
    assert np.abs(pos - start).max() > 1  # they did move, until the walls stopped them
    assert sum(b[1] for b in bump) > 20  # most are pressed against a wall
    doc, _ = values(capsys, ["--layout", str(_csv_one_robot()), "--obstacle", "circle:3,0,1", "--seconds", "20",
                             "--radius", "0.1", "--heading", "zero"], "(mov (tup 1 0))")
    # one robot heading for a post it may not enter
    (x, y), = [r["position"] for r in doc["results"]]
    assert math.hypot(x - 3, y) >= 1.1 - 1e-4 and x > 1.5  # it got there, and stopped


def _csv_one_robot():
    import tempfile
    from pathlib import Path

    f = Path(tempfile.mkdtemp()) / "one.csv"
    f.write_text("0,0\n")
    return f


def test_lights_buttons_failures_noise_and_delay_reach_the_robots(capsys):
    base = ["--robots", "40", "--seconds", "3", "--seed", "2"]
    doc, light = values(capsys, base + ["--light", "disk:3,3,2,0.7", "--light", "point:0,0,1,0.5"], "(light)")
    pos = np.array([r["position"] for r in doc["results"]])
    inside = np.hypot(pos[:, 0] - 3, pos[:, 1] - 3) < 2
    point = 0.5 / (1 + np.hypot(pos[:, 0], pos[:, 1]) ** 2)
    np.testing.assert_allclose(light, np.where(inside, np.maximum(0.7, point), point), rtol=1e-5, atol=1e-6)
    _, button = values(capsys, base + ["--button", "2:5:0,3-5"], "(button)")
    assert [i for i, b in enumerate(button) if b] == [0, 3, 4, 5]
    doc, _ = values(capsys, base + ["--fail", "1:0.25", "--fail", "1:39"], "(id)")
    dead = [r["id"] for r in doc["results"] if not r["alive"]]
    assert 39 in dead and 10 <= len(dead) <= 11
    doc, _ = values(capsys, base + ["--fail", "1:0-9", "--revive", "2:0-4"], "(id)")
    assert [r["id"] for r in doc["results"] if not r["alive"]] == [5, 6, 7, 8, 9]
    doc, _ = values(capsys, base + ["--arrive", "5:0,1"], "(id)")
    assert [r["id"] for r in doc["results"] if not r["alive"]] == [0, 1]
    _, clean = values(capsys, base, "(min-hood (nbr-range))")
    _, noisy = values(capsys, base + ["--noise", "0.05"], "(min-hood (nbr-range))")
    assert clean != noisy and np.allclose(clean, noisy, atol=0.3)
    # nothing has arrived 0.25 s into a run whose messages take 0.3 s
    early = ["--robots", "40", "--seconds", "0.25", "--timeout", "1"]
    assert sum(values(capsys, early, "(sum-hood 1)")[1]) > 0
    assert set(values(capsys, early + ["--delay", "0.3"], "(sum-hood 1)")[1]) == {0}


def test_threads_do_not_change_the_results(capsys):
    argv = ["--robots", "300", "--seconds", "3", "--loss", "0.2", "--noise", "0.02", "--jitter", "0.2"]
    runs = [values(capsys, argv + ["--threads", t], "(distance-to (= (id) 0))")[1] for t in ("1", "4")]
    assert runs[0] == runs[1]


def test_drive_moves_a_robot_along_its_waypoints_from_the_command_line_and_a_scenario(tmp_path, capsys):
    way = tmp_path / "leader.csv"
    way.write_text("t,x,y\n0,0,0\n1,0.4,0\n2,0.4,0.4\n")
    prog = protoswarm.compile("(distance-to (= (id) 0))").to_bytes()
    argv = ["--robots", "4", "--layout", "line", "--spacing", "0.5", "--sync", "--seconds", "2.5",
            "--max-speed", "0", "--comm-range", "3", "--json", "-"]
    assert sim([*argv, "--drive", f"0:{way}"], prog) == 0
    doc = json.loads(capsys.readouterr().out)
    np.testing.assert_allclose(doc["results"][0]["position"], [0.4, 0.4], atol=1e-6)
    assert doc["results"][1]["position"] == [0.5, 0]       # the others stand still (max speed 0)
    # robot 0 is still the source, measured from where it is now
    assert doc["results"][1]["value"] == pytest.approx(math.hypot(0.1, 0.4), rel=1e-5)
    sc = tmp_path / "drive.json"
    sc.write_text(json.dumps({"expr": "(distance-to (= (id) 0))", "robots": 4, "layout": "line", "spacing": 0.5,
                              "sync": True, "seconds": 2.5, "max_speed": 0, "comm_range": 3,
                              "drive": [{"robot": 0, "file": "leader.csv"}]}))
    assert sim(["--scenario", str(sc), "--json", "-"], None) == 0
    assert json.loads(capsys.readouterr().out)["results"] == doc["results"]
    for bad, message in [(f"9:{way}", f"--drive 9:{way}: names robot id 9, but there are 4 robots (ids 0..3)"),
                         ("0", "--drive must be ID:FILE.csv"),
                         (f"0:{tmp_path / 'none.csv'}", "none.csv: cannot read")]:
        assert sim([*argv, "--drive", bad], prog) == 1
        err = capsys.readouterr().err
        assert message in err and "Traceback" not in err


def test_order_spatial_renumbers_and_the_summary_says_the_memory(capsys, distance):
    assert sim(["--robots", "400", "--order", "spatial", "--rounds", "1", "--json", "-"], distance) == 0
    doc = json.loads(capsys.readouterr().out)
    pos = np.array([r["position"] for r in doc["results"]])
    assert doc["order"] == "spatial" and np.hypot(*np.diff(pos, axis=0).T).mean() < 3  # ~10 at random
    assert world(["--order", "spatial"]).order == "spatial" and world([]).order == "layout"
    assert sim(["--robots", "400", "--rounds", "1"], distance) == 0
    bytes_line = capsys.readouterr().out.splitlines()[1]
    per_robot = protoswarm.Swarm(distance, protoswarm.World(robots=400)).nbytes / 400
    assert bytes_line.startswith(f"memory: {per_robot:.0f} bytes a robot, ")


def test_each_output_file_is_named_on_stderr_once_written(tmp_path, capsys, distance):
    js, cs = tmp_path / "out" / "run.json", tmp_path / "run.csv"
    assert sim(["--robots", "3", "--rounds", "2", "--json", str(js), "--csv", str(cs)], distance) == 0
    err = capsys.readouterr().err.splitlines()
    assert err == [f"wrote {js} ({js.stat().st_size:,} bytes)", f"wrote {cs} ({cs.stat().st_size:,} bytes)"]
    assert sim(["--robots", "3", "--rounds", "2", "--json", str(js), "--quiet"], distance) == 0
    assert capsys.readouterr().err == ""
    assert sim(["--robots", "3", "--rounds", "2", "--json", "-"], distance) == 0
    assert "wrote" not in capsys.readouterr().err   # the document is the output


def test_the_first_snapshot_is_the_state_before_the_first_round(capsys):
    prog = protoswarm.compile("(rep t 5 (+ t 1))").to_bytes()
    assert sim(["--robots", "2", "--sync", "--rounds", "2", "--every", "1", "--json", "-"], prog) == 0
    snaps = json.loads(capsys.readouterr().out)["snapshots"]
    assert [[r["value"] for r in s["results"]] for s in snaps] == [[0, 0], [6, 6], [7, 7]]


def test_an_experiments_bar_counts_its_runs(monkeypatch):
    from protoswarm.sim.experiments import runner

    class Pool:  # runs in order, as an executor's map returns them
        def map(self, fn, todo):
            return ([{"run": r}] for r in todo)

    tty = Tty()
    with progress.Progress(4, stream=tty, label="fig2 runs", at_least=1) as bar:
        rows = runner.run_all(["a", "b", "c", "d"], Pool(), bar)
    assert [r["run"] for r in rows] == ["a", "b", "c", "d"]
    assert "| 4/4 fig2 runs [" in tty.getvalue()
