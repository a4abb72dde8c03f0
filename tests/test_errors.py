"""psc's error reporting, as a user meets it: `file:LINE:COL: error: message`, the source line
and a caret under the culprit, exit status 1 and never a Python traceback; bad or truncated
bytecode for `psc disasm` and `psc sim` exits 1 with one clear line; usage errors exit 2."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

import protoswarm
from protoswarm.compiler.bytecode import Bytecode

PSC = [sys.executable, "-m", "protoswarm.psc"]


def psc(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([*PSC, *args], capture_output=True, text=True, cwd=cwd, timeout=60)


def compile_text(tmp_path: Path, text: str, name: str = "prog.proto") -> subprocess.CompletedProcess:
    (tmp_path / name).write_text(text)
    return psc("compile", name, "-o", "out.psb", cwd=tmp_path)


def assert_clean_failure(r: subprocess.CompletedProcess, status: int = 1) -> None:
    assert r.returncode == status, (r.returncode, r.stderr)
    assert "Traceback" not in r.stderr + r.stdout
    assert r.stderr.strip(), "no message"


# (source, line, col, text in the message, the caret's width)
CASES = [
    ("(distance-too (= (id) 0))", 1, 2,
     "unknown function 'distance-too' (did you mean 'distance-to' or 'paper-distance-to'?)", 12),
    ("(let ((x 1))\n  (+ x yy))", 2, 8, "unknown name 'yy'", 2),
    ("(distance-to 1 2)", 1, 1, "'distance-to' takes 1 argument, got 2", 17),
    ("(def f (a (b 1)) (+ a b))\n(f 1 2 3)", 2, 1, "'f' takes 1 to 2 arguments, got 3", 9),
    ("(sin)", 1, 1, "'sin' takes 1 argument, got 0", 5),
    ("(if (= (id) 0) 1 (tup 1 2))", 1, 1, "the branches of 'if' differ in shape", 27),
    ("(rep x 0 (tup x 1))", 1, 10, "rep's update gives a 2-tuple", 9),
    ("(rep x (tup 0 0) 1)", 1, 18, "rep's update gives a number", 1),
    ("(elt (tup 1 2) 5)", 1, 16, "index 5 is out of range", 1),
    ("(mov 1)", 1, 6, "'mov' takes a 2-tuple", 1),
    ("(+ 1 (nbr (id)))", 1, 6, "'nbr' is meaningful only inside a neighbourhood operation", 10),
    ("(nbr-range)", 1, 1, "'nbr-range' is meaningful only inside a neighbourhood operation", 11),
    ("(def f (x) (min-hood (nbr (f x))))\n(f 1)", 1, 6, "recursion through a neighbourhood operation: f -> f", 1),
    ("(def g (x) (rep y x (g y)))\n(g 1)", 1, 6, "recursion through rep: g -> g", 1),
    ("(+ 1 (* 2 3)", 1, 1, "'(' is never closed", 1),
    ("(+ 1 2))", 1, 8, "unexpected ')'", 1),
    ("(+ 1 #q)", 1, 6, "'#q'", 2),
    ("(+ 1 2..3)", 1, 6, "'2..3'", 4),
    ("(+ 1 2)\n(+ 3 4)", 2, 1, "a program is one expression, but this file has 2", 7),
    ("(def f (x) x)", 1, 1, "no expression", 1),
]


@pytest.mark.parametrize(("src", "line", "col", "text", "width"), CASES, ids=[c[3][:40] for c in CASES])
def test_compile_error_format(tmp_path: Path, src: str, line: int, col: int, text: str, width: int) -> None:
    r = compile_text(tmp_path, src)
    assert_clean_failure(r)
    lines = r.stderr.splitlines()
    head = f"prog.proto:{line}:{col}: error: "
    first = next((i for i, ln in enumerate(lines) if ln.startswith(head) and text in ln), None)
    assert first is not None, r.stderr
    src_line = src.splitlines()[line - 1]
    assert lines[first + 1] == "  " + src_line
    caret = lines[first + 2]
    assert caret == "  " + " " * (col - 1) + "^" + "~" * (width - 1), caret
    assert lines[-1] in ("1 error", f"{len([x for x in lines if ': error: ' in x])} errors")
    assert not (tmp_path / "out.psb").exists()


def test_recursion_error_names_a_longer_cycle(tmp_path: Path) -> None:
    r = compile_text(tmp_path, "(def g (x) (min-hood (nbr (f x))))\n(def f (x) (g x))\n(f 1)")
    assert_clean_failure(r)
    assert "g -> f -> g" in r.stderr or "f -> g -> f" in r.stderr


def test_every_error_is_reported_and_counted(tmp_path: Path) -> None:
    r = compile_text(tmp_path, "(+ a (* 2 b) (sqrt))")
    assert_clean_failure(r)
    assert "prog.proto:1:4: error: unknown name 'a'" in r.stderr
    assert "prog.proto:1:11: error: unknown name 'b'" in r.stderr
    assert "prog.proto:1:14: error: 'sqrt' takes 1 argument, got 0" in r.stderr
    assert r.stderr.splitlines()[-1] == "3 errors"


# Two independent errors that one pass finds: each pass reports both, with file:line:col.
PASSES = {
    "parse": ("(+ 1 #q\n   2..3)", [(1, 6, "unknown literal '#q'"), (2, 4, "bad number '2..3'")]),
    "expand": ("(+ a\n   (* 2 b))", [(1, 4, "unknown name 'a'"), (2, 9, "unknown name 'b'")]),
    "inline": ("(def f (g) (g g))\n(tup (f f) (1 2))",
               [(1, 12, "calls nest more than 64 deep while inlining (f -> f"),
                (2, 13, "this is not a function, so it cannot be called")]),
    "infer": ("(tup (elt (tup 1 2) 5)\n     (mov 1))",
              [(1, 21, "index 5 is out of range"), (2, 11, "'mov' takes a 2-tuple (tup number number), not a number")]),
    "lower": ("(tup (min-hood (rep x 0 (+ x (nbr 1))))\n     (max-hood (rnd 0 (nbr 1))))",
              [(1, 16, "a rep inside a neighbourhood operation cannot depend on the neighbours"),
               (2, 16, "'rnd' cannot be applied to a neighbour field here")]),
}


@pytest.mark.parametrize("stage", sorted(PASSES))
def test_each_pass_reports_every_error(tmp_path: Path, stage: str) -> None:
    src, want = PASSES[stage]
    r = compile_text(tmp_path, src)
    assert_clean_failure(r)
    heads = [ln for ln in r.stderr.splitlines() if ": error: " in ln]
    for (line, col, text), head in zip(want, heads):
        assert head.startswith(f"prog.proto:{line}:{col}: error: ") and text in head, r.stderr
    assert len(heads) == len(want) and r.stderr.splitlines()[-1] == f"{len(want)} errors", r.stderr


def test_an_error_does_not_bring_its_consequences(tmp_path: Path) -> None:
    """x's shape is unknown after the first error: using it is not a second one."""
    r = compile_text(tmp_path, "(let ((x (elt (tup 1) 5)))\n  (tup (mov x) (+ x 1) (if x 1 2)))")
    assert_clean_failure(r)
    assert "prog.proto:1:23: error: index 5 is out of range" in r.stderr
    assert r.stderr.splitlines()[-1] == "1 error", r.stderr


def test_parentheses_in_comments_are_not_counted(tmp_path: Path) -> None:
    r = compile_text(tmp_path, "; (\n#| ) (\n  ( |# (+ 1 #|(|# 2)")
    assert r.returncode == 0, r.stderr
    r = compile_text(tmp_path, "#| ( |# (+ 1 2")  # the control
    assert_clean_failure(r)
    assert "prog.proto:1:9: error: '(' is never closed" in r.stderr


def test_what_the_vm_cannot_encode_is_an_error_not_a_traceback(tmp_path: Path) -> None:
    r = compile_text(tmp_path, "(let ((x (id))) (tup" + " (id)" * 300 + "))")  # keeps 300 scalars over x: one byte
    assert_clean_failure(r)
    assert "prog.proto:1:1: error: the VM cannot encode this: SLIDE 300 1" in r.stderr


def test_more_than_255_scalars_are_dropped_in_steps() -> None:
    """SLIDE and POP drop at most 255 scalars; 300 take two instructions, not an error."""
    prog = protoswarm.compile("(all (tup" + " (id)" * 300 + ") 7)")
    swarm = protoswarm.Swarm(prog, [(0.0, 0.0), (1.0, 0.0)], comm_range=1.5)
    swarm.run(1)
    assert [swarm.value(i) for i in range(2)] == [7.0, 7.0]


def test_empty_file(tmp_path: Path) -> None:
    r = compile_text(tmp_path, "")
    assert_clean_failure(r)
    assert "prog.proto:1:1: error:" in r.stderr and "no expression" in r.stderr


@pytest.mark.parametrize("kind", ["missing", "directory", "not-utf8"])
def test_unreadable_source(tmp_path: Path, kind: str) -> None:
    path = tmp_path / "bad.proto"
    if kind == "directory":
        path.mkdir()
    elif kind == "not-utf8":
        path.write_bytes(b"\xff\xfe(+ 1 2)")
    r = psc("compile", str(path), "-o", str(tmp_path / "out.psb"))
    assert_clean_failure(r)
    assert "cannot read" in r.stderr and "bad.proto" in r.stderr


def test_good_program_still_compiles(tmp_path: Path) -> None:
    """The control: the same command on a correct program succeeds and writes the file."""
    r = compile_text(tmp_path, "(distance-to (= (id) 0))")
    assert r.returncode == 0, r.stderr
    assert Bytecode.from_bytes((tmp_path / "out.psb").read_bytes()).code


# ---- bad bytecode ------------------------------------------------------------------------------

def _good() -> bytes:
    return protoswarm.compile("(distance-to (= (id) 0))").to_bytes()


def _bad_files() -> dict[str, bytes]:
    good = _good()
    flipped = bytearray(good)
    flipped[12] ^= 0x40
    bc = protoswarm.compile("(distance-to (= (id) 0))").bytecode
    code = bytearray(bc.code)
    code[2] = 0xFF  # REPFRESH's jump target far beyond the code; the hash is recomputed
    jump = Bytecode(bytes(code), nstate=1, nexport=1, out_width=1, max_stack=3, max_fstack=2).to_bytes()
    return {
        "empty": (b"", "truncated"),
        "short-header": (good[:5], "truncated"),
        "truncated": (good[:20], "truncated"),
        "bad-magic": (b"XXXX" + good[4:], "not Protoswarm bytecode"),
        "text": (b"(distance-to (= (id) 0))\n", "not Protoswarm bytecode"),
        "corrupt": (bytes(flipped), "corrupt"),
        "bad-opcode": (Bytecode(bytes([0xEE, 0, 0]), out_width=1, max_stack=3).to_bytes(), "opcode"),
        "bad-jump": (jump, "jump"),
    }  # type: ignore[return-value]


BAD = _bad_files()


@pytest.mark.parametrize("name", sorted(BAD))
def test_psc_sim_rejects_bad_bytecode(tmp_path: Path, name: str) -> None:
    data, text = BAD[name]
    path = tmp_path / f"{name}.psb"
    path.write_bytes(data)
    r = psc("sim", str(path), "--robots", "3", "--rounds", "1")
    assert_clean_failure(r)
    assert len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert text.lower() in r.stderr.lower(), r.stderr


@pytest.mark.parametrize("name", [n for n in sorted(BAD) if n not in ("bad-jump",)])
def test_psc_disasm_rejects_bad_bytecode(tmp_path: Path, name: str) -> None:
    data, text = BAD[name]
    path = tmp_path / f"{name}.psb"
    path.write_bytes(data)
    r = psc("disasm", str(path))
    assert_clean_failure(r)
    assert len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert text.lower() in r.stderr.lower(), r.stderr
    assert str(path) in r.stderr


def test_psc_disasm_and_sim_of_a_missing_file(tmp_path: Path) -> None:
    for cmd in ("disasm", "sim"):
        r = psc(cmd, str(tmp_path / "nope.psb"))
        assert_clean_failure(r)
        assert "cannot read" in r.stderr


def test_good_bytecode_runs(tmp_path: Path) -> None:
    path = tmp_path / "good.psb"
    path.write_bytes(_good())
    r = psc("sim", str(path), "--robots", "4", "--layout", "grid", "--rounds", "8", "--comm-range", "1.5")
    assert r.returncode == 0, r.stderr
    d = psc("disasm", str(path))
    assert d.returncode == 0 and "FOLD" in d.stdout


# ---- usage -------------------------------------------------------------------------------------

@pytest.mark.parametrize("args", [(), ("frob",), ("compile",), ("compile", "x.proto", "--max-depth", "q"),
                                  ("compile", "x.proto", "--no-such-flag"), ("disasm",)])
def test_usage_errors_exit_2(tmp_path: Path, args: tuple[str, ...]) -> None:
    (tmp_path / "x.proto").write_text("1")
    r = psc(*args, cwd=tmp_path)
    assert_clean_failure(r, status=2)
    assert "usage:" in r.stderr


@pytest.mark.parametrize("args", [("--rounds", "x"), ("--robots", "0"), ("--comm-range", "-1"),
                                  ("--layout", "hexagonal")])
def test_bad_sim_options_exit_1(tmp_path: Path, args: tuple[str, ...]) -> None:
    (tmp_path / "x.proto").write_text("(id)")
    r = psc("sim", "x.proto", *args, cwd=tmp_path)
    assert_clean_failure(r)
    assert args[0] in r.stderr


def test_sim_needs_exactly_one_program(tmp_path: Path) -> None:
    (tmp_path / "x.proto").write_text("(id)")
    for args in (("sim",), ("sim", "x.proto", "-e", "(id)")):
        r = psc(*args, cwd=tmp_path)
        assert_clean_failure(r)


def test_sim_expression_with_an_error() -> None:
    r = psc("sim", "-e", "(+ 1 (nbr 2))", "--robots", "2", "--rounds", "1")
    assert_clean_failure(r)
    assert "<-e>:1:6: error: 'nbr' is meaningful only inside" in r.stderr
