"""What psc's commands write and how they end (issue 11): failed rounds in psc sim's JSON and
--strict; output paths checked before anything runs; write failures as one line, leaving no file
that looks whole (bindings/outputs.py)."""

from __future__ import annotations

import argparse
import json
import os
import resource
import signal
import subprocess
import sys
from pathlib import Path

import pytest

import protoswarm
from protoswarm.errors import handled
from protoswarm.outputs import Output, OutputError, check_dir
from protoswarm.sim.cli import options
from protoswarm.sim.cli import simulate as cli

ROOT = Path(__file__).resolve().parent.parent
# a recursion that branches: 2^16 calls, far over the budget, every round
RUNAWAY = "(def f (n) (if (> n 0) (+ (f (- n 1)) (f (- n 1))) 0)) (f 15)"
DEEP = "(def f (n) (if (> n 0) (+ (f (- n 1)) 1) 0)) (f 40)"  # deeper than the default 16 calls
# runs away in its first round only (r starts at 15, so f(15)), then r counts down and fits
ONCE = "(def f (n) (if (> n 0) (+ (f (- n 1)) (f (- n 1))) 0)) (f (rep r 15 (max 0 (- r 1))))"


def sim(argv: list[str], program: bytes) -> int:
    parser = argparse.ArgumentParser()
    options.add_arguments(parser)
    return handled(cli.run, parser.parse_args(argv), program)


def psc(*argv: str, env: dict[str, str] | None = None, **kw) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "protoswarm.psc", *argv], capture_output=True, text=True,
                          timeout=300, cwd=kw.pop("cwd", None), env=env, **kw)


@pytest.fixture(scope="module")
def distance() -> bytes:
    return protoswarm.compile("(distance-to (= (id) 0))").to_bytes()


def files(d: Path) -> list[str]:
    return sorted(p.name for p in d.iterdir())


# failed rounds -------------------------------------------------------------------------------

def test_a_round_over_its_budget_is_in_the_json_and_the_exit_status_with_strict(tmp_path, capsys):
    prog = protoswarm.compile(RUNAWAY).to_bytes()
    out = tmp_path / "r.json"
    argv = ["--robots", "3", "--rounds", "4", "--sync", "--json", str(out)]
    assert sim(argv, prog) == 0  # a result of the program, not an error of psc's
    doc = json.loads(out.read_text())
    assert (doc["failed"], doc["failed_rounds"], doc["errors"]) == (3, 12, {"budget": 3})
    assert [r["status"] for r in doc["results"]] == ["budget"] * 3
    capsys.readouterr()
    out.unlink()
    assert sim([*argv, "--strict"], prog) == 3
    err = capsys.readouterr().err
    assert err == (f"wrote {out} ({out.stat().st_size} bytes)\n"
                   "psc: error: --strict: 12 robot-rounds failed during the run; the latest round failed on "
                   "3 robots (budget x3)\n")
    assert json.loads(out.read_text())["failed_rounds"] == 12  # written before the exit status


def test_statuses_are_the_vms_names_and_a_clean_run_is_ok(capsys, distance):
    prog = protoswarm.compile(DEEP).to_bytes()
    assert sim(["--robots", "2", "--rounds", "2", "--json", "-", "--strict"], prog) == 3
    doc = json.loads(capsys.readouterr().out)
    assert [r["status"] for r in doc["results"]] == ["depth", "depth"] and doc["errors"] == {"depth": 2}
    assert sim(["--robots", "4", "--rounds", "3", "--json", "-", "--strict", "--every", "1"], distance) == 0
    doc = json.loads(capsys.readouterr().out)
    assert {r["status"] for r in doc["results"]} == {"ok"}
    assert (doc["failed"], doc["failed_rounds"], doc["errors"]) == (0, 0, {})
    assert [s["failed_rounds"] for s in doc["snapshots"]] == [0, 0, 0, 0]
    assert {r["status"] for s in doc["snapshots"] for r in s["results"]} == {"ok"}
    from protoswarm.native import lib, status_name, status_word
    assert [status_word(k) for k in (lib.PS_OK, lib.PS_ERR_BUDGET, lib.PS_ERR_DEPTH)] == ["ok", "budget", "depth"]
    assert all(status_name(k).lower().endswith(status_word(k)) for k in range(lib.PS_STATUS_COUNT))


def test_a_round_that_failed_once_still_counts(capsys):
    """The latest rounds all ran, so every status is ok, but the first ones failed: the run says so."""
    prog = protoswarm.compile(ONCE).to_bytes()
    argv = ["--robots", "2", "--rounds", "20", "--sync"]
    assert sim([*argv, "--json", "-"], prog) == 0
    doc = json.loads(capsys.readouterr().out)
    assert {r["status"] for r in doc["results"]} == {"ok"} and doc["failed"] == 0
    assert doc["failed_rounds"] == 2 * 2  # f(15), then f(14): over 100,000 instructions; f(13) fits
    assert sim(argv, prog) == 0
    assert "robot-rounds that failed during the run: 4" in capsys.readouterr().out
    assert sim([*argv, "--strict"], prog) == 3
    assert capsys.readouterr().err == "psc: error: --strict: 4 robot-rounds failed during the run\n"


def test_strict_from_the_command_line(tmp_path):
    done = psc("sim", "-e", RUNAWAY, "--robots", "2", "--rounds", "1", "--strict")
    assert done.returncode == 3 and "robots whose last round failed: 2 (PS_ERR_BUDGET x2)" in done.stdout
    assert done.stderr.startswith("psc: error: --strict: 2 robot-rounds failed") and done.stderr.count("\n") == 1


# output paths, before anything runs ----------------------------------------------------------

@pytest.fixture
def no_swarm(monkeypatch):
    """Building the swarm fails the test: an output error must come first."""
    def refuse(*args, **kw):
        raise AssertionError("the swarm was built before the outputs were checked")
    monkeypatch.setattr(cli, "make_swarm", refuse)


@pytest.mark.parametrize("flag", ["--json", "--csv", "--rerun"])
def test_an_output_under_a_file_fails_before_the_run(tmp_path, capsys, distance, no_swarm, flag):
    (tmp_path / "afile").write_text("x")
    target = tmp_path / "afile" / "sub" / "out.x"
    assert sim(["--robots", "4", flag, str(target)], distance) == 1
    want = f"psc: error: {flag}: cannot write {target}: {tmp_path / 'afile'} is not a directory\n"
    assert capsys.readouterr().err == want
    assert files(tmp_path) == ["afile"]


@pytest.mark.parametrize("flag", ["--json", "--csv", "--rerun"])
def test_an_output_that_is_a_directory_fails_before_the_run(tmp_path, capsys, distance, no_swarm, flag):
    assert sim(["--robots", "4", flag, str(tmp_path)], distance) == 1
    assert capsys.readouterr().err == f"psc: error: {flag}: cannot write {tmp_path}: Is a directory\n"


def unwritable_dir(tmp_path: Path) -> Path:
    """A directory that takes no new file, whoever runs the tests (root writes through modes)."""
    if os.geteuid() != 0:
        d = tmp_path / "ro"
        d.mkdir()
        d.chmod(0o500)
        return d
    if not Path("/sys").is_dir():
        pytest.skip("no /sys to refuse a file as root")
    return Path("/sys")


@pytest.mark.parametrize("flag", ["--json", "--csv", "--rerun"])
def test_an_output_in_a_directory_that_refuses_files_fails_before_the_run(tmp_path, capsys, distance, no_swarm,
                                                                           flag):
    target = unwritable_dir(tmp_path) / "out.x"
    assert sim(["--robots", "4", flag, str(target)], distance) == 1
    err = capsys.readouterr().err
    assert err.startswith(f"psc: error: {flag}: cannot write {target}: ") and err.count("\n") == 1
    assert any(why in err for why in ("Permission denied", "Operation not permitted", "Read-only file system"))


def test_missing_directories_are_made_and_files_replaced_whole(tmp_path, capsys, distance):
    out = tmp_path / "a" / "b"
    (tmp_path / "a").mkdir()
    (tmp_path / "a" / "old.json").write_text("old")
    assert sim(["--robots", "4", "--rounds", "2", "--json", str(out / "r.json"), "--csv", str(out / "r.csv"),
                "--rerun", str(out / "r.rrd")], distance) == 0
    assert files(out) == ["r.csv", "r.json", "r.rrd"]  # no temporary file left
    assert json.loads((out / "r.json").read_text())["rounds"] == 2
    assert oct((out / "r.json").stat().st_mode & 0o777) == oct(0o666 & ~_umask())


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def test_a_run_that_fails_leaves_the_old_files(tmp_path, capsys, distance, monkeypatch):
    paths = {k: tmp_path / f"r.{k}" for k in ("json", "csv", "rrd")}
    for p in paths.values():
        p.write_text("old")

    def boom(swarm, *a, **kw):
        swarm.run(rounds=3)
        raise ZeroDivisionError("injected")
    monkeypatch.setattr(cli, "_run", boom)
    argv = ["--robots", "4", "--json", str(paths["json"]), "--csv", str(paths["csv"]), "--rerun", str(paths["rrd"])]
    assert sim(argv, distance) == 70
    assert "psc: internal error: ZeroDivisionError: injected" in capsys.readouterr().err
    assert {p.read_text() for p in paths.values()} == {"old"} and files(tmp_path) == ["r.csv", "r.json", "r.rrd"]


def test_ctrl_c_keeps_the_rounds_so_far_whole(tmp_path, capsys, distance, monkeypatch):
    def interrupted(swarm, fields, period, bar, every, on_snapshot, samplers):
        for _ in range(3):
            swarm.run(rounds=1)
            for s in samplers:
                s.record(swarm)
        raise KeyboardInterrupt
    monkeypatch.setattr(cli, "_run", interrupted)
    csv_path, json_path = tmp_path / "r.csv", tmp_path / "r.json"
    assert sim(["--robots", "4", "--csv", str(csv_path), "--json", str(json_path)], distance) == 130
    assert capsys.readouterr().err == ""
    assert [line.split(",")[0] for line in csv_path.read_text().splitlines()] == ["round", "0", "1", "2", "3"]
    assert files(tmp_path) == ["r.csv"]  # the JSON is the run's end: there is none


# write failures ------------------------------------------------------------------------------

@pytest.mark.parametrize("flag", ["--json", "--csv", "--rerun"])
def test_a_full_device_is_one_line(tmp_path, flag):
    if not os.path.exists("/dev/full"):
        pytest.skip("no /dev/full")
    done = psc("sim", "-e", "(distance-to (= (id) 0))", "--robots", "30", "--rounds", "3", flag, "/dev/full",
               "--quiet")
    assert done.returncode == 1, done.stderr
    assert done.stderr == f"psc: error: {flag}: cannot write /dev/full: No space left on device\n"


def _file_size_limit(limit: int):
    def apply() -> None:  # writes past `limit` bytes fail with EFBIG instead of killing the process
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
    return apply


@pytest.mark.parametrize("flag, robots, rounds", [("--json", 3000, 2), ("--csv", 20, 5000), ("--rerun", 200, 40)])
def test_a_write_that_fails_during_the_run_leaves_nothing_that_looks_whole(tmp_path, flag, robots, rounds):
    """A file size limit stands in for a disk that fills during the run: the write fails part-way."""
    target = tmp_path / "out.x"
    target.write_text("old")
    done = psc("sim", "-e", "(distance-to (= (id) 0))", "--robots", str(robots), "--rounds", str(rounds),
               "--every", "1", flag, str(target), "--quiet", preexec_fn=_file_size_limit(60_000))
    assert done.returncode == 1, done.stderr
    assert done.stderr == f"psc: error: {flag}: cannot write {target}: File too large\n"
    assert target.read_text() == "old" and files(tmp_path) == ["out.x"]


def test_output_in_place_and_its_errors(tmp_path):
    with pytest.raises(OutputError, match=r"^--x: cannot write /dev/full: No space left on device$"):
        out = Output("/dev/full", "--x")
        out.write("x" * 100_000)
        out.commit()
    (tmp_path / "f").write_text("")
    with pytest.raises(OutputError, match=r"^--out: cannot write to .*/f/d: .*/f is not a directory$"):
        check_dir(tmp_path / "f" / "d", "--out")
    assert check_dir(tmp_path / "new" / "d") == tmp_path / "new" / "d"
    out = Output(tmp_path / "g.txt")
    out.write("partial")
    out.discard()
    assert files(tmp_path) == ["f", "new"]


# the other commands' outputs -------------------------------------------------------------------

def test_experiment_out_is_checked_before_anything_runs(tmp_path):
    (tmp_path / "afile").write_text("x")
    done = psc("experiment", "fig7", "--quick", "--out", str(tmp_path / "afile" / "x"))
    assert done.returncode == 1
    where = tmp_path / "afile"
    assert done.stderr == f"psc: error: --out: cannot write to {where}/x: {where} is not a directory\n"


def test_firmware_output_is_checked_before_the_program_compiles(tmp_path):
    (tmp_path / "afile").write_text("x")
    bad = tmp_path / "bad.proto"
    bad.write_text("(undefined-function 1)")  # would be a compile error, were it compiled
    done = psc("firmware", "build", str(bad), "--target", "swarmbot", "-o", str(tmp_path / "afile" / "fw"))
    assert done.returncode == 1
    where = tmp_path / "afile"
    assert done.stderr == f"psc: error: -o: cannot write to {where}/fw: {where} is not a directory\n"


def test_firmware_build_writes_its_images_whole(tmp_path, monkeypatch):
    from protoswarm.firmware import build as fw

    prog = protoswarm.compile("(distance-to (= (id) 0))").to_bytes(strip=True)

    def no_boot(img):
        raise fw.BuildError("injected: it does not boot")
    monkeypatch.setattr(fw, "_boot_check", no_boot)
    with pytest.raises(fw.BuildError, match="injected"):
        fw.build(prog, "swarmbot", tmp_path / "fw", name="d")
    assert files(tmp_path / "fw") == []  # no image of a build that failed
    monkeypatch.undo()
    img = fw.build(prog, "swarmbot", tmp_path / "fw", name="d")
    assert files(tmp_path / "fw") == ["d.bin", "d.elf", "d.hex", "d.map"] and img.elf == tmp_path / "fw" / "d.elf"
