"""Instructions as data, and their assembly into code bytes (labels resolved, depths measured)."""

from __future__ import annotations

import struct
from dataclasses import dataclass

from .opcodes import Opcode, table


@dataclass(frozen=True)
class Label:
    name: str
    uid: int


@dataclass(frozen=True)
class Ins:
    op: str
    args: tuple = ()  # ints, or Labels for 'j' operands
    pos: tuple[str, int, int] | None = None  # (file, line, col) in the source, for the debug section

    @property
    def opcode(self) -> Opcode:
        return table().op(self.op)


class AsmError(Exception):
    """Code that cannot be assembled; `ins` is the instruction, when one is to blame."""

    def __init__(self, message: str, ins: Ins | None = None):
        super().__init__(message)
        self.ins = ins


def encode_operand(kind: str, value: int) -> bytes:
    if kind in "bfk":
        if not 0 <= value <= 0xFF:
            raise AsmError(f"operand {value} does not fit in a byte")
        return bytes([value])
    if kind == "c":
        if not -128 <= value <= 127:
            raise AsmError(f"operand {value} does not fit in a signed byte")
        return struct.pack("<b", value)
    if not 0 <= value <= 0xFFFF:
        raise AsmError(f"operand {value} does not fit in 16 bits")
    return struct.pack("<H", value)


def assemble(items: list[Ins | Label], base: int = 0) -> tuple[bytes, list[tuple[int, str, int, int]]]:
    """Code bytes for items placed at pc `base`, and the (pc, file, line, col) of each positioned one."""
    pcs: dict[Label, int] = {}
    pc = base
    for it in items:
        if isinstance(it, Label):
            pcs[it] = pc
        else:
            pc += it.opcode.size
    out = bytearray()
    lines: list[tuple[int, str, int, int]] = []
    pc = base
    for it in items:
        if isinstance(it, Label):
            continue
        op = it.opcode
        if len(it.args) != len(op.operands):
            raise AsmError(f"{op.name} takes {len(op.operands)} operands, got {len(it.args)}")
        nxt = pc + op.size
        if it.pos is not None:
            lines.append((pc, *it.pos))
        out.append(op.code)
        for kind, arg in zip(op.operands, it.args):
            if kind == "j":
                offset = pcs[arg] - nxt
                if offset < 0:
                    raise AsmError(f"backward jump to {arg.name}")
                out += encode_operand(kind, offset)
            else:
                try:
                    out += encode_operand(kind, arg)
                except AsmError as e:
                    raise AsmError(f"{op.name} {' '.join(map(str, it.args))}: {e}", it) from None
        pc = nxt
    return bytes(out), lines


def stack_depths(items: list[Ins | Label], start: int = 0,
                 calls: dict[int, tuple[int, int]] | None = None) -> tuple[int, int]:
    """The maximum S and F depth of code with forward jumps (as the verifier sees it).

    `calls` gives (nargs, nret) of each function a CALL may name."""
    at_label: dict[Label, int] = {}
    depth: int | None = start
    fdepth = 0
    max_s, max_f = start, 0
    for it in items:
        if isinstance(it, Label):
            if it in at_label:
                if depth is not None and depth != at_label[it]:
                    raise AsmError(f"stack depth {depth} meets {at_label[it]} at {it.name}")
                depth = at_label[it]
            continue
        if depth is None:
            raise AsmError(f"unreachable instruction {it.op}")
        op = it.opcode
        args = tuple(a if isinstance(a, int) else 0 for a in it.args)
        if op.name in ("JZ", "JMP", "REPFRESH"):
            if op.name == "JZ":
                depth -= 1
            tgt = it.args[-1]
            if tgt in at_label and at_label[tgt] != depth:
                raise AsmError(f"stack depth {depth} meets {at_label[tgt]} at {tgt.name}")
            at_label[tgt] = depth
            if op.name == "JMP":
                depth = None
            continue
        if op.name == "RET":
            depth = None
            continue
        if op.name == "CALL":
            nargs, nret = (calls or {})[it.args[0]]
            depth = depth - nargs + nret
            if depth < 0:
                raise AsmError("CALL underflows the stack")
            max_s = max(max_s, depth)
            continue
        depth = depth - op.effect("pop", args) + op.effect("push", args)
        fdepth = fdepth - op.effect("fpop", args) + op.effect("fpush", args)
        if depth < 0 or fdepth < 0:
            raise AsmError(f"{op.name} underflows the stack")
        max_s, max_f = max(max_s, depth), max(max_f, fdepth)
    return max_s, max_f
