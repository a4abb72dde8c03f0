"""Cross-compile a Protoswarm program into SwarmBot firmware images (`psc firmware build`).

The VM sources (vm/*.c) are compiled unchanged with the firmware (main.c, hal.c, radio.c,
uart.c), the target's startup code and linker script (boards/<target>/) and the program's .psb
bytes linked into flash (program.S). Outputs: NAME.elf, NAME.bin (raw, from address 0),
NAME.hex (Intel HEX), NAME.map. Sizes come from the ELF; the RAM one robot needs for this
program comes from booting the image once under the emulator (machine.py), which also proves
the image loads and verifies the program.
"""

from __future__ import annotations

import dataclasses
import hashlib
import os
import re
import shutil
import subprocess
import tempfile
from pathlib import Path

from ..errors import PscError
from ..outputs import Output, check_dir

HERE = Path(__file__).resolve().parent


def _find(name: str) -> Path:
    """A source folder beside this package's: firmware_port/../vm in a checkout, and the
    installed protoswarm.vm / protoswarm.hal package folders alike."""
    cand = HERE.parent / name
    if not cand.is_dir():
        raise FileNotFoundError(f"cannot find the {name}/ sources next to {HERE}")
    return cand


VM_SOURCES = ["program.c", "opcodes.c", "verify.c", "vm.c", "field.c", "process.c", "pointwise.c", "packet.c",
              "ps_libm.c"]
FW_SOURCES = ["main.c", "hal.c", "radio.c", "uart.c"]
ASM_SOURCES = ["wait.S", "program.S"]

# -fno-inline-functions-called-once: at -Os GCC inlines a static function called from one place
# even where that makes the caller larger: the verifier's stack effects and operand checks, each
# a switch over the opcodes, took 434 bytes more inlined into its loop than called. VM plus HAL
# is about 450 bytes smaller on both targets without it (docs/firmware.md, Sizes and budgets).
CFLAGS = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-Os", "-ffunction-sections",
          "-fdata-sections", "-fno-inline-functions-called-once", "-ffp-contract=off", "-fno-common", "-g"]



def board_constant(target: str, name: str) -> int:
    """An integer #define of boards/<target>/board.h (PS_BOARD_CPU_HZ, PS_BOARD_VM_CYCLES): the
    board's figures live there alone, for the firmware's C and for Python alike."""
    text = (HERE / "boards" / target / "board.h").read_text()
    return int(re.search(rf"#define {name} (\d+)u?\b", text).group(1))


# -mno-thumb-interwork (ARMv4T only): a Thumb function returns with pop {pc}, which stays in
# Thumb state, instead of popping into a register for bx (4 bytes a function, 192 in all). No
# ARM code returns into C: startup.S enters main, which never returns, with bx, and libgcc's
# ARM-state soft-float calls nothing back; C's calls into that ARM code go through the linker's
# interworking veneers whatever this flag says.
TARGETS = {
    "swarmbot": {"cpu": ["-mthumb", "-mcpu=arm7tdmi", "-mno-thumb-interwork"],
                 "desc": "ARM7TDMI (ARMv4T) Thumb, 40 MHz, no FPU"},
    "cortex-m0": {"cpu": ["-mthumb", "-mcpu=cortex-m0"], "desc": "Cortex-M0 (ARMv6-M), no FPU"},
}
for _target, _t in TARGETS.items():  # the clock and a VM instruction's worst cost, from board.h
    _t["cpu_hz"] = board_constant(_target, "PS_BOARD_CPU_HZ")
    _t["vm_cycles"] = board_constant(_target, "PS_BOARD_VM_CYCLES")

BUDGET_CODE = 16 * 1024      # VM plus HAL, Thumb code (issue #5)
BUDGET_RAM = 2 * 1024        # the paper's distance-to (paper-distance-to) with 16 neighbours


class BuildError(PscError):
    """The build failed; str() is the message for the user."""


@dataclasses.dataclass
class FirmwareImage:
    target: str
    elf: Path
    bin: Path
    hex: Path
    map: Path
    flash_size: int            # flash region size
    ram_size: int              # RAM region size
    flash_used: int            # vectors, code, constants, .data image, program
    code: int                  # .text + .rodata: VM, HAL, runtime (everything but the program)
    code_by_part: dict         # code bytes by part: vm, maths (vm/ps_libm.c), firmware, libgcc, libc
    program: int               # the linked-in .psb
    ram_static: int            # .data + .bss
    stack: int                 # reserved stack
    ram_robot: int = 0         # arena bytes this program needs (VM state, scratch, table)
    ram_parts: dict = dataclasses.field(default_factory=dict)
    nbr_capacity: int = 16
    boot_log: str = ""

    @property
    def ram_used(self) -> int:
        """static + this program's arena + the reserved stack"""
        return self.ram_static + self.ram_robot + self.stack

    def report(self) -> str:
        t = TARGETS[self.target]
        parts = ", ".join(f"{k} {v}" for k, v in self.code_by_part.items())
        rp = self.ram_parts
        return "\n".join([
            f"{self.elf.name}: {self.target} ({t['desc']})",
            f"  flash: {self.flash_used} of {self.flash_size} bytes "
            f"(code {self.code}: {parts}; program {self.program})",
            f"  RAM:   {self.ram_used} of {self.ram_size} bytes (static {self.ram_static}, robot "
            f"{self.ram_robot} = VM {rp.get('vm', 0)} + scratch {rp.get('scratch', 0)} + "
            f"{self.nbr_capacity}-neighbour table {rp.get('table', 0)}, stack {self.stack})",
            f"  wrote {self.elf}, {self.bin.name}, {self.hex.name}",
        ])


def _tool(name: str) -> str:
    path = shutil.which(f"arm-none-eabi-{name}")
    if not path:
        raise BuildError(f"arm-none-eabi-{name} not found: install gcc-arm-none-eabi and "
                         "libnewlib-arm-none-eabi (`make setup` does)")
    return path


def _run(cmd: list[str], what: str) -> str:
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        msg = (r.stderr or r.stdout).strip()
        m = re.search(r"region [`'](\w+)' overflowed by (\d+) bytes", msg)
        if m:
            raise BuildError(f"the program does not fit: {m.group(1)} overflowed by {m.group(2)} bytes")
        if "RAM overflowed" in msg:
            raise BuildError("the program does not fit: RAM overflowed (.data, .bss and the stack)")
        raise BuildError(f"{what} failed:\n{msg}")
    return r.stdout


def _sections(elf: Path) -> dict[str, tuple[int, int]]:
    out = _run([_tool("size"), "-A", str(elf)], "size")
    secs = {}
    for line in out.splitlines():
        f = line.split()
        if len(f) == 3 and f[1].isdigit():
            secs[f[0]] = (int(f[1]), int(f[2]))
    return secs


def _code_parts(map_text: str) -> dict[str, int]:
    """Bytes of .text/.rodata input sections by part, from the linker map.

    Merged string sections are listed at overlapping addresses (the first contributor shows the
    merged size), so the bytes are counted by address: each byte once, for the first entry
    that covers it."""
    entries = []  # (address, size, part)
    in_code = False
    pending = None
    for line in map_text.splitlines():
        if line.startswith(".text") or line.startswith(".rodata"):
            in_code = True
            continue
        if line and not line.startswith(" "):
            in_code = False
        if not in_code:
            continue
        m = re.match(r"^ (\.\S+)\s*$", line)
        if m:
            pending = m.group(1)
            continue
        m = re.match(r"^ (\.\S+)?\s+0x([0-9a-f]+)\s+0x([0-9a-f]+)\s+(\S+)", line)
        if not m or (m.group(1) is None and pending is None):
            pending = None
            continue
        pending = None
        addr, size, obj = int(m.group(2), 16), int(m.group(3), 16), m.group(4)
        if re.search(r"libgcc\.a\(", obj):
            part = "libgcc"
        elif re.search(r"lib(c|c_nano|m|nosys)\.a\(", obj):
            part = "libc"
        elif obj.endswith("vm_ps_libm.o"):
            part = "maths"
        elif re.search(r"vm_[a-z_]+\.o$", obj):
            part = "vm"
        else:
            part = "firmware"
        entries.append((addr, size, part))
    parts = dict.fromkeys(("vm", "maths", "firmware", "libgcc", "libc"), 0)
    covered = 0  # the end of the bytes counted so far
    for addr, size, part in sorted(entries, key=lambda e: (e[0], -e[1])):
        lo = max(addr, covered)
        if addr + size > lo:
            parts[part] += addr + size - lo
            covered = addr + size
    return {k: v for k, v in parts.items() if v}


def build(program: bytes | str | os.PathLike, target: str, out_dir: str | os.PathLike | None = None,
          name: str | None = None, nbr_capacity: int = 16, boot: bool = True) -> FirmwareImage:
    """Build the firmware for `target` with `program` (.psb bytes or a .psb path) linked in."""
    if target not in TARGETS:
        raise BuildError(f"unknown target {target!r}: choose one of {', '.join(TARGETS)}")
    if isinstance(program, (str, os.PathLike)):
        psb = Path(program).read_bytes()
        name = name or Path(program).stem
    else:
        psb = bytes(program)
        name = name or "program"
    if not 1 <= nbr_capacity <= 255:
        raise BuildError(f"the neighbour table holds 1 to 255 neighbours, not {nbr_capacity}")
    out = check_dir(Path(out_dir) if out_dir else Path.cwd())  # before the compiler runs
    files: dict[str, Output] = {}
    try:  # each file under a temporary name until the image is built and boots: whole, or none
        for kind in ("elf", "map", "bin", "hex"):
            files[kind] = Output(out / f"{name}.{kind}")
        img = _build(psb, target, {kind: o.temp for kind, o in files.items()}, nbr_capacity)
        if boot:
            _boot_check(img)
        for o in files.values():
            o.commit()
    finally:
        for o in files.values():
            o.discard()
    img.elf, img.map, img.bin, img.hex = (files[kind].path for kind in ("elf", "map", "bin", "hex"))
    return img


def _build(psb: bytes, target: str, paths: dict[str, Path], nbr_capacity: int) -> FirmwareImage:
    """Compile, link and convert into `paths` (elf, map, bin, hex)."""
    vm_dir, hal_dir, board = _find("vm"), _find("hal"), HERE / "boards" / target
    gcc, cpu = _tool("gcc"), TARGETS[target]["cpu"]
    with tempfile.TemporaryDirectory(prefix="psfw-") as tmp:
        obj = Path(tmp)
        (obj / "program.psb").write_bytes(psb)
        incs = [f"-I{board}", f"-I{HERE}", f"-I{vm_dir}", f"-I{hal_dir}"]
        defs = [f"-DFW_NBR_CAP={nbr_capacity}u", "-DPS_VERIFY_MAX_PENDING=16"]
        objects = []
        jobs = []
        for src in VM_SOURCES:
            jobs.append((vm_dir / src, obj / f"vm_{src[:-2]}.o", CFLAGS))
        for src in FW_SOURCES:
            jobs.append((HERE / src, obj / f"fw_{src[:-2]}.o", CFLAGS))
        for src in [board / "startup.S", *(HERE / s for s in ASM_SOURCES)]:
            jobs.append((src, obj / f"as_{src.stem}.o", ["-x", "assembler-with-cpp",
                                                         f'-DPS_PROGRAM_FILE="{obj / "program.psb"}"']))
        procs = []
        for src, o, flags in jobs:
            cmd = [gcc, *cpu, *flags, *incs, *defs, "-c", str(src), "-o", str(o)]
            procs.append((subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True),
                          src))
            objects.append(str(o))
        for p, src in procs:
            _, err = p.communicate()
            if p.returncode != 0:
                raise BuildError(f"compiling {src.name} failed:\n{err.strip()}")
        elf, mapf = paths["elf"], paths["map"]
        _run([gcc, *cpu, "-nostartfiles", "--specs=nano.specs", "-Wl,--gc-sections",
              f"-Wl,-Map={mapf}", f"-L{HERE}", "-T", str(board / "board.ld"), *objects,
              "-lm", "-lc", "-lgcc", "-o", str(elf)], "linking")
    binf, hexf = paths["bin"], paths["hex"]
    _run([_tool("objcopy"), "-O", "binary", str(elf), str(binf)], "objcopy")
    _run([_tool("objcopy"), "-O", "ihex", str(elf), str(hexf)], "objcopy")
    secs = _sections(elf)
    sz = {k: v[0] for k, v in secs.items()}
    code = sz.get(".text", 0) + sz.get(".rodata", 0) + sz.get(".ARM.exidx", 0)
    ld = (board / "board.ld").read_text()
    flash_size = _region(ld, "FLASH")
    ram_size = _region(ld, "RAM")
    stack = int(re.search(r"__stack_size\s*=\s*(\d+)", ld).group(1))
    return FirmwareImage(
        target=target, elf=elf, bin=binf, hex=hexf, map=mapf, flash_size=flash_size, ram_size=ram_size,
        flash_used=code + sz.get(".program", 0) + sz.get(".data", 0), code=code,
        code_by_part=_code_parts(mapf.read_text()), program=sz.get(".program", 0),
        ram_static=sz.get(".data", 0) + sz.get(".bss", 0), stack=stack, nbr_capacity=nbr_capacity)


def _region(ld: str, name: str) -> int:
    m = re.search(rf"{name}\s*\([a-z]+\)\s*:\s*ORIGIN\s*=\s*\w+,\s*LENGTH\s*=\s*(\d+)([KM]?)", ld)
    return int(m.group(1)) * {"": 1, "K": 1024, "M": 1 << 20}[m.group(2)]


def _boot_check(img: FirmwareImage) -> None:
    """Boot the image once under the emulator: it must load and verify the program and fit."""
    from .machine import Machine

    m = Machine(img.elf, img.target, robot_id=0)
    st = m.boot()
    img.boot_log = m.uart
    img.ram_parts = {"vm": st["ram_vm"], "scratch": st["ram_scratch"], "table": st["ram_table"]}
    img.ram_robot = sum(img.ram_parts.values())
    if st["halt"]:
        raise BuildError(f"the program does not fit or does not load on {img.target}: "
                         f"{m.uart.strip().splitlines()[-1] if m.uart.strip() else 'halt ' + str(st['halt'])}")


def cache_build(program: bytes, target: str, nbr_capacity: int = 16) -> FirmwareImage:
    """A build kept under the user's cache, keyed by the program, target, capacity and sources."""
    h = hashlib.sha256(program)
    h.update(f"{target}/{nbr_capacity}".encode())
    for d in (HERE, HERE / "boards" / target, _find("vm"), _find("hal")):
        for p in sorted(d.iterdir()):
            if p.suffix in (".c", ".h", ".S", ".ld", ".def"):
                h.update(p.name.encode())
                h.update(p.read_bytes())
    root = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "protoswarm" / "firmware"
    out = root / h.hexdigest()[:16]
    elf = out / "program.elf"
    if elf.exists():
        try:
            return _load_cached(out, target, nbr_capacity)
        except Exception:  # noqa: BLE001 - a broken cache entry is rebuilt
            pass
    tmp = Path(tempfile.mkdtemp(prefix="build-", dir=_mkdir(root)))
    img = build(program, target, tmp, name="program", nbr_capacity=nbr_capacity, boot=False)
    try:
        os.replace(tmp, out)
    except OSError:
        shutil.rmtree(tmp, ignore_errors=True)
    return _load_cached(out, target, nbr_capacity) if out.exists() else img


def _mkdir(p: Path) -> Path:
    p.mkdir(parents=True, exist_ok=True)
    return p


def _load_cached(out: Path, target: str, nbr_capacity: int) -> FirmwareImage:
    elf = out / "program.elf"
    secs = {k: v[0] for k, v in _sections(elf).items()}
    code = secs.get(".text", 0) + secs.get(".rodata", 0) + secs.get(".ARM.exidx", 0)
    board = HERE / "boards" / target
    ld = (board / "board.ld").read_text()
    return FirmwareImage(
        target=target, elf=elf, bin=out / "program.bin", hex=out / "program.hex", map=out / "program.map",
        flash_size=_region(ld, "FLASH"), ram_size=_region(ld, "RAM"),
        flash_used=code + secs.get(".program", 0) + secs.get(".data", 0), code=code,
        code_by_part=_code_parts((out / "program.map").read_text()), program=secs.get(".program", 0),
        ram_static=secs.get(".data", 0) + secs.get(".bss", 0),
        stack=int(re.search(r"__stack_size\s*=\s*(\d+)", ld).group(1)), nbr_capacity=nbr_capacity)
