"""`psc sim`'s options (sim/cli.py): JSON results, summaries, and clean errors."""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys

import pytest

import protoswarm
from protoswarm.sim import cli


def sim(argv: list[str], program: bytes) -> int:
    parser = argparse.ArgumentParser()
    cli.add_arguments(parser)
    return cli.run(parser.parse_args(argv), program)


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


def test_json_to_stdout_writes_inf_as_a_string(capsys, distance):
    # two robots out of range of each other: robot 1 never hears the leader
    assert sim(["--robots", "2", "--layout", "random", "--comm-range", "0", "--rounds", "3", "--json", "-"],
               distance) == 0
    doc = json.loads(capsys.readouterr().out)
    assert [r["value"] for r in doc["results"]] == [0, "inf"]


def test_tuple_outputs_nest_as_the_debug_shape_says(capsys):
    prog = protoswarm.compile("(tup (id) (tup (- 0 (inf)) (/ 0 0)) 'here)").to_bytes()
    assert sim(["--robots", "2", "--rounds", "1", "--json", "-"], prog) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["results"][1]["value"] == [1, ["-inf", "nan"], "here"]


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
    (["--robots", "0"], "--robots must be at least 1"),
    (["--robots", "many"], "--robots must be a whole number"),
    (["--rounds", "-1"], "--rounds must be at least 0"),
    (["--comm-range", "-2"], "--comm-range must be a non-negative"),
    (["--comm-range", "nan"], "--comm-range must be a non-negative"),
    (["--period", "0"], "--period must be a positive"),
    (["--seed", "1.5"], "--seed must be a whole number"),
    (["--layout", "hexagonal"], "--layout must be random, grid or a .csv file"),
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
    r = subprocess.run([sys.executable, "-m", "protoswarm.compiler.psc", *argv], capture_output=True,
                       text=True)
    assert r.returncode == 0, r.stderr
    values = [x["value"] for x in json.loads(out.read_text())["results"]]
    assert values[0] == 0 and values[15] == 6 and all(not isinstance(v, str) or math.isinf(float(v))
                                                       for v in values)
