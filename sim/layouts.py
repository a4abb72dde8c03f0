"""Where robots start: (N, 2) float64 arrays of x, y in metres; robot i is row i.

random and grid fill a square (default sqrt(N) m: one robot per m²), random also a rectangle
avoiding obstacles; hex is a triangular lattice and line a row, both `spacing` apart; disk is
uniform in a disk centred on the origin; from_csv reads one `x,y` line per robot. spatial_order
renumbers any of them along a Z-order curve.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..errors import PscError


class LayoutError(PscError, ValueError):
    """A layout that cannot be made: a bad count or arena, or a bad positions file."""


MAX_COUNT = 0xFFFFFFFF - 1  # robot ids are uint32 in the simulator


def _count(n: int) -> int:
    whole = isinstance(n, (int, np.integer)) or isinstance(n, float) and n.is_integer()
    if isinstance(n, bool) or not whole or not 1 <= n <= MAX_COUNT:
        text = "a number of more than 20 digits" if isinstance(n, int) and n.bit_length() > 64 else _quote(repr(n))
        raise LayoutError(f"a layout places 1 to {MAX_COUNT} robots, got {text}")
    return int(n)


def _arena(n: int, arena: float | None) -> float:
    side = math.sqrt(n) if arena is None else float(arena)
    if not (math.isfinite(side) and side > 0):
        raise LayoutError(f"the arena must be a positive number of metres, got {arena!r}")
    return side


def _rect(arena: Sequence[float]) -> tuple[float, float, float, float]:
    try:
        x0, y0, x1, y1 = (float(v) for v in arena)
    except (TypeError, ValueError):
        raise LayoutError(f"an arena rectangle is (x0, y0, x1, y1), got {arena!r}") from None
    if not all(math.isfinite(v) for v in (x0, y0, x1, y1)) or not (x0 < x1 and y0 < y1):
        raise LayoutError(f"an arena rectangle needs finite x0 < x1 and y0 < y1, got {arena!r}")
    return x0, y0, x1, y1


def random(n: int, seed: int = 0, arena: float | Sequence[float] | None = None,
           obstacles: Sequence[Sequence[float]] = (), margin: float = 0.0, clearance: float = 0.0) -> np.ndarray:
    """n robots uniform in an arena x arena square from the origin (default sqrt(n) metres: one
    robot per m²), or in a rectangle arena = (x0, y0, x1, y1). Robots are kept `margin` metres
    (a robot's radius) inside a rectangle and clear of obstacles: circles (x, y, r) and rectangles
    (x0, y0, x1, y1), and no two centres closer than `clearance` (disks of that diameter do not
    overlap), by drawing again where they fall (the same seed, the same positions; robots that
    needed no second draw are where they would be without obstacles or clearance)."""
    n = _count(n)
    rng = np.random.default_rng(seed)
    if arena is None or isinstance(arena, (int, float)):
        side = _arena(n, arena)
        lo, hi = (0.0, 0.0), (side, side)
        pos = rng.uniform(0.0, side, size=(n, 2))  # the historical layout, kept bit for bit
    else:
        x0, y0, x1, y1 = _rect(arena)
        lo, hi = (x0 + margin, y0 + margin), (x1 - margin, y1 - margin)
        if not (lo[0] < hi[0] and lo[1] < hi[1]):
            raise LayoutError(f"robots of radius {margin} do not fit in the arena {tuple(arena)}")
        pos = rng.uniform(lo, hi, size=(n, 2))
    todo = np.flatnonzero(blocked(pos, obstacles, margin) | crowded(pos, clearance))
    for _ in range(1000):
        if not len(todo):
            return pos
        pos[todo] = rng.uniform(lo, hi, size=(len(todo), 2))
        # only the robots drawn again can be blocked now, or crowd (or be crowded by) another
        todo = np.union1d(todo[blocked(pos[todo], obstacles, margin)], np.flatnonzero(crowded(pos, clearance, todo)))
    raise LayoutError(f"no room for {n} robots {clearance:g} m apart clear of the obstacles in the arena "
                      f"{(*lo, *hi)}")


def crowded(pos: np.ndarray, clearance: float, changed: np.ndarray | None = None) -> np.ndarray:
    """Which robots' centres are closer than `clearance` to a robot of lower index (as float32, as
    the simulator sees them); none when clearance is 0. `changed`: the robots moved since a check
    that flagged no others, so that only their pairs need measuring (the same answer)."""
    n = len(pos)
    if not clearance > 0 or n < 2:
        return np.zeros(n, bool)
    from ..native import ffi, lib, ptr

    p = np.ascontiguousarray(pos, np.float32)
    cap = max(2 * n, 16)
    arrays = {"cell_start": np.zeros(cap + 1, np.uint32), "order": np.zeros(n, np.uint32),
              "cell_of": np.zeros(n, np.uint32)}
    g = ffi.new("ps_grid *")
    g.cap_cells = cap
    for name, a in arrays.items():
        setattr(g, name, ptr("uint32_t *", a))
    lib.ps_grid_build(g, ptr("float *", p), n, clearance)
    flags = np.zeros(n, np.uint8)
    if changed is None:
        lib.ps_grid_crowded(g, ptr("float *", p), n, clearance, ffi.NULL, 0, ptr("uint8_t *", flags))
    else:
        moved = np.ascontiguousarray(changed, np.uint32)
        lib.ps_grid_crowded(g, ptr("float *", p), n, clearance, ptr("uint32_t *", moved), len(moved),
                            ptr("uint8_t *", flags))
    return flags.astype(bool)


def blocked(pos: np.ndarray, obstacles: Sequence[Sequence[float]], margin: float = 0.0) -> np.ndarray:
    """Which of the points lie within `margin` of an obstacle: a circle (x, y, r) or a rectangle
    (x0, y0, x1, y1)."""
    hit = np.zeros(len(pos), bool)
    for ob in obstacles:
        if len(ob) == 3:
            x, y, r = ob
            hit |= np.hypot(pos[:, 0] - x, pos[:, 1] - y) < r + margin
        elif len(ob) == 4:
            x0, y0, x1, y1 = ob
            dx = np.maximum(np.maximum(x0 - pos[:, 0], pos[:, 0] - x1), 0.0)
            dy = np.maximum(np.maximum(y0 - pos[:, 1], pos[:, 1] - y1), 0.0)
            hit |= np.hypot(dx, dy) < max(margin, 1e-12)
        else:
            raise LayoutError(f"an obstacle is a circle (x, y, r) or a rectangle (x0, y0, x1, y1), got {ob!r}")
    return hit


def grid(n: int, arena: float | None = None) -> np.ndarray:
    """n robots on a square grid, row by row: ceil(sqrt n) columns spaced arena/columns apart,
    each robot at the centre of its square (default arena sqrt(n) metres)."""
    n = _count(n)
    side = _arena(n, arena)
    cols = math.ceil(math.sqrt(n))
    spacing = side / cols
    i = np.arange(n)
    return np.stack([(i % cols + 0.5) * spacing, (i // cols + 0.5) * spacing], axis=1).astype(np.float64)


def _spacing(spacing: float) -> float:
    try:
        s = float(spacing)
    except (TypeError, ValueError, OverflowError):
        s = math.nan
    if not (math.isfinite(s) and s > 0):
        raise LayoutError(f"the spacing must be a positive number of metres, got {spacing!r}")
    return s


def hex(n: int, spacing: float = 1.0) -> np.ndarray:
    """n robots on a triangular (hexagonal-packing) lattice, every robot `spacing` metres from its
    nearest neighbours (up to six): rows of ceil(sqrt(n·sqrt(3)/2)) robots, so the patch is about
    square, sqrt(3)/2·spacing apart, every other row shifted by half a spacing. Robot 0 is at the
    origin; rows go up in y."""
    n = _count(n)
    s = _spacing(spacing)
    cols = max(1, math.ceil(math.sqrt(n * math.sqrt(3) / 2)))
    i = np.arange(n)
    row, col = i // cols, i % cols
    return np.stack([(col + 0.5 * (row % 2)) * s, row * (math.sqrt(3) / 2 * s)], axis=1).astype(np.float64)


def line(n: int, spacing: float = 1.0) -> np.ndarray:
    """n robots in a row along x from the origin, `spacing` metres apart (a path graph when the
    radio range is at least the spacing and below twice it)."""
    n = _count(n)
    s = _spacing(spacing)
    return np.stack([np.arange(n) * s, np.zeros(n)], axis=1).astype(np.float64)


def disk(n: int, seed: int = 0, radius: float | None = None) -> np.ndarray:
    """n robots uniform in a disk centred on the origin, of `radius` metres (default sqrt(n/pi):
    one robot per m²)."""
    n = _count(n)
    r = math.sqrt(n / math.pi) if radius is None else float(radius)
    if not (math.isfinite(r) and r > 0):
        raise LayoutError(f"the disk radius must be a positive number of metres, got {radius!r}")
    rng = np.random.default_rng(seed)
    rho = r * np.sqrt(rng.uniform(0.0, 1.0, n))
    theta = rng.uniform(0.0, 2 * math.pi, n)
    return np.stack([rho * np.cos(theta), rho * np.sin(theta)], axis=1)


def _interleave(v: np.ndarray) -> np.ndarray:
    """The 16 low bits of each value spread to the even bits of 32."""
    v = v.astype(np.uint32)
    for shift, mask in ((8, 0x00FF00FF), (4, 0x0F0F0F0F), (2, 0x33333333), (1, 0x55555555)):
        v = (v | (v << np.uint32(shift))) & np.uint32(mask)
    return v


def spatial_order(pos: np.ndarray) -> np.ndarray:
    """The permutation that numbers the points along a Z-order (Morton) curve over their bounding
    box, 65,536 steps a side, ties in the given order: robots near each other get ids near each
    other, so a round's reads of its neighbours' exports stay in cache (World.order)."""
    code = np.zeros(len(pos), np.uint32)
    for axis in (0, 1):  # a column at a time, in place: at millions of robots the copies cost most
        v = np.array(np.asarray(pos)[:, axis], np.float64)
        lo, hi = v.min(), v.max()
        v -= lo
        v *= 65535.0 / max(hi - lo, 1e-30)
        code |= _interleave(np.minimum(v, 65535.0, out=v)) << np.uint32(axis)
    # (code, index) in one word sorts faster than a stable argsort, to the same order
    key = (code.astype(np.uint64) << np.uint64(32)) | np.arange(len(code), dtype=np.uint64)
    return (np.sort(key) & np.uint64(0xFFFFFFFF)).astype(np.intp)


NAMES = ("random", "grid", "hex", "line", "disk")


def by_name(name: str, n: int, seed: int = 0, spacing: float | None = None,
            arena: Sequence[float] | None = None, obstacles: Sequence[Sequence[float]] = (),
            margin: float = 0.0) -> np.ndarray:
    """A named layout (NAMES): random (in the arena rectangle when one is given, clear of the
    obstacles, robots of radius `margin` not overlapping), grid (spacing apart when given, else
    filling sqrt(n) m), hex, line (spacing apart, default 1 m) or disk."""
    if name == "random":
        return random(n, seed, arena=arena, obstacles=obstacles, margin=margin, clearance=2 * margin)
    if name == "grid":
        side = None if spacing is None else _spacing(spacing) * math.ceil(math.sqrt(_count(n)))
        return grid(n, arena=side)
    if name == "hex":
        return hex(n, 1.0 if spacing is None else spacing)
    if name == "line":
        return line(n, 1.0 if spacing is None else spacing)
    if name == "disk":
        return disk(n, seed)
    raise LayoutError(f"no layout named {name!r} (layouts: {', '.join(NAMES)}, or a .csv file)")


def from_csv(path: str | Path) -> np.ndarray:
    """Positions from a file of `x,y` lines (robot ids 0..N-1 in file order). Errors name the
    file and the line (read_csv has the rules: a header, comments, blank lines)."""
    return read_csv(path, ("x", "y"), "positions", "one 'x,y' line per robot")


def path_from_csv(path: str | Path) -> np.ndarray:
    """A scripted robot's waypoints (World.drive) from a file of `t,x,y` lines: seconds, metres."""
    return read_csv(path, ("t", "x", "y"), "waypoints", "one 't,x,y' line per waypoint")


F32_MAX = float(np.finfo(np.float32).max)  # the simulator's positions are float32


def _quote(text: str) -> str:
    """A line or a field as a message quotes it: cut when long (a line may be megabytes)."""
    return repr(text) if len(text) <= 60 else f"{text[:40]!r}... ({len(text)} characters)"


def _number(field: str) -> float | None:
    try:
        return float(field)
    except ValueError:
        return None


def read_csv(path: str | Path, columns: tuple[str, ...], what: str, form: str) -> np.ndarray:
    """Rows of numbers, one per line of `columns` comma-separated fields (the simulator keeps them
    as float32, so each is finite and at most F32_MAX in size). A UTF-8 byte-order mark is
    skipped, as are blank lines and lines starting with '#'. The first other line is a header
    when none of its fields is a number (`x,y`); any other line that does not read is an error
    at FILE:LINE naming the field, never a row dropped."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as e:
        raise LayoutError(f"{path}: cannot read: {getattr(e, 'strerror', None) or e}") from None
    rows: list[list[float]] = []
    lines: list[int] = []
    pattern = ",".join(columns)
    first = True
    for lineno, line in enumerate(text.split("\n"), 1):
        line = line.strip()
        if not line or line.startswith("#"):
            continue
        fields = [f.strip() for f in line.split(",")]
        values = [_number(f) for f in fields]
        if first and all(v is None for v in values):
            first = False
            continue  # a header
        first = False
        if len(fields) != len(columns):
            raise LayoutError(f"{path}:{lineno}: expected {len(columns)} numbers '{pattern}', got {len(fields)} "
                              f"fields: {_quote(line)}")
        for name, field, v in zip(columns, fields, values):
            if v is None:
                raise LayoutError(f"{path}:{lineno}: {name} is not a number: {_quote(field)}")
        rows.append(values)  # type: ignore[arg-type]
        lines.append(lineno)
    if not rows:
        raise LayoutError(f"{path}: no {what} (expected {form})")
    a = np.array(rows, dtype=np.float64)
    with np.errstate(over="ignore"):
        bad = ~np.isfinite(a.astype(np.float32))
    if bad.any():
        row, col = np.argwhere(bad)[0]
        v = a[row, col]
        why = "must be finite" if not np.isfinite(v) else f"must be at most {F32_MAX:.6g} in size (float32)"
        raise LayoutError(f"{path}:{lines[row]}: {columns[col]} {why}, got {v:g}")
    return a
