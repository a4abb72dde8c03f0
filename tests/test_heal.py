"""Self-healing: distance-to, gradcast and elect-leader after a source (or the leader) fails,
against the ground truth of the survivors (Dijkstra over their neighbour graph, its connected
components: sim/experiments/truth.py), in lockstep rounds and in the SwarmBot setting (own clocks,
5% loss, 2 cm noise: sim/experiments/setting.py).

The swarm is issue 16's at a third of the size: 300 robots at random, ten per m², a 1 m range,
robots 0 and 1 moved to opposite corners. Each test runs the program, counts the rounds until it
first converges (`first`), fails robot 0 and counts the rounds until the survivors hold their new
truth (`heal`): converged at the first right round after which every round is right. Lockstep:
every robot within 5% (the fixed point is exact) and heal within twice first, as docs/language.md
section 11 promises; the paper's distance-to takes four times as long or more, and
test_the_papers_text_does_not_heal shows the check catches it. The SwarmBot setting: 99% of the
robots within 5% plus 0.05 ranges (the noise); there too the library heals within twice its first
convergence (docs/language.md gives the numbers), and elect-leader replaces its failed leader
within twice its first election; the paper's text misses the bound by far.
"""

from __future__ import annotations

import numpy as np
import pytest

import protoswarm
from protoswarm.sim.experiments import setting
from protoswarm.sim.experiments.truth import components, dijkstra, neighbour_graph

N, DENSITY, R = 300, 10.0, 1.0
FAIL_AT, AFTER = 50, 70            # rounds before robot 0 fails, and after


def layout(seed: int) -> np.ndarray:
    side = (N / DENSITY) ** 0.5
    r = setting.SWARMBOT["radius"]
    pos = protoswarm.layouts.random(N, seed=seed, arena=(0, 0, side, side), margin=r, clearance=2 * r)
    pos[0], pos[1] = (2 * r, 2 * r), (side - 2 * r, side - 2 * r)
    return pos


def world(pos: np.ndarray, lockstep: bool) -> protoswarm.World:
    if lockstep:
        return protoswarm.World(layout=pos, sync=True, comm_range=R, period=0.1, max_speed=0.0)
    return protoswarm.World(layout=pos, **{**setting.SWARMBOT, "comm_range": R, "max_speed": 0.0})


def truths(pos: np.ndarray, alive: np.ndarray, leaders: bool) -> tuple[np.ndarray, np.ndarray]:
    """(distance to the sources, who the sources are) over the live robots: robots 0 and 1, or
    (leaders) the least id of each component."""
    g = neighbour_graph(pos, R, alive)
    if leaders:
        src = alive & (components(g) == np.arange(len(pos)))
    else:
        src = alive & (np.arange(len(pos)) < 2)
    return dijkstra(g, np.flatnonzero(src)).dist.astype(np.float64), src


def settled(marks: list[bool]) -> int | None:
    """The first round (1-based) from which every round is right, or None."""
    if not marks or not marks[-1]:
        return None
    wrong = [i for i, ok in enumerate(marks) if not ok]
    return (wrong[-1] + 1 if wrong else 0) + 1


def run(program: str, seed: int, lockstep: bool, check) -> tuple[int | None, int | None, protoswarm.Swarm]:
    """Rounds to first convergence and to heal after robot 0 fails; check(outputs, alive, truth) -> bool."""
    pos = layout(seed)
    s = protoswarm.Swarm(protoswarm.compile(program), world(pos, lockstep), seed=seed)
    alive = np.ones(N, bool)
    before, marks = [], []
    for r in range(FAIL_AT + AFTER):
        if r == FAIL_AT:
            s.fail(0)
            alive[0] = False
        s.run(1)
        (before if r < FAIL_AT else marks).append(bool(check(s.outputs, alive.copy(), pos)))
    assert s.failed == 0, s.errors()
    return settled(before), settled(marks), s


def distances_right(column: int, leaders: bool, lockstep: bool):
    """A check: the live robots' output column `column` within 5% of the distance to the sources
    (lockstep: all of them; the SwarmBot setting: 99% within 5% plus 0.05 ranges)."""
    cache: dict[bytes, tuple[np.ndarray, np.ndarray]] = {}

    def check(out: np.ndarray, alive: np.ndarray, pos: np.ndarray) -> bool:
        key = alive.tobytes()
        if key not in cache:
            cache[key] = truths(pos, alive, leaders)
        dist, _ = cache[key]
        ok = alive & np.isfinite(dist)
        err = np.abs(out[ok, column].astype(np.float64) - dist[ok])
        if lockstep:
            return bool(np.all(err <= 0.05 * dist[ok]))
        return bool(np.mean(err <= 0.05 * dist[ok] + 0.05 * R) >= 0.99)
    check.truth = lambda pos, alive: cache.setdefault(alive.tobytes(), truths(pos, alive, leaders))
    return check


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_distance_to_heals_within_twice_its_first_convergence_in_lockstep(seed: int) -> None:
    check = distances_right(0, False, True)
    first, heal, s = run("(distance-to (< (id) 2))", seed, True, check)
    assert first is not None and heal is not None
    print(f"\nseed {seed}: first convergence {first} rounds, healed in {heal}")
    assert heal <= 2 * first
    # and the fixed point is the survivors' graph distance, exactly (float32)
    alive = s.alive.astype(bool)
    dist, _ = check.truth(layout(seed), alive)
    np.testing.assert_allclose(s.outputs[alive, 0], dist[alive], rtol=2e-5, atol=1e-5)


def test_the_papers_text_does_not_heal_within_the_bound() -> None:
    """The check above can fail: the paper's distance-to converges as fast the first time, then
    creeps up a neighbour distance at a time."""
    first, heal, _ = run("(paper-distance-to (< (id) 2))", 1, True, distances_right(0, False, True))
    assert first is not None
    assert heal is None or heal > 4 * first


@pytest.mark.parametrize("seed", [1, 2])
def test_distance_to_heals_in_the_swarmbot_setting(seed: int) -> None:
    first, heal, _ = run("(distance-to (< (id) 2))", seed, False, distances_right(0, False, False))
    assert first is not None and heal is not None
    print(f"\nseed {seed}: first convergence {first} rounds, healed in {heal}")
    assert heal <= 2 * first
    pfirst, pheal, _ = run("(paper-distance-to (< (id) 2))", seed, False, distances_right(0, False, False))
    assert pheal is None or pheal > 2 * pfirst


def test_gradcast_heals_with_distance_to() -> None:
    """Every survivor ends with robot 1's value (its only source) and the distance to it."""
    src = "(tup (distance-to (< (id) 2)) (gradcast (< (id) 2) (+ 100 (id))))"
    dist = distances_right(0, False, True)

    def check(out, alive, pos):
        d, _ = dist.truth(pos, alive)
        want = np.where(np.arange(N) == 0, 100.0, 101.0) if alive[0] else None
        reach = alive & np.isfinite(d)
        if want is None:
            return dist(out, alive, pos) and bool(np.all(out[reach, 1] == 101))
        return dist(out, alive, pos) and bool(np.all(np.isin(out[reach, 1], (100, 101))))

    first, heal, s = run(src, 1, True, check)
    assert first is not None and heal is not None and heal <= 2 * first
    alive = s.alive.astype(bool)
    assert np.all(s.outputs[alive, 1] == 101)


def leaders_right(lockstep: bool):
    """elect-leader's flag true exactly at the least id of each component, and distance-to it
    right (column 0)."""
    dist = distances_right(0, True, lockstep)

    def check(out, alive, pos):
        _, leaders = dist.truth(pos, alive)
        return bool(np.array_equal(out[alive, 1] != 0, leaders[alive])) and dist(out, alive, pos)
    return check


def test_elect_leader_replaces_the_failed_leader_in_lockstep() -> None:
    """Robot 0 leads; when it fails robot 1, in the far corner, is the least surviving id: it is
    elected and every distance to it settled within twice the first convergence."""
    first, heal, s = run("(tup (distance-to (elect-leader (id))) (elect-leader (id)))", 1, True, leaders_right(True))
    assert first is not None and heal is not None
    print(f"\nfirst convergence {first} rounds, healed in {heal}")
    assert heal <= 2 * first
    alive = s.alive.astype(bool)
    assert np.flatnonzero(s.outputs[alive, 1]).tolist() == [0]  # robot 1, the first live one


def test_elect_leader_replaces_the_failed_leader_in_the_swarmbot_setting() -> None:
    first, heal, s = run("(tup (distance-to (elect-leader (id))) (elect-leader (id)))", 1, False,
                         leaders_right(False))
    assert first is not None and heal is not None
    print(f"\nfirst convergence {first} rounds, healed in {heal}")
    assert heal <= 2 * first
    alive = s.alive.astype(bool)
    assert np.flatnonzero(s.outputs[:, 1] * alive).tolist() == [1]


def test_with_no_source_left_distance_rises_half_a_range_a_round() -> None:
    """Robot 0 alone is the source; once it fails every survivor's distance rises without bound,
    by 0.5 comm ranges each round once the news has reached it."""
    pos = layout(1)
    s = protoswarm.Swarm(protoswarm.compile("(distance-to (= (id) 0))"), world(pos, True))
    s.run(FAIL_AT)
    before = s.outputs[:, 0].copy()
    assert np.all(np.isfinite(before))
    s.fail(0)
    s.run(AFTER)
    prev = s.outputs[1:, 0].copy()
    s.run(1)
    np.testing.assert_allclose(s.outputs[1:, 0] - prev, 0.5 * R, rtol=1e-4)
    assert np.all(s.outputs[1:, 0] > before[1:] + 0.5 * R * (AFTER - 25))


def test_elect_leader_has_no_false_leaders_under_heavy_noise() -> None:
    """1,000 robots in the SwarmBot setting with 5 cm of noise: once exactly the least id leads, no
    follower takes itself for the leader in the 100 rounds after. Before supported robots carried
    the youngest news of their root and any neighbour could support them, 46% and 30% of such
    rounds had one (seeds 1, 2: docs/language.md section 11)."""
    n = 1000
    side = (n / DENSITY) ** 0.5
    r = setting.SWARMBOT["radius"]
    pos = protoswarm.layouts.random(n, seed=1, arena=(0, 0, side, side), margin=r, clearance=2 * r)
    w = protoswarm.World(layout=pos, **{**setting.SWARMBOT, "comm_range": R, "max_speed": 0.0, "noise": 0.05})
    s = protoswarm.Swarm(protoswarm.compile("(elect-leader (id))"), w, seed=1)
    leaders = components(neighbour_graph(pos, R, np.ones(n, bool))) == np.arange(n)
    for _ in range(60):
        s.run(1)
        if np.array_equal(s.outputs[:, 0] != 0, leaders):
            break
    assert np.array_equal(s.outputs[:, 0] != 0, leaders), "the first election never came right"
    false = []
    for _ in range(100):
        s.run(1)
        false.append(int(((s.outputs[:, 0] != 0) & ~leaders).sum()))
    assert sum(false) == 0, f"false leaders in {sum(f > 0 for f in false)} of 100 rounds"
