"""The library under faults: with 30% packet loss, with noisy relative positions, and with 20% of
the robots failing mid-run, distance-to, elect-leader and gradcast still converge to the ground
truth (Dijkstra over the neighbour graph of the survivors, their connected components, the
nearest source's value), on asynchronous robots (own clocks, random phases, jitter).

Each test watches the swarm every round and reports how fast it converged: the first round
from which every check until the end passes (`pytest -s` prints it). A round here is one round
period of simulated time.
"""

from __future__ import annotations

import numpy as np
from test_library import components, dijkstra, geometry, hops

import protoswarm

N, R, SEED, PERIOD = 60, 2.0, 3, 0.1
SOURCES = (0, 30)  # two sources for distance-to and gradcast, so gradcast has a nearest one
DISTANCE = f"(distance-to (or (= (id) {SOURCES[0]}) (= (id) {SOURCES[1]})))"
GRADCAST = f"(gradcast (or (= (id) {SOURCES[0]}) (= (id) {SOURCES[1]})) (id))"
# elect-leader's flag, and the least id each robot has heard of: the key of the self-healing
# gradient elect-leader is built on (compiler/library.proto), which the flag alone does not show
# (the flag is right as soon as any smaller id is heard, the key only once the least id has reached
# everyone). leader_ok checks that the two agree. News older than LEADER_TIMEOUT seconds is never
# taken: steady-state news is at most HOPS messages old (well under a second here).
LEADER_TIMEOUT = 1.5
LEADER = f"(tup (elect-leader (id) {LEADER_TIMEOUT}) (1st (heal-gradient #t (id) (tup) {LEADER_TIMEOUT} 2)))"

POS = protoswarm.layouts.random(N, seed=SEED)
NBRS, D = geometry(POS, R)
HOPS = hops(NBRS)  # the hop diameter of the graph


def world(**kw) -> protoswarm.World:
    base = {"layout": POS, "comm_range": R, "period": PERIOD, "jitter": 0.1, "sync": False}
    return protoswarm.World(**{**base, **kw})


def survivors_graph(alive: np.ndarray) -> tuple[list[np.ndarray], np.ndarray]:
    nbrs = [js[alive[js]] if alive[i] else js[:0] for i, js in enumerate(NBRS)]
    return nbrs, D


def watch(src: str, w: protoswarm.World, seconds: float, check) -> tuple[protoswarm.Swarm, list[tuple[int, bool]]]:
    """Run for `seconds`, calling check(swarm) -> bool every round period; the (round, ok) history."""
    s = protoswarm.Swarm(protoswarm.compile(src), w, seed=SEED)
    history: list[tuple[int, bool]] = []
    rounds = round(seconds / PERIOD)  # with rounds=, every counts rounds (with seconds=, seconds)
    s.run(rounds=rounds, every=1, callback=lambda sw: history.append((sw.round, bool(check(sw)))))
    assert s.failed == 0, s.errors()
    return s, history


def settled(history: list[tuple[int, bool]], after: int = 0) -> int | None:
    """The first round (> after) from which every check passed until the end, or None."""
    first = None
    for rnd, ok in history:
        if rnd <= after:
            continue
        if ok and first is None:
            first = rnd
        elif not ok:
            first = None
    return first


def report(what: str, rounds: int | None, bound: int, start: int = 0) -> None:
    took = None if rounds is None else rounds - start
    print(f"\n{what}: converged after {took} rounds (hop diameter {HOPS}, allowed {bound})")
    assert took is not None and took <= bound, f"{what}: did not converge within {bound} rounds"


# ground truth -------------------------------------------------------------------------------

def truth_distance(alive: np.ndarray) -> np.ndarray:
    nbrs, d = survivors_graph(alive)
    src = np.zeros(N, bool)
    src[list(SOURCES)] = True
    return dijkstra(nbrs, d, src & alive)


def truth_nearest(alive: np.ndarray) -> np.ndarray:
    """Each survivor's nearest source's id along the graph (what gradcast approximates)."""
    nbrs, d = survivors_graph(alive)
    per = np.stack([dijkstra(nbrs, d, (np.arange(N) == s) & alive) for s in SOURCES])
    return np.array(SOURCES)[np.argmin(per, axis=0)]


def truth_gradcast(alive: np.ndarray, tol: np.ndarray | float = 1e-4) -> list[set[int]]:
    """The values gradcast may hold at each survivor: its nearest source's id along the graph.
    gradcast keys on each neighbour's distance plus its range, the minimum distance-to takes, so
    the value flows along shortest paths; where two neighbours give minima within the tolerance
    (1e-4: float32 against float64; with noise, each robot's noise tolerance) either may be the
    one taken, and so may its value."""
    nbrs, d = survivors_graph(alive)
    dist = truth_distance(alive)
    tol = np.broadcast_to(np.asarray(tol, np.float64), (N,))
    allowed: list[set[int]] = [set() for _ in range(N)]
    for i in np.argsort(dist):  # parents are nearer the sources than their children
        if not (alive[i] and np.isfinite(dist[i])):
            continue
        if i in SOURCES:
            allowed[i] = {int(i)}
            continue
        js = nbrs[i]
        via = dist[js] + d[i, js]
        for j in js[via <= via.min() + tol[i] + tol[js]]:
            allowed[i] |= allowed[j]
    return allowed


def gradcast_ok(out: np.ndarray, allowed: list[set[int]]) -> bool:
    return all(not a or (np.isfinite(v) and int(v) in a) for v, a in zip(out, allowed))


def _gradcast_vs_nearest(allowed: list[set[int]], alive: np.ndarray) -> str:
    nearest = truth_nearest(alive)
    ambiguous = sum(len(a) > 1 for a in allowed)
    off = sum(len(a) == 1 and nearest[i] not in a for i, a in enumerate(allowed))
    assert off == 0, f"{off} robots whose shortest path leads to another source than the nearest"
    return f"{ambiguous} robots near a tie between sources"


def truth_leader(alive: np.ndarray) -> np.ndarray:
    """The least id of each survivor's component (its leader)."""
    return components(survivors_graph(alive)[0]).astype(np.float64)


def leader_ok(out: np.ndarray, leader: np.ndarray, alive: np.ndarray) -> bool:
    got = out[alive]
    assert np.array_equal(got[:, 0], got[:, 1] == np.arange(N)[alive])  # the flag is minid = id
    return bool(np.array_equal(got[:, 1], leader[alive]))


# no faults: the baseline the others compare with -------------------------------------------------

def test_baseline_without_faults():
    alive = np.ones(N, bool)
    dist, leader, allowed = truth_distance(alive), truth_leader(alive), truth_gradcast(alive)
    checks = {
        "distance-to": (DISTANCE, lambda s: np.allclose(s.outputs[:, 0], dist, rtol=2e-5, atol=1e-5)),
        "elect-leader": (LEADER, lambda s: leader_ok(s.outputs, leader, alive)),
        "gradcast": (GRADCAST, lambda s: gradcast_ok(s.outputs[:, 0], allowed)),
    }
    for name, (src, ok) in checks.items():
        for mode, w in (("lockstep", world(sync=True)), ("asynchronous", world())):
            _, hist = watch(src, w, 3 * HOPS * PERIOD + 2, ok)
            # lockstep: one hop per round; asynchronous robots may pass a value on several hops
            # in one period (when their phases are in order), or wait up to a period per hop
            report(f"{name}, no faults, {mode}", settled(hist), 2 * HOPS + 4)


# loss -----------------------------------------------------------------------------------------

LOSS = 0.3
# With 30% loss a neighbour stays heard only if one of its messages in the last `timeout`
# arrived: with a timeout of 8 periods it drops out with probability 0.3^8 = 7e-5 per round,
# so the neighbour graph is the geometric one and the answers are exact (up to float32).
LOSS_TIMEOUT = 8 * PERIOD
# Convergence: one hop per round without loss; a hop is delayed by a lost message with
# probability 0.3 per round (a geometric wait, mean 0.43 extra rounds), plus the phase offset
# of asynchronous robots (up to one period per hop). 4 x the hop diameter bounds it.
LOSS_BOUND = 4 * HOPS + 10


def test_distance_to_with_loss():
    alive = np.ones(N, bool)
    truth = truth_distance(alive)

    def ok(s):
        return np.allclose(s.outputs[:, 0], truth, rtol=2e-5, atol=1e-5)

    _, hist = watch(DISTANCE, world(loss=LOSS, timeout=LOSS_TIMEOUT), 3 * LOSS_BOUND * PERIOD, ok)
    report("distance-to, 30% loss", settled(hist), LOSS_BOUND)


def test_elect_leader_with_loss():
    alive = np.ones(N, bool)
    truth = truth_leader(alive)
    _, hist = watch(LEADER, world(loss=LOSS, timeout=LOSS_TIMEOUT), 3 * LOSS_BOUND * PERIOD,
                    lambda s: leader_ok(s.outputs, truth, alive))
    report("elect-leader, 30% loss", settled(hist), LOSS_BOUND)


def test_gradcast_with_loss():
    alive = np.ones(N, bool)
    allowed = truth_gradcast(alive)
    _, hist = watch(GRADCAST, world(loss=LOSS, timeout=LOSS_TIMEOUT), 3 * LOSS_BOUND * PERIOD,
                    lambda s: gradcast_ok(s.outputs[:, 0], allowed))
    report("gradcast, 30% loss", settled(hist), LOSS_BOUND)
    print(f"  {_gradcast_vs_nearest(allowed, alive)}")


def test_loss_with_the_default_timeout():
    """With the default timeout (three periods) a neighbour drops out with probability
    0.3^3 = 2.7% per round, and a robot whose best neighbour is out takes its second best (or,
    with one or two neighbours, none: inf) until it is heard again. So distance-to never goes
    below the truth (loss only removes edges), and is exact for most robots most of the time,
    but not for all robots at once: it does not settle, it flickers."""
    truth = truth_distance(np.ones(N, bool))
    exact, below = [], []

    def ok(s):
        got = s.outputs[:, 0].astype(np.float64)
        exact.append(np.mean(np.isclose(got, truth, rtol=2e-5, atol=1e-5)))
        below.append(np.all(got >= truth * (1 - 2e-5) - 1e-5))
        return True

    watch(DISTANCE, world(loss=LOSS), 3 * LOSS_BOUND * PERIOD, ok)
    late = exact[len(exact) // 2:]
    print(f"\ndistance-to, 30% loss, timeout 3 periods: {100 * np.mean(late):.1f}% of robots exact per "
          f"round in the second half (least {100 * np.min(late):.0f}%)")
    assert all(below[len(below) // 2:])
    assert np.mean(late) > 0.85


# noise ------------------------------------------------------------------------------------------

NOISE = 0.02  # metres per axis, like the SwarmBots' infra-red localisation
# A measured range is |v + e| with e ~ N(0, NOISE²) per axis: its error is about the radial part
# of e, N(0, NOISE²), and below 4 NOISE with probability 0.99994. distance-to sums ranges along a
# path, drawn afresh each round, and takes the least sum: the estimate lies within 4 NOISE per hop
# of some path's true length, and the path it follows has at most a couple of hops more than the
# fewest. So robot i is within 4 NOISE x (hops_i + 2) of Dijkstra, hops_i its hop count.
NOISE_BOUND = 4 * HOPS + 10


def _hop_counts(sources: np.ndarray) -> np.ndarray:
    unit = np.where(np.isfinite(D), 1.0, np.inf)
    return dijkstra(NBRS, unit, sources)


def test_distance_to_with_noise():
    truth = truth_distance(np.ones(N, bool))
    src = np.isin(np.arange(N), SOURCES)
    tol = 4 * NOISE * (_hop_counts(src) + 2)
    worst = []

    def ok(s):
        err = np.abs(s.outputs[:, 0].astype(np.float64) - truth)
        worst.append(float(np.sort(err / tol)[-2]))
        # one robot may stray for a round: robots 9 and 26 stand 1.8 cm apart, less than the
        # noise, so 26's range to its parent 9 now and then grows by more than the tolerance of
        # support (0.9 of that range): 26 finds no news younger than its own and rises for a round
        return np.sum(err > tol) <= 1

    _, hist = watch(DISTANCE, world(noise=NOISE), 3 * NOISE_BOUND * PERIOD, ok)
    report("distance-to, noise 2 cm", settled(hist), NOISE_BOUND)
    print(f"  second largest error at the end: {worst[-1]:.2f} of the tolerance")


def test_elect_leader_with_noise():
    # elect-leader compares ids only: noise cannot change it (it only shows noise reaches no
    # further than positions)
    alive = np.ones(N, bool)
    truth = truth_leader(alive)
    _, hist = watch(LEADER, world(noise=NOISE), 3 * NOISE_BOUND * PERIOD,
                    lambda s: leader_ok(s.outputs, truth, alive))
    report("elect-leader, noise 2 cm", settled(hist), NOISE_BOUND)


def test_gradcast_with_noise():
    alive = np.ones(N, bool)
    src = np.isin(np.arange(N), SOURCES)
    # a neighbour whose distance-to is within the noise tolerance of the least may be the one taken
    allowed = truth_gradcast(alive, 4 * NOISE * (_hop_counts(src) + 2))
    assert sum(len(a) == 1 for a in allowed) > N // 2  # the check still pins most robots down
    _, hist = watch(GRADCAST, world(noise=NOISE), 3 * NOISE_BOUND * PERIOD,
                    lambda s: gradcast_ok(s.outputs[:, 0], allowed))
    report("gradcast, noise 2 cm", settled(hist), NOISE_BOUND)
    print(f"  {_gradcast_vs_nearest(allowed, alive)}")


# failures ---------------------------------------------------------------------------------------

FAIL_AT = 4.0  # seconds: well after the first convergence (HOPS rounds)
FAIL_ROUND = round(FAIL_AT / PERIOD)
# After the failure, neighbours notice a dead robot after the timeout (3 periods); distance-to
# then recomputes from its neighbours each round and climbs to the survivors' Dijkstra one hop
# per round (an estimate that went through a dead robot is replaced within the hop count of the
# detour). 4 x the hop diameter + the timeout bounds it.
FAIL_BOUND = 4 * HOPS + 10


def _failing(exclude: tuple[int, ...]) -> list[int]:
    """20% of the robots, chosen with a fixed seed, sparing `exclude`."""
    rng = np.random.default_rng(11)
    pool = np.setdiff1d(np.arange(N), exclude)
    return sorted(int(i) for i in rng.choice(pool, size=N // 5, replace=False))


def _fail_world(ids: list[int]) -> protoswarm.World:
    return world(events=[(FAIL_AT, "fail", ids)])


def test_distance_to_after_failures():
    ids = _failing(SOURCES)  # the sources survive: a dead source's region has no true distance
    alive = ~np.isin(np.arange(N), ids)
    truth = truth_distance(alive)
    reach = alive & np.isfinite(truth)
    print(f"\n  {len(ids)} robots fail at {FAIL_AT} s; {int((alive & ~reach).sum())} survivors cut off")

    def ok(s):
        if s.round <= FAIL_ROUND:
            return False
        got = s.outputs[:, 0].astype(np.float64)
        return np.allclose(got[reach], truth[reach], rtol=2e-5, atol=1e-5)

    s, hist = watch(DISTANCE, _fail_world(ids), FAIL_AT + 3 * FAIL_BOUND * PERIOD, ok)
    assert np.array_equal(np.asarray(s.alive, bool), alive)
    report("distance-to, 20% fail", settled(hist, FAIL_ROUND), FAIL_BOUND, FAIL_ROUND)


def test_gradcast_after_failures():
    ids = _failing(SOURCES)
    alive = ~np.isin(np.arange(N), ids)
    allowed = truth_gradcast(alive)  # survivors cut off from every source are not checked

    def ok(s):
        return s.round > FAIL_ROUND and gradcast_ok(s.outputs[:, 0], allowed)

    _, hist = watch(GRADCAST, _fail_world(ids), FAIL_AT + 3 * FAIL_BOUND * PERIOD, ok)
    report("gradcast, 20% fail", settled(hist, FAIL_ROUND), FAIL_BOUND, FAIL_ROUND)
    print(f"  {_gradcast_vs_nearest(allowed, alive)}")


def test_elect_leader_after_failures_of_followers():
    leaders = tuple(int(c) for c in set(components(NBRS)))
    ids = _failing(leaders)
    alive = ~np.isin(np.arange(N), ids)
    truth = truth_leader(alive)
    # The survivors' main component keeps its leader, and elect-leader must not be disturbed by
    # the failures; survivors cut off from it elect their own once the old news is too old.
    def ok(s):
        return s.round > FAIL_ROUND and leader_ok(s.outputs, truth, alive)

    _, hist = watch(LEADER, _fail_world(ids), FAIL_AT + 3 * FAIL_BOUND * PERIOD, ok)
    report("elect-leader, 20% fail (followers)", settled(hist, FAIL_ROUND), FAIL_BOUND, FAIL_ROUND)


def test_elect_leader_replaces_a_failed_leader():
    ids = _failing(())
    ids = sorted(set(ids) | {0})  # the leader among them
    alive = ~np.isin(np.arange(N), ids)
    truth = truth_leader(alive)

    def ok(s):
        return s.round > FAIL_ROUND and leader_ok(s.outputs, truth, alive)

    # the survivors drop the dead leader as the news of its failure spreads; the bound keeps the
    # timeout (the last resort) on top
    bound = FAIL_BOUND + round(LEADER_TIMEOUT / PERIOD)
    _, hist = watch(LEADER, _fail_world(ids), FAIL_AT + 3 * bound * PERIOD, ok)
    report("elect-leader, 20% fail (the leader among them)", settled(hist, FAIL_ROUND), bound, FAIL_ROUND)
