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


def _nearest(pos: np.ndarray) -> np.ndarray:
    d = np.sqrt(((pos[:, None, :] - pos[None, :, :]) ** 2).sum(-1))
    np.fill_diagonal(d, np.inf)
    return d


@pytest.mark.parametrize("n, spacing", [(1, 1.0), (7, 1.0), (50, 0.8), (101, 2.5)])
def test_hex_lattice_spacing_and_six_neighbours(n, spacing):
    pos = layouts.hex(n, spacing)
    assert pos.shape == (n, 2) and pos[0].tolist() == [0.0, 0.0]
    if n == 1:
        return
    d = _nearest(pos)
    assert np.allclose(d.min(axis=1), spacing)  # no robot nearer than the spacing, each has one there
    near = np.isclose(d, spacing).sum(axis=1)
    assert near.min() >= 1 and near.max() <= 6  # six inside the lattice, fewer on its edges
    assert near.max() == 6 or n < 50
    # rows sqrt(3)/2 spacing apart, every other row shifted by half a spacing
    ys = np.unique(np.round(pos[:, 1], 9))
    assert np.allclose(np.diff(ys), math.sqrt(3) / 2 * spacing)
    row1 = pos[np.isclose(pos[:, 1], ys[1])] if len(ys) > 1 else None
    if row1 is not None:
        assert math.isclose(row1[:, 0].min(), spacing / 2)


def test_hex_patch_is_about_square():
    pos = layouts.hex(400)
    w, h = np.ptp(pos[:, 0]), np.ptp(pos[:, 1])
    assert 0.8 < w / h < 1.25


def test_line_spacing():
    pos = layouts.line(5, 0.5)
    assert pos.tolist() == [[0, 0], [0.5, 0], [1.0, 0], [1.5, 0], [2.0, 0]]
    assert layouts.line(1).tolist() == [[0.0, 0.0]]


def test_disk_radius_density_and_seed():
    pos = layouts.disk(2000, seed=3)
    r = math.sqrt(2000 / math.pi)  # one robot per m²
    rho = np.hypot(pos[:, 0], pos[:, 1])
    assert rho.max() <= r and rho.max() > 0.99 * r
    # uniform over the area: half the robots within r / sqrt(2) (binomial sd ~ 1.1%)
    assert abs(np.mean(rho < r / math.sqrt(2)) - 0.5) < 0.04
    assert abs(pos.mean(axis=0)).max() < 0.5  # centred on the origin
    np.testing.assert_array_equal(pos, layouts.disk(2000, seed=3))
    assert not np.array_equal(pos, layouts.disk(2000, seed=4))
    assert np.hypot(*layouts.disk(50, seed=0, radius=2.0).T).max() <= 2.0


def test_random_in_a_rectangle_clear_of_obstacles():
    obstacles = [(5.0, 5.0, 2.0), (0.0, 0.0, 3.0, 3.0)]
    pos = layouts.random(500, seed=2, arena=(0, 0, 10, 8), obstacles=obstacles, margin=0.1)
    assert pos[:, 0].min() >= 0.1 and pos[:, 0].max() <= 9.9
    assert pos[:, 1].min() >= 0.1 and pos[:, 1].max() <= 7.9
    assert np.hypot(pos[:, 0] - 5, pos[:, 1] - 5).min() >= 2.1
    assert not np.any((pos[:, 0] < 3.1) & (pos[:, 1] < 3.1))
    np.testing.assert_array_equal(pos, layouts.random(500, seed=2, arena=(0, 0, 10, 8),
                                                      obstacles=obstacles, margin=0.1))
    # the default square arena is unchanged by the new arguments
    np.testing.assert_array_equal(layouts.random(30, seed=1), layouts.random(30, seed=1, arena=None))


def test_random_with_no_room_or_bad_shapes():
    with pytest.raises(layouts.LayoutError, match="no room"):
        layouts.random(3, arena=(0, 0, 1, 1), obstacles=[(0.5, 0.5, 5.0)])
    with pytest.raises(layouts.LayoutError, match="x0 < x1"):
        layouts.random(3, arena=(0, 0, -1, 1))
    with pytest.raises(layouts.LayoutError, match="do not fit"):
        layouts.random(3, arena=(0, 0, 1, 1), margin=0.6)
    with pytest.raises(layouts.LayoutError, match="circle"):
        layouts.random(3, arena=(0, 0, 1, 1), obstacles=[(1, 2)])


@pytest.mark.parametrize("bad", [0, -1, math.nan, math.inf])
def test_bad_spacing_and_radius(bad):
    with pytest.raises(layouts.LayoutError, match="spacing"):
        layouts.hex(4, bad)
    with pytest.raises(layouts.LayoutError, match="spacing"):
        layouts.line(4, bad)
    with pytest.raises(layouts.LayoutError, match="radius"):
        layouts.disk(4, radius=bad)


def test_by_name():
    np.testing.assert_array_equal(layouts.by_name("hex", 9, spacing=2), layouts.hex(9, 2))
    np.testing.assert_array_equal(layouts.by_name("disk", 9, seed=4), layouts.disk(9, 4))
    np.testing.assert_array_equal(layouts.by_name("random", 9, seed=4), layouts.random(9, 4))
    assert np.allclose(np.diff(layouts.by_name("grid", 9, spacing=0.5)[:3, 0]), 0.5)
    with pytest.raises(layouts.LayoutError, match="no layout named 'spiral'"):
        layouts.by_name("spiral", 3)


def test_random_with_clearance_keeps_disks_apart_and_moves_only_the_crowded():
    plain = layouts.random(2000, seed=5)
    spaced = layouts.random(2000, seed=5, clearance=0.2)
    p = spaced.astype(np.float32).astype(np.float64)
    d = np.hypot(*(p[:, None, :] - p[None, :, :]).transpose(2, 0, 1))
    np.fill_diagonal(d, np.inf)
    assert d.min() >= 0.2
    moved = np.any(plain != spaced, axis=1)
    assert 0 < moved.sum() < 2000 * 0.1  # a few percent were drawn again, the rest kept
    assert layouts.crowded(plain, 0.2)[moved].any() and not layouts.crowded(spaced, 0.2).any()


def test_a_worlds_random_layout_never_overlaps_its_robots():
    from protoswarm import World

    pos = World(robots=3000, radius=0.1).positions(seed=2)
    assert not layouts.crowded(pos, 0.2).any()
    with pytest.raises(layouts.LayoutError, match="no room"):
        layouts.random(200, seed=1, arena=(0, 0, 1, 1), clearance=0.2)


def test_spatial_order_follows_the_z_curve():
    corners = np.array([[1.0, 1.0], [0.0, 1.0], [1.0, 0.0], [0.0, 0.0]])
    assert layouts.spatial_order(corners).tolist() == [3, 2, 1, 0]  # (0,0) (1,0) (0,1) (1,1)
    pos = layouts.random(10_000, seed=3)
    order = layouts.spatial_order(pos)
    assert sorted(order.tolist()) == list(range(10_000))
    step = np.hypot(*np.diff(pos[order], axis=0).T).mean()
    assert step < np.hypot(*np.diff(pos, axis=0).T).mean() / 20  # ~0.4 m against ~52 m at random


def test_a_spatial_world_renumbers_the_same_robots():
    from protoswarm import Swarm, World, compile

    world = World(robots=2_000, comm_range=2.5, sync=True, max_speed=0.0)
    spatial = world.replace(order="spatial")
    pos = world.positions(7)
    order = layouts.spatial_order(pos)
    np.testing.assert_array_equal(spatial.positions(7), pos[order])
    src = int(np.flatnonzero(order == 0)[0])  # layout's robot 0, renumbered
    before = Swarm(compile("(distance-to (= (id) 0))"), world, seed=7)
    after = Swarm(compile(f"(distance-to (= (id) {src}))"), spatial, seed=7)
    before.run(60)
    after.run(60)
    np.testing.assert_array_equal(after.outputs[:, 0], before.outputs[order, 0])


def test_crowded_among_the_robots_drawn_again_equals_the_whole_check():
    rng = np.random.default_rng(8)
    pos = rng.uniform(0, 30, (3000, 2))
    for _ in range(4):
        flagged = np.flatnonzero(layouts.crowded(pos, 0.4))
        assert len(flagged)
        pos[flagged] = rng.uniform(0, 30, (len(flagged), 2))
        np.testing.assert_array_equal(layouts.crowded(pos, 0.4, flagged), layouts.crowded(pos, 0.4))
