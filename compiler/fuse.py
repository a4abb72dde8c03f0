"""Pass 8, fuse: the fused instructions of vm/opcodes.def put in place of the runs they stand for.

Run on the laid-out code. A fused instruction is encoded as its parts are, byte for byte, but
for its first byte, so fusing rewrites one byte per run: no pc moves, no jump or function offset
changes, and the debug section's lines stay true. A run is fused only if no jump lands and no
function starts inside it (the verifier refuses a jump into the middle of an instruction). At
each instruction the longest fused instruction that matches wins. docs/bytecode.md, "Fused
instructions", says why the compiler does this rather than the VM's loader.
"""

from __future__ import annotations

from .disasm import instructions
from .opcodes import Opcode, table

_JUMPS = ("JMP", "JZ", "REPFRESH")


def _matches(code: bytes, pc: int, op: Opcode) -> bool:
    t = table()
    end = pc + op.size
    if end > len(code) or code[pc] != t.op(op.parts[0].op).code:
        return False
    return all(v is None or code[pc + 1 + i] == v for i, v in enumerate(op.template))


def fuse(code: bytes, starts: tuple[int, ...] = ()) -> bytes:
    """code with every run that a fused instruction stands for fused; `starts` are the pcs where
    functions start."""
    t = table()
    ins = list(instructions(code))
    landing = set(starts)
    for d in ins:
        if d.op.name in _JUMPS:
            landing.add(d.args[-1])
    fused = sorted(t.fused, key=lambda o: -o.size)
    out = bytearray(code)
    pc = 0
    while pc < len(code):
        for op in fused:
            if _matches(code, pc, op) and not any(p in landing for p in range(pc + 1, pc + op.size)):
                out[pc] = op.code
                pc += op.size
                break
        else:
            pc += t.opcodes[code[pc]].size
    return bytes(out)
