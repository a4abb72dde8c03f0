"""The fuzzing harnesses (tests/fuzz/, docs/reliability.md "Fuzzing") kept alive: each runs its
seed corpus and then a bounded number of inputs (RUNS, a fixed libFuzzer seed), and must find
nothing; the runner must catch and save a crash; the committed seeds must still be valid
inputs; the expected errors are told from crashes as tests/fuzz/expected.py says."""

from __future__ import annotations

import argparse
import importlib.util
import shutil
import struct
import sys
from pathlib import Path

import pytest

from protoswarm.compiler.bytecode import Bytecode, BytecodeError
from protoswarm.compiler.errors import CompileError, CompileErrors, Span
from protoswarm.errors import PscError
from protoswarm.native import Program

ROOT = Path(__file__).resolve().parent.parent
FUZZ = ROOT / "tests" / "fuzz"
RUNS = 2000


def _module(name: str):
    sys.path.insert(0, str(FUZZ))
    spec = importlib.util.spec_from_file_location(f"fuzz_{name}", FUZZ / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # as import does, for dataclasses and pickling
    spec.loader.exec_module(module)
    return module


runner = _module("run")
expected = _module("expected")
NAMES = [h.name for h in runner.HARNESSES]


def _args(work: Path, out: Path, runs: int) -> argparse.Namespace:
    return argparse.Namespace(work=str(work), out=str(out), runs=runs, seconds=None, ignore=[])


@pytest.fixture(scope="module")
def work(tmp_path_factory) -> Path:
    """One work folder for every harness here, so the VM's objects are compiled once."""
    return tmp_path_factory.mktemp("fuzz-work")


def _needs(kind: str) -> None:
    if kind == "c" and shutil.which("clang") is None:
        pytest.skip("no clang (make system installs it)")
    if kind == "py" and importlib.util.find_spec("atheris") is None:
        pytest.skip("no atheris (pip install -e '.[dev]')")


@pytest.mark.parametrize("name", NAMES)
def test_harness_runs_its_seeds_and_finds_nothing(work, tmp_path, name):
    h = next(h for h in runner.HARNESSES if h.name == name)
    _needs(h.kind)
    assert runner._files(h.seeds), f"{name} has no seeds"
    r = runner.fuzz(h, _args(work, tmp_path, RUNS))
    assert not r.not_run, r.not_run
    assert not r.crashes, r.line() + "\n" + "".join(p.read_text(errors="replace")[-3000:]
                                                    for p in (tmp_path / name).glob("log-*"))
    assert r.runs == RUNS and r.corpus > 0, r.line()


CANARY_PY = """
def one_input(data: bytes) -> None:
    if data.startswith(b"bo"):
        raise RuntimeError("canary")
"""
CANARY_C = """
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
int LLVMFuzzerTestOneInput(const uint8_t *d, size_t n) {
    if (n >= 2 && d[0] == 'b' && d[1] == 'o') abort();
    return 0;
}
"""


@pytest.mark.parametrize("kind", ["py", "c"])
def test_a_crash_is_reported_and_its_input_saved(work, tmp_path, kind):
    """A harness that crashes on inputs starting "bo" (and a seed "boom"): the runner reports a
    crash with what it was, and saves the input under OUT/NAME/, not in the source tree."""
    _needs(kind)
    (tmp_path / "seeds").mkdir()
    (tmp_path / "seeds" / "boom").write_bytes(b"boom")
    if kind == "py":
        (tmp_path / "canary.py").write_text(CANARY_PY)
        h = runner.Harness("canary_py", "py", (str(tmp_path / "seeds" / "*"),), target=str(tmp_path / "canary.py"))
    else:
        (tmp_path / "canary.c").write_text(CANARY_C)
        h = runner.Harness("canary_c", "c", (str(tmp_path / "seeds" / "*"),), (str(tmp_path / "canary.c"),))
    r = runner.fuzz(h, _args(work, tmp_path / "out", 100))
    assert len(r.crashes) == 1, r.line()
    path, what = r.crashes[0]
    assert path.parent == tmp_path / "out" / h.name and path.name.startswith("crash-")
    assert path.read_bytes().startswith(b"bo")
    assert what == ("RuntimeError: canary" if kind == "py" else "ERROR: libFuzzer: deadly signal"), what
    assert "CRASH" in r.line()


def test_the_seeds_are_valid_inputs():
    """Each compiled seed loads in the VM and in the reader (after a format change: run
    python tests/fuzz/seeds.py); each packet seed decodes."""
    from protoswarm.firmware.emulated import encode_packet

    seeds = FUZZ / "corpus"
    psbs = sorted((seeds / "psb").glob("*.psb"))
    assert len(psbs) >= 10
    for p in psbs:
        data = p.read_bytes()
        Program(data)
        Bytecode.from_bytes(data)
    packets = sorted((seeds / "packet").iterdir())
    assert packets
    for p in packets:
        data = p.read_bytes()
        n, pkt = data[0], data[2:]
        exports = [x for (x,) in struct.iter_unpack("<f", pkt[13:-2])]
        assert len(exports) == n
        assert encode_packet(0x5EEDC0DE, int.from_bytes(pkt[5:9], "little"), int.from_bytes(pkt[9:11], "little"),
                             exports) == pkt, p.name


def _raises(exc: BaseException):
    def one_input(data: bytes) -> None:
        raise exc
    return one_input


SPAN = Span("f.proto", 1, 2, 1, 3)


@pytest.mark.parametrize("exc", [PscError("x.csv:2: expected 'x,y'"), CompileErrors([CompileError(SPAN, "bad")], {}),
                                 BytecodeError("truncated")])
def test_expected_errors_are_absorbed(exc):
    expected.run(_raises(exc), b"")


@pytest.mark.parametrize("exc, what", [
    (RecursionError("maximum recursion depth exceeded"), RecursionError),
    (OverflowError("float too large"), OverflowError),
    (PscError("two\nlines"), expected.Crash),
    (PscError(""), expected.Crash),
    (CompileErrors([CompileError(None, "no place")], {}), expected.Crash),
    (CompileErrors([], {}), expected.Crash),
])
def test_anything_else_is_a_crash(exc, what):
    with pytest.raises(what):
        expected.run(_raises(exc), b"")
