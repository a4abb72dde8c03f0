"""The compiler's warnings (docs/language.md section 11, "Replacing a library function"): a user
def that replaces a library function is said, at its name, with a note at the library's
definition and, for the functions the paper's text gets wrong here, what the library's does.
The claims the warnings make about the paper's text are checked by running it."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from test_errors import compile_text

import protoswarm
from protoswarm import layouts
from protoswarm.compiler import CompileErrors
from protoswarm.compiler.errors import LIBRARY, CompileWarning
from protoswarm.compiler.expand import library

PAPER_ELECT = "(def elect-leader (id) (= (rep minid id (min-hood (nbr minid))) id))\n"
PAPER_TIME = "(def time () (rep t 0 (max-hood (+ (nbr t) (nbr-lag)))))\n"


def outputs(src: str) -> np.ndarray:
    swarm = protoswarm.Swarm(protoswarm.compile(src), layouts.grid(25), comm_range=1.5, seed=1)
    swarm.run(30)
    return np.asarray(swarm.outputs)[:, 0]


def test_the_papers_elect_leader_is_warned_about_at_its_name_with_the_library_definition() -> None:
    c = protoswarm.compile(PAPER_ELECT + "(elect-leader (id))", "p.proto")
    assert len(c.warnings) == 1
    w = c.warnings[0]
    assert isinstance(w, CompileWarning) and str(w).startswith("p.proto:1:6: warning: 'elect-leader' replaces")
    assert (w.span.line, w.span.col, w.span.end_col) == (1, 6, 18)
    assert "outputs 0 at every robot" in w.message and "'(= (rep minid id" in w.message  # no Markdown backticks
    (note_span, note), = w.notes
    assert note_span == library()[0]["elect-leader"].span and note_span.file == LIBRARY
    assert note == "the library's 'elect-leader' is defined here"


def test_what_the_warnings_say_of_the_papers_text_is_what_it_does() -> None:
    # one grid of 25 robots, connected: the paper's elect-leader elects nobody, its time is -inf
    assert (outputs(PAPER_ELECT + "(elect-leader (id))") == 0).all()
    assert (outputs("(elect-leader (id))") == (np.arange(25) == 0)).all()  # the library's: robot 0 alone
    assert np.isneginf(outputs(PAPER_TIME + "(time)")).all()
    assert np.isfinite(outputs("(time)")).all() and (outputs("(time)") > 0).all()
    assert "-inf for ever" in protoswarm.compile(PAPER_TIME + "(time)").warnings[0].message


def test_a_function_without_a_difference_to_tell_is_still_said_to_be_replaced() -> None:
    c = protoswarm.compile("(def vdot (a b) 0)\n(vdot 1 2)", "p.proto")
    assert [str(w) for w in c.warnings] == ["p.proto:1:6: warning: 'vdot' replaces the library function of that "
                                            "name for this program"]


def test_a_program_that_replaces_nothing_has_no_warning() -> None:
    assert protoswarm.compile("(def my-f (x) x)\n(my-f (distance-to (= (id) 0)))").warnings == ()


def test_warnings_found_before_an_error_are_carried_by_the_errors() -> None:
    with pytest.raises(CompileErrors) as e:
        protoswarm.compile(PAPER_TIME + "(time 1 2)", "p.proto")
    assert [w.message.split(";")[0] for w in e.value.warnings] == [
        "'time' replaces the library function of that name for this program"]
    assert len(e.value.errors) == 1


def test_psc_compile_prints_warnings_like_errors_and_succeeds(tmp_path: Path) -> None:
    r = compile_text(tmp_path, "; the paper's\n" + PAPER_TIME + "(time)")
    assert r.returncode == 0, r.stderr
    lines = r.stderr.splitlines()
    assert lines[0].startswith("prog.proto:2:6: warning: 'time' replaces the library function of that name")
    assert lines[1:3] == ["  " + PAPER_TIME.strip(), "       ^~~~"]
    assert lines[3].startswith(f"{LIBRARY}:") and lines[3].endswith(": note: the library's 'time' is defined here")
    assert lines[6] == "1 warning"
    assert lines[7].startswith("out.psb: ")
    assert (tmp_path / "out.psb").stat().st_size > 0
