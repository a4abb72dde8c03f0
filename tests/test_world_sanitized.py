"""The simulated world's C (sim/*.c) under AddressSanitizer and UBSan, through tests/c/world_check.c.

The Python extension is built without sanitizers, so here the world runs in a standalone driver
that sets up a ps_world as Swarm._build does (every host array its own malloc, exactly as large
as Swarm makes it), runs compiled programs through ps_world_run with failures, reboots, a script,
walls, obstacles and lights, checks the physics after every call, and pokes hostile values at it.
The driver exits non-zero on a violated check; a sanitizer's report ends it on the spot.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

import protoswarm

ROOT = Path(__file__).resolve().parent.parent
# float-cast-overflow is not part of GCC's -fsanitize=undefined, and the grid and the clocks turn
# doubles into cell indices and microseconds: a NaN or a huge position must not reach such a cast.
SANITIZE = ["-fsanitize=address,undefined,float-cast-overflow", "-fno-sanitize-recover=all"]
CFLAGS = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-ffp-contract=off", "-pthread", "-g", "-O1",
          *SANITIZE, "-DPS_CHECKED"]
ENV = {**os.environ, "ASAN_OPTIONS": "detect_leaks=1", "UBSAN_OPTIONS": "halt_on_error=1:print_stacktrace=1"}
SANITIZER_TEXT = re.compile(r"Sanitizer|runtime error:")

PROGRAMS = {
    "cluster": "(mov (cluster))",
    "brownian": "(2nd (tup (mov (brownian 0.5)) (distance-to (= (id) 0))))",
    "cluster-to": "(mov (cluster-to (= (id) 0)))",
    "disperse": "(mov (disperse))",
    # probes, every neighbour column, the sensors and the LED
    "busy": "(let ((d (distance-to (= (id) 0)))) (mov (tup (rnd -0.3 0.3) (- (light) 0.2))) "
            "(rgb (tup (bump) (button) 0)) (probe 'd d) (tup d (sum-hood (nbr-vec)) (min-hood (nbr-lag)) (bump) "
            "(max-hood (nbr-heading))))",
}
# Worlds below PS_POOL_MIN_ROBOTS (sim/engine/pool.h) run their threads' parts on the calling thread.
POOL_ROBOTS = 4096


@pytest.fixture(scope="session")
def world_check(tmp_path_factory) -> Path:
    cc = shutil.which("gcc")
    if cc is None:
        pytest.skip("no gcc")
    tmp = tmp_path_factory.mktemp("world_check")
    probe = tmp / "probe.c"
    probe.write_text("int main(void) { return 0; }\n")
    r = subprocess.run([cc, *SANITIZE, str(probe), "-o", str(tmp / "probe")], capture_output=True, text=True)
    if r.returncode != 0 or subprocess.run([str(tmp / "probe")], env=ENV).returncode != 0:
        pytest.skip(f"gcc cannot build with AddressSanitizer and UBSan (libasan, libubsan): {r.stderr.strip()}")
    srcs = [*sorted((ROOT / "vm").glob("*.c")), *sorted((ROOT / "sim" / "engine").glob("*.c")),
            ROOT / "tests" / "c" / "world_check.c"]
    includes = [f"-I{ROOT / d}" for d in ("vm", "hal", "sim/engine")]
    objs = [tmp / f"{src.parent.name}_{src.stem}.o" for src in srcs]

    def compile_one(src: Path, obj: Path) -> None:
        subprocess.run([cc, *CFLAGS, *includes, "-c", str(src), "-o", str(obj)], check=True)

    with ThreadPoolExecutor(max_workers=os.cpu_count() or 1) as pool:  # a shared 2-core machine
        list(pool.map(compile_one, srcs, objs))
    exe = tmp / "world_check"
    subprocess.run([cc, *CFLAGS, *map(str, objs), "-lm", "-o", str(exe)], check=True)
    return exe


@pytest.fixture(scope="session")
def programs(tmp_path_factory) -> dict[str, Path]:
    tmp = tmp_path_factory.mktemp("world_programs")
    out = {}
    for name, src in PROGRAMS.items():
        out[name] = tmp / f"{name}.psb"
        out[name].write_bytes(protoswarm.compile(src).to_bytes())
    return out


def check(exe: Path, *args: object) -> str:
    """Run the driver; it must exit 0 with no sanitizer's report on stderr."""
    r = subprocess.run([str(exe), *map(str, args)], capture_output=True, text=True, env=ENV, timeout=120)
    assert not SANITIZER_TEXT.search(r.stderr), r.stderr
    assert r.returncode == 0, r.stderr
    return r.stdout


def run(exe: Path, prog: Path, n: int, seed: int, ticks: int, radius: float, threads: int,
        *options: str) -> tuple[str, dict[str, int]]:
    """A run's checksum and its counters (robots, threads, failed, bumped, dropped, ...)."""
    out = check(exe, "run", prog, n, seed, ticks, radius, threads, *options).splitlines()
    m = re.fullmatch(r"checksum ([0-9a-f]{16})", out[0])
    assert m, out
    words = out[1].split()
    stats = {k: int(v) for k, v in zip(words[::2], words[1::2])}
    assert stats["robots"] == n and stats["ticks"] == ticks
    return m.group(1), stats


@pytest.mark.parametrize("name", sorted(PROGRAMS))
def test_moving_world_keeps_its_physics(world_check, programs, name):
    # async, lossy, noisy, delayed, jittered and drifting clocks, a script, failures and reboots,
    # robots that turn towards their velocity goals
    _, stats = run(world_check, programs[name], 600, 3, 240, 0.05, 1, "turn=3")
    assert stats["paused"] > 0 and stats["bumped"] > 0


def test_crowded_disks_without_arena_or_events(world_check, programs):
    # twice the radius, packed closer, nothing but the obstacles to stop them
    run(world_check, programs["cluster"], 500, 4, 200, 0.1, 1, "spacing=0.3", "noarena", "noscript", "nofail")


def test_still_sync_world_uses_its_lists(world_check, programs):
    # a perfect radio over neighbour lists (the fast path), several ticks per call
    _, stats = run(world_check, programs["busy"], 800, 5, 60, 0.05, 1, "sync", "speed=0", "batch=3")
    assert stats["calls-with-lists"] > 0


def test_small_rings_and_tables(world_check, programs):
    # a ring of one message behind a delay, room for two neighbours, a perfect async radio
    run(world_check, programs["brownian"], 300, 6, 120, 0.05, 1, "history=1", "cap=2", "delay=0.05")
    run(world_check, programs["busy"], 300, 6, 120, 0.05, 1, "loss=0", "growth=0", "noise=0", "delay=0",
        "speed=0")


def test_trace_rings_that_overflow(world_check, programs):
    _, stats = run(world_check, programs["busy"], 500, 7, 80, 0.05, 1, "trace=64")
    assert stats["traced"] > 0 and stats["dropped"] > 0


@pytest.mark.parametrize("name, options", [("brownian", ()), ("cluster-to", ("sync", "trace=256")),
                                           ("busy", ("sync", "speed=0"))])
def test_threads_give_the_same_world(world_check, programs, name, options):
    one, s1 = run(world_check, programs[name], POOL_ROBOTS, 8, 60, 0.05, 1, *options)
    two, s2 = run(world_check, programs[name], POOL_ROBOTS, 8, 60, 0.05, 2, *options)
    assert (s1["threads"], s2["threads"]) == (1, 2)
    assert one == two


@pytest.mark.parametrize("name", ["cluster", "brownian", "busy"])
def test_hostile_values(world_check, programs, name):
    out = check(world_check, "poke", programs[name], 9, 2)
    lines = out.splitlines()
    assert len(lines) >= 19 and all(re.fullmatch(r"poke \S+ ok: failed \d+", line) for line in lines), out
