"""Every number a user gives the simulator (issue 11): psc sim's and psc experiment's options, World's
fields, Swarm's arguments, CSV layouts and scenario files. Each is checked by one rule that knows
its C type and range (sim/world.py: RULES and RUN; docs/simulator.md has the table), whatever its
size (a 400-digit integer, one beyond Python's 4300-digit limit), and a refusal is one line naming
the option, the file and key, or the field, exit status 1: never a traceback, never a wrapped or
infinite value that runs with exit status 0."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import protoswarm
from protoswarm.psc import main as psc_main
from protoswarm.sim import binding as binding_module
from protoswarm.sim import layouts
from protoswarm.sim import scenario as scn
from protoswarm.sim import swarm as swarm_module
from protoswarm.sim.cli import options
from protoswarm.sim.rules import MAX_TIME, FieldError, show
from protoswarm.sim.world import RULES, RUN, World

BIG = "1" + "0" * 400          # a 401-digit integer
HUGE = "1" + "0" * 5000        # beyond Python's 4300 digits for int <-> str
TWO = [[0.0, 0.0], [1.0, 0.0]]
SEED = "a whole number from 0 to 4294967295"


def psc_sim(capsys, argv: list[str], robots: str = "2") -> tuple[int, str, str]:
    capsys.readouterr()
    length = [] if any(a.startswith("--seconds") for a in argv) else ["--rounds", "1"]
    rc = psc_main(["sim", "-e", "(id)", "--layout", "line", "--robots", robots, *length, *argv])
    out = capsys.readouterr()
    return rc, out.out, out.err


def refused(capsys, argv: list[str], message: str, robots: str = "2") -> None:
    rc, out, err = psc_sim(capsys, argv, robots)
    assert (rc, out, err) == (1, "", f"psc: error: {message}\n")


# each numeric option of psc sim, and what its rule is: a whole number of a C type's range, a float32
# (lengths, speeds, headings), 32-bit microseconds (durations), or 64-bit world time (moments)
WHOLE = {"--seed": (0, 4294967295), "--rounds": (0, 2 ** 53), "--every": (1, 2 ** 53),
         "--threads": (1, 4294967295), "--budget": (1, 4294967295), "--nbr-capacity": (1, 16777215),
         "--robots": (1, 4294967294), "--history": (1, 65536)}
FLOAT32 = {"--spacing": "a positive finite number up to 3.40282e+38 (float32)",
           "--comm-range": "a non-negative finite number up to 3.40282e+38 (float32)",
           "--loss-growth": "a non-negative finite number up to 3.40282e+38 (float32)",
           "--noise": "a non-negative finite number up to 3.40282e+38 (float32)",
           "--radius": "a non-negative finite number up to 3.40282e+38 (float32)",
           "--max-speed": "a non-negative finite number up to 3.40282e+38 (float32)",
           "--turn-rate": "a non-negative finite number up to 3.40282e+38 (float32)",
           "--skin": "a non-negative finite number up to 3.40282e+38 (float32)",
           "--heading": "random, zero or a number of radians up to 3.40282e+38 in size (float32)"}
BOUNDED = {"--loss": "a non-negative finite number at most 1", "--jitter": "a non-negative finite number below 1",
           "--drift": "a non-negative finite number below 0.5"}
SECONDS32 = {flag: f"a {kind} finite number of seconds up to 4294.97" for flag, kind in
             (("--period", "positive"), ("--tick", "positive"), ("--timeout", "positive"),
              ("--delay", "non-negative"))}
MOMENTS = {"--phase": "random, zero or a non-negative number of seconds up to 9.0072e+09",
           "--seconds": "a positive finite number of seconds up to 9.0072e+09"}
NUMERIC = {**{k: f"a whole number from {lo} to {hi}" for k, (lo, hi) in WHOLE.items()}, **FLOAT32, **BOUNDED,
           **SECONDS32, **MOMENTS}


def test_every_plain_option_of_psc_sim_is_in_the_table():
    """A new numeric option must say its rule here (and in docs/simulator.md)."""
    plain = {options._flag(dest) for dest, (_, parse) in options.OPTIONS.items() if parse is options._plain}
    assert plain - {"--layout", "--order"} == set(NUMERIC)
    assert set(RUN) == {"seed", "rounds", "seconds", "every"}


@pytest.mark.parametrize("flag", sorted(NUMERIC))
@pytest.mark.parametrize("text, shown", [(BIG, "a 401-digit number"), (HUGE, "a 5001-digit number"),
                                         ("-" + BIG, "a negative 401-digit number"), ("nan", "nan"),
                                         ("inf", "inf"), ("1e39", "1e+39")])
def test_every_numeric_option_refuses_what_its_type_cannot_hold(capsys, flag, text, shown):
    refused(capsys, [f"{flag}={text}"], f"{flag} must be {NUMERIC[flag]}, got {shown}")


@pytest.mark.parametrize("flag", sorted(WHOLE))
def test_whole_number_options_refuse_fractions_and_their_ends_plus_one(capsys, flag):
    lo, hi = WHOLE[flag]
    refused(capsys, [flag, "1.5"], f"{flag} must be a whole number from {lo} to {hi}, got 1.5")
    refused(capsys, [f"{flag}={hi + 1}"], f"{flag} must be a whole number from {lo} to {hi}, got {hi + 1}")
    if lo > 0:
        refused(capsys, [flag, str(lo - 1)], f"{flag} must be a whole number from {lo} to {hi}, got {lo - 1}")


def test_the_seed_is_a_uint32_and_never_wraps(capsys):
    refused(capsys, ["--seed", "4294967296"], f"--seed must be {SEED}, got 4294967296")
    refused(capsys, ["--seed=-1"], f"--seed must be {SEED}, got -1")
    rc, out, _ = psc_sim(capsys, ["--seed", "4294967295", "--json", "-"])
    assert rc == 0 and json.loads(out)["seed"] == 4294967295
    for bad in (-1, 2 ** 32, 1.5, True, "3"):
        with pytest.raises(FieldError, match=f"^seed must be {SEED}, got {show(bad)}$"):
            protoswarm.Swarm(protoswarm.compile("(id)"), World(layout=TWO), seed=bad)


def test_float32_values_never_become_inf(capsys):
    """Finite in float64, beyond float32: once inf positions with exit status 0."""
    refused(capsys, ["--spacing", "1e39"], f"--spacing must be {FLOAT32['--spacing']}, got 1e+39")
    # a spacing float32 holds that puts a robot beyond it: the layout's own check, naming spacing
    refused(capsys, ["--spacing", "1e37"], "--spacing must keep the layout within float32 (positions up to "
            "3.40282e+38 in size): 1e+37 puts robot 35 at (3.5e+38, 0)", robots="40")
    refused(capsys, ["--obstacle", "circle:1e39,0,1"], "--obstacle circle:1e39,0,1: must be a circle [x, y, r] or a "
            "rectangle [x0, y0, x1, y1], each up to 3.40282e+38 in size (float32), got [1e+39, 0, 1]")
    refused(capsys, ["--arena=0,0,1e39,1"], "--arena must be four numbers x0, y0, x1, y1, each up to 3.40282e+38 in "
            "size (float32), got [0, 0, 1e+39, 1]")
    with pytest.raises(FieldError, match=r"layout must be a list of \[x, y\] positions, each finite and up to "
                       r"3\.40282e\+38 in size \(float32\): item 1 is \[1e\+39, 0\]$"):
        World(layout=[[0, 0], [1e39, 0]])
    with pytest.raises(FieldError, match="drive item 0 must have waypoints that are finite and up to 3.40282e"):
        World(layout=TWO, drive=[(0, [(0, 1e39, 0)])])


def test_moments_are_world_time_up_to_2_to_the_53_microseconds(capsys):
    """--phase 1e18 was ignored (its microseconds wrapped uint64); a phase the clock holds is kept."""
    refused(capsys, ["--phase", "1e18"], f"--phase must be {MOMENTS['--phase']}, got 1e+18")
    refused(capsys, ["--fail", "1e300:0"], "--fail 1e300:0: must have a time that is a non-negative finite number "
            "of seconds up to 9.0072e+09, got 1e+300")
    s = protoswarm.Swarm(protoswarm.compile("(id)"), World(layout=TWO, phase=1e9))
    assert s._a["next_us"].tolist() == [10 ** 15] * 2
    assert MAX_TIME == 2 ** 53 / 1e6


def test_a_run_must_end_within_the_clock(capsys, tmp_path):
    """rounds x period (or seconds) must end by 2^53 us: refused before the run, naming what set it."""
    refused(capsys, ["--period", "4000", "--rounds", "3000000"], "--rounds must end the run within the simulator's "
            "clock, 9.0072e+09 s of world time (about 285 years): 3000000 rounds of 4000 s from 0 s end at 1.2e+10 s")
    doc = tmp_path / "long.json"
    doc.write_text(json.dumps({"expr": "(id)", "robots": 2, "period": 4000, "rounds": 3000000}))
    capsys.readouterr()
    assert psc_main(["sim", "--scenario", str(doc)]) == 1
    assert capsys.readouterr().err.startswith(f"psc: error: {doc}: 'rounds' must end the run within the simulator's")
    s = protoswarm.Swarm(protoswarm.compile("(id)"), World(layout=TWO))
    for kw, message in [({"rounds": 1e20}, "rounds must end the run"), ({"seconds": 1e300}, "seconds must end"),
                        ({"rounds": 10 ** 400}, "rounds must be a non-negative finite number, got a 401-digit"),
                        ({"rounds": True}, "rounds must be a non-negative finite number, got true"),
                        ({"rounds": -1}, "rounds must be a non-negative finite number, got -1")]:
        with pytest.raises(FieldError, match=f"^{message}"):
            s.run(**kw)
    assert s.ticks == 0


class Stop(Exception):
    pass


def test_a_long_run_steps_the_c_world_in_chunks_its_uint32_tick_count_holds(monkeypatch):
    """run(1e10) and --rounds 4294967295 overflowed ps_world_run's uint32 ticks (OverflowError)."""
    s = protoswarm.Swarm(protoswarm.compile("(id)"), World(layout=TWO, max_speed=0.0))
    asked = []

    class Lib:
        def __getattr__(self, name):
            return getattr(swarm_module.lib, name)

        def ps_world_run(self, w, ticks):
            asked.append(ticks)
            raise Stop

    monkeypatch.setattr(swarm_module, "lib", Lib())
    with pytest.raises(Stop):
        s.run(1e10)
    assert asked == [0xFFFFFFFF]  # the end is 4e10 ticks away


def test_period_4000_runs_and_names_no_internal_field(capsys):
    """The default timeout is derived (3 periods): once checked as if given ("timeout must be ..."),
    now capped at what the C's 32-bit microseconds hold (docs/simulator.md)."""
    rc, out, err = psc_sim(capsys, ["--period", "4000"])
    assert (rc, err) == (0, "") and "2 robots, 1 rounds" in out
    s = protoswarm.Swarm(protoswarm.compile("(id)"), World(layout=TWO, period=4000))
    assert int(s._w.timeout_us) == 0xFFFFFFFF


def test_the_api_is_not_lenient():
    for field, value, message in [
            ("arena", -5, r"arena must be \[x0, y0, x1, y1\] or a positive side up to 3\.40282e\+38 \(float32\), "
             "got -5"),
            ("arena", math.nan, "arena must be .* got nan"), ("arena", True, "arena must be four numbers"),
            ("robots", 10.5, "robots must be a whole number from 1 to 4294967294, got 10.5"),
            ("robots", True, "robots must be a whole number from 1 to 4294967294, got true"),
            ("comm_range", True, "comm_range must be a non-negative finite number .* got true"),
            ("period", [True, 0.1], "period must be one value or a list of one number per robot"),
            ("layout", [[True, False]], r"layout must be a list of \[x, y\] positions, got \[\[true, false\]\]"),
            ("threads", 10 ** 400, "threads must be a whole number from 1 to 4294967295, got a 401-digit number")]:
        with pytest.raises(FieldError, match=f"^{message}"):
            World(**{"layout": TWO, field: value})
    s = protoswarm.Swarm(protoswarm.compile("(id)"), World(layout=TWO))
    for i in (-1, 2):
        with pytest.raises(IndexError, match=fr"^no robot {i}: the swarm has 2 robots \(ids 0\.\.1\)$"):
            s.value(i)
        with pytest.raises(IndexError, match=f"^no robot {i}: "):
            s.neighbours(i)
    for bad in (1.0, True, "1"):
        with pytest.raises(TypeError, match=r"^a robot id is a whole number \(an int\), got "):
            s.value(bad)
    assert s.value(np.int64(1)) == 0.0
    with pytest.raises(TypeError, match=r"^a probe is a name or an id \(an int\), got true$"):
        s.probe(True)
    with pytest.raises(FieldError, match="^every must be a positive finite number, got 0$"):
        s.run(1, every=0, callback=lambda _: None)


def test_robot_id_ranges_are_checked_without_a_list(capsys):
    """--fail 1:0-1000000000 allocated a billion ids (killed, or MemoryError and 'psc sim:')."""
    refused(capsys, ["--fail", "1:0-1000000000"], "--fail 1:0-1000000000: names robot id 1000000000, but there are "
            "2 robots (ids 0..1)")
    text = "1:1:0-" + BIG
    refused(capsys, ["--button", text], f"--button {text[:160]}... (407 characters): names robot id a 401-digit "
            "number, beyond the largest id a swarm can have (4294967293)")
    w = World(robots=200000, events=[(1, "fail", range(0, 100000))], layout="random")
    assert w.events[0][2] == (range(0, 100000),)  # a long run stays a range ...
    assert World(events=[(1, "fail", range(2, 5))]).events[0][2] == (2, 3, 4)  # ... a short one is its ids


def test_messages_that_list_values_list_a_few():
    """A million bad ids was a multi-megabyte one-line message."""
    with pytest.raises(FieldError) as e:
        World(layout=TWO, events=[(1, "fail", [-1] * 10 ** 6)])
    assert str(e.value) == ('events item 0 must name its robots as an id, a list of ids, "all" or a fraction in '
                            '[0, 1], got -1')
    with pytest.raises(FieldError) as e:
        World(layout=TWO, obstacles=[list(range(10 ** 6))])
    assert str(e.value).endswith("got [0, 1, 2, 3, 4, 5, ... and 999994 more]")
    assert show("x" * 10 ** 6) == repr("x" * 40) + "... (1000000 characters)"
    assert show([[[[[[1]]]]]]) == "[[[[[...]]]]]"


def test_long_option_text_is_cut_in_messages(capsys):
    text = "circle:" + ",".join(["1"] * 100000)
    rc, _, err = psc_sim(capsys, ["--obstacle", text])
    assert rc == 1 and err.startswith("psc: error: --obstacle circle: takes 3 numbers, got 'circle:1,1,1") and \
        len(err) < 200


def test_no_memory_names_the_robots_and_what_they_need(capsys, monkeypatch):
    def refuse(size):
        raise MemoryError(f"Unable to allocate {size} bytes")

    monkeypatch.setattr(binding_module, "_aligned", refuse)  # the binding allocates the swarm's arrays
    rc, _, err = psc_sim(capsys, [], robots="1000")
    assert rc == 1 and err.startswith("psc: error: no memory for 1,000 robots (their VM states alone take ")
    assert "bytes a robot; docs/simulator.md has the memory a robot needs): Unable to allocate" in err


# CSV layouts ------------------------------------------------------------------------------------

@pytest.mark.parametrize("text, robots", [
    ("x,y\n0,0\n1,1\n", 2),                    # a header: no field is a number
    ("X , Y\n0,0\n", 1),
    ("\ufeff0,0\n1,1\n", 2),                   # a byte-order mark loses no robot
    ("\ufeffx,y\n0,0\n", 1),
    ("# robots\n\n0,0\n  \n# more\n1,1\n", 2),  # comments and blank lines
    ("0,0\r\n1,1\r\n", 2),
])
def test_csv_layouts_that_read(tmp_path, text, robots):
    path = tmp_path / "l.csv"
    path.write_bytes(text.encode("utf-8"))
    assert len(layouts.from_csv(path)) == robots


@pytest.mark.parametrize("text, message", [
    ("0,O\n1,1\n2,2\n", "l.csv:1: y is not a number: 'O'"),       # not a header: dropped a robot before
    ("x,y\nx,y\n0,0\n", "l.csv:2: x is not a number: 'x'"),       # one header at most
    ("0,0\n1,2,3\n", "l.csv:2: expected 2 numbers 'x,y', got 3 fields: '1,2,3'"),
    ("0,0\n1\n", "l.csv:2: expected 2 numbers 'x,y', got 1 fields: '1'"),
    ("0,0\n1,1,\n", "l.csv:2: expected 2 numbers 'x,y', got 3 fields: '1,1,'"),
    ("0,0\n1e39,0\n", "l.csv:2: x must be at most 3.40282e+38 in size (float32), got 1e+39"),
    ("0,0\n0,-" + BIG + "\n", "l.csv:2: y must be finite, got -inf"),
    ("0,0\nnan,0\n", "l.csv:2: x must be finite, got nan"),
    ("x,y\n", "l.csv: no positions (expected one 'x,y' line per robot)"),
    ("0," + "9" * 100000 + "x\n", "l.csv:1: y is not a number: '" + "9" * 40 + "'... (100001 characters)"),
])
def test_csv_layouts_that_do_not_read_say_where(tmp_path, monkeypatch, capsys, text, message):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "l.csv").write_text(text, encoding="utf-8")
    with pytest.raises(layouts.LayoutError) as e:
        layouts.from_csv("l.csv")
    assert str(e.value) == message
    capsys.readouterr()
    assert psc_main(["sim", "-e", "(id)", "--rounds", "1", "--layout", "l.csv"]) == 1
    assert capsys.readouterr().err == f"psc: error: --layout {message}\n"


def test_waypoint_files_follow_the_same_rules(tmp_path):
    path = tmp_path / "w.csv"
    path.write_text("t,x,y\n0,0,0\n1,1e39,0\n")
    with pytest.raises(layouts.LayoutError, match=r"w\.csv:3: x must be at most 3\.40282e\+38 in size"):
        layouts.path_from_csv(path)


# scenario files ---------------------------------------------------------------------------------

def load_error(tmp_path, text: str | bytes) -> str:
    path = tmp_path / "s.json"
    path.write_bytes(text if isinstance(text, bytes) else text.encode("utf-8"))
    with pytest.raises(scn.ScenarioError) as e:
        scn.load(path)
    return str(e.value).replace(str(path), "s.json")


@pytest.mark.parametrize("text, message", [
    ('{"expr": "(id)", "arena": ' + "[" * 100000 + "]" * 100000 + "}",
     "s.json: lists or objects nested too deeply for Python's JSON reader (a scenario needs a few levels)"),
    ('{"seed": ' + HUGE + "}", f"s.json: 'seed' must be {SEED}, got a 5001-digit number"),
    ('{"robots": ' + BIG + "}", "s.json: 'robots' must be a whole number from 1 to 4294967294, got a 401-digit number"),
    ('{"comm_range": ' + BIG + "}", "s.json: 'comm_range' must be a non-negative finite number up to 3.40282e+38 "
     "(float32), got a 401-digit number"),
    ('{"period": [0.1, ' + BIG + "]}", "s.json: 'period' item 1 must be a positive finite number of seconds up to "
     "4294.97, got a 401-digit number"),
    ('{"seed": 4294967296}', f"s.json: 'seed' must be {SEED}, got 4294967296"),
    ('{"phase": 1e18}', f"s.json: 'phase' must be {MOMENTS['--phase']}, got 1e+18"),
    ('{"loss": NaN}', "s.json: 'loss' must be a non-negative finite number at most 1, got nan"),
    ('{"loss": 1e400}', "s.json: 'loss' must be a non-negative finite number at most 1, got inf"),
    ('{"robots": 2, "robots": 3}', "s.json: the key 'robots' is given twice in one object"),
    ('{"metrics": {"m": {"mean": "output"}, "m": {"mean": "output"}}}', "s.json: the key 'm' is given twice in "
     "one object"),
    ('{"events": [[1, "fail", ' + BIG + "]]}", "s.json: 'events' item 0 must name its robots as an id, a list of "
     'ids, "all" or a fraction in [0, 1], got inf'),   # a bare number is a fraction here
    ('{"layout": [[0, ' + BIG + "]]}", "s.json: 'layout' must be a list of [x, y] positions, each finite and up to "
     "3.40282e+38 in size (float32): item 0 is [0, a 401-digit number]"),
    ('{"robots": "2"}', "s.json: 'robots' must be a whole number from 1 to 4294967294, got '2'"),
    ('{"robtos": 2}', "s.json: unknown key 'robtos' (did you mean 'robots'?)"),
    ('{"' + "k" * 10000 + '": 2}', "s.json: unknown key " + repr("k" * 40) + "... (10000 characters) (keys: "),
    ('{"metrics": {"m": {"count": "output", "equals": "x"}}}', "s.json: 'metrics': metric 'm': equals must be a "
     "finite number, got 'x'"),
    ('{"metrics": {"m": {"count": 5}}}', "s.json: 'metrics': metric 'm': must name \"output\" or a probe, got 5"),
    ('{"metrics": {"m": {"error": "output", "distance_to": [' + BIG + "]}}}", "s.json: 'metrics': metric 'm': names "
     "robot id a 401-digit number, beyond the largest id a swarm can have (4294967293)"),
    ('{"metrics": {"m": {"error": "output", "distance_to": "all"}}}', "s.json: 'metrics': metric 'm': must have a "
     "distance_to that is a list of robot ids, got 'all'"),
])
def test_bad_scenarios_are_one_line_naming_the_file_and_key(tmp_path, text, message):
    assert load_error(tmp_path, text).startswith(message)


def test_a_scenario_may_start_with_a_byte_order_mark(tmp_path):
    path = tmp_path / "s.json"
    path.write_bytes(b'\xef\xbb\xbf{"expr": "(id)", "robots": 2}')
    assert scn.load(path).fields == {"robots": 2}


def test_a_metric_of_a_missing_probe_is_the_scenarios_error_before_the_run(tmp_path, capsys):
    doc = tmp_path / "m.json"
    doc.write_text(json.dumps({"expr": "(id)", "robots": 2, "rounds": 1, "metrics": {"m": {"mean": "nope"}}}))
    capsys.readouterr()
    assert psc_main(["sim", "--scenario", str(doc), "--csv", str(tmp_path / "t.csv")]) == 1
    out = capsys.readouterr()
    assert out.err == f"psc: error: {doc}: 'metrics': metric 'm': no probe named 'nope' (the program's probes: none)\n"
    assert out.out == "" and not (tmp_path / "t.csv").exists()
    doc.write_text(json.dumps({"expr": "(id)", "robots": 2, "rounds": 1,
                               "metrics": {"e": {"error": "output", "distance_to": [5]}}}))
    assert psc_main(["sim", "--scenario", str(doc)]) == 1
    assert capsys.readouterr().err == (f"psc: error: {doc}: 'metrics': metric 'e': measures the distance to robot 5, "
                                       "but there are 2 robots (ids 0..1)\n")


def test_a_scenarios_layout_file_error_names_the_scenario_and_key(tmp_path, capsys):
    doc = tmp_path / "l.json"
    doc.write_text(json.dumps({"expr": "(id)", "layout": "none.csv", "rounds": 1}))
    capsys.readouterr()
    assert psc_main(["sim", "--scenario", str(doc)]) == 1
    assert capsys.readouterr().err == (f"psc: error: {doc}: 'layout' {tmp_path / 'none.csv'}: cannot read: "
                                       "No such file or directory\n")


def test_metric_option_json_is_read_as_a_scenarios(capsys):
    refused(capsys, ["--metric", 'm={"mean": "output", "mean": "output"}'],
            "--metric m: SPEC: the key 'mean' is given twice in one object")
    refused(capsys, ["--metric", "m=" + "[" * 100000], "--metric m: SPEC: lists or objects nested too deeply for "
            "Python's JSON reader (a scenario needs a few levels)")


def test_each_world_field_and_run_key_has_a_rule():
    """docs/simulator.md's table lists these; a field without a rule would go unchecked."""
    import dataclasses

    assert {f.name for f in dataclasses.fields(World)} == set(RULES)
    for name, rule in {**RULES, **RUN}.items():  # no rule lets a huge integer through, or fails on it
        if name in ("layout", "sync", "obstacles", "lights", "buttons", "events", "drive"):
            continue
        with pytest.raises(Exception) as e:
            rule(10 ** 5000)
        assert type(e.value).__name__ == "Bad", (name, e.value)


def test_a_scenarios_per_robot_values_checked_against_its_csv_layout_name_the_file(tmp_path, capsys):
    """The count of a .csv layout is known only when the run starts: the error still names the file."""
    (tmp_path / "two.csv").write_text("x,y\n0,0\n1,0\n")
    doc = tmp_path / "d.json"
    doc.write_text(json.dumps({"expr": "(id)", "layout": "two.csv", "rounds": 1, "drift": [0.1, 0.2, 0.3]}))
    capsys.readouterr()
    assert psc_main(["sim", "--scenario", str(doc)]) == 1
    assert capsys.readouterr().err == f"psc: error: {doc}: 'drift' must have one value per robot (2), got 3\n"


def test_integers_of_any_length_are_read_fast_and_shown_by_their_digits():
    from protoswarm.sim.rules import integer

    assert show(integer("9" * 999_999)) == "a 999999-digit number"
    assert show(integer("-" + "1" * 5000)) == "a negative 5000-digit number"
    assert show(integer("1" * 5_000_000)) == "a number of more than 1,000,000 digits"
    assert integer(" 42 ") == 42


def _values(rng: np.random.Generator, depth: int = 0):
    """A value of any kind a caller might pass: numbers of every size and kind, text, None, nested
    lists, ranges, arrays."""
    kind = rng.integers(0, 12 if depth < 3 else 7)
    if kind == 0:
        return int(rng.choice([-1, 1])) * 10 ** int(rng.integers(0, 500)) + int(rng.integers(-3, 4))
    if kind == 1:
        return float(rng.choice([math.nan, math.inf, -math.inf, 1e39, -1e39, 3.5e38, 5e-324, -0.0, 0.5, 1.0,
                                 2.0 ** 53, 2.0 ** 32, 4294.967295, 9.1e9, rng.normal() * 10 ** rng.integers(0, 300)]))
    if kind == 2:
        return bool(rng.integers(0, 2))
    if kind == 3:
        return rng.choice(np.array([np.int64(3), np.float32(2.5), np.bool_(True), np.uint32(7)], dtype=object))
    if kind == 4:
        return str(rng.choice(["all", "random", "zero", "disk", "x.csv", "", "1", "nan", "fail", "circle"]))
    if kind == 5:
        return None
    if kind == 6:
        return int(rng.integers(0, 5))
    if kind == 7:
        return range(int(rng.integers(-2, 3)), int(rng.integers(-2, 1000)) * 10 ** int(rng.integers(0, 30)))
    if kind == 8:
        return np.asarray(rng.normal(size=tuple(rng.integers(0, 4, size=int(rng.integers(0, 3))))) *
                          10.0 ** int(rng.integers(0, 40)))
    if kind == 9:
        return {"robot": _values(rng, depth + 1), "path": _values(rng, depth + 1)}
    return [_values(rng, depth + 1) for _ in range(int(rng.integers(0, 5)))]


def test_no_value_of_any_kind_makes_a_rule_fail_other_than_by_refusing():
    """A deterministic fuzz of every World rule, every run rule, World() and select(): a value is
    normalised or refused (Bad, FieldError); nothing else is raised, and every message is short."""
    from protoswarm.sim.rules import Bad
    from protoswarm.sim.world import select

    rng = np.random.default_rng(11)
    for name, rule in {**RULES, **RUN}.items():
        for _ in range(300):
            v = _values(rng)
            try:
                rule(v)
            except Bad as e:
                assert len(str(e)) < 400, (name, str(e)[:100])
            try:
                World(**{"layout": TWO, name: v}) if name in RULES else None
            except FieldError as e:
                assert len(str(e)) < 400, (name, str(e)[:100])
    for _ in range(2000):
        try:
            select(_values(rng), 5, np.random.default_rng(0))
        except Bad as e:
            assert len(str(e)) < 400


def test_what_the_fuzzing_above_found(capsys):
    """Regressions: a range (or a list holding one) where positions are meant was filled in by numpy
    (MemoryError); a 0-d array where a list is meant; --seed=-- (argparse gives an empty list) was
    ignored; a percentage of a huge integer overflowed; '--100' read as -100."""
    from protoswarm.sim.rules import integer

    for v in (range(0, 10 ** 15), [range(0, 10 ** 12)]):
        with pytest.raises(FieldError, match=r"^layout must be a list of \[x, y\] positions, got "):
            World(layout=v)
    with pytest.raises(FieldError, match="^obstacles must be a list, got 3.0$"):
        World(obstacles=np.array(3.0))
    refused(capsys, ["--seed=--"], "--seed needs a value")
    refused(capsys, ["--revive", f"1:{BIG}%"], '--revive 1:' + (BIG + "%")[:158] + '... (404 characters): must '
            'name its robots as an id, a list of ids, "all" or a fraction in [0, 1], got inf')
    with pytest.raises(ValueError):
        integer("--100")


def test_every_of_any_size_is_refused_or_runs():
    s = protoswarm.Swarm(protoswarm.compile("(id)"), World(layout=TWO))
    calls = []
    assert s.run(2, every=1.7e308, callback=calls.append) == 0 and calls == []  # past the run: never called
    with pytest.raises(FieldError, match="^every must be at least a microsecond of world time, got 1e-09$"):
        s.run(2, every=1e-9, callback=calls.append)


@pytest.mark.parametrize("data, message", [
    (b'{"robots": 3, "events": [[1, "fail", [1000000000000000000000]]]}',
     "'events' item 0 names robot id a 22-digit number, beyond the largest id a swarm can have (4294967293)"),
    (b'{"robots": 3, "events": [[1, "fail", [1e400]]]}', "'events' item 0 must name its robots as an id, a list of "
     'ids, "all" or a fraction in [0, 1], got inf'),
    (b'{"robots": ' + b"[" * 100000 + b"]" * 100000 + b"}", "lists or objects nested too deeply"),
])
def test_the_scenario_fuzzers_crashes_are_one_line_errors(tmp_path, data, message):
    """What the scenario harness (tests/fuzz/py/scenario.py) found: OverflowErrors and a
    RecursionError, now a ScenarioError naming the file and key."""
    assert load_error(tmp_path, data).startswith(f"s.json: {message}")
