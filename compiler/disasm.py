"""The disassembler: instructions as data (decode) kept apart from their text (format)."""

from __future__ import annotations

import struct
from dataclasses import dataclass

from .bytecode import Bytecode, BytecodeError
from .opcodes import OPERAND_SIZE, Opcode, table


@dataclass(frozen=True)
class Decoded:
    pc: int
    op: Opcode
    args: tuple[int, ...]  # jump operands as absolute targets

    @property
    def size(self) -> int:
        return self.op.size


class DecodeError(BytecodeError):
    """Code that does not decode (unverified code: the verifier refuses what would fail here)."""


def decode(code: bytes, pc: int) -> Decoded:
    t = table()
    if code[pc] >= len(t.opcodes):
        raise DecodeError(f"unknown opcode {code[pc]} at pc {pc}")
    op = t.opcodes[code[pc]]
    args = []
    if pc + op.size > len(code):
        raise DecodeError(f"{op.name} at pc {pc} runs past the end of the code")
    for kind, at in zip(op.operands, op.operand_at):
        pos = pc + at
        if kind == "c":
            v = struct.unpack_from("<b", code, pos)[0]
        elif OPERAND_SIZE[kind] == 1:
            v = code[pos]
        else:
            v = struct.unpack_from("<H", code, pos)[0]
        args.append(v)
    end = pc + op.size
    args = [end + a if k == "j" else a for k, a in zip(op.operands, args)]
    return Decoded(pc, op, tuple(args))


def instructions(code: bytes):
    pc = 0
    while pc < len(code):
        d = decode(code, pc)
        yield d
        pc += d.size


def format_instruction(d: Decoded) -> str:
    """The text form shared with the C tracer (docs/bytecode.md): name padded to 9, operands."""
    t = table()
    parts = []
    for kind, a in zip(d.op.operands, d.args):
        if kind == "j":
            parts.append(f"@{a}")
        elif kind == "f":
            parts.append(t.functions[a].spelling if a < len(t.functions) else f"?{a}")
        elif kind == "k":
            parts.append(t.hoods[a].spelling if a < len(t.hoods) else f"?{a}")
        else:
            parts.append(str(a))
    return f"{d.op.name:<8} {' '.join(parts)}".rstrip()


def listing(bc: Bytecode) -> str:
    """A whole program: header sizes, functions, constants, then code with source lines."""
    out = [f"; {len(bc.to_bytes())} bytes ({len(bc.stripped().to_bytes())} stripped), hash {bc.program_hash():08x}",
           f"; state {bc.nstate}, exports {bc.nexport} ({bc.ndomain} domain), output {bc.out_width}, "
           f"stack {bc.max_stack}, fields {bc.max_fstack}"]
    for i, c in enumerate(bc.consts):
        out.append(f"; const {i} = {c!r}")
    files = bc.debug.files if bc.debug else ()
    lines = {pc: (files[f] if f < len(files) else "?", ln, col)
             for pc, f, ln, col in (bc.debug.lines if bc.debug else ())}
    starts = {f.offset: i for i, f in enumerate(bc.functions)}
    if bc.debug and bc.debug.probes:
        out.append("; probes " + " ".join(f"{i}={n}" for i, n in enumerate(bc.debug.probes)))
    for d in instructions(bc.code):
        if d.pc in starts:
            f = bc.functions[starts[d.pc]]
            out.append(f"; function {starts[d.pc]}: {f.nargs} args, {f.nret} results, stack {f.max_stack}")
        text = f"{d.pc:5d}  {format_instruction(d)}"
        if d.pc in lines:
            text = f"{text:<40} ; {':'.join(map(str, lines[d.pc]))}"
        out.append(text)
    return "\n".join(out)
