"""The C VM builds cleanly for the SwarmBot's ARM7TDMI and for the host, strictly, and stays small.

The ARM build is the real target (arm-none-eabi-gcc, Thumb, -Os). Without the cross compiler the
ARM tests skip, except in CI (env CI set), where they fail.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
VM = ROOT / "vm"
STRICT = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-ffp-contract=off"]
ARM = ["-mthumb", "-mcpu=arm7tdmi", "-Os"]
ALLOC = {"malloc", "calloc", "realloc", "free", "longjmp", "setjmp", "_setjmp", "__longjmp_chk"}


def sources() -> list[Path]:
    srcs = sorted(VM.glob("*.c"))
    assert srcs, "no C sources in vm/"
    return srcs


def tool(name: str) -> str:
    path = shutil.which(name)
    if path is None:
        if os.environ.get("CI"):
            pytest.fail(f"{name} is required in CI")
        pytest.skip(f"{name} is not installed")
    return path


def compile_all(cc: str, flags: list[str], out: Path) -> list[Path]:
    objs = []
    for src in sources():
        obj = out / (src.stem + ".o")
        r = subprocess.run([cc, *flags, "-c", str(src), "-o", str(obj)], capture_output=True, text=True)
        assert r.returncode == 0, f"{src.name}:\n{r.stderr}"
        objs.append(obj)
    return objs


def sizes(size_tool: str, objs: list[Path]) -> dict[str, tuple[int, int, int]]:
    r = subprocess.run([size_tool, *map(str, objs)], capture_output=True, text=True, check=True)
    table = {}
    for line in r.stdout.splitlines()[1:]:
        text, data, bss, *_rest, name = line.split()
        table[Path(name).name] = (int(text), int(data), int(bss))
    return table


def undefined_symbols(nm_tool: str, objs: list[Path]) -> set[str]:
    r = subprocess.run([nm_tool, "-u", *map(str, objs)], capture_output=True, text=True, check=True)
    return {m.group(1) for m in re.finditer(r"^\s*U\s+(\S+)", r.stdout, re.M)}


def test_arm_cross_build_and_size(tmp_path):
    cc = tool("arm-none-eabi-gcc")
    size_tool = shutil.which("arm-none-eabi-size") or shutil.which("size")
    objs = compile_all(cc, [*ARM, *STRICT], tmp_path)
    table = sizes(size_tool, objs)
    total = sum(t for t, _, _ in table.values())
    print("\nARM7TDMI Thumb -Os .text bytes:")
    for name, (text, data, bss) in sorted(table.items()):
        print(f"  {name:<14}{text:>7}   data {data}  bss {bss}")
    print(f"  {'total':<14}{total:>7}")
    # no globals: nothing in .data or .bss
    assert all(d == 0 and b == 0 for _, d, b in table.values()), table
    assert total < 48 * 1024
    nm_tool = shutil.which("arm-none-eabi-nm")
    if nm_tool:
        assert not undefined_symbols(nm_tool, objs) & ALLOC


def test_arm_build_with_trace_and_checks(tmp_path):
    cc = tool("arm-none-eabi-gcc")
    compile_all(cc, [*ARM, *STRICT, "-DPS_TRACE=ps_port_trace", "-DPS_CHECKED", "-DPS_ALIGN=4u"], tmp_path)


def test_host_build_strict(tmp_path):
    cc = shutil.which("gcc") or shutil.which("cc")
    if cc is None:
        pytest.skip("no host C compiler")
    objs = compile_all(cc, [*STRICT, "-O2"], tmp_path)
    nm_tool = shutil.which("nm")
    if nm_tool:
        assert not undefined_symbols(nm_tool, objs) & ALLOC
    size_tool = shutil.which("size")
    if size_tool:
        # no writable globals: .data and .bss empty (.data.rel.ro holds the const name tables
        # of a position-independent build, which are read-only after relocation)
        for obj in objs:
            r = subprocess.run([size_tool, "-A", str(obj)], capture_output=True, text=True, check=True)
            for sec in (".data", ".bss"):
                m = re.search(rf"^{re.escape(sec)}\s+(\d+)", r.stdout, re.M)
                assert m is None or int(m.group(1)) == 0, (obj.name, r.stdout)


def test_host_build_32_bit(tmp_path):
    cc = shutil.which("gcc")
    if cc is None:
        pytest.skip("no gcc")
    probe = tmp_path / "probe.c"
    probe.write_text("#include <math.h>\n#include <string.h>\nint probe(void) { return 0; }\n")
    r = subprocess.run([cc, "-m32", "-c", str(probe), "-o", str(tmp_path / "probe.o")], capture_output=True)
    if r.returncode != 0:
        pytest.skip("gcc has no 32-bit multilib here")
    compile_all(cc, [*STRICT, "-O2", "-m32"], tmp_path)
