"""Where robots start: (N, 2) float64 arrays of x, y in metres; robot i is row i."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np


class LayoutError(ValueError):
    """A layout that cannot be made: a bad count or arena, or a bad positions file."""


def _count(n: int) -> int:
    if isinstance(n, bool) or int(n) != n or n < 1:
        raise LayoutError(f"a layout needs at least one robot, got {n!r}")
    return int(n)


def _arena(n: int, arena: float | None) -> float:
    side = math.sqrt(n) if arena is None else float(arena)
    if not (math.isfinite(side) and side > 0):
        raise LayoutError(f"the arena must be a positive number of metres, got {arena!r}")
    return side


def random(n: int, seed: int = 0, arena: float | None = None) -> np.ndarray:
    """n robots uniform in an arena x arena square (default sqrt(n) metres: one robot per m²)."""
    n = _count(n)
    side = _arena(n, arena)
    return np.random.default_rng(seed).uniform(0.0, side, size=(n, 2))


def grid(n: int, arena: float | None = None) -> np.ndarray:
    """n robots on a square grid, row by row: ceil(sqrt n) columns spaced arena/columns apart,
    each robot at the centre of its square (default arena sqrt(n) metres)."""
    n = _count(n)
    side = _arena(n, arena)
    cols = math.ceil(math.sqrt(n))
    spacing = side / cols
    i = np.arange(n)
    return np.stack([(i % cols + 0.5) * spacing, (i // cols + 0.5) * spacing], axis=1).astype(np.float64)


def from_csv(path: str | Path) -> np.ndarray:
    """Positions from a file of `x,y` lines (robot ids 0..N-1 in file order). The first line may be
    a header; blank lines are skipped. Errors name the file and the line."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise LayoutError(f"{path}: cannot read: {e}") from None
    rows: list[tuple[float, float]] = []
    for lineno, line in enumerate(text.splitlines(), 1):
        if not line.strip():
            continue
        fields = [f.strip() for f in line.split(",")]
        try:
            if len(fields) != 2:
                raise ValueError
            x, y = float(fields[0]), float(fields[1])
        except ValueError:
            if not rows and lineno == _first_line(text):
                continue  # a header
            msg = f"{path}:{lineno}: expected 'x,y' (two numbers), got {line.strip()!r}"
            raise LayoutError(msg) from None
        if not (math.isfinite(x) and math.isfinite(y)):
            raise LayoutError(f"{path}:{lineno}: positions must be finite, got {line.strip()!r}")
        rows.append((x, y))
    if not rows:
        raise LayoutError(f"{path}: no positions (expected one 'x,y' line per robot)")
    return np.array(rows, dtype=np.float64)


def _first_line(text: str) -> int:
    for lineno, line in enumerate(text.splitlines(), 1):
        if line.strip():
            return lineno
    return 0
