"""Harness: the .psb reader (compiler/bytecode.py) and the disassembler (compiler/disasm.py), as
`psc disasm` uses them: Bytecode.from_bytes, the VM's verifier (protoswarm.native.Program),
then listing() of what both accept. Expected: a listing, or a BytecodeError.

And the reader and the VM must agree: a body the VM accepts (its debug section cut off, which
the VM does not read) the reader reads, with the same code, sizes and hash."""

from __future__ import annotations

from expected import Crash

from protoswarm.compiler.bytecode import FLAG_DEBUG, Bytecode, BytecodeError
from protoswarm.compiler.disasm import listing
from protoswarm.native import Program


def one_input(data: bytes) -> None:
    try:
        prog = Program(data)
    except BytecodeError:
        prog = None
    if prog is not None:
        body = data[:3] + bytes([data[3] & ~FLAG_DEBUG]) + data[4:len(data) - prog.c.debug_len]
        try:
            bc = Bytecode.from_bytes(body)
        except BytecodeError as e:
            raise Crash(f"the reader refuses a body the VM runs: {e}") from None
        same = (bc.code == prog.code and bc.hash == prog.hash and len(bc.consts) == prog.nconst
                and len(bc.functions) == prog.nfunc and bc.nexport == prog.nexport
                and bc.out_width == prog.out_width and bc.max_stack == prog.max_stack)
        if not same:
            raise Crash("the reader and the VM read different programs from the same bytes")
        listing(bc)
    bc = Bytecode.from_bytes(data)
    if prog is not None:
        listing(bc)
