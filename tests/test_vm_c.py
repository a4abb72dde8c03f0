"""The C VM, through tests/c/psvm_check built with AddressSanitizer and UBSan.

Programs are assembled by hand with protoswarm.compiler.asm and written with
protoswarm.compiler.bytecode; the driver runs them on a lockstep swarm and prints outputs.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from protoswarm.compiler.asm import AsmError, Ins, Label, assemble, stack_depths
from protoswarm.compiler.bytecode import Bytecode, FunctionEntry, ProcEntry
from protoswarm.compiler.opcodes import table

ROOT = Path(__file__).resolve().parent.parent
T = table()
F32 = np.float32
CFLAGS = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-ffp-contract=off", "-g", "-O1",
          "-fsanitize=address,undefined", "-fno-sanitize-recover=all", "-DPS_CHECKED"]


# ---- building and running ----

def build_driver(out: Path, extra: list[str]) -> Path:
    cc = shutil.which("gcc") or shutil.which("cc")
    if cc is None:
        pytest.skip("no C compiler")
    srcs = sorted(str(p) for p in (ROOT / "vm").glob("*.c")) + [str(ROOT / "tests" / "c" / "psvm_check.c")]
    subprocess.run([cc, *CFLAGS, *extra, *srcs, "-lm", "-o", str(out)], check=True)
    return out


@pytest.fixture(scope="session")
def psvm(tmp_path_factory) -> Path:
    return build_driver(tmp_path_factory.mktemp("psvm") / "psvm_check", [])


@pytest.fixture(scope="session")
def psvm_trace(tmp_path_factory) -> Path:
    return build_driver(tmp_path_factory.mktemp("psvm_trace") / "psvm_check", ["-DPS_TRACE=psvm_trace"])


_uid = itertools.count()


def label(name: str = "L") -> Label:
    return Label(name, next(_uid))


def I(op: str, *args) -> Ins:  # noqa: E743
    return Ins(op, tuple(args))


def fid(name: str) -> int:
    return T.function(name).fid


def hood(name: str) -> int:
    return T.hood(name).kind


def program(main, *, consts=(), nstate=0, nexport=0, ndomain=0, out_width=1, functions=(),
            max_depth=0, nprobe=0, max_stack=None, max_fstack=None, procs=()) -> bytes:
    """A .psb: main's items, then functions given as (nargs, nret, items)."""
    calls = {i: (f[0], f[1]) for i, f in enumerate(functions)}
    code, _ = assemble(main)
    try:
        ms, mf = stack_depths(main, 0, calls)
    except (AsmError, KeyError):
        ms, mf = 16, 4
    entries = []
    for nargs, nret, items in functions:
        fcode, _ = assemble(items, base=len(code))
        try:
            fs, ff = stack_depths(items, nargs, calls)
        except (AsmError, KeyError):
            fs, ff = 16, 4
        entries.append(FunctionEntry(len(code), nargs, nret, fs))
        code += fcode
        mf = max(mf, ff)
    return Bytecode(code, tuple(consts), nstate, nexport, ndomain, out_width,
                    ms if max_stack is None else max_stack, mf if max_fstack is None else max_fstack,
                    tuple(entries), max_depth, nprobe, procs=tuple(ProcEntry(*p) for p in procs)).to_bytes()


def raw_program(code: bytes, **kw) -> bytes:
    kw.setdefault("out_width", 1)
    kw.setdefault("max_stack", 8)
    return Bytecode(code, **kw).to_bytes()


class Runner:
    def __init__(self, exe: Path, tmp: Path):
        self.exe, self.tmp, self.n = exe, tmp, 0

    def file(self, data: bytes) -> Path:
        self.n += 1
        p = self.tmp / f"p{self.n}.psb"
        p.write_bytes(data)
        return p

    def run(self, data: bytes, positions=((0.0, 0.0),), rounds=1, range_=1.5, seed=1, budget=None,
            env=None, check=True):
        pos = self.tmp / f"pos{self.n}.csv"
        pos.write_text("x,y\n" + "".join(f"{x!r},{y!r}\n" for x, y in positions))
        args = [str(self.exe), "run", str(self.file(data)), str(pos), str(rounds), repr(range_), str(seed)]
        if budget is not None:
            args.append(str(budget))
        r = subprocess.run(args, capture_output=True, text=True, env={**os.environ, **(env or {})})
        if check:
            assert r.returncode == 0, r.stderr
        outs = [np.array([float(v) for v in line.split()], dtype=F32) for line in r.stdout.splitlines()]
        return outs, r.stderr

    def out(self, data: bytes, **kw) -> np.ndarray:
        return self.run(data, **kw)[0][0]

    def verify(self, data: bytes) -> str:
        r = subprocess.run([str(self.exe), "verify", str(self.file(data))], capture_output=True, text=True)
        assert r.returncode == (0 if r.stdout.startswith("ok") else 1), r.stderr
        return r.stdout.strip()

    def status(self, data: bytes) -> str:
        return self.verify(data).split()[0]

    def mode(self, *args: str) -> subprocess.CompletedProcess:
        return subprocess.run([str(self.exe), *args], capture_output=True, text=True)


@pytest.fixture
def vm(psvm, tmp_path) -> Runner:
    return Runner(psvm, tmp_path)


def same(got, want) -> bool:
    """Bit-for-bit equal floats (NaN equal to any NaN, -0 distinct from 0)."""
    got, want = np.asarray(got, dtype=F32), np.asarray(want, dtype=F32)
    if got.shape != want.shape:
        return False
    both_nan = np.isnan(got) & np.isnan(want)
    eq = (got == want) & (np.signbit(got) == np.signbit(want))
    return bool(np.all(both_nan | eq))


def close(got, want, ulps=4) -> bool:
    got, want = np.asarray(got, dtype=F32), np.asarray(want, dtype=F32)
    if got.shape != want.shape:
        return False
    nan = np.isnan(got) | np.isnan(want)
    if not np.array_equal(np.isnan(got), np.isnan(want)):
        return False
    g, w = got[~nan].astype(np.float64), want[~nan].astype(np.float64)
    inf = np.isinf(g) | np.isinf(w)
    if not np.array_equal(g[inf], w[inf]):
        return False
    tol = ulps * np.spacing(np.abs(w[~inf]).astype(F32)).astype(np.float64) + 1e-37
    return bool(np.all(np.abs(g[~inf] - w[~inf]) <= tol))


def consts_program(values, body_per_value, out_width=None) -> bytes:
    """Push each constant and apply body (a list of Ins) to it; output them all."""
    items = []
    for k in range(len(values)):
        items += [I("CONST", k), *body_per_value]
    items.append(I("RET"))
    return program(items, consts=values, out_width=out_width or len(values))


# ---- the smoke test: distance-to ----

def distance_to() -> bytes:
    skip = label("skip")
    items = [I("REPFRESH", 0, skip), I("INF"), I("PUTREP", 0), skip, I("ID"), I("ZERO"), I("EQ"),
             I("ZERO"), I("GETREP", 0), I("EXPORT", 0), I("FBEGIN"), I("FNBR", 0), I("FRANGE"),
             I("FBIN", fid("ADD")), I("FOLD", hood("MIN")), I("MUX"), I("SETREP", 0), I("RET")]
    data = program(items, nstate=1, nexport=1, out_width=1)
    bc = Bytecode.from_bytes(data)
    assert (bc.max_stack, bc.max_fstack) == (3, 2)
    return data


LINE4 = [(0.0, 0.0), (1.0, 0.0), (2.0, 0.0), (3.0, 0.0)]


def test_distance_to_on_a_line(vm):
    # EXPORT sends the rep's value from before this round's update (nbr of a rep variable),
    # so the gradient moves one hop every two lockstep rounds.
    outs, _ = vm.run(distance_to(), LINE4, rounds=7)
    assert [float(o[0]) for o in outs] == [0, 1, 2, 3]
    outs, _ = vm.run(distance_to(), LINE4, rounds=5)
    assert [float(o[0]) for o in outs] == [0, 1, 2, math.inf]
    outs, _ = vm.run(distance_to(), LINE4, rounds=1)
    assert [float(o[0]) for o in outs] == [0, math.inf, math.inf, math.inf]


def test_distance_to_on_a_grid_matches_float32_bellman_ford(vm):
    pos = [(float(i % 4), float(i // 4)) for i in range(16)]
    outs, _ = vm.run(distance_to(), pos, rounds=30, range_=1.5)
    d = [F32(0) if i == 0 else F32(np.inf) for i in range(16)]
    rng = {(i, j): F32(math.sqrt((pos[i][0] - pos[j][0]) ** 2 + (pos[i][1] - pos[j][1]) ** 2))
           for i in range(16) for j in range(16)}
    for _ in range(40):
        d = [F32(0) if i == 0 else min((F32(d[j] + rng[i, j]) for j in range(16)
                                        if j != i and rng[i, j] <= 1.5), default=F32(np.inf))
             for i in range(16)]
    assert same([o[0] for o in outs], d)


# ---- pointwise functions, every FN1 and FN2 ----

UNARY_INPUTS = [0.0, -0.0, 1.0, -1.0, 0.5, -0.5, 1.5, 2.5, -2.5, 3.7, -3.7, 0.25, 100.0, 1e-3,
                7.0, 1e30, -1e30, math.inf, -math.inf, math.nan]
BINARY_INPUTS = [(7.0, 2.0), (-7.0, 2.0), (7.0, -2.0), (-7.0, -2.0), (5.5, 1.5), (1.0, 0.0),
                 (-1.0, 0.0), (0.0, 0.0), (2.0, 10.0), (0.5, 3.0), (3.0, 3.0), (0.0, -0.0),
                 (math.inf, 1.0), (1.0, math.inf), (-4.0, 2.0), (math.nan, 1.0), (1.0, math.nan),
                 (2.0, 0.5), (-1e-3, 4.0), (1e20, 3.0)]


def _f64(fn):
    def ref(*xs):
        with np.errstate(all="ignore"):
            return F32(fn(*[np.float64(F32(x)) for x in xs]))
    return ref


def _f32(fn):
    def ref(*xs):
        with np.errstate(all="ignore"):
            return F32(fn(*[F32(x) for x in xs]))
    return ref


def _min(a, b):
    a, b = F32(a), F32(b)
    if np.isnan(a):
        return b
    if np.isnan(b):
        return a
    return b if b < a else a


def _max(a, b):
    a, b = F32(a), F32(b)
    if np.isnan(a):
        return b
    if np.isnan(b):
        return a
    return b if b > a else a


# name -> (reference, exact?)
REFS = {
    "NEG": (_f32(lambda a: -a), True), "ABS": (_f32(np.abs), True), "FLOOR": (_f32(np.floor), True),
    "CEIL": (_f32(np.ceil), True), "ROUND": (_f32(np.round), True), "SQRT": (_f32(np.sqrt), True),
    "EXP": (_f64(np.exp), False), "LOG": (_f64(np.log), False), "LOG10": (_f64(np.log10), False),
    "SIN": (_f64(np.sin), False), "COS": (_f64(np.cos), False), "TAN": (_f64(np.tan), False),
    "ASIN": (_f64(np.arcsin), False), "ACOS": (_f64(np.arccos), False), "ATAN": (_f64(np.arctan), False),
    "SINH": (_f64(np.sinh), False), "COSH": (_f64(np.cosh), False), "TANH": (_f64(np.tanh), False),
    "ASINH": (_f64(np.arcsinh), False), "ACOSH": (_f64(np.arccosh), False),
    "ATANH": (_f64(np.arctanh), False), "NOT": (_f32(lambda a: F32(a == 0)), True),
    "ADD": (_f32(lambda a, b: a + b), True), "SUB": (_f32(lambda a, b: a - b), True),
    "MUL": (_f32(lambda a, b: a * b), True), "DIV": (_f32(lambda a, b: a / b), True),
    "MIN": (_min, True), "MAX": (_max, True), "POW": (_f64(np.power), False),
    "ATAN2": (_f64(np.arctan2), False), "MOD": (_f32(np.mod), True), "REM": (_f32(np.fmod), True),
    "LOGN": (_f64(lambda a, b: np.log(a) / np.log(b)), False),
    "LT": (_f32(lambda a, b: F32(a < b)), True), "LE": (_f32(lambda a, b: F32(a <= b)), True),
    "GT": (_f32(lambda a, b: F32(a > b)), True), "GE": (_f32(lambda a, b: F32(a >= b)), True),
    "EQ": (_f32(lambda a, b: F32(a == b)), True),
    "AND": (_f32(lambda a, b: F32(a != 0 and b != 0)), True),
    "OR": (_f32(lambda a, b: F32(a != 0 or b != 0)), True),
}


def test_every_function_has_a_reference():
    assert sorted(REFS) == sorted(f.name for f in T.functions)


@pytest.mark.parametrize("fn", [f for f in T.functions], ids=lambda f: f.name)
def test_pointwise_function(vm, fn):
    ref, exact = REFS[fn.name]
    ok = same if exact else close
    if fn.arity == 1:
        want = [ref(x) for x in UNARY_INPUTS]
        scalar = consts_program(UNARY_INPUTS, [I(fn.name)])
        n = len(UNARY_INPUTS)
        tup = program([*(I("CONST", k) for k in range(n)), I("VUN", fn.fid, n), I("RET")],
                      consts=UNARY_INPUTS, out_width=n)
    else:
        flat = [v for pair in BINARY_INPUTS for v in pair]
        want = [ref(a, b) for a, b in BINARY_INPUTS]
        n = len(BINARY_INPUTS)
        scalar = program([i for k in range(n) for i in (I("CONST", 2 * k), I("CONST", 2 * k + 1), I(fn.name))]
                         + [I("RET")], consts=flat, out_width=n)
        xs = [a for a, _ in BINARY_INPUTS] + [b for _, b in BINARY_INPUTS]
        tup = program([*(I("CONST", k) for k in range(2 * n)), I("VBIN", fn.fid, n), I("RET")],
                      consts=xs, out_width=n)
    got = vm.out(scalar)
    assert ok(got, want), (fn.name, got, want)
    assert same(vm.out(tup), got)


def test_round_is_half_to_even_exactly(vm):
    xs = [0.5, 1.5, 2.5, 3.5, -0.5, -1.5, -2.5, 4.4999995, 8388607.5, 8388609.0, -0.3, 0.49999997]
    assert same(vm.out(consts_program(xs, [I("ROUND")])), [np.round(F32(x)) for x in xs])


# ---- tuples, constants, stack and control ----

def test_constants(vm):
    out = vm.out(program([I("ZERO"), I("ONE"), I("INF"), I("INT", -5), I("INT", 127), I("INT", -128),
                          I("CONST", 0), I("RET")], consts=[3.25], out_width=7))
    assert same(out, [0, 1, np.inf, -5, 127, -128, 3.25])


def test_vbin_vun_splat_on_tuples(vm):
    c = [1.0, 2.0, 3.0, 10.0, 20.0, 30.0]
    out = vm.out(program([*(I("CONST", k) for k in range(6)), I("VBIN", fid("MUL"), 3),
                          I("VUN", fid("NEG"), 3), I("CONST", 0), I("SPLAT", 3),
                          I("VBIN", fid("SUB"), 3), I("RET")], consts=c, out_width=3))
    assert same(out, [-11, -41, -91])


@pytest.mark.parametrize("cond,want", [(0.0, [4, 5, 6]), (1.0, [1, 2, 3]), (math.nan, [1, 2, 3])])
def test_muxn(vm, cond, want):
    c = [cond, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0]
    out = vm.out(program([*(I("CONST", k) for k in range(7)), I("MUXN", 3), I("RET")], consts=c, out_width=3))
    assert same(out, want)


@pytest.mark.parametrize("cond,want", [(0.0, 2.0), (-0.0, 2.0), (5.0, 1.0), (math.nan, 1.0)])
def test_mux_and_jz(vm, cond, want):
    assert same(vm.out(program([I("CONST", 0), I("ONE"), I("INT", 2), I("MUX"), I("RET")], consts=[cond])),
                [want])
    other, end = label(), label()
    items = [I("CONST", 0), I("JZ", other), I("ONE"), I("JMP", end), other, I("INT", 2), end, I("RET")]
    assert same(vm.out(program(items, consts=[cond])), [want])


def test_slide_localn_local_pop(vm):
    items = [I("INT", 1), I("INT", 2), I("INT", 3), I("INT", 4), I("INT", 5), I("SLIDE", 2, 3),   # 4 5
             I("LOCALN", 0, 2), I("LOCAL", 1), I("INT", 9), I("POP", 1),                          # 4 5 4 5 5
             I("SLIDE", 1, 0), I("RET")]
    assert same(vm.out(program(items, out_width=5)), [4, 5, 4, 5, 5])


# ---- state ----

def counter(slot: int) -> list:
    a = label("init")
    return [I("REPFRESH", slot, a), I("ZERO"), I("PUTREP", slot), a, I("GETREP", slot), I("ONE"),
            I("ADD"), I("SETREP", slot)]


@pytest.mark.parametrize("rounds,want", [(1, (1, 1)), (2, (2, 2)), (3, (3, -1)), (4, (4, 1)), (5, (5, 2))])
def test_rep_not_evaluated_last_round_restarts(vm, rounds, want):
    other, end = label(), label()
    items = [*counter(0), I("LOCAL", 0), I("INT", 3), I("EQ"), I("NOT"), I("JZ", other), *counter(1),
             I("JMP", end), other, I("INT", -1), end, I("RET")]
    assert same(vm.out(program(items, nstate=2, out_width=2), rounds=rounds), want)


def test_tuple_reps(vm):
    a = label()
    # (rep (tup x y) (tup 1 2) (tup y (+ x y))): fibonacci pairs
    items = [I("REPFRESH", 0, a), I("ONE"), I("INT", 2), I("PUTREPN", 0, 2), a, I("GETREPN", 0, 2),
             I("LOCAL", 1), I("LOCAL", 0), I("LOCAL", 1), I("ADD"), I("SLIDE", 2, 2), I("SETREPN", 0, 2),
             I("RET")]
    data = program(items, nstate=2, out_width=2)
    assert same(vm.out(data, rounds=1), [2, 3])
    assert same(vm.out(data, rounds=4), [8, 13])


def test_share_keeps_and_exports(vm):
    a = label()
    # (share (tup x y) (tup 1 2) (tup y (+ x y))), fibonacci pairs kept in state 0-1 and exported in
    # slots 1-2, then (share z 0 1) in state 2 and slot 0; the other robot reads the three exports
    mn = hood("MIN")
    items = [I("REPFRESH", 0, a), I("ONE"), I("INT", 2), I("PUTREPN", 0, 2), a, I("GETREPN", 0, 2),
             I("LOCAL", 1), I("LOCAL", 0), I("LOCAL", 1), I("ADD"), I("SLIDE", 2, 2), I("SHAREN", 0, 1, 2),
             I("FBEGIN"), I("FNBR", 1), I("FOLD", mn), I("FBEGIN"), I("FNBR", 2), I("FOLD", mn),
             I("ONE"), I("SHARE", 2, 0), I("POP", 1), I("FBEGIN"), I("FNBR", 0), I("FOLD", mn), I("RET")]
    data = program(items, nstate=3, nexport=3, out_width=5)
    outs, _ = vm.run(data, [(0.0, 0.0), (1.0, 0.0)], rounds=4)
    assert same(outs[0], [8, 13, 5, 8, 1])   # round 4 reads the neighbour's round 3


# ---- the robot ----

def test_sensors_dt_id(vm):
    items = [I("ID"), I("DT"), I("COMMRANGE"), I("LIGHT"), I("BUTTON"), I("BUMP"), I("COORD"), I("RET")]
    data = program(items, out_width=8)
    outs, _ = vm.run(data, [(0.5, -2.0), (3.0, 4.0)], rounds=1, range_=7.5)
    assert same(outs[0], [0, 0, 7.5, 0, 0, 0, 0.5, -2.0])
    assert same(outs[1], [1, 0, 7.5, 0, 0, 0, 3.0, 4.0])
    outs, _ = vm.run(data, [(0.5, -2.0)], rounds=3, range_=7.5)
    assert same(outs[0][:2], [0, F32(100000) * F32(1e-6)])


def _lowbias32(x: int) -> int:
    x &= 0xFFFFFFFF
    x ^= x >> 16
    x = (x * 0x7FEB352D) & 0xFFFFFFFF
    x ^= x >> 15
    x = (x * 0x846CA68B) & 0xFFFFFFFF
    x ^= x >> 16
    return x


def test_rnd_follows_the_documented_generator(vm):
    items = [i for _ in range(4) for i in (I("CONST", 0), I("CONST", 1), I("RND"))] + [I("RET")]
    data = program(items, consts=[-2.0, 3.0], out_width=4)
    for seed in (1, 12345):
        outs, _ = vm.run(data, [(0, 0), (5, 5), (9, 9)], seed=seed)
        for rid, out in enumerate(outs):
            state = _lowbias32(seed ^ _lowbias32(rid + 0x9E3779B9))
            want = []
            for _ in range(4):
                state = (state + 0x9E3779B9) & 0xFFFFFFFF
                u = F32((_lowbias32(state) >> 8) * 2.0 ** -24)
                want.append(F32(-2.0) + u * (F32(3.0) - F32(-2.0)))
            assert same(out, want)
            assert all(-2 <= v < 3 for v in out)


def test_actuators_and_probes_keep_their_values(vm):
    items = [I("CONST", 0), I("CONST", 1), I("MOV"), I("CONST", 2), I("RGB"), I("RED"), I("GREEN"),
             I("BLUE"), I("PROBE", 1, 3), I("SLIDE", 2, 1), I("RET")]
    data = program(items, consts=[0.25, -0.5, 1.0], out_width=2, nprobe=2)
    outs, err = vm.run(data, env={"PSVM_LOG": "1"})
    assert same(outs[0], [-0.5, 1.0])
    lines = [ln for ln in err.splitlines() if ln.startswith("robot 0")]
    assert lines == ["robot 0 round 0 actuate 0: 0.25 -0.5",
                     "robot 0 round 0 actuate 1: 0.25 -0.5 1",
                     "robot 0 round 0 actuate 2: 1", "robot 0 round 0 actuate 3: 1",
                     "robot 0 round 0 actuate 4: 1", "robot 0 round 0 probe 1: 0.25 -0.5 1"]


# ---- folds ----

def fold_program(kind: str, width: int) -> bytes:
    """Export (x, y) from coord; fold the neighbours' first `width` of them."""
    sec = [I("FBEGIN"), *(I("FNBR", k) for k in range(width))]
    sec.append(I("FOLD", hood(kind)) if width == 1 else I("FOLDN", hood(kind), width))
    return program([I("COORD"), I("EXPORTN", 0, 2), *sec, I("RET")], nexport=2, out_width=width)


def _beats(x, y, mx):
    for a, b in zip(x, y):
        if a == b or (np.isnan(a) and np.isnan(b)):
            continue
        if np.isnan(a):
            return False
        if np.isnan(b):
            return True
        return bool(a > b) if mx else bool(a < b)
    return False


def ref_lex(kind, tuples):
    mx = kind == "MAX"
    ident = [F32(-np.inf if mx else np.inf)] * len(tuples[0] if tuples else [0])
    best = None
    for t in tuples:
        if (not _beats(ident, t, mx)) if best is None else _beats(t, best, mx):
            best = t
    return best if best is not None else ident


def ref_fold(kind, tuples, width, rng):
    cols = [[F32(t[i]) for t in tuples] for i in range(width)]
    if kind in ("MIN", "MAX"):
        if not tuples:
            return [F32(np.inf if kind == "MIN" else -np.inf)] * width
        return ref_lex(kind, [[F32(v) for v in t[:width]] for t in tuples])
    out = []
    for col in cols:
        if kind in ("SUM", "INT"):
            s = F32(0)
            for v in col:
                s = F32(s + v)
            if kind == "INT":
                with np.errstate(all="ignore"):
                    s = F32(F32(F32(F32(s * F32(math.pi)) * F32(rng)) * F32(rng)) / F32(1 + len(col)))
            out.append(s)
        elif kind == "ANY":
            out.append(F32(any(v != 0 for v in col)))
        else:
            out.append(F32(all(v != 0 for v in col)))
    return out


FOLD_POINTS = [(0.0, 0.0), (1.0, 5.0), (1.0, 3.0), (-0.0, 3.0), (2.0, -1.0), (math.nan, -9.0),
               (1.0, math.nan), (0.0, 3.0), (-3.5, math.inf), (-3.5, 2.0)]


def neighbours(points, i, range_):
    """The driver's rule: everyone else not farther than range (a NaN distance is not farther)."""
    out = []
    for j, (x, y) in enumerate(points):
        d = math.sqrt((x - points[i][0]) ** 2 + (y - points[i][1]) ** 2) if j != i else 0.0
        if j != i and not d > range_:
            out.append(j)
    return out


@pytest.mark.parametrize("kind", ["MIN", "MAX", "SUM", "INT", "ANY", "ALL"])
@pytest.mark.parametrize("width", [1, 2])
def test_folds_over_everyone_else(vm, kind, width):
    rng = 1e30 if kind == "INT" else math.inf
    outs, _ = vm.run(fold_program(kind, width), FOLD_POINTS, rounds=2, range_=rng)
    for i, out in enumerate(outs):
        others = [FOLD_POINTS[j] for j in neighbours(FOLD_POINTS, i, rng)]
        assert same(out, ref_fold(kind, others, width, rng)), (kind, width, i, out)


def test_int_hood_formula(vm):
    pts = [(0.0, 0.0), (1.0, 0.0), (0.0, 2.0), (1.5, 1.5)]
    outs, _ = vm.run(fold_program("INT", 2), pts, rounds=2, range_=5.0)
    for i, out in enumerate(outs):
        others = [p for j, p in enumerate(pts) if j != i]
        want = ref_fold("INT", others, 2, 5.0)
        assert same(out, want)
        approx = [sum(p[c] for p in others) * math.pi * 25 / (1 + len(others)) for c in (0, 1)]
        assert np.allclose(out, approx, rtol=1e-6)


def test_lexicographic_ties_keep_the_first_neighbour(vm):
    # neighbours of robot 0: (0, 1) then (-0, 1): equal, so the first (+0) wins; reversed, -0
    outs, _ = vm.run(fold_program("MIN", 2), [(9.0, 9.0), (0.0, 1.0), (-0.0, 1.0)], rounds=2, range_=100.0)
    assert same(outs[0], [0.0, 1.0])
    outs, _ = vm.run(fold_program("MIN", 2), [(9.0, 9.0), (-0.0, 1.0), (0.0, 1.0)], rounds=2, range_=100.0)
    assert same(outs[0], [-0.0, 1.0])


def test_nan_never_wins(vm):
    outs, _ = vm.run(fold_program("MIN", 2), [(9.0, 9.0), (math.nan, -5.0), (4.0, math.nan), (4.0, 7.0)],
                     rounds=2, range_=1e30)
    assert same(outs[0], [4.0, 7.0])
    outs, _ = vm.run(fold_program("MAX", 1), [(0.0, 0.0), (math.nan, 0.0)], rounds=2, range_=1e30)
    assert same(outs[0], [-np.inf])


def test_empty_neighbourhood_identities(vm):
    items = [I("ONE"), I("EXPORT", 0)]
    for k in ("MIN", "MAX", "SUM", "INT", "ANY", "ALL"):
        items += [I("FBEGIN"), I("FNBR", 0), I("FOLD", hood(k))]
    items += [I("FBEGIN"), I("FNBR", 0), I("FNBR", 0), I("FOLDN", hood("MIN"), 2),
              I("FBEGIN"), I("FNBR", 0), I("FRANGE"), I("FOLDKEY", hood("MAX"), 1, 1), I("RET")]
    data = program(items, nexport=1, out_width=9)
    want = [np.inf, -np.inf, 0, 0, 0, 1, np.inf, np.inf, -np.inf]
    outs, _ = vm.run(data, [(0, 0), (10, 0)], rounds=3, range_=1.0)   # too far apart
    assert all(same(o, want) for o in outs)
    outs, _ = vm.run(data, [(0, 0), (0.5, 0)], rounds=1, range_=1.0)  # first round: nobody yet
    assert all(same(o, want) for o in outs)


def foldkey_program(kind: str, nkeys: int) -> bytes:
    """Export (x, y, id); FOLDKEY over keys (x[, y]) with values (y, id)."""
    items = [I("COORD"), I("ID"), I("EXPORTN", 0, 3), I("FBEGIN"), I("FNBR", 1), I("FNBR", 2),
             *(I("FNBR", k) for k in range(nkeys)), I("FOLDKEY", hood(kind), nkeys, 2), I("RET")]
    return program(items, nexport=3, out_width=2)


@pytest.mark.parametrize("kind", ["MIN", "MAX"])
@pytest.mark.parametrize("nkeys", [1, 2])
def test_foldkey(vm, kind, nkeys):
    outs, _ = vm.run(foldkey_program(kind, nkeys), FOLD_POINTS, rounds=2, range_=math.inf)
    for i, out in enumerate(outs):
        nbrs = neighbours(FOLD_POINTS, i, math.inf)
        mx = kind == "MAX"
        ident = [F32(-np.inf if mx else np.inf)] * nkeys
        best = None
        for j in nbrs:
            key = [F32(v) for v in FOLD_POINTS[j][:nkeys]]
            if best is None:
                take = not _beats(ident, key, mx)
            else:
                take = _beats(key, [F32(v) for v in FOLD_POINTS[best][:nkeys]], mx)
            if take:
                best = j
        want = [FOLD_POINTS[best][1], best] if best is not None else [ident[0]] * 2
        assert same(out, want), (kind, nkeys, i, out, want)


def test_foldkey_ties_keep_the_first(vm):
    pts = [(5.0, 0.0), (1.0, 10.0), (1.0, 20.0), (2.0, 30.0)]
    outs, _ = vm.run(foldkey_program("MIN", 1), pts, rounds=2, range_=100.0)
    assert same(outs[0], [10.0, 1.0])
    outs, _ = vm.run(foldkey_program("MAX", 1), pts, rounds=2, range_=100.0)
    assert same(outs[3], [0.0, 0.0])


def test_field_instructions(vm):
    # per neighbour: mux(range < 1.5, vec_x * 2 + s, lag) with s a scalar local, then a
    # slid-away field, a FLOCAL copy and FUN; folded with sum
    items = [I("CONST", 0), I("FBEGIN"), I("FRANGE"), I("CONST", 1), I("FSCALAR", 1), I("POP", 1),
             I("FBIN", fid("LT")), I("FVEC"), I("FSLIDE", 1, 1), I("FLOCAL", 1), I("FBIN", fid("ADD")),
             I("FSCALAR", 0), I("FBIN", fid("ADD")), I("FLAG"), I("FMUX"), I("FUN", fid("NEG")),
             I("FOLD", hood("SUM")), I("RET")]
    data = program(items, consts=[0.5, 1.5], out_width=2, nexport=0)
    pos = [(0.0, 0.0), (1.0, 0.0), (0.0, -2.0), (-1.0, 1.0)]
    outs, _ = vm.run(data, pos, rounds=2, range_=3.0)
    for i, out in enumerate(outs):
        acc = F32(0)
        for j, (x, y) in enumerate(pos):
            if j == i:
                continue
            dx, dy = F32(x - pos[i][0]), F32(y - pos[i][1])
            r = F32(math.hypot(dx, dy))
            if r > 3.0:
                continue
            v = F32(F32(dy + dy) + F32(0.5)) if r < 1.5 else F32(0.1)
            acc = F32(acc + F32(-v))
        assert same(out, [0.5, acc]), (i, out, acc)


def test_neighbour_capacity_clamps(vm):
    items = [I("ONE"), I("EXPORT", 0), I("FBEGIN"), I("FNBR", 0), I("FOLD", hood("SUM")), I("RET")]
    data = program(items, nexport=1)
    pos = [(float(i), 0.0) for i in range(6)]
    outs, _ = vm.run(data, pos, rounds=2, range_=100.0)
    assert [float(o[0]) for o in outs] == [5] * 6
    outs, _ = vm.run(data, pos, rounds=2, range_=100.0, env={"PSVM_CAPACITY": "3"})
    assert [float(o[0]) for o in outs] == [3] * 6


# ---- domains ----

def test_domains_keep_neighbours_in_the_same_branch(vm):
    # cond = x > 1 or (id == 0 and round >= 3); each branch sums (id + 10) over its domain
    other, end = label(), label()
    items = [*counter(0), I("ID"), I("INT", 10), I("ADD"), I("EXPORT", 2),
             I("COORD"), I("POP", 1), I("ONE"), I("GT"), I("ID"), I("ZERO"), I("EQ"), I("LOCAL", 0),
             I("INT", 3), I("GE"), I("AND"), I("OR"), I("JZ", other),
             I("DOMAIN", 0), I("FBEGINIF", 0), I("FNBR", 2), I("FOLD", hood("SUM")), I("JMP", end),
             other, I("DOMAIN", 1), I("FBEGINIF", 1), I("FNBR", 2), I("FOLD", hood("SUM")),
             end, I("SLIDE", 1, 1), I("RET")]
    data = program(items, nstate=1, nexport=3, ndomain=2)
    outs, _ = vm.run(data, LINE4, rounds=2, range_=10.0)
    assert [float(o[0]) for o in outs] == [11, 10, 13, 12]
    # robot 0 switches branch in round 3; its stale domain-1 flag must not survive
    outs, _ = vm.run(data, LINE4, rounds=4, range_=10.0)
    assert [float(o[0]) for o in outs] == [25, 0, 23, 22]


# ---- calls ----

def fib_function() -> tuple:
    rec = label("rec")
    items = [I("LOCAL", 0), I("INT", 2), I("LT"), I("JZ", rec), I("LOCAL", 0), I("SLIDE", 1, 1), I("RET"),
             rec, I("LOCAL", 0), I("ONE"), I("SUB"), I("CALL", 0), I("LOCAL", 0), I("INT", 2), I("SUB"),
             I("CALL", 0), I("ADD"), I("SLIDE", 1, 1), I("RET")]
    return (1, 1, items)


def test_recursion(vm):
    data = program([I("INT", 10), I("CALL", 0), I("INT", 7), I("CALL", 0), I("RET")],
                   functions=[fib_function()], max_depth=10, out_width=2)
    assert same(vm.out(data), [55, 13])


def test_recursion_too_deep_is_a_depth_error(vm):
    data = program([I("INT", 10), I("CALL", 0), I("RET")], functions=[fib_function()], max_depth=9)
    outs, err = vm.run(data)
    assert same(outs[0], [0])
    assert "PS_ERR_DEPTH" in err


def test_budget_exhaustion_keeps_output_and_sends_nothing(vm):
    # robot 0 burns fib(12) from its second round on; robot 1 counts who it heard from
    skip = label()
    items = [*counter(0), I("ONE"), I("EXPORT", 0), I("FBEGIN"), I("FNBR", 0), I("FOLD", hood("SUM")),
             I("ID"), I("ZERO"), I("EQ"), I("LOCAL", 0), I("INT", 2), I("GE"), I("AND"), I("JZ", skip),
             I("INT", 12), I("CALL", 0), I("POP", 1), skip, I("RET")]
    data = program(items, nstate=1, nexport=1, out_width=2, functions=[fib_function()], max_depth=19)
    outs, err = vm.run(data, [(0, 0), (1, 0)], rounds=2, range_=2.0, budget=1000)
    assert same(outs[0], [1, 0]) and same(outs[1], [2, 1])
    assert "robot 0: PS_ERR_BUDGET" in err and "after 1000 instructions (1 rounds completed)" in err
    outs, err = vm.run(data, [(0, 0), (1, 0)], rounds=3, range_=2.0, budget=1000)
    assert same(outs[0], [1, 0]) and same(outs[1], [3, 0])
    outs, err = vm.run(data, [(0, 0), (1, 0)], rounds=3, range_=2.0)
    assert same(outs[0], [3, 1]) and same(outs[1], [3, 1]) and err == ""


# ---- fuzzing, packets, the API ----

def fuzz_corpus() -> list[bytes]:
    rep_if = [*counter(0), I("LOCAL", 0), I("INT", 3), I("EQ"), I("NOT")]
    other, end = label(), label()
    rep_if += [I("JZ", other), *counter(1), I("JMP", end), other, I("INT", -1), end, I("RET")]
    return [
        distance_to(),
        fold_program("MIN", 2),
        fold_program("INT", 1),
        foldkey_program("MAX", 2),
        program(rep_if, nstate=2, out_width=2),
        program([I("INT", 10), I("CALL", 0), I("RET")], functions=[fib_function()], max_depth=10),
        program([I("CONST", 0), I("CONST", 1), I("RND"), I("COORD"), I("MOV"), I("RGB"), I("PROBE", 0, 3),
                 I("VUN", fid("SIN"), 3), I("SPLAT", 2), I("SLIDE", 1, 3), I("RET")],
                consts=[0.0, 1.0], nprobe=1),
    ]


@pytest.mark.parametrize("k", range(len(fuzz_corpus())))
def test_fuzz_never_crashes(vm, k):
    r = vm.mode("fuzz", str(vm.file(fuzz_corpus()[k])), str(k + 1), "4000")
    assert r.returncode == 0, r.stderr
    fields = r.stdout.split()
    assert fields[0] == "refused" and int(fields[3]) > 0, r.stdout   # some mutations still ran


@pytest.mark.parametrize("nexport", [0, 1, 3, 255])
def test_packets(vm, nexport):
    items = [I("ZERO"), I("RET")]
    if nexport:
        items = [I("ZERO"), I("SPLAT", nexport), I("EXPORTN", 0, nexport), I("ZERO"), I("RET")]
    d = program(items, nexport=nexport, max_stack=max(nexport, 1))
    r = vm.mode("packets", str(vm.file(d)), "7", "5000")
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith("roundtrip ok refused")


def test_packet_layout_matches_the_docs():
    # CRC-16/CCITT-FALSE check value
    def crc16(data: bytes) -> int:
        crc = 0xFFFF
        for b in data:
            crc ^= b << 8
            for _ in range(8):
                crc = ((crc << 1) ^ 0x1021) & 0xFFFF if crc & 0x8000 else (crc << 1) & 0xFFFF
        return crc
    assert crc16(b"123456789") == 0x29B1


def test_api_edge_cases(vm):
    r = vm.mode("api", str(vm.file(distance_to())))
    assert r.returncode == 0 and r.stdout.strip() == "api ok", r.stderr


def test_load_failure_exits_1_with_the_status(vm):
    r = subprocess.run([str(vm.exe), "run", str(vm.file(b"PS")), "/dev/null", "1", "1", "1"],
                       capture_output=True, text=True)
    assert r.returncode == 1 and r.stderr.startswith("PS_ERR_TRUNCATED")


# ---- the disassembler and the tracer ----

SMOKE_LISTING = """\
    0  REPFRESH 0 @7
    4  INF
    5  PUTREP   0
    7  ID
    8  ZERO
    9  EQ
   10  ZERO
   11  GETREP   0
   13  EXPORT   0
   15  FBEGIN
   16  FNBR     0
   18  FRANGE
   19  FBIN     +
   21  FOLD     min-hood
   23  MUX
   24  SETREP   0
   26  RET
"""


def test_disasm_smoke(vm):
    r = vm.mode("disasm", str(vm.file(distance_to())))
    assert r.returncode == 0, r.stderr
    assert r.stdout == SMOKE_LISTING


def python_format(pc: int, op: str, args: tuple, code_pcs: dict) -> str:
    """The documented text form, written from docs/bytecode.md in Python."""
    opc = T.op(op)
    parts = []
    for kind, a in zip(opc.operands, args):
        if kind == "j":
            parts.append(f"@{code_pcs[a]}")
        elif kind == "f":
            parts.append(T.functions[a].spelling)
        elif kind == "k":
            parts.append(T.hoods[a].spelling)
        else:
            parts.append(str(a))
    text = f"{op:<9}{' '.join(parts)}" if parts else op
    return f"{pc:5d}  {text}"


def test_disasm_matches_the_documented_format(vm):
    L = label()
    items = [I("INT", -5), I("CONST", 0), I("VBIN", fid("LE"), 1), I("JZ", L), I("COMMRANGE"),
             I("VUN", fid("TANH"), 1), I("POP", 1), L, I("ZERO"), I("CALL", 0), I("FBEGIN"),
             I("FVEC"), I("FRANGE"), I("FOLDKEY", hood("MAX"), 1, 2), I("FBEGIN"), I("FRANGE"),
             I("FOLDN", hood("ALL"), 1), I("SLIDE", 1, 3), I("RET")]
    f = (1, 1, [I("RET")])
    d = program(items, consts=[2.0], functions=[f], max_depth=1)
    assert Bytecode.from_bytes(d).code  # sanity
    pcs, pc = {}, 0
    lines = []
    for it in items:
        if isinstance(it, Label):
            pcs[it] = pc
        else:
            pc += it.opcode.size
    pc = 0
    for it in items:
        if isinstance(it, Label):
            continue
        lines.append(python_format(pc, it.op, it.args, pcs))
        pc += it.opcode.size
    lines.append(python_format(pc, "RET", (), pcs))
    r = vm.mode("disasm", str(vm.file(d)))
    assert r.returncode == 0, r.stderr
    assert r.stdout.splitlines() == lines
    assert "FOLDKEY  max-hood 1 2" in r.stdout and "INT      -5" in r.stdout and "VBIN     <= 1" in r.stdout


def test_tracer_prints_each_executed_instruction(psvm_trace, tmp_path):
    r = Runner(psvm_trace, tmp_path)
    outs, err = r.run(distance_to(), [(0, 0)], rounds=2)
    trace = [ln[len("trace "):] for ln in err.splitlines() if ln.startswith("trace ")]
    listing = SMOKE_LISTING.splitlines()
    assert trace[:len(listing)] == listing          # round 1 runs the init
    assert trace[len(listing):] == listing[:1] + listing[3:]   # round 2 skips it


# ---- fused instructions (opcodes.def FUSE, compiler/fuse.py) ----

# programs whose code holds every fused instruction at least once
FUSED_PROGRAMS = {
    "paper-distance-to": "(paper-distance-to (= (id) 0))",
    "max-gradient": "(max-hood (+ (nbr (id)) (nbr-range)))",
    "slide-fold": "(min-hood (let ((x (nbr (id)))) (* x x)))",
    "disperse": "(mov (disperse))",
    "distance-to": "(distance-to (= (id) 0))",
    **{name: (ROOT / "tests" / "golden" / f"{name}.proto").read_text()
       for name in ("share-gradient", "hood-keyed", "lib-time", "share-let-is-own")},
}


def defused(data: bytes) -> bytes:
    """The program with each fused instruction written as its parts: its first byte its first
    part's opcode (compiler/fuse.py's rewrite undone)."""
    from protoswarm.compiler.disasm import instructions

    bc = Bytecode.from_bytes(data)
    code = bytearray(bc.code)
    for d in instructions(bc.code):
        code[d.pc] = T.first(bc.code[d.pc]).code
    return dataclasses.replace(bc, code=bytes(code)).to_bytes()


@pytest.fixture(scope="module")
def fused_programs() -> dict[str, tuple[bytes, bytes]]:
    from protoswarm.compiler.disasm import instructions
    from protoswarm.compiler.pipeline import compile_source

    out, seen = {}, set()
    for name, src in FUSED_PROGRAMS.items():
        data = compile_source(src).to_bytes(strip=True)
        seen |= {d.op.name for d in instructions(Bytecode.from_bytes(data).code) if d.op.parts}
        out[name] = (data, defused(data))
        assert out[name][0] != out[name][1]
    assert seen == {o.name for o in T.fused}, "a fused instruction no program here holds"
    return out


def bits(run: tuple) -> tuple:
    """A run's outputs as their bytes (bit for bit, NaNs too) and its stderr."""
    outs, err = run
    return [o.tobytes() for o in outs], err


@pytest.fixture(scope="module")
def psvm_switch(tmp_path_factory) -> Path:
    """The VM with the switch for dispatch and no fused code of its own: each fused instruction
    runs as its parts."""
    return build_driver(tmp_path_factory.mktemp("psvm_switch") / "psvm_check",
                        ["-DPS_COMPUTED_GOTO=0", "-DPS_FUSE=0"])


def test_a_fused_program_runs_as_its_parts_bit_for_bit_at_every_budget(vm, fused_programs):
    """Outputs, actuations, budget errors and their pcs and instruction counts: the fused program
    and the same one written as plain instructions agree at every budget up to a whole round
    (the small programs: they hold every fused instruction too)."""
    from protoswarm.compiler.disasm import instructions

    line = [(float(i), 0.0) for i in range(5)]
    small = {k: v for k, v in fused_programs.items() if len(Bytecode.from_bytes(v[0]).code) < 200}
    assert {d.op.name for data, _ in small.values() for d in instructions(Bytecode.from_bytes(data).code)
            if d.op.parts} == {o.name for o in T.fused}
    for name, (data, plain) in small.items():
        full = None
        for budget in range(1, 2000):
            got = bits(vm.run(data, line, rounds=3, budget=budget))
            assert got == bits(vm.run(plain, line, rounds=3, budget=budget)), (name, budget)
            if "PS_ERR_BUDGET" not in got[1]:
                full = budget
                break
        assert full is not None and full > 1, name   # some budget ran out, and then one sufficed


def test_the_switch_and_unfused_vm_agrees_with_the_fused_one(psvm, psvm_switch, tmp_path, fused_programs):
    line = [(float(i), 0.0) for i in range(5)]
    fast, plain = Runner(psvm, tmp_path), Runner(psvm_switch, tmp_path)
    for name, (data, _) in fused_programs.items():
        for budget in (None, 3, 7, 20, 60, 150):
            got = bits(fast.run(data, line, rounds=3, budget=budget))
            assert got == bits(plain.run(data, line, rounds=3, budget=budget)), (name, budget)


def test_the_verifier_refuses_a_fused_instruction_whose_parts_differ(vm, fused_programs):
    data = fused_programs["paper-distance-to"][0]
    bc = Bytecode.from_bytes(data)
    gm = bc.code.index(T.op("GRADMIN").code)
    assert vm.status(data) == "ok"
    for at, byte in ((gm + 3, T.op("FVEC").code), (gm + 5, T.function("SUB").fid), (gm + 7, T.hood("SUM").kind)):
        code = bytearray(bc.code)
        code[at] = byte
        assert vm.verify(dataclasses.replace(bc, code=bytes(code)).to_bytes()).startswith(f"PS_ERR_OPCODE {at} ")
    # a jump into a fused instruction's middle, even onto one of its parts, is a jump into an instruction
    skip = label()
    items = [I("ZERO"), I("ONE"), I("JZ", skip), I("ZERO"), I("ZERO"), I("MUX"), skip, I("SETREP", 0), I("RET")]
    code = bytearray(assemble(items)[0])
    assert code[7] == T.op("MUX").code and vm.status(raw_program(bytes(code), nstate=1)) == "ok"
    code[7] = T.op("MUXSETREP").code
    assert vm.verify(raw_program(bytes(code), nstate=1)).startswith("PS_ERR_JUMP 8 ")
