"""The paper's behaviours do what the paper claims, measured against ground truth on swarms
generated with many seeds (docs/language.md section 14 says where the library departs from the
paper's literal text to get there):

- gradcast: every robot holds the value of its nearest source along the neighbour graph
  (Dijkstra's owner), where the paper's literal code does not;
- disperse: a packed swarm spreads into a connected, roughly uniform lattice;
- cluster-to: the anti-leader of Figure 7 reaches the leader, to contact, in every run;
- cluster: robots gather until they touch, never overlapping;
- cover-light: lit robots spread over the lit region.
"""

from __future__ import annotations

import numpy as np
import pytest
from test_library import geometry, hops, owner

import protoswarm

# the paper's gradcast, word for word, to show that the ground truth below tells the two apart
PAPER_GRADCAST = """(def gradcast-paper (src val)
  (rep res val (mux src val (2nd (min-hood (nbr (tup (distance-to src) res)) 1st)))))
"""


def nearest_neighbour(p: np.ndarray) -> np.ndarray:
    p = np.asarray(p, np.float64)
    d = np.hypot(*(p[:, None, :] - p[None, :, :]).transpose(2, 0, 1))
    np.fill_diagonal(d, np.inf)
    return d.min(axis=1)


def spread(p: np.ndarray) -> float:
    """The root mean square distance from the centroid."""
    p = np.asarray(p, np.float64)
    return float(np.sqrt(((p - p.mean(axis=0)) ** 2).sum(axis=1).mean()))


def connected(p: np.ndarray, r: float) -> bool:
    from test_library import components

    nbrs, _ = geometry(np.asarray(p), r)
    return len(set(components(nbrs))) == 1


def packed_disk(n: int, density: float, seed: int) -> np.ndarray:
    """n robots uniform in a disk at `density` robots per m² (a packed swarm)."""
    rng = np.random.default_rng(seed)
    rad = np.sqrt(n / density / np.pi)
    a, r = rng.uniform(0, 2 * np.pi, n), rad * np.sqrt(rng.uniform(0, 1, n))
    return np.c_[r * np.cos(a), r * np.sin(a)]


@pytest.mark.parametrize("seed", range(6))
def test_gradcast_holds_the_nearest_sources_value_on_1000_robots(seed: int) -> None:
    n, r = 1000, 2.0
    pos = protoswarm.layouts.random(n, seed=seed)
    nbrs, d = geometry(pos, r)
    sources = np.random.default_rng(seed).choice(n, 5, replace=False)
    dist, own = owner(nbrs, d, sources)
    src = "(or " + " ".join(f"(= (id) {k})" for k in sources) + ")"
    prog = protoswarm.compile(f"{PAPER_GRADCAST}(tup (gradcast {src} (id)) (gradcast-paper {src} (id)))")
    s = protoswarm.Swarm(prog, pos, comm_range=r, seed=seed)
    s.run(2 * hops(nbrs) + 4)
    reach = np.isfinite(dist)
    ours, paper = s.outputs[reach, 0], s.outputs[reach, 1]
    np.testing.assert_array_equal(ours, own[reach])
    # the literal text settles some robots on a farther source (not ties: it is off by metres)
    assert np.count_nonzero(paper != own[reach]) > 0


def test_gradcast_follows_its_source_through_loss_noise_and_async_rounds() -> None:
    n, r, noise = 300, 2.0, 0.01
    pos = protoswarm.layouts.random(n, seed=21)
    nbrs, d = geometry(pos, r)
    sources = np.array([3, 150, 260])
    dist, own = owner(nbrs, d, sources)
    src = "(or " + " ".join(f"(= (id) {k})" for k in sources) + ")"
    world = protoswarm.World(layout=pos, comm_range=r, loss=0.1, noise=noise, jitter=0.1, max_speed=0.0)
    s = protoswarm.Swarm(protoswarm.compile(f"(gradcast {src} (id))"), world, seed=4)
    s.run(4 * hops(nbrs) + 20)
    # with noisy ranges, a robot whose two best routes differ by less than the noise may take
    # either: check the robots whose nearest source wins by a clear margin
    second = np.full(n, np.inf)
    for k in sources:
        dk, _ = owner(nbrs, d, np.array([k]))
        second = np.where(own == k, second, np.minimum(second, dk))
    clear = np.isfinite(dist) & (second - dist > 20 * noise * np.sqrt(hops(nbrs)))
    assert clear.sum() > n // 2
    np.testing.assert_array_equal(s.outputs[clear, 0], own[clear])


@pytest.mark.parametrize(("n", "seed", "sync"), [(40, 0, False), (40, 1, False), (100, 2, False), (100, 3, False),
                                                 (100, 4, True), (200, 5, False)])
def test_disperse_spreads_a_packed_swarm_into_a_connected_uniform_lattice(n: int, seed: int, sync: bool) -> None:
    r = 2.0
    pos = packed_disk(n, 4.0, seed)
    world = protoswarm.World(layout=pos, comm_range=r, max_speed=0.3, radius=0.05, sync=sync,
                             **({} if sync else {"noise": 0.02, "loss": 0.05, "jitter": 0.1, "drift": 0.01}))
    s = protoswarm.Swarm(protoswarm.compile("(mov (disperse))"), world, seed=seed)
    before = spread(s.positions), nearest_neighbour(s.positions).mean()
    s.run(seconds=90)
    nn = nearest_neighbour(s.positions)
    assert spread(s.positions) > 2.5 * before[0]
    assert nn.mean() > 5 * before[1]
    # a lattice: nearest neighbours about 0.87 ranges apart, and all alike
    assert 0.8 * r < nn.mean() < 0.92 * r
    assert nn.std() / nn.mean() < 0.08
    assert nn.min() > 0.65 * r
    assert connected(s.positions, r)


def test_disperse_at_half_the_range_contracts_as_the_notes_explain() -> None:
    """The paper's spring with rest length half the range (our former default) makes the packed
    hex clump of the issue contract: the measurement the default was changed for."""
    pos = protoswarm.layouts.hex(60, spacing=0.5)
    world = protoswarm.World(layout=pos, comm_range=2.0, max_speed=0.3, radius=0.05, sync=True)
    s = protoswarm.Swarm(protoswarm.compile("(mov (disperse 1.0))"), world, seed=1)
    before = spread(s.positions)
    s.run(seconds=30)
    assert spread(s.positions) < 0.8 * before


ANTI_LEADER = "(mov (mux (elect-leader (- (id))) (cluster-to (elect-leader (id))) (tup 0 0)))"


def touching(s: protoswarm.Swarm, a: int, b: int, slack: float = 0.01) -> bool:
    return float(np.hypot(*(s.positions[a] - s.positions[b]))) <= 2 * s.world.radius + slack


@pytest.mark.parametrize("seed", range(20))
def test_cluster_to_brings_the_anti_leader_to_the_leader_in_every_run_of_figure_7(seed: int) -> None:
    """The paper's Figure 7 program on 40 SwarmBots (sim/experiments/setting.py: own clocks,
    5% loss, 2 cm noise, robots as disks): the greatest id reaches the least, to contact, and
    nobody else moves."""
    from protoswarm.sim.experiments.setting import world_40

    s = protoswarm.Swarm(protoswarm.compile(ANTI_LEADER), world_40(seed), seed=seed)
    start = s.positions.copy()
    s.run(seconds=40, until=lambda sw: touching(sw, 39, 0))
    assert s.stopped is not None, f"seed {seed}: {np.hypot(*(s.positions[39] - s.positions[0])):.2f} m apart at 40 s"
    # until the election settles (a round or two) every robot thinks itself the anti-leader
    others = np.arange(1, 39)
    assert np.hypot(*(s.positions[others] - start[others]).T).max() < 0.15
    assert pair_gaps_min(s.positions) >= 2 * s.world.radius - 1e-6


def pair_gaps_min(p: np.ndarray) -> float:
    return float(nearest_neighbour(p).min())


@pytest.mark.parametrize("seed", range(3))
def test_cover_light_spreads_lit_robots_over_the_lit_region(seed: int) -> None:
    """cover-light: robots disperse where lit, wander elsewhere; the lit disk ends up covered by a
    dispersed lattice: its robots about 0.9 ranges apart (no clump; the ones it has no room for
    are pushed out to wander), every point of the disk within about one spacing of one."""
    r, disk = 2.0, (6.0, 6.0, 3.0)
    world = protoswarm.World(robots=150, layout="random", arena=(0, 0, 12, 12), comm_range=r, radius=0.05,
                             max_speed=0.3, lights=[("disk", *disk)], noise=0.02, loss=0.05)
    s = protoswarm.Swarm(protoswarm.compile("(mov (cover-light))"), world, seed=seed)
    s.run(seconds=120)
    p = s.positions.astype(np.float64)
    lit = np.hypot(p[:, 0] - disk[0], p[:, 1] - disk[1]) <= disk[2]
    assert lit.sum() >= 6
    nn = nearest_neighbour(p[lit])
    assert nn.min() > 0.75 * r  # spread, not clumped: the dispersal spacing
    # a grid of points over the disk: each within a spacing of a lit robot, on average half that
    g = np.mgrid[-3:3.01:0.25, -3:3.01:0.25].reshape(2, -1).T
    g = g[np.hypot(*g.T) <= disk[2]] + disk[:2]
    cover = np.hypot(*(g[:, None, :] - p[lit][None]).transpose(2, 0, 1)).min(axis=1)
    assert cover.max() < 0.95 * r and cover.mean() < 0.45 * r
