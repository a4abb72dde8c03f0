"""psc, the Protoswarm compiler: source text to VM bytecode, one module per pass.

    parse   (parse.py)   text -> S-expressions
    expand  (expand.py)  S-expressions -> core AST, names resolved
    inline  (inline.py)  calls replaced by bodies; recursive functions kept apart
    infer   (infer.py)   every expression gets its static shape
    simplify (simplify.py) single-use pure lets substituted
    lower   (lower.py)   typed tree -> instructions, tuples flattened
    emit    (emit.py)    instructions -> .psb bytes
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from .bytecode import Bytecode, BytecodeError
from .emit import MAX_DEPTH_DEFAULT, emit_program
from .errors import CompileError, CompileErrors, Diagnostics
from .expand import expand_program
from .expand import library as expand_library
from .infer import infer_program
from .inline import inline_program
from .lower import lower_program
from .parse import parse
from .simplify import simplify


@dataclass(frozen=True)
class Compiled:
    bytecode: Bytecode
    source: str
    file: str

    def to_bytes(self, strip: bool = False) -> bytes:
        return (self.bytecode.stripped() if strip else self.bytecode).to_bytes()


def compile_source(text: str, file: str = "<string>", *, max_depth: int = MAX_DEPTH_DEFAULT) -> Compiled:
    """Compile Protoswarm source. Raises CompileErrors (every error found, with positions)."""
    sources = {file: text, "<library>": expand_library()[1]}
    diag = Diagnostics()
    try:
        forms = parse(text, file)
        expanded = expand_program(forms, diag, file)
        if diag or expanded is None:
            raise CompileErrors(diag.errors, sources)
        inlined = inline_program(expanded, diag)
        if diag:
            raise CompileErrors(diag.errors, sources)
        typed = infer_program(inlined, diag)
        if diag or typed is None:
            raise CompileErrors(diag.errors, sources)
        typed.main = simplify(typed.main)
        for inst in typed.instances:
            inst.body = simplify(inst.body)  # type: ignore[arg-type]
        code = emit_program(lower_program(typed), file, max_depth)
    except CompileError as e:
        raise CompileErrors([e], sources) from None
    return Compiled(code, text, file)


def compile_file(path: str | Path, **kw) -> Compiled:
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise CompileErrors([CompileError(None, f"cannot read {p}: {e}")], {}) from None
    return compile_source(text, str(path), **kw)


__all__ = ["Bytecode", "BytecodeError", "CompileError", "CompileErrors", "Compiled", "compile_file",
           "compile_source"]
