"""One source for the documentation of names (compiler/reference.py): docs/language.md's tables,
read into compiler/reference.json, which the language server's hover and the compiler's warnings
use. The file must be what the page gives, and every name a program can use must have a row."""

from __future__ import annotations

import json
import re
from pathlib import Path

from protoswarm.compiler import prims, reference
from protoswarm.compiler.expand import library

ROOT = Path(__file__).resolve().parent.parent
LANGUAGE_MD = ROOT / "docs" / "language.md"


def test_reference_json_is_what_language_md_gives() -> None:
    built = reference.build(LANGUAGE_MD.read_text(encoding="utf-8"), reference.known_names())
    shipped = json.loads((ROOT / "compiler" / reference.JSON_NAME).read_text(encoding="utf-8"))
    assert shipped == built, ("compiler/reference.json is stale: run "
                              "python -m protoswarm.compiler.reference docs/language.md")


def test_every_primitive_special_form_and_library_function_has_documentation() -> None:
    names = {*prims.names(), *prims.SPECIAL_FORMS, "probe", *library()[0]}
    undocumented = sorted(n for n in names if not reference.markdown(n))
    assert undocumented == []


def test_every_form_a_table_documents_is_a_name_the_compiler_knows() -> None:
    # a row `(distance-too src)` would document nothing and say nothing: every head must be known
    known = reference.known_names()
    heads = re.findall(r"^\| `\(([^\s)`]+)", LANGUAGE_MD.read_text(encoding="utf-8"), re.M)
    assert len(heads) > 50
    assert sorted({h for h in heads if h not in known}) == []


def test_hover_text_is_the_tables_rows() -> None:
    text = reference.markdown("distance-to")
    assert text.startswith("`(distance-to src)`")
    assert "shortest-path distance along the neighbour graph" in text and "*definition*: `(2nd (heal-gradient" in text
    assert "docs/language.md, 11. The library" in text
    nbr = reference.markdown("nbr")
    assert "the field of `e`'s values at the robot's neighbours" in nbr
    both = reference.markdown("min-hood")  # the hood table's two rows: the plain fold and the keyed one
    assert "least (tuples: lexicographic)" in both and "whose `(key value)` is least" in both
    assert reference.markdown("min-hood+").startswith("`min-hood+` is another spelling of `min-hood`.")
    assert reference.markdown("no-such-name") is None


def test_the_replaced_table_names_library_functions() -> None:
    replaced = json.loads((ROOT / "compiler" / reference.JSON_NAME).read_text(encoding="utf-8"))["replaced"]
    assert {"elect-leader", "time", "distance-to"} <= set(replaced) <= set(library()[0])
    assert "`" not in reference.replaced("elect-leader")
