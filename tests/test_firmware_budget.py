"""The round budget a board uses by default fits its round (docs/firmware.md, The round budget):
floor(TICK_PERIOD_US x PS_BOARD_CPU_HZ / 1e6 / PS_BOARD_VM_CYCLES), from board.h. Issue 11: a
runaway program ran 5.2 M instructions on the emulated SwarmBot, 131 ms of a 100 ms round."""

from __future__ import annotations

import shutil

import pytest

import protoswarm
from protoswarm import World

pytestmark = pytest.mark.skipif(shutil.which("arm-none-eabi-gcc") is None, reason="no ARM cross compiler")
emulated = pytest.importorskip("protoswarm.firmware.emulated")
from protoswarm.firmware.build import TARGETS, board_constant  # noqa: E402

# the costliest runaway measured: a branching recursion of pow chains (soft-float's dearest maths)
X = "(f (- n 1))"
RUNAWAY = f"(def f (n) (if (> n 0) (+ (pow (pow (pow (pow {X} 1.01) 1.01) 1.01) 1.01) {X}) 0.5)) (f 15)"
CPI = 1.6  # cycles an instruction of that round in the ARM7TDMI model (benchmarks/firmware_cycles.py): 1.60


def expected(target: str, period_us: int) -> int:
    mhz = TARGETS[target]["cpu_hz"] // 1_000_000
    return period_us * mhz // TARGETS[target]["vm_cycles"]


def test_the_boards_figures_come_from_board_h():
    assert TARGETS["swarmbot"]["cpu_hz"] == board_constant("swarmbot", "PS_BOARD_CPU_HZ") == 40_000_000
    assert (TARGETS["swarmbot"]["vm_cycles"], TARGETS["cortex-m0"]["vm_cycles"]) == (600, 1200)
    assert (expected("swarmbot", 100_000), expected("cortex-m0", 100_000)) == (6_666, 3_333)  # docs/firmware.md


@pytest.mark.parametrize("target", ["swarmbot", "cortex-m0"])
def test_a_runaway_round_stops_inside_the_round(target):
    swarm = emulated.EmulatedSwarm(protoswarm.compile(RUNAWAY), World(robots=1, sync=True), seed=0, target=target,
                                   count=True)
    swarm.run(1)
    hz, period_us = TARGETS[target]["cpu_hz"], swarm.period_us
    assert swarm.errors() == {"PS_ERR_BUDGET": 1}
    assert swarm.round_budget == expected(target, period_us)
    most = int(swarm.instructions()["most"][0])
    assert most * CPI <= hz * period_us / 1e6, f"{most:,} instructions at {CPI} cycles each exceed the round"


def test_the_budget_follows_the_period_and_the_world_can_set_it():
    prog = protoswarm.compile(RUNAWAY)
    fast = emulated.EmulatedSwarm(prog, World(robots=1, sync=True, period=0.05), seed=0)
    fast.run(1)
    assert fast.round_budget == expected("swarmbot", 50_000) == 3_333
    given = emulated.EmulatedSwarm(prog, World(robots=1, sync=True, budget=1000), seed=0)
    given.run(1)
    assert given.round_budget == 1000 and given.errors() == {"PS_ERR_BUDGET": 1}


def test_the_simulators_default_is_the_vms():
    from protoswarm.native import DEFAULT_BUDGET

    assert DEFAULT_BUDGET == 100_000  # docs/firmware.md, docs/simulator.md
    swarm = protoswarm.Swarm(protoswarm.compile(RUNAWAY), World(robots=1, sync=True), seed=0)
    swarm.run(1)
    assert int(swarm._w.budget) == DEFAULT_BUDGET and swarm.errors() == {"PS_ERR_BUDGET": 1}
