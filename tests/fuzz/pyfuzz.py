"""Run one Python harness (tests/fuzz/py/NAME.py) under atheris, libFuzzer for Python.

    python tests/fuzz/pyfuzz.py NAME|FILE.py [libFuzzer flags] [CORPUS_DIR ...] [INPUT_FILE ...]

The flags and inputs are libFuzzer's (-runs=N, -max_total_time=S, -artifact_prefix=DIR/, a
crash file to run it once, ...); run.py passes them. The harness's module and the protoswarm
package are instrumented for coverage as they are imported. A harness's one_input(data) runs
through expected.run, which absorbs the errors a user is meant to meet; any other exception is
a crash: atheris prints its traceback, saves the input and exits non-zero.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import atheris

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))


def load(name: str):
    """The harness tests/fuzz/py/NAME.py, or the file NAME.py (a new harness, a test's)."""
    path = Path(name) if name.endswith(".py") else HERE / "py" / f"{name}.py"
    if not path.is_file():
        sys.exit(f"pyfuzz: no harness {path}")
    spec = importlib.util.spec_from_file_location(f"fuzz_{path.stem}", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # as import does, for dataclasses and pickling
    spec.loader.exec_module(module)
    return module


def main() -> None:
    if len(sys.argv) < 2:
        sys.exit("usage: pyfuzz.py NAME [libFuzzer flags and corpus]")
    name = sys.argv.pop(1)
    with atheris.instrument_imports(include=["protoswarm", "expected"]):
        import expected

        harness = load(name)
    atheris.Setup(sys.argv, lambda data: expected.run(harness.one_input, data))
    atheris.Fuzz()


if __name__ == "__main__":
    main()
