"""Pass 4, infer shapes: give every expression its static shape, check shapes, and resolve what
shapes decide (variadic operators to binary ones, fold unrolled, len, 1st, recursive function
instances). Returns new nodes; the input tree is left as it was.

An expression with an error is reported and gets the shape UNKNOWN, which goes on as any shape;
an error in an expression that holds an UNKNOWN is not reported, being most likely the first
one's consequence."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

from . import ast as A
from . import prims
from .errors import CompileError, Diagnostics, OverLimit, Span
from .inline import Inlined
from .limits import MAX_DEPTH, MAX_NODES, MAX_VALUE, TOO_DEEP, TOO_LARGE
from .opcodes import table
from .shapes import NUM, SYM, Shape, StreamShape, TupShape, describe, tup
from .walk import instantiate

MAX_INSTANCES = 8  # shape signatures one recursive function may be used at


class _Pending(Shape):
    """The shape of a recursive call whose function is still being inferred."""

    @property
    def width(self) -> int:
        raise CompileError(None, "internal: width of a pending shape")

    def __str__(self) -> str:
        return "?"


PENDING = _Pending()


class _Unknown(Shape):
    """The shape of an expression with an error: it goes on as any shape, so checks that meet
    it are skipped."""

    @property
    def width(self) -> int:
        raise CompileError(None, "internal: width of an unknown shape")

    def __str__(self) -> str:
        return "?"


UNKNOWN = _Unknown()


def _has_unknown(s: Shape | None) -> bool:
    if isinstance(s, TupShape):
        return any(_has_unknown(x) for x in s.items)
    if isinstance(s, StreamShape):
        return _has_unknown(s.value)
    return s is UNKNOWN


@dataclass(eq=False)
class Instance:
    """A recursive function at one signature of argument shapes: compiled once, CALLed."""

    name: str
    params: list[A.Binding]
    param_shapes: tuple[Shape, ...]
    body: A.Node | None = None
    shape: Shape = PENDING
    index: int = 0


@dataclass
class Typed:
    main: A.Node
    instances: list[Instance]
    symbols: list[str] = field(default_factory=list)
    probes: list[tuple[str, Shape]] = field(default_factory=list)


class _Ctx:
    def __init__(self, in_hood: bool = False, fn: str | None = None):
        self.in_hood = in_hood
        self.fn = fn


def _same(a: Shape, b: Shape) -> Shape | None:
    """The shape two values must share, None if they cannot; what an error left unknown stays so."""
    if UNKNOWN in (a, b):
        return UNKNOWN
    if a is PENDING:
        return b
    if b is PENDING:
        return a
    return a if a == b else None


def _scalars(width: int) -> Shape:
    """What a sensor of `width` scalars gives: a number, or a tuple of numbers."""
    return NUM if width == 1 else tup(*([NUM] * width))


class Infer:
    def __init__(self, prog: Inlined, diag: Diagnostics):
        self.prog = prog
        self.diag = diag
        self.env: dict[A.Binding, Shape] = {}
        self.unknown_below: list[bool] = []  # per node being typed: did a part of it get UNKNOWN?
        self.instances: dict[tuple[str, tuple[Shape, ...]], Instance] = {}
        self.symbols: dict[str, None] = {}  # in order of first use (a dict: a list's `in` was quadratic)
        self.probes: dict[str, Shape] = {}
        self.made = 0  # nodes typed so far
        self.in_spawn = 0  # how many process bodies the node being typed is in

    def err(self, span: Span | None, msg: str) -> None:
        raise CompileError(span, msg)

    # ---- entry ----------------------------------------------------------------------------
    def run(self) -> Typed:
        main = self.value(self.node(self.prog.main, _Ctx()))
        if isinstance(main, A.FnVal):
            self.err(main.span, "the program's value is a function; call it")
        # mutually recursive functions may have been typed while another's shape was pending
        for inst in list(self.instances.values()):
            fn = self.prog.functions[inst.name]
            for p, s in zip(fn.params, inst.param_shapes):
                self.env[p] = s
            inst.body = self.vnode(fn.body, _Ctx(fn=inst.name))
        return Typed(main, sorted(self.instances.values(), key=lambda i: i.index), list(self.symbols),
                     list(self.probes.items()))

    def node(self, n: A.Node, ctx: _Ctx) -> A.Node:
        if len(self.unknown_below) >= MAX_DEPTH:  # an unrolled fold, or recursive functions typed one in another
            raise OverLimit(n.span, TOO_DEEP)
        self.made += 1
        if self.made > MAX_NODES:  # folds unrolled in folds
            raise OverLimit(n.span, TOO_LARGE)
        self.unknown_below.append(False)
        try:
            typed = getattr(self, "t_" + type(n).__name__)(n, ctx)
            if isinstance(typed.shape, (TupShape, StreamShape)) and typed.shape.size > MAX_VALUE:
                self.err(n.span, f"this value is too large for the VM: its shape has {typed.shape.size} parts "
                         f"(numbers, symbols and tuples), more than the {MAX_VALUE} its stack could hold")
        except OverLimit:
            raise
        except CompileError as e:
            if not self.unknown_below[-1]:
                self.diag.add(e)
            typed = A.Const(0.0, span=n.span, shape=UNKNOWN)
        finally:
            self.unknown_below.pop()
        if self.unknown_below and _has_unknown(typed.shape):
            self.unknown_below[-1] = True
        return typed

    def value(self, n: A.Node) -> A.Node:
        """Use n where a plain value is needed: a finite stream gives its value."""
        if isinstance(n, A.FnVal):
            what = n.target if isinstance(n.target, str) else getattr(n.target, "name", "this")
            self.err(n.span, f"'{what}' is a function, not a value")
        if isinstance(n.shape, StreamShape):
            return A.StreamPart("value", n, span=n.span, shape=n.shape.value)
        return n

    def vnode(self, n: A.Node, ctx: _Ctx) -> A.Node:
        return self.value(self.node(n, ctx))

    def numbers(self, s: Shape, span: Span | None, what: str) -> None:
        if s == SYM or (isinstance(s, TupShape) and any(c == SYM for c in _leaves(s))):
            self.err(span, f"{what} works on numbers, not symbols")

    # ---- leaves ---------------------------------------------------------------------------
    def t_Const(self, n: A.Const, ctx: _Ctx) -> A.Node:
        return replace(n, shape=NUM)

    def t_SymConst(self, n: A.SymConst, ctx: _Ctx) -> A.Node:
        self.symbols.setdefault(n.name, None)
        return replace(n, shape=SYM)

    def t_Var(self, n: A.Var, ctx: _Ctx) -> A.Node:
        return replace(n, shape=self.env[n.binding])

    def t_FnVal(self, n: A.FnVal, ctx: _Ctx) -> A.Node:
        return n

    def t_Tup(self, n: A.Tup, ctx: _Ctx) -> A.Node:
        items = [self.vnode(x, ctx) for x in n.items]
        return A.Tup(items, span=n.span, shape=TupShape(tuple(i.shape for i in items)))

    def t_Let(self, n: A.Let, ctx: _Ctx) -> A.Node:
        v = self.node(n.value, ctx)
        if isinstance(v, A.FnVal):
            self.err(v.span, "internal: function value reached the shape pass")
        self.env[n.binding] = v.shape
        body = self.node(n.body, ctx)
        if isinstance(body, A.FnVal):  # a let whose value is a function that nothing calls
            self.value(body)
        return A.Let(n.binding, v, body, span=n.span, shape=body.shape)

    # ---- primitives -----------------------------------------------------------------------
    def t_Prim(self, n: A.Prim, ctx: _Ctx) -> A.Node:
        info = prims.info(n.name)
        assert info is not None, n.name
        handler = getattr(self, "p_" + info.kind.replace("-", "_"))
        return handler(n, [self.vnode(a, ctx) if not isinstance(a, A.SymConst) else self.node(a, ctx)
                           for a in n.args], ctx)

    def binary(self, name: str, a: A.Node, b: A.Node, span: Span | None) -> A.Node:
        """A typed binary elementwise operation (+ - * / pow ...), broadcasting and padding."""
        self.numbers(a.shape, a.span, f"'{name}'")
        self.numbers(b.shape, b.span, f"'{name}'")
        return A.Prim(name, [a, b], span=span, shape=elementwise_shape(a.shape, b.shape))

    def p_arith(self, n: A.Prim, args: list[A.Node], ctx: _Ctx) -> A.Node:
        name = n.name
        if not args:
            if name in ("+", "*"):
                return A.Const(0.0 if name == "+" else 1.0, span=n.span, shape=NUM)
            self.err(n.span, f"'{name}' needs at least one argument")
        if len(args) == 1:
            if name == "-":
                return self.p_pointwise1(A.Prim("neg", args, span=n.span), args, ctx)
            if name == "/":
                args = [A.Const(1.0, span=n.span, shape=NUM), args[0]]
            else:
                self.numbers(args[0].shape, args[0].span, f"'{name}'")
                return args[0]
        acc = args[0]
        for b in args[1:]:
            acc = self.binary(name, acc, b, n.span)
        return acc

    p_pointwise2 = p_arith

    def p_pointwise1(self, n: A.Prim, args: list[A.Node], ctx: _Ctx) -> A.Node:
        self.numbers(args[0].shape, args[0].span, f"'{n.name}'")
        return A.Prim(n.name, args, span=n.span, shape=args[0].shape)

    def p_minmax(self, n: A.Prim, args: list[A.Node], ctx: _Ctx) -> A.Node:
        acc = args[0]
        for b in args[1:]:
            if acc.shape != b.shape:
                self.err(b.span, f"'{n.name}' compares values of one shape; this is {describe(b.shape)}, "
                         f"the first is {describe(acc.shape)}")
            self.numbers(b.shape, b.span, f"'{n.name}'")
            acc = A.Prim(n.name, [acc, b], span=n.span, shape=acc.shape)
        return acc

    def p_compare(self, n: A.Prim, args: list[A.Node], ctx: _Ctx) -> A.Node:
        a, b = args
        if SYM in (a.shape, b.shape) or any(SYM in _leaves(x.shape) for x in args):
            if n.name != "=":
                self.err(n.span, f"symbols can only be compared with '=', not '{n.name}'")
            if a.shape != b.shape:  # a symbol equals only itself, never a number
                return A.Const(0.0, span=n.span, shape=NUM)
        return A.Prim(n.name, [a, b], span=n.span, shape=NUM)

    def p_logic(self, n: A.Prim, args: list[A.Node], ctx: _Ctx) -> A.Node:
        if not args:
            return A.Const(1.0 if n.name == "and" else 0.0, span=n.span, shape=NUM)
        for a in args:
            if a.shape != NUM:
                self.err(a.span, f"'{n.name}' takes numbers (truth values), not {describe(a.shape)}")
        acc = args[0]
        for b in args[1:]:
            acc = A.Prim(n.name, [acc, b], span=n.span, shape=NUM)
        if len(args) == 1:  # (and x) is x as a truth value
            acc = A.Prim("not", [A.Prim("not", [acc], span=n.span, shape=NUM)], span=n.span, shape=NUM)
        return acc

    def p_constant(self, n: A.Prim, args: list[A.Node], ctx: _Ctx) -> A.Node:
        return A.Prim(n.name, [], span=n.span, shape=NUM)

    def p_tup(self, n: A.Prim, args: list[A.Node], ctx: _Ctx) -> A.Node:
        return A.Tup(args, span=n.span, shape=TupShape(tuple(a.shape for a in args)))

    def p_nul_tup(self, n: A.Prim, args: list[A.Node], ctx: _Ctx) -> A.Node:
        return A.Tup([], span=n.span, shape=TupShape(()))

    def need_tuple(self, t: A.Node, what: str) -> TupShape:
        if not isinstance(t.shape, TupShape):
            self.err(t.span, f"{what} needs a tuple, but this is {describe(t.shape)}")
        return t.shape  # type: ignore[return-value]

    def elt(self, t: A.Node, i: A.Node, span: Span | None) -> A.Node:
        ts = self.need_tuple(t, "'elt'")
        if isinstance(i, A.Const):
            k = i.value
            if k != int(k) or not 0 <= k < len(ts.items):
                self.err(i.span, f"index {k:g} is out of range for {describe(ts)} (indices start at 0)")
            return A.Prim("elt", [t, i], span=span, shape=ts.items[int(k)])
        if i.shape != NUM:
            self.err(i.span, f"an index must be a number, not {describe(i.shape)}")
        if not ts.items or any(s != ts.items[0] for s in ts.items):
            self.err(i.span, "a computed index needs a tuple whose elements all have one shape "
                     f"({describe(ts)} does not); use a constant index")
        return A.Prim("elt", [t, i], span=span, shape=ts.items[0])

    def p_elt(self, n: A.Prim, args: list[A.Node], ctx: _Ctx) -> A.Node:
        return self.elt(args[0], args[1], n.span)

    def p_nth(self, n: A.Prim, args: list[A.Node], ctx: _Ctx) -> A.Node:
        k = prims.NTH[n.name]
        ts = self.need_tuple(args[0], f"'{n.name}'")
        if k >= len(ts.items):
            self.err(n.span, f"'{n.name}' of {describe(ts)}: it has no element {k}")
        return self.elt(args[0], A.Const(float(k), span=n.span, shape=NUM), n.span)

    def p_len(self, n: A.Prim, args: list[A.Node], ctx: _Ctx) -> A.Node:
        ts = self.need_tuple(args[0], "'len'")
        return A.Const(float(len(ts.items)), span=n.span, shape=NUM)

    def p_find(self, n: A.Prim, args: list[A.Node], ctx: _Ctx) -> A.Node:
        self.need_tuple(args[1], "'find'")
        return A.Prim("find", args, span=n.span, shape=NUM)

    def p_assoc(self, n: A.Prim, args: list[A.Node], ctx: _Ctx) -> A.Node:
        k, t = args
        ts = self.need_tuple(t, "'assoc'")
        if not ts.items:
            self.err(t.span, "'assoc' needs a non-empty tuple of pairs")
        first = ts.items[0]
        for s in ts.items:
            if s != first or not isinstance(s, TupShape) or not s.items:
                self.err(t.span, "'assoc' needs a tuple of tuples, all of one shape, like "
                         "(tup (tup 'a 1) (tup 'b 2))")
        if first.items[0] != k.shape:  # type: ignore[union-attr]
            self.err(k.span, f"the key is {describe(k.shape)} but the pairs start with "
                     f"{describe(first.items[0])}")  # type: ignore[union-attr]
        return A.Prim("assoc", args, span=n.span, shape=first)

    def p_sense(self, n: A.Prim, args: list[A.Node], ctx: _Ctx) -> A.Node:
        return A.Prim(n.name, [], span=n.span, shape=_scalars(prims.info(n.name).width))  # type: ignore[union-attr]

    def p_actuate(self, n: A.Prim, args: list[A.Node], ctx: _Ctx) -> A.Node:
        want = _scalars(prims.info(n.name).width)  # type: ignore[union-attr]
        if args[0].shape != want:
            self.err(args[0].span, f"'{n.name}' takes {describe(want)}, not {describe(args[0].shape)}")
        return A.Prim(n.name, args, span=n.span, shape=want)

    def p_rnd(self, n: A.Prim, args: list[A.Node], ctx: _Ctx) -> A.Node:
        for a in args:
            if a.shape != NUM:
                self.err(a.span, f"'rnd' takes numbers, not {describe(a.shape)}")
        return A.Prim("rnd", args, span=n.span, shape=NUM)

    def p_probe(self, n: A.Prim, args: list[A.Node], ctx: _Ctx) -> A.Node:
        name, v = args
        assert isinstance(name, A.SymConst)
        if name.name in self.probes and self.probes[name.name] != v.shape:
            self.err(n.span, f"probe '{name.name}' shows {describe(v.shape)} here but "
                     f"{describe(self.probes[name.name])} elsewhere")
        self.probes.setdefault(name.name, v.shape)
        return A.Prim("probe", [name, v], span=n.span, shape=v.shape)

    def p_all(self, n: A.Prim, args: list[A.Node], ctx: _Ctx) -> A.Node:
        return A.Prim("all", args, span=n.span, shape=args[-1].shape)

    # ---- functions ------------------------------------------------------------------------
    def t_CallRec(self, n: A.CallRec, ctx: _Ctx) -> A.Node:
        args = [self.vnode(a, ctx) for a in n.args]
        if any(_has_unknown(a.shape) for a in args):  # no instance for shapes an error left unknown
            return A.Const(0.0, span=n.span, shape=UNKNOWN)
        key = (n.name, tuple(a.shape for a in args))
        inst = self.instances.get(key)
        if inst is None:
            if sum(1 for k in self.instances if k[0] == n.name) >= MAX_INSTANCES:
                self.err(n.span, f"recursive function '{n.name}' is called with ever new argument shapes")
            fn = self.prog.functions[n.name]
            inst = Instance(n.name, fn.params, key[1], index=len(self.instances))
            self.instances[key] = inst
            saved = dict(self.env)
            for p, s in zip(fn.params, key[1]):
                self.env[p] = s
            body = self.vnode(fn.body, _Ctx(fn=n.name))
            if body.shape is PENDING:
                self.err(fn.span, f"cannot tell what recursive function '{n.name}' returns: every path recurses")
            inst.shape = body.shape
            body = self.vnode(fn.body, _Ctx(fn=n.name))  # again, now that recursive calls have a shape
            if body.shape != inst.shape:
                self.err(fn.span, f"'{n.name}' returns {describe(body.shape)} on one path and "
                         f"{describe(inst.shape)} on another")
            inst.body = body
            self.env = saved
        return A.CallRec(n.name, args, inst, span=n.span, shape=inst.shape)

    def t_Fold(self, n: A.Fold, ctx: _Ctx) -> A.Node:
        t = self.vnode(n.tup, ctx)
        ts = self.need_tuple(t, "'fold'")
        tb = A.Binding("folded", n.span)
        acc: A.Node = n.init
        assert n.step is not None and n.acc is not None and n.elt is not None
        for i in range(len(ts.items)):
            elt = A.Prim("elt", [A.Var(tb, span=n.span), A.Const(float(i), span=n.span)], span=n.span)
            acc = instantiate(n.step, {n.acc: acc, n.elt: elt})
        self.env[tb] = ts
        body = self.vnode(acc, ctx)
        return A.Let(tb, t, body, span=n.span, shape=body.shape)

    # ---- state and choice -----------------------------------------------------------------
    def bind_pattern(self, target: A.Binding | list, s: Shape, span: Span | None) -> None:
        if isinstance(target, A.Binding):
            self.env[target] = s
            return
        if s is UNKNOWN:
            for t in target:
                self.bind_pattern(t, UNKNOWN, span)
            return
        if not isinstance(s, TupShape) or len(s.items) != len(target):
            self.err(span, f"(tup ...) with {len(target)} names cannot take apart {describe(s)}")
        for t, item in zip(target, s.items):  # type: ignore[union-attr]
            self.bind_pattern(t, item, span)

    def t_Rep(self, n: A.Rep, ctx: _Ctx) -> A.Node:
        init = self.vnode(n.init, ctx)
        self.bind_pattern(n.target, init.shape, n.span)
        update = self.vnode(n.update, ctx)
        if _same(init.shape, update.shape) is None:
            word = "share's body" if isinstance(n, A.Share) else "rep's update"
            self.err(n.update.span, f"{word} gives {describe(update.shape)} but its initial value is "
                     f"{describe(init.shape)}")
        return type(n)(n.target, init, update, span=n.span, shape=init.shape)

    t_Share = t_Rep

    def choice(self, n: A.If | A.Mux, ctx: _Ctx) -> A.Node:
        c = self.vnode(n.cond, ctx)
        if c.shape != NUM:
            self.err(c.span, f"a condition must be a number (a truth value), not {describe(c.shape)}")
        a, b = self.node(n.then, ctx), self.node(n.orelse, ctx)
        if not (isinstance(a.shape, StreamShape) and isinstance(b.shape, StreamShape)):
            a, b = self.value(a), self.value(b)
        s = _same(a.shape, b.shape)
        if s is None:
            word = "if" if isinstance(n, A.If) else "mux"
            self.err(n.span, f"the branches of '{word}' differ in shape: {describe(a.shape)} and {describe(b.shape)}")
        return type(n)(c, a, b, span=n.span, shape=s)

    t_If = t_Mux = choice

    def t_MakeStream(self, n: A.MakeStream, ctx: _Ctx) -> A.Node:
        active = self.node(n.active, ctx)
        value = self.vnode(n.value, ctx)
        return A.MakeStream(active, value, span=n.span, shape=StreamShape(value.shape))

    def t_StreamPart(self, n: A.StreamPart, ctx: _Ctx) -> A.Node:
        s = self.node(n.stream, ctx)
        if isinstance(s.shape, StreamShape):
            return A.StreamPart(n.part, s, span=n.span, shape=NUM if n.part == "active" else s.shape.value)
        s = self.value(s)
        if n.part == "active" and s.shape != NUM:
            self.err(s.span, f"'while' needs a condition or a finite stream, not {describe(s.shape)}")
        return s

    def t_Loop(self, n: A.Loop, ctx: _Ctx) -> A.Node:
        stages = [self.node(s, ctx) for s in n.stages]
        for s in stages:
            if not isinstance(s.shape, StreamShape):
                self.err(s.span, "each part of 'loop' must be a finite stream, like (while (wait 2) ...)")
        first = stages[0].shape.value  # type: ignore[union-attr]
        for s in stages[1:]:
            if s.shape.value != first:  # type: ignore[union-attr]
                self.err(s.span, f"the parts of 'loop' differ in shape: {describe(first)} and "
                         f"{describe(s.shape.value)}")  # type: ignore[union-attr]
        return A.Loop(stages, span=n.span, shape=first)

    def t_Spawn(self, n: A.Spawn, ctx: _Ctx) -> A.Node:
        if self.in_spawn:
            self.err(n.span, "a spawn inside a process is not supported: spawn the processes side by side")
        keys = self.vnode(n.keys, ctx)
        if keys.shape != NUM and not (isinstance(keys.shape, TupShape) and all(s == NUM for s in keys.shape.items)):
            self.err(keys.span, f"the keys of spawn must be a number or a tuple of numbers, not {describe(keys.shape)}")
        assert n.step is not None and n.key is not None
        copies, copy_keys = [], []
        before = len(self.diag.errors)
        self.in_spawn += 1
        try:
            for _ in range(n.capacity):  # one copy of the process per instance, each with its own state
                kb = A.Binding(n.key.name, n.key.span)
                self.env[kb] = NUM
                body = self.vnode(instantiate(n.step, {n.key: A.Var(kb, span=n.span)}), ctx)
                s = body.shape
                if not copies and not _has_unknown(s) and not (
                        isinstance(s, TupShape) and len(s.items) == 2 and s.items[1] == NUM):
                    self.err(body.span, "a process must give (tup value status), the status a number "
                             f"((internal), (border) or (external)), not {describe(s)}")
                if len(self.diag.errors) > before or _has_unknown(s):  # reported once, for the first copy
                    return A.Const(0.0, span=n.span, shape=UNKNOWN)
                copies.append(body)
                copy_keys.append(kb)
        finally:
            self.in_spawn -= 1
        value = copies[0].shape.items[0]  # type: ignore[union-attr]
        entry = TupShape((NUM, value))
        return A.Spawn(n.capacity, keys, copies=copies, copy_keys=copy_keys, span=n.span,
                       shape=TupShape((entry,) * n.capacity))

    # ---- neighbourhoods -------------------------------------------------------------------
    def outside(self, n: A.Node, what: str) -> None:
        self.err(n.span, f"{what} is meaningful only inside a neighbourhood operation "
                 "(min-hood, max-hood, sum-hood, int-hood, any-hood, all-hood)")

    def t_Nbr(self, n: A.Nbr, ctx: _Ctx) -> A.Node:
        if not ctx.in_hood:
            self.outside(n, "'nbr'")
        v = self.vnode(n.value, _Ctx(False, ctx.fn))
        return A.Nbr(v, span=n.span, shape=v.shape)

    def t_NbrSense(self, n: A.NbrSense, ctx: _Ctx) -> A.Node:
        if not ctx.in_hood:
            self.outside(n, f"'{n.what}'")
        width = table().op(prims.NBR_SENSE[n.what]).effect("fpush", ())
        return A.NbrSense(n.what, span=n.span, shape=_scalars(width))

    def t_Hood(self, n: A.Hood, ctx: _Ctx) -> A.Node:
        inner = _Ctx(True, ctx.fn)
        body = self.vnode(n.body, inner)
        name = table().hood(n.kind).spelling
        if n.kind in ("SUM", "INT"):
            self.numbers(body.shape, body.span, f"'{name}'")
        if n.kind in ("ANY", "ALL") and body.shape != NUM:
            self.err(body.span, f"'{name}' takes truth values (numbers), not {describe(body.shape)}")
        key = None
        if n.key is not None:
            assert n.key_binding is not None
            self.env[n.key_binding] = body.shape
            key = self.vnode(n.key, inner)
            self.numbers(key.shape, key.span, "a neighbourhood key")
        return A.Hood(n.kind, body, key, n.key_binding, span=n.span, shape=body.shape)


def _leaves(s: Shape) -> list[Shape]:
    if isinstance(s, TupShape):
        return [x for i in s.items for x in _leaves(i)]
    return [s]


def elementwise_shape(a: Shape, b: Shape) -> Shape:
    """Shape of an elementwise operation: numbers broadcast, shorter tuples pad with zeros."""
    if isinstance(a, TupShape) and isinstance(b, TupShape):
        n = max(len(a.items), len(b.items))
        return TupShape(tuple(elementwise_shape(a.items[i] if i < len(a.items) else NUM,
                                                b.items[i] if i < len(b.items) else NUM) for i in range(n)))
    if isinstance(a, TupShape):
        return TupShape(tuple(elementwise_shape(x, b) for x in a.items))
    if isinstance(b, TupShape):
        return TupShape(tuple(elementwise_shape(a, x) for x in b.items))
    return NUM


def infer_program(prog: Inlined, diag: Diagnostics) -> Typed | None:
    """The typed program; None after errors (every one found is in diag)."""
    try:
        typed = Infer(prog, diag).run()
    except CompileError as e:
        diag.add(e)
        return None
    return None if diag else typed
