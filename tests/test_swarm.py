"""The synchronous runner: values against graph algorithms, lockstep timing, views, bad bytecode."""

from __future__ import annotations

import heapq

import numpy as np
import pytest

import protoswarm
from protoswarm.compiler.asm import Ins, Label, assemble
from protoswarm.compiler.bytecode import Bytecode, Debug
from protoswarm.compiler.opcodes import table
from protoswarm.sim import Swarm, layouts


def distance_to_leader(debug: Debug | None = None) -> Bytecode:
    """(distance-to (= (id) 0)) by hand: rep d = inf; mux(id = 0, 0, min-hood(nbr d + nbr-range))."""
    t = table()
    skip = Label("skip", 0)
    items = [Ins("REPFRESH", (0, skip)), Ins("INF"), Ins("PUTREP", (0,)), skip,
             Ins("ID"), Ins("ZERO"), Ins("EQ"), Ins("ZERO"), Ins("GETREP", (0,)), Ins("EXPORT", (0,)),
             Ins("FBEGIN"), Ins("FNBR", (0,)), Ins("FRANGE"), Ins("FBIN", (t.function("ADD").fid,)),
             Ins("FOLD", (t.hood("MIN").kind,)), Ins("MUX"), Ins("SETREP", (0,)), Ins("RET")]
    code, _ = assemble(items)
    return Bytecode(code, nstate=1, nexport=1, out_width=1, max_stack=3, max_fstack=2, debug=debug)


def neighbour_graph(pos: np.ndarray, r: float) -> list[list[tuple[int, np.float32]]]:
    """Neighbours within r, computed in float32 exactly as the C does (dx*dx + dy*dy <= r*r)."""
    p = pos.astype(np.float32)
    dx = p[None, :, 0] - p[:, None, 0]
    dy = p[None, :, 1] - p[:, None, 1]
    d2 = dx * dx + dy * dy
    r32 = np.float32(r)
    adj = (d2 <= r32 * r32) & ~np.eye(len(p), dtype=bool)
    rng = np.sqrt(d2)
    return [[(int(j), rng[i, j]) for j in np.flatnonzero(adj[i])] for i in range(len(p))]


def dijkstra(graph: list[list[tuple[int, np.float32]]], source: int) -> np.ndarray:
    dist = np.full(len(graph), np.inf, dtype=np.float32)
    dist[source] = 0
    heap = [(np.float32(0), source)]
    while heap:
        d, i = heapq.heappop(heap)
        if d > dist[i]:
            continue
        for j, w in graph[i]:
            nd = np.float32(d + w)  # float32 sums, as the VM adds
            if nd < dist[j]:
                dist[j] = nd
                heapq.heappush(heap, (nd, j))
    return dist


def hops(graph: list[list[tuple[int, np.float32]]], source: int) -> int:
    seen, frontier, depth = {source}, [source], 0
    while frontier:
        nxt = [j for i in frontier for j, _ in graph[i] if j not in seen]
        seen.update(nxt)
        frontier = list(dict.fromkeys(nxt))
        depth += 1 if frontier else 0
    return depth


def test_distance_to_equals_dijkstra_on_a_random_layout():
    pos = layouts.random(300, seed=7)
    r = 1.6
    graph = neighbour_graph(pos, r)
    expect = dijkstra(graph, 0)
    assert np.isinf(expect).any() and np.isfinite(expect).sum() > 100  # both cases are exercised
    swarm = Swarm(distance_to_leader(), pos, comm_range=r)
    # the export lags the rep by a round and round k hears round k-1: two rounds per hop
    swarm.run(2 * hops(graph, 0) + 3)
    got = swarm.outputs[:, 0]
    assert (swarm.status == 0).all()
    np.testing.assert_array_equal(np.isinf(got), np.isinf(expect))
    np.testing.assert_allclose(got[np.isfinite(got)], expect[np.isfinite(expect)], rtol=1e-6)
    euclid = np.hypot(*(pos.astype(np.float32) - pos[0].astype(np.float32)).T)
    assert (got[np.isfinite(got)] >= euclid[np.isfinite(got)] * (1 - 1e-6)).all()
    assert got[0] == 0


def test_neighbours_match_brute_force_in_increasing_index_order():
    pos = layouts.random(400, seed=3, arena=12.0)
    r = 1.3
    graph = neighbour_graph(pos, r)
    swarm = Swarm(distance_to_leader(), pos, comm_range=r)
    assert swarm.nbr_capacity == max(len(g) for g in graph)
    for i in range(len(pos)):
        idx, rng = swarm.neighbours(i)
        assert idx.tolist() == [j for j, _ in graph[i]]
        np.testing.assert_array_equal(rng, np.array([w for _, w in graph[i]], np.float32))


def test_capacity_keeps_the_lowest_ids():
    pos = np.zeros((10, 2))  # everyone on one spot: everyone hears everyone
    swarm = Swarm(distance_to_leader(), pos, comm_range=0.5, nbr_capacity=3)
    assert swarm.neighbours(5)[0].tolist() == [0, 1, 2]
    assert swarm.neighbours(0)[0].tolist() == [1, 2, 3]


def test_lockstep_a_chain_moves_one_hop_per_two_rounds():
    pos = np.stack([np.arange(6.0), np.zeros(6)], axis=1)
    swarm = Swarm(distance_to_leader(), pos, comm_range=1.0)
    seen = []
    for _ in range(12):
        swarm.run(1)
        seen.append(swarm.outputs[:, 0].copy())
    # the leader's 0 is exported from round 2 (the export lags the rep by a round); robot k
    # hears robot k-1's news two rounds after it had it: it learns in round 2k+1, never earlier
    for k in range(1, 6):
        assert np.isinf(seen[2 * k - 1][k]) and seen[2 * k][k] == k
    assert swarm.round == 12


def test_grid_layout_gives_manhattan_distances():
    swarm = Swarm(distance_to_leader(), layouts.grid(16, arena=4.0), comm_range=1.01)
    swarm.run(20)
    expect = [c + r for r in range(4) for c in range(4)]
    assert swarm.outputs[:, 0].tolist() == expect


def test_views_and_memory():
    swarm = Swarm(distance_to_leader(), layouts.random(50, seed=1))
    assert swarm.outputs.shape == (50, 1) and swarm.outputs.dtype == np.float32
    assert swarm.rgb.shape == (50, 3) and swarm.velocity.shape == (50, 2)
    assert swarm.positions.shape == (50, 2) and swarm.status.shape == (50,)
    assert swarm.round == 0
    with pytest.raises(ValueError):
        swarm.outputs[0, 0] = 1  # results are read-only views
    vm = swarm.memory_per_robot()
    assert vm >= swarm.program.vm_size() and vm % protoswarm.native.ALIGN == 0
    assert swarm.nbytes > 50 * vm


def test_moving_robots_between_rounds_changes_who_hears_whom():
    pos = np.array([[0.0, 0.0], [5.0, 0.0]])
    swarm = Swarm(distance_to_leader(), pos, comm_range=1.0, nbr_capacity=4)
    swarm.run(4)
    assert np.isinf(swarm.outputs[1, 0])
    swarm.positions[1] = [0.5, 0.0]
    swarm.run(4)
    assert swarm.outputs[1, 0] == np.float32(0.5)


def test_budget_errors_are_reported_per_robot_and_keep_the_output():
    swarm = Swarm(distance_to_leader(), layouts.grid(4, arena=2.0), comm_range=1.5)
    swarm.run(6)
    before = swarm.outputs.copy()
    tight = Swarm(distance_to_leader(), layouts.grid(4, arena=2.0), comm_range=1.5, budget=3)
    tight.run(2)
    assert tight.errors() == {"PS_ERR_BUDGET": 4} and tight.failed == 4
    assert (tight.outputs == 0).all()  # never completed a round
    assert before[0, 0] == 0


def test_probe_by_name_and_id():
    t = table()
    items = [Ins("ID"), Ins("ID"), Ins("ONE"), Ins("VBIN", (t.function("ADD").fid, 1)),
             Ins("PROBE", (0, 2)), Ins("POP", (1,)), Ins("RET")]
    code, _ = assemble(items)
    bc = Bytecode(code, out_width=1, max_stack=3, nprobe=1, debug=Debug(probes=("pair",)))
    swarm = Swarm(bc, layouts.grid(3))
    assert np.isnan(swarm.probe("pair")).all()
    swarm.run(1)
    np.testing.assert_array_equal(swarm.probe("pair"), [[0, 1], [1, 2], [2, 3]])
    np.testing.assert_array_equal(swarm.probe(0), swarm.probe("pair"))
    assert swarm.outputs[:, 0].tolist() == [0, 1, 2]
    with pytest.raises(KeyError):
        swarm.probe("nope")


def test_actuators_and_sensors_cross_the_arrays():
    items = [Ins("LIGHT"), Ins("BUTTON"), Ins("ID"), Ins("RGB"), Ins("COORD"), Ins("MOV"),
             Ins("POP", (2,)), Ins("POP", (1,)), Ins("POP", (1,)), Ins("RET")]
    code, _ = assemble(items)
    bc = Bytecode(code, out_width=1, max_stack=5)
    swarm = Swarm(bc, [[1.5, 2.5], [3.0, 4.0]])
    swarm.light[:] = [0.25, 0.75]
    swarm.button[1] = 1
    swarm.run(1)
    np.testing.assert_array_equal(swarm.rgb, [[0.25, 0, 0], [0.75, 1, 1]])
    np.testing.assert_array_equal(swarm.velocity, [[1.5, 2.5], [3.0, 4.0]])
    assert swarm.outputs[:, 0].tolist() == [0.25, 0.75]


def test_bad_bytecode_raises_a_clean_exception():
    good = distance_to_leader().to_bytes()
    with pytest.raises(protoswarm.BytecodeError) as e:
        Swarm(b"XX" + good[2:], [[0, 0]])
    assert e.value.status_name == "PS_ERR_MAGIC"
    with pytest.raises(protoswarm.LoadError) as e:
        Swarm(good[:10], [[0, 0]])
    assert e.value.status_name == "PS_ERR_TRUNCATED" and e.value.message
    # a jump out of its function: the assembler would refuse it, so patch the bytes
    bc = distance_to_leader()
    code = bytearray(bc.code)
    code[2] = 0xFF  # REPFRESH's target beyond the code
    broken = Bytecode(bytes(code), nstate=1, nexport=1, out_width=1, max_stack=3, max_fstack=2).to_bytes()
    with pytest.raises(protoswarm.LoadError) as e:
        Swarm(broken, [[0, 0]])
    assert e.value.status_name == "PS_ERR_JUMP" and e.value.offset == 0  # REPFRESH is at pc 0
    assert "PS_ERR_JUMP" in str(e.value)


def test_random_bytes_never_crash():
    rng = np.random.default_rng(0)
    good = distance_to_leader().to_bytes()
    for _ in range(300):
        data = bytearray(good)
        for k in rng.integers(8, len(data), size=3):
            data[k] = int(rng.integers(0, 256))
        try:
            Swarm(bytes(data), [[0, 0], [1, 0]]).run(3)  # the hash usually refuses it first
        except protoswarm.BytecodeError:
            pass


def test_bad_arguments():
    bc = distance_to_leader()
    with pytest.raises(ValueError):
        Swarm(bc, np.zeros((0, 2)))
    with pytest.raises(ValueError):
        Swarm(bc, np.zeros((3, 3)))
    with pytest.raises(ValueError):
        Swarm(bc, np.zeros((3, 2)), comm_range=-1)
    with pytest.raises(ValueError):
        Swarm(bc, np.zeros((3, 2)), period=0)
    with pytest.raises(ValueError):
        Swarm(bc, np.zeros((3, 2))).run(-1)
    with pytest.raises(TypeError):
        Swarm("not bytes", np.zeros((3, 2)))


def test_links_are_the_worlds_pairs_in_range_by_float32_distance():
    """Swarm.links: every pair i < j of robots not failed within comm_range now, as the world's
    grid finds them (squared float32 distances, as the robots measure), against brute force."""
    world = protoswarm.World(robots=500, comm_range=1.5, max_speed=0.3)
    s = protoswarm.Swarm(protoswarm.compile("(mov (tup 0.3 0.1))"), world, seed=3)
    s.run(10)  # robots that moved: the grid is rebuilt at the positions now
    s.fail(list(range(0, 500, 7)))
    got = s.links()
    p = np.asarray(s.positions, np.float32)
    d = p[:, None] - p[None]
    d2 = d[..., 0] * d[..., 0] + d[..., 1] * d[..., 1]
    alive = np.asarray(s.alive, bool)
    want = {(i, j) for i, j in zip(*np.nonzero(d2 <= np.float32(1.5) ** 2)) if i < j and alive[i] and alive[j]}
    assert {tuple(x) for x in got.tolist()} == want and len(got) == len(want) > 1000
    assert (np.diff(got[:, 0]) >= 0).all()
