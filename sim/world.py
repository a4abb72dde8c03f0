"""World: everything about a simulated swarm except the program and the seed (docs/simulator.md).

A World is plain data with defaults; Swarm(program, world, seed=...) turns it into arrays and C.
Scalars that vary by robot (period, phase, jitter, drift, heading) also take one value per
robot. Field names are stable: the command line and scenario files build Worlds by name.

    World(layout="random", robots=1000, comm_range=2.0, loss=0.3, noise=0.02)
    World(layout=positions_array, sync=True)     # lockstep rounds and a perfect radio

World is also the one place where the simulator's values are checked. Each field has one rule
(RULES, below), run whenever the field is set: World(...), world.replace(...) and world.loss = x
all check, and a bad value is a FieldError naming the field ("drift must be ..., got 0.7").
The rules that join fields (one period per robot in a sync world, one value per robot, robot ids
below the count) run at construction and again in Swarm, once the count is known. The scenario
loader (sim/scenario.py) and psc sim's options (sim/cli/simulate.py) check each value with
World.check(name, value) and put the key or the option in front of the message. RUN holds the
rules of the run's own numbers (seed, rounds, seconds, every), which Swarm uses too.

Each rule knows the type the C keeps its value in (docs/simulator.md has the table): lengths
and coordinates float32, durations 32-bit microseconds, moments 64-bit microseconds computed in
doubles (MAX_TIME), counts and ids uint32. A number of any size reaches a rule as the number it
is (from_text and integer read text, real converts) and is refused by its size; show() quotes a
value in at most about 200 characters.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Callable
from dataclasses import dataclass, fields, replace
from typing import Any

import numpy as np

from ..errors import PscError
from ..native import DEFAULT_BUDGET
from . import layouts
from .concrete import Concrete

U32_MAX = 0xFFFFFFFF
MIN_ROBOTS_PER_THREAD = 32  # fewer robots a thread than this, and threads cost more than they give


def _us(seconds: float) -> int:
    """Seconds as whole microseconds (the rules keep the C's 32-bit ones in range)."""
    return int(round(float(seconds) * 1e6))
MAX_SECONDS = U32_MAX / 1e6     # periods, ticks, delays and timeouts are 32-bit microseconds in C
MAX_TIME_US = 1 << 53           # world time is uint64 microseconds, which sim/engine/clock.c computes in
MAX_TIME = MAX_TIME_US / 1e6    # doubles, exact below 2^53: 9.007e9 s (285 years) ends every run
F32_MAX = layouts.F32_MAX       # positions, ranges, speeds, headings are float32 in C
MAX_ROBOTS = U32_MAX - 1        # robot ids are uint32, and U32_MAX is no robot
MAX_ID = MAX_ROBOTS - 1
MAX_DRIFT = 0.5                 # clock rates 1 + drift stay in (0.5, 1.5), as sim/engine/clock.c needs
MAX_HISTORY = 1 << 16
MAX_NBR_CAPACITY = (1 << 24) - 1
ACTIONS = ("fail", "revive", "arrive")   # what an event does to its robots (Swarm._apply_due)
LIGHT_KINDS = ("disk", "point")
STARTS = ("random", "zero")     # the named phases and headings
ORDERS = ("layout", "spatial")  # how robots are numbered: as the layout numbers them, or near ones near


class FieldError(PscError, ValueError):
    """A bad value for one field: `field` names it (a World field, or a scenario's run key),
    `problem` says what is wrong ("must be ..., got ..."); str(e) is both. For a list's item,
    `item` is its index and `detail` the problem of that item alone (psc names the option that
    gave it: simulate.blame)."""

    def __init__(self, field: str, problem: str, item: int | None = None, detail: str | None = None) -> None:
        super().__init__(field, problem)
        self.field, self.problem = field, problem
        self.item, self.detail = item, problem if detail is None else detail

    def __str__(self) -> str:
        return f"{self.field} {self.problem}"


class Bad(Exception):
    """A rule's refusal: the problem, without the field (checked() names the field); of a list's
    item, its index and that item's own problem as data (Bad.of_item)."""

    def __init__(self, problem: str, item: int | None = None, detail: str | None = None) -> None:
        super().__init__(problem)
        self.item, self.detail = item, problem if detail is None else detail

    @classmethod
    def of_item(cls, k: int, problem: Any) -> Bad:
        return cls(f"item {k} {problem}", k, str(problem))


Rule = Callable[[Any], Any]


def checked(field: str, rule: Rule, value: Any) -> Any:
    """rule(value), normalised, or a FieldError naming the field."""
    try:
        return rule(value)
    except Bad as e:
        raise FieldError(field, str(e), e.item, e.detail) from None


# values: each rule takes a value (Python's, a scenario's JSON or a parsed option) and returns it
# normalised, or raises Bad

SHOW_ITEMS = 6      # a message quotes at most this many items of a list, then says how many more
SHOW_CHARS = 60     # and at most about this many characters of a string
MAX_DIGITS = 10 ** 6  # an integer read from text keeps its digits up to this many (integer())


def show(v: Any) -> str:
    """A value as a message quotes it: JSON-like, short whatever its size (the first items of a
    long list and how many more, a long string cut, a huge integer by its digits, and the whole
    at most about 200 characters)."""
    text = _show(v, 0)
    return text if len(text) <= 200 else text[:160] + " ..."


def _show(v: Any, depth: int) -> str:
    if isinstance(v, str):
        cut = v if len(v) <= SHOW_CHARS else v[:SHOW_CHARS - 20]
        text = repr(cut) if depth == 0 else json.dumps(cut)
        return text if cut is v else f"{text}... ({len(v)} characters)"
    if isinstance(v, (bool, np.bool_)):
        return "true" if v else "false"
    if isinstance(v, (int, np.integer)):
        v = int(v)
        if v.bit_length() <= 64:
            return str(v)
        try:
            digits = len(str(abs(v)))
        except ValueError:  # more digits than str() makes (4300)
            digits = math.floor(v.bit_length() * math.log10(2)) + 1  # or one more than it has:
            digits -= digits <= MAX_DIGITS and abs(v) < 10 ** (digits - 1)
        if digits > MAX_DIGITS:
            return f"a{' negative' if v < 0 else ''} number of more than {MAX_DIGITS:,} digits"
        return f"a{' negative' if v < 0 else ''} {digits}-digit number"
    if isinstance(v, (float, np.floating)):
        return json.dumps(float(v)) if math.isfinite(v) else repr(float(v))
    if isinstance(v, range):
        return f"{_show(v.start, 1)}-{_show(v.stop - 1, 1)}" if v.start < v.stop else "[]"
    if isinstance(v, np.ndarray):
        if v.size > 8:
            return f"an array of shape {v.shape}"
        v = v.tolist()
    if isinstance(v, dict):
        if depth >= 4:
            return "{...}"
        shown = [f"{_show(str(k), 1)}: {_show(x, depth + 1)}" for k, x in list(v.items())[:SHOW_ITEMS]]
        return "{" + ", ".join(shown + [f"... and {len(v) - SHOW_ITEMS} more"] * (len(v) > SHOW_ITEMS)) + "}"
    if isinstance(v, (list, tuple)):
        if depth >= 4:
            return "[...]"
        shown = [_show(x, depth + 1) for x in v[:SHOW_ITEMS]]
        return "[" + ", ".join(shown + [f"... and {len(v) - SHOW_ITEMS} more"] * (len(v) > SHOW_ITEMS)) + "]"
    text = repr(v)
    return text if len(text) <= SHOW_CHARS else text[:SHOW_CHARS - 20] + f"... ({len(text)} characters)"


def cut(text: str) -> str:
    """Text a message repeats as it is (an option's, with its paths), cut when long: it may be megabytes."""
    return text if len(text) <= 200 else f"{text[:160]}... ({len(text)} characters)"


def is_number(v: Any) -> bool:
    return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, (bool, np.bool_))


def scalar(v: Any) -> Any:
    """A 0-d numpy array as the number it holds; anything else as it is."""
    return v.item() if isinstance(v, np.ndarray) and v.ndim == 0 else v


def real(v: Any) -> float:
    """A number as a float64: an integer too large for one is +-inf (so rules refuse it, as
    they refuse inf, rather than fail converting it)."""
    try:
        return float(v)
    except OverflowError:
        return math.inf if v > 0 else -math.inf


def integer(text: str) -> int:
    """A decimal integer's text as an int, of any length: beyond Python's 4300 digits for str ->
    int, one of the same sign and number of digits (up to MAX_DIGITS; every rule refuses it, by
    its size). ValueError when the text is no integer."""
    try:
        return int(text, 10)
    except ValueError:
        t = text.strip()
        digits = t[1:] if t[:1] in "+-" else t
        if not (len(digits) > 4000 and digits.isascii() and digits.isdigit()):
            raise
        big = int(digits[:4000]) * 10 ** (min(len(digits), MAX_DIGITS + 1) - 4000)  # (more: slow, and refused)
        return -big if t.startswith("-") else big


def from_text(text: str) -> Any:
    """An option's text as the number it reads as (a whole number as an int, of any length),
    else the text itself, so the field's rule says what it expected."""
    try:
        return integer(text)
    except ValueError:
        pass
    try:
        return float(text)
    except ValueError:
        return text


def float32_ok(x: Any) -> Any:
    """Where float64 values stay finite as float32 (what the C keeps): |x| up to F32_MAX."""
    with np.errstate(over="ignore", invalid="ignore"):
        return np.isfinite(np.asarray(x, np.float64).astype(np.float32))


def float_array(v: Any) -> np.ndarray | None:
    """A list or array of numbers (no bools, no text, no ranges) as float64, integers too large
    for one as +-inf; None when it is not one."""
    if isinstance(v, np.ndarray):
        return v.astype(np.float64) if v.dtype.kind in "iuf" else None
    if not isinstance(v, (list, tuple)) or not _numeric(v):  # (numpy would fill an array from a range)
        return None
    try:
        return np.array(v, dtype=np.float64)
    except OverflowError:  # a huge int somewhere: convert the leaves one by one
        return np.array(_reals(v), dtype=np.float64)
    except (TypeError, ValueError):  # ragged
        return None


def _reals(v: Any) -> Any:
    return [_reals(x) for x in v] if isinstance(v, (list, tuple)) else real(v) if is_number(v) else v


NUMBERS = (int, float, np.integer, np.floating)
BOOLS = (bool, np.bool_)


def _numeric(v: list | tuple) -> bool:
    """Whether a nested list holds numbers only (a bool, which numpy would take as 0 or 1, is none),
    at C speed per level: a million positions in about half a second."""
    types = set(map(type, v))
    lists = {t for t in types if t in (list, tuple)}
    for t in types - lists:
        if t is np.ndarray:
            if not all(x.dtype.kind in "iuf" for x in v if type(x) is np.ndarray):
                return False
        elif not issubclass(t, NUMBERS) or issubclass(t, BOOLS):
            return False
    return not lists or all(map(_numeric, v if types == lists else (x for x in v if type(x) in lists)))


@dataclass(frozen=True)
class Number:
    """A number that `ok` (vectorised over float64) accepts, described by `what`."""

    what: str
    ok: Callable[[Any], Any]

    def __call__(self, v: Any) -> float:
        v = scalar(v)
        if not (is_number(v) and self.ok(np.float64(real(v)))):
            raise Bad(f"must be {self.what}, got {show(v)}")
        return float(v)


def number(positive: bool = False, below: float | None = None, at_most: float | None = None) -> Number:
    """A number >= 0 (> 0 when positive) that the C's float32 holds, and < below or <= at_most
    when given."""
    kind = "positive" if positive else "non-negative"
    bound = (f" below {below:g}" if below is not None else f" at most {at_most:g}" if at_most is not None
             else f" up to {F32_MAX:.6g} (float32)")

    def ok(x: Any) -> Any:
        good = np.isfinite(x) & float32_ok(x) & ((x > 0) if positive else (x >= 0))
        if below is not None:
            good &= x < below
        if at_most is not None:
            good &= x <= at_most
        return good
    return Number(f"a {kind} finite number{bound}", ok)


def finite32(what: str = "a finite number") -> Number:
    """Any number the C's float32 holds (a heading, a coordinate)."""
    return Number(f"{what} up to {F32_MAX:.6g} in size (float32)", lambda x: np.isfinite(x) & float32_ok(x))


def seconds(positive: bool) -> Number:
    """A duration the C keeps in 32-bit microseconds: at least 1 µs when positive, at most MAX_SECONDS."""
    lo = 1 if positive else 0

    def ok(x: Any) -> Any:
        with np.errstate(invalid="ignore", over="ignore"):
            us = np.round(x * 1e6)
        return np.isfinite(x) & (x >= 0) & (us >= lo) & (us <= U32_MAX)
    return Number(f"a {'positive' if positive else 'non-negative'} finite number of seconds up to "
                  f"{MAX_SECONDS:.6g}", ok)


def time(positive: bool = False) -> Number:
    """A moment (or a span) of world time, which the C keeps in 64-bit microseconds and computes
    in doubles: at most MAX_TIME seconds."""
    def ok(x: Any) -> Any:
        return np.isfinite(x) & ((x > 0) if positive else (x >= 0)) & (x <= MAX_TIME)
    return Number(f"a {'positive' if positive else 'non-negative'} finite number of seconds up to "
                  f"{MAX_TIME:.6g}", ok)


def whole(lo: int, hi: int) -> Rule:
    """A whole number from lo to hi (the C type's range): an int, or a float with no fraction."""
    def rule(v: Any) -> int:
        v = scalar(v)
        whole_number = isinstance(v, (int, np.integer)) or (is_number(v) and float(v).is_integer())
        if not (is_number(v) and whole_number and lo <= v <= hi):
            raise Bad(f"must be a whole number from {lo} to {hi}, got {show(v)}")
        return int(v)
    return rule


def optional(rule: Rule) -> Rule:
    """None (the default the Swarm works out), or the rule's value."""
    return lambda v: None if v is None else rule(v)


def boolean(v: Any) -> bool:
    if not isinstance(v, (bool, np.bool_)):
        raise Bad(f"must be true or false, got {show(v)}")
    return bool(v)


def numbers(v: Any, counts: tuple[int, ...], what: str) -> list[float]:
    """A short list of numbers the C's float32 holds, of one of the counts."""
    v = scalar(v)
    if isinstance(v, np.ndarray):
        v = v.tolist()
    if not isinstance(v, (list, tuple)) or len(v) not in counts or not all(
            is_number(x) and math.isfinite(real(x)) for x in v):
        raise Bad(f"must be {what}, got {show(v)}")
    if not float32_ok([real(x) for x in v]).all():
        raise Bad(f"must be {what}, each up to {F32_MAX:.6g} in size (float32), got {show(v)}")
    return [float(x) for x in v]


def listof(rule: Rule) -> Rule:
    """A list (or tuple) of items, each checked by rule: a tuple of the normalised items."""
    def check(v: Any) -> tuple[Any, ...]:
        if isinstance(v, np.ndarray) and v.ndim:
            v = list(v)
        if not isinstance(v, (list, tuple)):
            raise Bad(f"must be a list, got {show(v)}")
        out = []
        for i, x in enumerate(v):
            try:
                out.append(rule(x))
            except Bad as e:
                raise Bad.of_item(i, e) from None
        return tuple(out)
    return check


def per_robot(one: Rule, each: Number) -> Rule:
    """A field that is one value (`one`'s rule) or one number per robot (each by `each`): a
    float64 array then."""
    def rule(v: Any) -> Any:
        v = scalar(v)
        if isinstance(v, str) or is_number(v) or not isinstance(v, (list, tuple, np.ndarray)):
            return one(v)
        a = float_array(v)
        if a is None or a.ndim != 1 or not len(a):
            raise Bad(f"must be one value or a list of one number per robot, got {show(v)}")
        bad = np.flatnonzero(~each.ok(a))
        if len(bad):
            raise Bad.of_item(int(bad[0]), f"must be {each.what}, got {show(v[bad[0]])}")
        return a
    return rule


def one_of(names: tuple[str, ...]) -> Rule:
    def check(v: Any) -> str:
        if isinstance(v, str) and v in names:
            return v
        raise Bad(f"must be {' or '.join(names)}, got {show(v)}")
    return check


def named_or(names: tuple[str, ...], rule: Rule, what: str) -> Rule:
    def check(v: Any) -> Any:
        if isinstance(v, str) and v in names:
            return v
        try:
            return rule(v)
        except Bad:
            raise Bad(f"must be {what}, got {show(v)}") from None
    return check


def layout(v: Any) -> Any:
    """A layouts.NAMES name, a .csv file of positions (read when the Swarm is built), or an N x 2
    array of positions that float32 holds."""
    v = scalar(v)
    if isinstance(v, os.PathLike):
        v = os.fspath(v)
    if isinstance(v, str):
        if v in layouts.NAMES or v.lower().endswith(".csv"):
            return v
        raise Bad(f"must be {', '.join(layouts.NAMES)}, a .csv file or a list of [x, y], got {show(v)}")
    a = float_array(v)
    if a is None:
        raise Bad(f"must be a list of [x, y] positions, got {show(v)}")
    if a.ndim != 2 or a.shape[1] != 2 or not len(a):
        raise Bad(f"must be a list of [x, y] positions (an N x 2 array), got {show(v) if a.ndim < 2 else a.shape}")
    bad = np.flatnonzero(~(np.isfinite(a) & float32_ok(a)).all(axis=1))
    if len(bad):
        item = v[bad[0]] if isinstance(v, (list, tuple, np.ndarray)) else a[bad[0]]
        raise Bad(f"must be a list of [x, y] positions, each finite and up to {F32_MAX:.6g} in size (float32): "
                  f"item {bad[0]} is {show(item)}")
    if len(a) > MAX_ROBOTS:
        raise Bad(f"must place at most {MAX_ROBOTS} robots, got {len(a)}")
    return a


def arena(v: Any) -> Any:
    """[x0, y0, x1, y1] walls, or a side s: (0, 0, s, s); in float32, as the C keeps them."""
    v = scalar(v)
    if is_number(v):
        side = real(v)
        if not (math.isfinite(side) and side > 0 and float32_ok(side)):
            raise Bad(f"must be [x0, y0, x1, y1] or a positive side up to {F32_MAX:.6g} (float32), got {show(v)}")
        return float(v)
    x0, y0, x1, y1 = numbers(v, (4,), "four numbers x0, y0, x1, y1")
    f = np.float32
    if not (f(x0) < f(x1) and f(y0) < f(y1)):
        raise Bad(f"must have x0 < x1 and y0 < y1 (as float32), got {show(v)}")
    return x0, y0, x1, y1


OBSTACLE_FORM = "a circle [x, y, r] or a rectangle [x0, y0, x1, y1]"


def obstacle(v: Any) -> tuple[float, ...]:
    """A circle (x, y, r), r >= 0 (r = 0 is a post that robots' disks bump into), or a rectangle
    (x0, y0, x1, y1), x0 <= x1 and y0 <= y1 (a zero width is a wall); tagged ("circle", ...) or
    ("rect", ...) as well."""
    v = scalar(v)
    items = list(v) if isinstance(v, (list, tuple, np.ndarray)) else v
    if isinstance(items, list) and items and isinstance(items[0], str):
        if (items[0], len(items) - 1) not in (("circle", 3), ("rect", 4), ("rectangle", 4)):
            raise Bad(f"must be {OBSTACLE_FORM}, got {show(v)}")
        items = items[1:]
    ob = numbers(items, (3, 4), OBSTACLE_FORM)
    if len(ob) == 3 and ob[2] < 0:
        raise Bad(f"must have a radius >= 0, got {show(v)}")
    if len(ob) == 4 and not (ob[0] <= ob[2] and ob[1] <= ob[3]):
        raise Bad(f"must have x0 <= x1 and y0 <= y1, got {show(v)}")
    return tuple(ob)


def light(v: Any) -> tuple[str, float, float, float, float]:
    """("disk" | "point", x, y, r[, level]) or a bare disk (x, y, r[, level]); r > 0, level >= 0
    (default 1)."""
    v = scalar(v)
    form = '["disk" or "point", x, y, r] with an optional level'
    items = list(v) if isinstance(v, (list, tuple, np.ndarray)) else None
    kind = "disk"
    if items and isinstance(items[0], str):
        kind, items = items[0], items[1:]
    if items is None or kind not in LIGHT_KINDS:
        raise Bad(f"must be {form}, got {show(v)}")
    x, y, r, *level = numbers(items, (3, 4), form)
    if r <= 0:
        raise Bad(f"must have a positive radius, got {show(v)}")
    lv = level[0] if level else 1.0
    if lv < 0:
        raise Bad(f"must have a non-negative level, got {show(v)}")
    return (kind, x, y, r, lv)


ROBOTS_FORM = 'an id, a list of ids, "all" or a fraction in [0, 1]'
SHORT_RUN = 1 << 16


def _id(x: Any) -> int | range | None:
    """A robot id (a whole number from 0 to MAX_ID), or a range of them (step 1); None if not."""
    if isinstance(x, range):
        return x if x.step == 1 and (x.start >= x.stop or 0 <= x.start <= x.stop - 1 <= MAX_ID) else None
    if not is_number(x) or isinstance(x, (float, np.floating)) and not float(x).is_integer():
        return None
    return int(x) if 0 <= x <= MAX_ID else None


def robots(v: Any) -> Any:
    """Which robots an event or a press is for: an id, a list of ids (whole numbers from 0; a
    range for a run of them, as the command line's 10-19), "all", or a float fraction in [0, 1]
    (chosen with the seed; an int is an id)."""
    v = scalar(v)
    if isinstance(v, str) and v == "all":
        return v
    if isinstance(v, (float, np.floating)):
        if not 0 <= v <= 1:
            raise Bad(f"must name its robots as {ROBOTS_FORM}, got {show(v)}")
        return float(v)
    if is_number(v):
        one = _id(v)
        if one is not None:
            return one
    elif isinstance(v, range):
        return robots([v])
    elif isinstance(v, np.ndarray) and v.ndim == 1 and v.dtype.kind in "iu":
        if not len(v) or (v.min() >= 0 and v.max() <= MAX_ID):
            return tuple(v.tolist())
    elif isinstance(v, (list, tuple)) or isinstance(v, np.ndarray) and v.ndim == 1:
        items = v.tolist() if isinstance(v, np.ndarray) else v
        ids = [_id(x) for x in items]
        if None not in ids:  # a short run as its ids; a long one stays a range (select() expands it)
            return tuple(i for x in ids for i in (x if isinstance(x, range) and len(x) <= SHORT_RUN else [x]))
        v = items[ids.index(None)]
    top = v.stop - 1 if isinstance(v, range) and v.step == 1 and 0 <= v.start < v.stop else v
    whole_number = isinstance(top, (int, np.integer)) or is_number(top) and float(top).is_integer()
    if is_number(top) and whole_number and top > MAX_ID:
        raise Bad(f"names robot id {show(top)}, beyond the largest id a swarm can have ({MAX_ID})")
    raise Bad(f"must name its robots as {ROBOTS_FORM}, got {show(v)}")


def _part(name: str, rule: Rule, v: Any) -> Any:
    """rule(v) for one part of a value: "must have a NAME that is ..." when it refuses."""
    try:
        return rule(v)
    except Bad as e:
        raise Bad(f"must have a {name} that is {str(e).removeprefix('must be ')}") from None


def button(v: Any) -> tuple[float, float, Any]:
    """A press (time, duration, robots): from time >= 0 for duration > 0 seconds."""
    v = scalar(v)
    if not (isinstance(v, (list, tuple)) and len(v) == 3):
        raise Bad(f"must be [time, duration, robots], got {show(v)}")
    return (_part("time", time(), v[0]), _part("duration", time(positive=True), v[1]), robots(v[2]))


def event(v: Any) -> tuple[float, str, Any]:
    """(time >= 0, one of ACTIONS, robots)."""
    v = scalar(v)
    if not (isinstance(v, (list, tuple)) and len(v) == 3 and isinstance(v[1], str) and v[1] in ACTIONS):
        raise Bad(f"must be [time, {'|'.join(json.dumps(a) for a in ACTIONS)}, robots], got {show(v)}")
    return (_part("time", time(), v[0]), str(v[1]), robots(v[2]))


def script(v: Any) -> tuple[int, np.ndarray]:
    """One scripted robot: (robot, [(t, x, y), ...]), its waypoints finite in float32, with
    times from 0 that increase as float32 (as the C reads them). The robot's id is checked
    against the count by World.validate."""
    v = scalar(v)
    try:
        robot, path = v
    except (TypeError, ValueError):
        raise Bad(f"must be (robot, [(t, x, y), ...]) (each entry a robot and its path), got {show(v)}") from None
    robot = _part("robot id", whole(0, MAX_ID), robot)
    way = float_array(path)
    if way is None or way.ndim != 2 or way.shape[1] != 3 or not len(way):
        raise Bad(f"must have a path: a list of (t, x, y) waypoints, got {show(path)}")
    if not (np.isfinite(way) & float32_ok(way)).all() or way[0, 0] < 0:
        raise Bad(f"must have waypoints that are finite and up to {F32_MAX:.6g} in size (float32), "
                  "with times from 0")
    way = way.astype(np.float32)
    if not (np.diff(way[:, 0]) > 0).all():
        raise Bad("must have waypoint times that increase (as float32, as the C reads them)")
    return robot, way


def scripts(v: Any) -> tuple[tuple[int, np.ndarray], ...]:
    out = listof(script)(v)
    ids = [robot for robot, _ in out]
    seen: set[int] = set()
    for k, robot in enumerate(ids):
        if robot in seen:
            raise Bad.of_item(k, f"gives robot {robot} two scripts")
        seen.add(robot)
    return out


# Each field's rule: the one place a World value is checked (docs/simulator.md, World fields, has
# each one's type and range: the C's, float32 for lengths, 32-bit microseconds for durations).
PERIOD = seconds(positive=True)
RULES: dict[str, Rule] = {
    "layout": layout,
    "robots": whole(1, MAX_ROBOTS),
    "spacing": optional(number(positive=True)),
    "order": one_of(ORDERS),
    "period": per_robot(PERIOD, PERIOD),
    "phase": per_robot(named_or(STARTS, time(), f"random, zero or a non-negative number of seconds up to "
                                f"{MAX_TIME:.6g}"), time()),
    "jitter": per_robot(number(below=1), number(below=1)),
    "drift": per_robot(number(below=MAX_DRIFT), Number(f"a finite number in (-{MAX_DRIFT:g}, {MAX_DRIFT:g})",
                                                       lambda x: np.abs(x) < MAX_DRIFT)),
    "tick": optional(PERIOD),
    "sync": boolean,
    "comm_range": number(),
    "loss": number(at_most=1),
    "loss_growth": number(),
    "delay": seconds(positive=False),
    "noise": number(),
    "timeout": optional(PERIOD),
    "history": optional(whole(1, MAX_HISTORY)),
    "nbr_capacity": optional(whole(1, MAX_NBR_CAPACITY)),
    "arena": optional(arena),
    "obstacles": listof(obstacle),
    "lights": listof(light),
    "buttons": listof(button),
    "events": listof(event),
    "radius": number(),
    "max_speed": number(),
    "turn_rate": number(),
    "skin": optional(number()),
    "heading": per_robot(named_or(STARTS, finite32(), "random, zero or a number of radians up to "
                                  f"{F32_MAX:.6g} in size (float32)"), finite32("a finite number of radians")),
    "drive": scripts,
    "budget": optional(whole(1, U32_MAX)),
    "threads": optional(whole(1, U32_MAX)),
}
# The run's numbers, besides the world: a scenario's keys and psc sim's options (Swarm's seed, and
# its run's length, which also must end by MAX_TIME: Swarm.span).
RUN: dict[str, Rule] = {
    "seed": whole(0, U32_MAX),
    "rounds": whole(0, MAX_TIME_US),
    "seconds": time(positive=True),
    "every": whole(1, MAX_TIME_US),
}
PER_ROBOT = ("period", "phase", "jitter", "drift", "heading")


@dataclass
class World:
    # where the robots are
    layout: Any = "random"          # a layouts.NAMES name, a .csv file, or an (N, 2) array of positions
    robots: int = 100               # robots of a named layout (positions say their own count)
    spacing: float | None = None    # for grid, hex and line layouts
    order: str = "layout"           # robot ids as the layout gives them, or "spatial": renumbered along a
                                    # Z-order curve, so near robots have near ids (faster at millions)
    # time
    period: Any = 0.1               # seconds per round on the robot's own clock; or one per robot
    phase: Any = "random"           # "random" (uniform in [0, period)), "zero", seconds, or per robot
    jitter: Any = 0.0               # each interval is period * (1 + jitter * u), u uniform in [-1, 1]
    drift: Any = 0.0                # a scalar d: each clock's rate 1 + uniform[-d, d]; an array: as given
    tick: float | None = None       # seconds per simulator tick; None: the shortest period / 4
    sync: bool = False              # lockstep rounds and a perfect radio (overrides the above and below)
    # radio
    comm_range: float = 2.0         # metres
    loss: float = 0.0               # probability a message is lost at a receiver ...
    loss_growth: float = 0.0        # ... plus loss_growth * (d / comm_range)^2
    delay: float = 0.0              # seconds from sending to arrival
    noise: float = 0.0              # metres: std of each axis of a measured relative position
    timeout: float | None = None    # seconds; None: three periods (sync: one)
    history: int | None = None      # messages kept per sender; None: enough for timeout + delay
    nbr_capacity: int | None = None  # the most neighbours a robot hears; None: the most any has
    # the world
    arena: Any = None               # (x0, y0, x1, y1) walls, or None
    obstacles: Any = ()             # circles (x, y, r) and rectangles (x0, y0, x1, y1)
    lights: Any = ()                # ("disk" | "point", x, y, r, level); a 4-tuple is a disk
    buttons: Any = ()               # presses (time, duration, robots)
    events: Any = ()                # (time, one of ACTIONS, robots)
    radius: float = 0.05            # metres
    max_speed: float = 0.5          # metres per second; 0: robots never move
    turn_rate: float = 0.0          # radians per second a robot turns towards its velocity goal, times the
                                    # sine of the angle to it; 0: headings change only when the host writes them
    skin: float | None = None       # metres a moving world's neighbour lists reach beyond comm_range (they
                                    # are rebuilt once a robot has moved half of it); None: comm_range / 5;
                                    # 0: no lists while robots move (every round queries the grid)
    heading: Any = "random"         # "random", "zero", radians, or per robot
    drive: Any = ()                 # scripted robots: (robot, [(t, x, y), ...]) each, t increasing
    # running
    budget: int | None = None       # instructions per robot per round
    threads: int | None = None      # worker threads; None: os.cpu_count()

    def __setattr__(self, name: str, value: Any) -> None:
        rule = RULES.get(name)
        super().__setattr__(name, value if rule is None else checked(name, rule, value))

    def __post_init__(self) -> None:
        self.validate()

    @staticmethod
    def check(name: str, value: Any) -> Any:
        """The field `name`'s value normalised, or a FieldError naming the field."""
        if name not in RULES:
            raise TypeError(f"World has no field {name!r} (fields: {', '.join(sorted(RULES))})")
        return checked(name, RULES[name], value)

    def replace(self, **changes: Any) -> World:
        """A copy with some fields changed (dataclasses.replace, with the field names checked)."""
        known = {f.name for f in fields(self)}
        bad = sorted(set(changes) - known)
        if bad:
            raise TypeError(f"World has no field {', '.join(map(repr, bad))} (fields: {', '.join(sorted(known))})")
        return replace(self, **changes)

    def count(self) -> int | None:
        """How many robots the layout places, if that is known before it is read (a .csv file's is not)."""
        if isinstance(self.layout, np.ndarray):
            return len(self.layout)
        return self.robots if self.layout in layouts.NAMES else None

    def validate(self, n: int | None = None) -> None:
        """The rules that join fields, for a swarm of n robots (default: the count, when known):
        one period in a sync world, one value per robot, robot ids below the count."""
        if self.sync and isinstance(self.period, np.ndarray) and not (self.period == self.period[0]).all():
            raise FieldError("period", "must be one number in a sync world (lockstep rounds), got one per robot")
        n = self.count() if n is None else n
        if n is None:
            return
        for name in PER_ROBOT:
            value = getattr(self, name)
            if isinstance(value, np.ndarray) and len(value) != n:
                raise FieldError(name, f"must have one value per robot ({n}), got {len(value)}")
        for name, ids in (("buttons", [b[2] for b in self.buttons]), ("events", [e[2] for e in self.events]),
                          ("drive", [d[0] for d in self.drive])):
            for k, who in enumerate(ids):
                try:
                    select(who, n)
                except Bad as e:
                    raise FieldError(name, f"item {k} {e}", k, str(e)) from None

    def per_robot(self, name: str, n: int) -> np.ndarray:
        """A per-robot field's values for n robots (one value repeated, or the array)."""
        value = getattr(self, name)
        return np.asarray(value, np.float64) if isinstance(value, np.ndarray) else np.full(n, float(value))

    # what Swarm needs

    def positions(self, seed: int = 0) -> np.ndarray:
        """(N, 2) float32 starting positions."""
        if isinstance(self.layout, np.ndarray):
            pos = self.layout
        elif self.layout in layouts.NAMES:
            pos = layouts.by_name(self.layout, self.robots, seed, spacing=self.spacing, arena=self.arena_rect(),
                                  obstacles=self.circles() + self.rectangles(), margin=self.radius)
        else:
            pos = layouts.from_csv(self.layout)
        bad = np.flatnonzero(~float32_ok(pos).all(axis=1))
        if len(bad):  # only spacing can place robots beyond what it is itself (the rest are checked)
            x, y = pos[bad[0]]
            raise FieldError("spacing", f"must keep the layout within float32 (positions up to {F32_MAX:.6g} in "
                             f"size): {self.spacing:g} puts robot {bad[0]} at ({x:.6g}, {y:.6g})")
        if self.order == "spatial":
            pos = np.asarray(pos)[layouts.spatial_order(pos)]
        return np.array(pos, dtype=np.float32, order="C", copy=True)

    def circles(self) -> list[tuple[float, float, float]]:
        return [o for o in self.obstacles if len(o) == 3]

    def rectangles(self) -> list[tuple[float, float, float, float]]:
        return [o for o in self.obstacles if len(o) == 4]

    def light_sources(self) -> list[tuple[int, float, float, float, float]]:
        """(kind 0 = disk / 1 = point, x, y, r, level) per source."""
        return [(LIGHT_KINDS.index(kind), *rest) for kind, *rest in self.lights]

    def scripts(self, n: int) -> list[tuple[int, np.ndarray]]:
        """The scripted robots of a swarm of n: (robot, (K, 3) float32 waypoints t, x, y) each."""
        self.validate(n)
        return list(self.drive)

    def arena_rect(self) -> tuple[float, float, float, float] | None:
        if self.arena is None or isinstance(self.arena, tuple):
            return self.arena
        return (0.0, 0.0, self.arena, self.arena)

    def resolve(self, seed: int = 0, budget: int = DEFAULT_BUDGET) -> Concrete:
        """This world for a seed, concrete: the robots' positions and every per-robot value (the
        random ones drawn from the seed, each from a generator of its own), every default worked
        out (the tick, the timeout, the history, the skin, the threads), the events' robots
        chosen. budget: the instructions a round may run when the world does not say."""
        pos = self.positions(seed)
        n = pos.shape[0]
        self.validate(n)  # each field is checked as it is set; these join fields, for this count

        def rng(purpose: int) -> np.random.Generator:
            return np.random.default_rng([seed, purpose])

        period = self.per_robot("period", n)
        tick = float(period[0]) if self.sync else self.tick if self.tick is not None else float(period.min()) / 4
        if self.sync:
            phase, jitter, drift = np.zeros(n), np.zeros(n), np.zeros(n)
            loss = growth = noise = 0.0
            delay_us = 0
        else:
            if isinstance(self.phase, str):
                phase = rng(1).uniform(0, 1, n) * period if self.phase == "random" else np.zeros(n)
            else:
                phase = self.per_robot("phase", n)
            jitter = self.per_robot("jitter", n)
            if np.ndim(self.drift) == 0:
                d = float(self.drift)
                drift = rng(2).uniform(-d, d, n) if d else np.zeros(n)
            else:
                drift = self.per_robot("drift", n)
            loss, growth, noise = self.loss, self.loss_growth, self.noise
            delay_us = _us(self.delay)
        timeout = self.timeout if self.timeout is not None else float(period.max()) * (1 if self.sync else 3)
        timeout_us = min(_us(timeout), U32_MAX)
        if self.history is not None:
            history = self.history
        else:  # enough messages to cover the timeout and the delay at the fastest rate
            shortest = float((period * (1 - jitter) / (1 + drift)).min()) * 1e6
            history = 1 if self.sync else min(64, max(2, math.ceil((timeout_us + delay_us) / max(shortest, 1.0)) + 1))
        if isinstance(self.heading, str):
            heading = rng(3).uniform(-np.pi, np.pi, n) if self.heading == "random" else np.zeros(n)
        else:
            heading = self.per_robot("heading", n)
        scripts = self.scripts(n)
        for robot, path in scripts:  # a scripted robot starts at its first waypoint
            pos[robot] = path[0, 1:]
        moving = self.max_speed > 0 or bool(scripts)
        skin = (self.comm_range / 5 if self.skin is None else float(self.skin)) if moving else 0.0
        threads = self.threads if self.threads is not None else (os.cpu_count() or 1)
        timeline, absent = self._timeline(n, rng)
        return Concrete(
            n=n, seed=seed, positions=pos, heading=heading.astype(np.float32), sync=self.sync, period=period,
            period_us=max(1, int(round(float(period.mean()) * 1e6))), tick_us=max(1, _us(tick)), phase=phase,
            jitter=jitter, drift=drift, loss=loss, loss_growth=growth, noise=noise, delay_us=delay_us,
            timeout_us=timeout_us, history=history, budget=budget if self.budget is None else self.budget,
            comm_range=self.comm_range, radius=self.radius, max_speed=self.max_speed, turn_rate=self.turn_rate,
            arena=self.arena_rect(), circles=self.circles(), rects=self.rectangles(), lights=self.light_sources(),
            scripts=scripts, moving=moving, skin=skin, threads=max(1, min(threads, n // MIN_ROBOTS_PER_THREAD)),
            nbr_capacity=self.nbr_capacity, timeline=timeline, absent=absent, buttons=bool(self.buttons))

    def _timeline(self, n: int, rng: Callable[[int], np.random.Generator]) -> tuple[list[Any], np.ndarray]:
        """The schedule, sorted: (time_us, order, action, robots); and the robots that arrive
        later (absent at the start)."""
        out: list[tuple[int, int, str, np.ndarray]] = []
        absent: list[np.ndarray] = []
        for k, (t, action, spec) in enumerate(self.events):
            who = select_robots(spec, n, rng(100 + k), f"event {k}")
            if action == "arrive":
                absent.append(who)
            out.append((_us(t), len(out), action, who))
        for k, (t, duration, spec) in enumerate(self.buttons):
            who = select_robots(spec, n, rng(200 + k), f"button press {k}")
            start = _us(t)
            out.append((start, len(out), "press", who))
            out.append((start + _us(duration), len(out), "release", who))
        gone = np.unique(np.concatenate(absent)) if absent else np.zeros(0, np.int64)
        return sorted(out, key=lambda e: (e[0], e[1])), gone


def select(spec: Any, n: int, rng: np.random.Generator | None = None) -> np.ndarray:
    """The ids a robots value (the rule robots()) names in a swarm of n, a fraction chosen with
    rng (none chosen without one); Bad for an id out of range, found before any list is made."""
    spec = robots(spec)
    if isinstance(spec, str):
        return np.arange(n)
    if isinstance(spec, float):
        return np.zeros(0, np.int64) if rng is None else np.sort(rng.choice(n, size=int(round(spec * n)),
                                                                            replace=False))
    items = spec if isinstance(spec, tuple) else (spec,)
    runs = [x for x in items if isinstance(x, range)]
    ids = np.asarray([x for x in items if not isinstance(x, range)], dtype=np.int64)
    top = max([int(ids.max()) if len(ids) else -1] + [r.stop - 1 for r in runs if r.start < r.stop])
    if top >= n:
        raise Bad(f"names robot id {top}, but there are {n} robots (ids 0..{n - 1})")
    if not runs:
        return ids
    return np.concatenate([np.arange(x.start, x.stop) if isinstance(x, range) else np.array([x]) for x in items]
                          ).astype(np.int64)


def select_robots(spec: Any, n: int, rng: np.random.Generator, what: str) -> np.ndarray:
    """select(), with a FieldError naming `what` (an event, fail, revive, trace)."""
    return checked(what, lambda v: select(v, n, rng), spec)
