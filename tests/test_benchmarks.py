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


@pytest.mark.skipif(shutil.which("gcc") is None, reason="no gcc")
def test_bench_vm_runs(capsys):
    bench = load("bench_vm")
    assert bench.main(["--sizes", "1000", "--ks", "16", "--seconds", "0.01", "--reps", "1"]) == 0
    out = capsys.readouterr().out
    (line,) = [ln for ln in out.splitlines() if ln.split() and ln.split()[0] == "1000"]
    deg = float(line.split()[2])
    assert 10 < deg < 22
