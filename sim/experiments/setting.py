"""The setting of the paper's experiments: SwarmBot-like robots and the worlds they run in.

The paper gives the SwarmBot's parts (a 40 MHz ARM, infra-red communication and localisation,
an omnidirectional bump skirt) but no sizes or ranges; docs/experiments.md says why each value
here was chosen. Every experiment builds its worlds from these, so a figure's setting is written
once.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

from .. import layouts
from ..world import World

# The robot and its radio: a 13 cm disk (the SwarmBot is about 5 inches across) at up to
# 0.3 m/s, ten rounds a second on its own clock, an infra-red range of 1 m with 5% of messages
# lost and 2 cm of localisation noise per axis.
SWARMBOT: dict[str, Any] = {"radius": 0.065, "max_speed": 0.3, "comm_range": 1.0, "period": 0.1,
                            "jitter": 0.1, "drift": 0.01, "loss": 0.05, "noise": 0.02}
# How fast a SwarmBot turns towards its velocity goal (World.turn_rate): a differential drive of
# wheel base w at top wheel speed v turns at most 2 v / w, 4.6 rad/s on a 13 cm base at 0.3 m/s.
# Only the experiments about headings (flock) give it: the others' programs never look at their
# own heading, and their figures were measured on robots that keep theirs.
TURN_RATE = 4.6
# The 40-robot experiments (Figures 5-7): a 3.5 m square, robots placed at random at least
# 0.35 m apart (centre to centre), so that a robot fits between any two standing ones.
ARENA_40 = 3.5
CLEARANCE = 0.35

# How each experiment is also run (the CSV's `variant` column): the setting above, and with
# more loss, more noise, a fifth of the robots failing mid-run, and (the 40-robot experiments and
# flocking) on emulated SwarmBots, the firmware image under unicorn, in the setting above (their
# own clocks, loss, noise: the world's C runs every option for them as for native robots).
VARIANTS: dict[str, dict[str, Any]] = {
    "swarmbot": {},
    "loss": {"loss": 0.10},
    "noise": {"noise": 0.05},
    "failures": {},      # the experiment says when: events=[(t, "fail", 0.2)]
    "emulated": {},
}
FAIL_FRACTION = 0.2


def arena_40() -> tuple[float, float, float, float]:
    return (0.0, 0.0, ARENA_40, ARENA_40)


DENSITY_40 = 40 / ARENA_40 ** 2  # the 40-robot world's robots per m² (3.3)


def square(n: int, density: float) -> tuple[float, float, float, float]:
    """The square from the origin that n robots fill at `density` robots per m²."""
    side = math.sqrt(n / density)
    return (0.0, 0.0, side, side)


def world_40(seed: int, **overrides: Any) -> World:
    """The 40 SwarmBots of Figures 5-7 in their walled square, placed by the seed."""
    pos = layouts.random(40, seed=seed, arena=arena_40(), margin=SWARMBOT["radius"], clearance=CLEARANCE)
    return World(layout=pos, arena=arena_40(), **{**SWARMBOT, **overrides})


def scattered(n: int, seed: int, arena: Sequence[float] | None = None) -> np.ndarray:
    """n SwarmBots at random, no two overlapping (centres a diameter apart): one per m² in a square
    from the origin, or in the walled rectangle arena = (x0, y0, x1, y1), a radius inside its walls."""
    r = SWARMBOT["radius"]
    return layouts.random(n, seed=seed, arena=arena, margin=r, clearance=2 * r)


def variant(name: str, fail_at: float | None = None) -> dict[str, Any]:
    """The World overrides of a variant; `failures` fails FAIL_FRACTION of the robots at fail_at."""
    if name not in VARIANTS:
        raise ValueError(f"no variant {name!r} (variants: {', '.join(VARIANTS)})")
    out = dict(VARIANTS[name])
    if name == "failures":
        if fail_at is None:
            raise ValueError("the failures variant needs a time to fail at")
        out["events"] = [(fail_at, "fail", FAIL_FRACTION)]
    return out


def swarm(source: str, world: World, seed: int, backend: str = "native") -> Any:
    """A swarm running `source` in `world`: the native simulator, or (backend "emulated") emulated
    SwarmBots, the firmware image under unicorn, in the same world."""
    from ... import compile as compile_source
    from ..swarm import Swarm

    program = compile_source(source)
    if backend == "emulated":
        from ...firmware.emulated import EmulatedSwarm

        return EmulatedSwarm(program.to_bytes(), world, seed=seed)
    return Swarm(program, world, seed=seed)


def record(swarm: Any, path: Any, seconds: float, every: int = 1) -> None:
    """Run `swarm` for `seconds`, recording it to the rerun file `path` every `every` rounds."""
    from ..recording import record as record_rounds

    rounds = max(1, round(seconds / float(swarm.world.period)))
    record_rounds(swarm, path, rounds=rounds, every=every)


def stats(values: Iterable[float]) -> dict[str, float]:
    """The mean, least and greatest of the finite values, for a summary over runs (nan for each
    when there are none)."""
    a = np.array([v for v in values if math.isfinite(v)], np.float64)
    if not a.size:
        return {"mean": math.nan, "min": math.nan, "max": math.nan}
    return {"mean": float(a.mean()), "min": float(a.min()), "max": float(a.max())}
