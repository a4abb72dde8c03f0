"""Emulated SwarmBots: a firmware ELF running under unicorn, its register map a model.

The image itself runs (not a host build): the ELF's load segments make the emulated flash, each
core starts at its reset vector, and the peripheral block of regs.h is ordinary memory. The
model is C (firmware_port/emulator/emulator.c: one unicorn engine per robot, hooks only on the
debug UART and SYS_HALT, translated blocks kept); this module reads the ELF, gives the robots
their memory (numpy arrays, so counters, LEDs and RAM are read here without a call) and shows
what they did. Machines is a fleet of robots running one image (what EmulatedSwarm runs in the
world); Machine is one robot, for tests and tools.
"""

from __future__ import annotations

import re
import weakref
from pathlib import Path
from typing import Any

import numpy as np
from elftools.elf.elffile import ELFFile

from ..errors import PscError
from ..native import ffi, lib

HERE = Path(__file__).resolve().parent


def _regs() -> dict[str, int]:
    """The register offsets and constants of regs.h, read from the header itself."""
    out = {}
    for m in re.finditer(r"#define PS_(\w+) (0x[0-9A-Fa-f]+|\d+)\b", (HERE / "regs.h").read_text()):
        out[m.group(1)] = int(m.group(2), 0)
    return out


R = _regs()
PERIPH_SIZE = R["PERIPH_SIZE"]
STATS_FIELDS = tuple(name for name, _ in ffi.typeof("fw_stats").fields)   # stats.h, through cffi
STACK_PAINT = 0x5AC5AC5A
UART_BYTES = 4096                # of each robot's debug UART kept
CORES = {"swarmbot": lib.PS_EMU_ARM7TDMI, "cortex-m0": lib.PS_EMU_CORTEX_M0}


class FirmwareHalted(PscError, RuntimeError):
    """The firmware did not start (it says why: a program too big for the board, ...) or stopped."""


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


_unicorn_loaded = False


def _load_unicorn() -> None:
    """The C emulator calls the unicorn package's own library (one copy in the process)."""
    global _unicorn_loaded
    if _unicorn_loaded:
        return
    import unicorn

    loaded = getattr(getattr(getattr(unicorn, "unicorn_py3", None), "unicorn", None), "uclib", None)
    if loaded is None:                                   # unicorn 2.0's layout
        loaded = getattr(getattr(unicorn, "unicorn", None), "_uc", None)
    path = getattr(loaded, "_name", None) or str(Path(unicorn.__file__).parent / "lib" / "libunicorn.so.2")
    err = lib.ps_emu_open(path.encode())
    if err != ffi.NULL:
        raise FirmwareHalted(f"cannot load unicorn from {path}: {ffi.string(err).decode(errors='replace')}")
    _unicorn_loaded = True


class Image:
    """An ELF's flash contents and symbols, read once and mapped by every robot running it."""

    def __init__(self, elf: str | Path, target: str) -> None:
        self.target = target
        self.board = b = board(target)
        self.elf = Path(elf)
        self.flash = np.zeros(b["flash_size"], np.uint8)
        with open(elf, "rb") as f:
            e = ELFFile(f)
            for s in e.iter_segments():
                if s["p_type"] != "PT_LOAD" or not s["p_filesz"]:
                    continue
                at, data = s["p_paddr"] - b["flash"], s.data()
                if not 0 <= at <= len(self.flash) - len(data):
                    raise FirmwareHalted(f"{elf}: a load segment at {s['p_paddr']:#x} is outside flash")
                self.flash[at:at + len(data)] = np.frombuffer(data, np.uint8)
            self.symbols = {s.name: s["st_value"] for s in e.get_section_by_name(".symtab").iter_symbols()
                            if s.name}
        self.stats_offset = self.symbols["ps_fw_stats"] - b["ram"]
        c = self.c = ffi.new("ps_emu_image *")
        c.core = CORES[target]
        c.flash_base, c.flash_size = b["flash"], b["flash_size"]
        c.flash = ffi.cast("uint8_t *", self.flash.ctypes.data)
        c.ram_base, c.ram_size = b["ram"], b["ram_size"]
        c.periph_base = b["periph"]
        c.sleep = self.symbols["fw_sleep"] & ~1
        c.woke = self.symbols["fw_woke"] & ~1


def _close(robots: Any, n: int, *memory: Any) -> None:
    for i in range(n):
        lib.ps_emu_close(robots + i)


class Machines:
    """n robots, each an engine running `image`, their RAM, register blocks and UARTs one
    array each (robot i's are row i). count: count the instructions each executes."""

    def __init__(self, image: Image, n: int, count: bool = False) -> None:
        _load_unicorn()
        self.image, self.n = image, n
        ram_size = image.board["ram_size"]
        self.ram = np.zeros((n, ram_size), np.uint8)
        self.periph = np.zeros((n, PERIPH_SIZE // 4), np.uint32).view(np.uint8)
        self._uart = np.zeros((n, UART_BYTES), np.uint8)
        self.c = ffi.new("ps_emu_robot[]", n)
        weakref.finalize(self, _close, self.c, n, image, self.ram, self.periph, self._uart)
        for i in range(n):
            r = self.c[i]
            r.ram = ffi.cast("uint8_t *", self.ram[i].ctypes.data)
            r.periph = ffi.cast("uint8_t *", self.periph[i].ctypes.data)
            r.uart = ffi.cast("char *", self._uart[i].ctypes.data)
            r.uart_cap = UART_BYTES
            r.counting = int(count)
            err = lib.ps_emu_init(self.c + i, image.c)
            if err:
                raise FirmwareHalted(f"unicorn cannot make robot {i}'s core: "
                                     f"{ffi.string(lib.ps_emu_strerror(err)).decode()}")
        off = image.stats_offset
        self._stats = self.ram[:, off:off + 4 * len(STATS_FIELDS)].view("<u4")

    # the registers and RAM as numbers

    def reg(self, off: int, count: int = 1, kind: str = "<u4") -> np.ndarray:
        """Every robot's `count` registers from offset `off` (n x count)."""
        return self.periph[:, off:off + 4 * count].view(kind)

    def stats(self, i: int) -> dict[str, int]:
        """Robot i's ps_fw_stats; halt as the emulator saw it written to SYS_HALT."""
        st = dict(zip(STATS_FIELDS, (int(v) for v in self._stats[i])))
        st["halt"] = int(self.c[i].halted) or st["halt"]
        return st

    @property
    def nbytes(self) -> int:
        """Host bytes of every robot's RAM, register page and UART buffer (unicorn's own
        allocations for each engine, its translations and TLB, are not counted)."""
        return self.ram.nbytes + self.periph.nbytes + self._uart.nbytes

    def stats_all(self, field: str) -> np.ndarray:
        """One ps_fw_stats field of every robot."""
        return self._stats[:, STATS_FIELDS.index(field)]

    def uart(self, i: int) -> str:
        return bytes(self._uart[i, :int(self.c[i].uart_len)]).decode("latin-1")

    def output(self, i: int, st: dict[str, int] | None = None) -> np.ndarray:
        st = st or self.stats(i)
        at = st["output"] - self.image.board["ram"]
        return self.ram[i, at:at + 4 * st["out_width"]].view("<f4")

    def stack_peak(self, i: int) -> int:
        """Bytes of stack robot i ever used (the startup painted it)."""
        ram = self.image.board["ram"]
        lo, hi = self.image.symbols["__stack_limit"] - ram, self.image.symbols["__stack_top"] - ram
        used = np.nonzero(self.ram[i, lo:hi].view("<u4") != STACK_PAINT)[0]
        return 0 if used.size == 0 else (hi - lo) - 4 * int(used[0])

    def halted_message(self, i: int) -> str:
        """Why robot i stopped, as it said on its UART."""
        lines = self.uart(i).strip().splitlines()
        return lines[-1] if lines else f"no message (halt code {int(self.c[i].halted)})"


class Machine:
    """One robot: the image in its own emulated core and memory (robot 0 of a Machines)."""

    def __init__(self, image: Image | str | Path, target: str = "swarmbot", robot_id: int = 0, seed: int = 0,
                 period_us: int = 100_000, comm_range: float = 2.0, count: bool = False, budget: int = 0) -> None:
        self.image = image if isinstance(image, Image) else Image(image, target)
        self.target = self.image.target
        self.fleet = Machines(self.image, 1, count)
        self._r = self.fleet.c + 0
        self._commission = (robot_id, seed & 0xFFFFFFFF, period_us, comm_range, budget)

    def boot(self) -> dict[str, int]:
        """Reset and run until the firmware first waits for a tick; its counters then."""
        lib.ps_emu_boot(self._r, *self._commission)
        return self.stats()

    @property
    def booted(self) -> bool:
        return bool(self._r.booted)

    def deliver(self, payload: bytes, range_: float, bearing: float, x: float, y: float, age: float = 0.0,
                heading: float = 0.0) -> bool:
        """A packet the radio reports at the next tick (heading: the sender's less this robot's);
        False if the ring was full (counted in RX_OVERRUN)."""
        return bool(lib.ps_emu_deliver(self._r, ffi.from_buffer("uint8_t[]", payload), len(payload), range_, bearing,
                                       x, y, age, heading))

    def set_sensors(self, light: float = 0.0, button: float = 0.0, bump: float = 0.0,
                    track: tuple[float, float] = (0.0, 0.0)) -> None:
        lib.ps_emu_sense(self._r, light, button, bump, track[0], track[1])

    def round(self, stamp_us: int) -> list[bytes]:
        """The next tick (its clock latched at stamp_us) and the round it runs; the packets it
        transmitted."""
        if not self._r.booted:
            raise FirmwareHalted(f"the firmware did not boot: {self.uart.strip()}")
        st = lib.ps_emu_round(self._r, stamp_us & 0xFFFFFFFF)
        if st:
            raise FirmwareHalted(f"the firmware stopped (code {st}) at pc {int(self._r.stop_pc):#x}: "
                                 f"{self.uart.strip()}")
        sent, n = [], ffi.new("uint32_t *")
        while (p := lib.ps_emu_take_sent(self._r, n)) != ffi.NULL:
            sent.append(bytes(ffi.buffer(p, n[0])))
        return sent

    @property
    def instructions(self) -> int:
        """Instructions its rounds executed (with count=True)."""
        return int(self._r.instructions)

    @property
    def round_instructions(self) -> int:
        return int(self._r.round_instructions)

    @property
    def uart(self) -> str:
        return self.fleet.uart(0)

    def stats(self) -> dict[str, int]:
        return self.fleet.stats(0)

    def output(self, st: dict[str, int] | None = None) -> np.ndarray:
        return self.fleet.output(0, st)

    def velocity(self) -> np.ndarray:
        return self.fleet.reg(R["R_MOTOR_VX"], 2, "<f4")[0]

    def rgb(self) -> np.ndarray:
        return self.fleet.reg(R["R_LED_R"], 3, "<f4")[0]

    def stack_peak(self) -> int:
        return self.fleet.stack_peak(0)
