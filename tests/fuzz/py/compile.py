"""Harness: the parser and the compiler. Bytes as UTF-8 source text (psc refuses other bytes
before compiling, with a PscError) -> compile_source. Expected: a program or CompileErrors.
A program that compiles must pass the VM's verifier and list in the disassembler."""

from __future__ import annotations

from expected import Crash

from protoswarm.compiler import pipeline
from protoswarm.compiler.bytecode import BytecodeError
from protoswarm.compiler.disasm import listing
from protoswarm.native import Program


def one_input(data: bytes) -> None:
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        return
    compiled = pipeline.compile_source(text, "fuzz.proto")
    data = compiled.to_bytes()
    try:
        Program(data)
    except BytecodeError as e:
        raise Crash(f"the compiler wrote a program the VM refuses: {e}") from None
    listing(compiled.bytecode)
