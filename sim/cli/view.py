"""`psc view RUN.rrd [--web] [--port N]`: open a rerun recording (sim/recording.py) in the viewer.

The viewer is the `rerun` program that rerun-sdk installs: natively (a window), or with --web
its web viewer, served from the installed package (nothing is downloaded) on 127.0.0.1 only,
together with the gRPC server the page loads the recording from. bindings/psc.py owns the parser
and calls add_arguments(parser) and run(args); a bad file (not a recording, truncated or corrupt:
the whole file is read first, recording.verify) or a busy port is a PscError (exit 1), a bad
--port a UsageError (exit 2).
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
from pathlib import Path
from urllib.parse import quote

from ...errors import PscError, UsageError
from ..recording import HOST, free_port, rerun_program, verify, wait_listening

DEFAULT_WEB_PORT = 9090
MAGIC = b"RRF"  # every .rrd starts with it (RRF2 in rerun 0.41)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("recording", metavar="RUN.rrd", help="a recording (psc sim --rerun RUN.rrd)")
    parser.add_argument("--web", action="store_true",
                        help=f"serve the web viewer on {HOST} (open the address it prints) instead of a window")
    parser.add_argument("--port", metavar="N", help=f"the web viewer's port (default {DEFAULT_WEB_PORT}; 0: any free)")


def check_recording(path: Path) -> None:
    try:
        with open(path, "rb") as f:
            head = f.read(len(MAGIC))
    except IsADirectoryError:
        raise PscError(f"cannot read {path}: it is a directory") from None
    except OSError as e:
        raise PscError(f"cannot read {path}: {e.strerror}") from None
    if head != MAGIC:
        raise PscError(f"{path} is not a rerun recording (.rrd)")
    verify(path)  # the whole file: a truncated or corrupt one is refused here, not served


def _port(text: str | None) -> int:
    if text is None:
        return DEFAULT_WEB_PORT
    try:
        port = int(text, 10)
    except ValueError:
        raise UsageError(f"--port must be a whole number, got {text!r}") from None
    if not 0 <= port <= 65535:
        raise UsageError(f"--port must be between 0 and 65535, got {port}")
    return port


def web_command(rerun: str, path: Path, web_port: int, grpc_port: int) -> list[str]:
    return [rerun, str(path), "--serve-web", "--bind", HOST, "--web-viewer-port", str(web_port),
            "--port", str(grpc_port), "--hide-welcome-screen"]


def viewer_url(web_port: int, grpc_port: int) -> str:
    return f"http://{HOST}:{web_port}/?url=" + quote(f"rerun+http://{HOST}:{grpc_port}/proxy", safe="")


def run(args: argparse.Namespace) -> int:
    if args.port is not None and not args.web:
        raise UsageError("--port needs --web")
    web_port = _port(args.port)
    path = Path(args.recording)
    check_recording(path)
    rerun = rerun_program()
    env = dict(os.environ)
    env.setdefault("RUST_LOG", "warn")
    if not args.web:
        if sys.platform.startswith("linux") and not (env.get("DISPLAY") or env.get("WAYLAND_DISPLAY")):
            raise PscError("no display for the viewer window: use psc view --web and open the address in a browser")
        return _wait(subprocess.Popen([rerun, str(path)], env=env))
    web_port = free_port(web_port)
    grpc_port = free_port(0)
    proc = subprocess.Popen(web_command(rerun, path, web_port, grpc_port), env=env)
    wait_listening(proc, (web_port, grpc_port), 30, "the rerun web viewer")
    print(f"psc view: serving {path} at {viewer_url(web_port, grpc_port)} (Ctrl-C stops)", file=sys.stderr,
          flush=True)
    return _wait(proc)


def _interrupt(signum: int, frame: object) -> None:
    raise KeyboardInterrupt


def _wait(proc: subprocess.Popen) -> int:
    """Wait for the viewer; Ctrl-C or SIGTERM stops it (and is a normal end)."""
    previous = signal.signal(signal.SIGTERM, _interrupt)
    try:
        code = proc.wait()
    except KeyboardInterrupt:
        proc.terminate()
        try:
            proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            proc.kill()
        return 0
    finally:
        signal.signal(signal.SIGTERM, previous)
    if code != 0:
        raise PscError(f"the rerun viewer exited with status {code}")
    return 0
