"""Pass 3, inline: every function call is replaced by the function's body (call by value, one
`let` per argument), leaving a first-order program. Functions in a call cycle are recursive:
they stay functions (CallRec), and may not contain nbr, rep or a neighbourhood operation.
`fold`'s function is applied once, to two variables (Fold.step): the shape pass, which knows
the tuple's length, copies that body once per element."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from . import ast as A
from . import prims
from .errors import LIBRARY, CompileError, Diagnostics, OverLimit, Span
from .expand import Def, Expanded
from .limits import MAX_DEPTH, MAX_NODES, TOO_DEEP, TOO_LARGE
from .walk import children

MAX_INLINE_DEPTH = 64


@dataclass
class RecFunction:
    """A recursive function after inlining: parameters and first-order body."""

    name: str
    params: list[A.Binding]
    body: A.Node
    span: Span | None


@dataclass
class Inlined:
    main: A.Node
    functions: dict[str, RecFunction]  # by name, what CallRec names


def _refs(node: object, out: list[Def]) -> None:
    """The defs a (pre-inlining) tree refers to."""
    if isinstance(node, A.FunRef) and node.target not in out:
        out.append(node.target)  # type: ignore[arg-type]
    if isinstance(node, (A.Node, A.Param)):
        for v in vars(node).values():
            for x in v if isinstance(v, list) else [v]:
                if isinstance(x, (A.Node, A.Param)):
                    _refs(x, out)


def _find_cycles(defs: dict[str, Def]) -> tuple[dict[Def, frozenset[Def]], dict[Def, list[Def]]]:
    """Each def that can reach itself, with the cycle it is on (Tarjan's SCCs). Computed per
    program: which library functions recurse can depend on the user's overriding defs."""
    cycles: dict[Def, frozenset[Def]] = {}
    graph: dict[Def, list[Def]] = {}
    todo = list(defs.values())
    while todo:
        d = todo.pop()
        if d in graph:
            continue
        found: list[Def] = []
        _refs(d.lam, found)
        graph[d] = [defs.get(t.name, t) for t in found]  # a user def overrides the library's
        todo.extend(graph[d])
    index: dict[Def, int] = {}
    low: dict[Def, int] = {}
    stack: list[Def] = []
    on: set[Def] = set()
    for root in list(graph):  # Tarjan's algorithm with an explicit stack: a chain of defs may be long
        if root in index:
            continue
        work: list[tuple[Def, int]] = [(root, 0)]  # (def, index of the next successor to visit)
        while work:
            v, i = work.pop()
            if i == 0:
                index[v] = low[v] = len(index)
                stack.append(v)
                on.add(v)
            succ = graph[v]
            while i < len(succ):
                w = succ[i]
                i += 1
                if w not in index:
                    work.append((v, i))
                    work.append((w, 0))
                    break
                if w in on:
                    low[v] = min(low[v], index[w])
            else:
                if low[v] == index[v]:
                    comp = []
                    while True:
                        w = stack.pop()
                        on.discard(w)
                        comp.append(w)
                        if w is v:
                            break
                    if len(comp) > 1 or v in graph[v]:
                        members = frozenset(comp)
                        for w in comp:
                            cycles[w] = members
                if work:  # back in the caller: its low takes this one's
                    u = work[-1][0]
                    low[u] = min(low[u], low[v])
    return cycles, graph


def _cycle_from(start: Def, comp: frozenset[Def], graph: dict[Def, list[Def]]) -> list[str]:
    """The names on one cycle from start back to it, inside its strongly connected component."""
    path, seen, cur = [start], {start}, start
    while True:
        nxt = next((w for w in graph[cur] if w is start), None) or \
            next((w for w in graph[cur] if w in comp and w not in seen), start)
        path.append(nxt)
        seen.add(nxt)
        if nxt is start:
            return [d.name for d in path]
        cur = nxt


def _stateful(node: A.Node) -> A.Node | None:
    """The first nbr, rep or neighbourhood operation in a first-order tree, if any."""
    todo = [node]
    while todo:  # no recursion: the let chain of a call's arguments may be long
        n = todo.pop()
        if isinstance(n, (A.Nbr, A.Rep, A.Hood, A.NbrSense, A.Loop, A.Spawn)):
            return n
        todo.extend(reversed(children(n)))
    return None


class Inliner:
    def __init__(self, diag: Diagnostics, defs: dict[str, Def] | None = None,
                 cycles: dict[Def, frozenset[Def]] | None = None, graph: dict[Def, list[Def]] | None = None):
        self.diag = diag
        self.cycles = cycles or {}  # each recursive def: the defs of its call cycles (a strongly connected component)
        self.graph = graph or {}  # each def: the defs it names
        self.defs = defs or {}  # by name: a user def overrides a library def, in the library too
        self.functions: dict[str, RecFunction] = {}
        self.depth = 0
        self.call_stack: list[tuple[str, Span | None]] = []
        self.level = 0  # how deep the walk is: the depth of the tree it builds
        self.made = 0  # nodes made so far
        self.via: tuple[Span, str] | None = None  # in library code: the user's call that led there

    def fresh(self, b: A.Binding) -> A.Binding:
        return A.Binding(b.name, b.span)

    def sp(self, span: Span | None) -> Span | None:
        """A new node's span: in library code, marked with the user's call that led there, so
        that an error in it is reported at that call (errors.Diagnostics.add)."""
        if self.via is not None and span is not None and span.file == LIBRARY and span.via is None:
            return replace(span, via=self.via)
        return span

    def error(self, span: Span | None, message: str, notes: list | None = None) -> None:
        self.diag.error(self.sp(span), message, [(self.sp(s), text) for s, text in notes or []])

    # ---- the walk -------------------------------------------------------------------------
    def node(self, n: A.Node, env: dict) -> A.Node:
        m = getattr(self, "n_" + type(n).__name__)
        self.level += 1
        self.made += 1
        try:
            if self.level > MAX_DEPTH:  # inlined bodies nest inside their calls: the tree outgrows its source
                raise OverLimit(self.sp(n.span), TOO_DEEP)
            if self.made > MAX_NODES:  # a body inlined at two calls, each of which does the same, ...
                raise OverLimit(self.sp(n.span), TOO_LARGE)
            return m(n, env)
        finally:
            self.level -= 1

    def n_Const(self, n: A.Const, env: dict) -> A.Node:
        return A.Const(n.value, span=self.sp(n.span))

    def n_SymConst(self, n: A.SymConst, env: dict) -> A.Node:
        return A.SymConst(n.name, span=self.sp(n.span))

    def n_Var(self, n: A.Var, env: dict) -> A.Node:
        r = env.get(n.binding)
        if isinstance(r, A.FnVal):
            return r
        if r is None:
            raise AssertionError(f"inline: unbound variable {n.binding.name}")
        return A.Var(r, span=self.sp(n.span))

    def n_Tup(self, n: A.Tup, env: dict) -> A.Node:
        return A.Tup([self.node(x, env) for x in n.items], span=self.sp(n.span))

    def n_Prim(self, n: A.Prim, env: dict) -> A.Node:
        return A.Prim(n.name, [self.node(x, env) for x in n.args], span=self.sp(n.span))

    def n_Let(self, n: A.Let, env: dict) -> A.Node:
        v = self.node(n.value, env)
        if isinstance(v, A.FnVal):
            return self.node(n.body, {**env, n.binding: v})
        b = self.fresh(n.binding)
        return A.Let(b, v, self.node(n.body, {**env, n.binding: b}), span=self.sp(n.span))

    def n_Lambda(self, n: A.Lambda, env: dict) -> A.Node:
        return A.FnVal("lambda", n, env, span=self.sp(n.span))

    def n_FunRef(self, n: A.FunRef, env: dict) -> A.Node:
        return A.FnVal("def", self.defs.get(n.name, n.target), None, span=self.sp(n.span))

    def n_PrimRef(self, n: A.PrimRef, env: dict) -> A.Node:
        return A.FnVal("prim", n.name, None, span=self.sp(n.span))

    def n_FnVal(self, n: A.FnVal, env: dict) -> A.Node:
        return n

    def n_Apply(self, n: A.Apply, env: dict) -> A.Node:
        f = self.node(n.fn, env)
        args = [self.node(a, env) for a in n.args]
        if not isinstance(f, A.FnVal):
            self.error(n.fn.span, "this is not a function, so it cannot be called")
            return A.Const(0.0, span=self.sp(n.span))
        return self.apply(f, args, n.span)

    def n_Rep(self, n: A.Rep, env: dict) -> A.Node:
        init = self.node(n.init, env)
        inner = dict(env)

        def rename(t: A.Binding | list) -> A.Binding | list:
            if isinstance(t, list):
                return [rename(x) for x in t]
            nb = self.fresh(t)
            inner[t] = nb
            return nb

        target = rename(n.target)
        return type(n)(target, init, self.node(n.update, inner), span=self.sp(n.span))

    n_Share = n_Rep

    def n_If(self, n: A.If, env: dict) -> A.Node:
        return A.If(self.node(n.cond, env), self.node(n.then, env), self.node(n.orelse, env), span=self.sp(n.span))

    def n_Mux(self, n: A.Mux, env: dict) -> A.Node:
        return A.Mux(self.node(n.cond, env), self.node(n.then, env), self.node(n.orelse, env), span=self.sp(n.span))

    def n_MakeStream(self, n: A.MakeStream, env: dict) -> A.Node:
        return A.MakeStream(self.node(n.active, env), self.node(n.value, env), span=self.sp(n.span))

    def n_StreamPart(self, n: A.StreamPart, env: dict) -> A.Node:
        return A.StreamPart(n.part, self.node(n.stream, env), span=self.sp(n.span))

    def n_Loop(self, n: A.Loop, env: dict) -> A.Node:
        return A.Loop([self.node(s, env) for s in n.stages], span=self.sp(n.span))

    def n_Nbr(self, n: A.Nbr, env: dict) -> A.Node:
        return A.Nbr(self.node(n.value, env), span=self.sp(n.span))

    def n_NbrSense(self, n: A.NbrSense, env: dict) -> A.Node:
        return A.NbrSense(n.what, span=self.sp(n.span))

    def n_Hood(self, n: A.Hood, env: dict) -> A.Node:
        body = self.node(n.body, env)
        if n.fn_key is None:
            return A.Hood(n.kind, body, span=self.sp(n.span))
        fk = self.node(n.fn_key, env)
        if not isinstance(fk, A.FnVal):
            self.error(n.fn_key.span, "the key of a neighbourhood minimum must be a function, like 1st")
            return A.Hood(n.kind, body, span=self.sp(n.span))
        kb = A.Binding("element", n.span)
        key = self.apply(fk, [A.Var(kb, span=self.sp(n.span))], n.fn_key.span)
        return A.Hood(n.kind, body, key=key, key_binding=kb, span=self.sp(n.span))

    def n_Fold(self, n: A.Fold, env: dict) -> A.Node:
        assert n.fn is not None
        f = self.node(n.fn, env)
        if not isinstance(f, A.FnVal):
            self.error(n.fn.span, "the first argument of fold must be a function, like +")
            f = A.FnVal("prim", "+", None, span=self.sp(n.span))
        init = self.node(n.init, env)
        if isinstance(init, A.FnVal):
            self.error(n.init.span, "the initial value of fold must be a value, not a function")
            init = A.Const(0.0, span=self.sp(n.init.span))
        acc, elt = A.Binding("acc", n.span), A.Binding("elt", n.span)
        step = self.apply(f, [A.Var(acc, span=self.sp(n.span)), A.Var(elt, span=self.sp(n.span))], n.span)
        return A.Fold(init, self.node(n.tup, env), step=step, acc=acc, elt=elt, span=self.sp(n.span))

    def n_Spawn(self, n: A.Spawn, env: dict) -> A.Node:
        assert n.fn is not None
        f = self.node(n.fn, env)
        keys = self.node(n.keys, env)
        if isinstance(keys, A.FnVal):
            self.error(n.keys.span, "the keys of spawn must be a number or a tuple of numbers, not a function")
            keys = A.Const(math.inf, span=self.sp(n.keys.span))
        if not isinstance(f, A.FnVal):
            self.error(n.fn.span, "the process of spawn must be a function of the key, like (fun (k) (tup v 1))")
            return A.Const(0.0, span=self.sp(n.span))
        key = A.Binding("key", n.span)
        step = self.apply(f, [A.Var(key, span=self.sp(n.span))], n.fn.span)
        return A.Spawn(n.capacity, keys, step=step, key=key, span=self.sp(n.span))

    # ---- calls ----------------------------------------------------------------------------
    def apply(self, f: A.FnVal, args: list[A.Node], span: Span | None) -> A.Node:
        """The call of f with args, inlined. Calls that nest too deep are reported at the
        outermost call, which becomes 0, and inlining goes on."""
        if self.depth == 0:
            try:
                return self._call(f, args, span)
            except OverLimit:
                raise
            except CompileError as e:
                self.diag.add(e)
                return A.Const(0.0, span=self.sp(span))
        return self._call(f, args, span)

    def _call(self, f: A.FnVal, args: list[A.Node], span: Span | None) -> A.Node:
        result = self._apply(f, args, span)
        for b, v in reversed(f.lets or []):
            result = A.Let(b, v, result, span=self.sp(span))
        return result

    def _apply(self, f: A.FnVal, args: list[A.Node], span: Span | None) -> A.Node:
        if f.kind == "prim":
            name = f.target
            info = prims.info(name)  # type: ignore[arg-type]
            assert info is not None
            n = len(args)
            if n < info.min_args or (info.max_args is not None and n > info.max_args):
                self.error(span, f"'{name}' cannot take {n} argument(s)")
                return A.Const(0.0, span=self.sp(span))
            for a in args:
                if isinstance(a, A.FnVal):
                    self.error(a.span, f"'{name}' takes values, not functions")
                    return A.Const(0.0, span=self.sp(span))
            return A.Prim(name, args, span=self.sp(span))  # type: ignore[arg-type]
        if f.kind == "def":
            d: Def = f.target  # type: ignore[assignment]
            library, name = d.origin == "library", d.name
        else:
            lam: A.Lambda = f.target  # type: ignore[assignment]
            library, name = lam.span is not None and lam.span.file == LIBRARY, lam.name
        params = (lam if f.kind == "lambda" else d.lam).params  # type: ignore[union-attr]
        required = sum(1 for p in params if p.default is None)
        if not required <= len(args) <= len(params):  # the caller's mistake: reported in the caller's code
            want = str(len(params)) if required == len(params) else f"{required} to {len(params)}"
            self.error(span, f"'{name}' takes {want} argument(s), got {len(args)}")
            return A.Const(0.0, span=self.sp(span))
        saved = self.via
        if not library:
            self.via = None  # the user's code: a library call in it leads there from here
        elif self.via is None and span is not None:
            self.via = (span, name)  # from the user's code into the library
        try:
            if f.kind == "lambda":
                return self.apply_lambda(lam, f.env or {}, args, span, name)
            if d in self.cycles:
                return self.call_recursive(d, args, span)
            return self.apply_lambda(d.lam, {}, args, span, name)  # type: ignore[arg-type]
        finally:
            self.via = saved

    def bind_args(self, lam: A.Lambda, closure: dict,
                  args: list[A.Node]) -> tuple[dict, list[tuple[A.Binding, A.Node]]]:
        """The environment of lam's body (function values bound directly) and the lets of the
        other arguments, defaults filled in; the count of args is checked already."""
        params = lam.params
        env = dict(closure)
        lets: list[tuple[A.Binding, A.Node]] = []
        for i, p in enumerate(params):
            arg = args[i] if i < len(args) else self.node(p.default, closure)  # type: ignore[arg-type]
            if isinstance(arg, A.FnVal):
                env[p.binding] = arg
            else:
                nb = self.fresh(p.binding)
                env[p.binding] = nb
                lets.append((nb, arg))
        return env, lets

    def apply_lambda(self, lam: A.Lambda, closure: dict, args: list[A.Node], span: Span | None,
                     name: str) -> A.Node:
        env, lets = self.bind_args(lam, closure, args)
        if self.depth >= MAX_INLINE_DEPTH:
            chain = " -> ".join(n for n, _ in self.call_stack[-6:])
            raise CompileError(self.sp(span), f"calls nest more than {MAX_INLINE_DEPTH} deep while inlining "
                               f"({chain} ...); is a function recursing through a function value?")
        self.depth += 1
        self.call_stack.append((name, span))
        try:
            body = self.node(lam.body, env)
        finally:
            self.depth -= 1
            self.call_stack.pop()
        if isinstance(body, A.FnVal):  # a closure: its captured arguments travel with it
            return A.FnVal(body.kind, body.target, body.env, [*lets, *(body.lets or [])], span=self.sp(body.span))
        for b, v in reversed(lets):
            body = A.Let(b, v, body, span=self.sp(span))
        return body

    def call_recursive(self, d: Def, args: list[A.Node], span: Span | None) -> A.Node:
        assert d.lam is not None
        for a in args:
            if isinstance(a, A.FnVal):
                self.error(a.span, f"'{d.name}' is recursive, so its arguments must be values, not functions")
                return A.Const(0.0, span=self.sp(span))
        full = list(args) + [self.node(p.default, {}) for p in d.lam.params[len(args):]]  # type: ignore[arg-type]
        if d.name not in self.functions:
            params = [self.fresh(p.binding) for p in d.lam.params]
            self.functions[d.name] = RecFunction(d.name, params, A.Const(0.0), d.span)
            body = self.node(d.lam.body, {p.binding: nb for p, nb in zip(d.lam.params, params)})
            bad = _stateful(body)
            if bad is not None:
                what = {A.Nbr: "nbr", A.Rep: "rep", A.Share: "share", A.Spawn: "spawn",
                        A.Hood: "a neighbourhood operation", A.NbrSense: type(bad).__name__,
                        A.Loop: "loop"}.get(type(bad), "state")
                if isinstance(bad, A.NbrSense):
                    what = bad.what
                cycle = " -> ".join(_cycle_from(d, self.cycles[d], self.graph))
                self.error(d.span, f"recursion through {what}: {cycle}; only functions "
                                "without nbr, rep or neighbourhood operations may recurse",
                                [(bad.span, f"{what} is here")])
            self.functions[d.name].body = body
        return A.CallRec(d.name, full, span=self.sp(span))


def inline_program(prog: Expanded, diag: Diagnostics) -> Inlined | None:
    """The first-order program; None after errors (every one found is in diag)."""
    inl = Inliner(diag, prog.defs, *_find_cycles(prog.defs))
    try:
        main = inl.node(prog.main, {})
    except CompileError as e:
        diag.add(e)
        return None
    return None if diag else Inlined(main, inl.functions)
