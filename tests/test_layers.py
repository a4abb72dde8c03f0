"""The imports run one way (docs/architecture.md): the command line -> the model -> the engine ->
the VM. Every import of every module of the package, at the top or inside a function (not those
under TYPE_CHECKING), read with ast: no module imports one above it, and no import cycle exists
anywhere (bar the package's own __init__ files, which re-export what is below them)."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PACKAGE_DIRS = {"protoswarm": "bindings", "protoswarm.compiler": "compiler", "protoswarm.sim": "sim",
                "protoswarm.firmware": "firmware_port"}
# lower number = lower layer; a module may import its own layer or any below it
LAYERS = [
    (0, ("protoswarm.errors", "protoswarm.outputs", "protoswarm.native", "protoswarm.compiler.")),  # VM, compiler
    (1, ("protoswarm.firmware.build", "protoswarm.firmware.machine")),          # the engine's machines
    (2, ("protoswarm.sim.swarm", "protoswarm.sim.world", "protoswarm.sim.layouts", "protoswarm.sim.scenario",
         "protoswarm.sim.recording", "protoswarm.sim.metrics", "protoswarm.sim.positions", "protoswarm.sim.concrete",
         "protoswarm.sim.binding", "protoswarm.sim.rules")),                                             # the model
    (3, ("protoswarm.firmware.emulated",)),                                      # a Swarm of machines
    (4, ("protoswarm.sim.cli.", "protoswarm.sim.experiments.", "protoswarm.psc")),  # command line
]


def modules() -> dict[str, Path]:
    out = {}
    for pkg, folder in PACKAGE_DIRS.items():
        for path in (ROOT / folder).rglob("*.py"):
            rel = path.relative_to(ROOT / folder).with_suffix("")
            if rel.parts[0] in ("build", "__pycache__") or path.name in ("ffi_build.py", "build_backend.py"):
                continue
            parts = [p for p in rel.parts if p != "__init__"]
            out[".".join([pkg, *parts])] = path
    return out


def imports(name: str, path: Path, known: set[str]) -> set[str]:
    """The package modules `name` imports (a package's __init__ counts as the package)."""
    is_pkg = path.name == "__init__.py"
    base = name.split(".") if is_pkg else name.split(".")[:-1]
    found = set()
    tree = ast.parse(path.read_text(encoding="utf-8"))
    typing_only = {id(n) for block in ast.walk(tree) if isinstance(block, ast.If)
                   and isinstance(block.test, ast.Name) and block.test.id == "TYPE_CHECKING"
                   for n in ast.walk(block)}  # annotations only: never imported at run time
    for node in ast.walk(tree):
        if id(node) in typing_only:
            continue
        if isinstance(node, ast.ImportFrom):
            mod = ".".join(base[:len(base) - node.level + 1]) if node.level else ""
            target = f"{mod}.{node.module}" if node.level and node.module else (mod or node.module or "")
            for alias in node.names:
                sub = f"{target}.{alias.name}"
                found.add(sub if sub in known else target)
        elif isinstance(node, ast.Import):
            found.update(a.name for a in node.names)
    return {m for m in found if m in known and m != name}


def layer(name: str) -> int | None:
    """The layer of the longest prefix in LAYERS that names the module."""
    matches = [(len(p), level) for level, prefixes in LAYERS for p in prefixes
               if name == p or (p.endswith(".") and name.startswith(p))]
    return max(matches)[1] if matches else None


def graph() -> dict[str, set[str]]:
    mods = modules()
    known = set(mods)
    return {name: imports(name, path, known) for name, path in mods.items()}


def test_the_graph_sees_imports_of_every_kind():
    """Relative imports of modules and of names, absolute ones, and imports inside functions."""
    g = graph()
    assert {"protoswarm.sim.swarm", "protoswarm.sim.cli.record", "protoswarm.sim.cli.options",
            "protoswarm.firmware.emulated", "protoswarm.errors"} <= g["protoswarm.sim.cli.simulate"]
    assert "protoswarm.sim.layouts" in g["protoswarm.sim.cli.options"]
    assert {"protoswarm.sim.swarm", "protoswarm.firmware.machine"} <= g["protoswarm.firmware.emulated"]
    assert "protoswarm.compiler.lower" not in g["protoswarm.compiler.fields"]   # TYPE_CHECKING only


def test_every_module_has_a_layer():
    missing = [m for m in graph() if layer(m) is None and not m.endswith(("protoswarm", ".sim", ".firmware",
                                                                         ".compiler", ".cli", ".experiments"))]
    assert not missing, f"modules with no layer in LAYERS: {missing}"


def test_no_module_imports_a_layer_above_it():
    bad = [(m, t) for m, targets in graph().items() for t in targets
           if layer(m) is not None and layer(t) is not None and layer(t) > layer(m)]
    assert not bad, f"imports that go up: {bad}"


def test_no_import_cycles():
    g = {m: {t for t in ts if not t.endswith(("protoswarm", ".sim", ".firmware", ".compiler"))}
         for m, ts in graph().items()}
    seen: dict[str, int] = {}
    cycles = []

    def visit(m: str, path: list[str]) -> None:
        seen[m] = 1
        for t in sorted(g.get(m, ())):
            if seen.get(t) == 1:
                cycles.append(path[path.index(t):] + [t] if t in path else [m, t])
            elif t not in seen:
                visit(t, [*path, t])
        seen[m] = 2

    for m in sorted(g):
        if m not in seen:
            visit(m, [m])
    assert not cycles, f"import cycles: {cycles}"
