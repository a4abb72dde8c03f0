"""Harness: CSV layouts (sim/layouts.py): the bytes as a file, read as positions (x,y lines,
--layout FILE.csv) and as waypoints (t,x,y lines, a scenario's drive file). Expected: an array
of finite rows of the right width, at least one, or a LayoutError."""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
from expected import EXPECTED, Crash, reportable

from protoswarm.sim import layouts

HERE = Path(tempfile.mkdtemp(prefix="fuzz-layout-"))
FILE = HERE / "layout.csv"


def _check(read, width: int) -> None:
    try:
        rows = read(FILE)
    except EXPECTED as e:
        reportable(e)
        return
    if not (isinstance(rows, np.ndarray) and rows.ndim == 2 and rows.shape[1] == width and len(rows)):
        raise Crash(f"{read.__name__} gave {rows!r}")
    if not np.isfinite(rows).all():
        raise Crash(f"{read.__name__} gave values that are not finite: {rows!r}")


def one_input(data: bytes) -> None:
    FILE.write_bytes(data)
    _check(layouts.from_csv, 2)
    _check(layouts.path_from_csv, 3)
