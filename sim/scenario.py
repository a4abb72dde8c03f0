"""Scenario files: a whole simulated world in one JSON object (docs/scenarios.md is the schema).

load(path) reads and checks a file and returns a Scenario: the program (a file relative to the
scenario, or an expression), the run (seed, rounds or seconds) and the world's fields, each
checked by the same function that checks `psc sim`'s option of the same name (sim/cli.py), so
a bad value reads the same wherever it came from. Errors name the file and the key. The world's
keys are protoswarm.World's field names (sim/world.py); layout_of() reads a positions file.
"""

from __future__ import annotations

import difflib
import json
import math
import re
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from . import layouts


class ScenarioError(ValueError):
    """A scenario file that cannot be read, or a key with a bad value (the message says which)."""


class FieldError(ValueError):
    """A bad value for one field; the message starts with "must" (the caller names the field), or
    for a metric with its name."""


# values: each checker takes a JSON value (or one parsed from the command line) and returns it
# normalised, or raises FieldError

def _is_num(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def whole(lo: int) -> Callable[[Any], int]:
    def check(v: Any) -> int:
        if not (_is_num(v) and float(v).is_integer()):
            raise FieldError(f"must be a whole number, got {v!r}")
        if v < lo:
            raise FieldError(f"must be at least {lo}, got {int(v)}")
        return int(v)
    return check


def number(positive: bool = False, below: float | None = None, at_most: float | None = None
           ) -> Callable[[Any], float]:
    """A finite number >= 0 (> 0 when positive), and < below or <= at_most when given."""
    def check(v: Any) -> float:
        kind = "positive" if positive else "non-negative"
        bound = "" if below is None and at_most is None else (
            f" below {below:g}" if below is not None else f" at most {at_most:g}")
        if not _is_num(v) or not math.isfinite(v) or v < 0 or (positive and v == 0) or (
                below is not None and v >= below) or (at_most is not None and v > at_most):
            raise FieldError(f"must be a {kind} finite number{bound}, got {_show(v)}")
        return float(v)
    return check


def _show(v: Any) -> str:
    return repr(v) if isinstance(v, str) else json.dumps(v) if _jsonable(v) else repr(v)


def _jsonable(v: Any) -> bool:
    try:
        json.dumps(v, allow_nan=False)
        return True
    except (TypeError, ValueError):
        return False


def _numbers(v: Any, k: tuple[int, ...], what: str) -> list[float]:
    if not isinstance(v, (list, tuple)) or len(v) not in k or not all(
            _is_num(x) and math.isfinite(x) for x in v):
        raise FieldError(f"must be {what}, got {_show(v)}")
    return [float(x) for x in v]


def boolean(v: Any) -> bool:
    if not isinstance(v, bool):
        raise FieldError(f"must be true or false, got {_show(v)}")
    return v


def phase(v: Any) -> str | float:
    if v in ("random", "zero"):
        return str(v)
    try:
        return number()(v)
    except FieldError:
        raise FieldError(f"must be random, zero or a non-negative number of seconds, got {_show(v)}") from None


def heading(v: Any) -> str | float:
    if v in ("random", "zero"):
        return str(v)
    if not (_is_num(v) and math.isfinite(v)):
        raise FieldError(f"must be random, zero or a number of radians, got {_show(v)}")
    return float(v)


def arena(v: Any) -> tuple[float, float, float, float]:
    x0, y0, x1, y1 = _numbers(v, (4,), "four numbers x0, y0, x1, y1")
    if not (x0 < x1 and y0 < y1):
        raise FieldError(f"must have x0 < x1 and y0 < y1, got {_show(v)}")
    return x0, y0, x1, y1


def obstacle(v: Any) -> tuple[float, ...]:
    ob = _numbers(v, (3, 4), "a circle [x, y, r] or a rectangle [x0, y0, x1, y1]")
    if len(ob) == 3 and ob[2] <= 0:
        raise FieldError(f"must have a positive radius, got {_show(v)}")
    if len(ob) == 4 and not (ob[0] < ob[2] and ob[1] < ob[3]):
        raise FieldError(f"must have x0 < x1 and y0 < y1, got {_show(v)}")
    return tuple(ob)


def light(v: Any) -> tuple[str, float, float, float, float]:
    if not (isinstance(v, (list, tuple)) and v and v[0] in ("disk", "point")):
        raise FieldError(f'must be ["disk" or "point", x, y, r] with an optional level, got {_show(v)}')
    x, y, r, *level = _numbers(list(v[1:]), (3, 4), '["disk" or "point", x, y, r] or [..., r, level]')
    if r <= 0:
        raise FieldError(f"must have a positive radius, got {_show(v)}")
    lv = level[0] if level else 1.0
    if lv < 0:
        raise FieldError(f"must have a non-negative level, got {_show(v)}")
    return (str(v[0]), x, y, r, lv)


def robot_ids(v: Any) -> list[int]:
    if not (isinstance(v, (list, tuple)) and v and all(
            _is_num(i) and float(i).is_integer() and i >= 0 for i in v)):
        raise FieldError(f"must be a non-empty list of robot ids (whole numbers from 0), got {_show(v)}")
    return [int(i) for i in v]


def button(v: Any) -> tuple[float, float, list[int]]:
    if not (isinstance(v, (list, tuple)) and len(v) == 3):
        raise FieldError(f"must be [time, duration, [ids...]], got {_show(v)}")
    t = number()(v[0])
    d = number(positive=True)(v[1])
    return (t, d, robot_ids(v[2]))


ACTIONS = ("fail", "revive", "arrive")


def event(v: Any) -> tuple[float, str, list[int] | float]:
    if not (isinstance(v, (list, tuple)) and len(v) == 3 and v[1] in ACTIONS):
        raise FieldError(f'must be [time, "fail"|"revive"|"arrive", [ids...] or fraction], got {_show(v)}')
    t = number()(v[0])
    who = v[2]
    if isinstance(who, (list, tuple)):
        return (t, str(v[1]), robot_ids(who))
    if not (_is_num(who) and 0 <= who <= 1):
        raise FieldError(f"must name its robots as a list of ids or a fraction in [0, 1], got {_show(who)}")
    return (t, str(v[1]), float(who))


def listof(check: Callable[[Any], Any]) -> Callable[[Any], list[Any]]:
    def checks(v: Any) -> list[Any]:
        if not isinstance(v, list):
            raise FieldError(f"must be a list, got {_show(v)}")
        out = []
        for i, x in enumerate(v):
            try:
                out.append(check(x))
            except FieldError as e:
                raise FieldError(f"item {i} {e}") from None
        return out
    return checks


def layout(v: Any) -> str | np.ndarray:
    if isinstance(v, str):
        if v in layouts.NAMES or v.lower().endswith(".csv"):
            return v
        raise FieldError(f"must be {', '.join(layouts.NAMES)}, a .csv file or a list of [x, y], got {v!r}")
    if isinstance(v, list) and v:
        pts = [_numbers(p, (2,), "a list of [x, y] positions") for p in v]
        return np.array(pts, dtype=np.float64)
    raise FieldError(f"must be {', '.join(layouts.NAMES)}, a .csv file or a list of [x, y], got {_show(v)}")


def script(v: Any) -> tuple[int, Any]:
    """One scripted robot: {"robot": ID, "path": [[t, x, y], ...]} or {"robot": ID, "file":
    "PATH.csv"} (t,x,y lines; load() makes the path relative to the scenario and reads it). The
    values themselves (ids in range, times increasing) are World.scripts()'s to check."""
    if not (isinstance(v, dict) and "robot" in v and len(v) == 2 and ("path" in v or "file" in v)):
        raise FieldError(f'must be {{"robot": ID, "path": [[t, x, y], ...]}} or {{"robot": ID, "file": '
                         f'"PATH.csv"}}, got {_show(v)}')
    robot = whole(0)(v["robot"])
    if "file" in v:
        if not isinstance(v["file"], str) or not v["file"].strip():
            raise FieldError(f"must name its file as a string, got {_show(v['file'])}")
        return robot, v["file"]
    if not (isinstance(v["path"], list) and v["path"]):
        raise FieldError(f"must have a non-empty path of [t, x, y] waypoints, got {_show(v['path'])}")
    return robot, [_numbers(w, (3,), "a list of [t, x, y] waypoints") for w in v["path"]]


# The world's fields (protoswarm.World, docs/simulator.md), each with its checker.
WORLD: dict[str, Callable[[Any], Any]] = {
    "layout": layout,
    "robots": whole(1),
    "spacing": number(positive=True),
    "comm_range": number(),
    "period": number(positive=True),
    "phase": phase,
    "jitter": number(below=1),
    "drift": number(below=1),
    "tick": number(positive=True),
    "sync": boolean,
    "loss": number(at_most=1),
    "loss_growth": number(),
    "delay": number(),
    "noise": number(),
    "timeout": number(positive=True),
    "history": whole(1),
    "arena": arena,
    "obstacles": listof(obstacle),
    "lights": listof(light),
    "buttons": listof(button),
    "events": listof(event),
    "radius": number(),
    "max_speed": number(),
    "heading": heading,
    "drive": listof(script),
    "nbr_capacity": whole(1),
    "budget": whole(1),
    "threads": whole(1),
}

# The run, besides the world.
RUN: dict[str, Callable[[Any], Any]] = {
    "seed": whole(0),
    "rounds": whole(0),
    "seconds": number(positive=True),
    "every": whole(1),
}

OTHER = ("program", "expr", "description", "metrics")
KEYS = (*OTHER, *RUN, *WORLD)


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


def load(path: str | Path) -> Scenario:
    """Read and check a scenario file (ScenarioError names the file and the key)."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise ScenarioError(f"{path}: cannot read: {getattr(e, 'strerror', None) or e}") from None
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as e:
        raise ScenarioError(f"{path}:{e.lineno}:{e.colno}: not JSON: {e.msg}") from None
    return from_dict(doc, path)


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
            raise ScenarioError(f"{path}: unknown key {key!r}{hint}")
        if key == "metrics":
            sc.metrics = _metrics(value, path)
            continue
        if key in ("program", "expr", "description"):
            if not isinstance(value, str) or not value.strip():
                raise ScenarioError(f"{path}: {key!r} must be a non-empty string, got {_show(value)}")
            if key == "program":
                sc.program = here / value
            elif key == "expr":
                sc.expr = value
            else:
                sc.description = value
            continue
        check = WORLD.get(key) or RUN[key]
        try:
            v = check(value)
        except FieldError as e:
            raise ScenarioError(f"{path}: {key!r} {e}") from None
        if key == "layout" and isinstance(v, str) and v.lower().endswith(".csv"):
            v = str(here / v)
        if key == "drive":  # waypoint files, relative to the scenario, read now
            try:
                v = [(robot, layouts.path_from_csv(here / way) if isinstance(way, str) else way) for robot, way in v]
            except layouts.LayoutError as e:
                raise ScenarioError(f"{path}: 'drive' {e}") from None
        sc.fields[key] = v
    if sc.program is not None and sc.expr is not None:
        raise ScenarioError(f"{path}: give 'program' (a file) or 'expr' (source text), not both")
    if "rounds" in sc.fields and "seconds" in sc.fields:
        raise ScenarioError(f"{path}: give 'rounds' or 'seconds', not both")
    return sc


def _metrics(value: Any, path: Path) -> dict[str, Callable[[Any], float]]:
    if not isinstance(value, dict):
        raise ScenarioError(f"{path}: 'metrics' must be an object of name: metric, got {_show(value)}")
    out = {}
    for name, spec in value.items():
        try:
            out[str(name)] = metric_of(name, spec)
        except FieldError as e:
            raise ScenarioError(f"{path}: {e}") from None
    return out


def metric_of(name: Any, spec: Any) -> Callable[[Any], float]:
    """The metric NAME: SPEC of a scenario's "metrics" (or psc sim --metric), as recording.metric
    builds it; FieldError names the metric."""
    from .recording import RecordingError
    from .recording import metric as build

    if not re.fullmatch(r"[A-Za-z0-9_.-]+", str(name)):
        raise FieldError(f"metric name {name!r}: use letters, digits, '_', '-' or '.' "
                         "(it names a plot in the recording and a CSV column)")
    if not isinstance(spec, dict):
        raise FieldError(f"metric {name!r} must be an object, got {_show(spec)}")
    try:
        return build(spec)
    except RecordingError as e:
        raise FieldError(f"metric {name!r}: {e}") from None


def layout_of(fields: dict[str, Any]) -> Any:
    """The World's layout for the fields: a layout name as it is, or the positions of a .csv file
    or inline list as an (N, 2) array (checked against robots when both are given). Raises
    LayoutError, or FieldError for a count mismatch."""
    lay = fields.get("layout", "random")
    if isinstance(lay, str) and lay in layouts.NAMES:
        return lay
    pos = np.asarray(lay if isinstance(lay, np.ndarray) else layouts.from_csv(lay), dtype=np.float64)
    robots = fields.get("robots")
    if robots is not None and robots != len(pos):
        where = "the layout" if isinstance(lay, np.ndarray) else lay
        raise FieldError(f"{robots} robots asked for, but {where} places {len(pos)} robots")
    return pos
