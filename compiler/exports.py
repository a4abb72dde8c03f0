"""Pass 6, exports: which `nbr` sites send one export between them, because their values are
provably the same (the rules, and why they hold, are docs/sizes.md's "Shared exports"). The
result is data keyed by the Nbr nodes' ids, for lowering:

- `same`: sites of one deterministic expression over the same bindings, in one region (code that
  runs as a whole: a branch of an `if`, a loop stage, a rep's init and a process instance each
  start their own). The first site lowering meets exports the value, the others read its slot.
- `mirror`: sites of what a rep or share gave, read outside its body and not through another
  rep's init: its new state, which its mirror (or the share's export) sends.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass, field

from . import ast as A
from . import prims
from .walk import children

# the kinds of primitive that are a function of their arguments alone
_DETERMINISTIC = {"arith", "pointwise1", "pointwise2", "minmax", "compare", "logic", "constant", "tup",
                  "nul-tup", "elt", "nth", "len", "find", "assoc", "all"}
_FIXED_SENSORS = {"id", "dt"}  # the VM's own values for the round, not read through the HAL


@dataclass
class Sharing:
    """What lowering needs to know; empty, every site gets an export of its own."""

    same: dict[int, int] = field(default_factory=dict)  # Nbr id: its class; one export for each class
    mirror: dict[int, tuple[tuple[int, int], ...]] = field(default_factory=dict)  # Nbr id: per component,
    # (rep id, component of the rep's state)


@dataclass(eq=False)
class _Region:
    parent: _Region | None
    kind: str  # "root", "branch", "init" or "instance"


def _targets(t: A.Binding | list) -> list[A.Binding]:
    return [t] if isinstance(t, A.Binding) else [b for x in t for b in _targets(x)]


def _binders(n: A.Node) -> list[A.Binding]:
    if isinstance(n, A.Let):
        return [n.binding]
    if isinstance(n, A.Rep):
        return _targets(n.target)
    if isinstance(n, A.Hood) and n.key_binding is not None:
        return [n.key_binding]
    if isinstance(n, A.Spawn):
        return list(n.copy_keys)
    return []


class _Walk:
    def __init__(self, main: A.Node):
        # a node met twice in the tree is lowered twice, and a binding bound twice (a closure's
        # captured argument, bound again at each call) may hold two values: neither is shared
        self.visits: dict[int, int] = {}
        self.bound: dict[A.Binding, int] = {}
        todo = [main]
        while todo:
            n = todo.pop()
            self.visits[id(n)] = self.visits.get(id(n), 0) + 1
            for b in _binders(n):
                self.bound[b] = self.bound.get(b, 0) + 1
            todo.extend(children(n))
        self.source: dict[A.Binding, tuple] = {}  # a let's variable that holds a rep's components
        self.rep_region: dict[int, _Region] = {}
        self.sites: list[tuple[A.Nbr, _Region]] = []

    def once(self, n: A.Node) -> bool:
        return self.visits[id(n)] == 1

    def walk(self, n: A.Node, region: _Region) -> None:
        if isinstance(n, A.If):
            self.walk(n.cond, region)
            self.walk(n.then, _Region(region, "branch"))
            self.walk(n.orelse, _Region(region, "branch"))
        elif isinstance(n, A.Loop):
            for s in n.stages:
                self.walk(s, _Region(region, "branch"))
        elif isinstance(n, A.Rep):
            self.rep_region[id(n)] = region
            self.walk(n.init, _Region(region, "init"))
            self.walk(n.update, region)
        elif isinstance(n, A.Spawn):
            self.walk(n.keys, region)
            for c in n.copies:
                self.walk(c, _Region(region, "instance"))
        elif isinstance(n, A.Let):
            self.walk(n.value, region)
            src = self.components(n.value)
            if src is not None and self.bound[n.binding] == 1:
                self.source[n.binding] = src
            self.walk(n.body, region)
        else:
            if isinstance(n, A.Nbr) and self.once(n):
                self.sites.append((n, region))
            for c in children(n):
                self.walk(c, region)

    def components(self, n: A.Node) -> tuple | None:
        """Per scalar of n's value, the (rep, component) whose new state it is; None unless all are."""
        if isinstance(n, A.Rep):
            return tuple((n, i) for i in range(n.shape.width)) if self.once(n) else None  # type: ignore[union-attr]
        if isinstance(n, A.Let):
            return self.components(n.body)
        if isinstance(n, A.Var):
            return self.source.get(n.binding)
        if isinstance(n, A.Tup):
            parts = [self.components(x) for x in n.items]
            return None if any(p is None for p in parts) else tuple(c for p in parts for c in p)  # type: ignore[union-attr]
        if isinstance(n, A.Prim) and n.name == "elt" and isinstance(n.args[1], A.Const):
            whole = self.components(n.args[0])
            if whole is None:
                return None
            off = n.args[0].shape.offset(int(n.args[1].value))  # type: ignore[union-attr]
            return whole[off:off + n.shape.width]  # type: ignore[union-attr]
        return None

    def key(self, n: A.Node, local: dict[A.Binding, int]) -> tuple | None:
        """A value equal for two expressions that compute the same, here; None if n may not."""
        if isinstance(n, A.Const):
            return ("const", struct.pack("<d", n.value))
        if isinstance(n, A.SymConst):
            return ("sym", n.name)
        if isinstance(n, A.Var):
            if n.binding in local:
                return ("local", local[n.binding])
            return ("var", n.binding) if self.bound.get(n.binding) == 1 else None
        if isinstance(n, A.Let):
            inner = {**local, n.binding: len(local)}
            return self.seq("let", [self.key(n.value, local), self.key(n.body, inner)])
        if isinstance(n, A.Prim):
            kind = prims.info(n.name).kind  # type: ignore[union-attr]
            if kind not in _DETERMINISTIC and not (kind == "sense" and n.name in _FIXED_SENSORS):
                return None
            return self.seq(("prim", n.name), [self.key(a, local) for a in n.args])
        if isinstance(n, (A.Tup, A.If, A.Mux, A.MakeStream)):
            return self.seq(type(n).__name__, [self.key(c, local) for c in children(n)])
        if isinstance(n, A.StreamPart):
            return self.seq(("part", n.part), [self.key(n.stream, local)])
        return None  # state, neighbourhoods, recursive calls

    @staticmethod
    def seq(head: object, parts: list[tuple | None]) -> tuple | None:
        return None if any(p is None for p in parts) else (head, *parts)


def _above(region: _Region, top: _Region) -> bool:
    """Whether top is region or holds it with no rep init between them."""
    r: _Region | None = region
    while r is not None and r is not top:
        if r.kind == "init":
            return False
        r = r.parent
    return r is top


def _within(n: A.Node, reps: set[int]) -> bool:
    """Whether any of the reps is inside n: `(nbr (rep ...))` runs its rep as it exports it, so
    there is no mirror yet to read (lowering meets the site before the rep)."""
    todo = [n]
    while todo:
        m = todo.pop()
        if id(m) in reps:
            return True
        todo.extend(children(m))
    return False


def share_exports(main: A.Node) -> Sharing:
    """Which nbr sites of the program (after simplify) send one export between them."""
    w = _Walk(main)
    w.walk(main, _Region(None, "root"))
    out = Sharing()
    classes: dict[tuple, list[A.Nbr]] = {}
    for n, region in w.sites:
        src = w.components(n.value)
        if src is not None and not _within(n.value, {id(rep) for rep, _ in src}) and all(
                _above(region, w.rep_region[id(rep)]) for rep, _ in src):
            out.mirror[id(n)] = tuple((id(rep), i) for rep, i in src)
            continue
        k = w.key(n.value, {})
        if k is not None:
            classes.setdefault((id(region), k), []).append(n)
    for c, members in enumerate(m for m in classes.values() if len(m) > 1):
        for n in members:
            out.same[id(n)] = c
    return out
