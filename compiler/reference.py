"""The reference documentation of every name a program can use, for tools (the language server's
hover, the compiler's warning when a def replaces a library function).

The one source is docs/language.md: each row of its reference tables documents the names its
first cell shows in backticks (`(distance-to src)`, `+ - * /`, `(light)`, `(button)`), and the
table "Replacing a library function" says what each library function does that the paper's text
does not. The package does not ship docs/, so the tables are read into reference.json beside
this file (`python -m protoswarm.compiler.reference docs/language.md`); tests/test_reference.py
checks that the file is what the page gives and that every primitive, special form and library
function has a row.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from functools import cache
from importlib import resources
from pathlib import Path

JSON_NAME = "reference.json"
# tables whose first column documents names, by that column's header; the others (costs, options) do not
_NAME_HEADERS = ("form", "function", "hood")
REPLACED_HEADER = "replaced function"  # the first header of the table "Replacing a library function"
_CELL_SPLIT = re.compile(r"(?<!\\)\|")
_CODE = re.compile(r"`([^`]+)`")


def known_names() -> set[str]:
    """Every name a program can call or write as a form: primitives, special forms, library functions."""
    from . import prims
    from .expand import library

    return {*prims.names(), *prims.SPECIAL_FORMS, "probe", *library()[0]}


def _cells(line: str) -> list[str]:
    return [c.strip().replace("\\|", "|") for c in _CELL_SPLIT.split(line.strip().strip("|"))]


def _names_in(cell: str, known: set[str]) -> list[str]:
    """The names a first cell documents: each backticked span's head, `(name ...)`, or its words."""
    out: list[str] = []
    for code in _CODE.findall(cell):
        words = code.removeprefix("(").split()[:1] if code.startswith("(") else code.split()
        out += [w.rstrip(")") for w in words if w.rstrip(")") in known and w.rstrip(")") not in out]
    return out


def build(markdown: str, known: set[str]) -> dict:
    """{"names": {name: [row, ...]}, "replaced": {name: text}}; a row is {"section", "head", "cells"}."""
    names: dict[str, list[dict]] = {}
    replaced: dict[str, str] = {}
    section = ""
    lines = markdown.split("\n")
    i = 0
    while i < len(lines):
        line = lines[i]
        if line.startswith("## "):
            section = line[3:].strip()
        is_table = line.startswith("|") and i + 1 < len(lines) and re.match(r"^\|[\s:|-]+\|\s*$", lines[i + 1])
        if not is_table:
            i += 1
            continue
        headers = _cells(line)
        i += 2
        while i < len(lines) and lines[i].startswith("|"):
            cells = _cells(lines[i])
            i += 1
            if headers[0] == REPLACED_HEADER:
                for name in _names_in(cells[0], known):
                    replaced[name] = cells[1]
            elif headers[0] in _NAME_HEADERS:
                row = {"section": section, "head": cells[0],
                       "cells": [[h, c] for h, c in zip(headers[1:], cells[1:]) if c]}
                for name in _names_in(cells[0], known):
                    names.setdefault(name, []).append(row)
    return {"names": names, "replaced": replaced}


@cache
def _loaded() -> dict:
    return json.loads((resources.files(__package__) / JSON_NAME).read_text(encoding="utf-8"))


def rows(name: str) -> list[dict]:
    """The reference rows that document `name` (an alias such as min-hood+ has its spelling's)."""
    from .prims import ALIASES

    return _loaded()["names"].get(ALIASES.get(name, name), [])


def markdown(name: str) -> str | None:
    """The documentation of `name` as Markdown, every row that names it, or None."""
    from .prims import ALIASES

    found = rows(name)
    if not found:
        return None
    parts = [f"`{name}` is another spelling of `{ALIASES[name]}`."] if name in ALIASES else []
    for row in found:
        parts.append("\n\n".join([row["head"], *(f"*{h}*: {c}" for h, c in row["cells"])]))
        parts.append(f"*docs/language.md, {row['section']}*")
    return "\n\n".join(parts)


def replaced(name: str) -> str | None:
    """What the library's `name` does that the paper's text does not, as plain text, or None."""
    text = _loaded()["replaced"].get(name)
    return None if text is None else text.replace("`", "'")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("language_md", help="docs/language.md")
    ap.add_argument("--check", action="store_true", help="exit 1 if reference.json is not what the page gives")
    args = ap.parse_args(argv)
    text = json.dumps(build(Path(args.language_md).read_text(encoding="utf-8"), known_names()),
                      indent=1, ensure_ascii=False, sort_keys=True) + "\n"
    target = Path(__file__).with_name(JSON_NAME)
    if args.check:
        return 0 if target.exists() and target.read_text(encoding="utf-8") == text else 1
    target.write_text(text, encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
