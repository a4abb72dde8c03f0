"""psc lsp: the language server (Language Server Protocol over standard input and output, pygls).

- Diagnostics as you type: each version of a document is compiled as `psc compile` compiles it,
  and every error and warning becomes a Diagnostic over the very span the compiler's carets
  mark, its notes as related information (a note in the library points into library.proto).
- Hover: the documentation of a primitive, special form or library function (reference.py, read
  from docs/language.md), a user def's signature and the comment above it, a local binding.
- Go to definition: a local binding, a user def, a library function (library.proto of the
  installed package, as a file URI).
- Completion: every special form, primitive, library function, user def, and the let, let*,
  rep, share, fun and def bindings in scope at the cursor.

Positions: the compiler counts lines by newline and columns by code point from 1 (a byte order
mark at the start not counted); the protocol counts from 0 in the code units the client and
pygls agreed on (UTF-16 unless the client offers another), which every conversion here goes
through.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from functools import cache
from importlib import metadata, resources
from pathlib import Path

from lsprotocol import types as T
from pygls.lsp.server import LanguageServer
from pygls.uris import to_fs_path
from pygls.workspace import TextDocument

from . import prims, reference
from .errors import LIBRARY, CompileError, CompileErrors, CompileWarning, Diagnostics, Span
from .expand import library
from .parse import Atom, Quoted, SExpr, SList, parse
from .pipeline import compile_source

_BINDERS = ("def", "fun", "let", "let*", "rep", "share")
_COMMENT = re.compile(r"#\|.*?\|#|;[^\n]*", re.S)


@cache
def library_uri() -> str:
    return Path(str(resources.files(__package__) / "library.proto")).resolve().as_uri()


# ---- positions ----------------------------------------------------------------------------------

def _lines(text: str) -> list[str]:
    return text.split("\n")  # as the compiler counts lines


def _to_client(doc_lines: list[str], line: int, col: int, units, bom: bool) -> T.Position:
    """A compiler position (1-based line, 1-based code point column) as a protocol position."""
    text = doc_lines[line - 1] if 1 <= line <= len(doc_lines) else ""
    cp = col - 1 + (1 if bom and line == 1 else 0)
    return T.Position(line=max(0, line - 1), character=units(text[:max(0, cp)]))


def _from_client(doc_lines: list[str], pos: T.Position, units, bom: bool) -> tuple[int, int]:
    """A protocol position as the compiler's (line, column)."""
    text = doc_lines[pos.line] if pos.line < len(doc_lines) else ""
    cp, seen = 0, 0
    while cp < len(text) and seen + units(text[cp]) <= pos.character:
        seen += units(text[cp])
        cp += 1
    return pos.line + 1, cp + 1 - (1 if bom and pos.line == 0 else 0)


def _contains(span: Span, line: int, col: int) -> bool:
    return (span.line, span.col) <= (line, col) < (span.end_line, span.end_col)


# ---- what a document says ------------------------------------------------------------------------

@dataclass
class Analysis:
    """One version of a document: its top-level forms, read as far as they can be."""

    text: str
    file: str
    forms: list[SExpr]

    @property
    def defs(self) -> dict[str, SList]:
        out: dict[str, SList] = {}
        for f in self.forms:
            if isinstance(f, SList) and f.head_name() == "def" and len(f.items) > 1 and isinstance(f.items[1], Atom):
                out.setdefault(str(f.items[1].value), f)
        return out


def read_forms(text: str, file: str) -> list[SExpr] | None:
    """The document's forms; while it is being typed, the parentheses still open are closed at the
    end so that what is there can be read. None if it cannot be read even so."""
    text = text.removeprefix("\ufeff")
    diag = Diagnostics()
    forms = parse(text, file, diag)
    if not diag:
        return forms
    stripped = _COMMENT.sub("", text)
    missing = stripped.count("(") - stripped.count(")")
    if missing > 0:
        diag = Diagnostics()
        forms = parse(text + ")" * missing, file, diag)
        if not diag:
            return forms
    return None


def _atom_at(sx: SExpr, line: int, col: int) -> Atom | None:
    if isinstance(sx, Atom):
        return sx if sx.is_name and _contains(sx.span, line, col) else None
    if isinstance(sx, SList) and _contains(sx.span, line, col):
        for item in sx.items:
            found = _atom_at(item, line, col)
            if found:
                return found
    return None


def _pattern_names(sx: SExpr) -> list[Atom]:
    """The names a rep's or share's variable binds: x, or (tup a (tup b c))."""
    if isinstance(sx, Atom) and sx.is_name:
        return [sx]
    if isinstance(sx, SList):
        return [a for item in sx.items[1 if sx.head_name() == "tup" else 0:] for a in _pattern_names(item)]
    return []


def _params(sx: SExpr) -> list[Atom]:
    if not isinstance(sx, SList):
        return []
    out = []
    for p in sx.items:
        if isinstance(p, SList) and p.items and isinstance(p.items[0], Atom):
            p = p.items[0]  # (name default)
        if isinstance(p, Atom) and p.is_name:
            out.append(p)
    return out


def _let_names(bindings: SExpr) -> list[Atom]:
    if not isinstance(bindings, SList):
        return []
    return [b.items[0] for b in bindings.items
            if isinstance(b, SList) and b.items and isinstance(b.items[0], Atom) and b.items[0].is_name]


def scope_at(forms: list[SExpr], line: int, col: int) -> dict[str, tuple[Atom, str]]:
    """The local names in scope at a position, innermost last: name -> (binding atom, binder)."""
    scope: dict[str, tuple[Atom, str]] = {}

    def bind(atoms: list[Atom], how: str) -> None:
        for a in atoms:
            scope[str(a.value)] = (a, how)

    def visit(sx: SExpr) -> None:
        if not (isinstance(sx, SList) and _contains(sx.span, line, col)):
            return
        head, items = sx.head_name(), sx.items
        inside = next((i for i, item in enumerate(items) if _contains(item.span, line, col)), None)
        if head in _BINDERS and inside is not None:
            if head == "def" and inside >= 2:  # the parameter list too: a name there is its own binding
                bind(_params(items[2]), "a parameter of " + str(getattr(items[1], "value", "def")))
            elif head == "fun" and inside >= 1:
                bind(_params(items[1]), "a parameter of fun")
            elif head in ("let", "let*") and len(items) > 1:
                if inside >= 2:
                    bind(_let_names(items[1]), f"bound by {head}")
                elif inside == 1 and head == "let*" and isinstance(items[1], SList):
                    for b in items[1].items:  # each binding sees the ones before it
                        if _contains(b.span, line, col):
                            break
                        bind(_let_names(SList((b,), b.span)), "bound by let*")
                if inside == 1:  # a name being bound is its own binding
                    bind([a for a in _let_names(items[1]) if _contains(a.span, line, col)], f"bound by {head}")
            elif head in ("rep", "share") and inside >= 3:
                bind(_pattern_names(items[1]), f"the variable of {head}")
        for item in items:
            visit(item)

    for f in forms:
        visit(f)
    return scope


def signature(form: SList) -> str:
    """(name params ...) of a def, defaults shown as written."""
    name = form.items[1]
    params = form.items[2] if len(form.items) > 2 and isinstance(form.items[2], SList) else None
    words = [getattr(name, "text", "?")]
    if params is not None:
        words += [_text(p) for p in params.items]
    return "(" + " ".join(words) + ")"


def _text(sx: SExpr) -> str:
    if isinstance(sx, Atom):
        return sx.text
    if isinstance(sx, Quoted):
        return "'" + sx.name
    return "(" + " ".join(_text(i) for i in sx.items) + ")"


def comment_above(text: str, line: int) -> str:
    """The `;` comment lines right above a line (1-based), without their semicolons."""
    lines = _lines(text)
    out: list[str] = []
    i = line - 2
    while i >= 0 and lines[i].lstrip().startswith(";"):
        out.append(lines[i].lstrip().lstrip(";").strip())
        i -= 1
    return " ".join(reversed(out))


# ---- the server ----------------------------------------------------------------------------------

def _version() -> str:
    try:
        return metadata.version("protoswarm")
    except metadata.PackageNotFoundError:
        return "0"


server = LanguageServer("psc-lsp", _version())
_last: dict[str, Analysis] = {}  # uri -> the latest version that could be read


def _file_of(uri: str) -> str:
    return to_fs_path(uri) or uri


def analysis(doc: TextDocument) -> Analysis | None:
    file = _file_of(doc.uri)
    forms = read_forms(doc.source, file)
    if forms is not None:
        _last[doc.uri] = Analysis(doc.source, file, forms)
    return _last.get(doc.uri)


def _range(span: Span, text: str, units) -> T.Range:
    lines, bom = _lines(text), text.startswith("\ufeff")
    return T.Range(start=_to_client(lines, span.line, span.col, units, bom),
                   end=_to_client(lines, span.end_line, span.end_col, units, bom))


def to_diagnostic(err: CompileError, doc: TextDocument) -> T.Diagnostic:
    units = doc.position_codec.client_num_units
    lib_text = library()[1]
    related, message = [], err.message
    for span, note in err.notes:
        if span is None:
            message += f"\nnote: {note}"
            continue
        in_lib = span.file == LIBRARY
        where = T.Location(uri=library_uri() if in_lib else doc.uri,
                           range=_range(span, lib_text if in_lib else doc.source, units))
        related.append(T.DiagnosticRelatedInformation(location=where, message=note))
    span = err.span or Span(_file_of(doc.uri), 1, 1, 1, 2)
    if (span.line, span.col) == (span.end_line, span.end_col):  # about the whole file: its first character
        span = Span(span.file, span.line, span.col, span.line, span.col + 1)
    return T.Diagnostic(range=_range(span, doc.source, units), message=message, source="psc",
                        severity=T.DiagnosticSeverity.Warning if isinstance(err, CompileWarning)
                        else T.DiagnosticSeverity.Error,
                        related_information=related or None)


def check(doc: TextDocument) -> list[T.Diagnostic]:
    """The document compiled as psc compiles a file: its errors and warnings."""
    try:
        found: list[CompileError] = list(compile_source(doc.source, _file_of(doc.uri)).warnings)
    except CompileErrors as e:
        found = [*e.errors, *e.warnings]
    return [to_diagnostic(e, doc) for e in found]


def _publish(ls: LanguageServer, uri: str) -> None:
    doc = ls.workspace.get_text_document(uri)
    try:
        diagnostics = check(doc)
    except Exception as e:  # a compiler bug must not end the session: said once, in the document
        diagnostics = [T.Diagnostic(range=T.Range(start=T.Position(line=0, character=0),
                                                  end=T.Position(line=0, character=1)), source="psc",
                                    message=f"internal compiler error: {type(e).__name__}: {e} (please report)")]
    ls.text_document_publish_diagnostics(T.PublishDiagnosticsParams(uri=uri, version=doc.version,
                                                                   diagnostics=diagnostics))


@server.feature(T.TEXT_DOCUMENT_DID_OPEN)
def did_open(ls: LanguageServer, params: T.DidOpenTextDocumentParams) -> None:
    _publish(ls, params.text_document.uri)


@server.feature(T.TEXT_DOCUMENT_DID_CHANGE)
def did_change(ls: LanguageServer, params: T.DidChangeTextDocumentParams) -> None:
    _publish(ls, params.text_document.uri)


@server.feature(T.TEXT_DOCUMENT_DID_CLOSE)
def did_close(ls: LanguageServer, params: T.DidCloseTextDocumentParams) -> None:
    _last.pop(params.text_document.uri, None)
    ls.text_document_publish_diagnostics(T.PublishDiagnosticsParams(uri=params.text_document.uri, diagnostics=[]))


@dataclass
class _Here:
    doc: TextDocument
    an: Analysis
    line: int
    col: int


def _here(ls: LanguageServer, params: T.TextDocumentPositionParams) -> _Here | None:
    doc = ls.workspace.get_text_document(params.text_document.uri)
    an = analysis(doc)
    if an is None:
        return None
    line, col = _from_client(_lines(doc.source), params.position, doc.position_codec.client_num_units,
                             doc.source.startswith("\ufeff"))
    return _Here(doc, an, line, col)


def _name_at(h: _Here) -> Atom | None:
    """The name under the cursor, or the one just before it (a cursor at the end of a word)."""
    for col in (h.col, h.col - 1):
        found = next((a for f in h.an.forms if (a := _atom_at(f, h.line, col))), None)
        if found:
            return found
    return None


@server.feature(T.TEXT_DOCUMENT_HOVER)
def hover(ls: LanguageServer, params: T.HoverParams) -> T.Hover | None:
    h = _here(ls, params)
    atom = _name_at(h) if h else None
    if h is None or atom is None:
        return None
    name = str(atom.value)
    local = scope_at(h.an.forms, h.line, h.col).get(name)
    user = h.an.defs.get(name)
    lib = library()[0].get(name)
    if local is not None:
        text = f"`{name}`: {local[1]} (line {local[0].span.line})"
    elif user is not None:
        about = comment_above(h.an.text.removeprefix("\ufeff"), user.span.line)
        text = "\n\n".join(filter(None, [f"```protoswarm\n{signature(user)}\n```", about,
                                         "*replaces the library function of that name*" if lib else ""]))
    else:
        doc = reference.markdown(name)
        if doc is None:
            return None
        text = f"```protoswarm\n{signature(lib.form)}\n```\n\n{doc}" if lib else doc
    return T.Hover(contents=T.MarkupContent(kind=T.MarkupKind.Markdown, value=text),
                   range=_range(atom.span, h.doc.source, h.doc.position_codec.client_num_units))


@server.feature(T.TEXT_DOCUMENT_DEFINITION)
def definition(ls: LanguageServer, params: T.DefinitionParams) -> T.Location | None:
    h = _here(ls, params)
    atom = _name_at(h) if h else None
    if h is None or atom is None:
        return None
    name, units = str(atom.value), h.doc.position_codec.client_num_units
    local = scope_at(h.an.forms, h.line, h.col).get(name)
    if local is not None:
        return T.Location(uri=h.doc.uri, range=_range(local[0].span, h.doc.source, units))
    user = h.an.defs.get(name)
    if user is not None:
        return T.Location(uri=h.doc.uri, range=_range(user.items[1].span, h.doc.source, units))
    lib = library()[0].get(name)
    if lib is not None:
        return T.Location(uri=library_uri(), range=_range(lib.span, library()[1], units))
    return None


def _doc(text: str | None) -> T.MarkupContent | None:
    return T.MarkupContent(kind=T.MarkupKind.Markdown, value=text) if text else None


@server.feature(T.TEXT_DOCUMENT_COMPLETION, T.CompletionOptions(trigger_characters=["("]))
def completion(ls: LanguageServer, params: T.CompletionParams) -> T.CompletionList:
    h = _here(ls, params)
    items: dict[str, T.CompletionItem] = {}

    def add(name: str, kind: T.CompletionItemKind, detail: str | None = None, doc: str | None = None) -> None:
        items[name] = T.CompletionItem(label=name, kind=kind, detail=detail, documentation=_doc(doc))

    for name in prims.SPECIAL_FORMS:
        add(name, T.CompletionItemKind.Keyword, doc=reference.markdown(name))
    for name in prims.names():
        kind = T.CompletionItemKind.Constant if prims.info(name).kind == "constant" else T.CompletionItemKind.Function
        add(name, kind, doc=reference.markdown(name))
    for name, d in library()[0].items():
        add(name, T.CompletionItemKind.Function, signature(d.form), reference.markdown(name))
    if h is not None:
        for name, form in h.an.defs.items():
            add(name, T.CompletionItemKind.Function, signature(form), comment_above(h.an.text, form.span.line))
        for name, (_atom, how) in scope_at(h.an.forms, h.line, h.col).items():
            add(name, T.CompletionItemKind.Variable, how)
    return T.CompletionList(is_incomplete=False, items=list(items.values()))


def serve() -> None:
    """Run the server on standard input and output until the client ends the session."""
    server.start_io()
