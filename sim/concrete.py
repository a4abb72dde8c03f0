"""A World made concrete: for a seed, every value the simulated world needs, per robot where it
varies, every default worked out (World.resolve makes one; sim/binding.py fills the C struct
from it). Plain data: nothing here checks, chooses or allocates C memory."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, eq=False)
class Concrete:
    n: int
    seed: int
    positions: np.ndarray           # (n, 2) float32, the start (a scripted robot at its first waypoint)
    heading: np.ndarray             # (n,) float32 radians
    sync: bool
    period: np.ndarray              # (n,) float64 seconds
    period_us: int                  # the mean period, whole microseconds (a "round" of run(rounds=))
    tick_us: int
    phase: np.ndarray               # (n,) float64 seconds: each robot's first round
    jitter: np.ndarray              # (n,) float64 fractions of a period
    drift: np.ndarray               # (n,) float64 clock rate errors
    loss: float
    loss_growth: float
    noise: float
    delay_us: int
    timeout_us: int
    history: int                    # messages kept per robot
    budget: int
    comm_range: float
    radius: float
    max_speed: float
    turn_rate: float
    arena: tuple[float, float, float, float] | None
    circles: list[tuple[float, float, float]]
    rects: list[tuple[float, float, float, float]]
    lights: list[tuple[int, float, float, float, float]]   # (0 disk / 1 point, x, y, r, level)
    scripts: list[tuple[int, np.ndarray]]                  # (robot, (K, 3) t, x, y waypoints)
    moving: bool                    # robots may move (max_speed > 0, or scripted ones)
    skin: float                     # the moving world's list margin (0: no lists kept between ticks)
    threads: int
    nbr_capacity: int | None        # None: the largest neighbour count at the start
    timeline: list[tuple[int, int, str, np.ndarray]]       # (time_us, order, action, robots), sorted
    absent: np.ndarray              # robots that arrive later: not alive at the start
    buttons: bool                   # whether the world presses buttons
