"""Pass 2, expand: S-expressions to the core AST. Resolves every name, checks arities, and
rewrites the derived forms (let*, once, while, wait, aliases) into core ones."""

from __future__ import annotations

import difflib
from dataclasses import dataclass
from functools import cache
from importlib import resources

from . import ast as A
from . import prims
from .errors import LIBRARY, Diagnostics, Span
from .parse import Atom, Quoted, SExpr, SList, parse

MAX_PROCESSES = 127  # instances of one spawn: each exports at least its key and status, 256 slots in all


@dataclass(eq=False)
class Def:
    name: str
    lam: A.Lambda | None
    span: Span
    origin: str  # "user" or "library"
    form: SList  # (def name (params ...) body ...)

    def arity(self) -> tuple[int, int]:
        params = self.form.items[2].items if isinstance(self.form.items[2], SList) else ()
        required = sum(1 for p in params if not isinstance(p, SList))
        return required, len(params)


@dataclass
class Expanded:
    main: A.Node
    defs: dict[str, Def]  # user defs, then library defs not shadowed


class _Scope:
    def __init__(self, parent: _Scope | None = None):
        self.parent = parent
        self.vars: dict[str, A.Binding] = {}

    def lookup(self, name: str) -> A.Binding | None:
        s: _Scope | None = self
        while s:
            if name in s.vars:
                return s.vars[name]
            s = s.parent
        return None

    def names(self) -> set[str]:
        out: set[str] = set()
        s: _Scope | None = self
        while s:
            out |= set(s.vars)
            s = s.parent
        return out


class _Expander:
    def __init__(self, diag: Diagnostics, defs: dict[str, Def]):
        self.diag = diag
        self.defs = defs

    # ---- helpers -------------------------------------------------------------------------
    def fail(self, span: Span | None, msg: str) -> A.Node:
        self.diag.error(span, msg)
        return A.Const(0.0, span=span)

    def suggest(self, name: str, scope: _Scope) -> str:
        pool = scope.names() | set(self.defs) | set(prims.names()) | set(prims.SPECIAL_FORMS)
        close = difflib.get_close_matches(name, sorted(pool), n=3, cutoff=0.7)
        if not close:
            return ""
        return " (did you mean " + " or ".join(f"'{c}'" for c in close) + "?)"

    def check_arity(self, form: SList, what: str, lo: int, hi: int | None) -> bool:
        n = len(form.items) - 1
        if n < lo or (hi is not None and n > hi):
            want = f"{lo}" if lo == hi else (f"at least {lo}" if hi is None else f"{lo} to {hi}")
            plural = "" if (lo if hi is None else hi) == 1 else "s"  # at least 1 argument, 0 to 1 argument
            self.diag.error(form.span, f"'{what}' takes {want} argument{plural}, got {n}")
            return False
        return True

    def name_of(self, sx: SExpr, what: str) -> str | None:
        if isinstance(sx, Atom) and sx.is_name:
            return sx.value  # type: ignore[return-value]
        self.diag.error(sx.span, f"expected a name for {what}")
        return None

    def body(self, forms: tuple[SExpr, ...], scope: _Scope, span: Span) -> A.Node:
        """The body of a fun, def or let: one form or more (each caller checks there is one)."""
        nodes = [self.expr(f, scope) for f in forms]
        return nodes[0] if len(nodes) == 1 else A.Prim("all", nodes, span=span)

    def params(self, sx: SExpr, scope: _Scope, what: str) -> list[A.Param]:
        """Bind the parameters in `scope`, the function's own; defaults see the scope around it."""
        outer = scope.parent or scope
        if not isinstance(sx, SList):
            self.diag.error(sx.span, f"expected a parameter list for {what}, like (x y)")
            return []
        out: list[A.Param] = []
        seen: set[str] = set()
        optional: Atom | None = None  # the first parameter with a default
        for p in sx.items:
            default = None
            if isinstance(p, SList) and len(p.items) == 2:
                name = self.name_of(p.items[0], "a parameter")
                default = self.expr(p.items[1], outer)
                if name is not None and optional is None:
                    optional = p.items[0]  # type: ignore[assignment]
            else:
                name = self.name_of(p, "a parameter")
                if name is not None and optional is not None:  # arguments fill parameters from the left
                    self.diag.error(p.span, f"parameter '{name}' has no default but follows '{optional.text}', "
                                    "which has one; parameters with defaults come last",
                                    [(optional.span, f"'{optional.text}' has a default here")])
            if name is None:
                continue
            if name in seen:
                self.diag.error(p.span, f"parameter '{name}' appears twice")
            seen.add(name)
            b = A.Binding(name, p.span)
            scope.vars[name] = b
            out.append(A.Param(b, default))
        return out

    def lam(self, params_sx: SExpr, body: tuple[SExpr, ...], scope: _Scope, span: Span, name: str) -> A.Lambda:
        inner = _Scope(scope)
        ps = self.params(params_sx, inner, f"'{name}'")
        return A.Lambda(ps, self.body(body, inner, span), name, span=span)

    def pattern(self, sx: SExpr, scope: _Scope, form: str = "rep") -> A.Binding | list | None:
        """A rep or share target: a name, or (tup pattern ...)."""
        if isinstance(sx, Atom) and sx.is_name:
            b = A.Binding(sx.value, sx.span)  # type: ignore[arg-type]
            scope.vars[b.name] = b
            return b
        if isinstance(sx, SList) and sx.head_name() == "tup":
            parts = [self.pattern(p, scope, form) for p in sx.items[1:]]
            return None if any(p is None for p in parts) else parts
        self.diag.error(sx.span, f"a {form} variable must be a name or (tup name ...)")
        return None

    # ---- expressions ---------------------------------------------------------------------
    def expr(self, sx: SExpr, scope: _Scope) -> A.Node:
        if isinstance(sx, Quoted):
            return A.SymConst(sx.name, span=sx.span)
        if isinstance(sx, Atom):
            if not sx.is_name:
                return A.Const(sx.value, span=sx.span)  # type: ignore[arg-type]
            return self.name_ref(sx.value, sx.span, scope)  # type: ignore[arg-type]
        if not sx.items:
            return self.fail(sx.span, "empty expression '()'")
        head = sx.head_name()
        if head is not None and scope.lookup(head) is None:
            head = prims.ALIASES.get(head, head)
            if head in prims.NBR_SENSE:
                return self._nbr_sense(sx, scope)
            special = getattr(self, "form_" + head.replace("-", "_").replace("*", "_star"), None)
            if special is not None and (head in prims.SPECIAL_FORMS or head == "probe"):
                return special(sx, scope)
            if head in self.defs:
                return self.call_def(sx, self.defs[head], scope)
            info = prims.info(head)
            if info is not None:
                if not self.check_arity(sx, head, info.min_args, info.max_args):
                    return A.Const(0.0, span=sx.span)
                return A.Prim(head, [self.expr(a, scope) for a in sx.items[1:]], span=sx.span)
            return self.fail(sx.items[0].span, f"unknown function '{head}'{self.suggest(head, scope)}")
        fn = self.expr(sx.items[0], scope)
        return A.Apply(fn, [self.expr(a, scope) for a in sx.items[1:]], span=sx.span)

    def name_ref(self, name: str, span: Span, scope: _Scope) -> A.Node:
        b = scope.lookup(name)
        if b is not None:
            return A.Var(b, span=span)
        if name in self.defs:
            return A.FunRef(name, self.defs[name], span=span)
        if name in ("pi", "e", "inf"):
            return A.Prim(name, [], span=span)
        if prims.info(name) is not None:
            return A.PrimRef(name, span=span)
        if name in prims.SPECIAL_FORMS:
            return self.fail(span, f"'{name}' is a special form, not a value: write ({name} ...)")
        return self.fail(span, f"unknown name '{name}'{self.suggest(name, scope)}")

    def call_def(self, sx: SList, d: Def, scope: _Scope) -> A.Node:
        lo, hi = d.arity()
        if not self.check_arity(sx, d.name, lo, hi):
            return A.Const(0.0, span=sx.span)
        return A.Apply(A.FunRef(d.name, d, span=sx.items[0].span), [self.expr(a, scope) for a in sx.items[1:]],
                       span=sx.span)

    # ---- special forms -------------------------------------------------------------------
    def form_fun(self, sx: SList, scope: _Scope) -> A.Node:
        if len(sx.items) < 3:
            return self.fail(sx.span, "'fun' needs a parameter list and a body: (fun (x) ...)")
        return self.lam(sx.items[1], sx.items[2:], scope, sx.span, "fun")

    def _bindings(self, sx: SList) -> list[tuple[str, SExpr, Span]] | None:
        if len(sx.items) < 3 or not isinstance(sx.items[1], SList):
            self.diag.error(sx.span, f"'{sx.head_name()}' needs bindings and a body: (let ((x 1)) x)")
            return None
        out = []
        for b in sx.items[1].items:
            if not (isinstance(b, SList) and len(b.items) == 2 and isinstance(b.items[0], Atom)
                    and b.items[0].is_name):
                self.diag.error(b.span, "a binding is (name expression)")
                return None
            out.append((b.items[0].value, b.items[1], b.span))
        return out

    def form_let(self, sx: SList, scope: _Scope) -> A.Node:
        binds = self._bindings(sx)
        if binds is None:
            return A.Const(0.0, span=sx.span)
        values = [(n, self.expr(e, scope), sp) for n, e, sp in binds]  # all in the outer scope
        inner = _Scope(scope)
        bs = []
        for n, v, sp in values:
            b = A.Binding(n, sp)
            inner.vars[n] = b
            bs.append((b, v))
        node = self.body(sx.items[2:], inner, sx.span)
        for b, v in reversed(bs):
            node = A.Let(b, v, node, span=sx.span)
        return node

    def form_let_star(self, sx: SList, scope: _Scope) -> A.Node:
        binds = self._bindings(sx)
        if binds is None:
            return A.Const(0.0, span=sx.span)
        bs = []
        inner = _Scope(scope)  # one scope, each name entered after its value: a chain would make lookups O(n)
        for n, e, sp in binds:
            v = self.expr(e, inner)
            b = A.Binding(n, sp)
            inner.vars[n] = b
            bs.append((b, v))
        node = self.body(sx.items[2:], inner, sx.span)
        for b, v in reversed(bs):
            node = A.Let(b, v, node, span=sx.span)
        return node

    def form_rep(self, sx: SList, scope: _Scope) -> A.Node:
        if len(sx.items) != 4:
            return self.fail(sx.span, "'rep' takes a variable, an initial value and an update: (rep x 0 (+ x 1))")
        init = self.expr(sx.items[2], scope)
        inner = _Scope(scope)
        target = self.pattern(sx.items[1], inner)
        if target is None:
            return A.Const(0.0, span=sx.span)
        return A.Rep(target, init, self.expr(sx.items[3], inner), span=sx.span)

    def form_share(self, sx: SList, scope: _Scope) -> A.Node:
        if len(sx.items) != 4:
            return self.fail(sx.span, "'share' takes a variable, an initial value and a body: "
                             "(share d (inf) (min-hood (+ d (nbr-range))))")
        init = self.expr(sx.items[2], scope)
        inner = _Scope(scope)
        target = self.pattern(sx.items[1], inner, "share")
        if target is None:
            return A.Const(0.0, span=sx.span)
        return A.Share(target, init, self.expr(sx.items[3], inner), span=sx.span)

    def form_once(self, sx: SList, scope: _Scope) -> A.Node:
        if not self.check_arity(sx, "once", 1, 1):
            return A.Const(0.0, span=sx.span)
        b = A.Binding("once", sx.span)
        return A.Rep(b, self.expr(sx.items[1], scope), A.Var(b, span=sx.span), span=sx.span)

    def _three(self, sx: SList, scope: _Scope, cls: type) -> A.Node:
        if len(sx.items) != 4:
            return self.fail(sx.span, f"'{sx.head_name()}' takes a condition and two branches")
        c, a, b = (self.expr(x, scope) for x in sx.items[1:])
        return cls(c, a, b, span=sx.span)

    def form_if(self, sx: SList, scope: _Scope) -> A.Node:
        return self._three(sx, scope, A.If)

    def form_mux(self, sx: SList, scope: _Scope) -> A.Node:
        return self._three(sx, scope, A.Mux)

    def form_nbr(self, sx: SList, scope: _Scope) -> A.Node:
        if not self.check_arity(sx, "nbr", 1, 1):
            return A.Const(0.0, span=sx.span)
        return A.Nbr(self.expr(sx.items[1], scope), span=sx.span)

    def _nbr_sense(self, sx: SList, scope: _Scope) -> A.Node:
        if not self.check_arity(sx, str(sx.head_name()), 0, 0):
            return A.Const(0.0, span=sx.span)
        return A.NbrSense(sx.head_name(), span=sx.span)  # type: ignore[arg-type]

    def _hood(self, sx: SList, scope: _Scope) -> A.Node:
        head = str(sx.head_name())
        head = prims.ALIASES.get(head, head)
        kind = prims.HOODS[head]
        keyed = kind in ("MIN", "MAX")
        if not self.check_arity(sx, head, 1, 2 if keyed else 1):
            return A.Const(0.0, span=sx.span)
        body = self.expr(sx.items[1], scope)
        key = self.expr(sx.items[2], scope) if len(sx.items) == 3 else None
        return A.Hood(kind, body, fn_key=key, span=sx.span)

    form_min_hood = form_max_hood = form_sum_hood = form_int_hood = form_any_hood = form_all_hood = _hood

    def form_fold(self, sx: SList, scope: _Scope) -> A.Node:
        if not self.check_arity(sx, "fold", 3, 3):
            return A.Const(0.0, span=sx.span)
        f, init, t = (self.expr(x, scope) for x in sx.items[1:])
        return A.Fold(init, t, fn=f, span=sx.span)

    def form_while(self, sx: SList, scope: _Scope) -> A.Node:
        if not self.check_arity(sx, "while", 2, 2):
            return A.Const(0.0, span=sx.span)
        pred, body = (self.expr(x, scope) for x in sx.items[1:])
        return A.MakeStream(A.StreamPart("active", pred, span=pred.span), body, span=sx.span)

    def form_wait(self, sx: SList, scope: _Scope) -> A.Node:
        if not self.check_arity(sx, "wait", 1, 1):
            return A.Const(0.0, span=sx.span)
        secs = self.expr(sx.items[1], scope)
        sp = sx.span
        t = A.Binding("elapsed", sp)
        elapsed = A.Rep(t, A.Const(0.0, span=sp), A.Prim("+", [A.Var(t, span=sp), A.Prim("dt", [], span=sp)], span=sp),
                        span=sp)
        e = A.Binding("elapsed", sp)
        stream = A.MakeStream(A.Prim("<", [A.Var(e, span=sp), secs], span=sp), A.Var(e, span=sp), span=sp)
        return A.Let(e, elapsed, stream, span=sp)

    def form_loop(self, sx: SList, scope: _Scope) -> A.Node:
        if not self.check_arity(sx, "loop", 1, None):
            return A.Const(0.0, span=sx.span)
        return A.Loop([self.expr(x, scope) for x in sx.items[1:]], span=sx.span)

    def form_spawn(self, sx: SList, scope: _Scope) -> A.Node:
        if len(sx.items) != 4:
            return self.fail(sx.span, "'spawn' takes a capacity, a process and the keys to start: "
                             "(spawn 8 (fun (k) (tup value status)) keys)")
        cap = sx.items[1]
        v = cap.value if isinstance(cap, Atom) and not cap.is_name else None
        if not (isinstance(v, (int, float)) and v in range(1, MAX_PROCESSES + 1)):
            return self.fail(cap.span, f"a spawn's capacity must be a whole number from 1 to {MAX_PROCESSES} "
                             "(the most instances a robot runs at once)")
        fn, keys = self.expr(sx.items[2], scope), self.expr(sx.items[3], scope)
        return A.Spawn(int(v), keys, fn=fn, span=sx.span)

    def form_probe(self, sx: SList, scope: _Scope) -> A.Node:
        if not self.check_arity(sx, "probe", 2, 2):
            return A.Const(0.0, span=sx.span)
        name_sx = sx.items[1]
        if isinstance(name_sx, Quoted):
            name = name_sx.name
        elif isinstance(name_sx, Atom) and name_sx.is_name:
            name = name_sx.value
        else:
            return self.fail(name_sx.span, "a probe's name must be a name, like (probe dist d)")
        return A.Prim("probe", [A.SymConst(name, span=name_sx.span), self.expr(sx.items[2], scope)], span=sx.span)

    def form_def(self, sx: SList, scope: _Scope) -> A.Node:
        return self.fail(sx.span, "'def' is allowed only at the top level")


# ---- whole programs ------------------------------------------------------------------------

def _collect_defs(forms: list[SExpr], origin: str, diag: Diagnostics) -> tuple[dict[str, Def], list[SExpr]]:
    defs: dict[str, Def] = {}
    rest: list[SExpr] = []
    for f in forms:
        if isinstance(f, SList) and f.head_name() == "def":
            if len(f.items) < 4 or not (isinstance(f.items[1], Atom) and f.items[1].is_name):
                diag.error(f.span, "a definition is (def name (params ...) body)")
                continue
            name = f.items[1].value
            if name in (*prims.SPECIAL_FORMS, "probe"):
                diag.error(f.items[1].span, f"'{name}' is a special form and cannot be redefined")
                continue
            if name in defs:
                diag.error(f.items[1].span, f"'{name}' is defined twice",
                           [(defs[name].span, "first defined here")])
                continue
            defs[name] = Def(name, None, f.items[1].span, origin, f)  # type: ignore[arg-type]
        else:
            rest.append(f)
    return defs, rest


def _expand_defs(defs: dict[str, Def], visible: dict[str, Def], diag: Diagnostics) -> None:
    ex = _Expander(diag, visible)
    for d in defs.values():
        d.lam = ex.lam(d.form.items[2], d.form.items[3:], _Scope(), d.form.span, d.name)


@cache
def library() -> tuple[dict[str, Def], str]:
    """The paper's library, written in Protoswarm (library.proto), expanded once."""
    text = (resources.files(__package__) / "library.proto").read_text(encoding="utf-8")
    diag = Diagnostics()
    defs, rest = _collect_defs(parse(text, LIBRARY, diag), "library", diag)
    if rest:
        diag.error(rest[0].span, "the library holds only definitions")
    _expand_defs(defs, defs, diag)
    if diag:
        raise RuntimeError("the shipped library does not compile:\n" + "\n".join(map(str, diag.errors)))
    return defs, text


def _warn_replaced(mine: Def, theirs: Def, diag: Diagnostics) -> None:
    """A def that replaces a library function: said, with what the library's does that the paper's
    text does not where docs/language.md says it (reference.py reads that table)."""
    from .reference import replaced

    differs = replaced(mine.name)
    diag.warn(mine.span, f"'{mine.name}' replaces the library function of that name for this program"
              + (f"; the library's '{mine.name}' {differs}" if differs else ""),
              [(theirs.span, f"the library's '{mine.name}' is defined here")])


def expand_program(forms: list[SExpr], diag: Diagnostics, file: str) -> Expanded | None:
    lib, _ = library()
    user, rest = _collect_defs(forms, "user", diag)
    for name in user.keys() & lib.keys():
        _warn_replaced(user[name], lib[name], diag)
    visible = {**lib, **user}
    _expand_defs(user, visible, diag)
    if not rest:
        what = "only definitions" if user else "nothing"
        diag.error(Span(file, 1, 1, 1, 1), f"the program has no expression to evaluate (it holds {what})")
        return None
    if len(rest) > 1:
        diag.error(rest[1].span, f"a program is one expression, but this file has {len(rest)}; "
                   "combine them, e.g. with (all ...)",
                   [(rest[0].span, "the first expression is here")])
        return None
    main = _Expander(diag, visible).expr(rest[0], _Scope())
    return Expanded(main, visible)


__all__ = ["Def", "Expanded", "expand_program", "library"]
