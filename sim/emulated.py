"""EmulatedSwarm: a swarm of emulated SwarmBots, each the firmware image under unicorn.

The same API subset as protoswarm.Swarm in sync mode: every robot runs one round per step and
round k sees the packets its neighbours sent in round k-1. Each robot is the firmware ELF built
for `target` (protoswarm.firmware.build) running in its own emulated core; its radio, sensors
and wheels are the model's registers (protoswarm.firmware.machine), fed from the same world as
the native runner's and with its float32 arithmetic: neighbours within comm_range by float32
squared distance, increasing id, range sqrtf(dx^2 + dy^2), relative position (dx, dy) turned
into the robot's frame by its heading; the world's physics once per round
by the simulator's own C (ps_world_move on a native Swarm of the same world: velocity goals
clamped to max_speed, walls, obstacles, robot-robot contact and bump, scripted robots, lights);
button presses as the world's. So for the same program, world and seed every robot's output, LED and
velocity goal equal the native Swarm's bit for bit, with nbr_capacity the same on both (NaNs
too: the VM gives every NaN it lets out one pattern, vm/ps_math.h's ps_canon_nans).

EmulatedSwarm(program, positions, ...) is a still world at those positions (the older Swarm
form); EmulatedSwarm.from_world(program, world, seed) is a sync World, set up by the simulator
itself (positions, headings, lights, presses), or Unsupported for what the firmware cannot
honour: asynchronous rounds, failures, a budget other than the firmware's, a timeout shorter
than the period, more neighbours than its receive ring holds.

Packets travel as bytes (vm/packet.c's format): a robot's transmit ring is read after its
round and delivered into every neighbour's receive ring before the next. inject() adds any
bytes (a corrupt packet, another program's) to a robot's next delivery; the firmware drops
and counts them (counters()).
"""

from __future__ import annotations

import ctypes
import ctypes.util
import math
from collections.abc import Callable
from typing import Any

import numpy as np

from ..compiler.bytecode import Bytecode
from ..firmware.build import TARGETS, cache_build
from ..firmware.machine import FirmwareHalted, Image, Machine, R
from ..native import DEFAULT_BUDGET, Program, lib, status_name
from .swarm import Swarm, shaped
from .world import World

U32 = 0xFFFFFFFF
F32 = np.float32

__all__ = ["EmulatedSwarm", "FirmwareHalted", "Unsupported", "crc16", "encode_packet"]


class Unsupported(ValueError):
    """A World field the emulated swarm cannot honour; `field` names it (a World field name)."""

    def __init__(self, field: str, message: str) -> None:
        super().__init__(message)
        self.field = field


# the C library's sincosf: the simulator's C turns headings with it (gcc joins its sinf and
# cosf of one angle into one sincosf call), so the model does too, for the same bits
_libm = ctypes.CDLL(ctypes.util.find_library("m") or "libm.so.6")
_libm.sincosf.restype = None
_libm.sincosf.argtypes = [ctypes.c_float, ctypes.POINTER(ctypes.c_float), ctypes.POINTER(ctypes.c_float)]


def _turn(h: np.float32) -> tuple[np.float32, np.float32]:
    """(cos h, sin h) as sim/radio.c and sim/motion.c compute them: exactly (1, 0) for h == 0."""
    if h == 0.0:
        return F32(1.0), F32(0.0)
    s, c = ctypes.c_float(), ctypes.c_float()
    _libm.sincosf(float(h), ctypes.byref(s), ctypes.byref(c))
    return F32(c.value), F32(s.value)


class EmulatedSwarm:
    """Robots at `positions` (N x 2, metres), each an emulated SwarmBot running `program`.

    comm_range, seed, period: as protoswarm.Swarm. nbr_capacity: the firmware's neighbour
    table size (None: the largest neighbour count at the start, at least 16, as a board would
    be built for the swarm). target: "swarmbot" or "cortex-m0". count: count the instructions
    each robot executes per round (slower; instructions_per_round()).
    """

    def __init__(self, program: Any, positions: Any, comm_range: float = 2.0, seed: int = 0,
                 period: float = 0.1, nbr_capacity: int | None = None, target: str = "swarmbot",
                 count: bool = False) -> None:
        if isinstance(program, Program):
            data = bytes(program.data)
        elif isinstance(program, (bytes, bytearray, memoryview)):
            data = bytes(program)
        else:
            data = bytes(Program(program).data)
        self.program = Program(data)              # with its debug section, to shape outputs
        pos = np.array(positions, dtype=np.float32, order="C", copy=True)
        if pos.ndim != 2 or pos.shape[1] != 2:
            raise ValueError(f"positions must be an N x 2 array, got shape {pos.shape}")
        self.n = n = pos.shape[0]
        self.comm_range = float(comm_range)
        self.period_us = int(round(period * 1e6))
        self.seed = int(seed) & U32
        self.target = target
        self.cpu_hz = TARGETS[target]["cpu_hz"] if target in TARGETS else 0
        self.world = World(layout=pos, sync=True, max_speed=0.0, heading="zero", comm_range=self.comm_range,
                           period=self.period_us * 1e-6)
        # The world's physics is the simulator's own C (ps_world_move on a native Swarm of the same
        # world, whose rounds never run): positions, headings, motion, contact, scripts, bump and
        # lights live in its arrays. from_world replaces it with the World's.
        self._physics = Swarm(program, self.world.replace(threads=1), seed=seed)
        self._turns = [(F32(1.0), F32(0.0))] * n
        self._timeline: list[tuple[int, int, str, np.ndarray]] = []
        self._presses = np.zeros(n, np.int32)
        if nbr_capacity is None:
            nbr_capacity = max(16, int(self._degrees().max()) if n > 1 else 0)
        self.nbr_capacity = int(nbr_capacity)
        flash = Bytecode.from_bytes(data).stripped().to_bytes()   # a robot's flash needs no debug section
        self.image = cache_build(flash, target, self.nbr_capacity)
        img = Image(self.image.elf, target)
        self.robots = [Machine(img, target, robot_id=i, seed=self.seed, period_us=self.period_us,
                               comm_range=comm_range, count=count) for i in range(n)]
        for r in self.robots:
            st = r.boot()
            if st["halt"]:
                raise FirmwareHalted(f"the {target} firmware did not start (halt code {st['halt']}): "
                                     f"{r.uart.strip().splitlines()[-1] if r.uart.strip() else 'no message'}")
        self.counting = bool(count)
        self._round = 0
        self._sent: list[bytes | None] = [None] * n
        self._inject: list[list[tuple[bytes, float, float, float]]] = [[] for _ in range(n)]
        self._out = np.zeros((n, self.program.out_width), np.float32)
        self._rgb = np.zeros((n, 3), np.float32)
        self._status = np.zeros(n, np.int32)
        self._alive = np.ones(n, np.uint8)
        self._insns: list[list[int]] = [[] for _ in range(n)]

    @classmethod
    def from_world(cls, program: Any, world: World, seed: int = 0, target: str = "swarmbot",
                   count: bool = False) -> EmulatedSwarm:
        """Emulated SwarmBots in a sync `world`: the positions, headings, lights, button presses
        and neighbour capacity the native Swarm(program, world, seed=seed) starts with, its walls,
        obstacles, radius and max_speed. Raises Unsupported for a world the firmware cannot run
        as the simulator does, ValueError for a world the simulator refuses."""
        if not world.sync:
            raise Unsupported("sync", "runs lockstep rounds only (a sync world): the firmware has no model "
                                      "of the asynchronous clocks and radio yet")
        if len(world.events):
            raise Unsupported("events", "has no failures, reboots or arrivals yet")
        if world.budget is not None and int(world.budget) != DEFAULT_BUDGET:
            raise Unsupported("budget", f"runs the firmware's budget of {DEFAULT_BUDGET} instructions a round "
                                        f"(PS_DEFAULT_BUDGET), not {world.budget}")
        native = Swarm(program, world.replace(threads=1), seed=seed)   # the simulator sets the world up
        period_us = int(round(float(np.ravel(np.asarray(world.period, np.float64))[0]) * 1e6))
        if world.timeout is not None and round(float(world.timeout) * 1e6) < period_us:
            raise Unsupported("timeout", "hears a neighbour's packet for one round (FW_TIMEOUT_TICKS 1): a "
                                         "timeout shorter than the period, which hears no one, is not modelled")
        cap = native.nbr_capacity
        if not 1 <= cap <= R["RX_SLOTS"]:
            raise Unsupported("nbr_capacity", f"keeps 1 to {R['RX_SLOTS']} neighbours (its receive ring holds "
                                              f"{R['RX_SLOTS']} packets a round), not {cap}")
        swarm = cls(program, native.positions, comm_range=world.comm_range, seed=seed, period=period_us * 1e-6,
                    nbr_capacity=cap, target=target, count=count)
        swarm.world = world
        swarm._physics = native
        swarm._turns = [_turn(h) for h in native.heading]
        # the presses still to come, and those under way, as the simulator scheduled them
        swarm._timeline = list(native._timeline)
        if native._presses is not None:
            swarm._presses[:] = native._presses
        return swarm

    # geometry: the native runner's float32 arithmetic

    def _geometry(self, i: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        p = self.positions
        dx = p[:, 0] - p[i, 0]
        dy = p[:, 1] - p[i, 1]
        dd = dx * dx + dy * dy
        r = np.float32(self.comm_range)
        ok = dd <= r * r
        ok[i] = False
        idx = np.nonzero(ok)[0]
        cs, sn = self._turns[i]        # into the robot's frame: turned by -heading
        return idx, np.sqrt(dd[idx]), cs * dx[idx] + sn * dy[idx], cs * dy[idx] - sn * dx[idx]

    def _degrees(self) -> np.ndarray:
        return np.array([len(self._geometry(i)[0]) for i in range(self.n)])

    def _apply_due(self) -> None:
        """Button presses due by now (sim/swarm.py's timeline, applied before the tick)."""
        now = self._round * self.period_us
        while self._timeline and self._timeline[0][0] <= now:
            _, _, action, robots = self._timeline.pop(0)
            np.add.at(self._presses, robots, 1 if action == "press" else -1)
            self.button[robots] = (self._presses[robots] > 0).astype(np.float32)

    # stepping

    def inject(self, i: int, payload: bytes, range_: float = 0.5, x: float = 0.5, y: float = 0.0) -> None:
        """Deliver `payload` to robot i before its next round, after its neighbours' packets."""
        self._inject[i].append((bytes(payload), range_, x, y))

    def _step(self) -> None:
        """One lockstep round of every robot, then the world's moves and lights."""
        k = self._round + 1
        sent: list[bytes | None] = [None] * self.n
        for i, robot in enumerate(self.robots):
            idx, rng, vx, vy = self._geometry(i)
            for j, d, x, y in zip(idx, rng, vx, vy):
                pkt = self._sent[j]
                if pkt is not None:
                    robot.deliver(pkt, k - 1, float(d), float(np.arctan2(y, x)), float(x), float(y))
            for pkt, d, x, y in self._inject[i]:
                robot.deliver(pkt, k - 1, d, float(np.arctan2(y, x)), x, y)
            self._inject[i].clear()
            robot.set_sensors(float(self.light[i]), float(self.button[i]), float(self.bump[i]),
                              (float(self.positions[i, 0]), float(self.positions[i, 1])))
            robot.instructions = 0
            out = robot.round(k, ((k - 1) * self.period_us) & U32)
            if self.counting:
                self._insns[i].append(robot.instructions)
            sent[i] = out[-1] if out else None
            self.bump[i] = 0.0                     # as the world: the round has read it
            st = robot.stats()
            self._status[i] = st["round_status"]
            self._out[i] = robot.output(st)
            self._rgb[i] = robot.rgb()
            self.velocity[i] = robot.velocity()
        self._sent = sent
        # the tick of the round just run, [(k - 1) period, k period): its moves and lights
        self._physics._w.now_us = (k - 1) * self.period_us
        lib.ps_world_move(self._physics._w)
        self._round = k

    def run(self, rounds: float | None = None, seconds: float | None = None, every: float | None = None,
            callback: Callable[[EmulatedSwarm], Any] | None = None) -> int:
        """Run `rounds` lockstep rounds or `seconds` of simulated time (rounded up to whole
        rounds, as Swarm.run); callback(swarm) every `every` rounds (seconds, with seconds=).
        Returns how many robots' latest round failed."""
        if (rounds is None) == (seconds is None):
            raise ValueError("give either rounds or seconds")
        tick = self.period_us
        now = self._round * tick
        if rounds is not None:
            if not (rounds >= 0 and math.isfinite(rounds)):
                raise ValueError(f"rounds must be >= 0, got {rounds}")
            unit, target = tick, int(round((self._round + rounds) * tick))
        else:
            if not (seconds >= 0 and math.isfinite(seconds)):
                raise ValueError(f"seconds must be >= 0, got {seconds}")
            unit, target = 1_000_000, now + int(round(seconds * 1e6))
        end = max(self._round, -(-target // tick))
        every_us = None if every is None and callback is None else int(round((every or 1) * unit))
        if every_us is not None and every_us < 1:
            raise ValueError(f"every must be positive, got {every}")
        next_call = now + every_us if every_us is not None else None
        while self._round < end:
            self._apply_due()
            self._step()
            if next_call is not None and self._round * tick >= next_call:
                next_call += every_us  # type: ignore[operator]
                if callback is not None:
                    callback(self)
        self._apply_due()
        return self.failed

    # results

    @property
    def round(self) -> int:
        return self._round

    @property
    def time(self) -> float:
        """Simulated seconds elapsed."""
        return self._round * self.period_us * 1e-6

    # the world's state: the physics swarm's arrays (writable, as Swarm's)

    @property
    def positions(self) -> np.ndarray:
        return self._physics.positions

    @property
    def heading(self) -> np.ndarray:
        return self._physics.heading

    @property
    def light(self) -> np.ndarray:
        return self._physics.light

    @property
    def button(self) -> np.ndarray:
        return self._physics.button

    @property
    def bump(self) -> np.ndarray:
        return self._physics.bump

    @property
    def velocity(self) -> np.ndarray:
        """(N, 2) each robot's velocity goal (robot frame, m/s), as its firmware last set it."""
        return self._physics.velocity

    @property
    def alive(self) -> np.ndarray:
        """(N,) uint8: every robot runs (the emulated swarm has no failures)."""
        return self._alive.copy()

    @property
    def outputs(self) -> np.ndarray:
        v = self._out.view()
        v.flags.writeable = False
        return v

    @property
    def rgb(self) -> np.ndarray:
        return self._rgb.copy()

    @property
    def status(self) -> np.ndarray:
        return self._status.copy()

    @property
    def failed(self) -> int:
        return int(np.count_nonzero(self._status))

    def errors(self) -> dict[str, int]:
        """How many robots' latest round ended in each error status."""
        codes, counts = np.unique(self._status[self._status != 0], return_counts=True)
        return {status_name(int(c)): int(k) for c, k in zip(codes, counts)}

    def value(self, i: int) -> Any:
        """Robot i's output shaped as the program's output (debug section), as Swarm.value."""
        debug = self.program.debug
        return shaped(self._out[i], debug.output if debug else None, debug.symbols if debug else ())

    def counters(self) -> dict[str, int]:
        """The firmware's radio counters summed over the robots (ps_fw_stats)."""
        keys = ("rx_accepted", "rx_corrupt", "rx_foreign", "rx_table_full", "rx_overrun", "tx_sent", "tx_dropped")
        total = dict.fromkeys(keys, 0)
        for r in self.robots:
            st = r.stats()
            for key in keys:
                total[key] += st[key]
        return total

    def robot_counters(self, i: int) -> dict[str, int]:
        return self.robots[i].stats()

    def instructions_per_round(self) -> np.ndarray:
        """(N, rounds) instructions each robot executed per round (with count=True)."""
        return np.array(self._insns, dtype=np.int64)

    def uart(self, i: int) -> str:
        """What robot i wrote on its debug UART."""
        return self.robots[i].uart


def encode_packet(prog_hash: int, sender: int, seq: int, exports: Any) -> bytes:
    """A radio packet in vm/packet.c's format (for tests that forge one)."""
    vals = np.asarray(exports, "<f4")
    body = (bytes([0xA5]) + int(prog_hash).to_bytes(4, "little") + int(sender).to_bytes(4, "little")
            + int(seq).to_bytes(2, "little") + len(vals).to_bytes(2, "little") + vals.tobytes())
    return body + crc16(body).to_bytes(2, "little")


def crc16(data: bytes) -> int:
    """CRC-16/CCITT-FALSE, as vm/packet.c."""
    crc = 0xFFFF
    for b in data:
        crc ^= b << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1021) & 0xFFFF if crc & 0x8000 else (crc << 1) & 0xFFFF
    return crc
