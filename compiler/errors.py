"""Compile errors: one type with a source span, and their rendering in the style of gcc/clang."""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import ClassVar

LIBRARY = "<library>"  # the file name of library.proto's code


@dataclass(frozen=True)
class Span:
    file: str
    line: int
    col: int
    end_line: int
    end_col: int  # exclusive, on end_line
    # for library code inlined into a program: the user's call that led there, and what it called
    via: tuple[Span, str] | None = None

    def __str__(self) -> str:
        return f"{self.file}:{self.line}:{self.col}"


@dataclass
class CompileError(Exception):
    span: Span | None
    message: str
    notes: list[tuple[Span | None, str]] = field(default_factory=list)
    severity: ClassVar[str] = "error"

    def __str__(self) -> str:
        where = f"{self.span}: " if self.span else ""
        return f"{where}{self.severity}: {self.message}"


class CompileWarning(CompileError):
    """What compiles but is likely not what was meant (a def that replaces a library function):
    `psc` prints it in the errors' form and goes on, exit status 0; the language server shows it
    as a warning. Collected by Diagnostics.warn, carried by Compiled.warnings and
    CompileErrors.warnings."""

    severity = "warning"


class OverLimit(CompileError):
    """A tree beyond a limit of limits.py (too deep, too large): the pass that meets it stops there."""


class CompileErrors(Exception):
    """All the errors of one compilation, in source order."""

    def __init__(self, errors: list[CompileError], sources: dict[str, str],
                 warnings: list[CompileWarning] | None = None):
        super().__init__(f"{len(errors)} error(s)")
        self.errors = in_order(errors)
        self.warnings = in_order(warnings or [])  # those found before the errors stopped the compilation
        self.sources = sources

    def format(self) -> str:
        return render_all(self.errors, self.sources)

    def __str__(self) -> str:
        return self.format()


MAX_SHOWN = 100  # errors listed in full; the rest are counted


def in_order(errors: list) -> list:
    return sorted(errors, key=lambda e: (e.span.file, e.span.line, e.span.col) if e.span else ("", 0, 0))


def render_all(errors: list[CompileError], sources: dict[str, str]) -> str:
    """Errors (or warnings) in source order, each with its excerpt, at most MAX_SHOWN of them."""
    lines: dict[str, list[str]] = {}
    shown = [render(e, sources, lines) for e in errors[:MAX_SHOWN]]
    if len(errors) > MAX_SHOWN:
        shown.append(f"({len(errors) - MAX_SHOWN} more {errors[0].severity}s not shown)")
    return "\n".join(shown)
EXCERPT = 100  # characters of a long source line shown around the place


def _excerpt(span: Span, sources: dict[str, str], cache: dict[str, list[str]]) -> list[str]:
    if span.file not in cache:
        text = sources.get(span.file)
        cache[span.file] = [] if text is None else text.split("\n")  # lines as the parser counts them
    lines = cache[span.file]
    if not 1 <= span.line <= len(lines):
        return []
    src = lines[span.line - 1].removesuffix("\r").expandtabs(1)
    col = span.col
    width = (span.end_col - span.col) if span.end_line == span.line else len(src) - span.col + 1
    if len(src) > EXCERPT:  # a window around the place, not a line of megabytes
        start = max(0, min(col - 1 - EXCERPT // 4, len(src) - EXCERPT))
        src = ("..." if start else "") + src[start:start + EXCERPT] + ("..." if start + EXCERPT < len(src) else "")
        col = col - start + (3 if start else 0)
        width = min(width, EXCERPT - (col - 1) + (3 if start else 0))
    caret = " " * (col - 1) + "^" + "~" * max(0, width - 1)
    return [f"  {src}", f"  {caret}"]


def render(err: CompileError, sources: dict[str, str], cache: dict[str, list[str]] | None = None) -> str:
    cache = {} if cache is None else cache
    out = [str(err)]
    if err.span:
        out += _excerpt(err.span, sources, cache)
    for span, note in err.notes:
        out.append(f"{span}: note: {note}" if span else f"note: {note}")
        if span:
            out += _excerpt(span, sources, cache)
    return "\n".join(out)


class Diagnostics:
    """Collects errors so a pass can keep going past the first one. The same message at the
    same place is kept once (a pass may meet one expression twice, e.g. a recursive function's
    body, typed per instance)."""

    def __init__(self) -> None:
        self.errors: list[CompileError] = []
        self.warnings: list[CompileWarning] = []
        self._seen: set[tuple[Span | None, str]] = set()

    def warn(self, span: Span | None, message: str, notes: list[tuple[Span | None, str]] | None = None) -> None:
        """A warning never stops a compilation: `if diag:` is about errors only."""
        if (span, message) not in self._seen:
            self._seen.add((span, message))
            self.warnings.append(CompileWarning(span, message, notes or []))

    def error(self, span: Span | None, message: str, notes: list[tuple[Span | None, str]] | None = None) -> None:
        self.add(CompileError(span, message, notes or []))

    def add(self, err: CompileError) -> None:
        if err.span is not None and err.span.via is not None:  # reported where the user's code led into the library
            call, name = err.span.via
            err = CompileError(call, err.message,
                               [(replace(err.span, via=None), f"in library function '{name}', which this calls"),
                                *err.notes])
        if (err.span, err.message) not in self._seen:
            self._seen.add((err.span, err.message))
            self.errors.append(err)

    def __bool__(self) -> bool:
        return bool(self.errors)
