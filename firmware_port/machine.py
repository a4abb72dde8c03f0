"""One emulated SwarmBot: a firmware ELF running under unicorn, its register map a model.

The image itself runs (not a host build): the ELF's load segments are written into emulated
flash, the core starts at its reset vector, and the peripheral block of regs.h is ordinary
emulated memory that this model fills before a round (tick, sensors, the receive ring) and
reads after it (motors, LED, the transmit ring). The debug UART and SYS_HALT are write hooks.

A round: the firmware sleeps in fw_wait_tick (wait.S); the model stops the core at the entry
of fw_wait_tick, runs it to fw_woke (the SYS_SLEEP store executes), advances the registers one
tick and resumes it at fw_woke until it calls fw_wait_tick again.
"""

from __future__ import annotations

import re
import struct
from pathlib import Path

import numpy as np
from elftools.elf.elffile import ELFFile
from unicorn import UC_ARCH_ARM, UC_HOOK_BLOCK, UC_HOOK_MEM_WRITE, UC_MODE_ARM, UC_MODE_MCLASS, UC_MODE_THUMB, Uc
from unicorn.arm_const import (
    UC_ARM_REG_CPSR,
    UC_ARM_REG_PC,
    UC_ARM_REG_SP,
    UC_CPU_ARM_CORTEX_M0,
    UC_CPU_ARM_TI925T,
)

HERE = Path(__file__).resolve().parent


def _regs() -> dict[str, int]:
    """The register offsets and constants of regs.h, read from the header itself."""
    out = {}
    for m in re.finditer(r"#define PS_(\w+) (0x[0-9A-Fa-f]+|\d+)\b", (HERE / "regs.h").read_text()):
        out[m.group(1)] = int(m.group(2), 0)
    return out


R = _regs()
STATS_FIELDS = ("magic halt load_status load_offset ram_vm ram_scratch ram_table ram_arena nbr_capacity rounds "
                "round_status round_pc output out_width rx_accepted rx_corrupt rx_foreign rx_table_full "
                "rx_overrun tx_sent tx_dropped").split()
STACK_PAINT = 0x5AC5AC5A
PERIPH_SIZE = 0x4000


def board(target: str) -> dict[str, int]:
    """The memory map of a target, from its board.h and board.ld."""
    d = HERE / "boards" / target
    h, ld = (d / "board.h").read_text(), (d / "board.ld").read_text()
    out = {"periph": int(re.search(r"#define PS_PERIPH_BASE (0x[0-9A-Fa-f]+)", h).group(1), 16)}
    for name in ("FLASH", "RAM"):
        m = re.search(rf"{name}\s*\([a-z]+\)\s*:\s*ORIGIN\s*=\s*(\w+),\s*LENGTH\s*=\s*(\d+)([KM]?)", ld)
        out[name.lower()] = int(m.group(1), 0)
        out[name.lower() + "_size"] = int(m.group(2)) * {"": 1, "K": 1024, "M": 1 << 20}[m.group(3)]
    return out


class FirmwareHalted(RuntimeError):
    pass


class Image:
    """An ELF's load segments and symbols, read once and shared by every robot running it."""

    def __init__(self, elf: str | Path, target: str) -> None:
        self.target = target
        self.board = board(target)
        with open(elf, "rb") as f:
            e = ELFFile(f)
            self.segments = [(s["p_paddr"], s.data()) for s in e.iter_segments()
                             if s["p_type"] == "PT_LOAD" and s["p_filesz"]]
            self.symbols = {s.name: s["st_value"] for s in e.get_section_by_name(".symtab").iter_symbols()
                            if s.name}
        self.entry = self.symbols["fw_wait_tick"] & ~1
        self.woke = self.symbols["fw_woke"] & ~1
        self.stats_addr = self.symbols["ps_fw_stats"]
        self._insns: dict[tuple[int, int], int] = {}

    def insns(self, uc: Uc, addr: int, size: int) -> int:
        """Instructions in the basic block at addr (Thumb: 16- or 32-bit; ARM: 32-bit)."""
        key = (addr, size)
        n = self._insns.get(key)
        if n is None:
            if uc.reg_read(UC_ARM_REG_CPSR) & 0x20 or self.target == "cortex-m0":
                code, n, k = uc.mem_read(addr, size), 0, 0
                while k < size:
                    hw = code[k] | code[k + 1] << 8 if k + 1 < size else 0
                    k += 4 if (hw >> 11) in (0b11101, 0b11110, 0b11111) else 2
                    n += 1
            else:
                n = size // 4
            self._insns[key] = n
        return n


class Machine:
    """One robot: the image in its own emulated core and memory."""

    def __init__(self, image: Image | str | Path, target: str = "swarmbot", robot_id: int = 0, seed: int = 0,
                 period_us: int = 100_000, comm_range: float = 2.0, count: bool = False) -> None:
        self.image = image if isinstance(image, Image) else Image(image, target)
        self.target = target = self.image.target
        b = self.board = self.image.board
        if target == "cortex-m0":
            self.uc = Uc(UC_ARCH_ARM, UC_MODE_THUMB | UC_MODE_MCLASS, UC_CPU_ARM_CORTEX_M0)
        else:
            self.uc = Uc(UC_ARCH_ARM, UC_MODE_ARM, UC_CPU_ARM_TI925T)
        uc = self.uc
        uc.mem_map(b["flash"], b["flash_size"])
        uc.mem_map(b["ram"], b["ram_size"])
        uc.mem_map(b["periph"], PERIPH_SIZE)
        for addr, data in self.image.segments:
            uc.mem_write(addr, data)
        self.p = b["periph"]
        self.uart = ""
        self.halted = 0
        self.instructions = 0          # counted since the last reset_count, if count
        self.rx_written = 0
        self.tx_read = 0
        self.booted = False
        self._w32(R["R_SYS_MAGIC"], R["SYS_MAGIC_VALUE"])
        self._w32(R["R_SYS_ROBOT_ID"], robot_id)
        self._w32(R["R_SYS_SEED"], seed & 0xFFFFFFFF)
        self._w32(R["R_TICK_PERIOD_US"], period_us)
        self._wf(R["R_TICK_PERIOD_S"], period_us * 1e-6)
        self._wf(R["R_RADIO_RANGE"], comm_range)
        self._w32(R["R_UART_STATUS"], 1)
        uc.hook_add(UC_HOOK_MEM_WRITE, self._on_uart, begin=self.p + R["R_UART_DATA"],
                    end=self.p + R["R_UART_DATA"] + 3)
        uc.hook_add(UC_HOOK_MEM_WRITE, self._on_halt, begin=self.p + R["R_SYS_HALT"],
                    end=self.p + R["R_SYS_HALT"] + 3)
        if count:
            uc.hook_add(UC_HOOK_BLOCK, self._on_block)

    # the model's side of the registers

    def _w32(self, off: int, v: int) -> None:
        self.uc.mem_write(self.p + off, struct.pack("<I", v & 0xFFFFFFFF))

    def _wf(self, off: int, v: float) -> None:
        self.uc.mem_write(self.p + off, np.float32(v).tobytes())

    def _r32(self, off: int) -> int:
        return struct.unpack("<I", self.uc.mem_read(self.p + off, 4))[0]

    def _rf(self, off: int, n: int = 1) -> np.ndarray:
        return np.frombuffer(bytes(self.uc.mem_read(self.p + off, 4 * n)), "<f4")

    def _on_uart(self, uc, access, addr, size, value, ud) -> None:  # noqa: ANN001
        self.uart += chr(value & 0xFF)

    def _on_halt(self, uc, access, addr, size, value, ud) -> None:  # noqa: ANN001
        self.halted = value or -1
        uc.emu_stop()

    def _on_block(self, uc, addr, size, ud) -> None:  # noqa: ANN001
        self.instructions += self.image.insns(uc, addr, size)

    def _run(self, begin: int, until: int) -> None:
        self.uc.emu_start(begin | 1 if begin != 0 or self.target == "cortex-m0" else begin, until,
                          timeout=20_000_000)
        pc = self.uc.reg_read(UC_ARM_REG_PC)
        if self.halted:
            raise FirmwareHalted(f"the firmware halted (code {self.halted}): {self.uart.strip()}")
        if pc != until:
            raise FirmwareHalted(f"the firmware stopped at pc {pc:#x}, not at {until:#x}")

    # life

    def boot(self) -> dict[str, int]:
        """Reset and run until the firmware first waits for a tick; its counters then."""
        b = self.board
        if self.target == "cortex-m0":
            sp, reset = struct.unpack("<II", self.uc.mem_read(b["flash"], 8))
            self.uc.reg_write(UC_ARM_REG_SP, sp)
            begin = reset
        else:
            begin = b["flash"]                     # ARM state, the reset vector
        try:
            self._run(begin, self.image.entry)
        except FirmwareHalted:
            return self.stats()
        self.booted = True
        return self.stats()

    def deliver(self, payload: bytes, rx_tick: int, range_: float, bearing: float, x: float, y: float) -> bool:
        """The receiver gets one packet; False if its ring was full (counted in RX_OVERRUN)."""
        head, tail = self.rx_written, self._r32(R["R_RX_TAIL"])
        if head - tail >= R["RX_SLOTS"]:
            self._w32(R["R_RX_OVERRUN"], self._r32(R["R_RX_OVERRUN"]) + 1)
            return False
        e = R["R_RX_RING"] + (head % R["RX_SLOTS"]) * R["RADIO_ENTRY"]
        data = bytes(payload[:R["RADIO_ENTRY"] - R["RADIO_PAYLOAD"]])
        hdr = struct.pack("<II", len(payload), rx_tick) + np.array([range_, bearing, x, y], "<f4").tobytes()
        self.uc.mem_write(self.p + e, hdr + data)
        self.rx_written = head + 1
        self._w32(R["R_RX_HEAD"], self.rx_written)
        return True

    def set_sensors(self, light: float = 0.0, button: float = 0.0, bump: float = 0.0,
                    track: tuple[float, float] = (0.0, 0.0)) -> None:
        self._wf(R["R_SENSE_LIGHT"], light)
        self._w32(R["R_SENSE_BUTTON"], 1 if button else 0)
        self._w32(R["R_SENSE_BUMP"], 1 if bump else 0)
        self._wf(R["R_TRACK_X"], track[0])
        self._wf(R["R_TRACK_Y"], track[1])

    def round(self, tick: int, stamp_us: int) -> list[bytes]:
        """Advance the timer to `tick` and run the round; the packets it transmitted."""
        if not self.booted:
            raise FirmwareHalted(f"the firmware did not boot: {self.uart.strip()}")
        self._run(self.image.entry, self.image.woke)
        self._w32(R["R_TICK_STAMP_US"], stamp_us)
        self._w32(R["R_TICK_COUNT"], tick)
        self._run(self.image.woke, self.image.entry)
        sent = []
        head = self._r32(R["R_TX_HEAD"])
        while self.tx_read != head:
            e = R["R_TX_RING"] + (self.tx_read % R["TX_SLOTS"]) * R["RADIO_ENTRY"]
            n = self._r32(e)
            sent.append(bytes(self.uc.mem_read(self.p + e + R["RADIO_PAYLOAD"], n)))
            self.tx_read += 1
        self._w32(R["R_TX_TAIL"], self.tx_read)
        return sent

    # what the robot shows

    def stats(self) -> dict[str, int]:
        """ps_fw_stats; halt as the model saw it written to SYS_HALT."""
        raw = self.uc.mem_read(self.image.stats_addr, 4 * len(STATS_FIELDS))
        st = dict(zip(STATS_FIELDS, struct.unpack(f"<{len(STATS_FIELDS)}I", raw)))
        st["halt"] = self.halted & 0xFFFFFFFF or st["halt"]
        return st

    def output(self, st: dict[str, int] | None = None) -> np.ndarray:
        st = st or self.stats()
        return np.frombuffer(bytes(self.uc.mem_read(st["output"], 4 * st["out_width"])), "<f4")

    def velocity(self) -> np.ndarray:
        return self._rf(R["R_MOTOR_VX"], 2)

    def rgb(self) -> np.ndarray:
        return self._rf(R["R_LED_R"], 3)

    def stack_peak(self) -> int:
        """Bytes of stack ever used (the startup painted it)."""
        lo, hi = self.image.symbols["__stack_limit"], self.image.symbols["__stack_top"]
        words = np.frombuffer(bytes(self.uc.mem_read(lo, hi - lo)), "<u4")
        used = np.nonzero(words != STACK_PAINT)[0]
        return 0 if used.size == 0 else (hi - lo) - 4 * int(used[0])
