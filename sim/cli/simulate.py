"""`psc sim`: run a program on a simulated swarm and report each robot's result.

bindings/psc.py owns the parser and the program argument (SRC.proto, OUT.psb or -e EXPR); it
calls add_arguments(parser) for the options below and run(args, program_bytes), with
program_bytes None when only a scenario names the program. Options are read as text, turned into
values here and checked by World's rule for their field (sim/world.py; scenario files use the
same), so every bad value is a PscError naming the option, which psc reports as one line and exit
status 1. The world is, lowest first: the defaults, the scenario file (--scenario), the options
given; a repeatable option replaces its whole list.

A scenario's metrics (or --metric's) are sim/metrics.py's: the summary, the JSON
(--json), the CSV time series (--csv) and a rerun recording all report the values they return.
Those files are opened before the world is built (open_outputs, bindings/outputs.py) and written
whole or not at all. A round that fails (its budget, its call depth) is in all of them: each
robot's `status` and the counts at the JSON's top (failures); --strict makes it exit status 3.

--backend emulated runs the same world on emulated SwarmBots (firmware_port/emulated.py: the firmware
image for --target under unicorn, inside the same C world) and writes the same JSON, the same
recording: every world option applies to it. A neighbour capacity the board cannot hold is an
error naming the board's limit.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from ...errors import PscError, UsageError
from ...firmware.build import TARGETS as FIRMWARE_TARGETS
from ...native import status_word
from ...outputs import Output
from .. import layouts, positions, recording
from .. import scenario as scn
from ..metrics import check as check_metric
from ..metrics import live
from ..metrics import metric as make_metric
from ..metrics import values as metric_values
from ..rules import FieldError, cut, from_text, integer, real, show
from ..swarm import Swarm
from ..world import ACTIONS, World
from . import progress, record

_DEFAULT = World()  # the world's defaults are the command line's
DEFAULT_ROBOTS, DEFAULT_COMM_RANGE, DEFAULT_PERIOD = _DEFAULT.robots, _DEFAULT.comm_range, _DEFAULT.period
DEFAULT_ROUNDS = 100


BACKENDS = ("native", "emulated")
Metrics = dict[str, Callable[[Any], float]]  # name -> a metric (sim/metrics.py): fn(swarm)


def _add(group: Any, flag: str, metavar: str, help: str, append: bool = False) -> None:
    group.add_argument(flag, metavar=metavar, help=help, action="append" if append else "store",
                       default=None)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    run = parser.add_argument_group("the run")
    _add(run, "--scenario", "FILE.json", "a whole world from a JSON file (docs/scenarios.md); the "
         "options below override its keys")
    _add(run, "--rounds", "K", f"rounds to run (default {DEFAULT_ROUNDS})")
    _add(run, "--seconds", "S", "simulated seconds to run, instead of --rounds")
    _add(run, "--seed", "S", "run seed: layout, (rnd), phases, loss, noise, failures (default 0)")
    _add(run, "--threads", "N", "threads stepping the robots (results do not depend on it)")
    _add(run, "--budget", "K", "VM instructions per robot per round")
    _add(run, "--nbr-capacity", "K", "the most neighbours a robot hears (default: the largest "
         "neighbour count at the start)")

    lay = parser.add_argument_group("where robots start")
    _add(lay, "--robots", "N", f"how many robots (default {DEFAULT_ROBOTS}; with a CSV layout, the file's count)")
    _add(lay, "--layout", "NAME|FILE.csv", "random (uniform in a sqrt(N) m square, or in the --arena), "
         "grid (sqrt(N) m square), hex (triangular lattice), line, disk (one robot per m² around the "
         "origin), or a file of 'x,y' lines (default random)")
    _add(lay, "--spacing", "M", "metres between neighbours in a grid, hex or line layout (default 1 "
         "for hex and line; grid fills sqrt(N) m)")
    _add(lay, "--order", "layout|spatial", "robot ids as the layout numbers them (default), or spatial: "
         "renumbered along a Z-order curve so that near robots have near ids (rounds several times faster at millions "
         "of robots; which robot has which id changes)")

    time = parser.add_argument_group("time")
    _add(time, "--period", "S", f"seconds per round (default {DEFAULT_PERIOD})")
    _add(time, "--phase", "random|zero|S", "when each robot's first round is")
    _add(time, "--jitter", "F", "each round interval is period x (1 + F u), u uniform in [-1, 1]")
    _add(time, "--drift", "F", "clock rates spread over 1 +- F")
    _add(time, "--tick", "S", "simulation tick (default period / 4)")
    mode = time.add_mutually_exclusive_group()
    mode.add_argument("--sync", dest="sync", action="store_const", const=True, default=None,
                      help="lockstep rounds and a perfect radio: round k sees round k-1's exports")
    mode.add_argument("--async", dest="sync", action="store_const", const=False,
                      help="robots on their own clocks, with the radio below")

    radio = parser.add_argument_group("radio")
    _add(radio, "--comm-range", "R", f"radio range in metres (default {DEFAULT_COMM_RANGE:g})")
    _add(radio, "--loss", "P", "probability a message is lost")
    _add(radio, "--loss-growth", "G", "extra loss probability G x (d / comm-range)² at distance d")
    _add(radio, "--delay", "S", "seconds a message takes to arrive")
    _add(radio, "--noise", "M", "standard deviation (metres per axis) of measured neighbour positions")
    _add(radio, "--timeout", "S", "a neighbour unheard for S seconds is dropped")
    _add(radio, "--history", "K", "messages kept per robot (for delay)")

    world = parser.add_argument_group("the world")
    _add(world, "--arena", "X0,Y0,X1,Y1", "walls around a rectangle (write --arena=-1,... when X0 is negative)")
    _add(world, "--obstacle", "circle:X,Y,R|rect:X0,Y0,X1,Y1", "an obstacle (repeatable)", append=True)
    _add(world, "--light", "disk:X,Y,R[,LEVEL]|point:X,Y,R[,LEVEL]",
         "a lit disk, or a point source falling off as LEVEL / (1 + (d/R)²) (repeatable; LEVEL 1)",
         append=True)
    _add(world, "--button", "TIME:DURATION:IDS", "press the buttons of robots IDS (e.g. 0,3,5-9) "
         "for DURATION seconds (repeatable)", append=True)
    _add(world, "--radius", "M", "robot radius in metres")
    _add(world, "--max-speed", "V", "top speed in m/s")
    _add(world, "--turn-rate", "W", "radians per second a robot turns towards its velocity goal at right "
         "angles (times the sine of the angle to it; default 0: robots never turn)")
    _add(world, "--skin", "M", "metres a moving world's neighbour lists reach beyond the comm range, so they "
         "are rebuilt only once a robot has moved half of it (default comm range / 5; 0: no lists)")
    _add(world, "--heading", "random|zero|RADIANS", "which way robots face at the start")
    _add(world, "--drive", "ID:FILE.csv", "move robot ID along the timed waypoints of FILE ('t,x,y' lines: "
         "seconds, metres), as the paper's radio-controlled leader; its program still runs (repeatable)",
         append=True)
    what = {"fail": "fail", "revive": "reboot", "arrive": "arrive (absent until then)"}
    for action in ACTIONS:
        _add(world, f"--{action}", "TIME:FRACTION|IDS", f"robots that {what[action]} at TIME seconds: a "
             "fraction of the swarm (0.2 or 20%%, chosen by the seed) or ids (3 or 0,4,10-19) "
             "(repeatable)", append=True)

    out = parser.add_argument_group("output")
    _add(out, "--json", "PATH|-", "write the results as JSON to PATH (- for stdout)")
    _add(out, "--every", "K", "also report every K rounds: snapshots in the JSON, a line in the summary")
    _add(out, "--csv", "PATH", "write a time series to PATH: a row per round (every K rounds with --every) "
         "of the failed and alive robots, each metric, and the output's and each probe's mean, min, max")
    _add(out, "--metric", "NAME=SPEC", "a metric to report, SPEC as in a scenario's metrics, e.g. "
         "'leaders={\"count\":\"output\",\"equals\":0}' (repeatable; replaces the scenario's)", append=True)
    out.add_argument("--quiet", action="store_true", help="no progress bar on stderr (and, with --backend "
                     "emulated, no instruction counts)")
    out.add_argument("--strict", action="store_true", help="exit status 3 if any robot's round failed during the "
                     "run (instruction budget, call depth: each robot's 'status' in the JSON), once the outputs "
                     "are written")
    record.add_arguments(parser)

    be = parser.add_argument_group("backend")
    be.add_argument("--backend", choices=BACKENDS, default="native",
                    help="native: the VM built for this machine (default); emulated: each robot the firmware "
                    "image itself under an emulator (about 10,000 robot-rounds a second; prints instructions "
                    "per round)")
    be.add_argument("--target", choices=list(FIRMWARE_TARGETS), default=None,
                    help="the firmware target of --backend emulated (default swarmbot)")


# text -> value ------------------------------------------------------------------------------


def _num(text: str) -> Any:
    """A number if the text reads as one (whole numbers as int, of any length), else the text
    itself, so the field's rule says what it expected (its type and range)."""
    return from_text(text)


def _nums(text: str) -> list[Any]:
    return [_num(t.strip()) for t in text.split(",")]


def _ids(text: str, flag: str) -> list[int | range]:
    """Ids and ranges (5-9 is range(5, 10), never a list: 0-1000000000 costs nothing until the
    world's rule finds it beyond the count)."""
    out: list[int | range] = []
    for part in text.split(","):
        a, sep, b = part.strip().partition("-")
        try:
            lo = integer(a)
            hi = integer(b) if sep else lo
        except ValueError:
            raise PscError(f"{flag} robot ids are whole numbers or ranges like 5-9, got {show(part.strip())}") from None
        if lo < 0 or hi < lo:
            raise PscError(f"{flag} robot ids are whole numbers from 0 or ranges like 5-9, got {show(part.strip())}")
        out.append(range(lo, hi + 1) if sep else lo)
    return out


def _shape(text: str, flag: str, kinds: dict[str, tuple[int, ...]]) -> tuple[str, list[Any]]:
    kind, sep, rest = text.partition(":")
    form = " or ".join(kinds)
    if not sep or kind not in kinds:
        raise PscError(f"{flag} must be {form} followed by ':' and numbers, got {show(text)}")
    values = _nums(rest)
    if len(values) not in kinds[kind]:
        counts = " or ".join(str(k) for k in kinds[kind])
        raise PscError(f"{flag} {kind}: takes {counts} numbers, got {show(text)}")
    return kind, values


def _obstacle(text: str, flag: str) -> Any:
    return _shape(text, flag, {"circle": (3,), "rect": (4,)})[1]


def _light(text: str, flag: str) -> Any:
    kind, values = _shape(text, flag, {"disk": (3, 4), "point": (3, 4)})
    return [kind, *values]


def _button(text: str, flag: str) -> Any:
    parts = text.split(":")
    if len(parts) != 3:
        raise PscError(f"{flag} must be TIME:DURATION:IDS, got {show(text)}")
    return [_num(parts[0]), _num(parts[1]), _ids(parts[2], flag)]


def _event(action: str) -> Any:
    def parse(text: str, flag: str) -> Any:
        t, sep, who = text.partition(":")
        if not sep or not who:
            raise PscError(f"{flag} must be TIME:FRACTION or TIME:IDS, got {show(text)}")
        who = who.strip()
        if who.endswith("%"):
            frac = _num(who[:-1])
            return [_num(t), action, real(frac) / 100 if isinstance(frac, (int, float)) else who]
        if "." in who:  # a fraction is written with a decimal point: 1 is robot 1, 1.0 everyone
            return [_num(t), action, _num(who)]
        return [_num(t), action, _ids(who, flag)]
    return parse


def _plain(text: str, flag: str) -> Any:
    return _num(text)


def _positions_file(name: str, value: Any) -> bool:
    """--layout FILE that is not a .csv: positions by another name (layout_of reads them)."""
    return name == "layout" and isinstance(value, str) and value not in layouts.NAMES and Path(value).is_file()


def _drive(text: str, flag: str) -> Any:
    robot, sep, path = text.partition(":")
    if not sep or not path:
        raise PscError(f"{flag} must be ID:FILE.csv, got {show(text)}")
    try:
        way = layouts.path_from_csv(path)
    except layouts.LayoutError as e:
        raise PscError(f"{flag} {e}") from None
    return (_num(robot), way)


# option dest -> (field, parser of its text); the parsed value is checked by World's rule for the
# field (or scenario.RUN's); lists gather several options into one field
OPTIONS: dict[str, tuple[str, Any]] = {
    "seed": ("seed", _plain), "rounds": ("rounds", _plain), "seconds": ("seconds", _plain),
    "every": ("every", _plain), "spacing": ("spacing", _plain), "threads": ("threads", _plain),
    "budget": ("budget", _plain), "nbr_capacity": ("nbr_capacity", _plain), "robots": ("robots", _plain),
    "layout": ("layout", _plain), "order": ("order", _plain), "period": ("period", _plain), "phase": ("phase", _plain),
    "jitter": ("jitter", _plain), "drift": ("drift", _plain), "tick": ("tick", _plain),
    "comm_range": ("comm_range", _plain), "loss": ("loss", _plain), "loss_growth": ("loss_growth", _plain),
    "delay": ("delay", _plain), "noise": ("noise", _plain), "timeout": ("timeout", _plain),
    "history": ("history", _plain), "arena": ("arena", lambda t, f: _nums(t)),
    "obstacle": ("obstacles", _obstacle), "light": ("lights", _light), "button": ("buttons", _button),
    "radius": ("radius", _plain), "max_speed": ("max_speed", _plain),
    "turn_rate": ("turn_rate", _plain), "skin": ("skin", _plain),
    "heading": ("heading", _plain),
    "fail": ("events", _event("fail")), "revive": ("events", _event("revive")),
    "arrive": ("events", _event("arrive")), "drive": ("drive", _drive),
}


def _flag(dest: str) -> str:
    return "--" + dest.replace("_", "-")


FIELD_FLAGS = {"events": "--fail/--revive/--arrive", "obstacles": "--obstacle", "lights": "--light",
               "buttons": "--button"}


def field_flag(name: str) -> str:
    """The option that sets a field (a scenario's key), for messages."""
    return FIELD_FLAGS.get(name) or _flag(name)


def fields_of(args: argparse.Namespace) -> tuple[dict[str, Any], scn.Scenario | None]:
    """The run's fields: the scenario's, overridden by the options given."""
    sc = None
    fields: dict[str, Any] = {}
    if getattr(args, "scenario", None):
        sc = scn.load(args.scenario)
        fields.update(sc.fields)
    given: dict[str, Any] = {}
    for dest, (name, parse) in OPTIONS.items():
        raw = getattr(args, dest, None)
        if raw is None:
            continue
        if not all(isinstance(t, str) for t in (raw if isinstance(raw, list) else [raw])) or raw == []:
            raise PscError(f"{_flag(dest)} needs a value")  # argparse's reading of --seed=-- (an empty list)
        if isinstance(raw, list):  # a repeatable option: each value checked as an item of its list
            items = given.setdefault(name, [])
            for text in raw:
                value = parse(text, _flag(dest))
                try:
                    items.extend(scn.check(name, [value]))
                except FieldError as e:
                    raise PscError(f"{_flag(dest)} {cut(text)}: {e.problem.removeprefix('item 0 ')}") from None
            continue
        value = parse(raw, _flag(dest))
        try:
            given[name] = value if _positions_file(name, value) else scn.check(name, value)
        except FieldError as e:
            raise PscError(f"{_flag(dest)} {e.problem}") from None
    if "rounds" in given and "seconds" in given:
        raise PscError("give --rounds or --seconds, not both")
    if "rounds" in given:
        fields.pop("seconds", None)
    if "seconds" in given:
        fields.pop("rounds", None)
    if isinstance(given.get("layout"), str) and given["layout"] not in layouts.NAMES:
        fields.pop("robots", None)  # a positions file on the command line: its count, not the scenario's
    if getattr(args, "sync", None) is not None:
        given["sync"] = args.sync
    fields.update(given)
    return fields, sc


def metrics_of(args: argparse.Namespace, sc: scn.Scenario | None) -> Metrics:
    """The run's metrics: --metric's if given, else the scenario's."""
    given = getattr(args, "metric", None)
    if not given:
        return dict(sc.metrics) if sc is not None else {}
    out: Metrics = {}
    for text in given:
        name, sep, spec = text.partition("=")
        if not sep:
            raise PscError(f"--metric must be NAME=SPEC, SPEC a JSON object like {{\"mean\": \"output\"}}, "
                           f"got {show(text)}")
        try:
            out[name] = make_metric(scn.parse_json(spec, f"--metric {cut(name)}: SPEC"), name)
        except json.JSONDecodeError as e:
            raise PscError(f"--metric {cut(name)}: SPEC is not JSON: {e.msg}, got {show(spec)}") from None
        except FieldError as e:
            raise PscError(f"--metric {cut(text)}: {e}") from None
    return out


def check_metrics(metrics: Metrics, swarm: Any, args: argparse.Namespace, sc: scn.Scenario | None) -> None:
    """Each metric against the swarm (its probes, its count) before the run: an error naming the
    --metric option, or the scenario file and its 'metrics' key."""
    texts = {text.partition("=")[0]: text for text in getattr(args, "metric", None) or ()}
    for name, metric in metrics.items():
        try:
            check_metric(name, metric, swarm)
        except FieldError as e:
            where = f"--metric {cut(texts[name])}" if name in texts else f"{sc.path}: 'metrics'" if sc else "metric"
            raise PscError(f"{where}: metric {name!r}: {e.problem}") from None


# the world ----------------------------------------------------------------------------------

def world_of(fields: dict[str, Any]) -> World:
    """The World the fields describe (a positions file read into an array); FieldError for the
    rules that join fields."""
    kw = {k: v for k, v in fields.items() if k in scn.WORLD}
    kw["layout"] = scn.layout_of(fields)
    return World(**kw)


def blame(e: FieldError, args: argparse.Namespace, sc: scn.Scenario | None, cls: type = PscError,
          then: str = "") -> PscError:
    """A field's refusal as the user wrote it: naming the option that set the field, or else the
    scenario file and key."""
    if e.field not in scn.WORLD and e.field not in scn.RUN:
        return cls(f"{e}{then}")
    if sc is not None and not _given(args, e.field):
        return cls(f"{sc.path}: {e.field!r} {e.problem}{then}")
    texts = [(_flag(dest), text) for dest, (field, _) in OPTIONS.items() if field == e.field
             for text in (getattr(args, dest, None) if isinstance(getattr(args, dest, None), list) else ())]
    if e.item is not None and e.item < len(texts):  # the option's own text, as fields_of's messages name it
        flag, text = texts[e.item]
        return cls(f"{flag} {cut(text)}: {e.detail}{then}")
    return cls(f"{field_flag(e.field)} {e.problem}{then}")


def make_swarm(program: bytes, world: World, seed: int) -> tuple[Swarm, str]:
    """The swarm running `program` in `world`, and its mode ("sync" or "async")."""
    try:
        return Swarm(program, world, seed=seed), "sync" if world.sync else "async"
    except MemoryError as e:
        raise PscError(str(e) or "no memory for the swarm") from None


def _given(args: argparse.Namespace, name: str) -> bool:
    """Whether the options (not the scenario file) set the field `name`."""
    if name == "sync":
        return getattr(args, "sync", None) is not None
    return any(getattr(args, dest, None) is not None for dest, (field, _) in OPTIONS.items() if field == name)


def make_emulated(program: bytes, world: World, seed: int, args: argparse.Namespace) -> tuple[Swarm, str]:
    """The EmulatedSwarm running `program` in `world` on args.target, counting instructions
    unless --quiet, and its mode; PscError if the firmware cannot be built or does not start."""
    from ...firmware.build import BuildError
    from ...firmware.emulated import EmulatedSwarm, FirmwareHalted

    target = args.target or "swarmbot"
    try:
        swarm = EmulatedSwarm(program, world, seed=seed, target=target, count=not args.quiet)
    except (BuildError, FirmwareHalted) as e:
        raise PscError(f"--backend emulated, {target} firmware: {e}") from None
    return swarm, "sync" if world.sync else "async"


def instruction_report(swarm: Any) -> str | None:
    """Instructions per robot per round, and the round time they imply at the target's clock."""
    n = swarm.instructions()
    rounds = int(n["rounds"].sum())
    if not rounds:
        return None
    hz, period_ms = swarm.cpu_hz, swarm.period_us / 1e3
    mean, i = float(n["total"].sum()) / rounds, int(n["most"].argmax())
    most = int(n["most"][i])
    return (f"emulated {swarm.target}: {mean:,.0f} instructions per robot per round on average, {most:,} at most "
            f"(robot {i}, its round {int(n['most_round'][i])}); at {hz / 1e6:g} MHz and one instruction a cycle "
            f"that is {mean / hz * 1e3:.3g} ms and {most / hz * 1e3:.3g} ms of the {period_ms:g} ms round "
            f"(a round's budget: {swarm.round_budget:,} VM instructions)")


# output -------------------------------------------------------------------------------------

def json_number(x: float) -> float:
    """A float32 as JSON: its shortest round-tripping decimal. Infinities and NaN stay floats, which
    json.dumps writes as the bare numbers `Infinity`, `-Infinity` and `NaN` (docs/simulator.md)."""
    if not math.isfinite(x):
        return x
    return float(str(np.float32(x)))


def _jsonable(v: Any) -> Any:
    if isinstance(v, list):
        return [_jsonable(x) for x in v]
    if isinstance(v, float):
        return json_number(v)
    return v


def _shown(v: Any) -> str:
    """A robot's value for the summary: as in the JSON, but infinity and NaN as `inf` and `nan`."""
    if isinstance(v, list):
        return "[" + ", ".join(_shown(x) for x in v) + "]"
    return repr(json_number(v)) if isinstance(v, float) else str(v)


def _probes(swarm: Swarm) -> dict[str, np.ndarray]:
    """Each probe's (N, width) values (none on the emulated backend)."""
    return {p: np.asarray(swarm.probe(p)) for p in swarm.probe_names}


def _probe_json(row: np.ndarray) -> float | list[float]:
    """One robot's probe: a number for a probe of width 1, else a list."""
    values = [json_number(float(x)) for x in row]
    return values[0] if len(values) == 1 else values


def results(swarm: Swarm) -> list[dict[str, Any]]:
    """Each robot's entry in the JSON; its `status` is how its latest round ended, in the VM's
    words ("ok", "budget", "depth": native.status_word), its `value` that round's output (or,
    when the round failed, the output it kept from the round before)."""
    pos, rgb, alive, status = swarm.positions, swarm.rgb, swarm.alive, swarm.status
    probes = _probes(swarm)
    words = {int(k): status_word(int(k)) for k in np.unique(status)}
    out = []
    for i in range(swarm.n):
        r = {"id": i, "position": [json_number(float(pos[i, 0])), json_number(float(pos[i, 1]))],
             "value": _jsonable(swarm.value(i)), "rgb": [json_number(float(c)) for c in rgb[i]],
             "alive": bool(alive[i]), "status": words[int(status[i])]}
        if probes:
            r["probes"] = {p: _probe_json(v[i]) for p, v in probes.items()}
        out.append(r)
    return out


def _fmt(v: np.ndarray) -> str:
    return " ".join(f"{x:.4g}" for x in v)


def _finite_stats(swarm: Swarm, values: np.ndarray) -> str | None:
    """'K; min .., mean .., max ..' over the K robots that are alive (not failed by an event) and
    whose columns are all finite, or None when there are none."""
    v = np.asarray(values)[np.asarray(swarm.alive, bool)]
    finite = v[np.isfinite(v).all(axis=1)]
    if not len(finite):
        return None
    return (f"{len(finite)}; min {_fmt(finite.min(axis=0))}, mean {_fmt(finite.mean(axis=0))}, "
            f"max {_fmt(finite.max(axis=0))}")


def _finite_line(swarm: Any) -> str:
    stats = _finite_stats(swarm, swarm.outputs)
    return f"finite outputs: {stats}" if stats else "no finite outputs"


def motion_line(start: np.ndarray, swarm: Any) -> str | None:
    """Where the robots went, if any moved: the live robots' spread (radius of gyration) and
    connected groups at the comm range, at the start and now, and how far they moved (None when
    no robot moved)."""
    now = np.asarray(swarm.positions, np.float64)
    ok = live(swarm)
    step = np.hypot(*(now - start).T)[ok]
    if not step.size or not step.max() > 0:
        return None
    r = swarm.world.comm_range
    before = (positions.spread(start, ok), positions.groups(start, r, ok))
    after = (positions.spread(now, ok), positions.groups(now, r, ok))
    return (f"robots moved: spread {before[0]:.3g} m -> {after[0]:.3g} m, groups at the comm range "
            f"{before[1]} -> {after[1]}; each moved {step.mean():.3g} m on average, {step.max():.3g} m at most")


def _metric_values(swarm: Any, metrics: Metrics) -> dict[str, float]:
    return metric_values(metrics, swarm)  # a FieldError (a PscError) names the metric


def _metrics_json(swarm: Any, metrics: Metrics) -> dict[str, float]:
    """The metrics as JSON: float64 as they are (they are not a float32 VM's)."""
    return _metric_values(swarm, metrics)


def _summary(swarm: Any, mode: str, metrics: Metrics, out: Any, start: np.ndarray) -> None:
    o = swarm.outputs
    print(f"{swarm.n} robots, {swarm.round} rounds ({mode}), {swarm.time:.4g} s simulated, output width "
          f"{o.shape[1]}", file=out)
    print(f"memory: {swarm.nbytes / swarm.n:.0f} bytes a robot, {swarm.nbytes / 1e6:.4g} MB", file=out)
    moved = motion_line(start, swarm)
    if moved:
        print(moved, file=out)
    alive = swarm.alive
    if not np.all(alive):
        print(f"failed robots: {swarm.n - int(np.count_nonzero(alive))}", file=out)
    if swarm.failed:
        errs = ", ".join(f"{k} x{v}" for k, v in swarm.errors().items())
        print(f"robots whose last round failed: {swarm.failed} ({errs})", file=out)
    if swarm.failed_rounds:
        print(f"robot-rounds that failed during the run: {swarm.failed_rounds}", file=out)
    if swarm.process_drops:
        print(f"processes refused for want of room (spawn's capacity), robot-rounds: {swarm.process_drops}", file=out)
    finite = o[np.isfinite(o).all(axis=1)]
    if len(finite):
        print(_finite_line(swarm), file=out)
    if len(finite) < swarm.n:
        print(f"non-finite outputs: {swarm.n - len(finite)}", file=out)
    for i in range(min(swarm.n, 5)):
        print(f"  robot {i}: {_shown(swarm.value(i))}", file=out)
    if swarm.n > 5:
        print(f"  ... ({swarm.n - 5} more; --json for all)", file=out)
    for name, value in _metric_values(swarm, metrics).items():
        print(f"metric {name}: {value:.6g}", file=out)
    for name, values in _probes(swarm).items():
        stats = _finite_stats(swarm, values)
        print(f"probe {name}: finite {stats}" if stats else f"probe {name}: no finite values", file=out)


def _stat_names(name: str, width: int) -> list[str]:
    """The CSV columns of recording.summary's [mean, min, max] per column: NAME_mean, ... for one
    column, NAME_mean_0, NAME_min_0, NAME_max_0, NAME_mean_1, ... for several."""
    stats = ("mean", "min", "max")
    return [f"{name}_{s}" for s in stats] if width == 1 else [f"{name}_{s}_{k}" for k in range(width) for s in stats]


class Series:
    """The --csv time series: a row for round 0, every `every` rounds after, and the last round,
    written to `out` (an Output opened before the run: committed by close(), when every row is
    written, else nothing is left at its path)."""

    def __init__(self, out: Output, swarm: Any, metrics: Metrics, every: int) -> None:
        self.metrics, self.every, self.out = metrics, every, out
        self.probes = list(swarm.probe_names)
        header = ["round", "seconds", "failed", "alive", *metrics,
                  *_stat_names("output", np.asarray(swarm.outputs).shape[1])]
        for p in self.probes:
            header += _stat_names(f"probe.{p}", swarm.probe(p).shape[1])
        clash = sorted({h for h in header if header.count(h) > 1})
        if clash:
            raise PscError(f"--csv: metric {clash[0]!r} is also the name of another column; rename it")
        self.file = out.open()
        self.writer = csv.writer(self.file)
        self._row(header)
        self.last: int | None = None  # the last round written

    def _row(self, row: list[Any]) -> None:
        try:
            self.writer.writerow(row)
        except OSError as e:  # a full disk, a file size limit: the run stops here
            raise self.out.error(e) from None

    def record(self, swarm: Any) -> None:
        """Write the swarm's row if its round is due."""
        rnd = int(swarm.round)
        if self.last is None or rnd >= self.last - self.last % self.every + self.every:
            self._write(swarm)

    def _write(self, swarm: Any) -> None:
        ok = live(swarm)
        row: list[Any] = [int(swarm.round), round(float(swarm.time), 6), int(swarm.failed),
                          int(np.count_nonzero(swarm.alive)),
                          *_metric_values(swarm, self.metrics).values(),
                          *recording.summary(np.asarray(swarm.outputs)[ok])]
        for p in self.probes:
            row += recording.summary(np.asarray(swarm.probe(p))[ok])
        self._row(row)
        self.last = int(swarm.round)

    def close(self, swarm: Any) -> None:
        """Write the last round's row if it is not written yet, and commit the file."""
        if self.out.done:
            return
        try:
            if self.last != int(swarm.round):
                self._write(swarm)
            self.out.commit()
        finally:
            self.out.discard()  # when a row could not be written (after commit(): nothing to do)

    def discard(self) -> None:
        self.out.discard()


# running ------------------------------------------------------------------------------------

def _run(swarm: Any, fields: dict[str, Any], period: float, bar: progress.Progress, every: int | None,
         on_snapshot: Any, samplers: list[recording.Recorder | Series]) -> None:
    """Run for the fields' rounds or seconds, calling bar.update, on_snapshot (every K rounds) and
    each sampler, the CSV series and the rerun recorder (which write their due rounds)."""
    seconds = fields.get("seconds")
    total = bar.total
    step = progress.every(total) if bar.enabled else None
    for k in (every, *(s.every for s in samplers)):
        if k is not None:
            step = k if step is None else math.gcd(step, k)
    last_snap = [0]

    def callback(s: Any) -> None:
        bar.update(s.round)
        if every is not None and s.round >= last_snap[0] + every:
            last_snap[0] = s.round - s.round % every
            on_snapshot(s)
        for sampler in samplers:
            sampler.record(s)

    kw: dict[str, Any] = {"seconds": seconds} if seconds is not None else {
        "rounds": fields.get("rounds", DEFAULT_ROUNDS)}
    if step is not None:  # every counts rounds with rounds=, seconds with seconds=
        kw.update(every=step if seconds is None else step * period, callback=callback)
    swarm.run(**kw)


def run(args: argparse.Namespace, program_bytes: bytes | None) -> int:
    """Run the options' world; what the user got wrong is a PscError (bindings/psc.py's main
    reports it), a program that does not compile CompileErrors."""
    fields, sc = fields_of(args)
    metrics = metrics_of(args, sc)
    if program_bytes is None:
        program_bytes = sc.program_bytes() if sc is not None else None
        if program_bytes is None:
            where = f"{sc.path} names no program ('program' or 'expr')" if sc else "no program"
            raise PscError(f"{where}: give SRC.proto, OUT.psb or -e EXPR")
    seed = fields.get("seed", 0)
    emulated = getattr(args, "backend", "native") == "emulated"
    if not emulated and getattr(args, "target", None) is not None:
        raise UsageError("--target is the firmware target of --backend emulated; add --backend emulated")
    outs = open_outputs(args)
    try:
        return _simulate(args, program_bytes, fields, sc, metrics, seed, emulated, outs)
    finally:
        for out in outs.values():
            out.discard()  # what was not committed: the run did not end well


def open_outputs(args: argparse.Namespace) -> dict[str, Output]:
    """--json, --csv and --rerun's files, opened before anything is built or run, so a path that
    cannot be written fails at once naming its option (bindings/outputs.py). Each is committed
    when it is written whole: the JSON at the end, the CSV and the recording when the run ends
    or is interrupted (Ctrl-C, SIGTERM, stdout closed), with the rounds up to there."""
    outs: dict[str, Output] = {}
    try:
        for key, flag in (("json", "--json"), ("csv", "--csv"), ("rerun", "--rerun")):
            path = getattr(args, key, None)
            if path is not None and not (key == "json" and path == "-"):
                outs[key] = Output(path, flag)
    except BaseException:
        for out in outs.values():
            out.discard()
        raise
    return outs


def _simulate(args: argparse.Namespace, program_bytes: bytes, fields: dict[str, Any], sc: scn.Scenario | None,
              metrics: Metrics, seed: int, emulated: bool, outs: dict[str, Output]) -> int:
    try:
        world = world_of(fields)
        if emulated:
            swarm, mode = make_emulated(program_bytes, world, seed, args)
        else:
            swarm, mode = make_swarm(program_bytes, world, seed)
        swarm.span(**({"seconds": fields["seconds"]} if "seconds" in fields else
                      {"rounds": fields.get("rounds", DEFAULT_ROUNDS)}))  # a run past the clock's end
    except FieldError as e:  # the rules that join fields, or robot ids beyond the count
        raise blame(e, args, sc) from None
    period = world.period if isinstance(world.period, (int, float)) else float(np.mean(world.period))
    total = (round(fields["seconds"] / period) if "seconds" in fields
             else fields.get("rounds", DEFAULT_ROUNDS))
    quiet = args.quiet or args.json == "-"
    bar = progress.Progress(total, enabled=False if quiet else None)
    snapshots: list[dict[str, Any]] = []
    every = fields.get("every")

    def on_snapshot(s: Any) -> None:
        if args.json is not None:
            snap = {"round": s.round, "results": results(s)}
            snap["seconds"] = json_number(s.time)
            snap.update(failures(s))
            if metrics:
                snap["metrics"] = _metrics_json(s, metrics)
            snapshots.append(snap)
        else:
            values = ", ".join(f"{k} {v:.6g}" for k, v in _metric_values(s, metrics).items())
            bar.write(f"round {s.round}: {_finite_line(s)}" + (f"; {values}" if values else ""), sys.stdout)

    check_metrics(metrics, swarm, args, sc)  # a probe the program lacks fails now, not after the run
    samplers: list[recording.Recorder | Series] = []  # closed (their last round written) when the run ends
    try:
        if "csv" in outs:
            samplers.append(Series(outs["csv"], swarm, metrics, every or 1))
        rec = record.attach(swarm, args, metrics=metrics, output=outs.get("rerun"))
        if rec is not None:
            samplers.append(rec)
        for sampler in samplers:
            sampler.record(swarm)  # the state before the first round
        if every is not None:
            on_snapshot(swarm)     # and so do the snapshots: round 0 first
        start = np.array(swarm.positions, np.float64)  # the summary says where the robots went
        with bar:
            _run(swarm, fields, period, bar, every, on_snapshot, samplers)
    except (KeyboardInterrupt, BrokenPipeError):  # stopped by the user: the rounds so far, whole
        for sampler in samplers:
            sampler.close(swarm)
        raise
    except BaseException:  # a write that failed, or a bug: nothing half-written is left
        for sampler in samplers:
            sampler.discard()
        raise
    for sampler in samplers:
        sampler.close(swarm)
    report = instruction_report(swarm) if emulated and not args.quiet else None
    if args.json is None:
        _summary(swarm, mode, metrics, sys.stdout, start)
        if report:
            print(report, file=sys.stdout)
        wrote(outs, args)
        return strict(args, swarm)
    if report:
        print(report, file=sys.stderr)
    layout = fields.get("layout", "random")
    doc: dict[str, Any] = {"robots": swarm.n, "rounds": swarm.round, "seed": seed, "mode": mode,
                           "comm_range": world.comm_range,
                           "layout": layout if isinstance(layout, str) else "positions", "order": world.order}
    doc["seconds"] = json_number(swarm.time)
    doc.update(failures(swarm))
    if sc is not None:
        doc["scenario"] = str(sc.path)
    if metrics:
        doc["metrics"] = _metrics_json(swarm, metrics)
    doc["results"] = results(swarm)
    if every is not None:
        doc["snapshots"] = snapshots
    text = json.dumps(doc, separators=(",", ":"))
    if args.json == "-":
        sys.stdout.write(text + "\n")
    else:
        outs["json"].write(text + "\n")
        outs["json"].commit()
    wrote(outs, args)
    return strict(args, swarm)


def wrote(outs: dict[str, Output], args: argparse.Namespace) -> None:
    """One line on stderr for each file the run wrote (not with --quiet): `wrote run.json (2,345 bytes)`."""
    if args.quiet:
        return
    for key in ("json", "csv", "rerun"):
        if key in outs and outs[key].done:
            print(f"wrote {outs[key].path} ({_size(outs[key].path)})", file=sys.stderr)


def _size(path: Path) -> str:
    try:
        n = path.stat().st_size
    except OSError:  # written in place to a device (/dev/stdout): no size to speak of
        return "written in place"
    return f"{n:,} bytes" if n < 10_000 else f"{n / 1e3:,.0f} kB" if n < 10_000_000 else f"{n / 1e6:,.0f} MB"


class RoundsFailed(PscError):
    """--strict, and robots' rounds failed: exit status 3, after every output is written."""

    status = 3


def failures(swarm: Any) -> dict[str, Any]:
    """What the JSON says at its top of the rounds that failed: `failed`, the robots whose latest
    round failed (each robot's `status` says how), `failed_rounds`, the robot-rounds that failed
    during the whole run, `errors`, the latest rounds' failures by status, and `process_drops`, the
    processes robots refused for want of room in a spawn's table (once a round for each)."""
    codes, counts = np.unique(np.asarray(swarm.status)[np.asarray(swarm.status) != 0], return_counts=True)
    return {"failed": int(swarm.failed), "failed_rounds": int(swarm.failed_rounds),
            "errors": {status_word(int(c)): int(k) for c, k in zip(codes, counts)},
            "process_drops": int(swarm.process_drops)}


def strict(args: argparse.Namespace, swarm: Any) -> int:
    """0, or with --strict RoundsFailed (exit status 3) if any robot's round failed during the run."""
    if not getattr(args, "strict", False) or not swarm.failed_rounds:
        return 0
    latest = ", ".join(f"{k} x{v}" for k, v in failures(swarm)["errors"].items())
    now = f"; the latest round failed on {swarm.failed} robots ({latest})" if swarm.failed else ""
    raise RoundsFailed(f"--strict: {swarm.failed_rounds} robot-round{'s' if swarm.failed_rounds != 1 else ''} "
                       f"failed during the run{now}")
