"""End to end: `psc view RUN.rrd --web` serves the rerun web viewer, headless Chromium (Debian's,
driven by Playwright) opens it, and a screenshot shows the robots in the colour of their LEDs.

Chromium renders WebGL with SwiftShader (no GPU). Without chromium or playwright the test skips,
except in CI (env CI set), where it fails: `make setup` installs both.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections import deque
from pathlib import Path

import numpy as np
import pytest

import protoswarm
from protoswarm import World
from protoswarm.sim import recording
from protoswarm.sim.cli import view

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--use-angle=swiftshader", "--enable-unsafe-swiftshader"]
GREEN = (0, 255, 0)   # every robot's LEDs: a colour the viewer's own interface never uses
ROBOTS = 36
SERVER_START_S = 60
DRAW_S = 150


def _require() -> None:
    missing = []
    if not os.access(CHROMIUM, os.X_OK):
        missing.append("Debian's chromium (apt-get install chromium; make setup does)")
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        missing.append("playwright (pip install -e '.[dev]')")
    try:
        import rerun  # noqa: F401
    except ImportError:
        missing.append("rerun-sdk")
    if missing:
        (pytest.fail if os.environ.get("CI") else pytest.skip)("the viewer test needs " + ", ".join(missing))


def green_blobs(png: bytes) -> tuple[int, int]:
    """(pixels of the LED colour, separate blobs of at least 12 such pixels) in a screenshot."""
    import io

    from PIL import Image

    rgb = np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(np.int32)
    mask = (rgb[..., 1] > 200) & (rgb[..., 0] < 60) & (rgb[..., 2] < 60)
    seen = np.zeros_like(mask)
    blobs = 0
    h, w = mask.shape
    for y, x in zip(*np.nonzero(mask)):
        if seen[y, x]:
            continue
        size, todo = 0, deque([(y, x)])
        seen[y, x] = True
        while todo:
            cy, cx = todo.popleft()
            size += 1
            for ny, nx in ((cy + 1, cx), (cy - 1, cx), (cy, cx + 1), (cy, cx - 1)):
                if 0 <= ny < h and 0 <= nx < w and mask[ny, nx] and not seen[ny, nx]:
                    seen[ny, nx] = True
                    todo.append((ny, nx))
        blobs += size >= 12
    return int(mask.sum()), blobs


def _serve(path: Path, port: int) -> tuple[subprocess.Popen, str, list[str]]:
    env = {**os.environ, "CI": "1", "RUST_LOG": "warn"}  # CI: the rerun binary sends no usage data
    proc = subprocess.Popen([sys.executable, "-m", "protoswarm.psc", "view", str(path), "--web",
                             "--port", str(port)], stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True, env=env, start_new_session=True)
    lines: list[str] = []
    found = threading.Event()

    def read() -> None:
        for line in proc.stderr:  # type: ignore[union-attr]
            lines.append(line.rstrip())
            if "psc view: serving" in line:
                found.set()

    threading.Thread(target=read, daemon=True).start()
    if not found.wait(SERVER_START_S):
        _stop(proc)
        pytest.fail(f"psc view --web did not start within {SERVER_START_S} s: " + "\n".join(lines[-20:]))
    url = next(line for line in lines if "psc view: serving" in line).split(" at ", 1)[1].split(" ")[0]
    return proc, url, lines


def _stop(proc: subprocess.Popen) -> None:
    """End the server: psc view and the rerun process it started (their own process group)."""
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGTERM)
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=10)
    try:
        os.killpg(proc.pid, signal.SIGKILL)  # anything of the group still left
    except ProcessLookupError:
        pass


def test_the_web_viewer_draws_the_robots(tmp_path):
    _require()
    from playwright.sync_api import sync_playwright

    program = protoswarm.compile("(all (rgb (tup 0 1 0)) (distance-to (= (id) 0)))")
    swarm = protoswarm.Swarm(program, World(layout="grid", robots=ROBOTS, sync=True, radius=0.25), seed=1)
    path = tmp_path / "run.rrd"
    recording.record(swarm, path, rounds=5)

    proc, url, lines = _serve(path, view.free_port(0))
    assert url.startswith(f"http://{view.HOST}:")
    shot = tmp_path / "viewer.png"
    best = (0, 0)
    try:
        with sync_playwright() as p, tempfile.TemporaryDirectory() as profile:
            browser = p.chromium.launch_persistent_context(
                profile, executable_path=CHROMIUM, headless=True, args=FLAGS,
                viewport={"width": 1280, "height": 800}, timeout=60_000)
            try:
                page = browser.new_page()
                page.goto(url, timeout=60_000)
                deadline = time.monotonic() + DRAW_S
                while time.monotonic() < deadline:
                    time.sleep(3)
                    png = page.screenshot(timeout=30_000)
                    shot.write_bytes(png)
                    best = max(best, green_blobs(png))
                    if best[1] >= ROBOTS * 3 // 4:
                        break
            finally:
                browser.close()
    finally:
        _stop(proc)
    assert best[1] >= ROBOTS * 3 // 4, (f"the viewer drew {best[1]} of {ROBOTS} robots ({best[0]} green pixels); "
                                        f"screenshot {shot}; server: " + "\n".join(lines[-20:]))
