"""Moving robots' neighbour lists (Verlet lists, sim/engine/world.c): built with a skin and reused
until a robot has moved half of it. Results must equal those of the grid queried afresh every
round (skin=0) bit for bit, over many rounds of random motion, with walls and obstacles, loss and
noise, failures and arrivals, on one thread and two."""

from __future__ import annotations

import math

import numpy as np
import pytest

import protoswarm
from protoswarm.sim import Swarm, World, layouts
from protoswarm.sim.rules import FieldError

BROWNIAN = "(2nd (tup (mov (brownian 1)) (tup (distance-to (= (id) 0)) (sum-hood (1st (nbr-vec))) "\
           "(max-hood (nbr-lag)) (min-hood (nbr-range)))))"


def bits(a) -> np.ndarray:
    return np.ascontiguousarray(a, np.float32).view(np.uint32)


def assert_same_runs(world: World, src: str, rounds: int, seed: int = 3) -> Swarm:
    program = protoswarm.compile(src)
    lists = Swarm(program, world, seed=seed)
    grid = Swarm(program, world.replace(skin=0.0), seed=seed)
    for k in range(rounds):
        lists.run(1)
        grid.run(1)
        for what in ("outputs", "positions", "velocity", "bump", "alive", "status"):
            a, b = getattr(lists, what), getattr(grid, what)
            same = np.array_equal(bits(a), bits(b)) if a.dtype == np.float32 else np.array_equal(a, b)
            assert same, f"round {k + 1}: {what} differ"
    return lists


@pytest.mark.parametrize("extra", [
    {"sync": True},
    {"sync": True, "arena": (0, 0, 25, 25), "obstacles": [(12, 12, 3), (3, 3, 6, 5)], "radius": 0.2},
    {"sync": False, "loss": 0.1, "loss_growth": 0.3, "noise": 0.03, "delay": 0.02, "jitter": 0.1, "drift": 0.01},
    {"sync": False, "events": [(0.5, "fail", 0.2), (1.0, "revive", 0.1), (0.8, "arrive", [5, 6, 7])]},
], ids=["sync", "walls", "lossy", "events"])
def test_lists_with_a_skin_equal_the_grid_every_round(extra):
    r = math.sqrt(30 / math.pi)
    world = World(layout=layouts.random(1500, seed=2), comm_range=r, max_speed=0.8, threads=1, **extra)
    s = assert_same_runs(world, BROWNIAN, rounds=40)
    assert 1 < s._w.list_builds < s._w.ticks / 2      # reused, and rebuilt as the robots moved


def test_disperse_and_a_robot_that_stops():
    """The lists follow a world that moves, stops (exact lists again) and moves again."""
    r = math.sqrt(30 / math.pi)
    world = World(layout=layouts.random(1200, seed=4), comm_range=r, max_speed=0.5, threads=1, sync=True)
    src = "(mov (mux (< (rem (rep t 0 (+ t 1)) 12) 6) (disperse) (tup 0 0)))"  # 6 rounds on, 6 off
    s = assert_same_runs(world, src, rounds=36)
    assert s._w.lists_exact == 1                       # stopped: exact lists again
    assert s._w.list_builds >= 6                       # moving lists, then exact ones, three times


def test_threads_give_the_same_lists():
    """5,000 robots (above PS_POOL_MIN_ROBOTS: two threads really run): one thread and two agree."""
    r = math.sqrt(30 / math.pi)
    world = World(layout=layouts.random(5000, seed=5), comm_range=r, max_speed=0.8, sync=True)
    program = protoswarm.compile(BROWNIAN)
    one, two = Swarm(program, world.replace(threads=1), seed=1), Swarm(program, world.replace(threads=2), seed=1)
    assert two.threads == 2
    for _ in range(12):
        one.run(1)
        two.run(1)
        assert np.array_equal(bits(one.outputs), bits(two.outputs))
        assert np.array_equal(bits(one.positions), bits(two.positions))
    assert one._w.list_builds == two._w.list_builds > 1


def test_the_skin_is_a_world_field():
    with pytest.raises(FieldError, match="skin"):
        World(skin=-1.0)
    assert World(skin=0.5).skin == 0.5


def test_a_world_starts_with_its_lists():
    """Lists are built at construction, so the first round reads them rather than the grid, and
    counting the neighbours afterwards reads them rather than invalidating them."""
    world = World(layout=layouts.random(2000, seed=6), comm_range=3.0, sync=True, max_speed=0.0, threads=1)
    s = Swarm(protoswarm.compile("(distance-to (= (id) 0))"), world, seed=1)
    assert s._w.csr_valid == 1 and s._w.lists_exact == 1 and s._w.list_builds == 1
    s.run(3)
    most = protoswarm.native.lib.ps_world_max_degree(s._w, protoswarm.native.ffi.NULL)
    assert most == s.nbr_capacity            # the default capacity: the most neighbours any robot has
    assert s._w.list_builds == 1 and s._w.csr_valid == 1


def test_still_robots_cached_vectors_follow_a_turned_robot():
    """Still robots' lists keep each neighbour's vector turned once (csr_vec_x/y); the host
    turning a robot rebuilds them. Equal every round to the same world computing them each round."""
    world = World(layout=layouts.random(3000, seed=8), comm_range=3.0, sync=True, max_speed=0.0, threads=1)
    program = protoswarm.compile("(tup (sum-hood (1st (nbr-vec))) (min-hood (2nd (nbr-vec))))")
    cached, plain = Swarm(program, world, seed=1), Swarm(program, world, seed=1)
    assert cached._w.csr_vec_x != protoswarm.native.ffi.NULL
    plain._w.csr_vec_x = plain._w.csr_vec_y = protoswarm.native.ffi.NULL  # fill_columns every round
    for k in range(12):
        if k == 5:
            for s in (cached, plain):
                s.heading[[3, 40, 2999]] += np.float32(0.7)
        cached.run(1)
        plain.run(1)
        assert np.array_equal(bits(cached.outputs), bits(plain.outputs)), f"round {k + 1}"
    assert cached._w.list_builds == 2          # built, and built again after the turn


def test_a_skin_with_no_comm_range():
    """comm_range 0 and a skin: lists of robots at the same spot, no error."""
    world = World(layout=[[0, 0], [0, 0], [3, 0]], comm_range=0.0, skin=1.0, max_speed=0.5, sync=True, threads=1)
    s = Swarm(protoswarm.compile("(2nd (tup (mov (brownian 1)) (sum-hood 1)))"), world, seed=1)
    s.run(3)
    assert s.outputs.shape == (3, 1) and np.isfinite(s.outputs).all()
