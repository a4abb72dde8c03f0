"""psc's one top-level handler (bindings/errors.py's handled): whatever is left becomes one line
and an exit status, never a traceback. Failures are injected into a real psc process by
replacing a function before main() runs, not left in the code."""

from __future__ import annotations

import os
import pty
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import protoswarm

LINE = "(please report; PSC_DEBUG=1 shows the traceback)"
# stdout buffered as a user's is (PYTHONUNBUFFERED would hide the interpreter's exit flush)
ENV = {k: v for k, v in os.environ.items() if k not in ("PSC_DEBUG", "PYTHONUNBUFFERED")}


def psc_with(patch: str, *argv: str, debug: bool = False, module: str = "protoswarm.psc",
             **kw) -> subprocess.CompletedProcess:
    """psc (or another entry point's main) in a fresh interpreter, after `patch` ran there."""
    env = dict(ENV)
    if debug:
        env["PSC_DEBUG"] = "1"
    code = f"import sys, importlib\n{patch}\nsys.exit(importlib.import_module({module!r}).main(sys.argv[1:]))"
    return subprocess.run([sys.executable, "-c", code, *argv], capture_output=True, text=True, timeout=300, env=env,
                          **kw)


@pytest.fixture(scope="module")
def psb(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("p") / "d.psb"
    path.write_bytes(protoswarm.compile("(distance-to (= (id) 0))").to_bytes())
    return path


def raising(what: str) -> str:
    return f"from protoswarm import psc\ndef boom(*a, **k):\n    raise {what}\npsc.listing = boom\n"


def test_an_exception_left_over_is_one_line_and_status_70(psb):
    done = psc_with(raising("ZeroDivisionError('division by zero')"), "disasm", str(psb))
    assert done.returncode == 70
    assert done.stderr == f"psc: internal error: ZeroDivisionError: division by zero {LINE}\n"
    assert done.stdout == ""


def test_psc_debug_shows_the_traceback(psb):
    done = psc_with(raising("ZeroDivisionError('division by zero')"), "disasm", str(psb), debug=True)
    assert done.returncode == 70
    assert done.stderr.startswith("Traceback (most recent call last):") and "in boom" in done.stderr
    assert done.stderr.endswith(f"psc: internal error: ZeroDivisionError: division by zero {LINE}\n")


def test_an_internal_error_is_one_short_line_whatever_its_message(psb):
    done = psc_with(raising("RuntimeError('first\\nsecond ' + 'x' * 5000)"), "disasm", str(psb))
    assert done.returncode == 70 and done.stderr.count("\n") == 1
    assert done.stderr.startswith("psc: internal error: RuntimeError: first second xxx") and len(done.stderr) < 600


def test_an_error_raised_while_the_parser_is_built_is_handled_too():
    patch = ("from protoswarm.sim.cli import options\ndef boom(parser):\n    raise KeyError('sim options')\n"
             "options.add_arguments = boom\n")
    done = psc_with(patch, "disasm", "x.psb")
    assert done.returncode == 70 and done.stderr == f"psc: internal error: KeyError: 'sim options' {LINE}\n"


def test_out_of_memory_is_a_clear_line(psb):
    done = psc_with(raising("MemoryError()"), "disasm", str(psb))
    assert (done.returncode, done.stderr) == (1, "psc: error: out of memory\n")
    real = psc_with("from protoswarm import psc\npsc.listing = lambda bc: bytearray(1 << 62)\n",
                    "disasm", str(psb))  # an allocation no machine has
    assert (real.returncode, real.stderr) == (1, "psc: error: out of memory\n")


def test_ctrl_c_is_status_130_without_a_traceback(psb):
    done = psc_with(raising("KeyboardInterrupt"), "disasm", str(psb))
    assert (done.returncode, done.stderr) == (130, "")
    debug = psc_with(raising("KeyboardInterrupt"), "disasm", str(psb), debug=True)
    assert debug.returncode == 130 and "Traceback" in debug.stderr


def test_usage_errors_and_user_errors_keep_their_statuses(psb, tmp_path):
    usage = psc_with("", "sim", "--rounds")
    assert usage.returncode == 2 and usage.stderr.endswith("psc: error: argument --rounds: expected one argument\n")
    missing = psc_with("", "disasm", str(tmp_path / "none.psb"))
    assert missing.returncode == 1 and missing.stderr.startswith("psc: error: cannot read")
    assert psc_with("", "--help").returncode == 0


def test_the_record_module_has_the_same_handler(tmp_path):
    patch = ("from protoswarm.sim.cli import record\ndef boom(*a, **k):\n    raise ValueError('bad')\n"
             "record.record = boom\n")
    done = psc_with(patch, "-e", "(id)", "-o", str(tmp_path / "r.rrd"), module="protoswarm.sim.cli.record")
    assert done.returncode == 70 and done.stderr == f"psc: internal error: ValueError: bad {LINE}\n"
    usage = psc_with("", "-o", "x.rrd", module="protoswarm.sim.cli.record")
    assert usage.returncode == 2 and "psc: error: give a program file or -e EXPR" in usage.stderr


# a closed pipe ------------------------------------------------------------------------------

def piped(command: str) -> subprocess.CompletedProcess:
    """`command | head -c 100` in bash: psc's stderr, head's stdout."""
    return subprocess.run(["bash", "-c", f"set -o pipefail; {command} | head -c 100 >/dev/null; "
                           "echo ${PIPESTATUS[0]} >&2"], capture_output=True, text=True, timeout=300, env=ENV)


def psc_cmd(*argv: str) -> str:
    import shlex

    return " ".join(shlex.quote(a) for a in [sys.executable, "-m", "protoswarm.psc", *argv])


BIG = "(tup " + " ".join(f"(sin (* (id) {k % 100}.5))" for k in range(800)) + ")"  # a 190 KB listing


@pytest.fixture(scope="module")
def big_psb(tmp_path_factory) -> Path:
    """A program whose listing is far longer than a pipe holds (64 KiB)."""
    path = tmp_path_factory.mktemp("p") / "big.psb"
    path.write_bytes(protoswarm.compile(BIG).to_bytes())
    return path


@pytest.mark.parametrize("argv", [
    ("disasm", "BIG"),
    ("sim", "-e", "(distance-to (= (id) 0))", "--robots", "3000", "--rounds", "2", "--json", "-"),
    ("sim", "-e", "(distance-to (= (id) 0))", "--robots", "20", "--rounds", "20000", "--every", "1"),
    ("compile", "BIG.proto", "--listing", "-o", "OUT"),
])
def test_output_into_head_ends_quietly(argv, big_psb, tmp_path):
    (tmp_path / "BIG.proto").write_text(BIG)
    args = [str(big_psb) if a == "BIG" else str(tmp_path / a) if a in ("BIG.proto", "OUT") else a for a in argv]
    done = piped(psc_cmd(*args))
    assert "Exception ignored" not in done.stderr and "Traceback" not in done.stderr, done.stderr
    assert done.stderr.splitlines()[-1] == "0", done.stderr  # psc's exit status


@pytest.mark.parametrize("argv", [("disasm", "PSB"), ("sim", "PSB", "--robots", "3", "--rounds", "2"),
                                  ("sim", "PSB", "--robots", "3", "--rounds", "2", "--json", "-"), ("--help",)])
def test_a_pipe_closed_before_psc_writes(argv, psb):
    """Small outputs sit in stdout's buffer until the end: the flush that meets the closed pipe is
    psc's own, not the interpreter's at exit ("Exception ignored ... BrokenPipeError", status 120)."""
    read, write = os.pipe()
    os.close(read)
    try:
        done = subprocess.run([sys.executable, "-m", "protoswarm.psc", *(str(psb) if a == "PSB" else a
                                                                                 for a in argv)],
                              stdout=write, stderr=subprocess.PIPE, text=True, timeout=300, env=ENV)
    finally:
        os.close(write)
    assert (done.returncode, done.stderr) == (0, "")


def test_a_progress_bar_and_a_closed_stdout(tmp_path):
    """stderr a terminal (so the bar draws), stdout a pipe closed after the first line."""
    master, slave = pty.openpty()
    proc = subprocess.Popen([sys.executable, "-m", "protoswarm.psc", "sim", "-e", "(distance-to (= (id) 0))",
                             "--robots", "20", "--rounds", "5000", "--every", "1"],
                            stdout=subprocess.PIPE, stderr=slave, stdin=subprocess.DEVNULL, env=ENV)
    os.close(slave)
    assert proc.stdout is not None
    first = proc.stdout.readline()
    proc.stdout.close()
    code = proc.wait(timeout=300)
    seen = b""
    while True:
        try:
            chunk = os.read(master, 65536)
        except OSError:
            break
        if not chunk:
            break
        seen += chunk
    os.close(master)
    assert first.startswith(b"round ") and code == 0
    assert b"Traceback" not in seen and b"Exception ignored" not in seen and b"BrokenPipe" not in seen


@pytest.mark.parametrize("sig, status", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_real_signal_keeps_the_rounds_so_far_whole(tmp_path, sig, status):
    """Ctrl-C, or a kill: the CSV and the recording hold the rounds up to the stop, under their
    names; no temporary file is left and no JSON (that is the run's end)."""
    proc = subprocess.Popen([sys.executable, "-m", "protoswarm.psc", "sim", "-e", "(distance-to (= (id) 0))",
                             "--robots", "20", "--rounds", "10000000", "--csv", "r.csv", "--rerun", "r.rrd",
                             "--rerun-every", "100", "--json", "r.json"],
                            cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV,
                            restore_signals=True)
    try:
        while not any(p.name.endswith(".part.csv") and p.stat().st_size > 0 for p in tmp_path.iterdir()):
            assert proc.poll() is None, proc.communicate()
            time.sleep(0.05)  # until rows are written: the run is under way
        proc.send_signal(sig)
        out, err = proc.communicate(timeout=120)
    finally:
        proc.kill()
    assert (proc.returncode, err) == (status, "")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.csv", "r.rrd"]
    rows = (tmp_path / "r.csv").read_text().splitlines()
    assert rows[0].startswith("round,") and len(rows) > 2 and all(len(r.split(",")) == len(rows[0].split(","))
                                                                   for r in rows)
    from protoswarm.sim.recording import verify

    verify(tmp_path / "r.rrd")
