"""Pass 5, lower: typed tree to VM instructions (asm.Ins), tuples flattened to scalars.

Scalar code keeps every value on S: a let is a stack slot, a tuple is its components side by
side. A neighbourhood operation becomes a field section: everything in its body that does not
depend on a neighbour is evaluated first, on S ("hoisted"); `nbr` arguments are evaluated and
exported there too; then the section computes one float per neighbour on F and folds.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass, field

from . import ast as A
from . import prims
from .asm import Ins, Label
from .errors import CompileError, Span
from .infer import Instance, Typed
from .opcodes import table
from .shapes import NUM, StreamShape, TupShape, components

MAX_SLOT = 256


@dataclass(frozen=True)
class Loc:
    kind: str  # "S" stack slot, "REP" state slot, "F" field slot, "K" constants
    pos: int = 0
    width: int = 1
    values: tuple[float, ...] = ()
    hood: int = -1  # for "F": which field section it belongs to


@dataclass
class _Hood:
    uid: int
    pre: list
    fcode: list = field(default_factory=list)
    fsp: int = 0
    fieldy: dict[int, bool] = field(default_factory=dict)
    hoisted: dict[int, Loc] = field(default_factory=dict)


@dataclass
class Lowered:
    main: list
    functions: list[tuple[list, int, int]]  # items, nargs, nret
    consts: list[float]
    nstate: int
    nexport: int
    ndomain: int
    out_width: int
    probes: list[str]
    symbols: list[str]
    out_shape: object
    mirrors: list[tuple[int, int]]


def f32(x: float) -> float:
    return struct.unpack("<f", struct.pack("<f", x))[0]


def _contains_hood(n: A.Node, memo: dict[int, bool]) -> bool:
    if id(n) in memo:
        return memo[id(n)]
    r = isinstance(n, A.Hood) or any(_contains_hood(c, memo) for c in _children(n))
    memo[id(n)] = r
    return r


def _children(n: A.Node) -> list[A.Node]:
    out: list[A.Node] = []
    for k, v in vars(n).items():
        if k in ("span", "shape", "instance"):
            continue
        for x in v if isinstance(v, list) else [v]:
            if isinstance(x, A.Node) and not isinstance(x, A.FnVal):
                out.append(x)
    return out


def _count_domains(n: A.Node, memo: dict[int, bool]) -> int:
    own = 0
    if isinstance(n, A.If):
        own = int(_contains_hood(n.then, memo)) + int(_contains_hood(n.orelse, memo))
    elif isinstance(n, A.Loop):
        own = sum(int(_contains_hood(s, memo)) for s in n.stages)
    return own + sum(_count_domains(c, memo) for c in _children(n))


class Program:
    """What all functions of one program share: constants, slots, probes, symbols."""

    def __init__(self, typed: Typed):
        self.typed = typed
        self.consts: list[float] = []
        self.nstate = 0
        self.hood_memo: dict[int, bool] = {}
        self.ndomain = _count_domains(typed.main, self.hood_memo)
        self.next_domain = 0
        self.nexport = self.ndomain
        self.probe_ids = {name: i for i, (name, _) in enumerate(typed.probes)}
        self.symbol_ids = {name: i for i, name in enumerate(typed.symbols)}
        self.hood_uid = 0
        self.mirrors: list[tuple[int, int]] = []

    def const(self, x: float) -> int:
        bits = struct.pack("<f", x)
        for i, c in enumerate(self.consts):
            if struct.pack("<f", c) == bits:
                return i
        if len(self.consts) >= MAX_SLOT:
            raise CompileError(None, f"the program needs more than {MAX_SLOT} distinct constants")
        self.consts.append(f32(x))
        return len(self.consts) - 1

    def alloc(self, what: str, width: int, span: Span | None) -> int:
        if what == "state":
            pos, self.nstate = self.nstate, self.nstate + width
            total = self.nstate
        else:
            pos, self.nexport = self.nexport, self.nexport + width
            total = self.nexport
        if total > MAX_SLOT:
            raise CompileError(span, f"the program needs more than {MAX_SLOT} {what} slots")
        return pos

    def domain(self) -> int:
        d = self.next_domain
        self.next_domain += 1
        return d


class FnGen:
    """Code for one function (main, or a recursive function instance)."""

    def __init__(self, prog: Program, sp: int = 0):
        self.prog = prog
        self.out: list = []
        self.sp = sp
        self.env: dict[A.Binding, Loc] = {}
        self.hood: _Hood | None = None
        self.domain: int | None = None
        self.pos: tuple[str, int, int] | None = None
        self.labels = 0
        self.fn = table().function

    # ---- emission -------------------------------------------------------------------------
    def emit(self, op: str, *args: int | Label) -> None:
        self.out.append(Ins(op, tuple(args), self.pos))
        o = table().op(op)
        ints = tuple(a if isinstance(a, int) else 0 for a in args)
        if op not in ("CALL", "RET", "JZ", "JMP"):
            self.sp += o.effect("push", ints) - o.effect("pop", ints)

    def label(self, name: str) -> Label:
        self.labels += 1
        return Label(name, self.labels)

    def place(self, label: Label) -> None:
        self.out.append(label)

    def femit(self, op: str, *args: int) -> None:
        assert self.hood is not None
        self.hood.fcode.append(Ins(op, tuple(args), self.pos))
        o = table().op(op)
        self.hood.fsp += o.effect("fpush", args) - o.effect("fpop", args)
        if self.hood.fsp > MAX_SLOT:
            raise CompileError(None, "a neighbourhood expression is too wide for the VM (over 256 fields)")

    def number(self, x: float) -> None:
        x = f32(x)
        if x == 0.0 and math.copysign(1.0, x) > 0:
            self.emit("ZERO")
        elif x == 1.0:
            self.emit("ONE")
        elif x == math.inf:
            self.emit("INF")
        elif math.isfinite(x) and x == int(x) and -128 <= x <= 127 and x != 0.0:
            self.emit("INT", int(x))
        else:
            self.emit("CONST", self.prog.const(x))

    def slide(self, keep: int, drop: int) -> None:
        if drop == 0:
            return
        if keep == 0:
            self.emit("POP", drop)
        else:
            self.emit("SLIDE", keep, drop)

    def read(self, loc: Loc, offset: int, width: int, span: Span | None) -> None:
        """Push components [offset, offset+width) of a located value."""
        if loc.kind == "S":
            p = loc.pos + offset
            if p >= MAX_SLOT:
                raise CompileError(span, "too many local values in one function for the VM (over 256)")
            self.emit("LOCAL", p) if width == 1 else self.emit("LOCALN", p, width) if width else None
        elif loc.kind == "REP":
            s = loc.pos + offset
            self.emit("GETREP", s) if width == 1 else self.emit("GETREPN", s, width) if width else None
        elif loc.kind == "K":
            for v in loc.values[offset:offset + width]:
                self.number(v)
        else:
            raise CompileError(span, "a neighbour's value is used outside its neighbourhood operation")

    # ---- scalar code ----------------------------------------------------------------------
    def gen(self, n: A.Node) -> None:
        saved = self.pos
        if n.span is not None:
            self.pos = (n.span.file, n.span.line, n.span.col)
        start = self.sp
        getattr(self, "g_" + type(n).__name__)(n)
        assert self.sp == start + n.shape.width, (type(n).__name__, self.sp, start, n.shape)  # type: ignore[union-attr]
        self.pos = saved

    def g_Const(self, n: A.Const) -> None:
        self.number(n.value)

    def g_SymConst(self, n: A.SymConst) -> None:
        self.number(float(self.prog.symbol_ids[n.name]))

    def g_Var(self, n: A.Var) -> None:
        loc = self.env[n.binding]
        self.read(loc, 0, n.shape.width, n.span)  # type: ignore[union-attr]

    def g_Tup(self, n: A.Tup) -> None:
        for x in n.items:
            self.gen(x)

    def simple_loc(self, v: A.Node) -> Loc | None:
        """A location for v without code, if it is a constant or another variable."""
        if isinstance(v, A.Const):
            return Loc("K", 0, 1, (v.value,))
        if isinstance(v, A.SymConst):
            return Loc("K", 0, 1, (float(self.prog.symbol_ids[v.name]),))
        if isinstance(v, A.Var):
            return self.env[v.binding]
        return None

    def g_Let(self, n: A.Let) -> None:
        outer = self.env.get(n.binding)  # a closure's captured value may be bound again inside
        loc = self.simple_loc(n.value)
        if loc is not None:
            self.env[n.binding] = loc
            self.gen(n.body)
        else:
            pos = self.sp
            self.gen(n.value)
            w = n.value.shape.width  # type: ignore[union-attr]
            self.env[n.binding] = Loc("S", pos, w)
            self.gen(n.body)
            self.slide(n.body.shape.width, w)  # type: ignore[union-attr]
        if outer is not None:
            self.env[n.binding] = outer

    def operands(self, *nodes: A.Node) -> list[Loc]:
        """Evaluate nodes onto S (or find them in place) and return where each is."""
        locs = []
        for x in nodes:
            loc = self.simple_loc(x)
            if loc is None:
                loc = Loc("S", self.sp, x.shape.width)  # type: ignore[union-attr]
                self.gen(x)
            locs.append(loc)
        return locs

    def release(self, before: int, keep: int) -> None:
        """Drop what operands() pushed since `before`, keeping the top `keep` scalars."""
        self.slide(keep, self.sp - before - keep)

    def g_Prim(self, n: A.Prim) -> None:
        info = prims.info(n.name)
        assert info is not None
        getattr(self, "p_" + info.kind.replace("-", "_"))(n, info)

    def elementwise(self, fn: str, a: A.Node, b: A.Node, out_shape) -> None:
        if a.shape == NUM and b.shape == NUM:
            self.gen(a)
            self.gen(b)
            self.emit(fn)
            return
        if a.shape == b.shape:
            self.gen(a)
            self.gen(b)
            self.emit("VBIN", self.fn(fn).fid, a.shape.width)  # type: ignore[union-attr]
            return
        before = self.sp
        la, lb = self.operands(a, b)
        for ia, ib in pair_components(a.shape, b.shape):
            self.read(la, ia, 1, a.span) if ia is not None else self.emit("ZERO")
            self.read(lb, ib, 1, b.span) if ib is not None else self.emit("ZERO")
            self.emit(fn)
        self.release(before, out_shape.width)

    def p_arith(self, n: A.Prim, info: prims.PrimInfo) -> None:
        self.elementwise(info.fn, n.args[0], n.args[1], n.shape)  # type: ignore[arg-type]

    p_pointwise2 = p_arith

    def p_pointwise1(self, n: A.Prim, info: prims.PrimInfo) -> None:
        self.gen(n.args[0])
        w = n.shape.width  # type: ignore[union-attr]
        if n.shape == NUM:
            self.emit(info.fn)  # type: ignore[arg-type]
        elif w:
            self.emit("VUN", self.fn(info.fn).fid, w)  # type: ignore[arg-type]

    def p_logic(self, n: A.Prim, info: prims.PrimInfo) -> None:
        self.gen(n.args[0])
        self.gen(n.args[1])
        self.emit(info.fn)  # type: ignore[arg-type]

    def lex(self, op: str, la: Loc, lb: Loc, sa, sb) -> None:
        """Push the lexicographic comparison op (LT LE GT GE EQ) of two located values."""
        pairs = pair_components(sa, sb, flat=True)
        if op in ("GT", "GE"):
            la, lb, sa, sb = lb, la, sb, sa
            pairs = [(b, a) for a, b in pairs]
            op = "LT" if op == "GT" else "LE"

        def comp(loc: Loc, i: int | None) -> None:
            self.read(loc, i, 1, None) if i is not None else self.emit("ZERO")

        if op == "EQ":
            for k, (ia, ib) in enumerate(pairs):
                comp(la, ia)
                comp(lb, ib)
                self.emit("EQ")
                if k:
                    self.emit("AND")
            if not pairs:
                self.emit("ONE")
            return
        if not pairs:
            self.emit("ONE" if op == "LE" else "ZERO")
            return
        # from the last component back: r = a_i < b_i or (a_i == b_i and r)
        ia, ib = pairs[-1]
        comp(la, ia)
        comp(lb, ib)
        self.emit(op)
        for ia, ib in reversed(pairs[:-1]):
            comp(la, ia)
            comp(lb, ib)
            self.emit("EQ")
            self.emit("AND")
            comp(la, ia)
            comp(lb, ib)
            self.emit("LT")
            self.emit("OR")

    def p_compare(self, n: A.Prim, info: prims.PrimInfo) -> None:
        a, b = n.args
        if a.shape.width == 1 and b.shape.width == 1:  # type: ignore[union-attr]
            self.gen(a)
            self.gen(b)
            self.emit(info.fn)  # type: ignore[arg-type]
            return
        before = self.sp
        la, lb = self.operands(a, b)
        self.lex(info.fn, la, lb, a.shape, b.shape)  # type: ignore[arg-type]
        self.release(before, 1)

    def p_minmax(self, n: A.Prim, info: prims.PrimInfo) -> None:
        a, b = n.args
        if n.shape == NUM:
            self.gen(a)
            self.gen(b)
            self.emit(info.fn)  # type: ignore[arg-type]
            return
        w = n.shape.width  # type: ignore[union-attr]
        before = self.sp
        la, lb = self.operands(a, b)
        self.lex("LT" if n.name == "min" else "GT", la, lb, a.shape, b.shape)
        self.read(la, 0, w, a.span)
        self.read(lb, 0, w, b.span)
        self.emit("MUXN", w)
        self.release(before, w)

    def p_constant(self, n: A.Prim, info: prims.PrimInfo) -> None:
        self.number({"pi": math.pi, "e": math.e, "inf": math.inf}[n.name])

    def p_tup(self, n: A.Prim, info: prims.PrimInfo) -> None:  # typed tuples are A.Tup
        raise AssertionError("tup reaches lowering as A.Tup")

    def p_elt(self, n: A.Prim, info: prims.PrimInfo) -> None:
        t, i = n.args
        ts: TupShape = t.shape  # type: ignore[assignment]
        w = n.shape.width  # type: ignore[union-attr]
        if isinstance(i, A.Const):
            k = int(i.value)
            off = ts.offset(k)
            loc = self.simple_loc(t)
            if loc is not None:
                self.read(loc, off, w, n.span)
                return
            if isinstance(t, A.Tup) and all(_pure(x) for x in t.items):
                self.gen(t.items[k])
                return
            self.gen(t)
            self.slide(0, ts.width - off - w)
            self.slide(w, off)
            return
        # a computed index: clamp, then pick with a chain of muxes
        before = self.sp
        lt, li = self.operands(t, i)
        idx = Loc("S", self.sp, 1)
        self.read(li, 0, 1, i.span)
        self.emit("FLOOR")
        self.emit("ZERO")
        self.emit("MAX")
        self.number(float(len(ts.items) - 1))
        self.emit("MIN")
        self.read(lt, 0, w, t.span)  # element 0
        for k in range(1, len(ts.items)):
            acc = Loc("S", self.sp - w, w)
            self.read(idx, 0, 1, None)
            self.number(float(k))
            self.emit("EQ")
            self.read(lt, ts.offset(k), w, t.span)
            self.read(acc, 0, w, None)
            self.emit("MUXN", w) if w > 1 else self.emit("MUX")
            self.slide(w, w)
        self.release(before, w)

    def p_find(self, n: A.Prim, info: prims.PrimInfo) -> None:
        x, t = n.args
        ts: TupShape = t.shape  # type: ignore[assignment]
        before = self.sp
        lx, lt = self.operands(x, t)
        self.emit("ZERO")
        for k, s in enumerate(ts.items):
            if s != x.shape:
                continue
            self.lex("EQ", lx, Loc(lt.kind, lt.pos + ts.offset(k) if lt.kind != "K" else 0, s.width,
                                   lt.values[ts.offset(k):] if lt.kind == "K" else (), lt.hood), x.shape, s)
            self.emit("OR")
        self.release(before, 1)

    def p_assoc(self, n: A.Prim, info: prims.PrimInfo) -> None:
        k, t = n.args
        ts: TupShape = t.shape  # type: ignore[assignment]
        w = n.shape.width  # type: ignore[union-attr]
        before = self.sp
        lk, lt = self.operands(k, t)
        for _ in range(w):
            self.emit("ZERO")
        for j in reversed(range(len(ts.items))):
            acc = Loc("S", self.sp - w, w)
            key_loc = _sub(lt, ts.offset(j), k.shape.width)  # type: ignore[union-attr]
            self.lex("EQ", lk, key_loc, k.shape, k.shape)
            self.read(lt, ts.offset(j), w, t.span)
            self.read(acc, 0, w, None)
            self.emit("MUXN", w) if w > 1 else self.emit("MUX")
            self.slide(w, w)
        self.release(before, w)

    def p_sense(self, n: A.Prim, info: prims.PrimInfo) -> None:
        self.emit(prims.SENSE_OPS[n.name])

    def p_actuate(self, n: A.Prim, info: prims.PrimInfo) -> None:
        self.gen(n.args[0])
        self.emit(prims.ACTUATE_OPS[n.name][0])

    def p_rnd(self, n: A.Prim, info: prims.PrimInfo) -> None:
        self.gen(n.args[0])
        self.gen(n.args[1])
        self.emit("RND")

    def p_probe(self, n: A.Prim, info: prims.PrimInfo) -> None:
        name, v = n.args
        self.gen(v)
        if v.shape.width:  # type: ignore[union-attr]
            self.emit("PROBE", self.prog.probe_ids[name.name], v.shape.width)  # type: ignore[attr-defined,union-attr]

    def p_all(self, n: A.Prim, info: prims.PrimInfo) -> None:
        before = self.sp
        for a in n.args:
            self.gen(a)
        self.release(before, n.shape.width)  # type: ignore[union-attr]

    # ---- state, choice, streams -----------------------------------------------------------
    def bind_target(self, target: A.Binding | list, shape, slot: int) -> None:
        if isinstance(target, A.Binding):
            self.env[target] = Loc("REP", slot, shape.width)
            return
        for t, s in zip(target, shape.items):
            self.bind_target(t, s, slot)
            slot += s.width

    def g_Rep(self, n: A.Rep) -> None:
        w = n.shape.width  # type: ignore[union-attr]
        if w == 0:
            self.gen(n.init)
            self.gen(n.update)
            return
        slot = self.prog.alloc("state", w, n.span)
        skip = self.label("rep")
        self.emit("REPFRESH", slot, skip)
        self.gen(n.init)
        self.emit("PUTREP", slot) if w == 1 else self.emit("PUTREPN", slot, w)
        self.place(skip)
        self.bind_target(n.target, n.shape, slot)
        self.gen(n.update)
        self.emit("SETREP", slot) if w == 1 else self.emit("SETREPN", slot, w)

    def branch(self, body: A.Node) -> None:
        saved = self.domain
        if _contains_hood(body, self.prog.hood_memo):
            self.domain = self.prog.domain()
            self.emit("DOMAIN", self.domain)
        self.gen(body)
        self.domain = saved

    def g_If(self, n: A.If) -> None:
        self.gen(n.cond)
        orelse, end = self.label("else"), self.label("end")
        self.emit("JZ", orelse)
        self.sp -= 1
        start = self.sp
        self.branch(n.then)
        self.emit("JMP", end)
        self.place(orelse)
        self.sp = start
        self.branch(n.orelse)
        self.place(end)

    def g_Mux(self, n: A.Mux) -> None:
        self.gen(n.cond)
        self.gen(n.then)
        self.gen(n.orelse)
        w = n.shape.width  # type: ignore[union-attr]
        self.emit("MUX") if w == 1 else self.emit("MUXN", w) if w else self.emit("POP", 1)

    def g_MakeStream(self, n: A.MakeStream) -> None:
        self.gen(n.active)
        self.gen(n.value)

    def g_StreamPart(self, n: A.StreamPart) -> None:
        s = n.stream
        if isinstance(s, A.MakeStream) and _pure(s.active if n.part == "value" else s.value):
            self.gen(s.value if n.part == "value" else s.active)
            return
        self.gen(s)
        w = s.shape.value.width  # type: ignore[union-attr]
        if n.part == "value":
            self.slide(w, 1)
        else:
            self.slide(0, w)

    def g_Loop(self, n: A.Loop) -> None:
        """Stage k (a state slot) runs until its stream is no longer active, then k+1, cyclically."""
        k = self.prog.alloc("state", 1, n.span)
        skip = self.label("loop")
        self.emit("REPFRESH", k, skip)
        self.emit("ZERO")
        self.emit("PUTREP", k)
        self.place(skip)
        end = self.label("end")
        start = self.sp
        last = len(n.stages) - 1
        for i, stage in enumerate(n.stages):
            nxt = self.label("stage") if i < last else None
            if nxt is not None:
                self.emit("GETREP", k)
                self.number(float(i))
                self.emit("EQ")
                self.emit("JZ", nxt)
                self.sp -= 1
            self.branch(stage)
            if nxt is not None:
                self.emit("JMP", end)
                self.place(nxt)
                self.sp = start
        self.place(end)
        w = n.shape.width  # type: ignore[union-attr]
        active = Loc("S", start, 1)
        # k := active ? k : (k + 1) mod stages
        self.read(active, 0, 1, None)
        self.emit("GETREP", k)
        self.emit("GETREP", k)
        self.emit("ONE")
        self.emit("ADD")
        self.number(float(len(n.stages)))
        self.emit("MOD")
        self.emit("MUX")
        self.emit("SETREP", k)
        self.emit("POP", 1)
        self.slide(w, 1)

    def g_CallRec(self, n: A.CallRec) -> None:
        for a in n.args:
            self.gen(a)
        inst: Instance = n.instance  # type: ignore[assignment]
        self.emit("CALL", inst.index)
        self.sp += n.shape.width - sum(a.shape.width for a in n.args)  # type: ignore[union-attr]

    def g_Nbr(self, n: A.Nbr) -> None:
        raise CompileError(n.span, "'nbr' is meaningful only inside a neighbourhood operation")

    def g_NbrSense(self, n: A.NbrSense) -> None:
        raise CompileError(n.span, f"'{n.what}' is meaningful only inside a neighbourhood operation")

    # ---- neighbourhoods -------------------------------------------------------------------
    def g_Hood(self, n: A.Hood) -> None:
        outer_out, outer_hood = self.out, self.hood
        self.prog.hood_uid += 1
        pre: list = []
        self.out = pre
        h = _Hood(self.prog.hood_uid, pre)
        self.hood = h
        sp0 = self.sp
        _mark_fields(n.body, set(), h.fieldy, self.env)
        w = n.shape.width  # type: ignore[union-attr]
        hood = table().hood(n.kind).kind
        self.fgen(n.body)
        if n.key is not None:
            assert n.key_binding is not None
            self.env[n.key_binding] = Loc("F", 0, w, hood=h.uid)
            _mark_fields(n.key, {n.key_binding}, h.fieldy, self.env)
            self.fgen(n.key)
            fold = Ins("FOLDKEY", (hood, n.key.shape.width, w), self.pos)  # type: ignore[union-attr]
        elif w == 1:
            fold = Ins("FOLD", (hood,), self.pos)
        else:
            fold = Ins("FOLDN", (hood, w), self.pos)
        hoisted = self.sp - sp0
        self.out, self.hood = outer_out, outer_hood
        self.out.extend(pre)
        begin = Ins("FBEGIN", (), self.pos) if self.domain is None else Ins("FBEGINIF", (self.domain,), self.pos)
        self.out.append(begin)
        self.out.extend(h.fcode)
        self.out.append(fold)
        self.sp += w
        self.slide(w, hoisted)

    def hoist(self, n: A.Node) -> Loc:
        """Evaluate a neighbour-independent value before the field section (once)."""
        h = self.hood
        assert h is not None
        loc = self.simple_loc(n)
        if loc is not None and loc.kind == "S":
            return loc
        if id(n) not in h.hoisted:
            pos = self.sp
            self.gen(n)
            h.hoisted[id(n)] = Loc("S", pos, n.shape.width)  # type: ignore[union-attr]
        return h.hoisted[id(n)]

    def zero_field(self) -> None:
        self.fscalar(self.hoist(_ZERO), 0)

    def fscalar(self, loc: Loc, i: int) -> None:
        if loc.pos + i >= MAX_SLOT:
            raise CompileError(None, "too many local values in one function for the VM (over 256)")
        self.femit("FSCALAR", loc.pos + i)

    def fgen(self, n: A.Node) -> None:
        """Push n's components as fields."""
        h = self.hood
        assert h is not None
        saved = self.pos
        if n.span is not None:
            self.pos = (n.span.file, n.span.line, n.span.col)
        start = h.fsp
        if not h.fieldy.get(id(n), False):
            loc = self.hoist(n)
            for i in range(n.shape.width):  # type: ignore[union-attr]
                self.fscalar(loc, i)
        else:
            m = getattr(self, "f_" + type(n).__name__, None)
            if m is None:
                raise CompileError(n.span, "this cannot be computed for each neighbour; "
                                   "move it outside the neighbourhood operation")
            m(n)
        assert h.fsp == start + n.shape.width, (type(n).__name__, h.fsp, start)  # type: ignore[union-attr]
        self.pos = saved

    def f_Nbr(self, n: A.Nbr) -> None:
        w = n.shape.width  # type: ignore[union-attr]
        slot = self.prog.alloc("export", w, n.span)
        loc = self.simple_loc(n.value)
        if loc is not None and loc.kind == "REP":
            # (nbr x) of a rep variable sends x as the round leaves it: its new state
            self.prog.mirrors += [(slot + i, loc.pos + i) for i in range(w)]
            for i in range(w):
                self.femit("FNBR", slot + i)
            return
        self.gen(n.value)
        self.emit("EXPORT", slot) if w == 1 else self.emit("EXPORTN", slot, w) if w else None
        for i in range(w):
            self.femit("FNBR", slot + i)

    def f_NbrSense(self, n: A.NbrSense) -> None:
        self.femit({"nbr-range": "FRANGE", "nbr-vec": "FVEC", "nbr-lag": "FLAG"}[n.what])

    def f_Var(self, n: A.Var) -> None:
        loc = self.env[n.binding]
        if loc.kind != "F" or loc.hood != self.hood.uid:  # type: ignore[union-attr]
            raise CompileError(n.span, "a neighbour field of one neighbourhood operation cannot be used "
                               "inside another")
        for i in range(n.shape.width):  # type: ignore[union-attr]
            self.femit("FLOCAL", loc.pos + i)

    def f_Tup(self, n: A.Tup) -> None:
        for x in n.items:
            self.fgen(x)

    def f_Let(self, n: A.Let) -> None:
        h = self.hood
        assert h is not None
        outer = self.env.get(n.binding)
        if h.fieldy.get(id(n.value), False):
            pos = h.fsp
            self.fgen(n.value)
            w = n.value.shape.width  # type: ignore[union-attr]
            self.env[n.binding] = Loc("F", pos, w, hood=h.uid)
            self.fgen(n.body)
            if w:
                self.femit("FSLIDE", n.body.shape.width, w)  # type: ignore[union-attr]
        else:
            self.env[n.binding] = self.hoist(n.value)
            self.fgen(n.body)
        if outer is not None:
            self.env[n.binding] = outer

    def fcomponents(self, n: A.Node) -> int:
        """Push n as fields and return the F position of its first component."""
        pos = self.hood.fsp  # type: ignore[union-attr]
        self.fgen(n)
        return pos

    def f_Prim(self, n: A.Prim) -> None:
        info = prims.info(n.name)
        assert info is not None
        h = self.hood
        assert h is not None
        if info.kind in ("arith", "pointwise2", "logic") or (info.kind in ("compare", "minmax")
                                                              and n.args[0].shape.width == 1
                                                              and n.args[1].shape.width == 1):
            a, b = n.args
            fid = self.fn(info.fn).fid  # type: ignore[arg-type]
            if a.shape.width == 1 and b.shape.width == 1:  # type: ignore[union-attr]
                self.fgen(a)
                self.fgen(b)
                self.femit("FBIN", fid)
                return
            pa, pb = self.fcomponents(a), self.fcomponents(b)
            base = h.fsp
            for ia, ib in pair_components(a.shape, b.shape):
                self.femit("FLOCAL", pa + ia) if ia is not None else self.zero_field()
                self.femit("FLOCAL", pb + ib) if ib is not None else self.zero_field()
                self.femit("FBIN", fid)
            self.femit("FSLIDE", h.fsp - base, base - pa)
            return
        if info.kind == "pointwise1":
            fid = self.fn(info.fn).fid  # type: ignore[arg-type]
            w = n.shape.width  # type: ignore[union-attr]
            if w == 1:
                self.fgen(n.args[0])
                self.femit("FUN", fid)
                return
            p = self.fcomponents(n.args[0])
            for i in range(w):
                self.femit("FLOCAL", p + i)
                self.femit("FUN", fid)
            self.femit("FSLIDE", w, w)
            return
        if info.kind == "elt" and isinstance(n.args[1], A.Const):
            t = n.args[0]
            ts: TupShape = t.shape  # type: ignore[assignment]
            off, w = ts.offset(int(n.args[1].value)), n.shape.width  # type: ignore[union-attr]
            loc = self.env.get(t.binding) if isinstance(t, A.Var) else None
            if loc is not None and loc.kind == "F" and loc.hood == h.uid:
                for i in range(w):
                    self.femit("FLOCAL", loc.pos + off + i)
                return
            self.fgen(t)
            if ts.width - off - w:
                self.femit("FSLIDE", 0, ts.width - off - w)
            if off:
                self.femit("FSLIDE", w, off)
            return
        if info.kind == "all":
            base = h.fsp
            for a in n.args:
                self.fgen(a)
            w = n.shape.width  # type: ignore[union-attr]
            if h.fsp - base - w:
                self.femit("FSLIDE", w, h.fsp - base - w)
            return
        raise CompileError(n.span, f"'{n.name}' cannot be applied to a neighbour field here; "
                           "compute it outside the neighbourhood operation")

    def fmux(self, c: A.Node, a: A.Node, b: A.Node, w: int) -> None:
        h = self.hood
        assert h is not None
        if w == 1:
            self.fgen(c)
            self.fgen(a)
            self.fgen(b)
            self.femit("FMUX")
            return
        pc, pa, pb = self.fcomponents(c), self.fcomponents(a), self.fcomponents(b)
        for i in range(w):
            self.femit("FLOCAL", pc)
            self.femit("FLOCAL", pa + i)
            self.femit("FLOCAL", pb + i)
            self.femit("FMUX")
        self.femit("FSLIDE", w, 1 + 2 * w)

    def f_If(self, n: A.If) -> None:  # per neighbour both sides are computed: they are pure
        self.fmux(n.cond, n.then, n.orelse, n.shape.width)  # type: ignore[union-attr]

    def f_Mux(self, n: A.Mux) -> None:
        self.fmux(n.cond, n.then, n.orelse, n.shape.width)  # type: ignore[union-attr]

    def f_MakeStream(self, n: A.MakeStream) -> None:
        self.fgen(n.active)
        self.fgen(n.value)

    def f_StreamPart(self, n: A.StreamPart) -> None:
        w = n.stream.shape.value.width  # type: ignore[union-attr]
        self.fgen(n.stream)
        if n.part == "value":
            self.femit("FSLIDE", w, 1)
        else:
            self.femit("FSLIDE", 0, w)


_ZERO = A.Const(0.0, shape=NUM)


def _sub(loc: Loc, offset: int, width: int) -> Loc:
    if loc.kind == "K":
        return Loc("K", 0, width, loc.values[offset:offset + width])
    return Loc(loc.kind, loc.pos + offset, width, (), loc.hood)


def _pure(n: A.Node) -> bool:
    """No effects and no state: safe to skip or to compute in another order."""
    if isinstance(n, (A.Rep, A.Hood, A.Nbr, A.Loop, A.CallRec, A.If)):
        return False
    if isinstance(n, A.Prim) and n.name in ("mov", "rgb", "red", "green", "blue", "probe", "rnd"):
        return False
    return all(_pure(c) for c in _children(n))


def _mark_fields(n: A.Node, fieldvars: set, out: dict[int, bool], env: dict) -> bool:
    """Record for each node of a neighbourhood body whether it differs per neighbour."""
    if isinstance(n, A.Nbr):
        _mark_fields(n.value, set(), {}, env)
        r = True
    elif isinstance(n, A.NbrSense):
        r = True
    elif isinstance(n, A.Var):
        r = n.binding in fieldvars
    elif isinstance(n, A.Hood):
        r = False
    elif isinstance(n, A.Let):
        fv = _mark_fields(n.value, fieldvars, out, env)
        r = _mark_fields(n.body, fieldvars | {n.binding} if fv else fieldvars, out, env)
    elif isinstance(n, A.Rep):
        if _mark_fields(n.init, fieldvars, out, env) or _mark_fields(n.update, fieldvars, out, env):
            raise CompileError(n.span, "a rep inside a neighbourhood operation cannot depend on the neighbours")
        r = False
    else:
        r = False
        for c in _children(n):
            r = _mark_fields(c, fieldvars, out, env) or r
        if r and isinstance(n, A.Loop):
            raise CompileError(n.span, "a loop cannot depend on the neighbours")
    out[id(n)] = r
    return r


def pair_components(sa, sb, flat: bool = False) -> list[tuple[int | None, int | None]]:
    """For an elementwise op: which component of a and of b makes each result component.

    Numbers broadcast over tuples; a shorter tuple is padded with zeros (None)."""
    if flat:
        na, nb = sa.width, sb.width
        if na == 1 and nb > 1 and not isinstance(sa, TupShape):
            return [(0, i) for i in range(nb)]
        if nb == 1 and na > 1 and not isinstance(sb, TupShape):
            return [(i, 0) for i in range(na)]
        return [(i if i < na else None, i if i < nb else None) for i in range(max(na, nb))]
    out: list[tuple[int | None, int | None]] = []

    def walk(a, b, oa: int | None, ob: int | None) -> None:
        if isinstance(a, TupShape) and isinstance(b, TupShape):
            for i in range(max(len(a.items), len(b.items))):
                ai = a.items[i] if i < len(a.items) else None
                bi = b.items[i] if i < len(b.items) else None
                walk(ai if ai is not None else NUM, bi if bi is not None else NUM,
                     None if ai is None or oa is None else oa + a.offset(i),
                     None if bi is None or ob is None else ob + b.offset(i))
        elif isinstance(a, TupShape):
            for i, item in enumerate(a.items):
                walk(item, b, None if oa is None else oa + a.offset(i), ob)
        elif isinstance(b, TupShape):
            for i, item in enumerate(b.items):
                walk(a, item, oa, None if ob is None else ob + b.offset(i))
        else:
            out.append((oa, ob))

    walk(sa, sb, 0, 0)
    return out


def lower_program(typed: Typed) -> Lowered:
    prog = Program(typed)
    main = FnGen(prog)
    main.gen(typed.main)
    main.emit("RET")
    functions = []
    for inst in typed.instances:
        nargs = sum(s.width for s in inst.param_shapes)
        g = FnGen(prog, nargs)
        pos = 0
        for p, s in zip(inst.params, inst.param_shapes):
            g.env[p] = Loc("S", pos, s.width)
            pos += s.width
        assert inst.body is not None
        g.gen(inst.body)
        g.slide(inst.shape.width, nargs)  # RET wants exactly the result above the frame base
        g.emit("RET")
        functions.append((g.out, nargs, inst.shape.width))
    out_shape = typed.main.shape
    if isinstance(out_shape, StreamShape):
        out_shape = out_shape.value
    return Lowered(main.out, functions, prog.consts, prog.nstate, prog.nexport, prog.ndomain,
                   typed.main.shape.width, [name for name, _ in typed.probes], typed.symbols,  # type: ignore[union-attr]
                   out_shape, prog.mirrors)


__all__ = ["Lowered", "lower_program", "components", "pair_components"]
