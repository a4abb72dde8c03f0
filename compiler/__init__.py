"""psc, the Protoswarm compiler: source text to VM bytecode, one module per pass.

    1 parse    (parse.py)     text -> S-expressions
    2 expand   (expand.py)    S-expressions -> core AST, names resolved
    3 inline   (inline.py)    calls replaced by bodies; recursive functions kept apart
    4 infer    (infer.py)     every expression gets its static shape
    5 simplify (simplify.py)  single-use pure lets substituted, constants folded
    6 exports  (exports.py)   which nbr sites provably send the same value, to send it once
    7 lower    (lower.py)     typed tree -> instructions, tuples flattened (fields.py: neighbourhood
                              operations; slots.py: where values live)
    8 emit     (emit.py)      instructions -> .psb bytes

pipeline.py runs them in order. The compiler loads lark and the passes only when something
compiles (compile_source, compile_file, Compiled are loaded on first use), so tools that only
read bytecode (the VM bindings, the simulator) import this package's bytecode, opcode and
error modules without it.
"""

from __future__ import annotations

from typing import Any

from .bytecode import Bytecode, BytecodeError
from .errors import CompileError, CompileErrors

_PIPELINE = ("Compiled", "compile_file", "compile_source")


def __getattr__(name: str) -> Any:
    if name in _PIPELINE:
        from . import pipeline

        return getattr(pipeline, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = ["Bytecode", "BytecodeError", "CompileError", "CompileErrors", "Compiled", "compile_file",
           "compile_source"]
