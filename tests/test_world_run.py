"""Running worlds: distance-to after its source moves, dies and comes back (against Dijkstra),
reproducibility by seed, the same bits whatever the thread count, breakpoints, events, pokes,
memory, and a million robots."""

from __future__ import annotations

import os

import numpy as np
import pytest
from test_swarm import dijkstra, neighbour_graph

import protoswarm
from protoswarm import World
from protoswarm.native import lib

DISTANCE = "(distance-to (= (id) 0))"
R = 1.6


def async_world(pos, **kw) -> World:
    base = {"layout": pos, "comm_range": R, "period": 0.1, "jitter": 0.1, "max_speed": 0.0}
    return World(**{**base, **kw})


def test_distance_to_follows_its_source_when_it_moves():
    pos = protoswarm.layouts.random(150, seed=4, arena=8.0)
    s = protoswarm.Swarm(protoswarm.compile(DISTANCE), async_world(pos), seed=1)
    s.run(40)
    before = dijkstra(neighbour_graph(s.positions, R), 0)
    np.testing.assert_allclose(s.outputs[:, 0], before, rtol=1e-5)
    far = int(np.argmax(np.where(np.isfinite(before), before, -1)))
    s.positions[0] = s.positions[far] + np.float32(0.1)  # the source jumps to the far side
    # old estimates rise by the shortest edges around them each round: slow, but they rise
    s.run(400)
    after = dijkstra(neighbour_graph(s.positions, R), 0)
    np.testing.assert_allclose(s.outputs[:, 0], after, rtol=1e-5)
    rose = np.isfinite(before) & (after > before + 1)
    assert rose.sum() > 20  # distances near the old source went up: neighbours-only folds


def test_distance_to_rises_when_its_source_dies_and_recovers_when_it_revives():
    pos = np.stack([np.arange(8.0), np.zeros(8)], axis=1)
    s = protoswarm.Swarm(protoswarm.compile(DISTANCE), async_world(pos, comm_range=1.2, timeout=0.3), seed=2)
    s.run(30)
    assert s.outputs[:, 0].tolist() == list(range(8))
    s.fail([0])
    s.run(30)
    assert (s.outputs[1:, 0] > np.arange(1, 8) + 5).all()  # counting up without a source
    s.revive([0])
    s.run(30)
    assert s.outputs[:, 0].tolist() == list(range(8))


def test_events_fail_revive_and_arrive_on_schedule():
    pos = protoswarm.layouts.grid(100)
    w = async_world(pos, events=[(1.0, "fail", 0.3), (2.0, "revive", "all"), (0.5, "arrive", [5, 6])])
    s = protoswarm.Swarm(protoswarm.compile("(rep c 0 (+ c 1))"), w, seed=3)
    assert s.alive[5] == 0 and s.alive[6] == 0 and s.alive.sum() == 98
    s.run(seconds=0.6)
    assert s.alive.sum() == 100 and 1 <= s.outputs[5, 0] <= 2
    s.run(seconds=0.5)
    assert s.alive.sum() == 70
    frozen = s.outputs[:, 0].copy()
    s.run(seconds=0.8)
    dead = s.alive == 0
    np.testing.assert_array_equal(s.outputs[dead, 0], frozen[dead])  # failed robots run no rounds
    s.run(seconds=0.3)
    assert s.alive.all() and (s.outputs[dead, 0] <= 3).all()  # revived: a fresh VM, counting again


def test_fraction_of_failures_is_chosen_by_the_seed():
    pos = protoswarm.layouts.grid(100)
    w = async_world(pos, events=[(0.0, "fail", 0.25)])
    a = protoswarm.Swarm(protoswarm.compile("1"), w, seed=1).alive.copy()
    b = protoswarm.Swarm(protoswarm.compile("1"), w, seed=1).alive.copy()
    c = protoswarm.Swarm(protoswarm.compile("1"), w, seed=2).alive.copy()
    assert (a == 0).sum() == 25 and np.array_equal(a, b) and not np.array_equal(a, c)


BUSY = World(layout="random", robots=600, comm_range=2.0, period=0.1, jitter=0.2, drift=0.02, loss=0.2,
             loss_growth=0.3, delay=0.03, noise=0.02, max_speed=0.3, arena=(0.0, 0.0, 25.0, 25.0),
             obstacles=[(12.0, 12.0, 2.0), (3.0, 3.0, 6.0, 5.0)], lights=[("point", 5.0, 20.0, 3.0, 1.0)],
             events=[(1.0, "fail", 0.2), (2.0, "revive", "all")])
BUSY_SRC = ("(let ((d (distance-to (= (id) 0)))) (mov (tup (rnd -0.3 0.3) (- (light) 0.2))) "
            "(probe 'd d) (tup d (sum-hood (nbr-vec)) (bump)))")


# Big enough that the phases run on the pool's threads (smaller worlds run their parts on the
# calling thread: sim/engine/pool.h's PS_POOL_MIN_ROBOTS), at BUSY's density.
BUSY_BIG = BUSY.replace(robots=5000, arena=(0.0, 0.0, 72.0, 72.0),
                        obstacles=[(36.0, 36.0, 2.0), (3.0, 3.0, 6.0, 5.0)])


def run_busy(seed: int, threads: int, trace: bool = False, world: World = BUSY) -> dict[str, np.ndarray]:
    s = protoswarm.Swarm(protoswarm.compile(BUSY_SRC), world.replace(threads=threads), seed=seed)
    assert s.threads == threads
    tr = s.trace([0, 1, 2, 300]) if trace else None
    s.run(seconds=3.0)
    out = {"outputs": s.outputs.copy(), "positions": s.positions.copy(), "bump": s.bump.copy(),
           "light": s.light.copy(), "probes": s.probes.copy(), "alive": s.alive.copy(), "status": s.status.copy()}
    if tr is not None:
        out.update(trace_time=tr.time, trace_sender=tr.sender, trace_receiver=tr.receiver,
                   trace_lost=tr.lost, trace_values=tr.values)
    return out


def same(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> bool:
    return a.keys() == b.keys() and all(np.array_equal(a[k], b[k], equal_nan=True) for k in a)


def test_same_seed_same_arrays_different_seed_different():
    a, b, c = run_busy(1, 1), run_busy(1, 1), run_busy(2, 1)
    assert same(a, b)
    assert not np.array_equal(a["positions"], c["positions"])
    assert not np.array_equal(a["outputs"], c["outputs"], equal_nan=True)
    assert (a["status"] == 0).all() and a["bump"].any() and np.isfinite(a["outputs"][:, 0]).any()


def test_thread_count_does_not_change_a_bit():
    assert BUSY_BIG.robots >= lib.PS_POOL_MIN_ROBOTS
    one, two = run_busy(5, 1, trace=True, world=BUSY_BIG), run_busy(5, 2, trace=True, world=BUSY_BIG)
    assert same(one, two)
    assert len(one["trace_time"]) > 100 and one["trace_lost"].any()


def test_until_stops_at_the_first_tick_boundary_where_it_holds():
    pos = np.stack([np.arange(10.0), np.zeros(10)], axis=1)
    w = async_world(pos, comm_range=1.2, phase="zero", jitter=0.0)
    s = protoswarm.Swarm(protoswarm.compile(DISTANCE), w)
    ticks = []
    s.run(100, callback=lambda sw: ticks.append(sw.ticks), every=0.25,
          until=lambda sw: np.isfinite(sw.outputs[:, 0]) & (np.arange(10) >= 5))
    assert s.stopped is not None and s.stopped.robots.tolist() == [5]
    assert np.isfinite(s.outputs[5, 0]) and not np.isfinite(s.outputs[6, 0])
    assert s.stopped.round == s.round < 100 and s.stopped.time == s.time
    s.breakpoint(lambda sw: bool(np.isfinite(sw.outputs[:, 0]).all()))
    s.run(100)
    assert s.stopped is not None and np.isfinite(s.outputs[:, 0]).all() and s.round < 100
    s.breakpoint(None)
    s.run(5)
    assert s.stopped is None


def test_pokes_take_effect_next_tick_and_alive_pauses():
    pos = np.stack([np.arange(3.0), np.zeros(3)], axis=1)
    s = protoswarm.Swarm(protoswarm.compile("(rep c 0 (+ c 1))"), async_world(pos, phase="zero", jitter=0.0))
    s.run(10)
    s.alive[1] = 0
    s.run(10)
    s.alive[1] = 1
    s.run(10)
    assert s.outputs[:, 0].tolist() == [30, 20, 30]  # paused, not rebooted


def test_neighbours_and_capacity_in_a_world():
    pos = protoswarm.layouts.random(200, seed=1, arena=10.0)
    s = protoswarm.Swarm(protoswarm.compile("(sum-hood 1)"), async_world(pos, nbr_capacity=3, phase="zero"))
    graph = neighbour_graph(pos, R)
    for i in range(0, 200, 17):
        assert s.neighbours(i)[0].tolist() == [j for j, _ in graph[i]][:3]
    s.run(5)
    np.testing.assert_array_equal(s.outputs[:, 0], [min(3, len(g)) for g in graph])


def test_memory_per_robot_is_reported():
    s = protoswarm.Swarm(protoswarm.compile(DISTANCE), World(robots=1000))
    parts = s.memory_breakdown()
    assert parts["vm"] == s.memory_per_robot() and parts["total"] == pytest.approx(s.nbytes / 1000)
    assert parts["total"] < 1024 and set(parts) == {"vm", "radio", "neighbours", "world", "threads", "total"}


def test_bad_worlds_are_refused():
    prog = protoswarm.compile("1")
    for bad in ({"loss": 1.5}, {"jitter": 1.0}, {"drift": 0.6}, {"period": 0}, {"phase": "late"},
                {"events": [(1, "explode", [0])]}, {"obstacles": [(1, 2)]}, {"lights": [("laser", 0, 0, 1)]},
                {"arena": (1, 1, 0, 0)}, {"threads": 0}, {"sync": True, "period": [0.1, 0.2]}):
        with pytest.raises((ValueError, TypeError)):
            protoswarm.Swarm(prog, World(layout=[[0, 0], [1, 1]]).replace(**bad))
    with pytest.raises(TypeError):
        World().replace(colour="red")
    with pytest.raises(ValueError):
        protoswarm.Swarm(prog, World(layout=[[0, 0]])).run()


@pytest.mark.skipif(os.environ.get("PROTOSWARM_SKIP_BIG") == "1", reason="PROTOSWARM_SKIP_BIG=1")
def test_a_million_robots_run_a_few_ticks():
    w = World(layout="random", robots=1_000_000, comm_range=1.5, period=0.1, max_speed=0.0)
    s = protoswarm.Swarm(protoswarm.compile(DISTANCE), w, seed=1)
    s.run(seconds=0.3)
    assert s.ticks == 12 and s.failed == 0
    assert s.outputs[0, 0] == 0 and np.isfinite(s.outputs[:, 0]).sum() > 1
    assert s.nbytes / s.n < 1024
