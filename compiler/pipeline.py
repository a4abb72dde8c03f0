"""The passes in order, from source text to bytecode (the list is in __init__.py and
docs/architecture.md). Each pass reports every error it finds to one Diagnostics; the next runs
only if there were none, so one compilation reports all the errors of the first pass that has
any, as CompileErrors."""

from __future__ import annotations

import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from pathlib import Path

from .bytecode import Bytecode
from .emit import emit_program
from .errors import LIBRARY, CompileError, CompileErrors, CompileWarning, Diagnostics, Span, render_all
from .expand import expand_program
from .expand import library as expand_library
from .exports import share_exports
from .infer import infer_program
from .inline import inline_program
from .limits import FRAMES_PER_LEVEL, MAX_CALL_DEPTH, MAX_DEPTH, MAX_DEPTH_DEFAULT
from .lower import lower_program
from .parse import parse
from .simplify import simplify
from .walk import check_depth


@dataclass(frozen=True)
class Compiled:
    bytecode: Bytecode
    source: str
    file: str
    warnings: tuple[CompileWarning, ...] = field(default=())

    def to_bytes(self, strip: bool = False) -> bytes:
        return (self.bytecode.stripped() if strip else self.bytecode).to_bytes()

    def format_warnings(self) -> str:
        """The warnings as `file:line:col: warning: ...` with excerpts, as errors are shown; '' if none."""
        return render_all(list(self.warnings), {self.file: self.source, LIBRARY: expand_library()[1]})


_room = threading.Lock()
_room_users: list[int] = []  # the limit before the first compilation that is still running raised it


@contextmanager
def recursion_room() -> Iterator[None]:
    """Python's recursion limit raised, while the passes run, to what a tree of limits.MAX_DEPTH
    needs (and put back when the last compilation running ends): the passes recurse, and every
    tree they meet is checked first."""
    here, frame = 0, sys._getframe()
    while frame is not None:
        here, frame = here + 1, frame.f_back
    with _room:
        _room_users.append(sys.getrecursionlimit())
        sys.setrecursionlimit(max(sys.getrecursionlimit(), here + MAX_DEPTH * FRAMES_PER_LEVEL + 200))
    try:
        yield
    finally:
        with _room:
            old = _room_users.pop()
            if not _room_users:
                sys.setrecursionlimit(old)


def compile_source(text: str, file: str = "<string>", *, max_depth: int = MAX_DEPTH_DEFAULT) -> Compiled:
    """Compile Protoswarm source. Raises CompileErrors (every error found, with positions)."""
    if not (isinstance(max_depth, int) and 0 <= max_depth <= MAX_CALL_DEPTH):
        raise ValueError(f"max_depth must be an integer from 0 to {MAX_CALL_DEPTH}, not {max_depth!r}")
    text = text.removeprefix("\ufeff")  # a byte order mark is no part of the program
    with recursion_room():
        return _compile(text, file, max_depth)


def _compile(text: str, file: str, max_depth: int) -> Compiled:
    sources = {file: text, LIBRARY: expand_library()[1]}
    diag = Diagnostics()

    def checked(result):
        if diag or result is None:
            somewhere = Span(file, 1, 1, 1, 2)  # an error about the whole program is the file's
            raise CompileErrors([e if e.span else replace(e, span=somewhere) for e in diag.errors], sources,
                                diag.warnings)
        return result

    def shallow(roots: list) -> None:  # what the next pass recurses on is never too deep for it
        checked(check_depth(roots, diag) or None)

    forms = checked(parse(text, file, diag))
    expanded = checked(expand_program(forms, diag, file))
    shallow([expanded.main, *(d.lam for d in expanded.defs.values() if d.origin == "user")])
    inlined = checked(inline_program(expanded, diag))
    shallow([inlined.main, *(f.body for f in inlined.functions.values())])
    typed = checked(infer_program(inlined, diag))
    shallow([typed.main, *(inst.body for inst in typed.instances)])
    typed.main = simplify(typed.main)
    for inst in typed.instances:
        inst.body = simplify(inst.body)  # type: ignore[arg-type]
    shallow([typed.main, *(inst.body for inst in typed.instances)])
    lowered = checked(lower_program(typed, share_exports(typed.main), diag))
    return Compiled(checked(emit_program(lowered, file, diag, max_depth)), text, file, tuple(diag.warnings))


def decode_source(data: bytes, file: str) -> str:
    """Source bytes as text: UTF-8 (a byte order mark is skipped later). Anything else is a
    CompileErrors at the first byte that is not UTF-8."""
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as e:
        line = data.count(b"\n", 0, e.start) + 1
        col = len(data[data.rfind(b"\n", 0, e.start) + 1:e.start].decode("utf-8", "replace")) + 1
        err = CompileError(Span(file, line, col, line, col + 1), f"the file is not UTF-8 text: byte "
                           f"0x{data[e.start]:02x} cannot start or continue a character here")
        raise CompileErrors([err], {}) from None


def compile_file(path: str | Path, **kw) -> Compiled:
    p = Path(path)
    try:
        data = p.read_bytes()
    except OSError as e:
        raise CompileErrors([CompileError(None, f"cannot read {p}: {e.strerror}")], {}) from None
    return compile_source(decode_source(data, str(path)), str(path), **kw)
