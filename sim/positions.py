"""Where the robots are: numbers about positions and headings, computed in numpy.

The position metrics of scenarios and `psc sim --metric` (sim/recording.py's `metric`), the
summary's "robots moved" line, and anyone's analysis use these same functions:

    from protoswarm.sim import positions
    positions.spread(swarm.positions)                  # radius of gyration, m
    positions.groups(swarm.positions, 1.0)             # connected groups at a 1 m range
    positions.nearest(swarm.positions).mean()          # mean nearest-neighbour distance

Each takes plain arrays (an (N, 2) array of positions, (N,) headings) and, where it matters, a
mask of the robots to count (`alive`); none needs the simulator, so they run on a CSV's positions
as well.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from .recording import links

LIT = 0.5  # a robot is lit where (light) > LIT: the library's is-light


def _pick(pos: np.ndarray, alive: np.ndarray | None) -> np.ndarray:
    p = np.asarray(pos, np.float64).reshape(-1, 2)
    return p if alive is None else p[np.asarray(alive, bool)]


def spread(pos: np.ndarray, alive: np.ndarray | None = None) -> float:
    """The radius of gyration, sqrt(mean |p - centroid|^2), in metres (NaN for no robots)."""
    p = _pick(pos, alive)
    if not len(p):
        return math.nan
    return float(np.sqrt(((p - p.mean(axis=0)) ** 2).sum(axis=1).mean()))


def nearest(pos: np.ndarray, alive: np.ndarray | None = None) -> np.ndarray:
    """Each (counted) robot's distance to its nearest other counted robot (inf for a robot alone).

    A grid of cells about two mean spacings wide: a neighbour found in the robot's own 3x3 cells
    no farther than a cell's width is the nearest (anything outside is farther); the few robots
    without one are compared with every robot. O(N) for robots spread over an area."""
    p = _pick(pos, alive)
    n = len(p)
    out = np.full(n, np.inf)
    if n < 2:
        return out
    lo, hi = p.min(axis=0), p.max(axis=0)
    area = max(float(np.prod(hi - lo)), 1e-12)
    h = max(2.0 * math.sqrt(area / n), 1e-9)
    cell = np.floor((p - lo) / h).astype(np.int64)
    width = int(cell[:, 1].max()) + 3
    key = (cell[:, 0] + 1) * width + cell[:, 1] + 1
    order = np.argsort(key, kind="stable")
    skey = key[order]
    for dx in (-1, 0, 1):
        for dy in (-1, 0, 1):
            target = key + dx * width + dy
            a = np.searchsorted(skey, target, "left")
            count = np.searchsorted(skey, target, "right") - a
            total = int(count.sum())
            if not total:
                continue
            who = np.repeat(np.arange(n), count)
            other = order[np.repeat(a - (np.cumsum(count) - count), count) + np.arange(total)]
            keep = who != other
            d = np.hypot(*(p[who[keep]] - p[other[keep]]).T)
            np.minimum.at(out, who[keep], d)
    for i in np.flatnonzero(out > h):  # no neighbour near enough to be sure: compare with all
        d = np.hypot(*(p - p[i]).T)
        d[i] = np.inf
        out[i] = d.min()
    return out


def labels(pos: np.ndarray, comm_range: float, alive: np.ndarray | None = None) -> np.ndarray:
    """Each counted robot's connected group at comm_range: a label, the least index (among the
    counted robots, in order) of its group."""
    p = _pick(pos, alive)
    lab = np.arange(len(p))
    pairs = links(p, comm_range)
    if not len(pairs):
        return lab
    i, j = pairs[:, 0], pairs[:, 1]
    while True:  # each pair takes the lesser label, then labels jump to their label's label
        m = np.minimum(lab[i], lab[j])
        before = lab.copy()
        np.minimum.at(lab, i, m)
        np.minimum.at(lab, j, m)
        lab = lab[lab]
        if np.array_equal(lab, before):
            return lab


def groups(pos: np.ndarray, comm_range: float, alive: np.ndarray | None = None) -> int:
    """How many connected groups the counted robots form when robots comm_range apart are linked."""
    return int(len(np.unique(labels(pos, comm_range, alive))))


def polarisation(heading: np.ndarray, alive: np.ndarray | None = None) -> float:
    """The length of the mean unit heading: 1 when all face one way, about 0 when they face every
    way (NaN for no robots)."""
    h = np.asarray(heading, np.float64).reshape(-1)
    h = h if alive is None else h[np.asarray(alive, bool)]
    if not len(h):
        return math.nan
    return float(math.hypot(np.cos(h).mean(), np.sin(h).mean()))


def distance(pos: np.ndarray, a: int, b: int) -> float:
    """The straight-line distance between robots a and b."""
    p = np.asarray(pos, np.float64).reshape(-1, 2)
    return float(math.hypot(*(p[a] - p[b])))


def lit_disks(lights: Sequence[tuple[str, float, float, float, float]], above: float = LIT) -> np.ndarray:
    """(K, 3) the disks (x, y, radius) where the world's lights shine brighter than `above`: a disk
    light of a greater level is its disk; a point light (level / (1 + (d/r)^2)) of level L > above
    lights the disk of radius r sqrt(L / above - 1) (docs/simulator.md, Lights)."""
    out = []
    for kind, x, y, r, level in lights:
        if level <= above:
            continue
        out.append((x, y, r if kind == "disk" else r * math.sqrt(level / above - 1)))
    return np.array(out, np.float64).reshape(-1, 3)


def to_lit(pos: np.ndarray, disks: np.ndarray, alive: np.ndarray | None = None) -> np.ndarray:
    """Each counted robot's distance to the nearest lit disk (0 inside one; inf when none is lit)."""
    p = _pick(pos, alive)
    if not len(disks):
        return np.full(len(p), np.inf)
    d = np.hypot(p[:, None, 0] - disks[None, :, 0], p[:, None, 1] - disks[None, :, 1]) - disks[None, :, 2]
    return np.maximum(d.min(axis=1), 0.0)


def inside(pos: np.ndarray, shape: tuple[float, ...], alive: np.ndarray | None = None) -> np.ndarray:
    """(N,) bool for the counted robots: is the robot's centre inside the shape, a circle
    (x, y, r) or a rectangle (x0, y0, x1, y1), its edge included."""
    p = _pick(pos, alive)
    if len(shape) == 3:
        x, y, r = shape
        return np.hypot(p[:, 0] - x, p[:, 1] - y) <= r
    x0, y0, x1, y1 = shape
    return (p[:, 0] >= x0) & (p[:, 0] <= x1) & (p[:, 1] >= y0) & (p[:, 1] <= y1)
