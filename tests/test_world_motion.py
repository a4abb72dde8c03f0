"""The physical world: movement against speed x time, max_speed, headings, walls, obstacles and
bump, lights against their formulas, button presses against their schedule."""

from __future__ import annotations

import math

import numpy as np

import protoswarm
from protoswarm import World

PERIOD, TICK = 0.1, 0.025


def swarm(src: str, pos, **kw) -> protoswarm.Swarm:
    base = {"layout": np.asarray(pos, float), "period": PERIOD, "tick": TICK, "phase": "zero",
            "heading": "zero", "max_speed": 1.0, "radius": 0.1}
    return protoswarm.Swarm(protoswarm.compile(src), World(**{**base, **kw}), seed=1)


def test_straight_line_distance_is_speed_times_time():
    s = swarm("(mov (tup 0.3 0))", [[0.0, 0.0], [0.0, 5.0]])
    s.run(seconds=TICK)  # the first round (t = 0) sets the velocity; the move follows in that tick
    start = s.positions.copy()
    s.run(seconds=2.0)
    moved = s.positions - start
    np.testing.assert_allclose(moved[:, 0], 0.3 * 2.0, rtol=1e-4)
    np.testing.assert_allclose(moved[:, 1], 0.0, atol=1e-6)
    assert (s.bump == 0).all()


def test_speed_is_clamped_to_max_speed_along_the_same_direction():
    s = swarm("(mov (tup 3 4))", [[0.0, 0.0]], max_speed=0.5)
    s.run(seconds=TICK)
    start = s.positions.copy()
    s.run(seconds=1.0)
    d = s.positions[0] - start[0]
    assert math.isclose(float(np.hypot(*d)), 0.5, rel_tol=1e-4)
    np.testing.assert_allclose(d / np.hypot(*d), [0.6, 0.8], rtol=1e-4)


def test_heading_turns_mov_and_nbr_vec():
    s = swarm("(tup (mov (tup 0.2 0)) (sum-hood (nbr-vec)))", [[0.0, 0.0], [0.0, 1.0]], max_speed=0.0,
              heading=[math.pi / 2, 0.0])
    s.run(seconds=0.5)
    # robot 0 faces +y: robot 1, straight ahead of it, is at (1, 0) in its frame
    np.testing.assert_allclose(s.outputs[0, 2:], [1.0, 0.0], atol=1e-6)
    np.testing.assert_allclose(s.outputs[1, 2:], [0.0, -1.0], atol=1e-6)
    m = swarm("(mov (tup 0.2 0))", [[0.0, 0.0]], heading=[math.pi / 2])
    m.run(seconds=1.0)  # 40 ticks, moving from the first (its round at t = 0 set the goal)
    np.testing.assert_allclose(m.positions[0], [0.0, 0.2], atol=1e-4)  # moved along +y


def test_max_speed_zero_never_moves():
    s = swarm("(mov (tup 1 1))", [[0.0, 0.0]], max_speed=0.0, arena=(-0.2, -0.2, 0.2, 0.2))
    s.run(seconds=1.0)
    assert s.positions.tolist() == [[0.0, 0.0]] and s.bump[0] == 0


def test_walls_stop_robots_and_raise_bump():
    s = swarm("(tup (mov (tup 0.5 0)) (bump))", [[1.0, 1.0]], arena=(0.0, 0.0, 2.0, 2.0))
    s.run(seconds=4.0)
    x = float(s.positions[0, 0])
    assert 2.0 - 0.1 - 0.5 * TICK <= x <= 2.0 - 0.1  # stopped at the wall, no further
    assert s.bump[0] == 1 and s.outputs[0, 2] == 1  # the program read it in its round


def test_bump_clears_after_the_robots_round_when_free():
    # moves towards the wall until bumped, then backs off
    s = swarm("(let ((b (rep b 0 (max b (bump))))) (mov (tup (if b -0.5 0.5) 0)) b)", [[1.0, 1.0]],
              arena=(0.0, 0.0, 2.0, 2.0))
    s.run(seconds=3.0)
    assert s.outputs[0, 0] == 1 and s.bump[0] == 0 and s.positions[0, 0] < 1.8


def test_circle_and_rectangle_obstacles_stop_robots():
    s = swarm("(tup (mov (tup 0.5 0)) (bump))", [[0.0, 0.0], [0.0, 3.0]],
              obstacles=[(2.0, 0.0, 0.5), (1.5, 2.0, 2.5, 4.0)])
    s.run(seconds=6.0)
    p = s.positions
    gap0 = math.hypot(p[0, 0] - 2.0, p[0, 1]) - 0.5 - 0.1  # robot 0 against the circle
    gap1 = 1.5 - (p[1, 0] + 0.1)  # robot 1 against the rectangle's left side
    assert 0 <= gap0 <= 0.5 * TICK + 1e-5 and 0 <= gap1 <= 0.5 * TICK + 1e-5
    assert (s.bump == 1).all() and (s.outputs[:, 2] == 1).all()


def test_lights_disk_and_point_with_falloff():
    pos = np.array([[0.0, 0.0], [0.5, 0.0], [2.0, 0.0], [6.0, 0.0], [8.0, 0.0], [100.0, 0.0]])
    lights = [("disk", 0.0, 0.0, 1.0, 0.7), ("point", 8.0, 0.0, 1.0, 0.5), (6.0, 0.0, 0.3)]
    s = swarm("(light)", pos, lights=lights, max_speed=0.0)
    s.run(1)

    def expect(x: float, y: float) -> float:
        best = 0.0
        for kind, lx, ly, r, level in [("disk", 0, 0, 1, 0.7), ("point", 8, 0, 1, 0.5), ("disk", 6, 0, 0.3, 1)]:
            d2 = (x - lx) ** 2 + (y - ly) ** 2
            v = (level if d2 <= r * r else 0.0) if kind == "disk" else level / (1 + d2 / r ** 2)
            best = max(best, v)
        return min(best, 1.0)

    want = [expect(x, y) for x, y in pos]
    np.testing.assert_allclose(s.light, want, rtol=1e-6)
    np.testing.assert_allclose(s.outputs[:, 0], want, rtol=1e-6)
    assert s.light[0] == np.float32(0.7) and s.light[4] == 0.5 and 0 < s.light[5] < 1e-4


def test_lights_follow_a_moving_robot():
    s = swarm("(tup (mov (tup 0.5 0)) (light))", [[0.0, 0.0]], lights=[(2.0, 0.0, 0.5)])
    seen = []
    s.run(seconds=6.0, every=PERIOD, callback=lambda sw: seen.append((float(sw.positions[0, 0]), float(sw.light[0]))))
    for x, lit in seen:
        assert lit == (1.0 if abs(x - 2.0) <= 0.5 else 0.0)
    assert any(lit for _, lit in seen) and not seen[-1][1]


def test_light_can_be_poked_without_light_sources():
    s = swarm("(light)", [[0.0, 0.0], [1.0, 0.0]])
    s.light[:] = [0.25, 0.5]
    s.run(1)
    assert s.outputs[:, 0].tolist() == [0.25, 0.5]


def test_button_presses_follow_their_schedule():
    s = swarm("(button)", [[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]],
              buttons=[(0.5, 0.3, [1]), (1.0, 0.2, "all")])
    seen = []
    s.run(seconds=2.0, every=PERIOD, callback=lambda sw: seen.append((round(sw.time, 6), sw.outputs[:, 0].copy())))
    for t, out in seen:
        # a robot's round at time r (a multiple of the period) reads 1 during a press
        r = round(t - PERIOD, 6)
        assert out[1] == (1 if 0.5 <= r < 0.8 or 1.0 <= r < 1.2 else 0), (t, out)
        assert out[0] == out[2] == (1 if 1.0 <= r < 1.2 else 0), (t, out)


# robot-robot contact ----------------------------------------------------------------------------

def pair_gaps(p: np.ndarray) -> np.ndarray:
    """Every pair's centre distance (i < j)."""
    p = np.asarray(p, np.float64)
    d = np.hypot(*(p[:, None, :] - p[None, :, :]).transpose(2, 0, 1))
    return d[np.triu_indices(len(p), 1)]


def watch_gaps(s: protoswarm.Swarm, seconds: float) -> list[tuple[float, np.ndarray, np.ndarray]]:
    """(time, every pair's gap, bump) after every tick."""
    seen: list[tuple[float, np.ndarray, np.ndarray]] = []
    s.run(seconds=seconds, every=TICK, callback=lambda sw: seen.append((sw.time, pair_gaps(sw.positions),
                                                                        sw.bump.copy())))
    return seen


def test_a_robot_driving_into_a_still_one_stops_at_contact_and_bumps():
    s = swarm("(mov (if (= (id) 0) (tup 0.5 0) (tup 0 0)))", [[0.0, 0.0], [1.0, 0.0]])
    seen = watch_gaps(s, 3.0)
    first = next(k for k, (_, _, bump) in enumerate(seen) if bump[0])
    # stopped by the other disk (radius 0.1 each), within one step of 0.5 * TICK of touching
    assert 0.2 <= seen[first][1][0] < 0.2 + 0.5 * TICK + 1e-6
    assert not any(bump[0] for _, _, bump in seen[:first])
    assert min(g.min() for _, g, _ in seen) >= 0.2 - 1e-6
    assert s.positions[1].tolist() == [1.0, 0.0]  # the still robot was not pushed


def test_robots_driving_head_on_never_overlap():
    s = swarm("(mov (if (= (id) 0) (tup 0.4 0) (tup -0.4 0)))", [[0.0, 0.0], [1.0, 0.0]])
    seen = watch_gaps(s, 6.0)
    assert min(g.min() for _, g, _ in seen) >= 0.2 - 1e-6
    assert all(any(bump[i] for _, _, bump in seen) for i in (0, 1))
    assert s.positions[0, 0] > s.positions[1, 0]  # they turned aside and got past each other


def test_cluster_gathers_robots_until_they_touch_and_never_overlaps():
    """(cluster) alone collapses a swarm onto points; as disks the robots pack and stop."""
    pos = protoswarm.layouts.random(60, seed=3, arena=4.0, clearance=0.1)
    s = swarm("(mov (cluster))", pos, radius=0.05, max_speed=0.5, phase="random", jitter=0.1)
    assert pair_gaps(s.positions).min() >= 0.1
    for _ in range(20):
        s.run(seconds=1.0)
        assert pair_gaps(s.positions).min() >= 0.1 - 1e-6
    nn = np.sort(np.hypot(*(s.positions[:, None] - s.positions[None]).transpose(2, 0, 1)), axis=1)[:, 1]
    assert np.median(nn) < 0.1 + 0.05  # packed: most robots touch a neighbour
    # as points (radius 0) the same robots collapse onto each other: contact is what keeps them apart
    points = swarm("(mov (cluster))", pos, radius=0.0, max_speed=0.5, phase="random", jitter=0.1)
    points.run(seconds=20.0)
    assert pair_gaps(points.positions).min() < 0.01


def test_robots_placed_overlapping_may_part_but_never_close_in():
    s = swarm("(mov (if (= (id) 0) (tup 0.3 0) (tup -0.3 0)))", [[0.0, 0.0], [0.1, 0.0]])
    seen = watch_gaps(s, 2.0)  # each wants to go through the other: neither ever gets closer
    assert min(g[0] for _, g, _ in seen) >= float(np.float32(0.1)) - 1e-7
    assert seen[-1][1][0] > 0.2  # and, turning aside, they parted
    s2 = swarm("(mov (if (= (id) 0) (tup -0.3 0) (tup 0.3 0)))", [[0.0, 0.0], [0.1, 0.0]])
    s2.run(seconds=1.0)  # apart: both move
    assert float(s2.positions[1, 0] - s2.positions[0, 0]) > 0.5


def test_a_failed_robot_is_still_in_the_way():
    s = swarm("(mov (tup 0.5 0))", [[0.0, 0.0], [1.0, 0.0]], events=[(0.0, "fail", [1])])
    seen = watch_gaps(s, 3.0)
    assert min(g.min() for _, g, _ in seen) >= 0.2 - 1e-6 and any(bump[0] for _, _, bump in seen)
    assert s.positions[1].tolist() == [1.0, 0.0]


def test_contact_results_do_not_depend_on_threads():
    pos = protoswarm.layouts.random(6000, seed=4)
    runs = []
    for threads in (1, 2):
        s = swarm("(mov (cluster))", pos, radius=0.2, max_speed=0.5, threads=threads, phase="random")
        s.run(seconds=2.0)
        runs.append((s.positions.copy(), s.bump.copy()))
        assert s.threads == threads
    np.testing.assert_array_equal(runs[0][0], runs[1][0])
    np.testing.assert_array_equal(runs[0][1], runs[1][1])
    assert np.any(runs[0][1])  # there were contacts


def test_zero_radius_robots_pass_through_each_other():
    s = swarm("(mov (if (= (id) 0) (tup 0.5 0) (tup 0 0)))", [[0.0, 0.0], [1.0, 0.0]], radius=0.0)
    s.run(seconds=3.0)
    assert s.positions[0, 0] > 1.2


# scripted robots ----------------------------------------------------------------------------------

def test_a_scripted_robot_follows_its_waypoints_and_its_program_still_runs():
    path = [(0.0, 0.0, 0.0), (1.0, 0.4, 0.0), (2.0, 0.4, 0.3)]
    s = swarm("(mov (tup 0.5 0.5))", [[5.0, 5.0], [3.0, 3.0]], drive=[(0, path)])
    assert s.positions[0].tolist() == [0.0, 0.0]  # it starts at its first waypoint
    seen = []
    s.run(seconds=3.0, every=0.5, callback=lambda sw: seen.append((round(sw.time, 3), *sw.positions[0].tolist())))
    want = {0.5: (0.2, 0.0), 1.0: (0.4, 0.0), 1.5: (0.4, 0.15), 2.0: (0.4, 0.3), 3.0: (0.4, 0.3)}
    for t, x, y in seen:
        if t in want:
            np.testing.assert_allclose((x, y), want[t], atol=1e-5, err_msg=f"t={t}")
    np.testing.assert_allclose(s.velocity[0], [0.5, 0.5])  # its program ran; its mov moved nothing
    assert s.positions[1, 0] > 3.5  # the other robot obeys its mov


def test_a_script_faster_than_the_robot_is_followed_at_top_speed():
    s = swarm("0", [[0.0, 0.0]], drive=[(0, [(0.0, 0.0, 0.0), (1.0, 2.0, 0.0)])], max_speed=1.0)
    s.run(seconds=1.0)
    np.testing.assert_allclose(s.positions[0], [1.0, 0.0], atol=1e-4)
    s.run(seconds=2.0)  # it catches up, then stays at the last waypoint
    np.testing.assert_allclose(s.positions[0], [2.0, 0.0], atol=1e-4)


def test_a_scripted_robot_is_stopped_by_walls_and_robots():
    s = swarm("0", [[0.0, 0.0], [0.6, 0.0]], drive=[(0, [(0.0, 0.0, 0.0), (2.0, 1.0, 0.0)])])
    s.run(seconds=2.0)
    assert 0.2 <= float(s.positions[1, 0] - s.positions[0, 0]) < 0.2 + 0.5 * TICK + 1e-6
    assert s.bump[0] == 1.0


def test_bad_scripts_are_refused_with_the_reason():
    import pytest

    for drive, message in [([(5, [(0, 0, 0)])], "robot id"), ([(0, [(0, 0, 0)]), (0, [(0, 1, 1)])], "two scripts"),
                           ([(0, [(1, 0, 0), (1, 1, 1)])], "increase"), ([(0, [])], "waypoints"),
                           ([(0, [(0, float("nan"), 0)])], "finite"), ([(0, [(-1, 0, 0)])], "from 0"),
                           ([3], "each entry")]:
        with pytest.raises(ValueError, match=message):
            swarm("0", [[0.0, 0.0], [1.0, 1.0]], drive=drive)


def test_a_move_into_a_wall_at_an_angle_slides_along_it():
    s = swarm("(mov (tup 0.3 0.4))", [[1.0, 1.0]], arena=(0, 0, 5, 1.2), radius=0.1, max_speed=1.0)
    s.run(seconds=2.0)
    x, y = s.positions[0]
    assert math.isclose(float(y), 1.1, abs_tol=0.4 * TICK + 1e-6)  # against the top wall
    assert float(x) > 1.0 + 0.3 * 1.5  # and still going along it at its x speed
    assert s.bump[0] == 1.0


def test_a_move_into_a_robot_at_an_angle_slides_around_it():
    # robot 0 drives along x; robot 1 stands a little to the side of its path
    s = swarm("(mov (if (= (id) 0) (tup 0.4 0) (tup 0 0)))", [[0.0, 0.0], [1.0, 0.05]], radius=0.1)
    s.run(seconds=5.0)
    assert s.positions[0, 0] > 1.5  # it got past
    assert s.positions[1].tolist() == [1.0, np.float32(0.05)]
    assert pair_gaps(s.positions).min() >= 0.2 - 1e-6


def test_a_robot_stopped_dead_by_robots_turns_aside_and_gets_past():
    """Head on into a robot in its way: without turning aside it would press on it for ever."""
    s = swarm("(mov (if (= (id) 0) (tup 0.4 0) (tup 0 0)))", [[0.0, 0.0], [1.0, 0.0]], radius=0.1)
    s.run(seconds=8.0)
    assert s.positions[0, 0] > 1.2 and s.positions[1].tolist() == [1.0, 0.0]
    assert pair_gaps(s.positions).min() >= 0.2 - 1e-6


def test_walls_alone_never_turn_a_robot_aside():
    s = swarm("(mov (tup 0.5 0))", [[1.0, 1.0]], arena=(0, 0, 2, 2), radius=0.1)
    s.run(seconds=5.0)
    assert float(s.positions[0, 1]) == 1.0 and 1.9 - 0.5 * TICK <= float(s.positions[0, 0]) <= 1.9


def test_a_goal_too_fast_to_square_moves_at_top_speed():
    s = swarm("(mov (tup 1e20 -1e20))", [[0.0, 0.0]], max_speed=0.5)
    s.run(seconds=1.0)  # moving from the first tick (the goal is set at t = 0)
    np.testing.assert_allclose(s.positions[0], [0.5 / math.sqrt(2), -0.5 / math.sqrt(2)], atol=1e-4)


def _turned(goal: str, seconds: float, **kw) -> float:
    """How far robot 0 turned in `seconds` after its first round, holding the velocity goal."""
    s = swarm(f"(mov {goal})", [[0.0, 0.0]], **kw)
    s.run(seconds=TICK)  # the first round sets the goal; the tick turns it once
    start = float(s.heading[0])
    s.run(seconds=seconds)
    return float(np.angle(np.exp(1j * (float(s.heading[0]) - start))))


def test_a_robot_turns_towards_its_goal_at_the_rate_times_the_sine():
    # the goal stays in the robot's frame, so its angle (and the rate) is the same every tick
    assert math.isclose(_turned("(tup 0 0.3)", 0.5, turn_rate=2.0), 2.0 * 0.5, rel_tol=1e-4)    # left
    assert math.isclose(_turned("(tup 0 -0.3)", 0.5, turn_rate=2.0), -2.0 * 0.5, rel_tol=1e-4)  # right
    assert math.isclose(_turned("(tup 0.3 0.3)", 0.5, turn_rate=2.0), 2.0 * 0.5 * math.sqrt(0.5), rel_tol=1e-4)
    assert _turned("(tup 0.3 0)", 1.0, turn_rate=2.0) == 0.0       # straight ahead
    assert _turned("(tup -0.3 0)", 1.0, turn_rate=2.0) == 0.0      # straight behind: the unstable balance
    assert _turned("(tup 0 0.3)", 1.0) == 0.0                      # turn_rate 0, the default
    assert _turned("(tup 0 0.3)", 1.0, turn_rate=2.0, max_speed=0.0) == 0.0   # it cannot move


def test_turning_keeps_headings_wrapped_and_moves_along_the_goal():
    s = swarm("(mov (tup 0 0.2))", [[0.0, 0.0]], turn_rate=3.0, heading=3.0)
    for _ in range(40):
        s.run(seconds=0.1)
        assert -np.float32(np.pi) <= s.heading[0] < np.float32(np.pi)
    # a goal at right angles held while turning at 3 rad/s: a circle of radius 0.2 / 3 about where
    # the robot's left pointed at the start, so the robot stays within 2 radii of where it began
    assert float(np.hypot(*s.positions[0])) <= 2 * 0.2 / 3.0 + 1e-3


def test_robots_told_to_move_where_they_cannot_are_warned_of_once():
    import warnings

    import pytest

    prog = protoswarm.compile("(mov (tup 0.1 0))")
    still = protoswarm.Swarm(prog, protoswarm.layouts.grid(4), comm_range=2.0)   # the older form: max_speed 0
    with pytest.warns(protoswarm.ProtoswarmWarning, match="max_speed is 0, so none moves") as said:
        still.run(3)
        still.run(3)
    assert len(said) == 1 and (still.positions == protoswarm.layouts.grid(4)).all()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        moving = protoswarm.Swarm(prog, protoswarm.layouts.grid(4), comm_range=2.0, max_speed=0.5)
        moving.run(3)
        assert (moving.positions[:, 0] > protoswarm.layouts.grid(4)[:, 0]).all()
        protoswarm.Swarm(protoswarm.compile("(mov (tup 0 0))"), protoswarm.layouts.grid(4)).run(3)  # no move asked


def test_psc_sim_says_once_that_robots_cannot_move(tmp_path):
    import subprocess
    import sys

    r = subprocess.run([sys.executable, "-m", "protoswarm.compiler.psc", "sim", "-e", "(mov (tup 0.1 0))",
                        "--robots", "4", "--rounds", "5", "--max-speed", "0", "--quiet"],
                       capture_output=True, text=True, cwd=tmp_path)
    assert r.returncode == 0
    assert r.stderr.splitlines() == ["psc: warning: robots called mov, but the world's max_speed is 0, so none "
                                     "moves: give max_speed (Swarm(program, positions, max_speed=0.5), psc sim "
                                     "--max-speed 0.5)"]
