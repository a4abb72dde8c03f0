"""examples/flock.proto: alignment by nbr-heading polarises a swarm facing every way.

100 SwarmBots (the experiments' setting: own clocks, 5% loss, 2 cm noise, 13 cm disks with bump
skirts, 1 m range) packed at random in a 3 m square face random directions and turn towards their
velocity goals (World.turn_rate). The polarisation, the length of the mean unit heading, is
measured from the simulator's headings (Swarm.heading, truth.polarisation): with (flock) it
reaches 0.9 within 60 simulated seconds; with (flock 0), the same program without alignment, it
does not; and robots that do not turn keep the polarisation they started with.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import protoswarm
from protoswarm.sim.experiments import flock, setting
from protoswarm.sim.experiments.truth import polarisation

ROOT = Path(__file__).resolve().parent.parent
SEED = 2


def polarisations(source: str, seconds: int = 60, stop_at: float | None = None, **world) -> list[float]:
    """The polarisation at the start and after every simulated second (until stop_at is reached)."""
    swarm = protoswarm.Swarm(protoswarm.compile(source), flock.world(100, SEED, **world), seed=SEED)
    out = [polarisation(swarm.heading)]
    while len(out) <= seconds and not (stop_at is not None and out[-1] >= stop_at):
        swarm.run(seconds=1.0)
        out.append(polarisation(swarm.heading, swarm.alive))
    return out


def test_polarisation_is_the_mean_unit_heading():
    assert polarisation(np.full(5, 2.5, np.float32)) == pytest.approx(1.0)
    assert polarisation(np.array([0.0, np.pi, 0.5 * np.pi, -0.5 * np.pi])) == pytest.approx(0.0, abs=1e-12)
    assert polarisation(np.array([0.0, 0.5 * np.pi])) == pytest.approx(math.sqrt(0.5))
    assert polarisation(np.array([0.0, np.pi, 1.0]), alive=np.array([1, 0, 1])) == pytest.approx(math.cos(0.5))
    assert math.isnan(polarisation(np.array([1.0]), alive=np.array([0])))


def test_the_example_is_the_library_flock():
    text = (ROOT / "examples" / "flock.proto").read_text()
    code = [ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith(";")]
    assert code == [flock.program(1)] == ["(mov (flock))"]


def test_alignment_polarises_random_headings_within_a_minute():
    p = polarisations(flock.program(1), stop_at=flock.POLARISED)
    assert p[0] < 0.5, p[0]                         # they start facing every way
    assert p[-1] >= flock.POLARISED, f"{max(p):.3f} at best in {len(p) - 1} s"


def test_without_alignment_they_do_not():
    p = polarisations(flock.program(0))
    assert len(p) == 61 and max(p) < flock.POLARISED, f"{max(p):.3f} at {int(np.argmax(p))} s"


def test_robots_that_do_not_turn_keep_their_polarisation():
    swarm = protoswarm.Swarm(protoswarm.compile(flock.program(1)), flock.world(100, SEED, turn_rate=0.0), seed=SEED)
    start = swarm.heading.copy()
    swarm.run(seconds=10.0)
    assert np.array_equal(swarm.heading, start)
    moved = np.hypot(*(swarm.positions - flock.world(100, SEED).layout).T)
    assert np.median(moved) > 0.5                   # they moved, without turning


def test_the_setting_is_the_swarmbots():
    w = flock.world(100, SEED)
    assert {k: getattr(w, k) for k in setting.SWARMBOT} == setting.SWARMBOT
    assert w.turn_rate == setting.TURN_RATE and w.heading == "random" and w.arena is None
