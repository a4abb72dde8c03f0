"""The editor files of docs/editors/vscode/: the TextMate grammar tokenises Protoswarm as the
compiler reads it (comments `;` and `#| |#` where a token can start, numbers, booleans, symbols,
the special forms and primitives, and no highlight inside a longer name), and the extension's
manifest holds together. The grammar's regular expressions are in the subset Python's re and
Oniguruma (VS Code's engine) read alike, so a small TextMate tokenizer here runs the real file."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from protoswarm.compiler import prims

VSCODE = Path(__file__).resolve().parent.parent / "docs" / "editors" / "vscode"
GRAMMAR = json.loads((VSCODE / "syntaxes" / "protoswarm.tmLanguage.json").read_text(encoding="utf-8"))


def _rules(patterns: list[dict]) -> list[dict]:
    out: list[dict] = []
    for p in patterns:
        if "include" in p:
            p = GRAMMAR["repository"][p["include"].removeprefix("#")]
        out += _rules(p["patterns"]) if "patterns" in p and "match" not in p and "begin" not in p else [p]
    return out


RULES = _rules(GRAMMAR["patterns"])


def tokenize(text: str) -> list[tuple[str, str | None]]:
    """(text, scope) for every piece of the text, in order, as a TextMate engine splits it: at each
    place the rule whose match starts first (the earlier rule on a tie); an open begin/end rule
    runs across lines until its end matches. Unscoped text comes as its words."""
    out: list[tuple[str, str | None]] = []
    open_rule: dict | None = None

    def plain(piece: str) -> None:
        out.extend((w, None) for w in piece.split())

    for line in text.split("\n"):
        pos, begun = 0, 0
        while pos < len(line) or open_rule is not None:
            if open_rule is not None:  # emitted from where it began on this line to its end
                m = re.compile(open_rule["end"]).search(line, pos)
                end = m.end() if m else len(line)
                out.append((line[begun:end], open_rule["name"]))
                pos, begun, open_rule = end, end, (None if m else open_rule)
                if m is None:
                    break
                continue
            found = [(m, r) for r in RULES if (m := re.compile(r.get("match") or r["begin"]).search(line, pos))]
            if not found:
                plain(line[pos:])
                break
            m, rule = min(found, key=lambda f: f[0].start())  # min keeps the first on a tie
            plain(line[pos:m.start()])
            if "begin" in rule:
                open_rule, begun = rule, m.start()
            elif "captures" in rule:
                at = m.start()
                for g, cap in sorted(rule["captures"].items(), key=lambda kv: int(kv[0])):
                    plain(line[at:m.start(int(g))])
                    out.append((m.group(int(g)), cap["name"]))
                    at = m.end(int(g))
            else:
                out.append((m.group(), rule["name"]))
            pos = max(m.end(), pos + 1)
    return out


def scope(tokens: list[tuple[str, str | None]], text: str, nth: int = 0) -> str | None:
    hits = [s for t, s in tokens if t == text]
    return hits[nth].rsplit(".", 1)[0] if hits[nth] else None


SAMPLE = """; a line comment (def x)
#| a block
   comment (def y) |#
(def far (src (k 2))   ; twice
  (* k (distance-to src)))
(let* ((a 1e3) (b -2.5) (my-def .5)) (mux #t 'red (min-hood+ (+ (nbr a) (nbr-range)))))
(1st (tup pi x1 a#|b))
"""


@pytest.fixture(scope="module")
def tokens() -> list[tuple[str, str | None]]:
    return tokenize(SAMPLE)


@pytest.mark.parametrize(("text", "expected"), [
    ("; a line comment (def x)", "comment.line.semicolon"),
    ("#| a block", "comment.block"), ("   comment (def y) |#", "comment.block"),
    ("def", "keyword.control"), ("far", "entity.name.function"), ("let*", "keyword.control"),
    ("mux", "keyword.control"), ("nbr", "keyword.control"),
    ("*", "support.function.builtin"), ("tup", "support.function.builtin"), ("1st", "support.function.builtin"),
    ("1e3", "constant.numeric"), ("-2.5", "constant.numeric"), (".5", "constant.numeric"),
    ("#t", "constant.language.boolean"), ("'red", "constant.other.symbol"), ("pi", "constant.language"),
    ("min-hood+", "keyword.operator.hood"), ("nbr-range", "variable.language.neighbour"),
    ("; twice", "comment.line.semicolon"),
])
def test_the_grammar_gives_each_token_its_scope(tokens, text: str, expected: str) -> None:
    assert scope(tokens, text) == expected


def test_names_are_not_split_and_a_block_comment_starts_only_where_a_token_can(tokens) -> None:
    pieces = [t for t, _ in tokens]
    for name in ("my-def", "x1", "a#|b", "distance-to", "src", "k"):
        assert name in pieces, name  # whole, not "my-" and "def"
    assert scope(tokens, "my-def") is None and scope(tokens, "x1") is None and scope(tokens, "a#|b") is None
    assert not any(s and "comment" in s for t, s in tokens if t in ("(1st", "tup", "pi"))


def test_the_grammar_knows_every_special_form_and_primitive() -> None:
    by_scope: dict[str, set[str]] = {}
    for r in RULES:
        m = re.search(r"\(\?:([^()]+)\)", r.get("match", ""))
        if "name" in r and m:
            by_scope[r["name"]] = {re.sub(r"\\(.)", r"\1", w) for w in m.group(1).split("|")}
    keywords = {s for s in prims.SPECIAL_FORMS if s not in prims.HOODS and s not in prims.ALIASES
                and s not in prims.NBR_SENSE}
    assert by_scope["keyword.control.protoswarm"] == keywords
    assert by_scope["keyword.operator.hood.protoswarm"] == set(prims.HOODS)
    assert by_scope["variable.language.neighbour.protoswarm"] == set(prims.NBR_SENSE)
    constants = {n for n in prims.names() if prims.info(n).kind == "constant"}
    assert by_scope["constant.language.protoswarm"] == constants
    assert by_scope["support.function.builtin.protoswarm"] == set(prims.names()) - constants


def test_the_extension_manifest_names_files_that_exist_and_starts_psc_lsp() -> None:
    manifest = json.loads((VSCODE / "package.json").read_text(encoding="utf-8"))
    (grammar,) = manifest["contributes"]["grammars"]
    assert json.loads((VSCODE / grammar["path"]).read_text(encoding="utf-8"))["scopeName"] == grammar["scopeName"]
    (language,) = manifest["contributes"]["languages"]
    assert language["id"] == grammar["language"] == "protoswarm"
    config = json.loads((VSCODE / language["configuration"]).read_text(encoding="utf-8"))
    assert config["comments"] == {"lineComment": ";", "blockComment": ["#|", "|#"]}
    assert manifest["contributes"]["configuration"]["properties"]["protoswarm.server.command"]["default"] == \
        ["psc", "lsp"]
    assert (VSCODE / manifest["main"]).is_file() and "vscode-languageclient" in manifest["dependencies"]
