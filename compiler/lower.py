"""Pass 7, lower: typed tree to VM instructions (asm.Ins), tuples flattened to scalars.

Scalar code keeps every value on S: a let is a stack slot, a tuple is its components side by
side. This file is the driver and the scalar code; a neighbourhood operation becomes a field
section (fields.py); where values live, and the slots the program shares, is slots.py.

An error is reported and lowering goes on as if the value were computed, to find more; a VM
limit exceeded (slots.TooMany) ends the pass.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass

from . import ast as A
from . import prims
from .asm import Ins, Label
from .bytecode import ProcEntry
from .errors import CompileError, Diagnostics, Span
from .exports import Sharing
from .fields import lower_hood
from .infer import Instance, Typed
from .opcodes import table
from .shapes import NUM, StreamShape, TupShape, pair_components
from .slots import MAX_SLOT, Loc, Slots, TooMany, domain_branches, f32
from .walk import contains_hood, pure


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
    procs: list[ProcEntry]


class FnGen:
    """The code of one function (main, or a recursive function instance): scalar code here, each
    neighbourhood operation through fields.lower_hood."""

    def __init__(self, slots: Slots, diag: Diagnostics, sp: int = 0):
        self.slots = slots
        self.diag = diag
        self.out: list = []  # instructions and labels
        self.sp = sp  # S depth, from the frame base
        self.env: dict[A.Binding, Loc] = {}
        self.shares: set[A.Binding] = set()  # the variables of shares (their bodies hold neighbourhood operations)
        self.domain: int | None = None  # the domain flag of the branch being lowered
        self.proc: tuple[int, int, int] | None = None  # in a process instance: process, instance, export block
        self.pflag = 0  # in a process instance: 1 + the instance flag of the branch being lowered, 0 none
        self.pflags = 0  # instance flags handed out in this instance
        self.pos: tuple[str, int, int] | None = None  # of the node being lowered, for the debug section
        self.span: Span | None = None  # of the node being lowered, for errors
        self.labels = 0
        self.fn = table().function

    # ---- what a field section may do (fields.ScalarGen) ------------------------------------
    def append(self, *code: Ins) -> None:
        self.out.extend(code)

    def pushed(self, width: int) -> None:
        self.sp += width

    def lookup(self, b: A.Binding) -> Loc | None:
        return self.env.get(b)

    def bind(self, b: A.Binding, loc: Loc | None) -> None:
        if loc is None:
            self.env.pop(b, None)
        else:
            self.env[b] = loc

    @contextmanager
    def located(self, n: A.Node) -> Iterator[None]:
        saved = self.pos, self.span
        if n.span is not None:
            self.pos, self.span = (n.span.file, n.span.line, n.span.col), n.span
        try:
            yield
        finally:
            self.pos, self.span = saved

    @contextmanager
    def hoisting(self) -> Iterator[list[Ins]]:
        outer, self.out = self.out, []
        collected = self.out
        try:
            yield collected
        finally:
            self.out = outer

    # ---- emission -------------------------------------------------------------------------
    def at(self, n: A.Node) -> None:
        """Code from here on comes from n (for the debug section and for errors)."""
        if n.span is not None:
            self.pos, self.span = (n.span.file, n.span.line, n.span.col), n.span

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
            self.emit("CONST", self.slots.const(x, self.span))

    def slide(self, keep: int, drop: int) -> None:
        while drop > 0:  # a one-byte operand: more than 255 scalars are dropped in steps
            step = min(drop, 0xFF)
            self.emit("POP", step) if keep == 0 else self.emit("SLIDE", keep, step)
            drop -= step

    def read(self, loc: Loc, offset: int, width: int, span: Span | None) -> None:
        """Push components [offset, offset+width) of a located value."""
        if loc.kind == "S":
            p = loc.pos + offset
            if p >= MAX_SLOT:
                raise TooMany(span or self.span, "too many local values in one function for the VM (over 256)")
            self.emit("LOCAL", p) if width == 1 else self.emit("LOCALN", p, width) if width else None
        elif loc.kind in ("REP", "SHARE"):  # a share's variable, outside a neighbourhood operation: its own value
            s = loc.pos + offset
            self.emit("GETREP", s) if width == 1 else self.emit("GETREPN", s, width) if width else None
        elif loc.kind == "K":
            for v in loc.values[offset:offset + width]:
                self.number(v)
        else:
            raise CompileError(span, "a neighbour's value is used outside its neighbourhood operation")

    # ---- scalar code ----------------------------------------------------------------------
    def gen(self, n: A.Node) -> None:
        """Push n's value. An error is reported and lowering goes on as if the value were pushed."""
        saved = self.pos, self.span
        if n.span is not None:
            self.pos, self.span = (n.span.file, n.span.line, n.span.col), n.span
        start = self.sp
        try:
            getattr(self, "g_" + type(n).__name__)(n)
        except TooMany:
            raise
        except CompileError as e:
            self.diag.add(e)
            self.sp = start + n.shape.width  # type: ignore[union-attr]
        assert self.sp == start + n.shape.width, (type(n).__name__, self.sp, start, n.shape)  # type: ignore[union-attr]
        self.pos, self.span = saved

    def g_Const(self, n: A.Const) -> None:
        self.number(n.value)

    def g_SymConst(self, n: A.SymConst) -> None:
        self.number(float(self.slots.symbol_ids[n.name]))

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
            return Loc("K", 0, 1, (float(self.slots.symbol_ids[v.name]),))
        if isinstance(v, A.Var):
            return self.env[v.binding]
        return None

    def g_Let(self, n: A.Let) -> None:
        outer = self.env.get(n.binding)  # a closure's captured value may be bound again inside
        loc = self.simple_loc(n.value)
        if loc is not None and loc.kind == "SHARE":  # another name for a share's variable is its own value
            loc = Loc("REP", loc.pos, loc.width)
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
        self.elementwise(info.op, n.args[0], n.args[1], n.shape)  # type: ignore[arg-type]

    p_pointwise2 = p_arith

    def p_pointwise1(self, n: A.Prim, info: prims.PrimInfo) -> None:
        self.gen(n.args[0])
        w = n.shape.width  # type: ignore[union-attr]
        if n.shape == NUM:
            self.emit(info.op)  # type: ignore[arg-type]
        elif w:
            self.emit("VUN", self.fn(info.op).fid, w)  # type: ignore[arg-type]

    def p_logic(self, n: A.Prim, info: prims.PrimInfo) -> None:
        self.gen(n.args[0])
        self.gen(n.args[1])
        self.emit(info.op)  # type: ignore[arg-type]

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
            self.emit(info.op)  # type: ignore[arg-type]
            return
        before = self.sp
        la, lb = self.operands(a, b)
        self.lex(info.op, la, lb, a.shape, b.shape)  # type: ignore[arg-type]
        self.release(before, 1)

    def p_minmax(self, n: A.Prim, info: prims.PrimInfo) -> None:
        a, b = n.args
        if n.shape == NUM:
            self.gen(a)
            self.gen(b)
            self.emit(info.op)  # type: ignore[arg-type]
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
            if isinstance(t, A.Tup) and all(pure(x) for x in t.items):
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
            self.lex("EQ", lx, lt.part(ts.offset(k), s.width), x.shape, s)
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
            key_loc = lt.part(ts.offset(j), k.shape.width)  # type: ignore[union-attr]
            self.lex("EQ", lk, key_loc, k.shape, k.shape)
            self.read(lt, ts.offset(j), w, t.span)
            self.read(acc, 0, w, None)
            self.emit("MUXN", w) if w > 1 else self.emit("MUX")
            self.slide(w, w)
        self.release(before, w)

    def p_sense(self, n: A.Prim, info: prims.PrimInfo) -> None:
        self.emit(info.op)  # type: ignore[arg-type]

    def p_actuate(self, n: A.Prim, info: prims.PrimInfo) -> None:
        self.gen(n.args[0])
        self.emit(info.op)  # type: ignore[arg-type]

    def p_rnd(self, n: A.Prim, info: prims.PrimInfo) -> None:
        self.gen(n.args[0])
        self.gen(n.args[1])
        self.emit("RND")

    def p_probe(self, n: A.Prim, info: prims.PrimInfo) -> None:
        name, v = n.args
        if self.slots.probe_ids[name.name] >= MAX_SLOT:  # type: ignore[attr-defined]
            raise TooMany(n.span, f"the program has more than {MAX_SLOT} probes")
        self.gen(v)
        if v.shape.width:  # type: ignore[union-attr]
            self.emit("PROBE", self.slots.probe_ids[name.name], v.shape.width)  # type: ignore[attr-defined,union-attr]

    def p_all(self, n: A.Prim, info: prims.PrimInfo) -> None:
        before = self.sp
        for a in n.args:
            self.gen(a)
        self.release(before, n.shape.width)  # type: ignore[union-attr]

    # ---- state, choice, streams -----------------------------------------------------------
    def bind_target(self, target: A.Binding | list, shape, slot: int, export: int = -1) -> None:
        """Bind a rep's (or, with its export slot, a share's) variables to its state slots."""
        if isinstance(target, A.Binding):
            self.env[target] = Loc("REP", slot, shape.width) if export < 0 else \
                Loc("SHARE", slot, shape.width, export=export)
            if export >= 0:
                self.shares.add(target)
            return
        for t, s in zip(target, shape.items):
            self.bind_target(t, s, slot, export)
            slot += s.width
            export += s.width if export >= 0 else 0

    def g_Rep(self, n: A.Rep) -> None:
        """A rep, or a share: a rep whose value is also exported, stored and exported in one step
        by SHARE, so a neighbour's next round reads what this round's share gave (without a
        neighbourhood operation in its body nothing reads the export, and a share is a rep)."""
        w = n.shape.width  # type: ignore[union-attr]
        if w == 0:  # nothing to keep: the update sees the empty value
            self.gen(n.init)
            self.bind_target(n.target, n.shape, 0)
            self.gen(n.update)
            return
        shared = isinstance(n, A.Share) and contains_hood(n.update, self.slots.hood_memo)
        slot = self.slots.alloc("state", w, n.span)
        export = self.slots.alloc("export", w, n.span) if shared else -1
        self.slots.reps[id(n)] = slot, export, self.proc
        skip = self.label("rep")
        self.emit("REPFRESH", slot, skip)
        self.gen(n.init)
        self.emit("PUTREP", slot) if w == 1 else self.emit("PUTREPN", slot, w)
        self.place(skip)
        self.bind_target(n.target, n.shape, slot, export)
        self.gen(n.update)
        if shared:
            self.emit("SHARE", slot, export) if w == 1 else self.emit("SHAREN", slot, export, w)
        else:
            self.emit("SETREP", slot) if w == 1 else self.emit("SETREPN", slot, w)

    g_Share = g_Rep

    def branch(self, body: A.Node) -> None:
        saved = self.domain, self.pflag
        if contains_hood(body, self.slots.hood_memo):
            if self.proc is not None:  # a flag of the instance, in its export block after key and status
                self.pflags += 1
                self.pflag = self.pflags
                self.emit("DOMAIN", self.proc[2] + 1 + self.pflag)
            else:
                self.domain = self.slots.domain()
                self.emit("DOMAIN", self.domain)
        self.gen(body)
        self.domain, self.pflag = saved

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
        if isinstance(s, A.MakeStream) and pure(s.active if n.part == "value" else s.value):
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
        k = self.slots.alloc("state", 1, n.span)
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

    def g_Spawn(self, n: A.Spawn) -> None:
        """SPAWN admits this round's instances; then each instance's copy of the process runs if
        it holds a key, in its own state slots and export block (key, status, its branches' flags,
        its exports), every block laid out alike, and gives (tup key value): (inf 0...) when the
        instance is free or the process left it this round."""
        q = len(self.slots.procs)
        if q >= MAX_SLOT:
            raise TooMany(n.span, f"the program has more than {MAX_SLOT} spawns")
        self.slots.procs.append(None)  # type: ignore[arg-type]
        self.gen(n.keys)
        if n.keys.shape.width > 0xFF:  # type: ignore[union-attr]
            raise TooMany(n.keys.span, "a spawn starts at most 255 keys a round")
        self.emit("SPAWN", q, n.keys.shape.width)  # type: ignore[union-attr]
        nflag = len(domain_branches(n.copies[0], self.slots.hood_memo, []))
        w = n.copies[0].shape.items[0].width  # type: ignore[union-attr]
        blocks = []
        for j, (body, kb) in enumerate(zip(n.copies, n.copy_keys)):
            export, state = self.slots.alloc("export", 2 + nflag, n.span), self.slots.nstate
            saved = self.proc, self.pflag, self.pflags, self.domain
            self.proc, self.pflag, self.pflags, self.domain = (q, j, export), 0, 0, None
            k = self.sp
            self.emit("PROCKEY", q, j)
            free, end = self.label("free"), self.label("end")
            self.read(Loc("S", k, 1), 0, 1, n.span)
            self.emit("INF")
            self.emit("LT")
            self.emit("JZ", free)
            self.sp -= 1
            self.env[kb] = Loc("S", k, 1)
            self.gen(body)  # k, value, status
            self.emit("PROCEND", q, j)  # k, value, stays
            stays = Loc("S", self.sp - 1, 1)
            self.read(stays, 0, 1, n.span)
            self.read(Loc("S", k, 1), 0, 1, n.span)
            self.emit("INF")
            self.emit("MUX")  # the key, or inf where the process left
            if w:
                self.read(stays, 0, 1, n.span)
                self.read(Loc("S", k + 1, w), 0, w, n.span)
                self.emit("ZERO")
                self.emit("SPLAT", w) if w > 1 else None
                self.emit("MUX") if w == 1 else self.emit("MUXN", w)
            self.slide(1 + w, 2 + w)
            self.emit("JMP", end)
            self.place(free)
            self.sp = k + 1  # the key, inf
            if w:
                self.emit("ZERO")
                self.emit("SPLAT", w) if w > 1 else None
            self.place(end)
            assert self.pflags == nflag, (self.pflags, nflag)
            self.proc, self.pflag, self.pflags, self.domain = saved
            blocks.append((export, self.slots.nexport - export, state, self.slots.nstate - state))
        export, es, state, ss = blocks[0]
        if any(b != (export + j * es, es, state + j * ss, ss) for j, b in enumerate(blocks)):
            raise CompileError(n.span, "internal: the instances of this spawn are not laid out alike")
        if max(export, es, nflag, state, ss) > 0xFF:  # the table's one-byte fields
            raise TooMany(n.span, "this spawn's instances are too large for the VM's process table "
                          "(at most 255 export or state slots each)")
        self.slots.procs[q] = ProcEntry(n.capacity, export, es, nflag, state, ss)

    def g_CallRec(self, n: A.CallRec) -> None:
        for a in n.args:
            self.gen(a)
        inst: Instance = n.instance  # type: ignore[assignment]
        if inst.index >= MAX_SLOT:
            raise TooMany(n.span, f"the program needs more than {MAX_SLOT} recursive functions (one for each "
                          "recursive def and shape of its arguments)")
        self.emit("CALL", inst.index)
        self.sp += n.shape.width - sum(a.shape.width for a in n.args)  # type: ignore[union-attr]

    def g_Nbr(self, n: A.Nbr) -> None:
        raise CompileError(n.span, "'nbr' is meaningful only inside a neighbourhood operation")

    def g_NbrSense(self, n: A.NbrSense) -> None:
        raise CompileError(n.span, f"'{n.what}' is meaningful only inside a neighbourhood operation")

    # ---- neighbourhoods: field sections ---------------------------------------------------
    def g_Hood(self, n: A.Hood) -> None:
        lower_hood(self, n)


def lower_program(typed: Typed, sharing: Sharing, diag: Diagnostics) -> Lowered | None:
    """The instructions of main and of each recursive function instance, the nbr sites sending
    the exports `sharing` says; None after errors."""
    try:
        slots = Slots(typed, sharing)
        main = FnGen(slots, diag)
        main.gen(typed.main)
        main.at(typed.main)
        main.emit("RET")
        functions = []
        for inst in typed.instances:
            nargs = sum(s.width for s in inst.param_shapes)
            g = FnGen(slots, diag, nargs)
            pos = 0
            for p, s in zip(inst.params, inst.param_shapes):
                g.env[p] = Loc("S", pos, s.width)
                pos += s.width
            assert inst.body is not None
            g.gen(inst.body)
            g.at(inst.body)
            g.slide(inst.shape.width, nargs)  # RET wants exactly the result above the frame base
            g.emit("RET")
            functions.append((g.out, nargs, inst.shape.width))
    except TooMany as e:
        diag.add(e)
    if diag:
        return None
    out_shape = typed.main.shape
    if isinstance(out_shape, StreamShape):
        out_shape = out_shape.value
    return Lowered(main.out, functions, slots.consts, slots.nstate, slots.nexport, slots.ndomain,
                   typed.main.shape.width, [name for name, _ in typed.probes], typed.symbols,  # type: ignore[union-attr]
                   out_shape, slots.mirrors, slots.procs)
