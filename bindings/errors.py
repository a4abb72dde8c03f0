"""The one error a user meets: what they gave is wrong, or what they ask cannot be done.

Every library error of that kind derives from PscError (a World field, a scenario file, a
layout, a recording, ...), so `psc` reports them all in one place (compiler/psc.py's main) in
one format, `psc: error: MESSAGE` on stderr, with exit status `error.status`: 1, or 2 for a
UsageError (options that do not go together, as argparse's own usage errors). Compile errors
keep their own `file:line:col: error:` form (protoswarm.compiler.CompileErrors). Anything else
that reaches handled() is a bug and is said so in one line, exit status 70 (PSC_DEBUG=1 for its
traceback); no command ever ends in a Python traceback.
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import traceback
import warnings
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


class ProtoswarmWarning(UserWarning):
    """Something the user most likely did not mean, which does not stop the run (robots told to
    move in a world where they cannot). The Python API raises it through `warnings`; psc prints it
    as one line, `psc: warning: MESSAGE`, and goes on (handled())."""


class Parser(argparse.ArgumentParser):
    """argparse, its usage errors in psc's one format (after the usage line), exit status 2.
    Subcommands' parsers are of the same class."""

    def error(self, message: str) -> Any:
        self.print_usage(sys.stderr)
        self.exit(2, f"psc: error: {message}\n")


INTERNAL = 70  # an exception no message was written for: a bug (sysexits.h's EX_SOFTWARE)
INTERRUPTED = 130  # Ctrl-C, as a shell reports a process that SIGINT stopped
TERMINATED = 143  # SIGTERM, likewise
LONGEST_LINE = 400  # characters of an internal error's text kept in its one line


def debugging() -> bool:
    """PSC_DEBUG=1 (any value but empty or 0): tracebacks are printed, not only the one line."""
    return os.environ.get("PSC_DEBUG", "") not in ("", "0")


def _show_warning(message: Warning | str, category: type[Warning], *rest: Any, **kw: Any) -> None:
    """psc's form of a warning: ours as `psc: warning: MESSAGE`, a library's with its category."""
    name = "" if issubclass(category, ProtoswarmWarning) else f"{category.__name__}: "
    _say(f"psc: warning: {name}{_one_line(message)}")


def _say(line: str) -> None:
    """One line on stderr, even when stderr is a closed pipe (then it is lost, as it must be)."""
    try:
        print(line, file=sys.stderr, flush=True)
    except (OSError, ValueError):
        pass


def _one_line(e: BaseException | str) -> str:
    text = " ".join(str(e).split()) or "(no message)"
    return text if len(text) <= LONGEST_LINE else text[:LONGEST_LINE] + " ..."


def _flush_stdout() -> None:
    """Flush stdout here, where a closed pipe is caught, not in the interpreter's exit flush
    (which would print "Exception ignored ... BrokenPipeError"); after a broken pipe, stdout
    goes to /dev/null so nothing at exit writes to it again."""
    try:
        sys.stdout.flush()
    except (BrokenPipeError, ValueError):
        _silence_stdout()


def _silence_stdout() -> None:
    try:
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    except (OSError, ValueError):
        pass


class Terminated(KeyboardInterrupt):
    """SIGTERM (`kill`, `timeout`), taken as Ctrl-C is: the outputs written so far are kept whole
    and nothing is left half-written; exit status 143."""


def _catch_sigterm() -> Any:
    """Make SIGTERM raise Terminated in this process (not in processes forked from it, which die
    of it as before); the handler it replaces, or None if it left it alone."""
    home = os.getpid()

    def on_sigterm(signum: int, frame: Any) -> None:
        if os.getpid() != home:  # a forked worker: the default, death by the signal
            signal.signal(signal.SIGTERM, signal.SIG_DFL)
            os.kill(os.getpid(), signal.SIGTERM)
            return
        raise Terminated

    try:
        if signal.getsignal(signal.SIGTERM) is not signal.SIG_DFL:
            return None
        return signal.signal(signal.SIGTERM, on_sigterm)
    except ValueError:  # not the main thread: signals are the main thread's
        return None


def handled(run: Callable[..., int], *args: Any) -> int:
    """run(*args)'s exit status, with whatever went wrong reported as one line on stderr: the
    one place psc (and python -m protoswarm.sim.cli.record) turns errors into messages and exit
    statuses. What the user got wrong (PscError, and BytecodeError, the compiler's reader's) is
    `psc: error: ...`, exit status 1 (2 for a UsageError); compile errors are listed as a C
    compiler lists them; stdout closed early (`| head`) ends the command quietly, exit status 0;
    Ctrl-C is exit status 130 and SIGTERM 143, both without a word; a MemoryError is
    `psc: error: out of memory`, exit status 1; any other exception is a bug: `psc: internal
    error: TYPE: MESSAGE (please report; PSC_DEBUG=1 shows the traceback)`, exit status 70. With
    PSC_DEBUG=1 the traceback of those last three is printed too."""
    previous = _catch_sigterm()
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("default", ProtoswarmWarning)  # each once, where it arose
            warnings.showwarning = _show_warning
            return run(*args)
    except CompileErrors as e:
        _say(e.format())
        n = len(e.errors)
        _say(f"{n} error{'s' if n != 1 else ''}")
        return 1
    except (PscError, BytecodeError) as e:
        _say(f"psc: error: {e}")
        return e.status if isinstance(e, PscError) else 1  # a LoadError's .status is the VM's
    except BrokenPipeError:  # stdout closed early (| head): nothing more to say
        _silence_stdout()
        return 0
    except KeyboardInterrupt as e:
        _traceback()
        return TERMINATED if isinstance(e, Terminated) else INTERRUPTED
    except MemoryError as e:
        _traceback()
        _say(f"psc: error: out of memory{': ' + _one_line(e) if str(e) else ''}")
        return 1
    except Exception as e:  # noqa: BLE001 - the one place every other exception ends
        _traceback()
        _say(f"psc: internal error: {type(e).__name__}: {_one_line(e)} (please report; PSC_DEBUG=1 shows the "
             "traceback)")
        return INTERNAL
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
        _flush_stdout()


def _traceback() -> None:
    if debugging():
        try:
            traceback.print_exc()
        except (OSError, ValueError):
            pass
