"""What a source file may hold, and the message for what it may not (docs/language.md, "Source
text" and "Limits"): comments, a byte order mark, control characters, encodings, float32 literals,
parameters with defaults; errors inside the library reported at the user's call; long lines and
many errors kept readable. Each through psc (the message, the exit status) or the value."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from test_errors import assert_clean_failure, compile_text, psc

import protoswarm
from protoswarm.compiler import CompileErrors, compile_file, compile_source


def value(src: str):
    swarm = protoswarm.Swarm(protoswarm.compile(src), [(0.0, 0.0), (1.0, 0.0)], comm_range=1.5)
    swarm.run(2)
    return swarm.value(0)


def first_error(r) -> str:
    return next(ln for ln in r.stderr.splitlines() if ": error: " in ln)


# ---- comments ----------------------------------------------------------------------------------

def test_an_unterminated_block_comment_is_reported_where_it_opens(tmp_path: Path) -> None:
    r = compile_text(tmp_path, "(+ 1 2)\n  #| (+ 3 4)\n")
    assert_clean_failure(r)
    assert first_error(r) == "prog.proto:2:3: error: unterminated block comment: no '|#' closes this '#|'"


def test_parentheses_of_every_kind_inside_block_comments(tmp_path: Path) -> None:
    r = compile_text(tmp_path, "#| ) ( ((\n ) |# (+ 1 #| ( |# 2) ; )\n#|)|#")
    assert r.returncode == 0, r.stderr
    assert value("#| ) ( ((\n ) |# (+ 1 #| ( |# 2) ; )\n#|)|#") == 3.0


# ---- characters and encodings ------------------------------------------------------------------

def test_a_byte_order_mark_is_skipped(tmp_path: Path) -> None:
    (tmp_path / "bom.proto").write_bytes(b"\xef\xbb\xbf(+ 1 2)")
    r = psc("compile", "bom.proto", "-o", "out.psb", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    (tmp_path / "bom2.proto").write_bytes(b"\xef\xbb\xbf(+ 1 q)")  # columns are counted without it
    r = psc("compile", "bom2.proto", "-o", "out.psb", cwd=tmp_path)
    assert_clean_failure(r)
    assert r.stderr.splitlines()[:3] == ["bom2.proto:1:6: error: unknown name 'q'", "  (+ 1 q)", "       ^"]


@pytest.mark.parametrize(("text", "col", "message"), [
    ("(+ 1\x00 2)", 5, "NUL byte in source (is the file UTF-16 or binary?)"),
    ("(+ 1 2)\x07", 8, "control character U+0007 in source"),
    ("(+ 1\x1b[0m 2)", 5, "control character U+001B in source"),
    ("(+ 1 2\x7f)", 7, "control character U+007F in source"),
])
def test_control_characters_are_reported_at_their_place(tmp_path: Path, text: str, col: int, message: str) -> None:
    r = compile_text(tmp_path, text)
    assert_clean_failure(r)
    assert first_error(r) == f"prog.proto:1:{col}: error: {message}"
    assert r.stderr.splitlines()[-1] == "1 error"


def test_control_characters_in_comments_and_white_space_are_fine(tmp_path: Path) -> None:
    r = compile_text(tmp_path, "; \x00 \x07\n#| \x00 |#\t(+ 1\r\n\f 2)")
    assert r.returncode == 0, r.stderr


def test_a_form_feed_does_not_shift_the_excerpt(tmp_path: Path) -> None:
    r = compile_text(tmp_path, "(+ 1\f 2)\n(+ q 1)")  # \f is white space, not a line break
    assert_clean_failure(r)
    assert first_error(r).startswith("prog.proto:2:1: error: a program is one expression")


def test_a_file_that_is_not_utf8_is_named_with_the_place(tmp_path: Path) -> None:
    (tmp_path / "latin1.proto").write_bytes("(+ 1\n  (* 2 \xe9))".encode("latin-1"))
    r = psc("compile", "latin1.proto", cwd=tmp_path)
    assert_clean_failure(r)
    assert r.stderr.strip() == ("psc: error: cannot read latin1.proto: the file is not UTF-8 text: byte 0xe9 "
                                "cannot start or continue a character here (line 2, column 8)")
    with pytest.raises(CompileErrors) as e:
        compile_file(tmp_path / "latin1.proto")
    assert str(e.value.errors[0]).startswith(f"{tmp_path / 'latin1.proto'}:2:8: error: the file is not UTF-8")


# ---- numbers -----------------------------------------------------------------------------------

@pytest.mark.parametrize("literal", ["1e39", "-1e39", "3.5e38", "1e400", "340282356779733661637539395458142568448"])
def test_a_literal_beyond_float32_is_an_error_at_the_literal(literal: str) -> None:
    with pytest.raises(CompileErrors) as e:
        compile_source(f"(+ 1 {literal})", "p.proto")
    assert str(e.value.errors[0]) == (f"p.proto:1:6: error: number '{literal}' is beyond the range of float32, whose "
                                      "largest finite value is about 3.4028235e38 (for infinity write inf)")


def test_psc_sim_of_a_literal_beyond_float32(tmp_path: Path) -> None:
    r = psc("sim", "-e", "1e39", "--robots", "1", "--rounds", "1")
    assert_clean_failure(r)
    assert first_error(r).startswith("<-e>:1:1: error: number '1e39' is beyond the range of float32")


def test_literals_round_to_float32() -> None:
    assert value("3.4028235e38") == 3.4028234663852886e38  # the largest float32, the nearest to it
    assert value("3.40282356e38") == 3.4028234663852886e38  # still rounds to it, not up to inf
    assert value("1e-50") == 0.0  # underflow rounds to zero, as in C
    assert value("1e-45") == 1.401298464324817e-45  # the least subnormal


def test_constant_folding_is_float32_arithmetic_as_at_run_time() -> None:
    folded, at_run_time = value("(* 1e30 1e30)"), value("(* 1e30 (+ 1e30 (id)))")
    assert folded == at_run_time == math.inf
    assert value("(- (* 1e30 1e30) (* 1e30 1e30))") != value("(- (* 1e30 1e30) (* 1e30 1e30))")  # nan


# ---- definitions -------------------------------------------------------------------------------

def test_a_default_parameter_before_a_plain_one_is_an_error(tmp_path: Path) -> None:
    r = compile_text(tmp_path, "(def f ((x 1) y) y)\n(f 2)")
    assert_clean_failure(r)
    lines = r.stderr.splitlines()
    assert lines[0] == ("prog.proto:1:15: error: parameter 'y' has no default but follows 'x', which has one; "
                        "parameters with defaults come last")
    assert "prog.proto:1:10: note: 'x' has a default here" in lines
    r = compile_text(tmp_path, "((fun ((a 1) b) b) 2)")  # and in fun
    assert_clean_failure(r)
    assert first_error(r).startswith("prog.proto:1:14: error: parameter 'b' has no default")


def test_a_special_form_as_a_value(tmp_path: Path) -> None:
    r = compile_text(tmp_path, "(fold nbr 0 (tup 1))")
    assert_clean_failure(r)
    assert first_error(r) == "prog.proto:1:7: error: 'nbr' is a special form, not a value: write (nbr ...)"


def test_arity_messages_count_in_the_singular() -> None:
    with pytest.raises(CompileErrors) as e:
        compile_source("(loop)", "p.proto")
    assert str(e.value.errors[0]) == "p.proto:1:1: error: 'loop' takes at least 1 argument, got 0"


# ---- the library -------------------------------------------------------------------------------

def test_an_error_inside_the_library_is_reported_at_the_users_call(tmp_path: Path) -> None:
    r = compile_text(tmp_path, "(+ 1\n   (distance-to (tup 1 2)))")
    assert_clean_failure(r)
    lines = r.stderr.splitlines()
    assert lines[0] == ("prog.proto:2:4: error: a condition must be a number (a truth value), not a 2-tuple "
                        "(tup number number)")
    assert lines[1:3] == ["     (distance-to (tup 1 2)))", "     ^~~~~~~~~~~~~~~~~~~~~~~"]
    assert lines[3].startswith("<library>:") and lines[3].endswith(
        ": note: in library function 'distance-to', which this calls")
    assert lines[-1] == "1 error"


def test_a_library_error_through_a_library_call_names_the_users_call(tmp_path: Path) -> None:
    r = compile_text(tmp_path, "(cluster-to (tup 1 2))")  # cluster-to calls distance-to, which fails
    assert_clean_failure(r)
    assert first_error(r).startswith("prog.proto:1:1: error: ")
    assert "note: in library function 'cluster-to', which this calls" in r.stderr
    assert "<library>" not in first_error(r)


def test_a_user_override_the_library_calls_is_reported_in_the_library_call(tmp_path: Path) -> None:
    r = compile_text(tmp_path, "(def vlen (a b) a)\n(normalize (tup 3 4))")  # normalize calls (vlen v)
    assert_clean_failure(r)
    assert first_error(r) == "prog.proto:2:1: error: 'vlen' takes 2 argument(s), got 1"


# ---- many errors, long lines -------------------------------------------------------------------

def test_many_errors_are_counted_and_the_first_hundred_shown(tmp_path: Path) -> None:
    r = compile_text(tmp_path, "(tup" + " #q" * 5000 + ")")
    assert_clean_failure(r)
    lines = r.stderr.splitlines()
    assert sum(": error: " in ln for ln in lines) == 100
    assert lines[-2:] == ["(4900 more errors not shown)", "5000 errors"]
    assert max(len(ln) for ln in lines) < 200
