"""Part of pass 7, lower: a neighbourhood operation becomes a field section.

Everything in its body that does not depend on a neighbour is evaluated first, on S, by the
scalar code generator ("hoisted"), and so are the values `nbr` exports; then the section,
between FBEGIN (or FBEGINIF, inside a branch that owns a domain) and the fold, computes one
float per neighbour on F and folds them into the result. Sections never nest: a neighbourhood
operation inside another's body does not depend on the neighbours, so it is hoisted too.
"""

from __future__ import annotations

from contextlib import AbstractContextManager
from typing import Protocol

from . import ast as A
from . import prims
from .asm import Ins
from .errors import CompileError, Diagnostics, Span
from .opcodes import table
from .shapes import NUM, TupShape, pair_components
from .slots import MAX_SLOT, Loc, Slots, TooMany
from .walk import children


class ScalarGen(Protocol):
    """What a field section needs of the scalar code generator (lower.FnGen is one): where it is,
    what it has bound, and the few ways a section may change it. Fields never reach into its
    code list or its counters otherwise."""

    slots: Slots
    diag: Diagnostics
    shares: set[A.Binding]           # the variables of the shares around
    domain: int | None               # the domain flag of the branch being lowered
    proc: tuple[int, int, int] | None  # in a process instance: process, instance, export block
    pflag: int                       # 1 + the branch's instance flag, 0 none

    @property
    def sp(self) -> int: ...         # the S depth, from the frame base

    @property
    def pos(self) -> tuple[str, int, int] | None: ...   # of the node being lowered (debug section)

    @property
    def span(self) -> Span | None: ...   # of the node being lowered (errors)

    def gen(self, n: A.Node) -> None: ...            # push n's value on S
    def emit(self, op: str, *args: int) -> None: ...  # one scalar instruction
    def append(self, *code: Ins) -> None: ...         # instructions made elsewhere (a section)
    def pushed(self, width: int) -> None: ...         # a value of this width is on S now
    def slide(self, keep: int, drop: int) -> None: ...
    def simple_loc(self, n: A.Node) -> Loc | None: ...
    def lookup(self, b: A.Binding) -> Loc | None: ...
    def bind(self, b: A.Binding, loc: Loc | None) -> None: ...   # None: unbind
    def located(self, n: A.Node) -> AbstractContextManager[None]: ...  # code from n, restored after
    def hoisting(self) -> AbstractContextManager[list[Ins]]: ...      # collect the code emitted within

_ZERO = A.Const(0.0, shape=NUM)


def lower_hood(gen: ScalarGen, n: A.Hood) -> None:
    """Lower the neighbourhood operation n in place of gen's next value: its hoisted code, then
    its field section."""
    w = n.shape.width  # type: ignore[union-attr]
    sec = FieldSection(gen, gen.slots.new_hood())
    bad = mark_fields(n.body, set(), sec.fieldy, gen.shares)
    if n.key is not None:
        assert n.key_binding is not None
        bad += mark_fields(n.key, {n.key_binding}, sec.fieldy, gen.shares)
    if bad:
        for e in bad:
            gen.diag.add(e)
        gen.pushed(w)  # as if its value were pushed: no code is made once there are errors
        return
    kind = table().hood(n.kind).kind
    sp0 = gen.sp
    with gen.hoisting() as hoisted_code:  # the scalar code the section's body asks for
        sec.fgen(n.body)
        if n.key is not None:
            gen.bind(n.key_binding, Loc("F", 0, w, hood=sec.uid))  # type: ignore[arg-type]
            sec.fgen(n.key)
            kw = n.key.shape.width  # type: ignore[union-attr]
            if kw == 0:  # every key the empty tuple: all tie, as a key of zeros does
                sec.zero()
            fold = Ins("FOLDKEY", (kind, max(kw, 1), w), gen.pos)
        elif w == 1:
            fold = Ins("FOLD", (kind,), gen.pos)
        else:
            fold = Ins("FOLDN", (kind, w), gen.pos)
    hoisted = gen.sp - sp0
    gen.append(*hoisted_code)
    if w:  # the fold of empty tuples is the empty tuple: no section (the VM refuses folds of width 0)
        if gen.proc is not None:  # the neighbours running this instance's key (with its branch's flag)
            gen.append(Ins("FBEGINKEY", (gen.proc[0], gen.proc[1], gen.pflag), gen.pos))
        else:
            gen.append(Ins("FBEGIN", (), gen.pos) if gen.domain is None else
                       Ins("FBEGINIF", (gen.domain,), gen.pos))
        gen.append(*sec.code, fold)
    gen.pushed(w)
    gen.slide(w, hoisted)


def mark_fields(n: A.Node, fieldvars: set, out: dict[int, bool], shares: set) -> list[CompileError]:
    """Record in `out`, for each node of a neighbourhood body, whether it differs per neighbour;
    return the errors: state that would depend on the neighbours. `shares` are the variables of
    the shares around: each is the field of the neighbours' share values here."""
    bad: list[CompileError] = []
    _mark(n, fieldvars | shares, out, bad, shares)
    return bad


def _mark(n: A.Node, fieldvars: set, out: dict[int, bool], bad: list[CompileError], shares: set) -> bool:
    if isinstance(n, A.Nbr):
        _mark(n.value, set(), {}, bad, shares)
        for v in _share_reads(n.value, shares):
            bad.append(CompileError(v.span, f"'{v.binding.name}' is a share's variable: inside a neighbourhood "
                                    f"operation it already is the neighbours' values, so write it without 'nbr'"))
        r = True
    elif isinstance(n, A.NbrSense):
        r = True
    elif isinstance(n, A.Var):
        r = n.binding in fieldvars
    elif isinstance(n, A.Hood):
        r = False
    elif isinstance(n, A.Let):
        fv = _mark(n.value, fieldvars, out, bad, shares)
        r = _mark(n.body, fieldvars | {n.binding} if fv else fieldvars, out, bad, shares)
    elif isinstance(n, A.Rep):
        if _mark(n.init, fieldvars, out, bad, shares) or _mark(n.update, fieldvars, out, bad, shares):
            word = "share" if isinstance(n, A.Share) else "rep"
            bad.append(CompileError(n.span, f"a {word} inside a neighbourhood operation cannot depend on "
                                    "the neighbours"))
        r = False
    else:
        r = False
        for c in children(n):
            r = _mark(c, fieldvars, out, bad, shares) or r
        if r and isinstance(n, (A.Loop, A.Spawn)):
            word = "loop" if isinstance(n, A.Loop) else "spawn"
            bad.append(CompileError(n.span, f"a {word} cannot depend on the neighbours"))
    out[id(n)] = r
    return r


def _share_reads(n: A.Node, shares: set) -> list[A.Var]:
    """The uses of share variables in n, outside the neighbourhood operations it holds."""
    if not shares:
        return []
    out, todo = [], [n]
    while todo:
        m = todo.pop()
        if isinstance(m, A.Var) and m.binding in shares:
            out.append(m)
        elif not isinstance(m, A.Hood):
            todo.extend(children(m))
    return out


class FieldSection:
    """The field code of one neighbourhood operation; gen, the function's scalar code
    generator, evaluates what is hoisted out of it."""

    def __init__(self, gen: ScalarGen, uid: int):
        self.gen = gen
        self.uid = uid
        self.code: list = []
        self.fsp = 0  # F depth
        self.fieldy: dict[int, bool] = {}  # node id: does it differ per neighbour?
        self.hoisted: dict[int, Loc] = {}  # node id: where its hoisted value is on S

    def emit(self, op: str, *args: int) -> None:
        self.code.append(Ins(op, tuple(args), self.gen.pos))
        o = table().op(op)
        self.fsp += o.effect("fpush", args) - o.effect("fpop", args)
        if self.fsp > MAX_SLOT:
            raise TooMany(self.gen.span, "a neighbourhood expression is too wide for the VM (over 256 fields)")

    def hoist(self, n: A.Node) -> Loc:
        """Evaluate a neighbour-independent value before the field section (once)."""
        loc = self.gen.simple_loc(n)
        if loc is not None and loc.kind == "S":
            return loc
        if id(n) not in self.hoisted:
            pos = self.gen.sp
            self.gen.gen(n)
            self.hoisted[id(n)] = Loc("S", pos, n.shape.width)  # type: ignore[union-attr]
        return self.hoisted[id(n)]

    def scalar(self, loc: Loc, i: int) -> None:
        """Push a field equal everywhere to component i of a hoisted value."""
        if loc.pos + i >= MAX_SLOT:
            raise TooMany(self.gen.span, "too many local values in one function for the VM (over 256)")
        self.emit("FSCALAR", loc.pos + i)

    def zero(self) -> None:
        self.scalar(self.hoist(_ZERO), 0)

    def fgen(self, n: A.Node) -> None:
        """Push n's components as fields. An error is reported and the section goes on as if
        n's fields were pushed, to find more."""
        with self.gen.located(n):
            start = self.fsp
            try:
                if not self.fieldy.get(id(n), False):
                    loc = self.hoist(n)
                    for i in range(n.shape.width):  # type: ignore[union-attr]
                        self.scalar(loc, i)
                else:
                    m = getattr(self, "f_" + type(n).__name__, None)
                    if m is None:
                        raise CompileError(n.span, "this cannot be computed for each neighbour; "
                                           "move it outside the neighbourhood operation")
                    m(n)
            except TooMany:
                raise
            except CompileError as e:
                self.gen.diag.add(e)
                self.fsp = start + n.shape.width  # type: ignore[union-attr]
            assert self.fsp == start + n.shape.width, (type(n).__name__, self.fsp, start)  # type: ignore[union-attr]

    def components(self, n: A.Node) -> int:
        """Push n as fields and return the F position of its first component."""
        pos = self.fsp
        self.fgen(n)
        return pos

    def f_Nbr(self, n: A.Nbr) -> None:
        gen, slots = self.gen, self.gen.slots
        w = n.shape.width  # type: ignore[union-attr]
        loc = gen.simple_loc(n.value)
        if loc is not None and loc.kind == "REP":
            # (nbr x) of a rep variable sends x as the round leaves it: its new state, mirrored
            for i in range(w):
                self.emit("FNBR", slots.mirror(gen.proc, loc.pos + i, n.span))
            return
        rep_parts = slots.sharing.mirror.get(id(n))
        if rep_parts is not None:  # a rep's value: what its share export or its mirror sends (exports.py)
            for rep, i in rep_parts:
                state, export, proc = slots.reps[rep]
                self.emit("FNBR", export + i if export >= 0 and proc == gen.proc else
                          slots.mirror(gen.proc, state + i, n.span))
            return
        same = slots.sharing.same.get(id(n))
        if same is not None and same in slots.shared:  # the same value, exported by an earlier site
            for i in range(w):
                self.emit("FNBR", slots.shared[same] + i)
            return
        slot = slots.alloc("export", w, n.span)
        if same is not None:
            slots.shared[same] = slot
        gen.gen(n.value)
        gen.emit("EXPORT", slot) if w == 1 else gen.emit("EXPORTN", slot, w) if w else None
        for i in range(w):
            self.emit("FNBR", slot + i)

    def f_NbrSense(self, n: A.NbrSense) -> None:
        self.emit(prims.NBR_SENSE[n.what])

    def f_Var(self, n: A.Var) -> None:
        loc = self.gen.lookup(n.binding)
        assert loc is not None, "a variable lowered before its binding"
        if loc.kind == "SHARE":  # the neighbours' latest share values
            for i in range(n.shape.width):  # type: ignore[union-attr]
                self.emit("FNBR", loc.export + i)
            return
        if loc.kind != "F" or loc.hood != self.uid:
            raise CompileError(n.span, "a neighbour field of one neighbourhood operation cannot be used "
                               "inside another")
        for i in range(n.shape.width):  # type: ignore[union-attr]
            self.emit("FLOCAL", loc.pos + i)

    def f_Tup(self, n: A.Tup) -> None:
        for x in n.items:
            self.fgen(x)

    def f_Let(self, n: A.Let) -> None:
        outer = self.gen.lookup(n.binding)
        if self.fieldy.get(id(n.value), False):
            pos = self.fsp
            self.fgen(n.value)
            w = n.value.shape.width  # type: ignore[union-attr]
            self.gen.bind(n.binding, Loc("F", pos, w, hood=self.uid))
            self.fgen(n.body)
            if w:
                self.emit("FSLIDE", n.body.shape.width, w)  # type: ignore[union-attr]
        else:
            self.gen.bind(n.binding, self.hoist(n.value))
            self.fgen(n.body)
        if outer is not None:
            self.gen.bind(n.binding, outer)

    def f_Prim(self, n: A.Prim) -> None:
        info = prims.info(n.name)
        assert info is not None
        if info.kind in ("arith", "pointwise2", "logic") or (info.kind in ("compare", "minmax")
                                                              and n.args[0].shape.width == 1
                                                              and n.args[1].shape.width == 1):
            a, b = n.args
            fid = table().function(info.op).fid  # type: ignore[arg-type]
            if a.shape.width == 1 and b.shape.width == 1:  # type: ignore[union-attr]
                self.fgen(a)
                self.fgen(b)
                self.emit("FBIN", fid)
                return
            pa, pb = self.components(a), self.components(b)
            base = self.fsp
            for ia, ib in pair_components(a.shape, b.shape):
                self.emit("FLOCAL", pa + ia) if ia is not None else self.zero()
                self.emit("FLOCAL", pb + ib) if ib is not None else self.zero()
                self.emit("FBIN", fid)
            self.emit("FSLIDE", self.fsp - base, base - pa)
            return
        if info.kind == "pointwise1":
            fid = table().function(info.op).fid  # type: ignore[arg-type]
            w = n.shape.width  # type: ignore[union-attr]
            if w == 1:
                self.fgen(n.args[0])
                self.emit("FUN", fid)
                return
            p = self.components(n.args[0])
            for i in range(w):
                self.emit("FLOCAL", p + i)
                self.emit("FUN", fid)
            self.emit("FSLIDE", w, w)
            return
        if info.kind == "elt" and isinstance(n.args[1], A.Const):
            t = n.args[0]
            ts: TupShape = t.shape  # type: ignore[assignment]
            off, w = ts.offset(int(n.args[1].value)), n.shape.width  # type: ignore[union-attr]
            loc = self.gen.lookup(t.binding) if isinstance(t, A.Var) else None
            if loc is not None and loc.kind == "F" and loc.hood == self.uid:
                for i in range(w):
                    self.emit("FLOCAL", loc.pos + off + i)
                return
            self.fgen(t)
            if ts.width - off - w:
                self.emit("FSLIDE", 0, ts.width - off - w)
            if off:
                self.emit("FSLIDE", w, off)
            return
        if info.kind == "all":
            base = self.fsp
            for a in n.args:
                self.fgen(a)
            w = n.shape.width  # type: ignore[union-attr]
            if self.fsp - base - w:
                self.emit("FSLIDE", w, self.fsp - base - w)
            return
        raise CompileError(n.span, f"'{n.name}' cannot be applied to a neighbour field here; "
                           "compute it outside the neighbourhood operation")

    def mux(self, c: A.Node, a: A.Node, b: A.Node, w: int) -> None:
        if w == 1:
            self.fgen(c)
            self.fgen(a)
            self.fgen(b)
            self.emit("FMUX")
            return
        pc, pa, pb = self.components(c), self.components(a), self.components(b)
        for i in range(w):
            self.emit("FLOCAL", pc)
            self.emit("FLOCAL", pa + i)
            self.emit("FLOCAL", pb + i)
            self.emit("FMUX")
        self.emit("FSLIDE", w, 1 + 2 * w)

    def f_If(self, n: A.If) -> None:  # per neighbour both sides are computed: they are pure
        self.mux(n.cond, n.then, n.orelse, n.shape.width)  # type: ignore[union-attr]

    def f_Mux(self, n: A.Mux) -> None:
        self.mux(n.cond, n.then, n.orelse, n.shape.width)  # type: ignore[union-attr]

    def f_MakeStream(self, n: A.MakeStream) -> None:
        self.fgen(n.active)
        self.fgen(n.value)

    def f_StreamPart(self, n: A.StreamPart) -> None:
        w = n.stream.shape.value.width  # type: ignore[union-attr]
        self.fgen(n.stream)
        if n.part == "value":
            self.emit("FSLIDE", w, 1)
        else:
            self.emit("FSLIDE", 0, w)
