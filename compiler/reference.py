"""The reference documentation of every name a program can use, for tools (the language server's
hover, the compiler's warning when a def replaces a library function).

The one source is docs/language.md: each row of its reference tables documents the names its
first cell shows in backticks (`(distance-to src)`, `+ - * /`, `(light)`, `(button)`), and the
table "Replacing a library function" says what each library function does that the paper's text
does not. The package does not ship docs/, so the tables are read into reference.json beside
this file by compiler/reference_build.py (`python -m protoswarm.compiler.reference_build
docs/language.md`); tests/test_reference.py checks that the file is what the page gives and that
every primitive, special form and library function has a row.
"""

from __future__ import annotations

import json
from functools import cache
from importlib import resources

JSON_NAME = "reference.json"
# tables whose first column documents names, by that column's header; the others (costs, options) do not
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
