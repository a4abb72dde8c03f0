"""The one error a user meets: what they gave is wrong, or what they ask cannot be done.

Every library error of that kind derives from PscError (a World field, a scenario file, a
layout, a recording, ...), so `psc` reports them all in one place (compiler/psc.py's main) in
one format, `psc: error: MESSAGE` on stderr, with exit status `error.status`: 1, or 2 for a
UsageError (options that do not go together, as argparse's own usage errors). Compile errors
keep their own `file:line:col: error:` form (protoswarm.compiler.CompileErrors).
"""

from __future__ import annotations


class PscError(Exception):
    """The user's input is wrong or the request cannot be done; the message is one line that
    names what was wrong (the option, the scenario file and key, the World field, the file)."""

    status = 1


class UsageError(PscError):
    """Options that do not go together (exit status 2)."""

    status = 2
