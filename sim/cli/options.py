"""`psc sim`'s options: the argparse arguments, what each option's text becomes, and which
World field (or run key) it sets.

Options are read as text, turned into values here and checked by World's rule for their field
(sim/world.py; scenario files use the same), so every bad value is a PscError naming the option,
which psc reports as one line and exit status 1. The world is, lowest first: the defaults, the
scenario file (--scenario), the options given; a repeatable option replaces its whole list.
blame() names the option (or the scenario key) a field's refusal came from.
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

from ...errors import PscError
from ...firmware.build import TARGETS as FIRMWARE_TARGETS
from .. import layouts
from .. import scenario as scn
from ..metrics import check as check_metric
from ..metrics import metric as make_metric
from ..rules import FieldError, cut, from_text, integer, real, show
from ..world import ACTIONS, World
from . import record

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


def _given(args: argparse.Namespace, name: str) -> bool:
    """Whether the options (not the scenario file) set the field `name`."""
    if name == "sync":
        return getattr(args, "sync", None) is not None
    return any(getattr(args, dest, None) is not None for dest, (field, _) in OPTIONS.items() if field == name)
