"""The opcode table is one file read by two languages: check that C and Python read it alike.

Every opcode is encoded by the Python assembler and decoded by the C disassembler (ps_disasm,
the tracer's formatter); both must print the same line, so numbering, names and operand
encodings agree."""

from __future__ import annotations

import pytest

from protoswarm.compiler.asm import Ins, Label, assemble
from protoswarm.compiler.disasm import decode, format_instruction
from protoswarm.compiler.opcodes import table
from protoswarm.native import ffi, lib


def _operands(kinds: str) -> tuple:
    t = table()
    vals = []
    for i, k in enumerate(kinds):
        vals.append({"b": 3 + i, "c": -5, "f": len(t.functions) - 1, "k": len(t.hoods) - 1}.get(k))
    return tuple(vals)


def _c_disasm(code: bytes, pc: int) -> tuple[str, int]:
    buf = ffi.new("uint8_t[]", code)
    prog = ffi.new("ps_program *")
    prog.code = buf
    prog.code_len = len(code)
    out = ffi.new("char[]", 128)
    nxt = lib.ps_disasm(prog, pc, out, 128)
    return ffi.string(out).decode(), int(nxt)


@pytest.mark.parametrize("op", table().opcodes, ids=lambda o: o.name)
def test_c_and_python_print_every_opcode_alike(op):
    end = Label("end", 0)
    args = tuple(end if k == "j" else v for k, v in zip(op.operands, _operands(op.operands)))
    code, _ = assemble([Ins(op.name, args), Ins("RET"), end, Ins("RET")])
    py = format_instruction(decode(code, 0))
    c, nxt = _c_disasm(code, 0)
    assert c == py
    assert nxt == op.size


def test_unknown_opcode_is_not_disassembled():
    c_text, nxt = _c_disasm(bytes([len(table().opcodes)]), 0)
    assert nxt == 0


def test_numbering_follows_the_file():
    t = table()
    assert [o.code for o in t.opcodes] == list(range(len(t.opcodes)))
    assert len({o.name for o in t.opcodes}) == len(t.opcodes)
    fn_ops = [o for o in t.opcodes if o.name in {f.name for f in t.functions}]
    assert [o.name for o in fn_ops] == [f.name for f in t.functions]  # FN entries keep file order
    assert t.hood("MIN").kind == 0
