"""World: everything about a simulated swarm except the program and the seed (docs/simulator.md).

A World is plain data with defaults; Swarm(program, world, seed=...) runs it (World.resolve, then
sim/binding.py's arrays and C).
Scalars that vary by robot (period, phase, jitter, drift, heading) also take one value per
robot. Field names are stable: the command line and scenario files build Worlds by name.

    World(layout="random", robots=1000, comm_range=2.0, loss=0.3, noise=0.02)
    World(layout=positions_array, sync=True)     # lockstep rounds and a perfect radio

World is also the one place where the simulator's values are checked. Each field has one rule
(RULES, below), run whenever the field is set: World(...), world.replace(...) and world.loss = x
all check, and a bad value is a FieldError naming the field ("drift must be ..., got 0.7").
The rules that join fields (one period per robot in a sync world, one value per robot, robot ids
below the count) run at construction and again in World.resolve, once the count is known. The scenario
loader (sim/scenario.py) and psc sim's options (sim/cli/simulate.py) check each value with
World.check(name, value) and put the key or the option in front of the message. RUN holds the
rules of the run's own numbers (seed, rounds, seconds, every), which Swarm uses too.

Each rule knows the type the C keeps its value in (docs/simulator.md has the table): lengths
and coordinates float32, durations 32-bit microseconds, moments 64-bit microseconds computed in
doubles (MAX_TIME), counts and ids uint32. The rules are built from sim/rules.py, the rules
library; the ones here are the World's own (a layout, an obstacle, a light, an event, robots).
World.resolve(seed) makes a world concrete for a swarm (sim/concrete.py).
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Callable
from dataclasses import dataclass, fields, replace
from typing import Any

import numpy as np

from ..native import DEFAULT_BUDGET
from . import layouts
from .concrete import Concrete
from .rules import (
    F32_MAX,
    MAX_TIME,
    MAX_TIME_US,
    U32_MAX,
    Bad,
    FieldError,
    Number,
    Rule,
    boolean,
    checked,
    finite32,
    float32_ok,
    float_array,
    is_number,
    listof,
    microseconds,
    named_or,
    number,
    numbers,
    one_of,
    optional,
    per_robot,
    real,
    scalar,
    seconds,
    show,
    time,
    whole,
)

MIN_ROBOTS_PER_THREAD = 32  # fewer robots a thread than this, and threads cost more than they give
MAX_ROBOTS = U32_MAX - 1        # robot ids are uint32, and U32_MAX is no robot
MAX_ID = MAX_ROBOTS - 1
MAX_DRIFT = 0.5                 # clock rates 1 + drift stay in (0.5, 1.5), as sim/engine/clock.c needs
MAX_HISTORY = 1 << 16
MAX_NBR_CAPACITY = (1 << 24) - 1
ACTIONS = ("fail", "revive", "arrive")   # what an event does to its robots (Swarm._apply_due)
LIGHT_KINDS = ("disk", "point")
STARTS = ("random", "zero")     # the named phases and headings
ORDERS = ("layout", "spatial")  # how robots are numbered: as the layout numbers them, or near ones near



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
            delay_us = microseconds(self.delay)
        timeout = self.timeout if self.timeout is not None else float(period.max()) * (1 if self.sync else 3)
        timeout_us = min(microseconds(timeout), U32_MAX)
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
            period_us=max(1, int(round(float(period.mean()) * 1e6))), tick_us=max(1, microseconds(tick)), phase=phase,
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
            out.append((microseconds(t), len(out), action, who))
        for k, (t, duration, spec) in enumerate(self.buttons):
            who = select_robots(spec, n, rng(200 + k), f"button press {k}")
            start = microseconds(t)
            out.append((start, len(out), "press", who))
            out.append((start + microseconds(duration), len(out), "release", who))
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
