"""Packaging: the wheel carries the C sources and the opcode table; the installed tools run."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

import protoswarm
import protoswarm.hal
import protoswarm.vm

ROOT = Path(__file__).resolve().parent.parent


def test_source_dirs_hold_the_c_sources():
    assert (protoswarm.vm.SOURCE_DIR / "opcodes.def").is_file()
    assert (protoswarm.vm.SOURCE_DIR / "ps_vm.h").is_file()
    assert list(protoswarm.vm.SOURCE_DIR.glob("*.c"))
    assert (protoswarm.hal.SOURCE_DIR / "hal.h").is_file()


def test_psc_help_runs():
    psc = shutil.which("psc", path=os.path.dirname(sys.executable)) or shutil.which("psc")
    assert psc, "the psc console script is not installed"
    r = subprocess.run([psc, "--help"], capture_output=True, text=True)
    assert r.returncode == 0 and "usage: psc" in r.stdout
    r = subprocess.run([psc, "sim", "--help"], capture_output=True, text=True)
    assert r.returncode == 0 and "--comm-range" in r.stdout and "--sync" in r.stdout


def test_the_version_is_the_packages_metadata():
    want = re.search(r'^version = "([^"]+)"$', (ROOT / "pyproject.toml").read_text(), re.M).group(1)
    assert protoswarm.__version__ == want
    psc = shutil.which("psc", path=os.path.dirname(sys.executable)) or shutil.which("psc")
    r = subprocess.run([psc, "--version"], capture_output=True, text=True)
    assert (r.returncode, r.stdout, r.stderr) == (0, f"psc (protoswarm) {want}\n", "")


def test_cdef_comes_from_the_headers():
    sys.path.insert(0, str(ROOT / "bindings"))
    try:
        import ffi_build
    finally:
        sys.path.pop(0)
    text = ffi_build.cdef(ROOT)
    for name in ("PS_ERR_PACKET", "PS_SENSE_COMM_RANGE", "PS_ACT_BLUE", "ps_world_run", "PS_ALIGN"):
        assert name in text
    from protoswarm._native import lib

    assert lib.PS_SENSE_COMM_RANGE == 4 and lib.PS_ACT_BLUE == 4  # the values hal.h fixes


@pytest.mark.skipif(os.environ.get("PROTOSWARM_SKIP_WHEEL") == "1", reason="PROTOSWARM_SKIP_WHEEL=1")
def test_wheel_contains_the_data_files(tmp_path):
    """Build a wheel from the checkout (with this interpreter's setuptools and cffi, no isolation)."""
    setuptools = pytest.importorskip("setuptools")
    if int(setuptools.__version__.split(".")[0]) < 70:
        pytest.skip(f"setuptools {setuptools.__version__} is older than the build needs (see the dev extra)")
    src = tmp_path / "src"
    shutil.copytree(ROOT, src, ignore=shutil.ignore_patterns(".venv", ".git", "build", "out", "*.so",
                                                             "__pycache__", "*.egg-info"))
    r = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q",
                        "-w", str(tmp_path / "dist"), str(src)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr[-3000:]
    (wheel,) = (tmp_path / "dist").glob("protoswarm-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    expected = {"protoswarm/vm/opcodes.def", "protoswarm/vm/ps_vm.h", "protoswarm/hal/hal.h",
                "protoswarm/sim/engine/world.h", "protoswarm/compiler/protoswarm.lark", "protoswarm/__init__.py",
                "protoswarm/sim/cli/simulate.py", "protoswarm/firmware/emulated.py",
                "protoswarm/firmware/emulator/emulator.c", "protoswarm/firmware/stats.h",
                "protoswarm/compiler/library.proto", "protoswarm/compiler/reference.json"}  # reference.py, hover
    expected |= {f"protoswarm/vm/{p.name}" for p in (ROOT / "vm").glob("*.c")}
    expected |= {f"protoswarm/sim/engine/{p.name}" for p in (ROOT / "sim" / "engine").glob("*.c")}
    assert expected <= names, expected - names
    assert any(n.startswith("protoswarm/_native") and n.endswith(".so") for n in names)


def test_the_shell_completes_psc_options(tmp_path):
    """What bash's completion hook (argcomplete's) asks psc, and what psc answers."""
    psc = shutil.which("psc", path=os.path.dirname(sys.executable)) or shutil.which("psc")
    answers = {}
    for line in ("psc sim --comm", "psc exp", "psc experiment fig2 --qu"):
        out = tmp_path / "completions"
        env = {**os.environ, "_ARGCOMPLETE": "1", "COMP_LINE": line, "COMP_POINT": str(len(line)),
               "_ARGCOMPLETE_STDOUT_FILENAME": str(out)}
        r = subprocess.run([psc], env=env, capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
        answers[line] = out.read_text().split("\v")
    assert [a.strip() for a in answers["psc sim --comm"]] == ["--comm-range"]
    assert [a.strip() for a in answers["psc exp"]] == ["experiment"]
    assert [a.strip() for a in answers["psc experiment fig2 --qu"]] == ["--quick", "--quiet"]
