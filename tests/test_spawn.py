"""Aggregate processes, (spawn CAPACITY PROCESS KEYS), against the truth computed from positions.

A process started by a robot spreads to the neighbours of every robot where it is internal,
each instance keyed and with its own state and exports; it ends where it says external. The
checks: each process reaches exactly the robots its own radius holds (graph distances along the
neighbour graph), the values each instance computes are its own process's, an ended process
leaves nothing behind (no robot runs it, no packet carries it), neighbours holding the same key
in different places of their tables still meet, branches inside a process restrict to the
neighbours in the same branch of the same process, and more processes than the capacity are
counted, never mixed.
"""

from __future__ import annotations

import heapq

import numpy as np
import pytest

import protoswarm
from protoswarm.compiler import CompileErrors, compile_source
from protoswarm.compiler.bytecode import Bytecode
from protoswarm.sim.world import World


def distances(pos: np.ndarray) -> np.ndarray:
    diff = pos[:, None, :].astype(np.float32) - pos[None, :, :].astype(np.float32)
    return np.sqrt((diff ** 2).sum(-1))


def dijkstra(dist: np.ndarray, comm_range: float, source: int) -> np.ndarray:
    n = len(dist)
    d = np.full(n, np.inf)
    d[source] = 0.0
    heap = [(0.0, source)]
    while heap:
        du, u = heapq.heappop(heap)
        if du > d[u]:
            continue
        for v in np.nonzero((dist[u] <= comm_range) & (np.arange(n) != u))[0]:
            if du + dist[u, v] < d[v]:
                d[v] = du + dist[u, v]
                heapq.heappush(heap, (d[v], v))
    return d


def line(src: str, n: int) -> protoswarm.Swarm:
    """A lockstep line of n robots 1 m apart, each hearing its two neighbours."""
    return protoswarm.Swarm(protoswarm.compile(src), protoswarm.layouts.line(n), comm_range=1.5)


def entries(swarm: protoswarm.Swarm, capacity: int) -> np.ndarray:
    """(robots, capacity, 1 + value width): each robot's (key value...) per instance."""
    return swarm.outputs.reshape(swarm.n, capacity, -1)


# Fifty robots (ids 0, 20, 40, ...) each start a process in their first round. Process k reaches
# the robots within its own radius (1, 1.5 or 2 m along the neighbour graph), computes the
# distance to its source there, and ends after its own lifetime (1.5 to 3 s): each member keeps
# the process's age (its own clock caught up with its neighbours', as `time` does) and leaves
# once it is past.
ALARMS = """
(spawn 16
  (fun (k)
    (let* ((d (distance-to (= (id) k)))
           (age (rep a 0 (max (+ a (dt)) (max-hood (+ (nbr a) (nbr-lag))))))
           (radius (+ 1 (* 0.5 (mod (/ k 20) 3))))
           (life (+ 1.5 (* 0.5 (mod (/ k 20) 4)))))
      (tup d (mux (and (< d radius) (< age life)) (internal) (external)))))
  (mux (and (= (mod (id) 20) 0) (< (rep t 0 (+ t 1)) 2)) (id) (inf)))
"""


def radius(k: int) -> float:
    return 1 + 0.5 * ((k // 20) % 3)


def life(k: int) -> float:
    return 1.5 + 0.5 * ((k // 20) % 4)


@pytest.fixture(scope="module")
def alarms():
    pos = protoswarm.layouts.random(1000, seed=3, arena=10.0)  # ten robots a square metre
    prog = compile_source(ALARMS)
    swarm = protoswarm.Swarm(prog.to_bytes(), World(layout=pos, comm_range=1.0, sync=True, max_speed=0.0), seed=1)
    dist = distances(swarm.positions)
    keys = list(range(0, 1000, 20))
    truth = {k: dijkstra(dist, 1.0, k) for k in keys}
    trace = swarm.trace(np.arange(1000))
    reached = {k: set() for k in keys}
    last_seen = dict.fromkeys(keys, 0)
    values_ok = True
    for rnd in range(1, 46):
        swarm.run(1)
        e = entries(swarm, 16)
        for k in keys:
            robots, slots = np.nonzero(e[:, :, 0] == k)
            reached[k].update(robots.tolist())
            if robots.size:
                last_seen[k] = rnd
            if rnd == 12:  # every process has settled by now and none has ended yet
                got = e[robots, slots, 1]
                values_ok &= bool(np.allclose(got, truth[k][robots], rtol=1e-5, atol=1e-5))
    return swarm, prog, truth, reached, last_seen, values_ok, trace


def test_every_process_reaches_exactly_its_robots(alarms):
    swarm, _, truth, reached, _, _, _ = alarms
    assert swarm.process_drops == 0
    for k, robots in reached.items():
        want = set(np.nonzero(truth[k] < radius(k))[0].tolist())
        assert robots == want, (k, sorted(robots ^ want)[:8])
    sizes = [len(r) for r in reached.values()]
    assert min(sizes) > 5 and max(sizes) < 200     # regions, neither single robots nor the swarm


def test_each_instance_computes_its_own_process(alarms):
    assert alarms[5]  # each member's value is the graph distance to its own process's source


def test_processes_end_after_their_lifetime_and_leave_nothing(alarms):
    swarm, prog, _, _, last_seen, _, trace = alarms
    for k, last in last_seen.items():
        rounds = life(k) / 0.1
        assert rounds - 2 <= last <= rounds + 3, (k, last, rounds)   # its age crosses the swarm in a few hops
    assert np.all(np.isinf(entries(swarm, 16)[:, :, 0]))
    # the radio: after the last process ended, no packet names a key in a running instance
    (proc,) = Bytecode.from_bytes(prog.to_bytes()).procs
    late = trace.sends & (trace.round > max(last_seen.values()))
    blocks = proc.export + proc.export_stride * np.arange(proc.capacity)
    vals = trace.values[late]
    assert late.sum() > 1000 and np.all(np.isinf(vals[:, blocks])) and np.all(vals[:, blocks + 1] == 0)


LINE_PAIR = """
(spawn {cap}
  (fun (k) (let ((d (distance-to (= (id) (/ (- k 50) 10)))))
             (tup (tup d (sum-hood (nbr (+ (* 100 k) (id))))) (mux (< d 4.5) (internal) (external)))))
  (mux (or (= (id) 0) (= (id) 4)) (+ 50 (* 10 (id))) (inf)))
"""


def test_neighbours_holding_a_key_in_other_places_meet():
    """Robots 0 and 4 of a line start keys 50 and 90. Robot 1 holds 50 first, robot 3 holds 90
    first, robot 2 takes both at once (the least first): the same key sits in different places of
    neighbouring tables, and each instance still folds over exactly its process's neighbours."""
    swarm = line(LINE_PAIR.format(cap=2), 5)
    swarm.run(8)
    e = entries(swarm, 2)
    assert e[1, :, 0].tolist() == [50, 90] and e[3, :, 0].tolist() == [90, 50] and e[2, :, 0].tolist() == [50, 90]
    for i in range(5):
        for key, d, total in e[i]:
            src = (key - 50) / 10
            nbrs = [j for j in (i - 1, i + 1) if 0 <= j < 5]
            assert d == abs(i - src) and total == sum(100 * key + j for j in nbrs), (i, key, d, total)
    assert swarm.process_drops == 0


def test_more_processes_than_room_are_counted_not_mixed():
    """Capacity 1: where the two processes meet, each robot keeps the one it had (or the least
    key) and refuses the other, once a round; every value is still its own process's."""
    swarm = line(LINE_PAIR.format(cap=1), 5)
    swarm.run(10)
    e = entries(swarm, 1)
    assert e[:, 0, 0].tolist() == [50, 50, 50, 90, 90]   # robot 2 takes both at once: the least key
    for i in range(5):
        key, d, _ = e[i, 0]
        assert d == abs(i - (key - 50) / 10)
    # robot 2 refuses 90 in round 3, when both reach it; from round 4 on robots 2 and 3 each
    # refuse the other's process every round
    assert swarm.process_drops == 1 + 2 * (10 - 3)


def test_border_runs_the_process_but_does_not_spread_it():
    src = """(spawn 2 (fun (k) (tup (rep n 0 (+ n 1)) (border))) (mux (= (id) 1) 7 (inf)))"""
    swarm = line(src, 3)
    swarm.run(6)
    e = entries(swarm, 2)
    assert e[1, 0].tolist() == [7, 6] and np.all(np.isinf(e[[0, 2], :, 0]))


def test_a_branch_inside_a_process_folds_over_its_own_branch():
    """Robots 0-2 take the then-branch, 3-4 the else-branch, of one process: robot 2 hears robot 1
    in its branch (1), robot 3 hears robot 4 in its own (10), never the other branch's."""
    src = """(spawn 2 (fun (k) (tup (if (< (id) 3) (sum-hood (nbr 1)) (sum-hood (nbr 10))) (internal)))
                    (mux (= (id) 0) 5 (inf)))"""
    swarm = line(src, 5)
    swarm.run(8)
    e = entries(swarm, 2)
    assert e[:, 0, 0].tolist() == [5] * 5
    assert e[:, 0, 1].tolist() == [1, 2, 1, 10, 10]


def test_an_instance_restarts_when_its_robot_rejoins():
    """A robot that leaves a process and joins it again starts it afresh: its rep counts anew."""
    src = """(spawn 1 (fun (k) (let ((n (rep n 0 (+ n 1))))
                                 (tup n (mux (or (= (id) 0) (< n 3)) (internal) (external)))))
                    (mux (= (id) 0) 1 (inf)))"""
    swarm = line(src, 2)
    seen = []
    for _ in range(9):
        swarm.run(1)
        seen.append(entries(swarm, 1)[1, 0].tolist())
    # robot 1 joins in round 2, counts 1, 2, leaves at 3, joins again in the next round: 1, 2, ...
    assert seen[1:7] == [[1, 1], [1, 2], [np.inf, 0], [1, 1], [1, 2], [np.inf, 0]]


@pytest.mark.parametrize("src,message", [
    ("(spawn 0 (fun (k) (tup 1 1)) 3)", "capacity must be a whole number from 1 to 127"),
    ("(spawn 2.5 (fun (k) (tup 1 1)) 3)", "capacity must be a whole number"),
    ("(spawn 2 (fun (k) 1) 3)", "a process must give (tup value status)"),
    ("(spawn 2 (fun (k) (tup 1 (tup 1 1))) 3)", "a process must give (tup value status)"),
    ("(spawn 2 (fun (k) (tup 1 1)) (tup 1 (tup 2 3)))", "the keys of spawn must be a number or a tuple of numbers"),
    ("(spawn 2 (fun (k) (tup (spawn 2 (fun (j) (tup 1 1)) k) 1)) 3)", "a spawn inside a process is not supported"),
    ("(spawn 2 5 3)", "the process of spawn must be a function"),
    ("(min-hood (spawn 2 (fun (k) (tup 1 1)) (nbr 3)))", "a spawn cannot depend on the neighbours"),
    ("(spawn 1 (fun (k) (tup 1 1)) (tup " + "1 " * 256 + "))", "a spawn starts at most 255 keys a round"),
    ("(spawn 1 (fun (k) (tup (min-hood (nbr (tup " + "(id) " * 254 + "))) 1)) 1)",
     "too large for the VM's process table"),
])
def test_spawn_errors(src, message):
    with pytest.raises(CompileErrors) as e:
        compile_source(src)
    assert message in str(e.value)
