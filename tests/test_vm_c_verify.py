"""The C verifier's refusals, one crafted bad program per rule of docs/bytecode.md "Verification".

Uses the driver and helpers of test_vm_c.py (psvm_check built with sanitizers).
"""

from __future__ import annotations

import struct

import pytest
from test_vm_c import I, Runner, T, build_driver, distance_to, fid, hood, label, program, raw_program

from protoswarm.compiler.asm import Ins
from protoswarm.compiler.bytecode import FORMAT_VERSION, Bytecode, FunctionEntry, fnv1a


@pytest.fixture(scope="session")
def psvm(tmp_path_factory):
    return build_driver(tmp_path_factory.mktemp("psvm_verify") / "psvm_check", [])


@pytest.fixture
def vm(psvm, tmp_path) -> Runner:
    return Runner(psvm, tmp_path)


# ---- verification: one refusal per rule ----

def good() -> bytes:
    return distance_to()


def reseal(data: bytes | bytearray) -> bytes:
    data = bytearray(data)
    data[4:8] = struct.pack("<I", fnv1a(bytes(data[8:])))
    return bytes(data)


def test_good_program_verifies(vm):
    assert vm.verify(good()) == "ok"


def test_bad_magic(vm):
    assert vm.status(b"PQ" + good()[2:]) == "PS_ERR_MAGIC"


@pytest.mark.parametrize("version", [FORMAT_VERSION - 1, FORMAT_VERSION + 1])
def test_bad_version(vm, version):
    d = bytearray(good())
    d[2] = version  # FORMAT_VERSION - 1 had no fused instructions, so every pointwise function was numbered lower
    assert vm.status(bytes(d)) == "PS_ERR_VERSION"


def test_unknown_flags(vm):
    d = bytearray(good())
    d[3] = 0x80
    assert vm.status(bytes(d)) == "PS_ERR_HEADER"


def test_truncation_at_every_length(vm):
    d = good()
    for n in range(len(d)):
        assert vm.status(d[:n]) == "PS_ERR_TRUNCATED", n


def test_hash_mismatch(vm):
    d = bytearray(good())
    d[-1] ^= 1
    assert vm.status(bytes(d)) == "PS_ERR_HASH"
    d = bytearray(good())
    d[4] ^= 1
    assert vm.status(bytes(d)) == "PS_ERR_HASH"


def test_stray_bytes_without_debug_flag(vm):
    assert vm.status(good() + b"\0") == "PS_ERR_HEADER"
    d = bytearray(good() + b"{}")
    d[3] = 1   # with the debug flag the rest is a debug section
    assert vm.verify(bytes(d)) == "ok"


def test_header_sizes_out_of_range(vm):
    # ndomain > nexport
    assert vm.status(raw_program(bytes([T.op("ZERO").code, T.op("RET").code]), nexport=1, ndomain=2)) == "PS_ERR_HEADER"
    # more than 256 constants
    assert vm.status(raw_program(bytes([T.op("ZERO").code, T.op("RET").code]), consts=(0.0,) * 257)) == "PS_ERR_HEADER"
    # out_width above max_stack
    assert vm.status(raw_program(bytes([T.op("ZERO").code, T.op("RET").code]), max_stack=0)) == "PS_ERR_HEADER"
    # a varint of four bytes
    body = b"\x80\x80\x80\x01" + b"\x00" * 10
    assert vm.status(b"PS" + bytes([FORMAT_VERSION, 0]) + struct.pack("<I", fnv1a(body)) + body) == "PS_ERR_HEADER"


def test_function_offsets_must_ascend(vm):
    d = Bytecode(bytes([T.op("ZERO").code, T.op("RET").code, T.op("ZERO").code, T.op("RET").code]),
                 out_width=1, max_stack=1,
                 functions=(FunctionEntry(3, 0, 1, 1), FunctionEntry(2, 0, 1, 1))).to_bytes()
    assert vm.status(d) == "PS_ERR_HEADER"
    d = Bytecode(bytes([T.op("ZERO").code, T.op("RET").code]), out_width=1, max_stack=1,
                 functions=(FunctionEntry(0, 0, 1, 1),)).to_bytes()
    assert vm.status(d) == "PS_ERR_HEADER"


def test_unknown_opcode(vm):
    assert vm.verify(raw_program(bytes([len(T.opcodes), T.op("RET").code]))).startswith("PS_ERR_OPCODE 0 ")


OPERAND_CASES = {
    "const": ([I("CONST", 1), I("RET")], dict(consts=[1.0])),
    "state": ([I("GETREP", 1), I("RET")], dict(nstate=1)),
    "state width": ([I("GETREPN", 0, 2), I("POP", 1), I("RET")], dict(nstate=1)),
    "rep width 0": ([I("ZERO"), I("SETREPN", 0, 0), I("RET")], dict(nstate=1)),
    "repfresh": ([I("ZERO"), I("REPFRESH", 2, "end"), "end", I("RET")], dict(nstate=2)),
    "share state": ([I("ZERO"), I("SHARE", 1, 0), I("RET")], dict(nstate=1, nexport=1)),
    "share export": ([I("ZERO"), I("SHARE", 0, 1), I("RET")], dict(nstate=1, nexport=1)),
    "share width 0": ([I("ZERO"), I("SHAREN", 0, 0, 0), I("RET")], dict(nstate=1, nexport=1)),
    "sharen state": ([I("ZERO"), I("ZERO"), I("SHAREN", 0, 0, 2), I("POP", 1), I("RET")],
                     dict(nstate=1, nexport=2)),
    "sharen export": ([I("ZERO"), I("ZERO"), I("SHAREN", 0, 0, 2), I("POP", 1), I("RET")],
                      dict(nstate=2, nexport=1)),
    "export": ([I("ZERO"), I("ZERO"), I("EXPORT", 1), I("RET")], dict(nexport=1)),
    "export width": ([I("ZERO"), I("ZERO"), I("ZERO"), I("EXPORTN", 0, 2), I("RET")], dict(nexport=1)),
    "domain": ([I("DOMAIN", 1), I("ZERO"), I("RET")], dict(nexport=1)),
    "spawn process": ([I("SPAWN", 1, 0), I("ZERO"), I("RET")], dict(nexport=2, nstate=0, procs=[(1, 0, 2, 0, 0, 0)])),
    "prockey instance": ([I("PROCKEY", 0, 2), I("RET")], dict(nexport=4, procs=[(2, 0, 2, 0, 0, 0)])),
    "procend process": ([I("ZERO"), I("PROCEND", 1, 0), I("RET")], dict(nexport=2, procs=[(1, 0, 2, 0, 0, 0)])),
    "fbeginkey flag": ([I("FBEGINKEY", 0, 0, 1), I("FRANGE"), I("FOLD", 0), I("RET")],
                       dict(nexport=2, procs=[(1, 0, 2, 0, 0, 0)])),
    "fbeginkey instance": ([I("FBEGINKEY", 0, 1, 0), I("FRANGE"), I("FOLD", 0), I("RET")],
                           dict(nexport=3, procs=[(1, 0, 3, 1, 0, 0)])),
    "local": ([I("ZERO"), I("LOCAL", 1), I("POP", 1), I("RET")], {}),
    "localn": ([I("ZERO"), I("LOCALN", 0, 2), I("POP", 2), I("RET")], {}),
    "splat 0": ([I("ZERO"), I("ZERO"), I("SPLAT", 0), I("RET")], {}),
    "vun binary": ([I("ZERO"), I("VUN", fid("ADD"), 1), I("RET")], {}),
    "vbin unary": ([I("ZERO"), I("ZERO"), I("VBIN", fid("NEG"), 1), I("RET")], {}),
    "vbin unknown": ([I("ZERO"), I("ZERO"), I("VBIN", len(T.functions), 1), I("RET")], {}),
    "call": ([I("CALL", 0), I("RET")], {}),
    "probe": ([I("ZERO"), I("PROBE", 1, 1), I("RET")], dict(nprobe=1)),
    "fbeginif": ([I("FBEGINIF", 1), I("FRANGE"), I("FOLD", 0), I("RET")], dict(nexport=1, ndomain=1)),
    "fnbr": ([I("FBEGIN"), I("FNBR", 1), I("FOLD", 0), I("RET")], dict(nexport=1)),
    "fscalar": ([I("FBEGIN"), I("FSCALAR", 0), I("FOLD", 0), I("RET")], {}),
    "flocal": ([I("FBEGIN"), I("FRANGE"), I("FLOCAL", 1), I("FBIN", fid("ADD")), I("FOLD", 0), I("RET")], {}),
    "fun binary": ([I("FBEGIN"), I("FRANGE"), I("FUN", fid("MAX")), I("FOLD", 0), I("RET")], {}),
    "fbin unary": ([I("FBEGIN"), I("FRANGE"), I("FRANGE"), I("FBIN", fid("SQRT")), I("FOLD", 0), I("RET")], {}),
    "fold kind": ([I("FBEGIN"), I("FRANGE"), I("FOLD", len(T.hoods)), I("RET")], {}),
    "foldkey kind": ([I("FBEGIN"), I("FRANGE"), I("FRANGE"), I("FOLDKEY", hood("SUM"), 1, 1), I("RET")], {}),
    "foldn 0": ([I("FBEGIN"), I("FOLDN", 0, 0), I("ZERO"), I("RET")], {}),
}


def _with_labels(items):
    labels = {x: label(x) for x in items if isinstance(x, str)}
    return [labels[x] if isinstance(x, str) else
            (Ins(x.op, tuple(labels.get(a, a) if isinstance(a, str) else a for a in x.args))) for x in items]


@pytest.mark.parametrize("case", sorted(OPERAND_CASES))
def test_operand_out_of_range(vm, case):
    items, kw = OPERAND_CASES[case]
    assert vm.status(program(_with_labels(items), max_stack=8, max_fstack=4, **kw)) == "PS_ERR_OPERAND"


@pytest.mark.parametrize("entry,nexport,nstate", [
    ((0, 0, 2, 0, 0, 0), 2, 0),      # no instances
    ((2, 0, 2, 0, 0, 0), 3, 0),      # two blocks of two do not fit three slots
    ((1, 0, 2, 1, 0, 0), 2, 0),      # a flag but no room for it after the key and status
    ((1, 0, 2, 0, 0, 2), 2, 1),      # state slots beyond the program's
])
def test_process_table_out_of_range(vm, entry, nexport, nstate):
    d = program([I("ZERO"), I("RET")], nexport=nexport, nstate=nstate, procs=[entry])
    assert vm.status(d) == "PS_ERR_OPERAND"


def test_process_table_after_domains(vm):
    d = program([I("ZERO"), I("RET")], nexport=3, ndomain=1, procs=[(1, 0, 2, 0, 0, 0)])
    assert vm.status(d) == "PS_ERR_OPERAND"
    assert vm.status(program([I("ZERO"), I("RET")], nexport=3, ndomain=1, procs=[(1, 1, 2, 0, 0, 0)])) == "ok"


def test_jumps(vm):
    jmp, jz, const, ret, zero = (T.op(n).code for n in ("JMP", "JZ", "CONST", "RET", "ZERO"))
    # "backward": an offset of -2 as u16 leaves the function
    assert vm.status(raw_program(bytes([zero, jmp, 0xFE, 0xFF, ret]))) == "PS_ERR_JUMP"
    # into the middle of CONST's operand
    assert vm.verify(raw_program(bytes([zero, jz, 1, 0, const, 0, ret]), consts=(1.0,))).startswith("PS_ERR_JUMP 5 ")
    # to the very end of the function
    assert vm.status(raw_program(bytes([zero, jmp, 1, 0, ret]))) == "PS_ERR_JUMP"
    # from main into a function
    d = Bytecode(bytes([zero, jmp, 1, 0, ret, zero, ret]), out_width=1, max_stack=1,
                 functions=(FunctionEntry(5, 0, 1, 1),)).to_bytes()
    assert vm.status(d) == "PS_ERR_JUMP"


def test_too_many_open_jump_targets(vm):
    def prog(n):
        ls = [label() for _ in range(n)]
        items = [i for L in ls for i in (I("ONE"), I("JZ", L))]
        for L in reversed(ls):
            items += [L, I("ZERO"), I("POP", 1)]
        return program(items + [I("ZERO"), I("RET")])
    assert vm.verify(prog(64)) == "ok"
    out = vm.verify(prog(65))
    assert out.startswith("PS_ERR_JUMP") and "PS_VERIFY_MAX_PENDING" in out


def test_stack_underflow(vm):
    assert vm.status(program([I("ZERO"), I("ADD"), I("RET")], max_stack=2)) == "PS_ERR_STACK"
    assert vm.status(program([I("FBEGIN"), I("FBIN", fid("ADD")), I("FOLD", 0), I("RET")], max_stack=2,
                             max_fstack=2)) == "PS_ERR_STACK"


def test_depth_mismatch_where_paths_meet(vm):
    L = label()
    assert vm.status(program([I("ONE"), I("JZ", L), I("ONE"), L, I("ZERO"), I("RET")], max_stack=3)) == "PS_ERR_STACK"


def test_exceeding_max_stack(vm):
    assert vm.status(program([I("ZERO"), I("ZERO"), I("ADD"), I("RET")], max_stack=1)) == "PS_ERR_STACK"
    assert vm.status(program([I("FBEGIN"), I("FRANGE"), I("FRANGE"), I("FBIN", 22), I("FOLD", 0), I("RET")],
                             max_fstack=1)) == "PS_ERR_STACK"
    f = (0, 1, [I("ZERO"), I("ZERO"), I("ADD"), I("RET")])
    d = program([I("CALL", 0), I("RET")], functions=[f], max_depth=1)
    assert vm.verify(d) == "ok"
    bc = Bytecode.from_bytes(d)
    bad = Bytecode(bc.code, out_width=1, max_stack=1, functions=(FunctionEntry(bc.functions[0].offset, 0, 1, 1),),
                   max_depth=1).to_bytes()
    assert vm.status(bad) == "PS_ERR_STACK"


def test_field_op_outside_a_section(vm):
    assert vm.status(program([I("FRANGE"), I("ZERO"), I("RET")], max_fstack=1)) == "PS_ERR_FIELD"
    assert vm.status(program([I("FOLD", 0), I("RET")], max_fstack=1)) == "PS_ERR_FIELD"


def test_jumps_calls_returns_inside_a_section(vm):
    L = label()
    assert vm.status(program([I("FBEGIN"), I("JMP", L), L, I("FRANGE"), I("FOLD", 0), I("RET")])) == "PS_ERR_FIELD"
    assert vm.status(program([I("ZERO"), I("FBEGIN"), I("RET")])) == "PS_ERR_FIELD"
    assert vm.status(program([I("FBEGIN"), I("FBEGIN"), I("FRANGE"), I("FOLD", 0), I("RET")])) == "PS_ERR_FIELD"
    f = (0, 1, [I("ZERO"), I("RET")])
    assert vm.status(program([I("FBEGIN"), I("CALL", 0), I("FRANGE"), I("FOLD", 0), I("SLIDE", 1, 1), I("RET")],
                             functions=[f], max_depth=1, max_stack=4)) == "PS_ERR_FIELD"
    # a jump from outside into the middle of a section
    L = label()
    assert vm.status(program([I("ONE"), I("JZ", L), I("FBEGIN"), L, I("FRANGE"), I("FOLD", 0), I("RET")],
                             max_stack=2, max_fstack=1)) == "PS_ERR_FIELD"


def test_fold_width_must_match_the_field_depth(vm):
    assert vm.status(program([I("FBEGIN"), I("FRANGE"), I("FRANGE"), I("FOLD", 0), I("RET")],
                             max_fstack=2, max_stack=2)) == "PS_ERR_STACK"
    assert vm.status(program([I("FBEGIN"), I("FRANGE"), I("FOLDN", 0, 2), I("SLIDE", 1, 1), I("RET")],
                             max_fstack=2, max_stack=2)) == "PS_ERR_STACK"


def test_ret_with_wrong_depth(vm):
    assert vm.status(program([I("ZERO"), I("ZERO"), I("RET")], max_stack=2)) == "PS_ERR_STACK"
    assert vm.status(program([I("RET")], max_stack=2)) == "PS_ERR_STACK"
    f = (1, 1, [I("LOCAL", 0), I("RET")])
    assert vm.status(program([I("ZERO"), I("CALL", 0), I("RET")], functions=[f], max_depth=1)) == "PS_ERR_STACK"


def test_running_off_the_end(vm):
    assert vm.status(program([I("ZERO")], max_stack=1)) == "PS_ERR_END"
    assert vm.status(raw_program(b"")) == "PS_ERR_END"
    assert vm.status(raw_program(bytes([T.op("CONST").code]), consts=(1.0,))) == "PS_ERR_END"
    f = (0, 1, [I("ZERO")])
    assert vm.status(program([I("CALL", 0), I("RET")], functions=[f], max_depth=1)) == "PS_ERR_END"


def test_unreachable_code_is_refused(vm):
    assert vm.status(program([I("ZERO"), I("RET"), I("ZERO"), I("RET")], max_stack=1)) == "PS_ERR_STACK"


def test_error_offsets_are_code_pcs(vm):
    out = vm.verify(program([I("ZERO"), I("ZERO"), I("CONST", 3), I("RET")], consts=[1.0], max_stack=3))
    assert out.startswith("PS_ERR_OPERAND 2 ")
