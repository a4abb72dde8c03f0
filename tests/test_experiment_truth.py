"""sim/experiments/truth.py, the ground truth every experiment measures against, checked against
brute force written out plainly here (an N x N float32 distance test, Dijkstra by scanning for the
nearest unsettled robot, Floyd-Warshall hops) on random layouts with failed robots, and its
neighbour graph against the simulator's own neighbour lists (protoswarm.Swarm.neighbours)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import protoswarm
from protoswarm.sim.experiments import fig2, setting, truth

# (robots, seed, range, failed fraction): dense and sparse (several components), all alive or not;
# the first two are gradcast's and scaling's setting (one robot per m², a 2 m range)
CASES = [(300, 3, 2.0, 0.0), (200, 4, 1.3, 0.0), (150, 5, 1.0, 0.2), (120, 6, 0.7, 0.3), (60, 7, 2.5, 0.5),
         (90, 8, 1.6, 0.1)]


def layout(n: int, seed: int, failed: float) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng([seed, 1])
    return protoswarm.layouts.random(n, seed=seed), rng.random(n) >= failed


def brute_graph(pos: np.ndarray, r: float, alive: np.ndarray) -> tuple[list[np.ndarray], np.ndarray, np.ndarray]:
    """Every pair tested as sim/engine/neighbours.c does (float32: dx*dx + dy*dy <= r*r, dx = x_j - x_i):
    each live robot's neighbours (ids ascending), float64 hypot and float32 sqrtf distances."""
    p = np.asarray(pos, np.float32)
    dx = p[None, :, 0] - p[:, None, 0]
    dy = p[None, :, 1] - p[:, None, 1]
    sq = dx * dx + dy * dy
    adj = (sq <= np.float32(r) * np.float32(r)) & ~np.eye(len(p), dtype=bool) & alive[:, None] & alive[None, :]
    q = p.astype(np.float64)
    d64 = np.hypot(q[None, :, 0] - q[:, None, 0], q[None, :, 1] - q[:, None, 1])
    return [np.flatnonzero(row) for row in adj], d64, np.sqrt(sq)


def brute_dijkstra(nbrs: list[np.ndarray], d: np.ndarray, sources: list[int]) -> tuple[np.ndarray, np.ndarray]:
    """O(N²) Dijkstra, no heap: settle the unsettled robot of least distance (the least id on a
    tie), relax its neighbours in id order; sums in d's precision. Distances and owners."""
    n = len(nbrs)
    dist = np.full(n, np.inf, d.dtype)
    own = np.full(n, -1)
    dist[sources], own[sources] = 0, sources
    settled = np.zeros(n, bool)
    while True:
        open_ = np.where(settled | ~np.isfinite(dist), np.inf, dist)
        u = int(np.argmin(open_))
        if not np.isfinite(open_[u]):
            return dist, own
        settled[u] = True
        for v in nbrs[u]:
            alt = dist[u] + d[u, v]
            if alt < dist[v]:
                dist[v], own[v] = alt, own[u]


def brute_hops(nbrs: list[np.ndarray]) -> np.ndarray:
    """All-pairs hop counts by Floyd-Warshall (inf: not connected)."""
    n = len(nbrs)
    h = np.full((n, n), np.inf)
    np.fill_diagonal(h, 0)
    for i, js in enumerate(nbrs):
        h[i, js] = 1
    for k in range(n):
        h = np.minimum(h, h[:, k:k + 1] + h[k:k + 1, :])
    return h


def sources_of(alive: np.ndarray, seed: int, k: int = 4) -> list[int]:
    return sorted(np.random.default_rng([seed, 2]).choice(np.flatnonzero(alive), k, replace=False).tolist())


@pytest.mark.parametrize(("n", "seed", "r", "failed"), CASES)
def test_the_neighbour_graph_is_every_pair_the_radio_hears(n, seed, r, failed):
    pos, alive = layout(n, seed, failed)
    g = truth.neighbour_graph(pos, r, alive)
    nbrs, d64, d32 = brute_graph(pos, r, alive)
    assert g.n == n and np.array_equal(g.alive, alive) and len(g.nbr) == sum(map(len, nbrs))
    for i in range(n):
        js = g.neighbours(i)
        np.testing.assert_array_equal(js, nbrs[i])
        assert np.array_equal(g.w[g.indptr[i]:g.indptr[i + 1]], d64[i, js])
        assert g.w32.dtype == np.float32 and np.array_equal(g.w32[g.indptr[i]:g.indptr[i + 1]], d32[i, js])
    i, j = g.edges()
    assert np.array_equal(np.sort(i * n + j), np.sort(j * n + i))   # symmetric
    np.testing.assert_array_equal(g.degrees(), [len(x) for x in nbrs])


@pytest.mark.parametrize(("n", "seed", "r", "failed"), CASES)
def test_dijkstra_distance_owner_and_tree(n, seed, r, failed):
    pos, alive = layout(n, seed, failed)
    g = truth.neighbour_graph(pos, r, alive)
    nbrs, d64, d32 = brute_graph(pos, r, alive)
    srcs = sources_of(alive, seed)
    p = truth.dijkstra(g, srcs)
    want, want_own = brute_dijkstra(nbrs, d64, srcs)
    assert np.array_equal(p.dist, want) and np.array_equal(p.owner, want_own)
    # the owner is a nearest source (Dijkstra from each source alone), and the tree is consistent
    alone = np.array([truth.dijkstra(g, [s]).dist for s in srcs])
    reach = np.isfinite(p.dist)
    assert np.array_equal(p.dist, alone.min(axis=0))
    assert np.array_equal(alone[[srcs.index(o) for o in p.owner[reach]], np.flatnonzero(reach)], p.dist[reach])
    for v in np.flatnonzero(reach):
        u = p.pred[v]
        if v in srcs:
            assert u == -1 and p.hops[v] == 0 and p.owner[v] == v
        else:
            assert p.dist[v] == p.dist[u] + d64[u, v] and p.hops[v] == p.hops[u] + 1 and p.owner[v] == p.owner[u]
    assert (p.owner[~reach] == -1).all() and (p.hops[~reach] == -1).all() and (p.pred[~reach] == -1).all()
    # a mask of sources is the same as their ids
    mask = np.zeros(n, bool)
    mask[srcs] = True
    assert all(np.array_equal(a, b) for a, b in zip(truth.dijkstra(g, mask), p))
    # float32 ranges summed in float32, bit for bit the brute force's float32 arithmetic
    p32 = truth.dijkstra(g, srcs, w=g.w32)
    want32, want_own32 = brute_dijkstra(nbrs, d32, srcs)
    assert p32.dist.dtype == np.float32 and np.array_equal(p32.dist.view(np.uint32), want32.view(np.uint32))
    assert np.array_equal(p32.owner, want_own32)
    # the next source: the nearest of the others
    second = truth.second_nearest(g, srcs, p.owner)
    others = np.where(np.array(srcs)[:, None] == p.owner[None, :], np.inf, alone)
    assert np.array_equal(second, others.min(axis=0))


@pytest.mark.parametrize(("n", "seed", "r", "failed"), CASES)
def test_bfs_hops_components_and_hop_diameter(n, seed, r, failed):
    pos, alive = layout(n, seed, failed)
    g = truth.neighbour_graph(pos, r, alive)
    nbrs, _, _ = brute_graph(pos, r, alive)
    h = brute_hops(nbrs)
    srcs = sources_of(alive, seed)
    want = h[srcs].min(axis=0)
    np.testing.assert_array_equal(truth.bfs_hops(g, srcs), np.where(np.isfinite(want), want, -1))
    comp = truth.components(g)
    least = np.argmax(np.isfinite(h), axis=1)   # the least id each robot reaches (itself at the most)
    np.testing.assert_array_equal(comp, np.where(alive, least, -1))
    assert truth.hop_diameter(g) == int(h[np.isfinite(h)].max())
    if r <= 1.0:
        assert len(np.unique(comp[comp >= 0])) > 1   # the sparse cases do test several components


def test_the_graph_is_the_simulators():
    for n, seed, r, _ in CASES:
        pos, _ = layout(n, seed, 0.0)
        g = truth.neighbour_graph(pos, r)
        s = protoswarm.Swarm(protoswarm.compile("(distance-to (= (id) 0))"), pos, comm_range=r)
        for i in range(n):
            ids, ranges = s.neighbours(i)
            np.testing.assert_array_equal(ids, g.neighbours(i))
            assert np.array_equal(ranges, g.w32[g.indptr[i]:g.indptr[i + 1]])   # its nbr-range, bit for bit


@pytest.mark.parametrize("pair", [
    # float32 hears these (squared distance <= 1 in float32) though float64 puts them beyond 1 m ...
    [[2.589536666870117, 1.6243836879730225], [2.2822418212890625, 2.575998067855835]],
    # ... and not these, though float64 puts them within it
    [[2.4567415714263916, 0.42900893092155457], [2.288883686065674, -0.5568022727966309]]])
def test_the_graph_follows_float32_at_the_edge_of_range(pair):
    pos = np.array(pair)
    hears32 = bool((lambda d: d[0] * d[0] + d[1] * d[1])(np.float32(pos[1]) - np.float32(pos[0])) <= 1)
    assert hears32 != bool(np.hypot(*(pos[1] - pos[0])) <= 1.0)
    g = truth.neighbour_graph(pos, 1.0)
    s = protoswarm.Swarm(protoswarm.compile("(id)"), pos, comm_range=1.0)
    assert g.neighbours(0).tolist() == ([1] if hears32 else []) == s.neighbours(0)[0].tolist()


def test_the_truth_is_dijkstra_over_the_radio_graph_among_lit_disks():
    # fig2's setting: 300 robots among lit robots, every fifth failed
    pos = setting.scattered(300, 3, fig2.square(300))
    lit = np.hypot(*(pos - pos.mean(axis=0)).T) < 1.5
    alive = np.ones(300, bool)
    alive[::5] = False
    nbrs, d64, _ = brute_graph(pos, 1.0, alive)
    want, _ = brute_dijkstra(nbrs, d64, np.flatnonzero(lit & alive).tolist())
    assert np.array_equal(truth.dijkstra(truth.neighbour_graph(pos, 1.0, alive), lit & alive).dist, want)


@pytest.mark.parametrize("seed", range(4))
def test_nearest_and_distance_to_disks(seed):
    rng = np.random.default_rng(seed)
    n = 400
    # a uniform patch and a far cluster: some points find their nearest in the grid, some need all
    pos = np.r_[rng.uniform(0, 20, (n - 40, 2)), rng.normal(60, 0.3, (40, 2))]
    d = np.hypot(pos[:, None, 0] - pos[None, :, 0], pos[:, None, 1] - pos[None, :, 1])
    np.fill_diagonal(d, np.inf)
    assert np.array_equal(truth.nearest(pos), d.min(axis=1))
    q = pos[rng.random(n) < 0.1]
    dq = np.hypot(pos[:, None, 0] - q[None, :, 0], pos[:, None, 1] - q[None, :, 1])
    assert np.array_equal(truth.nearest(pos, q), dq.min(axis=1))
    disks = [("disk", *rng.uniform(0, 20, 2), float(rng.uniform(0.5, 3))) for _ in range(3)]
    want = np.min([np.maximum(np.hypot(pos[:, 0] - x, pos[:, 1] - y) - r, 0) for _, x, y, r in disks], axis=0)
    np.testing.assert_array_equal(truth.distance_to_disks(pos, disks), want)
    assert (truth.distance_to_disks(pos, disks)[np.hypot(pos[:, 0] - disks[0][1], pos[:, 1] - disks[0][2])
                                                 < disks[0][3]] == 0).all()


def test_degenerate_layouts():
    assert truth.nearest(np.zeros((3, 2))).tolist() == [0, 0, 0]      # robots on top of each other
    assert np.isinf(truth.nearest(np.ones((1, 2)))).all()              # alone: no nearest
    assert np.isinf(truth.nearest(np.ones((2, 2)), np.zeros((0, 2)))).all()
    far = truth.nearest(np.array([[0.0, 0.0], [1e4, 0.0]]), np.array([[3.0, 4.0]]))   # a grid over one point
    assert far.tolist() == [5.0, math.hypot(1e4 - 3, 4)]
    g = truth.neighbour_graph(np.zeros((4, 2)), 1.0, np.zeros(4, bool))   # nobody alive
    assert len(g.nbr) == 0 and truth.components(g).tolist() == [-1] * 4 and truth.hop_diameter(g) == 0
    p = truth.dijkstra(truth.neighbour_graph(np.array([[0.0, 0.0], [5.0, 0.0]]), 1.0), [0])
    assert p.dist.tolist() == [0.0, math.inf] and p.owner.tolist() == [0, -1] and p.hops.tolist() == [0, -1]
