"""Scenario files: a whole simulated world in one JSON object (docs/scenarios.md is the schema).

load(path) reads and checks a file and returns a Scenario: the program (a file relative to the
scenario, or an expression), the run (seed, rounds or seconds) and the world's fields. The
world's keys are protoswarm.World's field names, each checked by World's own rule for it
(sim/world.py), which `psc sim`'s option of the same name (sim/cli/simulate.py) and the Python API use
too, so a bad value reads the same wherever it came from; errors name the file and the key.
What is JSON's alone is here: relative paths, waypoint files, {"robot": ..} objects, a bare
number naming robots (a fraction). layout_of() reads a positions file.
"""

from __future__ import annotations

import dataclasses
import difflib
import json
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import PscError
from . import layouts, metrics
from .rules import Bad, FieldError, checked, integer, is_number, listof, real, show
from .world import RUN, World


class ScenarioError(PscError, ValueError):
    """A scenario file that cannot be read, or a key with a bad value (the message says which)."""


def script(v: Any) -> tuple[int, Any]:
    """One scripted robot as JSON writes it: {"robot": ID, "path": [[t, x, y], ...]} or
    {"robot": ID, "file": "PATH.csv"} (t,x,y lines; load() reads it, relative to the scenario).
    The pair (robot, path) is then the World's to check."""
    if not (isinstance(v, dict) and "robot" in v and len(v) == 2 and ("path" in v or "file" in v)):
        raise Bad(f'must be {{"robot": ID, "path": [[t, x, y], ...]}} or {{"robot": ID, "file": '
                  f'"PATH.csv"}}, got {show(v)}')
    if "file" in v and not (isinstance(v["file"], str) and v["file"].strip()):
        raise Bad(f"must name its file as a string, got {show(v['file'])}")
    return v["robot"], v.get("file", v.get("path"))


def _fractions(v: Any) -> Any:
    """A JSON number naming robots (an event's or a press's last item) is a fraction of the swarm
    (docs/scenarios.md): 1 is everyone, as 1.0 is (an integer too large for a float is inf, which
    no fraction is)."""
    if not isinstance(v, list):
        return v
    return [[*x[:2], real(x[2])] if isinstance(x, list) and len(x) == 3 and is_number(x[2]) else x for x in v]


# The run's keys (seed, rounds, seconds, every) are world.RUN's, the world's World's fields.
WORLD = tuple(f.name for f in dataclasses.fields(World))
OTHER = ("program", "expr", "description", "metrics")
KEYS = (*OTHER, *RUN, *WORLD)


def check(key: str, value: Any) -> Any:
    """A run key's or a World field's value, normalised (FieldError naming the key)."""
    return checked(key, RUN[key], value) if key in RUN else World.check(key, value)


@dataclass
class Scenario:
    """A checked scenario: where it came from, its program, and its fields (the WORLD and RUN
    keys it gives; a .csv layout's path is made relative to the current directory)."""

    path: Path
    program: Path | None = None
    expr: str | None = None
    description: str = ""
    fields: dict[str, Any] = field(default_factory=dict)
    metrics: dict[str, Callable[[Any], float]] = field(default_factory=dict)  # reported and recorded by psc sim

    def program_bytes(self) -> bytes | None:
        """The compiled program, or None when the scenario names none. Raises ScenarioError for
        an unreadable .psb and CompileErrors for bad source."""
        from ..compiler import compile_file, compile_source
        from ..compiler.bytecode import Bytecode, BytecodeError

        if self.expr is not None:
            return compile_source(self.expr, f"{self.path}:expr").to_bytes()
        if self.program is None:
            return None
        if self.program.suffix == ".psb":
            try:
                data = self.program.read_bytes()
                Bytecode.from_bytes(data)
            except OSError as e:
                raise ScenarioError(f"{self.path}: 'program': cannot read {self.program}: {e.strerror}") from None
            except BytecodeError as e:
                raise ScenarioError(f"{self.path}: 'program': {self.program}: {e}") from None
            return data
        if not self.program.is_file():
            raise ScenarioError(f"{self.path}: 'program': no such file {self.program}")
        return compile_file(self.program).to_bytes()


class _Twice(Exception):
    """A JSON object that gives a key twice (json keeps the last, silently)."""


def _object(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in pairs:
        if key in out:
            raise _Twice(key)
        out[key] = value
    return out


def load(path: str | Path) -> Scenario:
    """Read and check a scenario file (ScenarioError names the file and the key). A byte-order
    mark is allowed; a key given twice in one object, or nesting deeper than Python's JSON reader
    goes, is an error."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as e:
        raise ScenarioError(f"{path}: cannot read: {getattr(e, 'strerror', None) or e}") from None
    try:
        doc = parse_json(text, str(path))
    except json.JSONDecodeError as e:
        raise ScenarioError(f"{path}:{e.lineno}:{e.colno}: not JSON: {e.msg}") from None
    return from_dict(doc, path)


def parse_json(text: str, where: str) -> Any:
    """JSON as a scenario reads it (and psc sim --metric): integers of any length (a rule then
    refuses them by their size), a key given twice in one object or nesting deeper than Python's
    JSON reader goes refused (ScenarioError, after `where`); json.JSONDecodeError else."""
    try:
        return json.loads(text, parse_int=integer, object_pairs_hook=_object)
    except _Twice as e:
        raise ScenarioError(f"{where}: the key {show(e.args[0])} is given twice in one object") from None
    except RecursionError:
        raise ScenarioError(f"{where}: lists or objects nested too deeply for Python's JSON reader (a scenario "
                            "needs a few levels)") from None


def from_dict(doc: Any, path: str | Path = "<scenario>") -> Scenario:
    """Check a scenario given as a dict; relative files are relative to path's folder."""
    path = Path(path)
    if not isinstance(doc, dict):
        raise ScenarioError(f"{path}: a scenario is one JSON object, got {type(doc).__name__}")
    here = path.parent
    sc = Scenario(path)
    for key, value in doc.items():
        if key not in KEYS:
            close = difflib.get_close_matches(key, KEYS, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else f" (keys: {', '.join(KEYS)})"
            raise ScenarioError(f"{path}: unknown key {show(key)}{hint}")
        if key == "metrics":
            sc.metrics = _metrics(value, path)
            continue
        if key in ("program", "expr", "description"):
            if not isinstance(value, str) or not value.strip():
                raise ScenarioError(f"{path}: {key!r} must be a non-empty string, got {show(value)}")
            if key == "program":
                sc.program = here / value
            elif key == "expr":
                sc.expr = value
            else:
                sc.description = value
            continue
        try:
            if key == "drive":  # JSON objects, and waypoint files relative to the scenario, read now
                value = [(robot, _waypoints(here, way, path)) for robot, way in checked(key, listof(script), value)]
            v = check(key, _fractions(value) if key in ("events", "buttons") else value)
        except FieldError as e:
            raise ScenarioError(f"{path}: {key!r} {e.problem}") from None
        if key == "layout" and isinstance(v, str) and v.lower().endswith(".csv"):
            v = str(here / v)
        sc.fields[key] = v
    if sc.program is not None and sc.expr is not None:
        raise ScenarioError(f"{path}: give 'program' (a file) or 'expr' (source text), not both")
    if "rounds" in sc.fields and "seconds" in sc.fields:
        raise ScenarioError(f"{path}: give 'rounds' or 'seconds', not both")
    try:  # the rules that join keys (one period per robot, robot ids below the count, ...)
        World(**{k: v for k, v in sc.fields.items() if k in WORLD})
    except FieldError as e:
        raise ScenarioError(f"{path}: {e.field!r} {e.problem}") from None
    return sc


def _waypoints(here: Path, way: Any, path: Path) -> Any:
    if not isinstance(way, str):
        return way
    try:
        return layouts.path_from_csv(here / way)
    except layouts.LayoutError as e:
        raise ScenarioError(f"{path}: 'drive' {e}") from None


def _metrics(value: Any, path: Path) -> dict[str, Callable[[Any], float]]:
    if not isinstance(value, dict):
        raise ScenarioError(f"{path}: 'metrics' must be an object of name: metric, got {show(value)}")
    out = {}
    for name, spec in value.items():
        try:
            out[str(name)] = metrics.metric(spec, name)
        except FieldError as e:
            raise ScenarioError(f"{path}: 'metrics': {e}") from None
    return out


def layout_of(fields: dict[str, Any]) -> Any:
    """The World's layout for the fields: a layout name as it is, or the positions of a .csv file
    or inline list as an (N, 2) array (checked against robots when both are given). Raises
    FieldError naming layout (a file that cannot be read, or a bad line of it), or robots for a
    count mismatch."""
    lay = fields.get("layout", "random")
    if isinstance(lay, str) and lay in layouts.NAMES:
        return lay
    try:
        pos = np.asarray(lay if isinstance(lay, np.ndarray) else layouts.from_csv(lay), dtype=np.float64)
    except layouts.LayoutError as e:
        raise FieldError("layout", str(e)) from None
    count = fields.get("robots")
    if count is not None and count != len(pos):
        where = "the layout" if isinstance(lay, np.ndarray) else lay
        raise FieldError("robots", f"is {count}, but {where} places {len(pos)} robots")
    return pos
