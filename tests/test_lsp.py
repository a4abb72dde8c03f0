"""psc lsp end to end: a real LSP client (pytest-lsp) starts `psc lsp` as an editor does, over its
standard input and output, and checks what an editor would show (docs/editors.md). Ranges are
checked against the compiler's own spans, converted to the protocol's UTF-16 columns by hand."""

from __future__ import annotations

import sys
from pathlib import Path
from urllib.parse import urlparse

import pytest
import pytest_lsp
from lsprotocol import types as T
from pytest_lsp import ClientServerConfig, LanguageClient

from protoswarm.compiler import reference
from protoswarm.compiler.expand import library

SERVER = [sys.executable, "-m", "protoswarm.compiler.psc", "lsp"]
URI = "file:///tmp/protoswarm-lsp-test/prog.proto"


@pytest_lsp.fixture(config=ClientServerConfig(server_command=SERVER))
async def client(lsp_client: LanguageClient):
    await lsp_client.initialize_session(T.InitializeParams(capabilities=T.ClientCapabilities()))
    yield
    await lsp_client.shutdown_session()


async def opened(client: LanguageClient, text: str, uri: str = URI) -> list[T.Diagnostic]:
    client.text_document_did_open(T.DidOpenTextDocumentParams(
        text_document=T.TextDocumentItem(uri=uri, language_id="protoswarm", version=1, text=text)))
    await client.wait_for_notification(T.TEXT_DOCUMENT_PUBLISH_DIAGNOSTICS)
    return list(client.diagnostics[uri])


def at(text: str, needle: str, nth: int = 0) -> T.Position:
    """The protocol position (UTF-16 columns) of the nth occurrence of needle."""
    i = -1
    for _ in range(nth + 1):
        i = text.index(needle, i + 1)
    line = text.count("\n", 0, i)
    before = text[text.rfind("\n", 0, i) + 1:i]
    return T.Position(line=line, character=len(before.encode("utf-16-le")) // 2)


def span_of(text: str, needle: str, nth: int = 0) -> T.Range:
    start = at(text, needle, nth)
    return T.Range(start=start, end=T.Position(line=start.line, character=start.character + len(needle)))


@pytest.mark.asyncio
async def test_an_error_is_a_diagnostic_over_the_carets_and_is_cleared_when_fixed(client: LanguageClient) -> None:
    # the robot before the error is two UTF-16 units: the column must be converted, not copied
    text = "; a comment\n#| 🤖 |# (mov (tup 1 (distance-too (= (id) 0))))\n"
    (d,) = await opened(client, text)
    assert d.range == span_of(text, "distance-too")
    assert d.severity == T.DiagnosticSeverity.Error and d.source == "psc"
    assert d.message.startswith("unknown function 'distance-too' (did you mean 'distance-to'")
    client.text_document_did_change(T.DidChangeTextDocumentParams(
        text_document=T.VersionedTextDocumentIdentifier(uri=URI, version=2),
        content_changes=[T.TextDocumentContentChangeWholeDocument(text=text.replace("distance-too", "distance-to"))]))
    await client.wait_for_notification(T.TEXT_DOCUMENT_PUBLISH_DIAGNOSTICS)
    assert list(client.diagnostics[URI]) == []


@pytest.mark.asyncio
async def test_an_error_in_the_library_has_its_place_there_as_related_information(client: LanguageClient) -> None:
    text = "(distance-to (tup 1 2))"
    (d,) = await opened(client, text)
    assert d.range == T.Range(start=T.Position(line=0, character=0), end=T.Position(line=0, character=len(text)))
    (rel,) = d.related_information
    assert rel.message == "in library function 'distance-to', which this calls"
    lib_path = Path(urlparse(rel.location.uri).path)
    assert lib_path.name == "library.proto" and lib_path.read_text(encoding="utf-8") == library()[1]
    r = rel.location.range
    assert lib_path.read_text(encoding="utf-8").split("\n")[r.start.line][r.start.character:r.end.character]


@pytest.mark.asyncio
async def test_a_def_replacing_elect_leader_is_a_warning_at_its_name(client: LanguageClient) -> None:
    text = "(def elect-leader (id) (= (rep minid id (min-hood (nbr minid))) id))\n(elect-leader (id))\n"
    (d,) = await opened(client, text)
    assert d.severity == T.DiagnosticSeverity.Warning
    assert d.range == span_of(text, "elect-leader")
    assert d.message.startswith("'elect-leader' replaces the library function of that name for this program")
    assert "outputs 0 at every robot" in d.message
    (rel,) = d.related_information
    line = library()[0]["elect-leader"].span.line - 1
    assert rel.location.uri.endswith("/library.proto") and rel.location.range.start.line == line


@pytest.mark.asyncio
async def test_hover_shows_the_documentation_of_nbr_and_of_distance_to(client: LanguageClient) -> None:
    text = "(dilate (> (min-hood (nbr (id))) 3) (distance-to (= (id) 0)))"
    await opened(client, text)
    doc = T.TextDocumentIdentifier(uri=URI)
    nbr = await client.text_document_hover_async(T.HoverParams(text_document=doc, position=at(text, "br (id)")))
    assert reference.markdown("nbr") in nbr.contents.value
    assert nbr.range == span_of(text, "nbr")
    dist = await client.text_document_hover_async(T.HoverParams(text_document=doc, position=at(text, "distance-to")))
    assert dist.contents.value.startswith("```protoswarm\n(distance-to is-source)\n```")
    assert reference.markdown("distance-to") in dist.contents.value
    assert "shortest-path distance along the neighbour graph" in dist.contents.value
    paren = await client.text_document_hover_async(T.HoverParams(text_document=doc, position=T.Position(line=0,
                                                                                                       character=0)))
    assert paren is None


@pytest.mark.asyncio
async def test_definition_of_a_user_def_a_local_and_a_library_function(client: LanguageClient) -> None:
    text = ("; twice as far\n(def far (src) (* 2 (distance-to src)))\n"
            "(let ((k 3)) (+ k (far (= (id) 0))))\n")
    await opened(client, text)
    doc = T.TextDocumentIdentifier(uri=URI)
    mine = await client.text_document_definition_async(
        T.DefinitionParams(text_document=doc, position=at(text, "far", 2)))  # the call; 0 is in the comment
    assert mine == T.Location(uri=URI, range=span_of(text, "far", 1))
    local = await client.text_document_definition_async(
        T.DefinitionParams(text_document=doc, position=at(text, "k (far")))
    assert local == T.Location(uri=URI, range=span_of(text, "k"))
    hover = await client.text_document_hover_async(T.HoverParams(text_document=doc, position=at(text, "far", 2)))
    assert hover.contents.value == "```protoswarm\n(far src)\n```\n\ntwice as far"  # its signature, its comment
    lib = await client.text_document_definition_async(
        T.DefinitionParams(text_document=doc, position=at(text, "distance-to")))
    span = library()[0]["distance-to"].span
    assert lib.range == T.Range(start=T.Position(line=span.line - 1, character=span.col - 1),
                                end=T.Position(line=span.line - 1, character=span.end_col - 1))
    lines = Path(urlparse(lib.uri).path).read_text(encoding="utf-8").split("\n")
    assert lines[lib.range.start.line][lib.range.start.character:lib.range.end.character] == "distance-to"


@pytest.mark.asyncio
async def test_completion_offers_the_library_the_users_defs_and_the_locals_in_scope(client: LanguageClient) -> None:
    # as typed: the last form is not closed yet
    text = "(def my-fn (x) (rep count 0 (+ count x)))\n(let ((near 1)) (my-fn (let* ((a 1) (b a)) b) ne"
    await opened(client, text)
    end = T.Position(line=1, character=len(text.split("\n")[1]))  # the cursor after "ne"
    result = await client.text_document_completion_async(T.CompletionParams(
        text_document=T.TextDocumentIdentifier(uri=URI), position=end))
    items = {i.label: i for i in result.items}
    assert {"distance-to", "my-fn", "near", "nbr", "min-hood", "sqrt", "rep"} <= set(items)
    assert not {"x", "count", "a", "b"} & set(items)  # bound, but not here
    assert items["near"].kind == T.CompletionItemKind.Variable
    assert items["my-fn"].kind == T.CompletionItemKind.Function and items["my-fn"].detail == "(my-fn x)"
    assert reference.markdown("distance-to") == items["distance-to"].documentation.value
    inner = await client.text_document_completion_async(T.CompletionParams(
        text_document=T.TextDocumentIdentifier(uri=URI), position=at(text, "a)) b)")))
    assert {"a", "near"} <= {i.label for i in inner.items} and "b" not in {i.label for i in inner.items}


def test_the_names_in_scope_follow_the_binding_rules() -> None:
    from protoswarm.compiler.lsp import read_forms, scope_at

    text = "(def g (a (b 2)) (let* ((x a) (y x)) (+ x y b (rep (tup r s) (tup 0 0) r))))"
    forms = read_forms(text, "f")

    def names(needle: str, nth: int = 0) -> list[str]:
        i = -1
        for _ in range(nth + 1):
            i = text.index(needle, i + 1)
        return sorted(scope_at(forms, 1, i + 1))

    assert names("(def") == []
    assert names("x a)") == ["a", "b", "x"]  # the name being bound is its own binding
    assert names("a)") == ["a", "b"]  # let*: x's expression does not see x
    assert names("x)") == ["a", "b", "x"]  # y's sees x, not y
    assert names("x y b") == ["a", "b", "x", "y"]
    assert names("(tup 0 0)") == ["a", "b", "x", "y"]  # a rep's initial value does not see its variable
    assert names("r))") == ["a", "b", "r", "s", "x", "y"]  # its update does, taken apart
    assert sorted(scope_at(read_forms(text + " (+ 1", "f"), 1, len(text) + 4)) == []  # an open form, outside g
