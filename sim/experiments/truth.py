"""The ground truth the experiments measure against: computed from positions, never by the library.

The neighbour graph is the one the simulator's radio sees (sim/engine/neighbours.c): positions as float32,
robot j hears robot i where dx*dx + dy*dy <= range*range in float32 (dx = x_j - x_i), robots not
alive left out. It is found through a grid of range-sized cells, numpy throughout, and kept in CSR
form, so nothing here builds an N x N matrix: 100,000 robots take about a second. Over it:
Dijkstra from any set of sources (each robot's distance, owner, predecessor and the hops of its
path along the shortest-path tree) and the next-nearest source's distance, BFS hops, connected
components, the hop diameter; from the positions alone, nearest-neighbour distances and the
distance to lit disks; and from the headings, the polarisation.

tests/test_experiment_truth.py checks all of it against quadratic brute force and the simulator's
own neighbour lists.
"""

from __future__ import annotations

import heapq
from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np


class Graph(NamedTuple):
    """The neighbour graph in CSR form: robot i's neighbours nbr[indptr[i]:indptr[i+1]] (ids
    ascending), at distances w (float64 hypot of the float32 positions) and w32 (the range as a
    robot measures it without noise, sqrtf(dx*dx + dy*dy) in float32, as the simulator's
    nbr-range); robots not alive have no neighbours and are no one's."""
    indptr: np.ndarray
    nbr: np.ndarray
    w: np.ndarray
    w32: np.ndarray
    alive: np.ndarray

    @property
    def n(self) -> int:
        return len(self.indptr) - 1

    def neighbours(self, i: int) -> np.ndarray:
        return self.nbr[self.indptr[i]:self.indptr[i + 1]]

    def degrees(self) -> np.ndarray:
        return np.diff(self.indptr)

    def edges(self) -> tuple[np.ndarray, np.ndarray]:
        """Every directed edge (i, j), in the order of nbr and w: each undirected one twice."""
        return np.repeat(np.arange(self.n), self.degrees()), self.nbr


def _cell_pairs(p: np.ndarray, q: np.ndarray, size: float) -> tuple[np.ndarray, np.ndarray]:
    """Every pair (i, j) with q[j] in one of the 3 x 3 grid cells of side `size` about p[i]'s cell:
    all the pairs within `size` of each other, and some farther. A grid over q, numpy throughout."""
    p64, q64 = np.asarray(p, np.float64), np.asarray(q, np.float64)
    if not len(p64) or not len(q64):
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    cp, cq = np.floor(p64 / size).astype(np.int64), np.floor(q64 / size).astype(np.int64)
    base = np.minimum(cp.min(axis=0), cq.min(axis=0))
    cp, cq = cp - base, cq - base
    top = np.maximum(cp.max(axis=0), cq.max(axis=0))
    cols, rows = int(top[0]) + 2, int(top[1]) + 2   # a spare empty column and row
    key = cq[:, 1] * cols + cq[:, 0]
    order = np.argsort(key, kind="stable")
    start = np.searchsorted(key[order], np.arange(cols * rows + 1))
    ii, jj = [], []
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            cx, cy = cp[:, 0] + dx, cp[:, 1] + dy
            k = np.where((cx >= 0) & (cy >= 0), cy * cols + cx, cols * rows - 1)  # off the grid: the empty cell
            lo, count = start[k], start[k + 1] - start[k]
            i = np.repeat(np.arange(len(p64)), count)
            ii.append(i)
            jj.append(order[np.repeat(lo - (np.cumsum(count) - count), count) + np.arange(len(i))])
    return np.concatenate(ii), np.concatenate(jj)


def neighbour_graph(pos: np.ndarray, comm_range: float, alive: np.ndarray | None = None) -> Graph:
    """Who hears whom among the live robots (all of them when alive is None), as the simulator's
    radio does: float32 positions, squared distance <= range^2 in float32."""
    p = np.asarray(pos, np.float32)
    n = len(p)
    live = np.ones(n, bool) if alive is None else np.asarray(alive, bool).copy()
    ids = np.flatnonzero(live)
    # cells a hair over the range (float32 may accept a pair a rounding error beyond it), and no
    # more than about 2,000 across: every pair within range shares or borders a cell
    extent = float(np.ptp(p[ids].astype(np.float64), axis=0).max()) if len(ids) else 0.0
    i, j = _cell_pairs(p[ids], p[ids], max(float(comm_range) * (1 + 1e-6), extent / 2000, 1e-9))
    i, j = ids[i], ids[j]
    d = p[j] - p[i]
    sq = d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1]
    r = np.float32(comm_range)
    keep = (i != j) & (sq <= r * r)
    i, j, sq = i[keep], j[keep], sq[keep]
    o = np.lexsort((j, i))
    i, j, sq = i[o], j[o], sq[o]
    q = p.astype(np.float64)
    return Graph(np.searchsorted(i, np.arange(n + 1)), j, np.hypot(*(q[j] - q[i]).T), np.sqrt(sq), live)


def _ids(sources: Any) -> np.ndarray:
    """Source robots given as ids or as a boolean mask over the robots: their ids."""
    s = np.asarray(sources)
    return np.flatnonzero(s) if s.dtype == bool else s.astype(np.int64).reshape(-1)


class Paths(NamedTuple):
    """Dijkstra's answer per robot: the distance to the nearest source (inf: unreachable), that
    source (owner; -1: none), the robot's predecessor on its shortest path (-1: a source or
    unreachable) and the hops of that path along the shortest-path tree (-1: unreachable)."""
    dist: np.ndarray
    owner: np.ndarray
    pred: np.ndarray
    hops: np.ndarray


def dijkstra(g: Graph, sources: Any, w: np.ndarray | None = None) -> Paths:
    """Shortest paths from every source at once (ids, or a mask) over edge weights w (g.w by
    default): float64 weights are summed in float64, float32 ones (g.w32) in float32 as the VM adds,
    so the distances are the fixpoint distance-to reaches over a perfect radio. Ties go to the path
    settled first (the least distance, then the least id), relaxing neighbours in id order."""
    w = g.w if w is None else np.asarray(w)
    single = w.dtype == np.float32
    # lists: heapq loops run faster. Float32 sums: a float32 + float32 rounded once to float64 and
    # again to float32 is the float32 sum (53 >= 2 x 24 + 2 bits), so Python floats carry them.
    ip, nb, ww = g.indptr.tolist(), g.nbr.tolist(), w.tolist()
    n = g.n
    inf = float("inf")
    dist, own, pred, hops = [inf] * n, [-1] * n, [-1] * n, [-1] * n
    heap = []
    for s in _ids(sources).tolist():
        dist[s], own[s], hops[s] = 0.0, s, 0
        heap.append((0.0, s))
    heapq.heapify(heap)
    done = [False] * n
    f32 = np.float32
    while heap:
        du, u = heapq.heappop(heap)
        if done[u]:
            continue
        done[u] = True
        ou, hu = own[u], hops[u] + 1
        for k in range(ip[u], ip[u + 1]):
            v = nb[k]
            alt = du + ww[k]
            if single:
                alt = float(f32(alt))
            if alt < dist[v]:
                dist[v], own[v], pred[v], hops[v] = alt, ou, u, hu
                heapq.heappush(heap, (alt, v))
    return Paths(np.array(dist, w.dtype), np.array(own), np.array(pred), np.array(hops))


def second_nearest(g: Graph, sources: Any, owner: np.ndarray) -> np.ndarray:
    """Each robot's distance to the nearest source but its owner (Dijkstra from each source
    alone; inf: no other source reaches it): by how much its nearest source wins, less its own."""
    second = np.full(g.n, np.inf)
    for s in _ids(sources).tolist():
        second = np.where(owner == s, second, np.minimum(second, dijkstra(g, [s]).dist))
    return second


def _neighbours_of(g: Graph, robots: np.ndarray) -> np.ndarray:
    """The neighbours of all of `robots`, concatenated (with repeats)."""
    lo, count = g.indptr[robots], g.indptr[robots + 1] - g.indptr[robots]
    return g.nbr[np.repeat(lo - (np.cumsum(count) - count), count) + np.arange(int(count.sum()))]


def bfs_hops(g: Graph, sources: Any) -> np.ndarray:
    """The fewest hops from a source (ids, or a mask) to each robot (-1: unreachable)."""
    h = np.full(g.n, -1)
    front = np.unique(_ids(sources))
    h[front] = 0
    k = 0
    while len(front):
        k += 1
        reached = np.unique(_neighbours_of(g, front))
        front = reached[h[reached] < 0]
        h[front] = k
    return h


def components(g: Graph) -> np.ndarray:
    """Each live robot's connected component, named by its least id (-1: not alive)."""
    ip, nb = g.indptr.tolist(), g.nbr.tolist()
    comp = [-1] * g.n
    for start in np.flatnonzero(g.alive).tolist():  # ascending: a component is first reached at its least id
        if comp[start] >= 0:
            continue
        comp[start] = start
        stack = [start]
        while stack:
            u = stack.pop()
            for k in range(ip[u], ip[u + 1]):
                v = nb[k]
                if comp[v] < 0:
                    comp[v] = start
                    stack.append(v)
    return np.array(comp, np.int64)


def hop_diameter(g: Graph, sweeps: int = 3) -> int:
    """The largest hop distance in the graph, by repeated double sweeps (BFS from the farthest
    robot of the last BFS) within each component: a lower bound, the all-pairs answer on the graphs
    tests/test_experiment_truth.py checks (BFS from every robot is O(N²))."""
    comp = components(g)
    names, sizes = np.unique(comp[comp >= 0], return_counts=True)
    best = 0
    for c in names[sizes > 1]:   # a lone robot is 0 hops across
        start = int(c)
        for _ in range(sweeps):
            h = bfs_hops(g, [start])
            far = int(np.argmax(h))
            best = max(best, int(h[far]))
            start = far
    return best


def nearest(p: np.ndarray, q: np.ndarray | None = None) -> np.ndarray:
    """Each point of p's distance (float64 hypot) to the nearest point of q, or (q None) to the
    nearest other point of p; inf where there is none. Through a grid of cells about four points
    of q wide; a point that finds none near enough in its 3 x 3 cells to be sure is measured
    against all of q (in blocks: no len(p) x len(q) matrix)."""
    a = np.asarray(p, np.float64)
    b = a if q is None else np.asarray(q, np.float64)
    out = np.full(len(a), np.inf)
    if not len(a) or not len(b):
        return out
    # cells about four of q's points wide were q uniform in its bounding box, and no more than
    # about 1,000 across the points of both
    extent = float(np.ptp(b, axis=0).max())
    size = max(2 * extent / np.sqrt(len(b)), float(np.ptp(np.r_[a, b], axis=0).max()) / 1000, 1e-9)
    i, j = _cell_pairs(a, b, size)
    if q is None:
        i, j = i[i != j], j[i != j]
    np.minimum.at(out, i, np.hypot(*(a[i] - b[j]).T))
    # a point nearer than 0.99 of a cell lies in the 3 x 3 cells about it, however the divisions
    # round: where the nearest found is farther, the rest of q may hold a nearer one
    unsure = np.flatnonzero(~(out <= 0.99 * size))
    for lo in range(0, len(unsure), 1024):
        rows = unsure[lo:lo + 1024]
        d = np.hypot(a[rows, None, 0] - b[None, :, 0], a[rows, None, 1] - b[None, :, 1])
        if q is None:
            d[np.arange(len(rows)), rows] = np.inf
        out[rows] = d.min(axis=1)
    return out


def distance_to_disks(pos: np.ndarray, disks: Sequence[tuple[str, float, float, float]]) -> np.ndarray:
    """Euclidean distance from each robot to the nearest lit disk ("disk", x, y, r) (0 inside one)."""
    if any(kind != "disk" for kind, *_ in disks):
        raise ValueError("distance_to_disks takes lit disks only")
    p = np.asarray(pos, np.float64)
    return np.min([np.maximum(np.hypot(p[:, 0] - x, p[:, 1] - y) - r, 0.0) for _, x, y, r in disks], axis=0)


def polarisation(heading: np.ndarray, alive: np.ndarray | None = None) -> float:
    """How much the robots face one way: the length of the mean of their unit heading vectors
    (float64), 1 when all face alike, near 0 for headings at random (about 1 / sqrt(n)); robots
    not alive left out, nan when none is."""
    h = np.asarray(heading, np.float64)
    if alive is not None:
        h = h[np.asarray(alive) != 0]
    if not h.size:
        return float("nan")
    return float(np.hypot(np.cos(h).mean(), np.sin(h).mean()))
