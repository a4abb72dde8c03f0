"""The paper's examples (examples/*.proto): each compiles, runs on 40 robots and gives outputs of
the expected shape, and, where the paper says what they compute, the right values (ground truth
from the same geometry, as in test_library.py)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from test_library import components, dijkstra, geometry, hops

import protoswarm

EXAMPLES = Path(__file__).parent.parent / "examples"
FILES = sorted(EXAMPLES.glob("*.proto"))
N, R, SEED = 40, 2.0, 1
# output width of each example
WIDTH = {"dilate-light": 1, "distance-to-leader": 1, "dilate-leader": 1, "cluster-to-anti-leader": 2,
         "gradcast": 1, "time": 1, "brownian": 2, "cluster": 2, "disperse": 2, "cluster-to-light": 2,
         "contour-field": 2, "cover-light": 2, "sequencing": 2, "flock": 2}


def positions() -> np.ndarray:
    return protoswarm.layouts.random(N, seed=SEED)


def lit(pos: np.ndarray) -> np.ndarray:
    return (pos[:, 0] < 1.5).astype(np.float32)


def run(name: str, rounds: int, light: np.ndarray | None = None) -> protoswarm.Swarm:
    prog = protoswarm.compile_file(EXAMPLES / f"{name}.proto")
    s = protoswarm.Swarm(prog, positions(), comm_range=R, seed=SEED, period=0.1)
    if light is not None:
        s.light[:] = light
    s.run(rounds)
    assert s.failed == 0, s.errors()
    return s


def test_every_example_is_listed() -> None:
    assert {f.stem for f in FILES} == set(WIDTH)


@pytest.mark.parametrize("path", FILES, ids=[f.stem for f in FILES])
def test_example_header_and_run(path: Path) -> None:
    text = path.read_text()
    header = [ln for ln in text.splitlines() if ln.startswith(";")]
    assert len(header) >= 3 and any("psc sim examples/" + path.name in ln for ln in header)
    s = run(path.stem, 10, light=lit(positions()))
    assert s.outputs.shape == (N, WIDTH[path.stem])
    reach = np.isfinite(dijkstra(*geometry(positions(), R), lit(positions()) > 0.5))
    rows = reach if path.stem in ("cluster-to-light", "contour-field") else np.ones(N, bool)
    assert np.all(np.isfinite(s.outputs[rows]))


def _truth() -> tuple[list[np.ndarray], np.ndarray, np.ndarray, np.ndarray, int]:
    pos = positions()
    nbrs, d = geometry(pos, R)
    comp = components(nbrs)
    leaders = comp == np.arange(N)
    return nbrs, d, comp, leaders, 2 * hops(nbrs) + 6


def test_dilate_leader() -> None:
    nbrs, d, comp, leaders, rounds = _truth()
    dist = dijkstra(nbrs, d, leaders)
    s = run("dilate-leader", rounds)
    inside = s.outputs[:, 0] != 0
    assert np.array_equal(inside, dist < 0.8)
    assert inside[leaders].all()  # each component's leader is in its own region
    # exactly one leader per component: the robots at distance 0
    for c in set(comp):
        assert np.sum((dist == 0) & (comp == c)) == 1


def test_distance_to_leader() -> None:
    nbrs, d, comp, leaders, rounds = _truth()
    s = run("distance-to-leader", 2 * rounds)  # the false leaders' distances must die out first
    np.testing.assert_allclose(s.outputs[:, 0], dijkstra(nbrs, d, leaders), rtol=2e-5, atol=1e-5)


def test_gradcast_leader_id() -> None:
    nbrs, d, comp, leaders, rounds = _truth()
    s = run("gradcast", 2 * rounds)
    np.testing.assert_array_equal(s.outputs[:, 0], comp)


def test_cluster_to_anti_leader_only_the_anti_leader_moves() -> None:
    nbrs, d, comp, leaders, rounds = _truth()
    s = run("cluster-to-anti-leader", rounds)
    anti = np.array([i == max(np.flatnonzero(comp == comp[i])) for i in range(N)])
    moving = np.any(s.velocity != 0, axis=1)
    assert np.array_equal(moving, anti & ~leaders)
    # and it heads downhill: towards a neighbour nearer the leader
    pos = positions()
    dist = dijkstra(nbrs, d, leaders)
    for i in np.flatnonzero(moving):
        better = nbrs[i][dist[nbrs[i]] < dist[i]]
        towards = (pos[better] - pos[i]) @ s.velocity[i]
        assert towards.max() > 0


def test_time_example() -> None:
    s = run("time", 25)
    np.testing.assert_allclose(s.outputs[:, 0], 2.4, atol=1e-4)


def test_dilate_light_example() -> None:
    pos = positions()
    nbrs, d = geometry(pos, R)
    light = lit(pos)
    dist = dijkstra(nbrs, d, light > 0.5)
    s = run("dilate-light", 2 * hops(nbrs) + 6, light=light)
    assert np.array_equal(s.rgb[:, 1] != 0, dist < 0.5)
    assert (s.rgb[:, 1] != 0).sum() > (light > 0.5).sum() - 1


def test_sequencing_cycle() -> None:
    """One robot alone: disperse is exactly (tup 0 0), brownian is not; the stages last 21 and 31
    rounds (see the example's header), then the cycle repeats."""
    prog = protoswarm.compile_file(EXAMPLES / "sequencing.proto")
    s = protoswarm.Swarm(prog, [[0.0, 0.0]], comm_range=R, seed=3, period=0.1)
    zero = []
    for _ in range(90):
        s.run(1)
        zero.append(bool(np.all(s.outputs[0] == 0)))
    want = [True] * 21 + [False] * 31 + [True] * 20 + [False] * 18
    assert zero == want


def test_brownian_example_moves_within_range() -> None:
    s = run("brownian", 3)
    assert np.all(np.abs(s.velocity) <= 0.1) and len(np.unique(s.velocity[:, 0])) == N


def test_sizes_md_is_current() -> None:
    """docs/sizes.md lists every example's stripped size; recompile and compare."""
    import re

    text = (EXAMPLES.parent / "docs" / "sizes.md").read_text()
    table = {m.group(1): int(m.group(2)) for m in re.finditer(r"^\| `([\w-]+)\.proto` \| .* \| (\d+) \|$",
                                                               text, re.M)}
    assert set(table) == {f.stem for f in FILES}
    for f in FILES:
        size = len(protoswarm.compile_file(f).to_bytes(strip=True))
        assert size == table[f.stem], f"{f.name}: {size} bytes, docs/sizes.md says {table[f.stem]}"
    m = re.search(r"`\(distance-to \(= \(id\) 0\)\)` compiles to \*\*(\d+) bytes\*\*", text)
    assert m and int(m.group(1)) == len(protoswarm.compile("(distance-to (= (id) 0))").to_bytes(strip=True))
