"""Pass 1, parse: source text to S-expressions (lark grammar in protoswarm.lark), with spans.

A syntax error (unbalanced parentheses, a stray character) ends the pass; a bad literal is
reported and read as 0, so that every bad literal of the file is reported."""

from __future__ import annotations

import math
import re
import struct
from dataclasses import dataclass
from functools import cache
from importlib import resources

import lark

from .errors import CompileError, Diagnostics, Span
from .limits import MAX_DEPTH


@dataclass(frozen=True)
class Atom:
    """A number, boolean or name."""

    value: float | str  # float for numbers and booleans, str for names
    span: Span
    text: str

    @property
    def is_name(self) -> bool:
        return isinstance(self.value, str)


@dataclass(frozen=True)
class Quoted:
    name: str
    span: Span


@dataclass(frozen=True)
class SList:
    items: tuple[SExpr, ...]
    span: Span

    def head_name(self) -> str | None:
        if self.items and isinstance(self.items[0], Atom) and self.items[0].is_name:
            return self.items[0].value  # type: ignore[return-value]
        return None


SExpr = Atom | Quoted | SList

_NUMBER = re.compile(r"[+-]?(\d+(\.\d*)?|\.\d+)([eE][+-]?\d+)?$")
_NUMBERISH = re.compile(r"[+-]?\.?\d[\d.eE+-]*$")  # looks like a number but may not be one


@cache
def _parser() -> lark.Lark:
    grammar = (resources.files(__package__) / "protoswarm.lark").read_text(encoding="utf-8")
    return lark.Lark(grammar, parser="lalr", propagate_positions=True, maybe_placeholders=False)


def _tok_span(file: str, tok: lark.Token) -> Span:
    return Span(file, tok.line, tok.column, tok.end_line or tok.line, tok.end_column or tok.column + 1)


def _atom(file: str, tok: lark.Token, diag: Diagnostics) -> Atom:
    text = str(tok)
    span = _tok_span(file, tok)
    if _NUMBER.match(text):
        try:
            value = struct.unpack("<f", struct.pack("<f", float(text)))[0]  # rounded to float32, as the VM holds it
        except OverflowError:
            value = math.inf
        if math.isinf(value):
            diag.error(span, f"number '{text}' is beyond the range of float32, whose largest finite value is "
                       "about 3.4028235e38 (for infinity write inf)")
            return Atom(0.0, span, text)
        return Atom(float(text), span, text)
    if _NUMBERISH.match(text):
        diag.error(span, f"bad number '{text}'")
        return Atom(0.0, span, text)
    if text in ("#t", "#f"):
        return Atom(1.0 if text == "#t" else 0.0, span, text)
    if text.startswith("#"):
        diag.error(span, f"unknown literal '{text}' (booleans are #t and #f)")
        return Atom(0.0, span, text)
    return Atom(text, span, text)


def _convert(file: str, node: lark.Tree | lark.Token, diag: Diagnostics) -> SExpr:
    if isinstance(node, lark.Token):
        return _atom(file, node, diag)
    if node.data == "quoted":
        tok = node.children[1]
        before = len(diag.errors)
        atom = _atom(file, tok, diag)
        if not atom.is_name:
            if len(diag.errors) == before:  # a bad literal is reported once
                diag.error(atom.span, f"only names can be quoted, not '{atom.text}'")
            return atom
        q = node.children[0]
        return Quoted(atom.value, Span(file, q.line, q.column, tok.end_line, tok.end_column))  # type: ignore[arg-type]
    lpar, rpar = node.children[0], node.children[-1]
    items = tuple(_convert(file, c, diag) for c in node.children[1:-1])
    return SList(items, Span(file, lpar.line, lpar.column, rpar.end_line, rpar.end_column))


_BREAK = " \t\r\n\f()'"  # what ends an atom
_ALLOWED_CONTROL = "\t\n\r\f"  # the control characters the grammar reads as white space


def _control(ch: str) -> str | None:
    """What to call a control character that has no place outside a comment, if ch is one."""
    if ch == "\0":
        return "NUL byte in source (is the file UTF-16 or binary?)"
    if (ch < " " or "\x7f" <= ch <= "\x9f") and ch not in _ALLOWED_CONTROL:
        return f"control character U+{ord(ch):04X} in source"
    return None


def _scan(text: str, file: str) -> CompileError | None:
    """What the grammar would report less clearly, found in one pass over the text, with no
    recursion: unbalanced parentheses, nesting deeper than MAX_DEPTH (so that no later pass
    meets it), an unterminated block comment, a control character outside a comment."""
    stack: list[tuple[int, int]] = []
    line, col = 1, 1
    i = 0

    def at(ln: int, c: int, message: str) -> CompileError:
        return CompileError(Span(file, ln, c, ln, c + 1), message)

    while i < len(text):
        ch = text[i]
        if ch == ";":
            while i < len(text) and text[i] != "\n":
                i += 1
            continue
        if text.startswith("#|", i) and (i == 0 or text[i - 1] in _BREAK):  # as the grammar reads it
            end = text.find("|#", i + 2)
            if end == -1:
                return at(line, col, "unterminated block comment: no '|#' closes this '#|'")
            skipped, i = text[i:end + 2], end + 2
            line, col = (line + skipped.count("\n"), len(skipped) - skipped.rfind("\n")) if "\n" in skipped \
                else (line, col + len(skipped))
            continue
        bad = _control(ch)
        if bad:
            return at(line, col, bad)
        if ch == "(":
            stack.append((line, col))
            if len(stack) > MAX_DEPTH:
                return at(line, col, f"expressions nest more than {MAX_DEPTH} levels deep here (the compiler's limit)")
        elif ch == ")":
            if not stack:
                return at(line, col, "unexpected ')' with no '(' to close")
            stack.pop()
        if ch == "\n":
            line, col = line + 1, 1
        else:
            col += 1
        i += 1
    if stack:
        return at(*stack[-1], "'(' is never closed")
    return None


def parse(text: str, file: str, diag: Diagnostics) -> list[SExpr]:
    """The file's top-level forms; errors go to diag."""
    err = _scan(text, file)
    if err:
        diag.add(err)
        return []
    try:
        tree = _parser().parse(text)
    except lark.UnexpectedInput as e:
        line, col = getattr(e, "line", 1) or 1, getattr(e, "column", 1) or 1
        if isinstance(e, lark.UnexpectedCharacters):
            msg = f"unexpected character {text[e.pos_in_stream]!r}"
        elif isinstance(e, lark.UnexpectedEOF):
            msg = "unexpected end of file"
        else:
            tok = getattr(e, "token", None)
            msg = f"unexpected {str(tok)!r}" if tok else "syntax error"
            if tok is not None and str(tok) == "'":
                msg = "a quote must be followed by a name"
        diag.error(Span(file, line, col, line, col + 1), msg)
        return []
    return [_convert(file, c, diag) for c in tree.children]
