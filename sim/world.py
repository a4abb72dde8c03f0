"""World: everything about a simulated swarm except the program and the seed (docs/simulator.md).

A World is plain data with defaults; Swarm(program, world, seed=...) turns it into arrays and C.
Scalars that vary by robot (period, phase, jitter, drift, heading) also take one value per
robot. Field names are stable: the command line and scenario files build Worlds by name.

    World(layout="random", robots=1000, comm_range=2.0, loss=0.3, noise=0.02)
    World(layout=positions_array, sync=True)     # lockstep rounds and a perfect radio
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from typing import Any

import numpy as np

from . import layouts

ACTIONS = ("fail", "revive", "arrive")
LIGHT_KINDS = ("disk", "point")


@dataclass
class World:
    # where the robots are
    layout: Any = "random"          # a layouts.NAMES name, or an (N, 2) array of positions
    robots: int = 100               # robots of a named layout (an array says its own count)
    spacing: float | None = None    # for grid, hex and line layouts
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
    events: Any = ()                # (time, "fail" | "revive" | "arrive", robots | fraction)
    radius: float = 0.05            # metres
    max_speed: float = 0.5          # metres per second; 0: robots never move
    heading: Any = "random"         # "random", "zero", radians, or per robot
    drive: Any = ()                 # scripted robots: (robot, [(t, x, y), ...]) each, t increasing
    # running
    budget: int | None = None       # instructions per robot per round
    threads: int | None = None      # worker threads; None: os.cpu_count()

    def replace(self, **changes: Any) -> World:
        """A copy with some fields changed (dataclasses.replace, with the field names checked)."""
        known = {f.name for f in fields(self)}
        bad = sorted(set(changes) - known)
        if bad:
            raise TypeError(f"World has no field {', '.join(map(repr, bad))} (fields: {', '.join(sorted(known))})")
        return replace(self, **changes)

    # what Swarm needs, checked

    def positions(self, seed: int = 0) -> np.ndarray:
        """(N, 2) float32 starting positions."""
        if isinstance(self.layout, str):
            pos = layouts.by_name(self.layout, self.robots, seed, spacing=self.spacing, arena=self.arena_rect(),
                                  obstacles=self.circles() + self.rectangles(), margin=self.radius)
        else:
            pos = np.asarray(self.layout, dtype=np.float64)
        pos = np.array(pos, dtype=np.float32, order="C", copy=True)
        if pos.ndim != 2 or pos.shape[1] != 2:
            raise ValueError(f"positions must be an N x 2 array, got shape {pos.shape}")
        return pos

    def circles(self) -> list[tuple[float, float, float]]:
        return [o for o in (_obstacle(o) for o in self.obstacles) if len(o) == 3]  # type: ignore[misc]

    def rectangles(self) -> list[tuple[float, float, float, float]]:
        return [o for o in (_obstacle(o) for o in self.obstacles) if len(o) == 4]  # type: ignore[misc]

    def light_sources(self) -> list[tuple[int, float, float, float, float]]:
        """(kind 0 = disk / 1 = point, x, y, r, level) per source."""
        return [_light(s) for s in self.lights]

    def scripts(self, n: int) -> list[tuple[int, np.ndarray]]:
        """The scripted robots of a swarm of n: (robot, (K, 3) float32 waypoints t, x, y) each,
        checked: ids in range and each scripted once; times >= 0 and increasing (as float32, as
        the C reads them); positions finite."""
        out: list[tuple[int, np.ndarray]] = []
        for item in self.drive:
            try:
                robot, path = item
            except (TypeError, ValueError):
                raise ValueError(f"drive: each entry is (robot, [(t, x, y), ...]), got {item!r}") from None
            if isinstance(robot, bool) or not isinstance(robot, (int, np.integer)) or not 0 <= robot < n:
                raise ValueError(f"drive: a robot id in 0..{n - 1}, got {robot!r}")
            if any(robot == r for r, _ in out):
                raise ValueError(f"drive: robot {robot} has two scripts")
            way = np.asarray(path, dtype=np.float64)
            if way.ndim != 2 or way.shape[1] != 3 or not len(way):
                raise ValueError(f"drive: robot {robot}'s path is a list of (t, x, y) waypoints, got shape {way.shape}")
            if not np.isfinite(way).all() or way[0, 0] < 0:
                raise ValueError(f"drive: robot {robot}'s waypoints must be finite, with times from 0")
            way = way.astype(np.float32)
            if not (np.diff(way[:, 0]) > 0).all():
                raise ValueError(f"drive: robot {robot}'s waypoint times must increase")
            out.append((int(robot), way))
        return out

    def arena_rect(self) -> tuple[float, float, float, float] | None:
        if self.arena is None:
            return None
        if isinstance(self.arena, (int, float)):
            return (0.0, 0.0, float(self.arena), float(self.arena))
        a = tuple(float(v) for v in self.arena)
        if len(a) != 4 or not all(math.isfinite(v) for v in a) or not (a[0] < a[2] and a[1] < a[3]):
            raise ValueError(f"arena must be (x0, y0, x1, y1) with x0 < x1 and y0 < y1, got {self.arena!r}")
        return a  # type: ignore[return-value]


def _obstacle(o: Any) -> tuple[float, ...]:
    items = list(o)
    if items and isinstance(items[0], str):
        kind, items = items[0], items[1:]
        if (kind, len(items)) not in (("circle", 3), ("rect", 4), ("rectangle", 4)):
            raise ValueError(f"an obstacle is ('circle', x, y, r) or ('rect', x0, y0, x1, y1), got {o!r}")
    v = tuple(float(x) for x in items)
    if len(v) == 3 and v[2] >= 0 and all(math.isfinite(x) for x in v):
        return v
    if len(v) == 4 and v[0] <= v[2] and v[1] <= v[3] and all(math.isfinite(x) for x in v):
        return v
    raise ValueError(f"an obstacle is a circle (x, y, r) or a rectangle (x0, y0, x1, y1), got {o!r}")


def _light(s: Any) -> tuple[int, float, float, float, float]:
    items = list(s)
    kind = "disk"
    if items and isinstance(items[0], str):
        kind, items = items[0], items[1:]
    if kind not in LIGHT_KINDS or len(items) not in (3, 4):
        raise ValueError(f"a light is ('disk' | 'point', x, y, r, level), got {s!r}")
    x, y, r = (float(v) for v in items[:3])
    level = float(items[3]) if len(items) == 4 else 1.0
    if not (all(math.isfinite(v) for v in (x, y, r, level)) and r > 0 and level >= 0):
        raise ValueError(f"a light needs a finite centre, r > 0 and level >= 0, got {s!r}")
    return LIGHT_KINDS.index(kind), x, y, r, level
