"""The benchmarks stay runnable: a tiny run of each, checking what they compute, never how fast."""

from __future__ import annotations

import importlib.util
import shutil
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def load(name: str):
    spec = importlib.util.spec_from_file_location(name, ROOT / "benchmarks" / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_bench_sim_runs_and_checks_the_vm_against_the_loop(capsys):
    """bench_sim's distance-to check compares the VM's outputs with the hand-written loop's; a
    disagreement raises. Every program gets a row with a positive rate and a memory figure."""
    bench = load("bench_sim")
    assert bench.main(["--sizes", "1000", "--threads", "1", "--seconds", "0.01", "--reps", "1"]) == 0
    out = capsys.readouterr().out
    rows = {ln.split()[0]: ln.split() for ln in out.splitlines() if ln.split() and ln.split()[0] in
            ("dist", "grad", "disp", "dist50")}
    assert set(rows) == {"dist", "grad", "disp", "dist50"}
    for cols in rows.values():
        assert cols[1] == "1,000" and float(cols[4].replace(",", "")) > 0
        assert 20 < float(cols[3]) < 60    # neighbours per robot: ~30, ~45 for dist50
    assert "MIT Proto" in out and "the hand-written loop" in out
    moving = {ln.split()[0]: ln.split() for ln in out.splitlines() if ln.split() and
              ln.split()[0] in ("brownian+dist", "disperse")}
    assert set(moving) == {"brownian+dist", "disperse"}
    for name, cols in moving.items():   # still, moving, of still, no lists (and the C floor)
        rates = [float(c.replace(",", "")) for c in cols[2:]]
        assert len(rates) == (5 if name == "brownian+dist" else 4) and min(rates) > 0, cols


@pytest.mark.skipif(shutil.which("gcc") is None, reason="no gcc")
def test_bench_vm_runs(capsys):
    bench = load("bench_vm")
    assert bench.main(["--sizes", "1000", "--ks", "16", "--seconds", "0.01", "--reps", "1"]) == 0
    out = capsys.readouterr().out
    (line,) = [ln for ln in out.splitlines() if ln.split() and ln.split()[0] == "1000"]
    deg = float(line.split()[2])
    assert 10 < deg < 22


def test_bench_emulated_runs(capsys):
    """bench_emulated prints a row per program, world and size with both rates and their ratio."""
    if shutil.which("arm-none-eabi-gcc") is None:
        pytest.skip("no ARM cross compiler")
    bench = load("bench_emulated")
    assert bench.main(["--sizes", "70", "--rounds", "2", "--reps", "1"]) == 0
    rows = [ln.split("|")[1:-1] for ln in capsys.readouterr().out.splitlines() if ln.startswith("| ") and
            not ln.startswith("| program")]
    assert {(r[0].strip(), r[1].strip()) for r in rows} == {(p, w) for p in ("distance-to", "dilate-leader")
                                                              for w in ("sync", "swarmbot")}
    for r in rows:
        emulated, two, native, times = (float(c.replace(",", "")) for c in r[4:8])
        assert emulated > 0 and two > 0 and native > 0
        assert times == pytest.approx(native / emulated, rel=0.02, abs=1)


def test_bench_big_runs(capsys):
    """bench_big prints a Swarm row (build, each round, bytes a robot) and a psc sim row per order."""
    bench = load("bench_big")
    assert bench.main(["--robots", "3000", "--rounds", "2"]) == 0
    lines = capsys.readouterr().out.splitlines()
    swarm = [ln.split() for ln in lines if ln.startswith("Swarm ")]
    assert [r[1] for r in swarm] == ["layout", "spatial"]
    for r in swarm:
        build, rounds, per_robot = float(r[2]), [float(t) for t in r[3:5]], float(r[5])
        assert build > 0 and all(t > 0 for t in rounds) and 300 < per_robot < 2000
    psc = [ln for ln in lines if ln.startswith("psc sim ")]
    assert len(psc) == 2 and all("(memory: " in ln and " bytes a robot" in ln for ln in psc)


def test_average_benchmark_runs(capsys):
    """benchmarks/average.py: a row per program, the library's on fewer exports than the old
    definitions, and every one reaching the exact mean in lockstep, before and after the failures."""
    bench = load("average")
    assert bench.main(["--robots", "100", "--seeds", "1"]) == 0
    rows = {ln[:18].strip(): ln[18:] for ln in capsys.readouterr().out.splitlines()[1:]}
    assert set(rows) == set(bench.PROGRAMS)
    exports = {k: int(v.split(" exports")[0].split()[-1]) for k, v in rows.items()}
    assert exports["average"] < exports["old average"] and exports["swarm-average"] < exports["old swarm-average"]
    assert all("None" not in v for v in rows.values()), rows
