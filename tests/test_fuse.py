"""The fused instructions: opcodes.def's FUSE entries, compiler/fuse.py's pass, their assembly and
disassembly. (tests/test_vm_c.py runs them against their parts in the C VM, at every budget.)"""

from __future__ import annotations

from functools import cache
from pathlib import Path

import pytest

from protoswarm.compiler import CompileErrors, compile_file
from protoswarm.compiler.asm import Ins, Label, assemble, read_listing, stack_depths
from protoswarm.compiler.bytecode import Bytecode
from protoswarm.compiler.disasm import format_instruction, instructions, listing
from protoswarm.compiler.fuse import fuse
from protoswarm.compiler.opcodes import parse, table

ROOT = Path(__file__).resolve().parent.parent
T = table()


def defuse(code: bytes) -> bytes:
    """Each fused instruction written as its parts (fuse's one-byte rewrite undone)."""
    out = bytearray(code)
    for d in instructions(code):
        out[d.pc] = T.first(code[d.pc]).code
    return bytes(out)


@cache
def programs() -> list[Bytecode]:
    out = []
    for src in sorted((ROOT / "tests" / "golden").glob("*.proto")) + sorted((ROOT / "examples").glob("*.proto")):
        try:
            out.append(compile_file(src).bytecode)
        except CompileErrors:
            continue
    return out


@pytest.mark.parametrize("op", T.fused, ids=lambda o: o.name)
def test_a_fused_instruction_is_its_parts_bytes_but_the_first(op):
    args = tuple(7 + i for i in range(len(op.operands)))
    fused, _ = assemble([Ins(op.name, args)])
    parts, _ = assemble([Ins(name, a) for name, a in T.expand(op, args)])
    assert len(fused) == op.size == len(parts)
    assert fused[0] == op.code and parts[0] == T.op(op.parts[0].op).code and fused[1:] == parts[1:]
    assert fuse(parts) == fused and defuse(fused) == parts


def test_the_compiler_fuses_the_golden_programs_without_moving_a_byte():
    used = set()
    for bc in programs():
        plain = defuse(bc.code)
        assert fuse(plain, tuple(f.offset for f in bc.functions)) == bc.code
        assert not any(d.op.parts for d in instructions(plain))
        diff = [i for i, (a, b) in enumerate(zip(plain, bc.code)) if a != b]
        assert all(T.opcodes[bc.code[i]].parts for i in diff)   # only first bytes changed, to fused opcodes
        used |= {d.op.name for d in instructions(bc.code) if d.op.parts}
    assert used >= {"GRADMIN", "MUXSETREP", "MUXSHARE", "FBEGINNBR", "FKEYNBR", "FADDMIN", "FADDMAX",
                    "FSLIDEFOLDN", "FSLIDEFOLDKEY"}


def test_a_run_with_a_jump_target_or_function_start_inside_is_not_fused():
    skip = Label("skip", 0)
    items = [Ins("ZERO"), Ins("ONE"), Ins("JZ", (skip,)), Ins("ZERO"), Ins("ZERO"), Ins("MUX"), skip,
             Ins("SETREP", (0,)), Ins("RET")]
    code, _ = assemble(items)
    assert fuse(code) == code   # the jump lands on SETREP
    items.remove(skip)
    items[2] = Ins("POP", (1,))
    code, _ = assemble(items)
    assert [d.op.name for d in instructions(fuse(code))][-2:] == ["MUXSETREP", "RET"]
    assert fuse(code, (code.index(T.op("SETREP").code),)) == code   # a function starting there


def test_listing_reads_back_and_depths_count_the_parts():
    for bc in programs()[::4]:
        items = read_listing(listing(bc))
        code, _ = assemble(items)
        assert code == bc.code
    # the field stack inside GRADMIN reaches 2, though it is 0 before and after
    assert stack_depths([Ins("GRADMIN", (0,)), Ins("RET")]) == (1, 2)
    assert format_instruction(next(instructions(assemble([Ins("FSLIDEFOLDKEY", (2, 5, 0, 2, 5))])[0]))) == \
        "FSLIDEFOLDKEY 2 5 min-hood 2 5"


def test_the_table_refuses_a_fused_instruction_it_cannot_encode():
    head = 'OP(RET, "", -1, -1, 0, 0, "r")\nOP(JMP, "j", 0, 0, 0, 0, "j")\nOP(POP, "b", A, 0, 0, 0, "p")\n'
    for bad in ('FUSE(X, O0(RET) O1(POP, ANY), "m")',      # a return as a part
                'FUSE(X, O1(JMP, ANY) O1(POP, 1), "m")',    # a jump
                'FUSE(X, O1(POP, 255) O1(POP, 1), "m")',    # 255 is the C template's ANY
                'FUSE(X, O2(POP, 1, 2), "m")',              # the wrong number of operands
                'FUSE(X, O1(NOPE, 1), "m")'):               # no such instruction above it
        with pytest.raises(ValueError):
            parse(head + bad + "\n")
    t = parse(head + 'FUSE(X, O1(POP, ANY) O1(POP, 3), "m")\n')
    assert t.op("X").template == (None, t.op("POP").code, 3) and t.op("X").operands == "b"


def test_what_a_program_reads_is_found_inside_its_fused_instructions():
    """The simulator measures only the neighbour columns a program reads (sim/binding.py's uses): the
    FRANGE inside GRADMIN counts, or a moving world would hand the gradient no ranges."""
    from protoswarm.compiler import compile_source
    from protoswarm.native import Program, lib
    from protoswarm.sim.binding import uses

    data = compile_source("(paper-distance-to (= (id) 0))").to_bytes()
    assert "GRADMIN" in listing(Bytecode.from_bytes(data))
    assert uses(Program(data)) == lib.PS_USES_RANGE
