"""The compiler's own promises: compact output, strip, hashes, listings, the psc command, and
its shape: passes apart, primitives from the opcode table, no compiler loaded to read bytecode."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

from protoswarm.compiler import CompileErrors, compile_source, prims
from protoswarm.compiler.bytecode import Bytecode, BytecodeError
from protoswarm.compiler.disasm import instructions, listing
from protoswarm.compiler.opcodes import table

COMPILER = Path(__file__).resolve().parent.parent / "compiler"

PSC = [sys.executable, "-m", "protoswarm.psc"]


def test_the_papers_distance_to_fits_in_48_bytes_stripped():
    """The paper's distance-to (the library's self-healing one is larger: docs/sizes.md)."""
    data = compile_source("(paper-distance-to (= (id) 0))").to_bytes(strip=True)
    assert len(data) <= 48
    names = [d.op.name for d in instructions(Bytecode.from_bytes(data).code)]
    # the gradient's step and the rep's end are fused (compiler/fuse.py), each standing for its parts
    assert names == ["REPFRESH", "INF", "PUTREP", "ID", "ZERO", "EQ", "ZERO", "GRADMIN", "MUXSETREP", "RET"]
    parts = [name for d in instructions(Bytecode.from_bytes(data).code) for name, _ in table().expand(d.op, d.args)]
    assert parts == ["REPFRESH", "INF", "PUTREP", "ID", "ZERO", "EQ", "ZERO", "FBEGIN",
                     "FNBR", "FRANGE", "FBIN", "FOLD", "MUX", "SETREP", "RET"]
    assert Bytecode.from_bytes(data).mirrors == ((0, 0),)  # (nbr d) sends d's new state


def test_strip_keeps_the_program_and_its_hash():
    c = compile_source("(probe d (distance-to (= (id) 0)))", "d.proto")
    full, stripped = c.to_bytes(), c.to_bytes(strip=True)
    assert len(stripped) < len(full)
    a, b = Bytecode.from_bytes(full), Bytecode.from_bytes(stripped)
    assert a.code == b.code and a.hash == b.hash
    assert a.debug is not None and a.debug.probes == ("d",) and b.debug is None
    assert a.debug.file == "d.proto" and "<library>" in a.debug.files


def test_different_programs_have_different_hashes():
    h1 = compile_source("(distance-to (= (id) 0))").bytecode.program_hash()
    h2 = compile_source("(distance-to (= (id) 1))").bytecode.program_hash()
    assert h1 != h2


def test_container_refuses_corruption_and_truncation():
    data = compile_source("(+ 1 2)").to_bytes(strip=True)
    for n in range(len(data)):
        with pytest.raises(BytecodeError):
            Bytecode.from_bytes(data[:n])
    bad = bytearray(data)
    bad[-2] ^= 0x40
    with pytest.raises(BytecodeError, match="hash"):
        Bytecode.from_bytes(bytes(bad))
    with pytest.raises(BytecodeError, match="magic"):
        Bytecode.from_bytes(b"XX" + data[2:])


def test_listing_names_source_positions():
    text = listing(compile_source("(+ (id) 2.5)", "x.proto").bytecode)
    assert "ADD" in text and "x.proto:1:1" in text and "const 0 = 2.5" in text


def test_errors_are_collected_past_the_first():
    with pytest.raises(CompileErrors) as e:
        compile_source("(def f (x) (foo x)) (def g (y) (bar y)) (f 1)", "m.proto")
    msgs = e.value.format()
    assert "m.proto:1:13: error: unknown function 'foo'" in msgs
    assert "m.proto:1:33: error: unknown function 'bar'" in msgs


def test_tuples_flatten_without_runtime_cost():
    # (1st (tup a b)) of pure parts compiles to just a
    names = [d.op.name for d in instructions(compile_source("(1st (tup (id) (dt)))").bytecode.code)]
    assert names == ["ID", "RET"]


def test_recursive_functions_become_calls():
    bc = compile_source("(def fact (n) (if (<= n 1) 1 (* n (fact (- n 1))))) (fact (id))").bytecode
    assert len(bc.functions) == 1 and bc.max_depth > 0
    assert "CALL" in [d.op.name for d in instructions(bc.code)]


def run_psc(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([*PSC, *args], capture_output=True, text=True, cwd=cwd)


def test_psc_compile_writes_output_and_reports_sizes(tmp_path):
    src = tmp_path / "d.proto"
    src.write_text("(paper-distance-to (= (id) 0))\n")
    r = run_psc("compile", str(src), "--strip")
    assert r.returncode == 0, r.stderr
    out = tmp_path / "d.psb"
    assert out.stat().st_size <= 48
    assert "45 bytes" in r.stderr and "RAM per robot" in r.stderr and "export 4 bytes per round" in r.stderr
    r = run_psc("compile", str(src), "-o", str(tmp_path / "x.psb"), "--listing")
    assert r.returncode == 0 and "GRADMIN" in r.stdout and (tmp_path / "x.psb").exists()
    r = run_psc("disasm", str(out))
    assert r.returncode == 0 and "REPFRESH 0 @7" in r.stdout


def test_psc_errors_exit_1_without_traceback(tmp_path):
    src = tmp_path / "bad.proto"
    src.write_text("(+ 1\n   (nbr 2))\n")
    r = run_psc("compile", str(src))
    assert r.returncode == 1
    assert f"{src}:2:4: error: 'nbr' is meaningful only inside" in r.stderr
    assert "Traceback" not in r.stderr
    r = run_psc("compile", str(tmp_path / "missing.proto"))
    assert r.returncode == 1 and "cannot read" in r.stderr and "Traceback" not in r.stderr
    (tmp_path / "junk.psb").write_bytes(b"PS\x01\x00garbage")
    r = run_psc("disasm", str(tmp_path / "junk.psb"))
    assert r.returncode == 1 and "Traceback" not in r.stderr
    assert run_psc("frobnicate").returncode == 2


def _modules_after(code: str) -> set[str]:
    """The lark and protoswarm.compiler.* modules a fresh interpreter holds after `code`."""
    show = "import sys; print(' '.join(m for m in sys.modules if m == 'lark' or m.startswith('protoswarm.compiler.')))"
    r = subprocess.run([sys.executable, "-c", f"{code}\n{show}"], capture_output=True, text=True, check=True)
    return set(r.stdout.split())


def test_importing_protoswarm_loads_no_compiler():
    """bindings/__init__.py's promise: the VM, the simulator and bytecode need no lark."""
    loaded = _modules_after("import protoswarm; protoswarm.Program; protoswarm.Swarm")
    assert loaded == {"protoswarm.compiler.bytecode", "protoswarm.compiler.errors", "protoswarm.compiler.opcodes"}
    assert "lark" in _modules_after("import protoswarm; protoswarm.compile('1')")  # the control


def test_no_module_imports_another_ones_private_names():
    """Passes share walkers through walk.py (and the like), never another pass's _helpers."""
    for path in sorted(COMPILER.glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.ImportFrom) and node.level:
                private = [a.name for a in node.names if a.name.startswith("_")]
                assert not private, f"{path.name} imports {private} from .{node.module}"


def test_primitives_come_from_the_opcode_table():
    t = table()
    for f in t.functions:  # every FN1/FN2 entry is a primitive under its spelling
        info = prims.info(f.spelling)
        assert info is not None and info.op == f.name, f
        assert info.kind.startswith("pointwise") or info.kind in ("arith", "minmax", "compare", "logic")
    assert prims.HOODS == {h.spelling: h.name for h in t.hoods}
    assert all(prims.ALIASES[s + "+"] == s for s in prims.HOODS)
    for name in prims.SENSORS.split() + prims.ACTUATORS.split():
        info = prims.info(name)
        op = t.op(info.op)
        assert info.width == op.effect("push" if info.kind == "sense" else "pop", ()), name
    assert prims.info("coord").width == 2 and prims.info("rgb").width == 3
