"""The fuzzing harnesses (tests/fuzz/, docs/reliability.md "Fuzzing") kept alive: each runs its
seed corpus and then a bounded number of inputs (RUNS, a fixed libFuzzer seed), and must find
nothing; the runner must catch and save a crash; the committed seeds must still be valid
inputs; the expected errors are told from crashes as tests/fuzz/expected.py says."""

from __future__ import annotations

import argparse
import importlib.util
import shutil
import struct
import subprocess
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
    if str(FUZZ) not in sys.path:
        sys.path.insert(0, str(FUZZ))  # the harnesses import expected
    spec = importlib.util.spec_from_file_location(f"fuzz_{name}", FUZZ / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # as import does, for dataclasses and pickling
    spec.loader.exec_module(module)
    return module


runner = _module("run")
expected = _module("expected")


def _harness(name: str):
    spec = importlib.util.spec_from_file_location(f"fuzz_py_{name}", FUZZ / "py" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module
NAMES = [h.name for h in runner.HARNESSES]


def _psb(debug: bytes) -> bytes:
    """A valid program with `debug` as its debug section (the VM reads none of it)."""
    from protoswarm.compiler import compile_source

    data = bytearray(compile_source("(id)", "x.proto").to_bytes(strip=True))
    data[3] |= 1
    return bytes(data) + debug


# Crashes the fuzzers found (harness: [(what the crash said, the smallest input that showed it)]),
# all of issue 11's classes, all fixed: each is an expected error now (a line psc can print),
# test_found_crashes_are_errors_now. A new crash goes here with its fix.
FOUND = {
    "compile": [
        (r"OverflowError: float too large to pack", lambda: b"(+ 1e39)"),
        (r"RecursionError: maximum recursion depth", lambda: b"(max " + b"1 " * 300 + b")"),
        (r"RecursionError: maximum recursion depth", lambda: b"(+ 1 " * 300 + b")" * 300),
    ],
    "psb": [
        (r"AttributeError: '\w+' object has no attribute 'get'", lambda: _psb(b"null")),
        (r"AttributeError: '\w+' object has no attribute 'get'", lambda: _psb(b"[]")),
        (r"ValueError: (not enough|too many) values to unpack", lambda: _psb(b'{"lines": [[0]]}')),
        (r"IndexError: tuple index out of range", lambda: _psb(b'{"lines": [[0, -1, 1, 1]]}')),
        (r"TypeError: '<' not supported between instances", lambda: _psb(b'{"lines": [[0, "a", 1, 1]]}')),
        (r"RecursionError: maximum recursion depth", lambda: _psb(b"[" * 100000 + b"]" * 100000)),
    ],
}


def _args(work: Path, out: Path, runs: int, ignore: tuple[str, ...] = ()) -> argparse.Namespace:
    return argparse.Namespace(work=str(work), out=str(out), runs=runs, seconds=None, ignore=list(ignore))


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


@pytest.mark.parametrize("name, what, make", [pytest.param(n, w, m, id=f"{n}-{i}") for n, cases in FOUND.items()
                                              for i, (w, m) in enumerate(cases)])
def test_found_crashes_are_errors_now(name, what, make):
    """Each crash the fuzzers found is an error psc can print now (expected.run raises on any other)."""
    _needs("py")
    expected.run(_harness(name).one_input, make())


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


UNVERIFIED = r"""
#include <stdio.h>
#include <string.h>
#include "ps_vm.h"
#include "opcodes.h"
/* A program that never went through the verifier: GETREP SLOT; RET, with one state slot. */
static uint64_t vm_mem[512], sc_mem[512];
int main(void) {
    static const uint8_t code[] = { PS_OP_GETREP, SLOT, PS_OP_RET };
    static const ps_hal hal;
    ps_program p;
    ps_vm *vm;
    ps_scratch *sc;
    memset(&p, 0, sizeof p);
    p.code = code;
    p.code_len = sizeof code;
    p.nstate = p.out_width = p.max_stack = 1;
    vm = ps_vm_init(vm_mem, sizeof vm_mem, &p, 0, 1);
    sc = ps_scratch_init(sc_mem, sizeof sc_mem, &p, 1);
    printf("%s\n", ps_status_name(ps_vm_round(vm, sc, &hal, NULL, 100)));
    return 0;
}
"""


@pytest.mark.parametrize("slot, checked, ok", [(0, True, True), (1, False, True), (1, True, False)])
def test_the_fuzzing_build_checks_slots_the_verifier_should_have_refused(tmp_path, slot, checked, ok):
    """State slot 1 of a program with one is stamp 0, inside the robot's own memory, where
    AddressSanitizer sees nothing: an ordinary build runs it; a PS_CHECKED build (the fuzzers')
    stops at the assertion, so a verifier that let such a slot through is found."""
    cc = shutil.which("cc") or shutil.which("clang")
    if cc is None:
        pytest.skip("no C compiler")
    (tmp_path / "unverified.c").write_text(UNVERIFIED)
    exe = tmp_path / "unverified"
    srcs = sorted(str(p) for p in (ROOT / "vm").glob("*.c"))
    subprocess.run([cc, "-std=c99", "-O1", f"-I{ROOT / 'vm'}", f"-DSLOT={slot}", *(["-DPS_CHECKED"] if checked else []),
                    str(tmp_path / "unverified.c"), *srcs, "-lm", "-o", str(exe)], check=True)
    r = subprocess.run([str(exe)], capture_output=True, text=True, timeout=60)
    if ok:
        assert r.returncode == 0 and r.stdout == "PS_OK\n", (r.returncode, r.stdout, r.stderr)
    else:
        assert r.returncode != 0 and "PS_OK" not in r.stdout, (r.returncode, r.stdout)
        assert "Assertion" in r.stderr and "p->nstate" in r.stderr, r.stderr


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
