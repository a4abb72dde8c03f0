"""Asynchronous rounds: periods, phases, drift and jitter honoured, counted over a time span;
(dt) is the robot's own clock time; sync mode is the old lockstep runner."""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_swarm import distance_to_leader

import protoswarm
from protoswarm import World

COUNT = "(rep c 0 (+ c 1))"


def swarm(src: str, n: int, **kw) -> protoswarm.Swarm:
    pos = np.stack([np.arange(n) * 10.0, np.zeros(n)], axis=1)  # nobody hears anybody
    return protoswarm.Swarm(protoswarm.compile(src), World(layout=pos, max_speed=0.0, **kw), seed=2)


def test_periods_and_phases_are_honoured():
    period = np.array([0.1, 0.2, 0.05, 0.13, 0.1])
    phase = np.array([0.0, 0.15, 0.01, 0.1, 0.099])
    s = swarm(COUNT, 5, period=period, phase=phase, tick=0.005)
    span = 10.0
    s.run(seconds=span)
    # rounds at phase + k * period for every one before the span's end
    want = np.floor((span - phase) / period - 1e-9) + 1
    np.testing.assert_array_equal(s.outputs[:, 0], want)


def test_random_phases_spread_first_rounds_over_a_period():
    s = swarm("(rep c 0 (+ c 1))", 400, period=0.1, tick=0.01)
    s.run(seconds=0.05)
    ran = s.outputs[:, 0] == 1
    assert 0.35 < ran.mean() < 0.65  # about half of the robots had their first round


def test_drift_changes_the_count_and_dt_is_the_own_clock():
    drift = np.array([0.0, 0.1, -0.1, 0.03])
    s = swarm("(tup (rep c 0 (+ c 1)) (dt))", 4, period=0.1, phase="zero", drift=drift, tick=0.01)
    span = 20.0
    s.run(seconds=span)
    count, dt = s.outputs[:, 0], s.outputs[:, 1]
    # robot i's rounds are 0.1 s apart on its clock, 0.1 / (1 + drift) s apart in world time
    want = np.floor(span * (1 + drift) / 0.1 - 1e-6) + 1
    assert np.all(np.abs(count - want) <= 1), (count, want)
    assert count[1] > count[0] > count[2]
    np.testing.assert_allclose(dt, 0.1, atol=2e-6)  # on its own clock, whatever the drift


def test_scalar_drift_draws_each_robots_rate():
    s = swarm(COUNT, 200, period=0.1, phase="zero", drift=0.05, tick=0.01)
    s.run(seconds=20.0)
    c = s.outputs[:, 0]
    rate = c / 200.0  # rounds per world second over rounds per own-clock second
    assert rate.min() >= 0.95 - 0.01 and rate.max() <= 1.05 + 0.01 and rate.std() > 0.02


def test_jitter_spreads_intervals_around_the_period():
    s = swarm("(dt)", 50, period=0.1, phase="zero", jitter=0.3, tick=0.002)
    got = []
    s.run(seconds=5.0, every=0.1, callback=lambda sw: got.append(sw.outputs[:, 0].copy()))
    dt = np.concatenate(got[5:])
    assert dt.min() >= 0.07 - 1e-6 and dt.max() <= 0.13 + 1e-6
    assert abs(dt.mean() - 0.1) < 0.005 and dt.std() > 0.01


def test_rounds_and_seconds_advance_the_time():
    s = swarm(COUNT, 3, period=0.1, phase="zero")
    assert s.tick == pytest.approx(0.025)
    s.run(10)
    assert s.round == 10 and s.time == pytest.approx(1.0) and s.ticks == 40
    s.run(seconds=0.5)
    assert s.round == 15 and s.ticks == 60
    assert s.outputs[:, 0].tolist() == [15, 15, 15]


def test_a_robot_runs_at_most_one_round_per_tick():
    s = swarm(COUNT, 2, period=[0.01, 0.1], phase="zero", tick=0.05)
    s.run(seconds=1.0)
    assert s.outputs[:, 0].tolist() == [20, 10]


def test_sync_world_equals_the_old_runner():
    pos = protoswarm.layouts.random(200, seed=9)
    old = protoswarm.Swarm(distance_to_leader(), pos, comm_range=1.6, period=0.1)
    new = protoswarm.Swarm(distance_to_leader(), World(layout=pos, comm_range=1.6, sync=True, heading="zero",
                                                       loss=0.5, noise=1.0, jitter=0.5, phase="random"))
    for _ in range(12):
        old.run(1)
        new.run(1)
        np.testing.assert_array_equal(old.outputs, new.outputs)
    assert new.round == 12 and new.tick == pytest.approx(0.1)


def test_sync_lockstep_round_k_sees_round_k_minus_1():
    # (nbr-lag) is one period and (dt) one period after the first round; a chain learns a hop
    # every two rounds (the export lags the rep by one)
    pos = np.stack([np.arange(4.0), np.zeros(4)], axis=1)
    s = protoswarm.Swarm(protoswarm.compile("(tup (max-hood (nbr-lag)) (dt) (max-hood (nbr (rep c 0 (+ c 1)))))"),
                         World(layout=pos, comm_range=1.0, sync=True, period=0.25))
    s.run(1)
    assert s.outputs[0].tolist() == [-math.inf, 0, -math.inf]
    s.run(3)
    # round 4 hears round 3's exports: c was 3 when the neighbours sent it
    assert s.outputs[1].tolist() == [0.25, 0.25, 3]
