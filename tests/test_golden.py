"""Golden programs: each tests/golden/*.proto carries its expected results in comments (Wren style)
and runs, compiled, on the native VM through the lockstep runner.

Header comments (anywhere in the file, one per line):

    ; robots: 3                     robots at 0,0 1,0 2,0 ... (default 1, or the layout's count)
    ; layout: 0,0 1,0 2,0           explicit positions; or `grid 9 1.0` (3 x 3, 1 m apart, ids row
                                    by row) or `line 5 1.0` (x = 0, 1, ..., y = 0)
    ; comm-range: 1.5  ; rounds: 10  ; seed: 3  ; period: 0.1  ; max-depth: 16
    ; light: 1 0 0                  sensor values per robot (or one value for all): light button bump
    ; heading: 0 1.5                radians each robot faces (or one for all; default 0)
    ; tolerance: 1e-6               absolute; without it every comparison is exact (float32)
    ; expect: 3                     robot 0's output (a one-robot program)
    ; expect-robot 2: 1.5           robot 2's output
    ; expect-all: 0 1 2             every robot's output, in id order
    ; expect-rounds: 1 2 3          robot 0's output after round 1, 2, 3 (sets rounds)
    ; expect-rgb-all: ...  ; expect-velocity-all: ...  ; expect-probe NAME: ...   (per robot)
    ; expect-status-all: PS_OK PS_ERR_DEPTH   each robot's status (default: all PS_OK)
    ; expect-error 3:5: unknown function      a compile error at line 3, column 5, whose message
                                              contains the text (every error must be listed)

Values are written as Protoswarm literals: numbers, inf, -inf, nan, #t, #f, (tup 1 2), 'symbol.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

import protoswarm
from protoswarm.compiler import CompileErrors

GOLDEN = Path(__file__).parent / "golden"
FILES = sorted(GOLDEN.glob("*.proto"))

_HEADER = re.compile(r"^\s*;+\s*([a-z-]+)(?:\s+(\d+:\d+|[^:\s]+))?\s*:\s*(.*?)\s*$")
_KNOWN = {"robots", "layout", "comm-range", "rounds", "seed", "period", "max-depth", "light", "button",
          "bump", "heading", "tolerance", "expect", "expect-robot", "expect-all", "expect-rounds", "expect-rgb-all",
          "expect-velocity-all", "expect-probe", "expect-status-all", "expect-error"}


# ---- values --------------------------------------------------------------------------------

def _tokens(text: str) -> list[str]:
    return re.findall(r"\(|\)|[^\s()]+", text)


def parse_values(text: str) -> list:
    """The Protoswarm literals in `text`, as floats, symbol names (str) and nested lists."""
    toks = _tokens(text)
    pos = 0

    def one():
        nonlocal pos
        t = toks[pos]
        pos += 1
        if t == "(":
            assert toks[pos] == "tup", f"only (tup ...) is a value, in {text!r}"
            pos += 1
            out = []
            while toks[pos] != ")":
                out.append(one())
            pos += 1
            return out
        if t.startswith("'"):
            return t[1:]
        if t in ("#t", "#f"):
            return 1.0 if t == "#t" else 0.0
        return float(t)

    out = []
    while pos < len(toks):
        out.append(one())
    return out


def _show(v) -> str:
    if isinstance(v, list):
        return "(tup " + " ".join(map(_show, v)) + ")" if v else "(tup)"
    if isinstance(v, str):
        return "'" + v
    return repr(float(np.float32(v)))


def same(actual, expected, tol: float) -> bool:
    if isinstance(expected, list):
        return isinstance(actual, list) and len(actual) == len(expected) and all(
            same(a, e, tol) for a, e in zip(actual, expected))
    if isinstance(expected, str) or isinstance(actual, str):
        return actual == expected
    if isinstance(actual, list):
        return False
    a, e = float(actual), float(np.float32(expected))
    if math.isnan(e) or math.isnan(a):
        return math.isnan(e) and math.isnan(a)
    if math.isinf(e) or tol == 0:
        return a == e
    return abs(a - e) <= tol


# ---- the header ----------------------------------------------------------------------------

class Golden:
    def __init__(self, path: Path):
        self.path = path
        self.text = path.read_text()
        self.headers: list[tuple[str, str | None, str, int]] = []
        for lineno, line in enumerate(self.text.splitlines(), 1):
            m = _HEADER.match(line)
            if m and m.group(1) in _KNOWN:
                self.headers.append((m.group(1), m.group(2), m.group(3), lineno))

    def get(self, key: str, default: str | None = None) -> str | None:
        vals = [v for k, _, v, _ in self.headers if k == key]
        assert len(vals) <= 1, f"{self.path.name}: '{key}' given twice"
        return vals[0] if vals else default

    def all(self, key: str) -> list[tuple[str | None, str, int]]:
        return [(arg, v, ln) for k, arg, v, ln in self.headers if k == key]

    def positions(self) -> np.ndarray:
        layout = self.get("layout")
        robots = self.get("robots")
        if layout is None:
            n = int(robots or 1)
            return np.array([[float(i), 0.0] for i in range(n)], np.float32)
        words = layout.split()
        if words[0] in ("grid", "line"):
            n, step = int(words[1]), float(words[2])
            if words[0] == "line":
                pos = [[i * step, 0.0] for i in range(n)]
            else:
                side = math.isqrt(n)
                assert side * side == n, "a grid layout needs a square count"
                pos = [[(i % side) * step, (i // side) * step] for i in range(n)]
        else:
            pos = [[float(c) for c in w.split(",")] for w in words]
        assert robots is None or int(robots) == len(pos), "robots and layout disagree"
        return np.array(pos, np.float32)


def _per_robot(text: str, n: int) -> np.ndarray:
    vals = [float(v) for v in text.split()]
    if len(vals) == 1:
        vals = vals * n
    assert len(vals) == n, f"{len(vals)} sensor values for {n} robots"
    return np.array(vals, np.float32)


def run_golden(path: Path) -> None:
    g = Golden(path)
    expects = [k for k, *_ in g.headers if k.startswith("expect")]
    assert expects, f"{path.name} states no expectation"
    max_depth = int(g.get("max-depth", "16"))
    errors = g.all("expect-error")
    if errors:
        with pytest.raises(CompileErrors) as info:
            protoswarm.compile(g.text, path.name, max_depth=max_depth)
        got = [(e.span.line, e.span.col, e.message) if e.span else (0, 0, e.message)
               for e in info.value.errors]
        want = []
        for where, msg, _ in errors:
            line, col = (int(x) for x in where.split(":"))
            want.append((line, col, msg))
        unmatched = list(got)
        for line, col, msg in want:
            hit = [x for x in unmatched if x[0] == line and x[1] == col and msg in x[2]]
            assert hit, f"no error '{msg}' at {line}:{col}; got {got}"
            unmatched.remove(hit[0])
        assert not unmatched, f"errors not listed in the file: {unmatched}"
        return

    prog = protoswarm.compile(g.text, path.name, max_depth=max_depth)
    pos = g.positions()
    n = len(pos)
    swarm = protoswarm.Swarm(prog, pos, comm_range=float(g.get("comm-range", "1.5")),
                             seed=int(g.get("seed", "0")), period=float(g.get("period", "0.1")))
    for sensor in ("light", "button", "bump", "heading"):
        if g.get(sensor) is not None:
            getattr(swarm, sensor)[:] = _per_robot(g.get(sensor), n)
    tol = float(g.get("tolerance", "0"))
    rounds_trace = g.get("expect-rounds")
    rounds = int(g.get("rounds", "1"))
    problems: list[str] = []

    def check(what: str, actual, expected) -> None:
        if not same(actual, expected, tol):
            problems.append(f"{what}: expected {_show(expected)}, got {_show(actual)}")

    if rounds_trace is not None:
        trace = parse_values(rounds_trace)
        assert g.get("rounds") is None or rounds == len(trace), "rounds and expect-rounds disagree"
        rounds = len(trace)
        for k, want in enumerate(trace, 1):
            swarm.run(1)
            check(f"robot 0 after round {k}", swarm.value(0), want)
    else:
        swarm.run(rounds)

    statuses = g.get("expect-status-all")
    want_status = statuses.split() if statuses else ["PS_OK"] * n
    assert len(want_status) == n
    got_status = [protoswarm.status_name(int(s)) for s in swarm.status]
    if got_status != want_status:
        problems.append(f"statuses: expected {want_status}, got {got_status}")

    one = g.get("expect")
    if one is not None:
        (want,) = parse_values(one)
        check("robot 0", swarm.value(0), want)
    for arg, text, _ in g.all("expect-robot"):
        (want,) = parse_values(text)
        check(f"robot {arg}", swarm.value(int(arg)), want)

    def rows(arr: np.ndarray) -> list:
        return [[float(x) for x in r] if arr.shape[1] > 1 else float(r[0]) for r in arr]

    table = {"expect-all": [swarm.value(i) for i in range(n)],
             "expect-rgb-all": rows(swarm.rgb), "expect-velocity-all": rows(swarm.velocity)}
    for key, actual in table.items():
        text = g.get(key)
        if text is not None:
            want = parse_values(text)
            assert len(want) == n, f"{key}: {len(want)} values for {n} robots"
            for i in range(n):
                check(f"{key} robot {i}", actual[i], want[i])
    for arg, text, _ in g.all("expect-probe"):
        want = parse_values(text)
        actual = rows(np.asarray(swarm.probe(arg)))
        assert len(want) == n
        for i in range(n):
            check(f"probe {arg} robot {i}", actual[i], want[i])
    assert not problems, f"{path.name}:\n  " + "\n  ".join(problems)


@pytest.mark.parametrize("path", FILES, ids=[p.stem for p in FILES])
def test_golden(path: Path) -> None:
    run_golden(path)


def test_there_are_goldens() -> None:
    assert len(FILES) >= 40


def test_the_checker_itself_can_fail(tmp_path: Path) -> None:
    """A golden with a wrong expectation must fail, so a broken runner cannot pass everything."""
    wrong = tmp_path / "wrong.proto"
    wrong.write_text("; expect: 4\n(+ 1 2)\n")
    with pytest.raises(AssertionError):
        run_golden(wrong)
    wrong.write_text("; expect-error 1:2: unknown function\n(+ 1 2)\n")
    with pytest.raises(BaseException):  # noqa: B017 -- pytest.fail or an assertion
        run_golden(wrong)
    right = tmp_path / "right.proto"
    right.write_text("; expect: (tup 3 'a)\n(tup (+ 1 2) 'a)\n")
    run_golden(right)
