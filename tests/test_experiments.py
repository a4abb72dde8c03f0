"""psc experiment: the runner (parallel seeds and sweeps, one table, Dask), the outputs, and the
numbers of Figure 7 in --quick form (the other experiments: tests/test_experiment_*.py)."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

from protoswarm.psc import main as psc
from protoswarm.sim.experiments import runner


def read(out: Path, name: str) -> tuple[list[dict[str, str]], dict]:
    with open(out / name / f"{name}.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    return rows, json.loads((out / name / f"{name}.json").read_text())


def run_quick(out: Path, name: str) -> tuple[list[dict[str, str]], dict]:
    """psc experiment NAME --quick into out: its four files written; its table and its summary."""
    assert psc(["experiment", name, "--quick", "--out", str(out), "--workers", "2"]) == 0
    for kind in ("csv", "json", "png", "rrd"):
        assert (out / name / f"{name}.{kind}").stat().st_size > 100
    return read(out, name)


def num(row: dict[str, str], key: str) -> float:
    return float(row[key])


def test_fig7_quick_converges_in_every_run_of_every_variant(tmp_path, capsys):
    rows, doc = run_quick(tmp_path, "fig7")
    assert "fig7:" in capsys.readouterr().out
    assert {r["variant"] for r in rows} == {"swarmbot", "loss", "noise", "failures", "emulated"}
    assert {r["backend"] for r in rows if r["variant"] == "emulated"} == {"emulated"}
    assert all(r["converged"] == "1" for r in rows)
    assert all(0.4 < float(r["efficiency"]) <= 1.0 for r in rows)
    assert all(c["holds"] for c in doc["claims"]) and doc["runs"] == len(rows) == 15
    assert doc["setting"]["radius"] == 0.065


def test_a_sweep_is_one_table_and_its_points_differ(tmp_path):
    res = runner.experiment("fig7", tmp_path, seeds=2, quick=True, workers=2, record=False,
                            sweep=runner.parse_sweep(["max_speed=0.15,0.3"]))
    rows, _ = read(tmp_path, "fig7")
    assert len(rows) == 2 * 2 * 5 and {r["max_speed"] for r in rows} == {"0.15", "0.3"}
    slow = [r for r in res.rows if r["max_speed"] == 0.15 and r["variant"] == "swarmbot"]
    fast = [r for r in res.rows if r["max_speed"] == 0.3 and r["variant"] == "swarmbot"]
    # the same seeds, twice as fast: there sooner
    assert all(f["seconds"] < s["seconds"] for f, s in zip(fast, slow))
    assert not (tmp_path / "fig7" / "fig7.rrd").exists()


def test_the_same_runs_on_a_dask_cluster_give_the_same_table(tmp_path):
    distributed = pytest.importorskip("distributed")
    local = runner.experiment("fig7", tmp_path / "local", seeds=1, quick=True, workers=1, record=False)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as c:
        remote = runner.experiment("fig7", tmp_path / "dask", seeds=1, quick=True, scheduler=c.scheduler_address,
                                   record=False)
    assert [runner.public(r) for r in remote.rows] == [runner.public(r) for r in local.rows]
    tables = [(tmp_path / where / "fig7" / "fig7.csv").read_text() for where in ("dask", "local")]
    assert tables[0] == tables[1]


@pytest.mark.parametrize(("argv", "message"), [
    (["experiment", "fig8"], "no experiment 'fig8'"),
    (["experiment", "fig7", "--sweep", "warp=1,2"], "--sweep warp: not a parameter of fig7"),
    (["experiment", "fig7", "--sweep", "max_speed"], "--sweep must be KEY=V1,V2"),
    (["experiment", "fig7", "--seeds", "0"], "--seeds must be a whole number from 1 to 10000, got 0"),
    (["experiment", "fig7", "--seeds", "1" + "0" * 400], "--seeds must be a whole number from 1 to 10000, got a 401-"),
    (["experiment", "fig7", "--workers", "0", "--quick"], "--workers must be a whole number from 1 to 1024, got 0"),
    (["experiment", "fig7", "--sweep", "drift=0.1,0.7"], "--sweep drift=0.7: must be a non-negative finite number"),
    (["experiment", "fig7", "--sweep", "seed=5000000000"], "--sweep seed: not a parameter of fig7"),
])
def test_bad_experiment_options_are_one_line_and_exit_1(capsys, argv, message, tmp_path):
    assert psc([*argv, "--out", str(tmp_path)]) == 1
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1 and "Traceback" not in err


def test_an_unwritable_output_folder_fails_before_running(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("")
    assert psc(["experiment", "fig7", "--quick", "--out", str(blocker / "sub")]) == 1
    assert "cannot write to" in capsys.readouterr().err


def test_a_swept_value_the_simulator_refuses_names_the_run(tmp_path, capsys):
    argv = ["experiment", "fig7", "--quick", "--seeds", "1", "--no-record", "--out", str(tmp_path)]
    assert psc([*argv, "--sweep", "fail_at=-1", "--workers", "2"]) == 1
    err = capsys.readouterr().err
    assert "fig7, failures, seed 0" in err and "fail_at=-1" in err and "Traceback" not in err and err.count("\n") == 1
