"""Emulated instructions and estimated ARM7TDMI cycles per round for the paper's programs.

Each examples/*.proto runs on a 40-robot sync world (random layout, comm range 2 m, a lit disk so
the light programs have work, seed 1) twice: on the native VM and on emulated SwarmBots
(firmware_port/emulated.py: the firmware image under unicorn, firmware_port/emulator/), checked
equal every round (outputs, LEDs, velocity goals, positions) bit for bit, NaNs included (the VM
gives every NaN it lets out the bits 0x7FC00000, where x86 would make 0xFFC00000 and ARM's soft-float 0x7FC00000). The
emulated instructions per robot per round come from the emulator's own counting
(EmulatedSwarm(count=True): every executed basic block's instructions). The cycle model hooks
the same engines through unicorn's own C API (its Python package's library), as a tool may.
The round time at 40 MHz is given two ways:

  1 IPC     instructions / 40e6: one instruction a cycle, a lower bound for the ARM7TDMI;
  ARM7TDMI  cycles / 40e6, the cycles from the ARM7TDMI TRM's instruction timings (chapter
            "Instruction cycle timings") for every executed instruction, with zero-wait-state
            memory (S = N = I = 1 cycle): data processing 1 (+1 register-specified shift, +2
            writing pc), load 3 (+2 into pc), store 2, LDM n+2 (+2 with pc), STM n+1, branch
            and BX 3, Thumb BL pair 4, a conditional branch not taken or an ARM instruction whose
            condition fails 1, MUL 1+m / MLA 2+m / UMULL 2+m / UMLAL 3+m with m from the
            multiplier's value (Thumb MUL: m = 4, the worst case). Thumb blocks are costed once
            each and their closing conditional branch taken or not from the next block's
            address; the ARM-state code (libgcc's soft-float on ARMv4T is ARM code) instruction
            by instruction, with the flags and multiplier registers as they are.

With wait states (flash at 40 MHz often has one) the cycles grow; the table is the no-wait-state
figure. Cortex-M0 (--target cortex-m0) gets instructions only.

    .venv/bin/python benchmarks/firmware_cycles.py [--robots 40] [--rounds 30] [--seed 1]
        [--target swarmbot|cortex-m0] [--programs NAME,NAME] [--jobs N]
"""

from __future__ import annotations

import argparse
import ctypes
import multiprocessing
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np
from elftools.elf.elffile import ELFFile
from unicorn import UC_HOOK_BLOCK, UC_HOOK_CODE
from unicorn.arm_const import UC_ARM_REG_CPSR, UC_ARM_REG_R0
from unicorn.unicorn_const import UC_CTL_IO_WRITE, UC_CTL_TB_FLUSH

import protoswarm
from protoswarm.compiler import compile_source
from protoswarm.firmware.emulated import EmulatedSwarm
from protoswarm.native import ffi
from protoswarm.sim.world import World

ROOT = Path(__file__).resolve().parent.parent
CPU_HZ = 40e6


def world(robots: int) -> World:
    side = float(np.sqrt(robots))
    return World(layout="random", robots=robots, comm_range=2.0, sync=True,
                 lights=[("disk", side / 3, side / 3, side / 4)])


# ARM7TDMI cycle model ---------------------------------------------------------------------

def _m(v: int, signed: bool = True) -> int:
    """The multiplier's early-termination cycles (ARM7TDMI TRM): 1..4 by its significant bytes."""
    v &= 0xFFFFFFFF
    for m, shift in ((1, 8), (2, 16), (3, 24)):
        top = v >> shift
        if top == 0 or (signed and top == (0xFFFFFFFF >> shift)):
            return m
    return 4


def thumb_cost(hw: int) -> tuple[int, bool]:
    """(cycles, whether it is a conditional branch: then the cycles are the taken ones)."""
    if hw >> 11 == 0b11110:
        return 4, False                                  # BL pair (counted as one instruction)
    if hw >> 13 == 0b000 or hw >> 13 == 0b001:
        return 1, False                                  # shifts, add/sub, mov/cmp/add/sub imm
    if hw >> 10 == 0b010000:
        return (1 + 4, False) if (hw >> 6) & 0xF == 0b1101 else (1, False)   # ALU; MUL
    if hw >> 10 == 0b010001:
        op, rd = (hw >> 8) & 3, ((hw >> 4) & 8) | (hw & 7)
        if op == 3:
            return 3, False                              # BX
        return (3, False) if op != 1 and rd == 15 else (1, False)
    if hw >> 11 == 0b01001:
        return 3, False                                  # LDR pc-relative
    if hw >> 12 == 0b0101:
        return (2, False) if (hw >> 9) & 7 <= 2 else (3, False)   # STR/STRH/STRB; loads
    if hw >> 13 == 0b011 or hw >> 12 in (0b1000, 0b1001):
        return (3, False) if hw & 0x800 else (2, False)  # LDR/STR immediate, halfword, SP-relative
    if hw >> 12 == 0b1010:
        return 1, False                                  # ADD rd, pc/sp
    if hw >> 9 == 0b1011010:
        return bin(hw & 0x1FF).count("1") + 1, False     # PUSH (STM)
    if hw >> 9 == 0b1011110:
        n = bin(hw & 0x1FF).count("1")
        return (n + 4, False) if hw & 0x100 else (n + 2, False)   # POP (LDM), with pc
    if hw >> 12 == 0b1011:
        return 1, False                                  # ADD sp, imm
    if hw >> 12 == 0b1100:
        n = bin(hw & 0xFF).count("1")
        return (n + 2, False) if hw & 0x800 else (n + 1, False)   # LDMIA / STMIA
    if hw >> 12 == 0b1101:
        return (3, False) if (hw >> 8) & 0xF >= 0xE else (3, True)   # SWI; B<cond>
    if hw >> 11 == 0b11100:
        return 3, False                                  # B
    return 1, False


COND = {0: lambda n, z, c, v: z, 1: lambda n, z, c, v: not z, 2: lambda n, z, c, v: c,
        3: lambda n, z, c, v: not c, 4: lambda n, z, c, v: n, 5: lambda n, z, c, v: not n,
        6: lambda n, z, c, v: v, 7: lambda n, z, c, v: not v, 8: lambda n, z, c, v: c and not z,
        9: lambda n, z, c, v: not c or z, 10: lambda n, z, c, v: n == v, 11: lambda n, z, c, v: n != v,
        12: lambda n, z, c, v: not z and n == v, 13: lambda n, z, c, v: z or n != v,
        14: lambda n, z, c, v: True, 15: lambda n, z, c, v: True}


def arm_cost(insn: int) -> tuple[int, int | None, int]:
    """(cycles when its condition passes, the multiplier register or None, multiply kind)."""
    if insn & 0x0FFFFFF0 == 0x012FFF10:
        return 3, None, 0                                # BX
    if insn & 0x0E000000 == 0x0A000000:
        return 3, None, 0                                # B, BL
    if insn & 0x0FC000F0 == 0x00000090:
        return (2 if insn & 0x00200000 else 1), (insn >> 8) & 0xF, 1   # MLA / MUL: + m
    if insn & 0x0F8000F0 == 0x00800090:
        acc, signed = bool(insn & 0x00200000), bool(insn & 0x00400000)
        return (3 if acc else 2), (insn >> 8) & 0xF, 2 if signed else 3   # (S|U)M(LA|UL)L: + m
    if insn & 0x0E000090 == 0x00000090 and insn & 0x60:
        load = bool(insn & 0x00100000)                   # LDRH/STRH/LDRSB/LDRSH
        return (5 if (insn >> 12) & 0xF == 15 else 3) if load else 2, None, 0
    if insn & 0x0C000000 == 0x00000000:                  # data processing, MRS/MSR
        op = (insn >> 21) & 0xF
        cyc = 1 + (1 if not insn & 0x02000000 and insn & 0x10 else 0)
        if (insn >> 12) & 0xF == 15 and not 8 <= op <= 11:
            cyc += 2
        return cyc, None, 0
    if insn & 0x0C000000 == 0x04000000:                  # LDR/STR
        if insn & 0x00100000:
            return (5 if (insn >> 12) & 0xF == 15 else 3), None, 0
        return 2, None, 0
    if insn & 0x0E000000 == 0x08000000:                  # LDM/STM
        n = bin(insn & 0xFFFF).count("1")
        if insn & 0x00100000:
            return (n + 4 if insn & 0x8000 else n + 2), None, 0
        return n + 1, None, 0
    return 1, None, 0


class _Engine:
    """What the cycle model needs of one robot's unicorn engine (made by the C emulator): hooks,
    register reads and code bytes, through the unicorn package's own ctypes bindings."""

    def __init__(self, handle: int, flash: np.ndarray, flash_base: int) -> None:
        from unicorn.unicorn_py3.unicorn import uclib

        self.lib, self.h, self.flash, self.base = uclib, ctypes.c_void_p(handle), flash, flash_base
        self.keep: list = []                           # the ctypes callbacks, alive while the engine is

    def hook_add(self, kind: int, fn, begin: int = 1, end: int = 0) -> None:  # noqa: ANN001
        from unicorn.unicorn_py3.unicorn import HOOK_CODE_CFUNC

        cb = HOOK_CODE_CFUNC(lambda uc, addr, size, ud: fn(self, addr, size, ud))
        self.keep.append(cb)
        hh = ctypes.c_size_t()
        assert self.lib.uc_hook_add(self.h, ctypes.byref(hh), kind, ctypes.cast(cb, ctypes.c_void_p), None,
                                    begin, end) == 0

    def reg_read(self, reg: int) -> int:
        v = ctypes.c_uint64()
        self.lib.uc_reg_read(self.h, reg, ctypes.byref(v))
        return v.value & 0xFFFFFFFF

    def mem_read(self, addr: int, size: int) -> bytes:
        return self.flash[addr - self.base:addr - self.base + size].tobytes()

    def flush_tb(self) -> None:
        self.lib.uc_ctl(self.h, UC_CTL_TB_FLUSH | (UC_CTL_IO_WRITE << 30))


class Arm7Cycles:
    """Counts every robot's ARM7TDMI cycles (the model above) with its own emulator hooks."""

    def __init__(self, swarm: EmulatedSwarm) -> None:
        with open(swarm.image.elf, "rb") as f:
            syms = sorted((s["st_value"], s.name) for s in ELFFile(f).get_section_by_name(".symtab").iter_symbols()
                          if s.name in ("$a", "$t", "$d"))
        arm = [(a, b) for (a, name), (b, _) in zip(syms, syms[1:] + [(1 << 32, "")]) if name == "$a"]
        self.cycles = [0] * swarm.n
        self.insns = [0] * swarm.n
        self._blocks: dict[tuple[int, int], tuple[int, int, bool]] = {}
        self._arm: dict[int, tuple[int, int, int | None, int]] = {}
        m = swarm.machines
        self.engines = [_Engine(int(ffi.cast("uintptr_t", m.c[i].uc)), m.image.flash, m.image.board["flash"])
                        for i in range(swarm.n)]
        for i, uc in enumerate(self.engines):
            pending = [0]                                # the end address of a block closing in B<cond>
            uc.hook_add(UC_HOOK_BLOCK, self._on_block(i, pending))
            for lo, hi in arm:
                uc.hook_add(UC_HOOK_CODE, self._on_arm(i, pending), begin=lo, end=hi - 1)
            uc.flush_tb()                                # code translated at boot gets the hooks too

    def _thumb_block(self, uc, addr: int, size: int) -> tuple[int, int, bool]:
        key = (addr, size)
        got = self._blocks.get(key)
        if got is None:
            code, k, cyc, n, cond = bytes(uc.mem_read(addr, size)), 0, 0, 0, False
            while k < size:
                hw = code[k] | code[k + 1] << 8 if k + 1 < size else 0
                c, cond = thumb_cost(hw)
                k += 4 if (hw >> 11) in (0b11101, 0b11110, 0b11111) else 2
                cyc += c
                n += 1
            got = self._blocks[key] = (cyc, n, cond)
        return got

    def _settle(self, i: int, pending: list[int], addr: int) -> None:
        if pending[0]:                                   # B<cond> counted taken (3); not taken is 1
            if addr == pending[0]:
                self.cycles[i] -= 2
            pending[0] = 0

    def _on_block(self, i: int, pending: list[int]):  # noqa: ANN202
        def hook(uc, addr, size, ud):  # noqa: ANN001, ANN202
            self._settle(i, pending, addr)
            if not uc.reg_read(UC_ARM_REG_CPSR) & 0x20:
                return                                   # ARM state: the code hook counts it
            cyc, n, cond = self._thumb_block(uc, addr, size)
            self.cycles[i] += cyc
            self.insns[i] += n
            if cond:
                pending[0] = addr + size
        return hook

    def _on_arm(self, i: int, pending: list[int]):  # noqa: ANN202
        def hook(uc, addr, size, ud):  # noqa: ANN001, ANN202
            d = self._arm.get(addr)
            if d is None:
                insn = int.from_bytes(bytes(uc.mem_read(addr, 4)), "little")
                d = self._arm[addr] = (insn >> 28, *arm_cost(insn))
            cond, cyc, rs, kind = d
            self.insns[i] += 1
            if cond != 14:
                f = uc.reg_read(UC_ARM_REG_CPSR) >> 28
                if not COND[cond](bool(f & 8), bool(f & 4), bool(f & 2), bool(f & 1)):
                    self.cycles[i] += 1
                    return
            if rs is not None:
                cyc += _m(uc.reg_read(UC_ARM_REG_R0 + rs), signed=kind != 3)
            self.cycles[i] += cyc
        return hook

    def take(self) -> tuple[np.ndarray, np.ndarray]:
        """(cycles, instructions) per robot since the last take."""
        c, n = np.array(self.cycles, np.int64), np.array(self.insns, np.int64)
        self.cycles = [0] * len(self.cycles)
        self.insns = [0] * len(self.insns)
        return c, n


# the run ----------------------------------------------------------------------------------

def bits(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(a, np.float32).view(np.uint32)


def same(a: np.ndarray, b: np.ndarray) -> bool:
    """Equal bit for bit."""
    return bool(np.array_equal(bits(a), bits(b)))


def measure(path: Path, robots: int, rounds: int, seed: int, target: str) -> dict:
    data = compile_source(path.read_text(), str(path)).to_bytes(strip=True)
    w = world(robots)
    emu = EmulatedSwarm.from_world(data, w, seed=seed, target=target, count=True)
    nat = protoswarm.Swarm(data, w, seed=seed)
    model = Arm7Cycles(emu) if target == "swarmbot" else None
    equal, cycles, model_insns, degree, per_round = True, [], [], [], []
    for _ in range(rounds):
        degree.append(np.mean([len(nat.neighbours(i)[0]) for i in range(nat.n)]))
        nat.run(1)
        emu.run(1)
        per_round.append(emu.instructions()["latest"])
        for what in ("outputs", "rgb", "velocity", "positions"):
            equal = equal and same(getattr(emu, what), getattr(nat, what))
        if model is not None:
            c, n = model.take()
            cycles.append(c)
            model_insns.append(n)
    insns = np.array(per_round).T                        # (robots, rounds)
    out = {"program": path.stem, "mean": float(insns.mean()), "max": int(insns.max()), "equal": equal,
           "neighbours": float(np.mean(degree))}
    if model is not None:
        cyc = np.array(cycles).T
        # the model's decoding counts what the emulator's counting counts
        assert np.array_equal(np.array(model_insns).T, insns), "the cycle model missed instructions"
        out.update(cpi=float(cyc.sum() / insns.sum()), cmean=float(cyc.mean()), cmax=int(cyc.max()))
    return out


def machine() -> str:
    cpu = platform.processor() or "?"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    import unicorn
    return (f"{cpu}, {os.cpu_count()} cores, {platform.system()} {platform.release()}, Python "
            f"{platform.python_version()}, unicorn {unicorn.__version__}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--robots", type=int, default=40)
    ap.add_argument("--rounds", type=int, default=30)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--target", choices=["swarmbot", "cortex-m0"], default="swarmbot")
    ap.add_argument("--programs", help="comma-separated names from examples/ (default: every .proto)")
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1, help="programs measured at once")
    args = ap.parse_args(argv)
    names = args.programs.split(",") if args.programs else None
    paths = [p for p in sorted((ROOT / "examples").glob("*.proto")) if names is None or p.stem in names]
    print(f"# emulated {args.target} firmware: {args.robots} robots, sync, comm range 2 m, {args.rounds} rounds, "
          f"seed {args.seed}; per robot per round; 40 MHz", flush=True)
    print(f"# {machine()}", flush=True)
    arm7 = args.target == "swarmbot"
    head = "| program | neighbours | instructions mean | max | ms at 1 IPC mean | max |"
    rule = "|---|---:|---:|---:|---:|---:|"
    if arm7:
        head += " ARM7TDMI CPI | cycles mean | max | ms mean | max |"
        rule += "---:|---:|---:|---:|---:|"
    print(head + " equal to native |")
    print(rule + "---|", flush=True)
    t0 = time.time()
    ok = True
    jobs = [(p, args.robots, args.rounds, args.seed, args.target) for p in paths]
    with multiprocessing.get_context("spawn").Pool(max(1, min(args.jobs, len(jobs)))) as pool:
        for r in pool.imap(_measure, jobs):
            ok &= r["equal"]
            _row(r, arm7)
    print(f"# {time.time() - t0:.0f} s", flush=True)
    return 0 if ok else 1


def _measure(job: tuple) -> dict:
    return measure(*job)


def _row(r: dict, arm7: bool) -> None:
    line = (f"| {r['program']} | {r['neighbours']:.1f} | {r['mean']:,.0f} | {r['max']:,} | "
            f"{r['mean'] / CPU_HZ * 1e3:.2f} | {r['max'] / CPU_HZ * 1e3:.2f} |")
    if arm7:
        line += (f" {r['cpi']:.2f} | {r['cmean']:,.0f} | {r['cmax']:,} | {r['cmean'] / CPU_HZ * 1e3:.2f} | "
                 f"{r['cmax'] / CPU_HZ * 1e3:.2f} |")
    print(line + (" **no** |" if not r["equal"] else " yes |"),
          flush=True)


if __name__ == "__main__":
    sys.exit(main())
