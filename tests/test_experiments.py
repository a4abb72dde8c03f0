"""psc experiment: the runner (parallel seeds and sweeps, one table, Dask), the outputs, and the
numbers of Figure 7 in --quick form (the other experiments: tests/test_experiment_*.py)."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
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
    # emulated SwarmBots in the SwarmBot setting: the native runs of the same seeds, bit for bit
    native = {r["seed"]: r for r in rows if r["variant"] == "swarmbot"}
    for r in (r for r in rows if r["variant"] == "emulated"):
        assert (r["seconds"], r["path_length"]) == (native[r["seed"]]["seconds"], native[r["seed"]]["path_length"])
    assert doc["setting"]["radius"] == 0.065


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


def test_fig7_draws_each_path_over_its_own_seeds_robots(tmp_path, monkeypatch):
    from protoswarm.sim.experiments import fig7, plots

    figures = []
    monkeypatch.setattr(plots, "save", lambda fig, path, title: figures.append(fig))
    rng = np.random.default_rng(0)
    rows = [{"variant": "swarmbot", "seed": s, "converged": True, "seconds": 5.0, "efficiency": 0.9, "leader": 0,
             "_start": rng.uniform(0, 3.5, (40, 2)), "_path": rng.uniform(0, 3.5, (7, 2))} for s in range(3)]
    summary = {"variants_summary": {"swarmbot": {"converged": 3, "runs": 3}}}
    fig7.plot(rows, summary, tmp_path / "fig7.png")
    (fig,) = figures
    for ax, r in zip(fig.axes, rows):  # panel k: seed k's robots, and seed k's path
        assert np.allclose(ax.collections[0].get_offsets(), r["_start"])
        assert np.allclose(np.c_[ax.lines[0].get_xdata(), ax.lines[0].get_ydata()], r["_path"])
        assert f"seed {r['seed']}" in ax.get_title()


def test_a_sweep_is_one_table_its_points_differ_and_every_points_claims_count(tmp_path, capsys):
    argv = ["experiment", "fig7", "--quick", "--seeds", "2", "--no-record", "--out", str(tmp_path), "--workers", "2",
            "--sweep", "max_speed=0.15,0.3"]
    assert psc(argv) == 0
    out = capsys.readouterr().out
    rows, doc = read(tmp_path, "fig7")
    assert len(rows) == 2 * 2 * 5 and {r["max_speed"] for r in rows} == {"0.15", "0.3"}
    slow = [r for r in rows if r["max_speed"] == "0.15" and r["variant"] == "swarmbot"]
    fast = [r for r in rows if r["max_speed"] == "0.3" and r["variant"] == "swarmbot"]
    # the same seeds, twice as fast: there sooner
    assert all(num(f, "seconds") < num(s, "seconds") for f, s in zip(fast, slow))
    assert not (tmp_path / "fig7" / "fig7.rrd").exists()
    # one claim per variant per sweep point (not one per variant over both), each tagged with its point
    variants = ["swarmbot", "loss", "noise", "failures", "emulated"]
    assert sorted((c["sweep"]["max_speed"], c["variant"]) for c in doc["claims"]) == \
        sorted((s, v) for s in (0.15, 0.3) for v in variants)
    assert all(c["ours"].startswith(f"max_speed={c['sweep']['max_speed']}: ") for c in doc["claims"])
    assert all(c["holds"] == all(r["converged"] == "1" for r in rows if r["variant"] == c["variant"]
                                 and num(r, "max_speed") == c["sweep"]["max_speed"]) for c in doc["claims"])
    count = doc["claims_count"]
    assert count == {"held": sum(c["holds"] for c in doc["claims"]), "total": 10, "variants": variants,
                     "sweep_points": 2}
    assert f"{count['held']} of 10 claims hold (5 variants, 2 sweep points)" in out


def test_without_a_sweep_the_count_is_of_the_variants():
    claims = [{"variant": "a", "holds": True}, {"variant": "b n=40", "holds": False}, {"variant": "b", "holds": True}]
    todo = [runner.Run("fig7", v, seed, True) for v in ("a", "b") for seed in range(2)]
    count = runner.count_claims(claims, todo, {})
    assert count == {"held": 2, "total": 3, "variants": ["a", "b"], "sweep_points": 1}
    assert runner.claims_line(count) == "2 of 3 claims hold (2 variants)"
