"""Layouts: counts, arenas, determinism, and CSV files with their errors."""

from __future__ import annotations

import math

import numpy as np
import pytest

from protoswarm.sim import layouts


def test_random_is_uniform_in_the_default_arena_and_seeded():
    pos = layouts.random(400, seed=5)
    assert pos.shape == (400, 2)
    assert pos.min() >= 0 and pos.max() <= 20.0  # sqrt(400) m: one robot per m²
    assert pos.max() > 18 and pos.min() < 2
    np.testing.assert_array_equal(pos, layouts.random(400, seed=5))
    assert not np.array_equal(pos, layouts.random(400, seed=6))
    assert layouts.random(10, seed=0, arena=3.0).max() <= 3.0


def test_grid_columns_and_spacing():
    pos = layouts.grid(10, arena=8.0)  # ceil(sqrt 10) = 4 columns, 2 m apart
    assert pos.shape == (10, 2)
    assert pos[:4, 1].tolist() == [1.0] * 4 and pos[:4, 0].tolist() == [1.0, 3.0, 5.0, 7.0]
    assert pos[4].tolist() == [1.0, 3.0] and pos[9].tolist() == [3.0, 5.0]
    default = layouts.grid(9)
    assert np.allclose(np.diff(default[:3, 0]), 1.0) and default.max() < 3.0


@pytest.mark.parametrize("bad", [0, -3, 2.5, True])
def test_bad_counts(bad):
    with pytest.raises(layouts.LayoutError):
        layouts.random(bad)
    with pytest.raises(layouts.LayoutError):
        layouts.grid(bad)


@pytest.mark.parametrize("arena", [0, -1, math.inf, math.nan])
def test_bad_arena(arena):
    with pytest.raises(layouts.LayoutError):
        layouts.random(4, arena=arena)


def test_csv_with_and_without_header(tmp_path):
    f = tmp_path / "a.csv"
    f.write_text("x,y\n0,0\n1.5, 2\n\n-3,4e1\n")
    np.testing.assert_array_equal(layouts.from_csv(f), [[0, 0], [1.5, 2], [-3, 40]])
    g = tmp_path / "b.csv"
    g.write_text("7,8\n9,10")
    np.testing.assert_array_equal(layouts.from_csv(g), [[7, 8], [9, 10]])


@pytest.mark.parametrize("text, line", [("x,y\n1,2\nfoo,3\n", 3), ("1,2\n3\n", 2), ("1,2\n1,2,3\n", 2),
                                        ("x,y\nz,w\n", 2), ("1,2\nnan,1\n", 2), ("0,inf\n", 1)])
def test_csv_errors_name_file_and_line(tmp_path, text, line):
    f = tmp_path / "bad.csv"
    f.write_text(text)
    with pytest.raises(layouts.LayoutError, match=rf"bad\.csv:{line}:"):
        layouts.from_csv(f)


def test_csv_empty_or_missing(tmp_path):
    f = tmp_path / "empty.csv"
    f.write_text("x,y\n\n")
    with pytest.raises(layouts.LayoutError, match="no positions"):
        layouts.from_csv(f)
    with pytest.raises(layouts.LayoutError, match="cannot read"):
        layouts.from_csv(tmp_path / "missing.csv")
