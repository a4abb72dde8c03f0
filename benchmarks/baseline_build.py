"""The hand-written distance-to loop (baseline.c), built for the benchmark alone.

The simulator's extension does not carry it: bench_sim.py builds baseline.c, with the engine's
thread pool (sim/engine/pool.c) it runs on, into its own small cffi module under build/bench/,
once per change of those sources, and imports it from there.
"""

from __future__ import annotations

import hashlib
import importlib
import sys
from pathlib import Path

from cffi import FFI

ROOT = Path(__file__).resolve().parent.parent
SOURCES = [ROOT / "benchmarks" / "baseline.c", ROOT / "sim" / "engine" / "pool.c"]
HEADERS = [ROOT / "sim" / "engine" / "pool.h", ROOT / "benchmarks" / "baseline.h"]
CFLAGS = ["-std=c99", "-O3", "-ffp-contract=off", "-Wall", "-Wextra", "-Werror", "-pthread"]


def load():
    """The module: its lib (ps_baseline_run, and its own ps_pool_create/ps_pool_destroy) and ffi."""
    sys.path.insert(0, str(ROOT / "bindings"))
    try:
        from ffi_build import cdef_of_header
    finally:
        sys.path.pop(0)
    digest = hashlib.sha256(b"".join(p.read_bytes() for p in SOURCES + HEADERS)).hexdigest()[:12]
    name = f"_baseline_{digest}"
    out = ROOT / "build" / "bench"
    out.mkdir(parents=True, exist_ok=True)
    if not any(out.glob(f"{name}*.so")):
        ffi = FFI()
        ffi.cdef("\n".join(cdef_of_header(h.read_text()) for h in HEADERS))
        ffi.set_source(name, '#include "baseline.h"\n', sources=[str(p) for p in SOURCES],
                       include_dirs=[str(ROOT / "benchmarks"), str(ROOT / "sim" / "engine")],
                       extra_compile_args=CFLAGS, extra_link_args=["-pthread"])
        ffi.compile(tmpdir=str(out), verbose=False)
    sys.path.insert(0, str(out))
    try:
        return importlib.import_module(name)
    finally:
        sys.path.pop(0)
