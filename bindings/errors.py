"""The one error a user meets: what they gave is wrong, or what they ask cannot be done.

Every library error of that kind derives from PscError (a World field, a scenario file, a
layout, a recording, ...), so `psc` reports them all in one place (compiler/psc.py's main) in
one format, `psc: error: MESSAGE` on stderr, with exit status `error.status`: 1, or 2 for a
UsageError (options that do not go together, as argparse's own usage errors). Compile errors
keep their own `file:line:col: error:` form (protoswarm.compiler.CompileErrors).
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Callable
from typing import Any

from .compiler.bytecode import BytecodeError
from .compiler.errors import CompileErrors


class PscError(Exception):
    """The user's input is wrong or the request cannot be done; the message is one line that
    names what was wrong (the option, the scenario file and key, the World field, the file)."""

    status = 1


class UsageError(PscError):
    """Options that do not go together (exit status 2)."""

    status = 2


class Parser(argparse.ArgumentParser):
    """argparse, its usage errors in psc's one format (after the usage line), exit status 2.
    Subcommands' parsers are of the same class."""

    def error(self, message: str) -> Any:
        self.print_usage(sys.stderr)
        self.exit(2, f"psc: error: {message}\n")


def handled(run: Callable[..., int], *args: Any) -> int:
    """run(*args)'s exit status, with what the user got wrong reported: the one place psc (and
    python -m protoswarm.sim.cli.record) turns errors into messages. BytecodeError is the
    compiler's reader's (compiler/bytecode.py), reported as a PscError is."""
    try:
        return run(*args)
    except CompileErrors as e:
        print(e.format(), file=sys.stderr)
        n = len(e.errors)
        print(f"{n} error{'s' if n != 1 else ''}", file=sys.stderr)
        return 1
    except (PscError, BytecodeError) as e:
        print(f"psc: error: {e}", file=sys.stderr)
        return e.status if isinstance(e, PscError) else 1  # a LoadError's .status is the VM's
    except BrokenPipeError:  # stdout closed early (| head): nothing more to say
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # and nothing at exit's flush
        return 0
    except KeyboardInterrupt:
        return 130
