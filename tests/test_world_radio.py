"""The radio against its settings: loss (a binomial fraction), loss growing with distance,
delivery delay, Gaussian position noise, the neighbour timeout, and the trace of messages."""

from __future__ import annotations

import math

import numpy as np

import protoswarm
from protoswarm import World

PERIOD = 0.1


def lockstep(**kw) -> World:
    """Asynchronous machinery in lockstep: a tick per round, every robot at phase 0, and a
    timeout of one period, so a round hears exactly the previous round's messages not lost."""
    base = {"period": PERIOD, "tick": PERIOD, "phase": "zero", "timeout": PERIOD, "heading": "zero",
            "max_speed": 0.0}
    return World(**{**base, **kw})


def degrees(pos: np.ndarray, r: float) -> np.ndarray:
    p = pos.astype(np.float32)
    d2 = ((p[None] - p[:, None]) ** 2).sum(-1)
    return ((d2 <= np.float32(r) ** 2).sum(1) - 1).astype(np.int64)


def test_loss_fraction_is_binomial_around_the_setting():
    pos = protoswarm.layouts.grid(400)
    loss, rounds = 0.3, 60
    s = protoswarm.Swarm(protoswarm.compile("(sum-hood 1)"), lockstep(layout=pos, comm_range=1.5, loss=loss), seed=4)
    heard = []
    s.run(rounds, every=1, callback=lambda sw: heard.append(sw.outputs[:, 0].sum()))
    deg = degrees(pos, 1.5).sum()
    total = deg * (rounds - 1)  # the first round hears nobody
    got = sum(heard[1:]) / total
    sigma = math.sqrt(loss * (1 - loss) / total)
    assert abs(got - (1 - loss)) < 4 * sigma, (got, 1 - loss, sigma)


def test_loss_grows_with_distance_squared():
    pos = protoswarm.layouts.random(150, seed=2, arena=6.0)
    r, growth = 2.0, 0.8
    w = lockstep(layout=pos, comm_range=r, loss=0.05, loss_growth=growth)
    s = protoswarm.Swarm(protoswarm.compile("(sum-hood 1)"), w, seed=5)
    tr = s.trace("all")
    s.run(40)
    rec = ~tr.sends
    snd, rcv, lost = tr.sender[rec], tr.receiver[rec], tr.lost[rec]
    p = pos.astype(np.float32)
    d = np.hypot(*(p[snd] - p[rcv]).T)
    want = 0.05 + growth * (d / r) ** 2
    for lo, hi in ((0.0, 0.5), (0.5, 0.75), (0.75, 1.01)):
        band = (d / r >= lo) & (d / r < hi)
        k = int(band.sum())
        expect = float(want[band].mean())
        sigma = math.sqrt(expect * (1 - expect) / k)
        assert k > 500 and abs(float(lost[band].mean()) - expect) < 4 * sigma, (lo, hi, lost[band].mean(), expect)


def test_delay_is_measured_from_a_value_change():
    # robot 0 rounds every 0.1 s; robot 1 every 0.01 s, so it sees an arrival within 0.01 s
    def seen_after(delay: float) -> float:
        w = World(layout=[[0.0, 0.0], [1.0, 0.0]], comm_range=1.5, period=[0.1, 0.01], tick=0.005, phase="zero",
                  delay=delay, timeout=1.0, max_speed=0.0)
        s = protoswarm.Swarm(protoswarm.compile("(max-hood (nbr (light)))"), w)
        s.run(seconds=1.0)
        s.light[0] = 1.0  # robot 0's round at t = 1.0 sends it
        times = []
        s.run(seconds=1.0, every=0.005, callback=lambda sw: times.append(sw.time) if sw.outputs[1, 0] == 1 else None)
        return times[0] - 1.0

    for delay in (0.0, 0.25, 0.555):
        got = seen_after(delay)
        assert delay < got <= delay + 0.01 + 0.005 + 1e-9, (delay, got)


def test_noise_mean_zero_and_std_as_set():
    noise, rounds = 0.05, 1500
    w = lockstep(layout=[[0.0, 0.0], [1.0, 0.5]], comm_range=2.0, noise=noise)
    s = protoswarm.Swarm(protoswarm.compile("(tup (sum-hood (nbr-vec)) (sum-hood (nbr-range)))"), w, seed=3)
    got = []
    s.run(rounds, every=1, callback=lambda sw: got.append(sw.outputs.copy()))
    v = np.array(got[1:])  # rounds x robots x (vx, vy, range)
    err0 = v[:, 0, :2] - [1.0, 0.5]
    err1 = v[:, 1, :2] - [-1.0, -0.5]
    for err in (err0, err1):
        assert np.all(np.abs(err.mean(axis=0)) < 4 * noise / math.sqrt(len(err)))
        np.testing.assert_allclose(err.std(axis=0), noise, rtol=0.08)
    # the range is the length of the noisy vector; the two robots' draws are independent
    np.testing.assert_allclose(v[:, 0, 2], np.hypot(v[:, 0, 0], v[:, 0, 1]), rtol=1e-6)
    assert abs(np.corrcoef(err0[:, 0], err1[:, 0])[0, 1]) < 0.1


def test_heading_noise_is_the_angle_the_position_noise_subtends():
    """nbr-heading's error: Gaussian, std noise / max(d, noise) radians (d the true distance),
    wrapped into [-pi, pi) around the true relative heading; drawn apart from the position's."""
    noise, rounds = 0.02, 1500
    pos = [[0.0, 0.0], [0.4, 0.3], [0.005, 0.0]]  # robot 1 at 0.5 m, robot 2 nearer than the noise
    w = lockstep(layout=pos, comm_range=2.0, noise=noise, heading=[0.5, 3.0, -3.0])
    both = ("(tup (min-hood (tup (nbr (id)) (nbr-heading))) (max-hood (tup (nbr (id)) (nbr-heading))) "
            "(sum-hood (nbr-vec)))")
    s = protoswarm.Swarm(protoswarm.compile(both), w, seed=3)
    got = []
    s.run(rounds, every=1, callback=lambda sw: got.append(sw.outputs[0].copy()))
    v = np.array(got[1:])  # rounds x (id, heading of robot 1, id, heading of robot 2, vx, vy)
    assert np.all(v[:, 0] == 1) and np.all(v[:, 2] == 2)
    for h, truth, std in ((v[:, 1], 2.5, noise / 0.5), (v[:, 3], -3.5 + 2 * math.pi, 1.0)):
        assert np.all((h >= -np.float32(math.pi)) & (h < np.float32(math.pi)))
        err = np.angle(np.exp(1j * (h.astype(np.float64) - truth)))
        if std < 0.5:
            assert abs(err.mean()) < 4 * std / math.sqrt(len(err))
            np.testing.assert_allclose(err.std(), std, rtol=0.08)
        else:  # a radian, wrapped: the circular spread of a Gaussian of std 1 (its mean length e^-1/2)
            np.testing.assert_allclose(np.hypot(np.cos(err).mean(), np.sin(err).mean()), math.exp(-0.5), atol=0.04)
    # the positions' draws are the ones a program without nbr-heading gets
    t = protoswarm.Swarm(protoswarm.compile("(sum-hood (nbr-vec))"), w, seed=3)
    vec = []
    t.run(rounds, every=1, callback=lambda sw: vec.append(sw.outputs[0].copy()))
    assert np.array_equal(np.array(vec[1:]), v[:, 4:])


def test_a_failed_robot_leaves_its_neighbours_tables_after_the_timeout():
    timeout = 0.35
    w = World(layout=[[0.0, 0.0], [1.0, 0.0]], comm_range=1.5, period=PERIOD, tick=0.01, phase="zero",
              timeout=timeout, max_speed=0.0, events=[(1.0, "fail", [1])])
    s = protoswarm.Swarm(protoswarm.compile("(sum-hood 1)"), w)
    seen = []
    s.run(seconds=2.0, every=0.01, callback=lambda sw: seen.append((sw.time, sw.outputs[0, 0])))
    last_send = 0.9  # robot 1's last round: the failure comes before its round at 1.0
    gone = min(t for t, v in seen if t > 1.0 and v == 0)
    assert all(v == 1 for t, v in seen if 0.2 < t <= last_send + timeout)
    assert last_send + timeout < gone <= last_send + timeout + PERIOD + 0.01
    assert s.alive.tolist() == [1, 0]


def test_timeout_default_and_history_cover_loss():
    w = World(layout=protoswarm.layouts.grid(100), comm_range=1.5, loss=0.3)
    s = protoswarm.Swarm(protoswarm.compile("(sum-hood 1)"), w, seed=1)
    s.run(30)
    # a timeout of three periods: a neighbour is missing only if 3 messages in a row were lost
    frac = s.outputs[:, 0].sum() / degrees(protoswarm.layouts.grid(100), 1.5).sum()
    assert frac > 0.9


def test_trace_records_sends_and_receives_of_the_traced_robots():
    pos = [[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [3.0, 0.0]]
    s = protoswarm.Swarm(protoswarm.compile("(+ (id) (sum-hood (nbr (id))))"), lockstep(layout=pos, comm_range=1.2))
    tr = s.trace([1])
    s.run(5)
    sends = tr.sends
    assert len(tr) > 0 and tr.dropped == 0
    assert set(tr.sender[sends]) == {1} and (tr.round[sends] == np.arange(5)).all()
    np.testing.assert_allclose(tr.time[sends], PERIOD * np.arange(5), atol=1e-9)
    rec = ~sends
    pairs = set(zip(tr.sender[rec].tolist(), tr.receiver[rec].tolist()))
    assert pairs == {(0, 1), (2, 1), (1, 0), (1, 2)}  # robot 3 is not robot 1's neighbour
    assert not tr.lost.any()
    # what 1 heard from 0 is 0's export: (nbr (id)) = 0
    assert (tr.values[rec & (tr.sender == 0), 0] == 0).all()
    tr.stop()
    n = len(tr)
    s.run(3)
    assert len(tr) == n
