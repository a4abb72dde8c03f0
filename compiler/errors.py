"""Compile errors: one type with a source span, and their rendering in the style of gcc/clang."""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True)
class Span:
    file: str
    line: int
    col: int
    end_line: int
    end_col: int  # exclusive, on end_line

    def __str__(self) -> str:
        return f"{self.file}:{self.line}:{self.col}"


@dataclass
class CompileError(Exception):
    span: Span | None
    message: str
    notes: list[tuple[Span | None, str]] = field(default_factory=list)

    def __str__(self) -> str:
        where = f"{self.span}: " if self.span else ""
        return f"{where}error: {self.message}"


class CompileErrors(Exception):
    """All the errors of one compilation, in source order."""

    def __init__(self, errors: list[CompileError], sources: dict[str, str]):
        super().__init__(f"{len(errors)} error(s)")
        self.errors = sorted(errors, key=lambda e: (e.span.file, e.span.line, e.span.col) if e.span else ("", 0, 0))
        self.sources = sources

    def format(self) -> str:
        return "\n".join(render(e, self.sources) for e in self.errors)

    def __str__(self) -> str:
        return self.format()


def _excerpt(span: Span, sources: dict[str, str]) -> list[str]:
    text = sources.get(span.file)
    if text is None:
        return []
    lines = text.splitlines()
    if not 1 <= span.line <= len(lines):
        return []
    src = lines[span.line - 1].expandtabs(1)
    width = (span.end_col - span.col) if span.end_line == span.line else len(src) - span.col + 1
    caret = " " * (span.col - 1) + "^" + "~" * max(0, width - 1)
    return [f"  {src}", f"  {caret}"]


def render(err: CompileError, sources: dict[str, str]) -> str:
    out = [str(err)]
    if err.span:
        out += _excerpt(err.span, sources)
    for span, note in err.notes:
        out.append(f"{span}: note: {note}" if span else f"note: {note}")
        if span:
            out += _excerpt(span, sources)
    return "\n".join(out)


class Diagnostics:
    """Collects errors so a pass can keep going past the first one. The same message at the
    same place is kept once (a pass may meet one expression twice, e.g. a recursive function's
    body, typed per instance)."""

    def __init__(self) -> None:
        self.errors: list[CompileError] = []

    def error(self, span: Span | None, message: str, notes: list[tuple[Span | None, str]] | None = None) -> None:
        self.add(CompileError(span, message, notes or []))

    def add(self, err: CompileError) -> None:
        if not any(e.span == err.span and e.message == err.message for e in self.errors):
            self.errors.append(err)

    def __bool__(self) -> bool:
        return bool(self.errors)
