"""What a fuzzed Python front end may do with a bad input, in one place: raise one of the errors
a user is meant to meet, with a message `psc` can print. Anything else is a crash.

Expected (bindings/errors.py's handled() reports these as one line, exit status 1 or 2):
  PscError       the user's error in a file, option or value (ScenarioError, LayoutError,
                 FieldError, RecordingError, UsageError are PscErrors)
  CompileErrors  the source's errors, each with a file:line:col span
  BytecodeError  a .psb the reader or the VM refuses (LoadError is a BytecodeError)
and the message must be reportable: a PscError's or a BytecodeError's is one non-empty line;
CompileErrors render (errors.format()) and every one of them has a span.

A crash: any other exception (RecursionError, OverflowError, AssertionError, KeyError,
MemoryError, ...), or an expected one with a message that breaks those rules. Harnesses raise
Crash for a wrong answer they detect themselves (a compiled program the VM refuses, say).
"""

from __future__ import annotations

import os
import re
from collections.abc import Callable

from protoswarm.compiler.bytecode import BytecodeError
from protoswarm.compiler.errors import CompileErrors
from protoswarm.errors import PscError

EXPECTED = (PscError, CompileErrors, BytecodeError)


class Crash(AssertionError):
    """A harness's own check failed: the input gave a wrong answer, or an unreportable error."""


def reportable(e: BaseException) -> None:
    """Raise Crash unless the expected error e can be shown to a user as psc shows it."""
    if isinstance(e, CompileErrors):
        e.format()
        if not e.errors:
            raise Crash("CompileErrors with no error in it")
        for err in e.errors:
            if err.span is None:
                raise Crash(f"a compile error without a file:line:col: {err.message!r}")
        return
    message = str(e)
    if not message.strip() or "\n" in message:
        raise Crash(f"{type(e).__name__} with a message that is not one line: {message!r}")


# PS_FUZZ_IGNORE=REGEX: exceptions whose "Type: message" matches are absorbed too, to fuzz on
# past a defect already reported (run.py --ignore). Never set by the tests.
IGNORE = re.compile(os.environ["PS_FUZZ_IGNORE"]) if os.environ.get("PS_FUZZ_IGNORE") else None


def run(one_input: Callable[[bytes], None], data: bytes) -> None:
    """one_input(data), an expected error checked and absorbed; anything else propagates."""
    try:
        one_input(data)
    except EXPECTED as e:
        reportable(e)
    except Exception as e:
        if IGNORE is None or not IGNORE.search(f"{type(e).__name__}: {e}"):
            raise
