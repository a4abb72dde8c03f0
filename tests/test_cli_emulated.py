"""`psc sim --backend emulated`: the same world on emulated SwarmBots, the same JSON as native.

Runs go through psc's own entry point (protoswarm.compiler.psc.main). In lockstep worlds and in
asynchronous ones (own clocks, loss, noise, failures) the emulated firmware must equal the
native VM bit for bit: every robot's position, value and LED.
"""

from __future__ import annotations

import json
import math
import re
import shutil
from pathlib import Path

import pytest

from protoswarm.compiler.psc import main as psc_main

pytestmark = pytest.mark.skipif(shutil.which("arm-none-eabi-gcc") is None, reason="no ARM cross compiler")
pytest.importorskip("unicorn")

ROOT = Path(__file__).resolve().parent.parent

# reads every sensor, moves (so headings, walls, obstacles and bumps matter), turns nbr-vec by the
# heading, and keeps a gradient: a world that only matches if the emulated one is the simulator's
WORLD_PROGRAM = """(let ((l (light)))
  (mov (tup 1 (- (button) 0.3)))
  (rgb (tup (bump) l 0.5))
  (tup (distance-to (= (id) 0)) l (bump) (button) (sum-hood (1st (nbr-vec))) (min-hood (2nd (nbr-vec)))
       (coord)))"""
WORLD = ["--robots", "12", "--layout", "random", "--seed", "3", "--comm-range", "1.5", "--sync",
         "--arena=0,0,4,4", "--obstacle", "circle:2,2,0.5", "--obstacle", "rect:3,0.5,4,1.5",
         "--light", "disk:1,1,1,0.7", "--light", "point:3,3,0.8,2", "--button", "0.3:0.5:1-3",
         "--button", "0:0.25:4,7", "--max-speed", "0.8"]


def run_json(argv: list[str], capsys) -> dict:
    assert psc_main(["sim", *argv, "--json", "-"]) == 0, capsys.readouterr().err
    return json.loads(capsys.readouterr().out)


def test_world_equal_native_robot_for_robot(tmp_path, capsys):
    src = tmp_path / "world.proto"
    src.write_text(WORLD_PROGRAM)
    argv = [str(src), *WORLD, "--rounds", "10", "--every", "1"]
    native = run_json(argv, capsys)
    emulated = run_json([*argv, "--backend", "emulated", "--quiet"], capsys)
    assert native["mode"] == emulated["mode"] == "sync" and native["rounds"] == 10
    assert set(native) == set(emulated)           # the same schema, key for key
    for a, b in zip(native["results"], emulated["results"], strict=True):
        assert a == b, f"robot {a['id']}: native {a} emulated {b}"
    assert [s["round"] for s in native["snapshots"]] == list(range(0, 11))
    assert native["snapshots"] == emulated["snapshots"]            # equal every round, not only the last
    assert native == emulated
    # the world did something: robots moved, some bumped, the light and the gradient are read
    start = run_json([str(src), *WORLD, "--rounds", "0"], capsys)
    moved = [r["position"] != s["position"] for r, s in zip(native["results"], start["results"])]
    assert sum(moved) >= 6
    values = [r["value"] for r in native["results"]]
    assert values[0][0] == 0 and any(v[1] > 0 for v in values)
    rounds = [[r["value"] for r in s["results"]] for s in native["snapshots"]]
    assert sum(v[2] for v in rounds[-1]) >= 3                      # bumped into walls or obstacles
    pressed = [[i for i, v in enumerate(vs) if v[3] == 1] for vs in rounds]
    assert pressed == [[]] + [[4, 7]] * 3 + [[1, 2, 3]] * 5 + [[]] * 2    # round 0, 0-0.25 s, 0.3-0.8 s


def test_paper_program_cortex_m0_seconds(capsys):
    """dilate-leader (the paper's robot experiment) on Cortex-M0 firmware, run for seconds."""
    argv = [str(ROOT / "examples" / "dilate-leader.proto"), "--robots", "16", "--layout", "grid",
            "--comm-range", "1.5", "--sync", "--seconds", "0.75", "--seed", "2"]
    native = run_json(argv, capsys)
    emulated = run_json([*argv, "--backend", "emulated", "--target", "cortex-m0", "--quiet"], capsys)
    assert native == emulated and native["rounds"] == 8 and native["seconds"] == 0.8
    assert [r["value"] for r in native["results"]].count(1.0) >= 1


def test_instruction_report(capsys):
    argv = ["-e", "(distance-to (= (id) 0))", "--robots", "6", "--layout", "line", "--sync", "--rounds", "3",
            "--backend", "emulated"]
    assert psc_main(["sim", *argv]) == 0
    out = capsys.readouterr().out
    assert "6 robots, 3 rounds (sync)" in out
    m = re.search(r"emulated swarmbot: ([\d,]+) instructions per robot per round on average, ([\d,]+) at most "
                  r"\(robot (\d+), its round (\d+)\); at 40 MHz and one instruction a cycle that is ([\d.e-]+) ms "
                  r"and ([\d.e-]+) ms of the 100 ms round", out)
    assert m, out
    mean, most = (int(m.group(k).replace(",", "")) for k in (1, 2))
    assert 500 < mean <= most < 100_000 and 0 <= int(m.group(3)) < 6 and 1 <= int(m.group(4)) <= 3
    assert float(m.group(5)) == pytest.approx(mean / 40e6 * 1e3, rel=5e-3)
    assert float(m.group(6)) == pytest.approx(most / 40e6 * 1e3, rel=5e-3)
    # with --json - the report goes to stderr and stdout stays one JSON document
    assert psc_main(["sim", *argv, "--json", "-"]) == 0
    cap = capsys.readouterr()
    assert json.loads(cap.out)["robots"] == 6 and "instructions per robot per round" in cap.err
    assert psc_main(["sim", *argv, "--quiet"]) == 0
    assert "instructions" not in capsys.readouterr().out


def test_csv_and_metrics_equal_native(tmp_path, capsys):
    """--csv and --metric: the emulated series is the native one, row for row; a metric of a probe
    (which the emulated swarm does not report) fails before the run."""
    argv = ["-e", "(distance-to (= (id) 0))", "--robots", "9", "--layout", "grid", "--comm-range", "1.01",
            "--sync", "--rounds", "6", "--metric", 'leaders={"count":"output","equals":0}']
    native, emulated = tmp_path / "native.csv", tmp_path / "emulated.csv"
    a = run_json([*argv, "--csv", str(native)], capsys)
    b = run_json([*argv, "--backend", "emulated", "--quiet", "--csv", str(emulated)], capsys)
    assert a == b and a["metrics"] == {"leaders": 1}
    assert native.read_text() == emulated.read_text() and len(native.read_text().splitlines()) == 1 + 7
    rc = psc_main(["sim", "-e", "(probe 'd (id))", "--robots", "2", "--sync", "--rounds", "1", "--backend",
                   "emulated", "--quiet", "--metric", 'x={"mean":"d"}'])
    err = capsys.readouterr().err
    assert rc == 1 and err == ("psc: error: --metric x={\"mean\":\"d\"}: metric 'x': probe 'd': the emulated backend "
                               "reports no probes\n")


@pytest.mark.parametrize("scenario", ["robot-experiment.json", "failures.json"])
def test_paper_scenarios_equal_native(capsys, scenario):
    """The paper's robot experiment (own clocks, jitter, drift, 5% loss, 2 cm noise) and the
    failures example (a fifth of the robots fail at 10 s and reboot at 20 s) on emulated
    SwarmBots: the same radio events reach both backends, so every snapshot is the same."""
    argv = ["--scenario", str(ROOT / "examples" / scenario), "--every", "10"]
    native = run_json(argv, capsys)
    emulated = run_json([*argv, "--backend", "emulated", "--quiet"], capsys)
    assert native["mode"] == "async" and native["snapshots"]
    assert native == emulated


def test_flock_by_nbr_heading_equal_native(capsys):
    """examples/flock.proto on robots facing every way that turn towards their velocity goals, on
    their own clocks with loss and noise: both backends measure the same relative headings, so
    they steer and turn alike and every snapshot is the same; and the robots did move."""
    argv = [str(ROOT / "examples" / "flock.proto"), "--robots", "30", "--layout", "random", "--arena=0,0,2,2",
            "--comm-range", "1", "--radius", "0.065", "--max-speed", "0.3", "--turn-rate", "4.6",
            "--heading", "random", "--loss", "0.05", "--noise", "0.02", "--jitter", "0.1", "--drift", "0.01",
            "--seed", "2", "--seconds", "3", "--every", "10"]
    native = run_json(argv, capsys)
    emulated = run_json([*argv, "--backend", "emulated", "--quiet"], capsys)
    assert native["mode"] == "async" and len(native["snapshots"]) >= 2
    assert native == emulated
    start = run_json([*argv[:-4], "--rounds", "0"], capsys)
    moved = [(r["position"][0] - s["position"][0], r["position"][1] - s["position"][1])
             for r, s in zip(native["results"], start["results"], strict=True)]
    assert sum(math.hypot(*d) > 0.2 for d in moved) >= 20


def test_every_world_option_applies(capsys):
    """Options the emulated backend used to refuse: a budget (here too small: rounds fail
    on both, the same way), a timeout, failures, revivals and arrivals, more neighbours than 64."""
    base = ["-e", "(distance-to (= (id) 0))", "--robots", "80", "--layout", "random", "--comm-range", "3",
            "--rounds", "12", "--seed", "4", "--every", "4"]
    plain = run_json(base, capsys)
    for extra in (["--budget", "4"], ["--timeout", "0.3", "--loss", "0.2"], ["--fail", "0:0.3", "--revive", "0:0.7",
                  "--arrive", "5:0.5"], ["--sync", "--nbr-capacity", "70"]):
        native = run_json([*base, *extra], capsys)
        emulated = run_json([*base, *extra, "--backend", "emulated", "--quiet"], capsys)
        assert native == emulated, extra
        assert native["snapshots"] != plain["snapshots"], f"{extra} changed nothing"


def test_board_limits_are_errors_naming_them(capsys):
    """More neighbours than the radio reports in a tick, or than the board's RAM holds a table for."""
    base = ["-e", "(distance-to (= (id) 0))", "--robots", "4", "--rounds", "1", "--backend", "emulated"]
    rc = psc_main(["sim", *base, "--nbr-capacity", "300"])
    err = capsys.readouterr().err
    assert rc == 1 and err.startswith("psc: error: --nbr-capacity must be 1 to 256 on the swarmbot") and "300" in err
    assert len(err.splitlines()) == 1
    rc = psc_main(["sim", *base, "--nbr-capacity", "250", "--target", "cortex-m0"])
    err = capsys.readouterr().err
    assert rc == 1 and "bytes of RAM, the arena has" in err and "Traceback" not in err, err


def test_target_needs_emulated(capsys):
    rc = psc_main(["sim", "-e", "(id)", "--robots", "2", "--rounds", "1", "--target", "cortex-m0"])
    err = capsys.readouterr().err
    assert rc == 2 and "psc: error: --target is the firmware target of --backend emulated" in err
