"""sim/recording.py: recordings read back (rerun.chunk.RrdReader) equal the simulator's state, and
`rerun rrd verify` accepts them; the --rerun options; `psc view`'s errors."""

from __future__ import annotations

import argparse
import json
import os
import socket
import subprocess
import sys
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import protoswarm
from protoswarm import World
from protoswarm.sim import metrics, positions, recording
from protoswarm.sim.cli import record, view
from protoswarm.sim.rules import FieldError

rr = pytest.importorskip("rerun")
from rerun.chunk import RrdReader  # noqa: E402

# robot 0 is the source; LEDs: red near it, blue far, magenta at the source; it moves along x
PROGRAM = """
(let ((d (probe 'd (distance-to (= (id) 0)))))
  (probe 'pair (tup d (id)))
  (rgb (if (= (id) 0) (tup 1 0 1) (if (< d 2) (tup 1 0 0) (tup 0 0 0.5))))
  (mov (tup 0.2 0))
  d)
"""


def quiet_env() -> dict[str, str]:
    return {**os.environ, "CI": "1", "RUST_LOG": "warn"}  # CI: the rerun binary sends no usage data


@pytest.fixture(scope="module")
def program() -> Any:
    return protoswarm.compile(PROGRAM)


def swarm_of(program: Any, **world: Any) -> protoswarm.Swarm:
    base = dict(layout="random", robots=30, sync=True, comm_range=2.0, radius=0.1, max_speed=1.0)
    return protoswarm.Swarm(program, World(**{**base, **world}), seed=3)


def read(path: Path) -> tuple[dict[str, dict[str, Any]], dict[str, dict[int, dict[str, Any]]]]:
    """(static {entity: {component: value}}, temporal {entity: {round: {component: value}}})."""
    static: dict[str, dict[str, Any]] = defaultdict(dict)
    temporal: dict[str, dict[int, dict[str, Any]]] = defaultdict(dict)
    for chunk in RrdReader(path).stream():
        rb = chunk.to_record_batch()
        names = [n for n in rb.schema.names if n != "rerun.controls.RowId"]
        for row in range(rb.num_rows):
            values = {n: rb.column(n)[row].as_py() for n in names}
            if chunk.is_static:
                static[chunk.entity_path].update(values)
            else:
                temporal[chunk.entity_path].setdefault(values["round"], {}).update(values)
    return static, temporal


def rgba(packed: int) -> tuple[int, int, int, int]:
    return (packed >> 24) & 255, (packed >> 16) & 255, (packed >> 8) & 255, packed & 255


def record_by_hand(swarm: protoswarm.Swarm, path: Path, rounds: int, **options: Any) -> dict[int, dict[str, Any]]:
    """Record `rounds` rounds one at a time; the swarm's state at every recorded round, copied."""
    rec = recording.Recorder(swarm, path=path, **options)
    seen: dict[int, dict[str, Any]] = {}
    for _ in range(rounds + 1):
        if rec.record(swarm):
            seen[swarm.round] = dict(positions=swarm.positions.copy(), rgb=swarm.rgb.copy(),
                                     outputs=swarm.outputs.copy(), d=swarm.probe("d").copy(),
                                     pair=swarm.probe("pair").copy(), time=swarm.time,
                                     velocity=swarm.velocity.copy(), heading=swarm.heading.copy(),
                                     alive=swarm.alive.copy())
        swarm.run(1)
    rec.close()
    return seen


def test_positions_colours_and_probes_equal_the_simulators(tmp_path, program):
    swarm = swarm_of(program)
    path = tmp_path / "run.rrd"
    seen = record_by_hand(swarm, path, rounds=6)
    static, temporal = read(path)
    assert sorted(temporal["/world/robots"]) == sorted(seen) == list(range(7))
    for rnd, state in seen.items():
        robots = temporal["/world/robots"][rnd]
        assert robots["time"].total_seconds() == pytest.approx(state["time"], abs=1e-6)
        np.testing.assert_array_equal(np.array(robots["Points2D:positions"], np.float32), state["positions"])
        colours = np.array(robots["Points2D:colors"], np.uint32)
        np.testing.assert_array_equal(colours, recording.led_colours(state["rgb"]))
        lit = state["rgb"].any(axis=1)
        expect = np.rint(np.clip(state["rgb"], 0, 1) * 255).astype(int)
        assert [rgba(int(c))[:3] for c in colours[lit]] == [tuple(c) for c in expect[lit]]
        assert all(rgba(int(c)) == (*recording.LED_OFF, 255) for c in colours[~lit])
        probe = temporal["/world/probes/d"][rnd]
        np.testing.assert_array_equal(np.array(probe["value"], np.float32), state["d"][:, 0])
        np.testing.assert_array_equal(np.array(probe["Points2D:positions"], np.float32), state["positions"])
        pair = temporal["/world/probes/pair"][rnd]
        np.testing.assert_array_equal(np.array(pair["value1"], np.float32), state["pair"][:, 1])
        np.testing.assert_array_equal(np.array(temporal["/world/output"][rnd]["value"], np.float32),
                                      state["outputs"][:, 0])
        d = state["d"][:, 0].astype(np.float64)
        finite = d[np.isfinite(d)]
        stats = [finite.mean(), finite.min(), finite.max()] if finite.size else [np.nan] * 3
        assert temporal["/plots/probes/d"][rnd]["Scalars:scalars"] == pytest.approx(stats, nan_ok=True)
        h = state["heading"]
        v = state["velocity"]
        world_v = np.stack([v[:, 0] * np.cos(h) - v[:, 1] * np.sin(h), v[:, 0] * np.sin(h) + v[:, 1] * np.cos(h)], 1)
        arrows = temporal["/world/robots/velocity"].get(rnd)
        if v.any():
            np.testing.assert_allclose(np.array(arrows["Arrows2D:vectors"]), world_v, atol=1e-6)
    # by the end the gradient has spread: robot 0 magenta, someone red, someone dark blue
    last = [rgba(c)[:3] for c in temporal["/world/robots"][6]["Points2D:colors"]]
    assert last[0] == (255, 0, 255) and (255, 0, 0) in last and (0, 0, 128) in last
    robots = static["/world/robots"]
    assert robots["Points2D:radii"] == [pytest.approx(0.1)]
    assert robots["Points2D:labels"] == [str(i) for i in range(30)] and robots["Points2D:show_labels"] == [False]
    assert static["/plots/probes/pair"]["SeriesLines:names"] == [
        "mean[0]", "min[0]", "max[0]", "mean[1]", "min[1]", "max[1]"]


def test_rerun_rrd_verify_accepts_a_recording(tmp_path, program):
    path = tmp_path / "run.rrd"
    world = dict(arena=(-1, -1, 7, 7), obstacles=[(1, 1, 0.5), (3, 3, 4, 3.5)],
                 lights=[("disk", 5, 5, 1, 1.0), ("point", 0, 5, 1, 0.5)], events=[(0.2, "fail", [2, 3])])
    recording.record(swarm_of(program, **world), path, rounds=8, every=2, links=True, labels=True,
                     metrics={"near": lambda s: float((s.probe("d") < 2).sum())})
    from protoswarm.sim.recording import rerun_program

    done = subprocess.run([rerun_program(), "rrd", "verify", str(path)], capture_output=True, text=True,
                          env=quiet_env(), timeout=120)
    assert done.returncode == 0, done.stderr
    assert "verified without error" in done.stdout + done.stderr


def test_every_k_rounds_and_the_last(tmp_path, program):
    swarm = swarm_of(program)
    path = tmp_path / "run.rrd"
    rec = recording.record(swarm, path, rounds=10, every=4)
    assert rec.rounds == [0, 4, 8, 10]
    assert sorted(read(path)[1]["/world/robots"]) == [0, 4, 8, 10]


def test_a_callback_of_run(tmp_path, program):
    swarm = swarm_of(program)
    rec = recording.Recorder(swarm, path=tmp_path / "run.rrd", every=3)
    rec.record(swarm)
    swarm.run(9, every=1, callback=rec)
    rec.close(swarm)
    assert rec.rounds == [0, 3, 6, 9]


def test_failed_robots_world_links_and_metrics(tmp_path, program):
    world = dict(arena=(-1, -1, 7, 7), obstacles=[(1, 1, 0.5), (3, 3, 4, 3.5)],
                 lights=[("disk", 5, 5, 1, 1.0)], events=[(0.25, "fail", [2, 3])])
    swarm = swarm_of(program, **world)
    path = tmp_path / "run.rrd"
    seen = record_by_hand(swarm, path, rounds=5, links=True, metrics={"alive": lambda s: float(s.alive.sum())})
    static, temporal = read(path)
    for rnd, state in seen.items():
        dead = np.flatnonzero(state["alive"] == 0)
        failed = temporal["/world/robots/failed"][rnd]
        np.testing.assert_array_equal(np.array(failed["Points2D:positions"], np.float32).reshape(-1, 2),
                                      state["positions"][dead])
        assert temporal["/plots/failed"][rnd]["Scalars:scalars"] == [len(dead)]
        assert temporal["/plots/metrics/alive"][rnd]["Scalars:scalars"] == [30 - len(dead)]
        # links: every pair of live robots within range, against brute force
        p = state["positions"].astype(np.float64)
        live = state["alive"] != 0
        d2 = ((p[:, None] - p[None]) ** 2).sum(-1)
        expect = {(i, j) for i, j in zip(*np.nonzero(d2 <= 4.0)) if i < j and live[i] and live[j]}
        strips = np.array(temporal["/world/links"][rnd]["LineStrips2D:strips"], np.float32).reshape(-1, 2, 2)
        index = {tuple(q): i for i, q in enumerate(state["positions"].tolist())}
        got = {tuple(sorted((index[tuple(a)], index[tuple(b)]))) for a, b in strips.tolist()}
        assert got == expect and len(strips) == len(expect)
    assert len(seen) == 6 and any((s["alive"] == 0).any() for s in seen.values())
    assert static["/world/arena"]["Boxes2D:half_sizes"] == [pytest.approx([4, 4])]
    assert np.array(static["/world/obstacles/circles"]["Points2D:positions"]).tolist() == [[1, 1]]
    assert static["/world/obstacles/circles"]["Points2D:radii"] == [0.5]
    assert static["/world/lights"]["Points2D:radii"] == [1.0]
    assert static["/world"]["Transform3D:scale"] == [[1.0, -1.0, 1.0]]


def test_links_against_brute_force():
    rng = np.random.default_rng(5)
    pos = (rng.random((400, 2)) * 12 - 3).astype(np.float32)
    alive = rng.random(400) > 0.1
    pairs = positions.links(pos, 1.5, alive)
    d2 = ((pos[:, None].astype(np.float64) - pos[None]) ** 2).sum(-1)
    expect = {(i, j) for i, j in zip(*np.nonzero(d2 <= 1.5 ** 2)) if i < j and alive[i] and alive[j]}
    assert {tuple(p) for p in pairs.tolist()} == expect and len(pairs) == len(expect)
    assert positions.links(pos[:1], 1.5).shape == (0, 2)


def test_colour_map_marks_unset_and_infinite_values():
    colours, lo, hi = recording.colour_map(np.array([0.0, 1.0, np.nan, np.inf, 0.5]))
    c = [rgba(int(x))[:3] for x in colours]
    assert (lo, hi) == (0.0, 1.0)
    assert c[0] == (68, 1, 84) and c[1] == (253, 231, 37)
    assert c[2] == recording.NAN_COLOUR and c[3] == recording.INF_COLOUR
    assert recording.colour_map(np.array([np.nan]))[1:] == (pytest.approx(np.nan, nan_ok=True),) * 2


# the command-line options sim/cli/simulate.py adds -----------------------------------------------------

def options(argv: list[str]) -> argparse.Namespace:
    p = argparse.ArgumentParser()
    record.add_arguments(p)
    return p.parse_args(argv)


def test_attach_none_without_rerun_options(program):
    assert record.attach(swarm_of(program), options([])) is None


def test_attach_records_every_k(tmp_path, program):
    swarm = swarm_of(program)
    rec = record.attach(swarm, options(["--rerun", str(tmp_path / "sub" / "r.rrd"), "--rerun-every", "2",
                                           "--rerun-links"]))
    assert rec is not None and rec.every == 2 and rec.links
    for _ in range(5):
        rec.record(swarm)
        swarm.run(1)
    rec.close(swarm)
    assert rec.rounds == [0, 2, 4, 5] and (tmp_path / "sub" / "r.rrd").stat().st_size > 0


@pytest.mark.parametrize("argv, message", [
    (["--rerun-every", "3"], "--rerun-every needs --rerun PATH or --rerun-spawn"),
    (["--rerun-links"], "--rerun-links needs --rerun PATH or --rerun-spawn"),
    (["--rerun", "x.rrd", "--rerun-every", "0"], "--rerun-every must be at least 1, got 0"),
    (["--rerun", "x.rrd", "--rerun-every", "two"], "--rerun-every must be a whole number, got 'two'"),
])
def test_attach_errors(argv, message, program, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(recording.RecordingError, match="^" + message.replace("'", ".") + "$"):
        record.attach(swarm_of(program), options(argv))


def test_an_unwritable_path_is_a_clear_error(tmp_path, program):
    (tmp_path / "d").mkdir()
    with pytest.raises(recording.RecordingError, match="cannot write .*: Is a directory"):
        recording.Recorder(swarm_of(program), path=tmp_path / "d")
    with pytest.raises(recording.RecordingError, match="needs a path"):
        recording.Recorder(swarm_of(program))


def test_a_live_viewer_needs_a_display(program, monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    with pytest.raises(recording.RecordingError, match="no display for a live viewer: record with --rerun PATH"):
        record.attach(swarm_of(program), options(["--rerun-spawn"]))


def test_the_module_script_writes_a_recording(tmp_path):
    out = tmp_path / "demo.rrd"
    done = subprocess.run([sys.executable, "-m", "protoswarm.sim.cli.record", "examples/dilate-leader.proto",
                           "-o", str(out), "--rounds", "5"], capture_output=True, text=True, timeout=120,
                          cwd=Path(__file__).parent.parent)
    assert done.returncode == 0, done.stderr
    assert "wrote" in done.stderr and sorted(read(out)[1]["/world/robots"]) == list(range(6))


# psc view ------------------------------------------------------------------------------------

def psc(*argv: str, env: dict[str, str] | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "protoswarm.psc", *argv], capture_output=True,
                          text=True, timeout=60, env=env or quiet_env())


def test_view_errors(tmp_path):
    missing = psc("view", str(tmp_path / "none.rrd"))
    assert missing.returncode == 1 and "cannot read" in missing.stderr and "No such file" in missing.stderr
    bad = tmp_path / "bad.rrd"
    bad.write_text("hello")
    wrong = psc("view", str(bad), "--web")
    assert wrong.returncode == 1 and "is not a rerun recording (.rrd)" in wrong.stderr
    usage = psc("view", str(bad), "--port", "9000")
    assert usage.returncode == 2 and "--port needs --web" in usage.stderr
    assert psc("view").returncode == 2
    assert psc("view", str(bad), "--web", "--port", "http").returncode == 2


def test_view_refuses_a_busy_port_and_a_missing_display(tmp_path, program):
    path = tmp_path / "run.rrd"
    recording.record(swarm_of(program), path, rounds=1)
    with socket.socket() as s:
        s.bind((view.HOST, 0))
        s.listen()
        busy = psc("view", str(path), "--web", "--port", str(s.getsockname()[1]))
    assert busy.returncode == 1 and "is in use: choose another with --port" in busy.stderr
    env = {k: v for k, v in quiet_env().items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    native = psc("view", str(path), env=env)
    assert native.returncode == 1 and "no display" in native.stderr and "--web" in native.stderr


def test_the_web_command_binds_to_localhost_only():
    cmd = view.web_command("rerun", Path("r.rrd"), 9090, 9877)
    assert cmd[cmd.index("--bind") + 1] == "127.0.0.1"
    assert view.viewer_url(9090, 9877) == "http://127.0.0.1:9090/?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A9877%2Fproxy"


def test_metrics_from_plain_data(program):
    swarm = swarm_of(program)
    swarm.run(40)
    d = swarm.probe("d")[:, 0].astype(np.float64)
    assert metrics.metric({"count": "output", "equals": 0})(swarm) == 1  # the source
    assert metrics.metric({"mean": "d"})(swarm) == pytest.approx(d[np.isfinite(d)].mean())
    p = swarm.positions.astype(np.float64)
    true = np.hypot(*(p - p[0]).T)
    ok = np.isfinite(d)
    err = metrics.metric({"error": "d", "distance_to": [0]})(swarm)
    assert err == pytest.approx(np.abs(d[ok] - true[ok]).mean()) and 0 <= err < 1
    with pytest.raises(FieldError, match=r"metric 'metric': must be \{'count': PROBE"):
        metrics.metric({"median": "d"})


def test_psc_sim_rerun_records_the_run_it_reports(tmp_path):
    """psc sim --rerun: the last recorded round holds the positions and LEDs the JSON reports."""
    rrd, js = tmp_path / "run.rrd", tmp_path / "run.json"
    r = subprocess.run([sys.executable, "-m", "protoswarm.psc", "sim", "-e", "(green (dilate (= (id) 0) 2))",
                        "--robots", "25", "--rounds", "12", "--sync", "--seed", "4", "--json", str(js),
                        "--rerun", str(rrd), "--rerun-every", "4"], capture_output=True, text=True, env=quiet_env())
    assert r.returncode == 0, r.stderr
    doc = json.loads(js.read_text())
    _, temporal = read(rrd)
    rounds = sorted(temporal["/world/robots"])
    assert rounds == [0, 4, 8, 12]
    last = temporal["/world/robots"][12]
    pos = np.array(last["Points2D:positions"], np.float32)
    want = np.array([res["position"] for res in doc["results"]], np.float32)
    assert np.array_equal(pos, want)
    greens = [rgba(c)[1] for c in last["Points2D:colors"]]
    lit = [res["rgb"][1] > 0 for res in doc["results"]]
    assert [g == 255 for g in greens] == lit and any(lit) and not all(lit)


def test_swarm_record_is_the_python_entry_point(tmp_path, program):
    s = swarm_of(program)
    rec = s.record(tmp_path / "s.rrd", every=2)
    s.run(rounds=6, every=1, callback=rec)
    rec.close(s)
    _, temporal = read(tmp_path / "s.rrd")
    assert sorted(temporal["/world/robots"]) == [0, 2, 4, 6]
    assert np.array_equal(np.array(temporal["/world/robots"][6]["Points2D:positions"], np.float32), s.positions)


# what a recording leaves behind ----------------------------------------------------------------

def threads() -> int:
    """The process's threads, rerun's Rust ones included (threading.active_count sees only Python's)."""
    return len(os.listdir("/proc/self/task"))


def test_recordings_closed_leave_no_threads_behind(tmp_path, program):
    """Each recording used to leave four threads (its stream's and its blueprint's batcher and
    writer) and their buffers: 409 threads after 100 recordings."""
    swarm = swarm_of(program, robots=10)
    rr.init("a_users_own_global_recording")  # kept: the cleanup unsets it and puts it back
    mine = rr.get_global_data_recording()
    swarm.record(tmp_path / "warm.rrd").close(swarm)  # rerun's runtime starts its own threads once
    before = threads()
    for k in range(20):
        rec = swarm.record(tmp_path / f"r{k % 2}.rrd")
        swarm.run(1)
        rec.close(swarm)
    assert threads() == before
    for _ in range(3):  # dropped recordings (a failed run) too
        recording.Recorder(swarm, path=tmp_path / "dropped.rrd").discard()
    assert threads() == before and not (tmp_path / "dropped.rrd").exists()
    assert rr.get_global_data_recording().get_recording_id() == mine.get_recording_id()
    assert sorted(read(tmp_path / "r1.rrd")[1]["/world/robots"]) == [19, 20]  # still whole recordings
    assert rr.bindings.check_for_rrd_footer(str(tmp_path / "r0.rrd"))


def test_a_recording_whose_writer_fails_leaves_no_file(tmp_path, program, monkeypatch):
    path = tmp_path / "run.rrd"
    path.write_text("an older recording")
    rec = recording.Recorder(swarm_of(program), path=path)
    rec.record(rec_swarm := swarm_of(program))
    monkeypatch.setattr(rr.RecordingStream, "flush", lambda self, **kw: (_ for _ in ()).throw(
        RuntimeError("File-writer thread shut down prematurely")))
    with pytest.raises(recording.RecordingError, match=r"^cannot write .*run\.rrd: the recording's writer failed "
                                                       r"\(File-writer thread shut down prematurely\)$"):
        rec.close(rec_swarm)
    assert path.read_text() == "an older recording" and sorted(p.name for p in tmp_path.iterdir()) == ["run.rrd"]


def test_a_full_device_for_a_recording(program):
    if not os.path.exists("/dev/full"):
        pytest.skip("no /dev/full")
    with pytest.raises(recording.RecordingError, match=r"^cannot write /dev/full: No space left on device$"):
        recording.Recorder(swarm_of(program), path="/dev/full")


def test_view_refuses_a_truncated_or_corrupt_recording(tmp_path, program):
    good = tmp_path / "good.rrd"
    recording.record(swarm_of(program), good, rounds=4)
    data = good.read_bytes()
    cut = tmp_path / "cut.rrd"
    for size in (len(data) // 2, len(data) - 10, 16):
        cut.write_bytes(data[:size])
        done = psc("view", str(cut), "--web")
        assert done.returncode == 1 and done.stderr == (
            f"psc: error: {cut} is truncated: it ends before the recording's footer (a run that was stopped "
            "before it closed the file, or a partial copy)\n")
    bad = tmp_path / "bad.rrd"
    bad.write_bytes(data[:len(data) // 3] + bytes(len(data) // 3) + data[2 * (len(data) // 3):])
    done = psc("view", str(bad), "--web")
    assert done.returncode == 1 and done.stderr.startswith(f"psc: error: {bad} is corrupt: ")
    assert done.stderr.count("\n") == 1
    recording.verify(good)  # a whole one passes


def test_a_decoder_that_crashes_is_a_corrupt_file(tmp_path, monkeypatch):
    """rerun's decoder aborts its process on some corrupt bytes: verify reads in a child."""
    import subprocess as sp

    monkeypatch.setattr(sp, "run", lambda *a, **kw: sp.CompletedProcess(a, -6, "", "thread panicked"))
    with pytest.raises(recording.RecordingError, match=r"^x\.rrd is corrupt: rerun's decoder crashed on it "
                                                       r"\(signal 6\)$"):
        recording.verify(Path("x.rrd"))
