"""EmulatedSwarm: a Swarm whose robots are emulated SwarmBots, each the firmware image under unicorn.

It is a Swarm in every way but who runs the rounds: the world's C (clocks, the radio's delay,
loss, noise and timeouts, motion, contact, lights, buttons, failures, reboots, arrivals) runs
unchanged, and at each robot's round its seam (sim/engine/world.h ps_machine_ops) hands the firmware
what its radio hears, as packets in vm/packet.c's format with their measurements, and takes
back what it transmits as bytes (firmware_port/emulator/). So for the same program, world and
seed every robot's output, LED, velocity goal and position equal the native Swarm's bit for
bit, in lockstep and asynchronous worlds alike, with nbr_capacity the same on both (NaNs too:
the VM gives every NaN it lets out one pattern, vm/ps_math.h's ps_canon_nans).

What the firmware does not have: probes (a robot has no host to show them to; they stay NaN)
and message traces of its own (Swarm.trace still shows the world's radio). nbr_capacity is
the firmware's table size: the image is built for it (the world's largest neighbour count at
the start when not given), and a board whose RAM cannot hold it says so (FirmwareHalted with
the firmware's own message, "program needs N bytes of RAM, the arena has M").

inject() puts any bytes (a corrupt packet, another program's) into a robot's receive ring now,
reported at its next round before its neighbours' packets; the firmware drops and counts them
(counters()).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..compiler.bytecode import Bytecode
from ..native import ffi, lib, status_name
from ..sim.binding import Binding
from ..sim.rules import FieldError
from ..sim.swarm import Swarm
from .build import TARGETS, cache_build
from .machine import FirmwareHalted, Image, Machines, R

__all__ = ["EmulatedSwarm", "FirmwareHalted", "encode_packet"]

COUNTERS = ("rx_accepted", "rx_corrupt", "rx_foreign", "rx_table_full", "rx_overrun", "tx_sent", "tx_dropped")


class EmulatedSwarm(Swarm):
    """Robots of `world` running `program` as emulated `target` boards ("swarmbot" or
    "cortex-m0"); every other argument as Swarm. count: count the instructions each robot
    executes (slower; instructions())."""

    def __init__(self, program: Any, world: Any = None, positions: Any = None, seed: int = 0, *,
                 target: str = "swarmbot", count: bool = False, **overrides: Any) -> None:
        if target not in TARGETS:
            raise ValueError(f"target must be one of {', '.join(TARGETS)}, got {target!r}")
        self.target = target
        self.cpu_hz = TARGETS[target]["cpu_hz"]
        self.counting = bool(count)
        super().__init__(program, world, positions, seed, **overrides)

    @classmethod
    def from_world(cls, program: Any, world: Any, seed: int = 0, target: str = "swarmbot",
                   count: bool = False) -> EmulatedSwarm:
        return cls(program, world, seed=seed, target=target, count=count)

    def _attach(self, binding: Binding) -> None:
        """The machines, on the binding's struct and workers (its subclass interface), before the
        world starts."""
        w = self._struct = binding.struct
        cap = int(w.nbr_capacity)
        if not 1 <= cap <= R["RX_SLOTS"]:
            raise FieldError("nbr_capacity", f"must be 1 to {R['RX_SLOTS']} on the {self.target} (its radio reports "
                                             f"at most {R['RX_SLOTS']} neighbours a tick), got {cap}")
        flash = Bytecode.from_bytes(bytes(self.program.data)).stripped().to_bytes()  # no debug section on a robot
        self.image = cache_build(flash, self.target, cap)
        self.machines = m = Machines(Image(self.image.elf, self.target), self.n, self.counting)
        host = self._host = ffi.new("ps_emu_swarm *")  # kept alive with the swarm: the world points at it
        host.robots = m.c
        host.n = self.n
        host.period_us = binding.concrete.period_us
        host.comm_range = w.comm_range
        if self.world.budget is None:  # the board's own: what fits its round (firmware_port/main.c)
            w.budget = 0
        host.budget = w.budget
        host.stats_offset = m.image.stats_offset
        size, nexport = int(lib.ps_packet_size(self.program.c)), max(self.program.nexport, 1)
        for k, arrays in enumerate(binding.worker_arrays):
            arrays["packets"] = np.zeros(cap * size, np.uint8)
            arrays["decoded"] = np.zeros(nexport, np.float32)
            binding.workers[k].packets = ffi.cast("uint8_t *", arrays["packets"].ctypes.data)
            binding.workers[k].decoded = ffi.cast("float *", arrays["decoded"].ctypes.data)
        w.machine = lib.ps_emu_machines()
        w.machine_host = host

    def _refused(self, status: int) -> Exception:
        bad = next((i for i in range(self.n) if not self.machines.c[i].booted), 0)   # init stops at it
        return FirmwareHalted(f"the {self.target} firmware did not start ({status_name(status)}): "
                              f"{self.machines.halted_message(bad)}")

    @property
    def probe_names(self) -> list[str]:
        """None: a robot has no host to show its probes to (the firmware's HAL drops them)."""
        return []

    def probe(self, name_or_id: str | int) -> np.ndarray:
        raise KeyError(f"probe {name_or_id!r}: the emulated backend reports no probes")

    # what only an emulated robot has

    def inject(self, i: int, payload: bytes, range_: float = 0.5, x: float = 0.5, y: float = 0.0,
               heading: float = 0.0) -> bool:
        """Put `payload` in robot i's receive ring, reported at its next round (heading: the sender's
        less robot i's); False if the ring is full (counted in RX_OVERRUN)."""
        i = self._robot(i)
        return bool(lib.ps_emu_deliver(self.machines.c + i, ffi.from_buffer("uint8_t[]", payload), len(payload),
                                       range_, float(np.arctan2(y, x)), x, y, 0.0, heading))

    def counters(self) -> dict[str, int]:
        """The firmware's radio counters summed over the robots (ps_fw_stats)."""
        return {key: int(self.machines.stats_all(key).sum()) for key in COUNTERS}

    def robot_counters(self, i: int) -> dict[str, int]:
        return self.machines.stats(self._robot(i))

    def instructions(self) -> dict[str, np.ndarray]:
        """Per robot (with count=True): `total` instructions its rounds executed, `rounds` run,
        `latest` in its latest round, `most` in its longest and `most_round` (1-based) which."""
        c = self.machines.c
        return {"total": np.array([c[i].instructions for i in range(self.n)], np.int64),
                "rounds": self.machines.stats_all("rounds").astype(np.int64),
                "latest": np.array([c[i].round_instructions for i in range(self.n)], np.int64),
                "most": np.array([c[i].most_instructions for i in range(self.n)], np.int64),
                "most_round": np.array([c[i].most_tick for i in range(self.n)], np.int64)}

    @property
    def round_budget(self) -> int:
        """The VM instructions the robots' latest rounds could run: the world's budget, or the
        one the firmware derives from its clock and round period (docs/firmware.md)."""
        return int(self.machines.stats_all("round_budget").max(initial=0))

    def uart(self, i: int) -> str:
        """What robot i wrote on its debug UART."""
        return self.machines.uart(self._robot(i))

    @property
    def nbytes(self) -> int:
        """The world's arrays and the machines' (Machines.nbytes)."""
        return super().nbytes + self.machines.nbytes

    @property
    def period_us(self) -> int:
        """The world's mean round period, microseconds (what the boards' TICK_PERIOD_US says)."""
        return self.concrete.period_us

    @property
    def refused(self) -> int:
        """Packets robots transmitted that the world's radio could not decode as their own."""
        return int(self._struct.refused)

    def _robot(self, i: int) -> int:
        if not 0 <= int(i) < self.n:
            raise IndexError(f"robot {i} is not in 0..{self.n - 1}")
        return int(i)


def encode_packet(prog_hash: int, sender: int, seq: int, exports: Any) -> bytes:
    """A radio packet in vm/packet.c's format, encoded by vm/packet.c (for tests that forge one)."""
    vals = np.ascontiguousarray(exports, np.float32)
    prog = ffi.new("ps_program *")
    prog.hash, prog.nexport = prog_hash, len(vals)
    out = ffi.new("uint8_t[]", int(lib.ps_packet_size(prog)))
    n = lib.ps_packet_encode(prog, sender, seq & 0xFFFF, ffi.cast("float *", vals.ctypes.data), out, len(out))
    return bytes(ffi.buffer(out, n))
