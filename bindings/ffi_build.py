"""How protoswarm._native is built: the cffi declarations, read from the real C headers.

The cdef is not typed twice: it is the text of hal/hal.h, vm/ps_vm.h, sim/engine/{neighbours,pool,world}.h and
the emulator's firmware_port/stats.h and firmware_port/emulator/emulator.h with
comments and preprocessor lines taken out (integer #defines kept), and the integer constants
of vm/ps_config.h, so enum values and struct layouts can never drift from the C. The C
sources are found by glob, so a new vm/*.c or sim/engine/*.c is compiled without editing this
file.

The project's own C is compiled with STRICT_CFLAGS by bindings/build_backend.py; the
wrapper cffi generates gets the compiler's defaults (it would not pass -pedantic -Werror).
"""

from __future__ import annotations

import importlib.util
import re
from pathlib import Path

from cffi import FFI

ROOT = Path(__file__).resolve().parent.parent
STRICT_CFLAGS = ["-std=c99", "-O3", "-fvisibility=hidden", "-ffp-contract=off",
                 "-Wall", "-Wextra", "-Werror", "-pedantic"]
SOURCE_DIRS = ("vm", "sim/engine", "firmware_port/emulator")
INCLUDE_DIRS = ("vm", "hal", "sim/engine", "firmware_port", "firmware_port/emulator")
# Headers whose declarations become the cdef, in dependency order.
CDEF_HEADERS = ("hal/hal.h", "vm/ps_vm.h", "sim/engine/neighbours.h", "sim/engine/pool.h", "sim/engine/world.h",
                "firmware_port/stats.h", "firmware_port/emulator/emulator.h")
CONFIG_HEADER = "vm/ps_config.h"  # only its integer constants

_COMMENT = re.compile(r"/\*.*?\*/|//[^\n]*", re.S)
_DEFINE = re.compile(r"#\s*define\s+(\w+)\s+(.+)$")
_INT_LITERAL = re.compile(r"-?(0[xX][0-9a-fA-F]+|\d+)[uUlL]*")
_INT_EXPR = re.compile(r"[\s0-9a-fA-FxXuUlL()+\-*/<>|&~]+")


def _clean(text: str) -> list[str]:
    text = text.replace("\\\n", " ")
    return _COMMENT.sub(" ", text).splitlines()


def _define(line: str) -> str | None:
    """A #define cffi can take: a literal as is, an integer expression as `...` (read from C)."""
    m = _DEFINE.match(line.strip())
    if not m or "(" in m.group(1):
        return None
    name, body = m.group(1), m.group(2).strip()
    if _INT_LITERAL.fullmatch(body):
        return f"#define {name} {body}"
    if _INT_EXPR.fullmatch(body) and re.search(r"\d", body):
        return f"#define {name} ..."
    return None


def cdef_of_header(text: str) -> str:
    """A header's declarations for cffi: everything but comments and preprocessor lines."""
    out = []
    for line in _clean(text):
        if line.strip().startswith("#"):
            d = _define(line)
            if d:
                out.append(d)
        elif line.strip():
            out.append(line)
    return "\n".join(out)


def constants_of_header(text: str) -> str:
    """Only the integer #defines of a header (for config headers full of macros)."""
    return "\n".join(d for line in _clean(text) if line.strip().startswith("#") and (d := _define(line)))


def cdef(root: Path = ROOT) -> str:
    parts = []
    config = root / CONFIG_HEADER
    if config.is_file():
        parts.append(constants_of_header(config.read_text(encoding="utf-8")))
    for h in CDEF_HEADERS:
        parts.append(cdef_of_header((root / h).read_text(encoding="utf-8")))
    return "\n".join(parts)


def strict_sources(root: Path = ROOT) -> list[str]:
    """The project's C files, relative to the root (setuptools wants relative paths)."""
    return sorted(str(p.relative_to(root)) for d in SOURCE_DIRS for p in (root / d).glob("*.c"))


def unicorn_include() -> str:
    """unicorn's C headers, from the unicorn package (a build requirement): the emulator is
    built against the header of the library it loads at run time (firmware_port/emulator/)."""
    spec = importlib.util.find_spec("unicorn")
    if spec is None or not spec.submodule_search_locations:
        raise RuntimeError("building protoswarm needs the unicorn package (pip install unicorn)")
    return str(Path(list(spec.submodule_search_locations)[0]) / "include")


def headers(root: Path = ROOT) -> list[str]:
    return sorted(str(p.relative_to(root)) for d in INCLUDE_DIRS for p in (root / d).glob("*.h"))


ffibuilder = FFI()
ffibuilder.cdef(cdef())
ffibuilder.set_source(
    "protoswarm._native",
    '#include "ps_vm.h"\n#include "world.h"\n#include "stats.h"\n#include "emulator.h"\n',
    sources=strict_sources(),
    include_dirs=[*INCLUDE_DIRS, unicorn_include()],
    depends=headers(),
    extra_compile_args=["-ffp-contract=off"],
    extra_link_args=["-pthread", "-ldl"],
)

