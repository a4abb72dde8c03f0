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
        if op.parts:  # a fused instruction: its parts' bytes, its operands where they are free
            try:
                free = iter([encode_operand(k, a) for k, a in zip(op.operands, it.args)])
            except AsmError as e:
                raise AsmError(f"{op.name} {' '.join(map(str, it.args))}: {e}", it) from None
            out.append(op.code)
            for v in op.template:
                out += next(free) if v is None else bytes([v])
            pc = nxt
            continue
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


MAX_OPEN_JUMPS = 64  # PS_VERIFY_MAX_PENDING in vm/ps_config.h: the verifier's table of jump targets not yet reached
MAX_DEPTH = 0xFFFF  # a max_stack (main's in the header, a function's in its u16 entry) and max_fstack


def read_listing(text: str) -> list[Ins | Label]:
    """The instructions of a listing (disasm.listing: `pc  NAME operands ; file:line:col` lines;
    lines starting with `;` are comments) as assemble() takes them: each jump target `@pc` a
    label placed before the instruction at that pc. Assembling them gives the code back."""
    t = table()
    spelled = {"f": {f.spelling: f.fid for f in t.functions}, "k": {h.spelling: h.kind for h in t.hoods}}
    code: list[tuple[int, Ins]] = []
    labels: dict[int, Label] = {}
    for line in text.splitlines():
        words = line.split(";", 1)[0].split()
        if not words:
            continue
        if len(words) < 2 or not words[0].isdigit():
            raise AsmError(f"not an instruction line: {line!r}")
        pc, name, operands = int(words[0]), words[1], words[2:]
        try:
            op = t.op(name)
        except KeyError:
            raise AsmError(f"unknown instruction {name!r} at pc {pc}") from None
        if len(operands) != len(op.operands):
            raise AsmError(f"{name} takes {len(op.operands)} operands, got {len(operands)}, at pc {pc}")
        args: list[int | Label] = []
        for kind, word in zip(op.operands, operands):
            if kind == "j":
                target = int(word.removeprefix("@"))
                args.append(labels.setdefault(target, Label(f"@{target}", target)))
            elif kind in spelled and word in spelled[kind]:
                args.append(spelled[kind][word])
            else:
                args.append(int(word))
        code.append((pc, Ins(name, tuple(args))))
    items: list[Ins | Label] = []
    for pc, ins in code:
        if pc in labels:
            items.append(labels.pop(pc))
        items.append(ins)
    if labels:
        raise AsmError(f"a jump to @{min(labels)}, which starts no instruction")
    return items


def _parts(items: list[Ins | Label]) -> list[Ins | Label]:
    """Each fused instruction as the instructions it stands for (as long, byte for byte)."""
    t = table()
    out: list[Ins | Label] = []
    for it in items:
        if isinstance(it, Ins) and it.opcode.parts:
            out += [Ins(name, args, it.pos) for name, args in t.expand(it.opcode, it.args)]
        else:
            out.append(it)
    return out


def stack_depths(items: list[Ins | Label], start: int = 0,
                 calls: dict[int, tuple[int, int]] | None = None) -> tuple[int, int]:
    """The maximum S and F depth of code with forward jumps (as the verifier sees it).

    `calls` gives (nargs, nret) of each function a CALL may name. Code the verifier would refuse
    for its own limits (more than MAX_OPEN_JUMPS jump targets open at once, a depth above
    MAX_DEPTH) raises AsmError naming the instruction."""
    label_pc: dict[Label, int] = {}
    pc = 0
    for it in items:
        if isinstance(it, Label):
            label_pc[it] = pc
        else:
            pc += it.opcode.size
    open_pcs: set[int] = set()  # the pcs of targets that jumps wait for, as the verifier counts them
    at_label: dict[Label, int] = {}
    depth: int | None = start
    fdepth = 0
    max_s, max_f = start, 0
    pc = 0
    for it in _parts(items):
        if isinstance(it, Label):
            if it in at_label:
                if depth is not None and depth != at_label[it]:
                    raise AsmError(f"stack depth {depth} meets {at_label[it]} at {it.name}")
                depth = at_label[it]
            continue
        open_pcs.discard(pc)
        pc += it.opcode.size
        if depth is None:
            raise AsmError(f"unreachable instruction {it.op}", it)
        op = it.opcode
        args = tuple(a if isinstance(a, int) else 0 for a in it.args)
        if op.name in ("JZ", "JMP", "REPFRESH"):
            if op.name == "JZ":
                depth -= 1
            tgt = it.args[-1]
            if tgt in at_label and at_label[tgt] != depth:
                raise AsmError(f"stack depth {depth} meets {at_label[tgt]} at {tgt.name}", it)
            at_label[tgt] = depth
            open_pcs.add(label_pc[tgt])
            if len(open_pcs) > MAX_OPEN_JUMPS:
                raise AsmError(f"more than {MAX_OPEN_JUMPS} branches are open at once here (nested if, rep or loop "
                               "parts), more than the VM's verifier follows", it)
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
                raise AsmError("CALL underflows the stack", it)
        else:
            depth = depth - op.effect("pop", args) + op.effect("push", args)
            fdepth = fdepth - op.effect("fpop", args) + op.effect("fpush", args)
            if depth < 0 or fdepth < 0:
                raise AsmError(f"{op.name} underflows the stack", it)
        if depth > MAX_DEPTH or fdepth > MAX_DEPTH:
            raise AsmError(f"the stack would hold more than {MAX_DEPTH} scalars here, more than the VM allows", it)
        max_s, max_f = max(max_s, depth), max(max_f, fdepth)
    return max_s, max_f
