"""The building blocks of compiler/library.proto (collection, broadcast, sparse choice, time decay,
gossip, averaging) against ground truth computed in numpy from the positions: the unit-disk graph's
connected components, Dijkstra distances, and each component's true count, sum, min, max and mean.

Two settings: lockstep rounds over a perfect radio (World(sync=True)), where every answer is
exact; and the SwarmBot setting of the paper's experiments (sim/experiments/setting.py: 13 cm
robots, a 1 m range, own clocks with jitter and drift, 5% loss, 2 cm noise), where the errors are
measured over many rounds and bounded (docs/language.md, section 15, gives the numbers). Then
again after robots fail. Sources are the lit robots (`(> (light) 0.5)`, set per robot).
"""

from __future__ import annotations

import numpy as np
import pytest
from test_library import components, dijkstra, geometry, hops

import protoswarm
from protoswarm.sim.experiments.setting import SWARMBOT, scattered

R = SWARMBOT["comm_range"]
SRC = "(> (light) 0.5)"
V = "(mod (* (id) 37) 101)"  # a value per robot, integers 0..100: sums are exact in float32
# One connected swarm of 200 SwarmBots, 4 a square metre (12 hops across), and a sparse one of
# 150 at 1.3 a square metre in many components (sizes 1 to 60).
DENSE = scattered(200, 1, arena=(0, 0, 7, 7))
SPARSE = scattered(150, 5, arena=(0, 0, 11, 11))


def lockstep(pos: np.ndarray) -> protoswarm.World:
    return protoswarm.World(layout=pos, comm_range=R, period=SWARMBOT["period"], sync=True)


def swarmbot(pos: np.ndarray, **kw) -> protoswarm.World:
    return protoswarm.World(layout=pos, **{**SWARMBOT, **kw})


def run(src: str, world: protoswarm.World, rounds: int, sources=(), seed: int = 1) -> protoswarm.Swarm:
    s = protoswarm.Swarm(protoswarm.compile(src), world, seed=seed)
    s.light[:] = 0
    s.light[list(sources)] = 1
    s.run(rounds)
    assert s.failed == 0, s.errors()
    return s


def values(n: int) -> np.ndarray:
    return np.mod(np.arange(n) * 37, 101).astype(np.float64)


class Truth:
    """The graph of `pos` (alive robots only), its components and, for the least id of each
    component as its source, each component's aggregates."""

    def __init__(self, pos: np.ndarray, alive: np.ndarray | None = None):
        n = len(pos)
        self.alive = np.ones(n, bool) if alive is None else alive
        nbrs, self.d = geometry(pos, R)
        self.nbrs = [js[self.alive[js]] if self.alive[i] else js[:0] for i, js in enumerate(nbrs)]
        self.comp = components(self.nbrs)
        self.sources = np.flatnonzero((self.comp == np.arange(n)) & self.alive)
        self.dist = dijkstra(self.nbrs, self.d, np.isin(np.arange(n), self.sources))
        self.hops = hops(self.nbrs)
        v = values(n)
        members = [(self.comp == c) & self.alive for c in self.sources]
        self.count = np.array([m.sum() for m in members], np.float64)
        self.sum = np.array([v[m].sum() for m in members])
        self.min = np.array([v[m].min() for m in members])
        self.max = np.array([v[m].max() for m in members])
        self.mean = self.sum / self.count

    def per_robot(self, per_source: np.ndarray) -> np.ndarray:
        """A per-component value at each robot of the component (nan at failed robots)."""
        out = np.full(len(self.comp), np.nan)
        for c, x in zip(self.sources, per_source):
            out[(self.comp == c) & self.alive] = x
        return out


def subtree(parent: np.ndarray, v: np.ndarray, op=np.add) -> np.ndarray:
    """Each robot's aggregate over its subtree of the tree `parent` (-1: a root), checking that
    the tree has no cycle."""
    n = len(parent)
    depth = np.zeros(n, int)
    for i in range(n):
        j, k = i, 0
        while parent[j] >= 0:
            j, k = int(parent[j]), k + 1
            assert k <= n, f"a cycle through robot {i}"
        depth[i] = k
    acc = v.astype(np.float64).copy()
    for i in np.argsort(-depth, kind="stable"):   # children before their parents
        if parent[i] >= 0:
            acc[int(parent[i])] = op(acc[int(parent[i])], acc[i])
    return acc


def best_parents(t: Truth) -> tuple[np.ndarray, np.ndarray]:
    """Each robot's shortest-path parent (least dist + range, then least id; -1 at sources and
    unreachable robots) and the gap from its via to the next-best neighbour's."""
    n = len(t.comp)
    parent, gap = np.full(n, -1), np.full(n, np.inf)
    for i in range(n):
        js = t.nbrs[i]
        if t.dist[i] == 0 or not np.isfinite(t.dist[i]) or not len(js):
            continue
        via = t.dist[js] + t.d[i, js]
        order = np.lexsort((js, via))
        parent[i] = js[order[0]]
        gap[i] = via[order[1]] - via[order[0]] if len(js) > 1 else np.inf
    return parent, gap


# ---- collection: lockstep, exact ---------------------------------------------------------------

def test_tree_parent_is_the_neighbour_distance_to_comes_through() -> None:
    t = Truth(SPARSE)
    assert len(t.sources) > 10 and t.count.max() > 30
    prog = f"(let ((d (distance-to {SRC}))) (tup (tree-parent d 0) (tree-parent d)))"
    s = run(prog, lockstep(SPARSE), 3 * t.hops + 10, t.sources)
    exact, kept = s.outputs[:, 0].astype(int), s.outputs[:, 1].astype(int)
    want, gap = best_parents(t)
    clear = gap > 1e-4  # float32 against float64: a near tie may go either way
    assert clear.sum() > 100
    np.testing.assert_array_equal(exact[clear], want[clear])
    assert np.all(exact[want < 0] == -1)            # the sources and lone robots have none
    # the default keeps a parent within slack (0.25 of the range) of the best, nearer the source
    has = kept >= 0
    np.testing.assert_array_equal(has, want >= 0)
    i, p = np.flatnonzero(has), kept[has]
    assert np.all(t.dist[p] < t.dist[i])
    assert np.all(t.dist[p] + t.d[i, p] <= t.dist[i] + 0.25 * R + 1e-4)


def test_collect_count_sum_min_max_are_exact_in_lockstep() -> None:
    t = Truth(SPARSE)
    prog = f"""(let ((d (distance-to {SRC})))
      (tup (collect-count {SRC}) (collect-sum {SRC} {V}) (collect-min {SRC} {V}) (collect-max {SRC} {V})
           (tree-parent d)))"""
    s = run(prog, lockstep(SPARSE), 3 * t.hops + 10, t.sources)
    out = s.outputs.astype(np.float64)
    for k, want in enumerate((t.count, t.sum, t.min, t.max)):
        np.testing.assert_array_equal(out[t.sources, k], want)
    # every robot holds its subtree's aggregate, on the tree it reports, a spanning forest rooted
    # at the sources
    parent = out[:, 4].astype(int)
    v = values(len(parent))
    for k, (x, op) in enumerate(((np.ones_like(v), np.add), (v, np.add), (v, np.minimum), (v, np.maximum))):
        np.testing.assert_array_equal(out[:, k], subtree(parent, x, op))
    roots = np.flatnonzero(parent < 0)
    np.testing.assert_array_equal(roots, t.sources)
    # ... and a different tree would show: the shortest-path tree with ties to the greatest id
    other, _ = best_parents(t)
    other[parent < 0] = -1
    moved = np.flatnonzero((other != parent) & (other >= 0))
    assert moved.size, "the layout should give the trees a choice"
    other[moved[0]] = next(int(j) for j in t.nbrs[moved[0]] if j != parent[moved[0]] and t.dist[j] < t.dist[moved[0]])
    assert not np.array_equal(subtree(other, np.ones_like(v)), out[:, 0])


def test_a_tree_whose_source_has_a_parent_counts_wrong() -> None:
    """The issue's hand-built tree: the source takes a parent like everyone (no -1), the source
    and its nearest neighbour name each other, and the count at the source runs away. The check
    the library passes catches it."""
    t = Truth(DENSE)
    naive = f"""(let* ((d (distance-to {SRC})) (p (2nd (min-hood (tup (+ (nbr d) (nbr-range)) (nbr (id)))))))
      (rep c 1 (+ 1 (sum-hood (mux (= (nbr p) (id)) (nbr c) 0)))))"""
    s = run(naive, lockstep(DENSE), 3 * t.hops + 10, t.sources)
    assert s.outputs[t.sources[0], 0] > 10 * t.count[0]
    s = run(f"(collect-count {SRC})", lockstep(DENSE), 3 * t.hops + 10, t.sources)
    assert s.outputs[t.sources[0], 0] == t.count[0] == 200


def test_multi_path_collection_is_exact_at_the_source_in_lockstep() -> None:
    t = Truth(SPARSE)
    prog = f"(tup (collect-multi-count {SRC}) (collect-multi-sum {SRC} {V}))"
    s = run(prog, lockstep(SPARSE), 3 * t.hops + 10, t.sources)
    out = s.outputs.astype(np.float64)
    np.testing.assert_allclose(out[t.sources, 0], t.count, rtol=1e-5)
    np.testing.assert_allclose(out[t.sources, 1], t.sum, rtol=1e-5)
    # nothing stays behind: robots that are not sources hold less than their whole component
    others = ~np.isin(np.arange(len(out)), t.sources)
    assert np.all(out[others, 0] < t.per_robot(t.count)[others])


# ---- collection: the SwarmBot setting -----------------------------------------------------------

def relative_errors(src: str, world: protoswarm.World, t: Truth, want: np.ndarray, rounds: int = 200,
                    after: int = 100) -> np.ndarray:
    """|source's value - want| / want at every source, every round of `rounds` after `after`."""
    s = run(src, world, after, t.sources)
    errs = []
    for _ in range(rounds):
        s.run(1)
        errs.append(np.abs(s.outputs[t.sources, 0] - want) / want)
    assert s.failed == 0, s.errors()
    return np.array(errs)


# measured with these layouts and seeds (docs/language.md, section 15): single path mean 0.73%,
# 95th percentile 3.5%; multi-path 2.0% and 5.0%; the tree without slack 22% and 54%.
def test_collect_count_in_the_swarmbot_setting() -> None:
    t = Truth(DENSE)
    e = relative_errors(f"(collect-count {SRC})", swarmbot(DENSE), t, t.count)
    print(f"\ncollect-count, SwarmBot setting: mean {e.mean():.4f}, p95 {np.quantile(e, 0.95):.4f}, max {e.max():.4f}")
    assert e.mean() < 0.02 and np.quantile(e, 0.95) < 0.08
    e = relative_errors(f"(collect-sum {SRC} {V})", swarmbot(DENSE), t, t.sum)
    assert e.mean() < 0.02 and np.quantile(e, 0.95) < 0.08
    # without the slack the tree flickers with the noise, and the count with it
    flicker = f"""(def tree-sum-0 (d) (let ((p (tree-parent d 0)))
      (1st (rep (tup acc mine) (tup 1 (inf)) (tup (+ 1 (sum-hood (from-child p d mine acc 0))) d)))))
      (tree-sum-0 (distance-to {SRC}))"""
    e = relative_errors(flicker, swarmbot(DENSE), t, t.count)
    assert e.mean() > 0.1


def test_collect_multi_count_in_the_swarmbot_setting() -> None:
    t = Truth(DENSE)
    e = relative_errors(f"(collect-multi-count {SRC})", swarmbot(DENSE), t, t.count)
    print(f"\ncollect-multi-count, SwarmBot setting: mean {e.mean():.4f}, p95 {np.quantile(e, 0.95):.4f}")
    assert e.mean() < 0.04 and np.quantile(e, 0.95) < 0.12


# ---- collection after failures ------------------------------------------------------------------

FAIL = np.sort(np.random.default_rng(11).choice(np.arange(1, 200), size=40, replace=False))  # 20%, not 0


@pytest.mark.parametrize("setting", ["lockstep", "swarmbot"])
def test_collect_count_after_a_fifth_of_the_robots_fail(setting: str) -> None:
    before = Truth(DENSE)
    assert list(before.sources) == [0]
    world = lockstep(DENSE) if setting == "lockstep" else swarmbot(DENSE)
    s = run(f"(tup (collect-count {SRC}) (collect-multi-count {SRC}))", world, 60, [0])
    if setting == "lockstep":
        assert s.outputs[0, 0] == s.outputs[0, 1] == 200
    s.fail(FAIL)
    after = Truth(DENSE, np.asarray(s.alive, bool))
    assert after.count[0] == 160  # the survivors stay connected
    # distance-to climbs to the survivors' distances (a hop a round, a dead robot's neighbours
    # forgetting it after the timeout), and the collection follows
    s.run(150)
    errs = []
    for _ in range(100):
        s.run(1)
        errs.append(np.abs(s.outputs[0] - after.count[0]) / after.count[0])
    errs = np.array(errs)
    print(f"\n{setting}, after 20% fail: single mean {errs[:, 0].mean():.4f}, multi {errs[:, 1].mean():.4f}")
    if setting == "lockstep":
        assert np.all(errs == 0)
    else:
        assert errs[:, 0].mean() < 0.03 and errs[:, 1].mean() < 0.05


# ---- broadcast along a gradient ---------------------------------------------------------------

def along(t: Truth, d: np.ndarray, src: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """What broadcast-along gives over the potential d the robots hold: a source its own v, any
    other robot the v at the end of its chain of neighbours with the least d + range (its own v
    where that is inf); and whether every step of the chain is clear of a near tie."""
    n = len(d)
    nxt, clear = np.full(n, -1), np.ones(n, bool)
    for i in range(n):
        js = t.nbrs[i]
        if src[i] or not len(js) or not np.isfinite((d[js] + t.d[i, js]).min()):
            continue
        via = d[js] + t.d[i, js]
        order = np.argsort(via, kind="stable")   # ties: the first in the table, the least id
        nxt[i] = js[order[0]]
        clear[i] = len(js) == 1 or via[order[1]] - via[order[0]] > 1e-4
    out, ok = v.copy(), clear.copy()
    for i in range(n):
        j, k = i, 0
        while nxt[j] >= 0:
            j, k = int(nxt[j]), k + 1
            ok[i] &= clear[j]
            assert k <= n, f"a cycle through robot {i}"
        out[i] = v[j]
    return out, ok


@pytest.mark.parametrize("potential", ["(distance-to src)", "(rep h (inf) (mux src 0 (+ 1 (min-hood (nbr h)))))"])
def test_broadcast_along_gives_each_robot_the_value_its_gradient_leads_to(potential: str) -> None:
    """Exact in lockstep, for the distance and for a hop count: several sources in some
    components, none in others (whose robots keep their own value)."""
    t = Truth(SPARSE)
    n = len(SPARSE)
    lit = np.flatnonzero(np.arange(n) % 9 == 4)
    src = np.isin(np.arange(n), lit)
    per_comp = np.bincount(t.comp[lit], minlength=n)
    assert per_comp.max() >= 3 and np.sum((per_comp == 0) & (np.bincount(t.comp, minlength=n) > 1)) >= 3
    prog = f"(let* ((src {SRC}) (d {potential})) (tup d (broadcast-along d src {V})))"
    s = run(prog, lockstep(SPARSE), 3 * t.hops + 10, lit)
    d, got = s.outputs[:, 0].astype(np.float64), s.outputs[:, 1].astype(np.float64)
    v = values(n)
    want, ok = along(t, d, src, v)
    assert ok.sum() > 0.9 * n
    np.testing.assert_array_equal(got[ok], want[ok])
    # it can fail: most reached robots hold another robot's value, the unreached their own
    reached = np.isfinite(d) & ~src
    assert np.sum(want[ok & reached] != v[ok & reached]) > 50
    assert np.sum(~np.isfinite(d)) > 10 and np.all(got[~np.isfinite(d)] == v[~np.isfinite(d)])
    if potential == "(distance-to src)":   # the nearest source's value, where it is nearest clearly
        dist = np.array([dijkstra(t.nbrs, t.d, np.arange(n) == k) for k in lit])
        first, second = np.sort(dist, axis=0)[:2]
        with np.errstate(invalid="ignore"):   # inf - inf where no source reaches
            sure = np.isfinite(first) & (second - first > 1e-3)
        np.testing.assert_array_equal(got[sure], v[lit[np.argmin(dist, axis=0)]][sure])


# ---- averaging ----------------------------------------------------------------------------------

AVERAGES = {"average": f"(average {SRC} {V})", "swarm-average": f"(swarm-average {V})"}


def test_average_is_each_components_mean_in_lockstep() -> None:
    t = Truth(SPARSE)
    s = run(f"(tup (average {SRC} {V}) (swarm-average {V}))", lockstep(SPARSE), 6 * t.hops + 20, t.sources)
    want = t.per_robot(t.mean)
    np.testing.assert_allclose(s.outputs[:, 0], want, rtol=1e-5)
    np.testing.assert_allclose(s.outputs[:, 1], want, rtol=1e-5)


# measured with these layouts and seeds (docs/language.md, section 15): mean |error| 0.074 and
# 0.104, 95th percentile 0.25 and 0.42 (values 0..100)
@pytest.mark.parametrize("block", AVERAGES)
def test_average_in_the_swarmbot_setting(block: str) -> None:
    t = Truth(DENSE)
    s = run(AVERAGES[block], swarmbot(DENSE), 100, t.sources)
    errs = []
    for _ in range(100):
        s.run(1)
        errs.append(np.abs(s.outputs[:, 0] - t.mean[0]))
    errs = np.array(errs)
    print(f"\n{block}, SwarmBot setting: mean |error| {errs.mean():.3f} (values 0..100, mean {t.mean[0]:.2f}),"
          f" p95 {np.quantile(errs, 0.95):.3f}")
    assert errs.mean() < 0.005 * t.mean[0] and np.quantile(errs, 0.95) < 0.02 * t.mean[0]


# a fifth of the robots, those with the greatest values (not robot 0): the mean falls by a fifth
HIGH = np.sort(np.argsort(-values(200)[1:], kind="stable")[:40] + 1)


@pytest.mark.parametrize("setting", ["lockstep", "swarmbot"])
@pytest.mark.parametrize("block", AVERAGES)
def test_average_is_the_survivors_mean_after_a_fifth_of_the_robots_fail(block: str, setting: str) -> None:
    """average keeps its source; swarm-average loses its leader, robot 0, too, and elects anew."""
    before = Truth(DENSE)
    world = lockstep(DENSE) if setting == "lockstep" else swarmbot(DENSE)
    s = run(AVERAGES[block], world, 6 * before.hops + 20, [0])
    if setting == "lockstep":
        np.testing.assert_allclose(s.outputs[:, 0], before.mean[0], rtol=1e-5)
    s.fail(HIGH if block == "average" else np.append(HIGH[1:], 0))
    after = Truth(DENSE, np.asarray(s.alive, bool))
    assert len(after.sources) == 1 and after.count[0] == 160   # the survivors stay connected
    assert before.mean[0] - after.mean[0] > 9                  # the old mean cannot pass for the new
    s.run(150)
    errs = []
    for _ in range(100):
        s.run(1)
        errs.append(np.abs(s.outputs[after.alive, 0] - after.mean[0]))
    errs = np.array(errs)
    print(f"\n{block}, {setting}, after a fifth fail: mean |error| {errs.mean():.4f} (mean {after.mean[0]:.2f}),"
          f" p95 {np.quantile(errs, 0.95):.4f}")
    if setting == "lockstep":
        assert np.all(errs <= 1e-5 * after.mean[0])
    elif block == "average":
        assert errs.mean() < 0.005 * after.mean[0] and np.quantile(errs, 0.95) < 0.02 * after.mean[0]
    else:  # the tree is rooted at robot 1 now, farther into the thinner swarm (seeds 1-5: p95 up to 3.1%)
        assert errs.mean() < 0.01 * after.mean[0] and np.quantile(errs, 0.95) < 0.04 * after.mean[0]


# ---- sparse choice ------------------------------------------------------------------------------

SPARSE_R = 2.0
WIDE = scattered(300, 1, arena=(0, 0, 9, 9))
# float32 sums of ranges against float64 Dijkstra: the only slack the lockstep checks allow
F32 = 1e-4
# measured on these layouts (docs/language.md, section 15): the first election settles within 34
# lockstep rounds, the survivors of every leader's failure within 48
SETTLE, REELECT = 40, 60
# ScaFi's S, the library's sparse-choice before: leaders only r/2 apart (1.52 m of 2 on WIDE)
SCAFI_S = """(def scafi-s (r)
  (= (id) (rep lead (id)
            (let ((d (distance-to (= lead (id)))) (h (* 0.5 r)))
              (mux (> d r) (id)
                (mux (>= d h) (inf)
                  (min (mux (= lead (id)) (id) (inf))
                       (min-hood (mux (< (+ (nbr d) (nbr-range)) h) (nbr lead) (inf))))))))))"""


def sparse_ok(t: Truth, leaders: np.ndarray) -> tuple[float, float]:
    """The farthest robot from a leader and the closest two leaders, along the graph (alive robots
    only): inf when some component has no leader, inf when no two leaders share a component."""
    lead = leaders & t.alive
    far = dijkstra(t.nbrs, t.d, lead)[t.alive].max()
    idx = np.flatnonzero(lead)
    close = min((dijkstra(t.nbrs, t.d, np.arange(len(lead)) == a)[idx[idx > a]].min(initial=np.inf)
                 for a in idx), default=np.inf)
    return float(far), float(close)


def leaders(s: protoswarm.Swarm) -> np.ndarray:
    return (s.outputs[:, 0] != 0) & np.asarray(s.alive, bool)


def settled(s: protoswarm.Swarm, t: Truth, rounds: int) -> np.ndarray:
    """Run `rounds`, check the leaders meet the contract exactly (up to float32) and stay put
    20 more rounds; the leaders."""
    s.run(rounds)
    lead = leaders(s)
    far, close = sparse_ok(t, lead)
    print(f"  {lead.sum()} leaders, farthest robot {far:.3f} m, closest leaders {close:.3f} m")
    assert far <= SPARSE_R + F32 and close >= SPARSE_R - F32
    s.run(20)
    np.testing.assert_array_equal(leaders(s), lead)
    return lead


@pytest.mark.parametrize("layout", ["wide", "components"])
def test_sparse_choice_leaders_r_apart_cover_and_reelect_in_lockstep(layout: str) -> None:
    pos = WIDE if layout == "wide" else SPARSE
    t = Truth(pos)
    s = run(f"(sparse-choice {SPARSE_R})", lockstep(pos), 0)
    lead = settled(s, t, SETTLE)
    # the checks can fail: every robot a leader, none, one
    assert sparse_ok(t, np.ones(len(lead), bool))[1] < SPARSE_R
    assert sparse_ok(t, np.zeros(len(lead), bool))[0] == np.inf
    assert sparse_ok(t, np.arange(len(lead)) == 0)[0] > SPARSE_R
    # every leader fails: the survivors elect anew, with the same guarantees
    s.fail(np.flatnonzero(lead))
    after = Truth(pos, np.asarray(s.alive, bool))
    settled(s, after, REELECT)


def test_scafis_s_block_leaves_leaders_nearer_than_r() -> None:
    """What the check above adds: ScaFi's S (r/2 apart) fails it on the same swarm."""
    t = Truth(WIDE)
    s = run(SCAFI_S + f"\n(scafi-s {SPARSE_R})", lockstep(WIDE), SETTLE + 20)
    far, close = sparse_ok(t, leaders(s))
    print(f"\nScaFi's S: farthest robot {far:.3f} m, closest leaders {close:.3f} m")
    assert far <= SPARSE_R + F32 and SPARSE_R / 2 <= close < SPARSE_R


# measured (docs/language.md, section 15) on three layouts and three radio seeds, every 4th round
# of rounds 60-260 and 100-160 after every leader fails: the farthest robot at most 2.066 m from a
# leader, the closest leaders at least 1.996 m apart, at most 26 changes of leader in 200 rounds
# (this layout and seed: 1.982 m, 2.066 m, none)
def test_sparse_choice_in_the_swarmbot_setting() -> None:
    t = Truth(WIDE)
    s = run(f"(sparse-choice {SPARSE_R})", swarmbot(WIDE), 60)
    fars, closes, changes, prev = [], [], 0, leaders(s)
    for k in range(200):
        s.run(1)
        lead = leaders(s)
        changes += int((lead != prev).sum())
        prev = lead
        if k % 4 == 0:
            far, close = sparse_ok(t, lead)
            fars.append(far)
            closes.append(close)
    print(f"\nSwarmBot setting: {lead.sum()} leaders, farthest robot at most {max(fars):.3f} m, closest "
          f"leaders at least {min(closes):.3f} m, {changes} changes in 200 rounds")
    assert max(fars) <= 1.05 * SPARSE_R and min(closes) >= 0.95 * SPARSE_R and changes <= 30
    s.fail(np.flatnonzero(lead))
    after = Truth(WIDE, np.asarray(s.alive, bool))
    s.run(100)
    fars, closes = [], []
    for _ in range(15):
        s.run(4)
        far, close = sparse_ok(after, leaders(s))
        fars.append(far)
        closes.append(close)
    print(f"  after every leader failed: farthest robot at most {max(fars):.3f} m, closest leaders at "
          f"least {min(closes):.3f} m")
    assert max(fars) <= 1.05 * SPARSE_R and min(closes) >= 0.95 * SPARSE_R


# ---- gossip -------------------------------------------------------------------------------------

def test_gossip_is_each_components_min_and_max() -> None:
    t = Truth(SPARSE)
    s = run(f"(tup (gossip-min {V}) (gossip-max {V}))", lockstep(SPARSE), t.hops + 2)
    np.testing.assert_array_equal(s.outputs[:, 0], t.per_robot(t.min))
    np.testing.assert_array_equal(s.outputs[:, 1], t.per_robot(t.max))


@pytest.mark.parametrize("setting", ["lockstep", "swarmbot"])
def test_gossip_forgets_a_failed_robots_value_after_the_timeout(setting: str) -> None:
    timeout = 2.0
    t = Truth(DENSE)
    world = lockstep(DENSE) if setting == "lockstep" else swarmbot(DENSE)
    s = run(f"(tup (gossip-min {V} {timeout}) (gossip-max {V} {timeout}))", world, 40)
    np.testing.assert_array_equal(s.outputs[:, 0], t.min[0])
    np.testing.assert_array_equal(s.outputs[:, 1], t.max[0])
    v = values(len(DENSE))
    holders = np.flatnonzero((v == t.min[0]) | (v == t.max[0]))
    s.fail(holders)
    after = Truth(DENSE, np.asarray(s.alive, bool))
    assert after.min[0] > t.min[0] and after.max[0] < t.max[0] and len(after.sources) == 1
    s.run(round(0.5 * timeout / 0.1))   # before the timeout the old values stand
    alive = after.alive
    assert np.all(s.outputs[alive, 0] == t.min[0]) and np.all(s.outputs[alive, 1] == t.max[0])
    s.run(round(timeout / 0.1) + 2 * t.hops)
    np.testing.assert_array_equal(s.outputs[alive, 0], after.min[0])
    np.testing.assert_array_equal(s.outputs[alive, 1], after.max[0])


# ---- time decay ---------------------------------------------------------------------------------

def test_timer_counts_down_each_robots_own_clock() -> None:
    """On own clocks (jitter, drift) the timer is t minus the robot's elapsed time, never below 0."""
    prog = "(tup (timer 1.5) (rep s 0 (+ s (dt))))"
    s = run(prog, swarmbot(DENSE[:50]), 1)
    seen_zero = False
    for _ in range(25):
        s.run(1)
        left, elapsed = s.outputs[:, 0].astype(np.float64), s.outputs[:, 1].astype(np.float64)
        np.testing.assert_allclose(left, np.maximum(0.0, 1.5 - elapsed), atol=1e-5)
        seen_zero |= bool(np.any(left == 0))
    assert seen_zero and np.all(s.outputs[:, 0] == 0)
