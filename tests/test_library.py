"""The paper's library (compiler/library.proto) against ground truth computed in numpy from the
same geometry: Dijkstra over the neighbour graph, connected components, the int-hood formula
(sum-hood x pi R^2 / (1 + neighbours)), on random layouts of 50-200 robots in lockstep rounds.

Lockstep: round k sees the neighbours' state at the end of round k-1, so distance-to spreads one
hop per round; each test runs past 2 x the hop diameter of its graph (false leaders and stale
estimates must die out too)."""

from __future__ import annotations

import heapq
import math
import re

import numpy as np
import pytest

import protoswarm

PERIOD = 0.1


def geometry(pos: np.ndarray, r: float) -> tuple[list[np.ndarray], np.ndarray]:
    """Each robot's neighbours (ids ascending, itself excluded) and the float64 distance matrix."""
    p = pos.astype(np.float32).astype(np.float64)
    d = np.sqrt(((p[:, None, :] - p[None, :, :]) ** 2).sum(-1))
    nbrs = [np.flatnonzero((d[i] <= r) & (np.arange(len(p)) != i)) for i in range(len(p))]
    return nbrs, d


def dijkstra(nbrs: list[np.ndarray], d: np.ndarray, sources: np.ndarray) -> np.ndarray:
    dist = np.full(len(nbrs), np.inf)
    heap = [(0.0, int(s)) for s in np.flatnonzero(sources)]
    for _, s in heap:
        dist[s] = 0.0
    heapq.heapify(heap)
    while heap:
        du, u = heapq.heappop(heap)
        if du > dist[u]:
            continue
        for v in nbrs[u]:
            alt = du + d[u, v]
            if alt < dist[v]:
                dist[v] = alt
                heapq.heappush(heap, (alt, int(v)))
    return dist


def components(nbrs: list[np.ndarray]) -> np.ndarray:
    comp = np.full(len(nbrs), -1)
    for start in range(len(nbrs)):
        if comp[start] >= 0:
            continue
        stack = [start]
        comp[start] = start  # the lowest id of the component, as ids are visited in order
        while stack:
            u = stack.pop()
            for v in nbrs[u]:
                if comp[v] < 0:
                    comp[v] = start
                    stack.append(int(v))
    return comp


def hops(nbrs: list[np.ndarray]) -> int:
    """The largest hop distance within any component (BFS from every robot; swarms are small)."""
    best = 0
    for s in range(len(nbrs)):
        seen = {s: 0}
        frontier = [s]
        while frontier:
            nxt = []
            for u in frontier:
                for v in nbrs[u]:
                    if int(v) not in seen:
                        seen[int(v)] = seen[u] + 1
                        nxt.append(int(v))
            frontier = nxt
        best = max(best, max(seen.values()))
    return best


def swarm(src: str, pos: np.ndarray, r: float, rounds: int, seed: int = 0, light=None) -> protoswarm.Swarm:
    s = protoswarm.Swarm(protoswarm.compile(src), pos, comm_range=r, seed=seed, period=PERIOD)
    if light is not None:
        s.light[:] = light
    s.run(rounds)
    assert s.failed == 0, s.errors()
    return s


def int_hood(nbrs: list[np.ndarray], r: float, per_nbr) -> np.ndarray:
    """int-hood of per_nbr(i, j) for every robot i: the sum times pi R^2 / (1 + n)."""
    out = []
    for i, js in enumerate(nbrs):
        total = sum((np.asarray(per_nbr(i, int(j)), np.float64) for j in js), np.zeros(2))
        out.append(total * math.pi * r * r / (1 + len(js)))
    return np.array(out)


LAYOUTS = [(50, 1, 2.0), (120, 2, 1.8), (200, 3, 2.0)]


@pytest.mark.parametrize(("n", "seed", "r"), LAYOUTS)
def test_distance_to_is_dijkstra_over_the_neighbour_graph(n: int, seed: int, r: float) -> None:
    pos = protoswarm.layouts.random(n, seed=seed)
    nbrs, d = geometry(pos, r)
    src = np.zeros(n, bool)
    src[[0, n // 2]] = True
    truth = dijkstra(nbrs, d, src)
    s = swarm(f"(distance-to (or (= (id) 0) (= (id) {n // 2})))", pos, r, 2 * hops(nbrs) + 4)
    got = s.outputs[:, 0].astype(np.float64)
    finite = np.isfinite(truth)
    assert np.array_equal(np.isfinite(got), finite)
    np.testing.assert_allclose(got[finite], truth[finite], rtol=2e-5, atol=1e-5)
    # never below the straight-line distance to the nearest source
    euclid = np.minimum(d[0], d[n // 2])
    assert np.all(got[finite] >= euclid[finite] * (1 - 1e-5) - 1e-5)
    assert np.all(got[src] == 0)


def test_distance_to_rises_when_the_source_goes_away() -> None:
    """Folds exclude the robot itself, so distance-to forgets a vanished source (MIT Proto's
    min-hood+ behaviour): after the source stops being one, estimates grow without bound."""
    pos = protoswarm.layouts.random(40, seed=4)
    r = 2.0
    nbrs, d = geometry(pos, r)
    prog = protoswarm.compile("(distance-to (and (= (id) 0) (< (rep t 0 (+ t 1)) 30)))")
    s = protoswarm.Swarm(prog, pos, comm_range=r, period=PERIOD)
    s.run(29)
    before = s.outputs[:, 0].copy()
    s.run(80)
    after = s.outputs[:, 0]
    reach = np.isfinite(dijkstra(nbrs, d, np.arange(40) == 0))
    assert reach.sum() > 30 and np.all(np.isfinite(after))
    assert np.all(after[reach] > before[reach] + 1.0)  # count-to-infinity: slow, but it climbs


@pytest.mark.parametrize(("n", "seed", "r"), [(60, 5, 1.3), (150, 6, 1.2)])
def test_elect_leader_is_the_least_id_of_each_component(n: int, seed: int, r: float) -> None:
    pos = protoswarm.layouts.random(n, seed=seed)
    nbrs, _ = geometry(pos, r)
    comp = components(nbrs)
    assert len(set(comp)) > 1, "the layout should have several components"
    s = swarm("(elect-leader (id))", pos, r, 2 * hops(nbrs) + 4)
    leaders = s.outputs[:, 0] != 0
    assert np.array_equal(leaders, comp == np.arange(n))


def test_elect_leader_of_negated_ids_picks_the_greatest() -> None:
    pos = protoswarm.layouts.random(80, seed=7)
    r = 2.0
    nbrs, _ = geometry(pos, r)
    comp = components(nbrs)
    s = swarm("(elect-leader (- (id)))", pos, r, 2 * hops(nbrs) + 4)
    leaders = np.flatnonzero(s.outputs[:, 0])
    want = [max(np.flatnonzero(comp == c)) for c in sorted(set(comp))]
    assert sorted(leaders) == sorted(want)


def owner(nbrs: list[np.ndarray], d: np.ndarray, sources: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Dijkstra from several sources at once: each robot's distance and its nearest source (the
    one whose shortest path reaches it; on an exact tie, the one settled first)."""
    dist = np.full(len(nbrs), np.inf)
    own = np.full(len(nbrs), -1)
    heap = [(0.0, int(s), int(s)) for s in sources]
    for _, s, _ in heap:
        dist[s], own[s] = 0.0, s
    heapq.heapify(heap)
    while heap:
        du, u, src = heapq.heappop(heap)
        if du > dist[u]:
            continue
        for v in nbrs[u]:
            alt = du + d[u, v]
            if alt < dist[v]:
                dist[v], own[v] = alt, src
                heapq.heappush(heap, (alt, int(v), src))
    return dist, own


@pytest.mark.parametrize(("n", "seed", "r"), [(80, 8, 2.0), (150, 9, 1.8)])
def test_gradcast_carries_the_value_of_the_nearest_source(n: int, seed: int, r: float) -> None:
    pos = protoswarm.layouts.random(n, seed=seed)
    nbrs, d = geometry(pos, r)
    sources = np.array([0, n // 3, 2 * n // 3])
    dist, own = owner(nbrs, d, sources)
    src = " ".join(f"(= (id) {k})" for k in sources)
    s = swarm(f"(gradcast (or {src}) (+ 100 (id)))", pos, r, 2 * hops(nbrs) + 4)
    got = s.outputs[:, 0]
    finite = np.isfinite(dist)
    assert finite.sum() > n // 2
    np.testing.assert_array_equal(got[finite], 100.0 + own[finite])


def test_gradcast_on_a_line_is_exactly_the_nearest_source() -> None:
    pos = np.array([[i * 0.9, 0.0] for i in range(12)])
    s = swarm("(gradcast (or (= (id) 0) (= (id) 11)) (* 10 (id)))", pos, 1.0, 40)
    got = s.outputs[:, 0]
    assert list(got) == [0.0] * 6 + [110.0] * 6


@pytest.mark.parametrize("rad", [1.0, 2.5, 4.0])
def test_dilate_is_the_distance_threshold(rad: float) -> None:
    n, r = 120, 1.8
    pos = protoswarm.layouts.random(n, seed=10)
    nbrs, d = geometry(pos, r)
    dist = dijkstra(nbrs, d, np.arange(n) == 3)
    s = swarm(f"(dilate (= (id) 3) {rad})", pos, r, 2 * hops(nbrs) + 4)
    got = s.outputs[:, 0] != 0
    clear = np.abs(dist - rad) > 1e-3
    assert np.array_equal(got[clear], (dist < rad)[clear])
    assert got.sum() > 1


def test_time_agrees_and_advances_by_the_period() -> None:
    n, r = 100, 2.0
    pos = protoswarm.layouts.random(n, seed=11)
    prog = protoswarm.compile("(time)")
    s = protoswarm.Swarm(prog, pos, comm_range=r, period=PERIOD)
    s.run(10)
    prev = s.outputs[:, 0].copy()
    for k in range(11, 21):
        s.run(1)
        t = s.outputs[:, 0]
        assert np.ptp(t) <= PERIOD + 1e-5  # all clocks agree within one lag
        np.testing.assert_allclose(t - prev, PERIOD, atol=1e-5)
        np.testing.assert_allclose(t, (k - 1) * PERIOD, atol=1e-4)
        prev = t.copy()


def test_time_follows_the_fastest_clock() -> None:
    """Robot 0's clock starts 5 s ahead; with the library's rule (own t + dt, or the neighbours'
    max plus their lag) the whole connected line catches up with it, one hop per round."""
    pos = np.array([[i * 1.0, 0.0] for i in range(6)])
    src = "(rep t (if (= (id) 0) 5 0) (max (+ t (dt)) (max-hood (+ (nbr t) (nbr-lag)))))"
    s = swarm(src, pos, 1.5, 20)
    np.testing.assert_allclose(s.outputs[:, 0], 5 + 19 * PERIOD, atol=1e-4)


def test_brownian_range_mean_and_reproducibility() -> None:
    n = 200
    pos = protoswarm.layouts.random(n, seed=12)
    prog = protoswarm.compile("(tup (brownian) (brownian 2))")

    def draws(seed: int) -> np.ndarray:
        s = protoswarm.Swarm(prog, pos, comm_range=1.0, seed=seed, period=PERIOD)
        out = []
        for _ in range(10):
            s.run(1)
            out.append(s.outputs.copy())
        return np.array(out)  # (rounds, n, 4)

    a = draws(1)
    small, big = a[..., :2], a[..., 2:]
    assert small.min() >= -0.1 and small.max() < 0.1
    assert big.min() >= -2 and big.max() < 2 and big.max() > 1.9
    assert abs(small.mean()) < 0.005
    assert abs(small.var() - 0.01 / 3) < 0.0005  # uniform on [-s, s): variance s^2 / 3
    np.testing.assert_array_equal(a, draws(1))  # the seed decides everything
    assert not np.array_equal(a, draws(2))
    assert len(np.unique(a[0, :, 0])) == n  # robots draw differently
    assert not np.array_equal(a[0], a[1])  # and afresh each round


def test_mov_brownian_sets_the_velocity_goal() -> None:
    pos = protoswarm.layouts.random(30, seed=13)
    s = swarm("(mov (brownian))", pos, 1.0, 3, seed=5)
    np.testing.assert_array_equal(s.velocity, s.outputs)
    assert np.all(np.abs(s.velocity) <= 0.1) and np.any(s.velocity != 0)


VECTOR_FIELDS = ("(tup (cluster) (disperse) (disperse 0.7) (disperse-from (= (id) 0)) (cluster-to (= (id) 0))"
                 " (contour-field (distance-to (= (id) 0)) 1.5) (grad (1st (coord))))")


@pytest.mark.parametrize(("n", "seed", "r"), [(60, 14, 2.0), (150, 15, 1.8)])
def test_vector_fields_match_numpy(n: int, seed: int, r: float) -> None:
    pos = protoswarm.layouts.random(n, seed=seed)
    nbrs, d = geometry(pos, r)
    p = pos.astype(np.float32).astype(np.float64)
    dist = dijkstra(nbrs, d, np.arange(n) == 0)
    s = swarm(VECTOR_FIELDS, pos, r, 2 * hops(nbrs) + 4)
    out = s.outputs.astype(np.float64).reshape(n, 7, 2)

    def vec(i, j):
        return p[j] - p[i]

    def spring(rest):
        return lambda i, j: (1 - rest / d[i, j]) * vec(i, j)

    def grad_of(f):
        return int_hood(nbrs, r, lambda i, j: (f[j] - f[i]) / d[i, j] * vec(i, j))

    g = grad_of(dist)
    contour = 0.5 * (1.5 - dist)[:, None] * g + np.stack([-g[:, 1], g[:, 0]], axis=1)
    # cluster-to: -grad, but straight for the nearest source neighbour where one is in range
    near = np.array([0 in nbrs[i] for i in range(n)])
    to_source = np.array([vec(i, 0) for i in range(n)])
    ct = np.where(near[:, None], to_source, -g)
    ct[0] = 0.0
    truths = [int_hood(nbrs, r, vec), int_hood(nbrs, r, spring(0.9 * r)), int_hood(nbrs, r, spring(0.7)),
              g, ct, contour, grad_of(p[:, 0])]
    # the distance fields are finite only where robot 0 is reachable (with all neighbours)
    ok = np.array([np.isfinite(dist[i]) and np.all(np.isfinite(dist[nbrs[i]])) for i in range(n)])
    names = ["cluster", "disperse", "disperse 0.7", "disperse-from", "cluster-to", "contour-field", "grad x"]
    for k, (name, truth) in enumerate(zip(names, truths)):
        rows = ok if k in (3, 4, 5) else np.ones(n, bool)
        scale = max(1.0, float(np.abs(truth[rows]).max()))
        np.testing.assert_allclose(out[rows, k], truth[rows], rtol=1e-4, atol=1e-4 * scale, err_msg=name)
    assert ok.sum() > n // 2


def test_cover_light_disperses_among_lit_neighbours_and_wanders_elsewhere() -> None:
    n, r = 100, 2.0
    pos = protoswarm.layouts.random(n, seed=16)
    p = pos.astype(np.float32).astype(np.float64)
    light = (p[:, 0] < p[:, 0].mean()).astype(np.float32)  # the left half is lit
    s = swarm("(mov (cover-light))", pos, r, 3, seed=2, light=light)
    nbrs, d = geometry(pos, r)
    lit = light > 0.5
    # inside (if (is-light) (disperse) ...) only lit neighbours take part
    lit_nbrs = [js[lit[js]] for js in nbrs]
    want = int_hood(lit_nbrs, r, lambda i, j: (1 - 0.9 * r / d[i, j]) * (p[j] - p[i]))
    np.testing.assert_allclose(s.velocity[lit], want[lit], rtol=1e-4, atol=1e-4)
    dark = s.velocity[~lit]
    assert np.all(np.abs(dark) <= 0.1) and np.any(dark != 0)
    # and the lit robots' answer is not what all neighbours would give
    everyone = int_hood(nbrs, r, lambda i, j: (1 - 0.9 * r / d[i, j]) * (p[j] - p[i]))
    assert not np.allclose(everyone[lit], want[lit], atol=1e-3)


def test_dilate_of_the_lit_region_paper_figure_2() -> None:
    n, r = 100, 1.5
    pos = protoswarm.layouts.random(n, seed=17)
    p = pos.astype(np.float32).astype(np.float64)
    centre = np.array([3.0, 3.0])
    light = (np.hypot(*(p - centre).T) < 1.5).astype(np.float32)
    nbrs, d = geometry(pos, r)
    dist = dijkstra(nbrs, d, light > 0.5)
    s = swarm("(green (dilate (is-light) 0.5))", pos, r, 2 * hops(nbrs) + 4, light=light)
    got = s.rgb[:, 1] != 0
    clear = np.abs(dist - 0.5) > 1e-3
    assert np.array_equal(got[clear], (dist < 0.5)[clear])
    assert np.array_equal(s.rgb[:, 1], s.outputs[:, 0])


LIBRARY_CALLS = [
    "(distance-to (= (id) 0))", "(paper-distance-to (= (id) 0))", "(heal-gradient (= (id) 0) (tup) (id))",
    "(dilate (= (id) 0) 1)", "(gradcast (= (id) 0) (id))", "(elect-leader (id))", "(2nd (leader-gradient (id)))",
    "(time)", "(brownian)", "(brownian 0.5)", "(cluster)", "(disperse)", "(disperse 1)", "(grad (id))",
    "(disperse-from (= (id) 0))", "(cluster-to (= (id) 0))", "(contour-field (id) 1)", "(is-light)",
    "(cover-light)", "(tup (internal) (border) (external))",
    "(vdot (tup 1 2) (tup 3 4))", "(vlen (tup 1 2))", "(normalize (tup 1 2))",
    "(rotate 1 (tup 1 0))", "(polar-to-rect (tup 1 0))", "(rect-to-polar (tup 1 0))", "(flock)",
    # the building blocks (tests/test_blocks.py)
    "(tree-parent (distance-to (= (id) 0)))", "(tree-parent (distance-to (= (id) 0)) 0)",
    "(sum-hood (from-child (tree-parent (id)) (id) 0 (id) 0))", "(tree-sum (id) 1)", "(tree-min (id) (id))",
    "(tree-max (id) (id))", "(multi-sum (id) 1)", "(collect-sum (= (id) 0) (id))", "(collect-count (= (id) 0))",
    "(collect-min (= (id) 0) (id))", "(collect-max (= (id) 0) (id))", "(collect-multi-sum (= (id) 0) (id))",
    "(collect-multi-count (= (id) 0))", "(broadcast-along (id) (= (id) 0) (id))",
    "(average-along (distance-to (= (id) 0)) (= (id) 0) (id))", "(average (= (id) 0) (id))", "(swarm-average (id))",
    "(swarm-average (id) 2)", "(sparse-choice 1)", "(decay 1 0 (fun (v) (* v 0.5)))", "(timer 1)",
    "(gossip-min (id))", "(gossip-min (id) 2)", "(gossip-max (id))", "(gossip-max (id) 2)",
]


def test_every_library_function_is_tested_for_compiling() -> None:
    from protoswarm.compiler.expand import library

    defs, _ = library()
    called = {name for c in LIBRARY_CALLS for name in re.findall(r"\(([^\s()]+)", c)}  # from-child: in a hood
    assert set(defs) <= called, f"library functions missing here: {set(defs) - called}"


@pytest.mark.parametrize("call", LIBRARY_CALLS)
def test_every_library_function_compiles_and_runs(call: str) -> None:
    s = swarm(call, np.array([[0.0, 0.0], [1.0, 0.0]]), 1.5, 3)
    assert s.outputs.shape[0] == 2
