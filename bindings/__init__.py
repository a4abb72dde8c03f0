"""Protoswarm: a language for programming robot swarms.

    import protoswarm
    prog = protoswarm.compile("(distance-to (= (id) 0))")
    swarm = protoswarm.Swarm(prog, protoswarm.layouts.random(100, seed=1), comm_range=2.0)
    swarm.run(50)
    swarm.outputs        # (100, 1) float32: each robot's output in its latest round

Programs compile (protoswarm.compiler) to bytecode that a small C99 VM runs on every robot;
protoswarm.sim runs a swarm of them in C over numpy arrays.
"""

from __future__ import annotations

from importlib import metadata
from typing import Any

from .compiler.bytecode import BytecodeError
from .errors import ProtoswarmWarning
from .native import LoadError, Program, status_name
from .sim import Swarm, World, layouts

__all__ = ["BytecodeError", "LoadError", "Program", "ProtoswarmWarning", "Swarm", "World", "__version__", "compile",
           "compile_file", "layouts", "status_name"]

# The one version number is pyproject.toml's, as the installed package's metadata says.
__version__: str = metadata.version("protoswarm")


def compile(source: str, *args: Any, **kwargs: Any) -> Any:
    """Compile Protoswarm source text (protoswarm.compiler.compile_source)."""
    from .compiler import compile_source  # imported late: `import protoswarm` loads no compiler (no lark)

    return compile_source(source, *args, **kwargs)


def compile_file(path: Any, *args: Any, **kwargs: Any) -> Any:
    """Compile a .proto file (protoswarm.compiler.compile_file)."""
    from .compiler import compile_file as _compile_file

    return _compile_file(path, *args, **kwargs)
