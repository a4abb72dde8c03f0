"""EmulatedSwarm: a swarm of emulated SwarmBots, each the firmware image under unicorn.

The same API subset as protoswarm.Swarm in sync mode: every robot runs one round per step and
round k sees the packets its neighbours sent in round k-1. Each robot is the firmware ELF built
for `target` (protoswarm.firmware.build) running in its own emulated core; its radio, sensors
and wheels are the model's registers (protoswarm.firmware.machine), fed from the same
neighbour geometry as the native runner: neighbours within comm_range by float32 squared
distance, increasing id, range sqrtf(dx^2 + dy^2), relative position (dx, dy) in the robot's
frame. So for the same program, layout and seed every robot's output, LED and velocity goal
equal the native Swarm's bit for bit, with nbr_capacity the same on both.

Packets travel as bytes (vm/packet.c's format): a robot's transmit ring is read after its
round and delivered into every neighbour's receive ring before the next. inject() adds any
bytes (a corrupt packet, another program's) to a robot's next delivery; the firmware drops
and counts them (counters()).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..firmware.build import cache_build
from ..firmware.machine import Image, Machine
from ..native import Program

U32 = 0xFFFFFFFF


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
        self.program = Program(data)
        pos = np.array(positions, dtype=np.float32, order="C", copy=True)
        if pos.ndim != 2 or pos.shape[1] != 2:
            raise ValueError(f"positions must be an N x 2 array, got shape {pos.shape}")
        self.n = n = pos.shape[0]
        self._pos = pos
        self.comm_range = float(comm_range)
        self.period_us = int(round(period * 1e6))
        if nbr_capacity is None:
            nbr_capacity = max(16, int(self._degrees().max()) if n > 1 else 0)
        self.nbr_capacity = int(nbr_capacity)
        self.target = target
        self.image = cache_build(data, target, self.nbr_capacity)
        img = Image(self.image.elf, target)
        self.robots = [Machine(img, target, robot_id=i, seed=seed, period_us=self.period_us,
                               comm_range=comm_range, count=count) for i in range(n)]
        for r in self.robots:
            r.boot()
        self._round = 0
        self._sent: list[bytes | None] = [None] * n
        self._inject: list[list[tuple[bytes, float, float, float]]] = [[] for _ in range(n)]
        self._out = np.zeros((n, self.program.out_width), np.float32)
        self._rgb = np.zeros((n, 3), np.float32)
        self._vel = np.zeros((n, 2), np.float32)
        self._status = np.zeros(n, np.int32)
        self.light = np.zeros(n, np.float32)
        self.button = np.zeros(n, np.float32)
        self.bump = np.zeros(n, np.float32)
        self._insns: list[list[int]] = [[] for _ in range(n)]

    # geometry: the native runner's float32 arithmetic

    def _geometry(self, i: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        p = self._pos
        dx = p[:, 0] - p[i, 0]
        dy = p[:, 1] - p[i, 1]
        dd = dx * dx + dy * dy
        r = np.float32(self.comm_range)
        ok = dd <= r * r
        ok[i] = False
        idx = np.nonzero(ok)[0]
        one, zero = np.float32(1.0), np.float32(0.0)
        return idx, np.sqrt(dd[idx]), one * dx[idx] + zero * dy[idx], one * dy[idx] - zero * dx[idx]

    def _degrees(self) -> np.ndarray:
        return np.array([len(self._geometry(i)[0]) for i in range(self.n)])

    # stepping

    def inject(self, i: int, payload: bytes, range_: float = 0.5, x: float = 0.5, y: float = 0.0) -> None:
        """Deliver `payload` to robot i before its next round, after its neighbours' packets."""
        self._inject[i].append((bytes(payload), range_, x, y))

    def run(self, rounds: int) -> int:
        """Run `rounds` lockstep rounds. Returns how many robots' latest round failed."""
        for _ in range(int(rounds)):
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
                                  (float(self._pos[i, 0]), float(self._pos[i, 1])))
                robot.instructions = 0
                out = robot.round(k, ((k - 1) * self.period_us) & U32)
                self._insns[i].append(robot.instructions)
                sent[i] = out[-1] if out else None
                self.bump[i] = 0.0                     # as the world: the round has read it
                st = robot.stats()
                self._status[i] = st["round_status"]
                self._out[i] = robot.output(st)
                self._rgb[i] = robot.rgb()
                self._vel[i] = robot.velocity()
            self._sent = sent
            self._round = k
        return self.failed

    # results

    @property
    def round(self) -> int:
        return self._round

    @property
    def positions(self) -> np.ndarray:
        return self._pos

    @property
    def outputs(self) -> np.ndarray:
        v = self._out.view()
        v.flags.writeable = False
        return v

    @property
    def rgb(self) -> np.ndarray:
        return self._rgb.copy()

    @property
    def velocity(self) -> np.ndarray:
        return self._vel.copy()

    @property
    def status(self) -> np.ndarray:
        return self._status.copy()

    @property
    def failed(self) -> int:
        return int(np.count_nonzero(self._status))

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
