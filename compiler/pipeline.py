"""The passes in order, from source text to bytecode (the list is in __init__.py and
docs/architecture.md). Each pass reports every error it finds to one Diagnostics; the next runs
only if there were none, so one compilation reports all the errors of the first pass that has
any, as CompileErrors."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from .bytecode import Bytecode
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

    def checked(result):
        if diag or result is None:
            raise CompileErrors(diag.errors, sources)
        return result

    forms = checked(parse(text, file, diag))
    expanded = checked(expand_program(forms, diag, file))
    inlined = checked(inline_program(expanded, diag))
    typed = checked(infer_program(inlined, diag))
    typed.main = simplify(typed.main)
    for inst in typed.instances:
        inst.body = simplify(inst.body)  # type: ignore[arg-type]
    lowered = checked(lower_program(typed, diag))
    return Compiled(checked(emit_program(lowered, file, diag, max_depth)), text, file)


def compile_file(path: str | Path, **kw) -> Compiled:
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise CompileErrors([CompileError(None, f"cannot read {p}: {e}")], {}) from None
    return compile_source(text, str(path), **kw)
