"""psc compile writes its output whole or not at all, checks its options first, and reports an
output it cannot write in one line; psc disasm takes any bytes (docs/bytecode.md, "Debug section").
"""

from __future__ import annotations

import os
import struct
from pathlib import Path

import pytest
from test_errors import assert_clean_failure, psc

import protoswarm
from protoswarm.compiler.bytecode import Bytecode, BytecodeError, Debug

FACT = "(def fact (n) (if (<= n 1) 1 (* n (fact (- n 1)))))\n(fact 5)"


@pytest.fixture
def src(tmp_path: Path) -> Path:
    (tmp_path / "fact.proto").write_text(FACT)
    return tmp_path / "fact.proto"


def leftovers(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name != "fact.proto")


@pytest.mark.parametrize("depth", ["65536", "-1", "1" + "0" * 400])
def test_max_depth_out_of_range_names_the_option_and_writes_nothing(src: Path, depth: str) -> None:
    r = psc("compile", str(src), "--max-depth", depth)
    assert_clean_failure(r)
    assert r.stderr.splitlines() == [f"psc: error: --max-depth must be an integer from 0 to 65535, not {depth}"]
    assert leftovers(src.parent) == []


def test_max_depth_at_its_bounds_compiles(src: Path) -> None:
    for depth in ("0", "65535"):
        r = psc("compile", str(src), "--max-depth", depth, "-o", str(src.parent / f"d{depth}.psb"))
        assert r.returncode == 0, r.stderr
        assert Bytecode.from_bytes((src.parent / f"d{depth}.psb").read_bytes()).max_depth == int(depth)


@pytest.mark.parametrize(("where", "reason"), [("fact.proto/x.psb", "fact.proto is not a directory"),
                                               ("sub", "Is a directory")])
def test_an_output_that_cannot_be_written_is_one_line(src: Path, where: str, reason: str) -> None:
    (src.parent / "sub").mkdir()
    r = psc("compile", "fact.proto", "-o", where, cwd=src.parent)
    assert_clean_failure(r)
    assert r.stderr.splitlines() == [f"psc: error: -o: cannot write {where}: {reason}"]
    assert leftovers(src.parent) == ["sub"] and not any((src.parent / "sub").iterdir())


def test_an_output_in_a_missing_directory_is_made(src: Path) -> None:
    r = psc("compile", "fact.proto", "-o", "new/dir/fact.psb", cwd=src.parent)  # as every psc output (outputs.py)
    assert r.returncode == 0, r.stderr
    assert Bytecode.from_bytes((src.parent / "new" / "dir" / "fact.psb").read_bytes()).functions


def test_the_output_may_not_be_the_source(src: Path) -> None:
    r = psc("compile", "fact.proto", "-o", "./fact.proto", cwd=src.parent)
    assert_clean_failure(r)
    assert "psc: error: the output fact.proto is the source file; give another with -o" in r.stderr
    assert src.read_text() == FACT


def test_a_failed_compile_leaves_an_existing_output_as_it_was(src: Path) -> None:
    out = src.parent / "fact.psb"
    out.write_bytes(b"old")
    (src.parent / "bad.proto").write_text("(+ 1 q)")
    r = psc("compile", "bad.proto", "-o", "fact.psb", cwd=src.parent)
    assert_clean_failure(r)
    assert out.read_bytes() == b"old"
    assert leftovers(src.parent) == ["bad.proto", "fact.psb"]  # no temporary file left either


def test_the_output_is_written_with_the_usual_permissions(src: Path) -> None:
    r = psc("compile", "fact.proto", cwd=src.parent)
    assert r.returncode == 0, r.stderr
    (src.parent / "plain").write_bytes(b"")  # what open() makes under the same umask
    assert (src.parent / "fact.psb").stat().st_mode == (src.parent / "plain").stat().st_mode
    assert protoswarm.Swarm(Bytecode.from_bytes((src.parent / "fact.psb").read_bytes()).to_bytes(),
                            [(0.0, 0.0)], comm_range=1.0).program.nfunc == 1


# ---- the .psb reader and psc disasm on malformed debug sections -----------------------------

def with_debug(section: bytes) -> bytes:
    body = protoswarm.compile("(distance-to (= (id) 0))").bytecode.stripped().to_bytes()
    return body[:3] + bytes([body[3] | 1]) + body[4:] + section


BAD_DEBUG = {
    "null": (b"null", "not a JSON object"), "list": (b"[]", "not a JSON object"),
    "deep": (b"[" * 100_000 + b"]" * 100_000, "unreadable debug section"),
    "lines-type": (b'{"lines": 5}', "'lines' must be"), "lines-short": (b'{"lines": [[1, 2]]}', "'lines' must be"),
    "lines-huge": (b'{"lines": [[1e400, 0, 1, 1]]}', "'lines' must be"),
    "lines-digits": (b'{"lines": [[' + b"9" * 5000 + b', 0, 1, 1]]}', "unreadable debug section"),
    "lines-file": (b'{"files": ["a"], "lines": [[0, 3, 1, 1]]}', "'lines' must be"),
    "files": (b'{"files": [1]}', "'files' must be a list of strings"),
    "symbols": (b'{"symbols": [null]}', "'symbols' must be a list of strings"),
    "file": (b'{"file": []}', "'file' must be a string"),
    "output-dict": (b'{"output": {"stream": "num"}}', "'output' must be"),
    "output-deep": (b'{"output": ' + b"[" * 100 + b"]" * 100 + b"}", "nested at most 64 deep"),
    "not-utf8": (b'{"file": "\xff"}', "unreadable debug section"), "empty": (b"", "unreadable debug section"),
}


@pytest.mark.parametrize("name", sorted(BAD_DEBUG))
def test_a_malformed_debug_section_is_one_line_naming_the_file(tmp_path: Path, name: str) -> None:
    data, text = BAD_DEBUG[name]
    with pytest.raises(BytecodeError, match=text):
        Bytecode.from_bytes(with_debug(data))
    path = tmp_path / f"{name}.psb"
    path.write_bytes(with_debug(data))
    r = psc("disasm", str(path))
    assert_clean_failure(r)
    assert len(r.stderr.splitlines()) == 1 and r.stderr.startswith(f"psc: error: {path}: "), r.stderr
    assert text in r.stderr
    assert protoswarm.native.Program(with_debug(data)).debug is None  # the VM ignores it, so do the bindings


def test_an_output_shape_nested_deeper_than_the_section_tells_is_left_out() -> None:
    prog = protoswarm.compile("(tup " * 70 + "(id)" + ")" * 70)
    assert prog.bytecode.debug.output is None
    back = Bytecode.from_bytes(prog.to_bytes())
    assert back.debug == Debug(back.debug.file, back.debug.lines, back.debug.files, (), (), None)
    swarm = protoswarm.Swarm(prog, [(0.0, 0.0)], comm_range=1.0)
    swarm.run(1)
    assert swarm.value(0) == 0.0  # told no shape, the output is its scalars


@pytest.mark.parametrize("cut", [0, 7, 9, 15, 30, -1])
def test_psc_disasm_of_any_bytes_is_a_message(tmp_path: Path, cut: int) -> None:
    good = protoswarm.compile("(distance-to (= (id) 0))").to_bytes()
    path = tmp_path / "cut.psb"
    path.write_bytes(good[:cut] + (struct.pack("<I", 0xDEADBEEF) if cut == -1 else b""))
    r = psc("disasm", str(path))
    assert_clean_failure(r)
    assert len(r.stderr.splitlines()) == 1 and str(path) in r.stderr


def test_psc_disasm_of_a_directory(tmp_path: Path) -> None:
    r = psc("disasm", str(tmp_path))
    assert_clean_failure(r)
    assert r.stderr.splitlines() == [f"psc: error: cannot read {tmp_path}: Is a directory"]
    assert os.path.isdir(tmp_path)
