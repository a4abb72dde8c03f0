"""Walks over the core AST that several passes share (no pass of its own): a node's
sub-expressions, whether a tree is pure or holds a neighbourhood operation, its depth (checked
against limits.MAX_DEPTH), and the copy of a first-order tree with fresh variables that unrolling
`fold` needs.

Function values (FnVal) are data, not sub-expressions: nothing here walks into them.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

from . import ast as A
from . import prims
from .errors import Diagnostics
from .limits import MAX_DEPTH, TOO_DEEP

_NOT_CHILDREN = ("span", "shape", "instance")
# the fields of a node that bind variables (in the node's other fields)
_BINDERS: dict[type, tuple[str, ...]] = {A.Let: ("binding",), A.Rep: ("target",), A.Share: ("target",),
                                         A.Hood: ("key_binding",), A.Fold: ("acc", "elt"),
                                         A.Spawn: ("key", "copy_keys")}
_EFFECTS = ("actuate", "probe", "rnd")  # primitive kinds that act, show or draw


def children(n: A.Node) -> list[A.Node]:
    """n's sub-expressions, in field order."""
    out: list[A.Node] = []
    for k, v in vars(n).items():
        if k in _NOT_CHILDREN:
            continue
        for x in v if isinstance(v, list) else [v]:
            if isinstance(x, A.Node) and not isinstance(x, A.FnVal):
                out.append(x)
    return out


def replace_children(n: A.Node, f: Callable[[A.Node], A.Node]) -> None:
    """Replace, in place, each sub-expression c of n by f(c)."""
    for k, v in vars(n).items():
        if k in _NOT_CHILDREN:
            continue
        if isinstance(v, list):
            setattr(n, k, [f(x) if isinstance(x, A.Node) and not isinstance(x, A.FnVal) else x for x in v])
        elif isinstance(v, A.Node) and not isinstance(v, A.FnVal):
            setattr(n, k, f(v))


def pure(n: A.Node) -> bool:
    """No effects and no state: safe to skip or to compute in another order."""
    todo = [n]
    while todo:  # no recursion: a substituted value can be deeper than the tree it came from
        m = todo.pop()
        if isinstance(m, (A.Rep, A.Hood, A.Nbr, A.Loop, A.CallRec, A.If, A.Spawn)):
            return False
        if isinstance(m, A.Prim) and prims.info(m.name).kind in _EFFECTS:  # type: ignore[union-attr]
            return False
        todo.extend(children(m))
    return True


def contains_hood(n: A.Node, memo: dict[int, bool]) -> bool:
    """Whether n holds a neighbourhood operation; `memo` (by node id) keeps repeated asks linear."""
    todo: list[tuple[A.Node, bool]] = [(n, False)]
    while todo:  # post-order without recursion: a node is decided once its children are
        m, expanded = todo.pop()
        if id(m) in memo:
            continue
        kids = children(m)
        if expanded or isinstance(m, A.Hood) or not kids:
            memo[id(m)] = isinstance(m, A.Hood) or any(memo[id(c)] for c in kids)
            continue
        todo.append((m, True))
        todo.extend((c, False) for c in kids if id(c) not in memo)
    return memo[id(n)]


def check_depth(roots: list[A.Node], diag: Diagnostics) -> bool:
    """Whether no tree of `roots` is deeper than MAX_DEPTH (limits.py), measured without recursion,
    so that the passes after this one, which recurse, stay within their room. The first node
    found deeper is reported."""
    todo = [(r, 1) for r in roots]
    while todo:
        n, depth = todo.pop()
        if depth > MAX_DEPTH:
            diag.error(n.span, TOO_DEEP)
            return False
        if isinstance(n, A.Lambda):  # before inlining: parameter defaults are expressions too
            todo.extend((p.default, depth + 1) for p in n.params if p.default is not None)
        todo.extend((c, depth + 1) for c in reversed(children(n)))  # the first child first: the chain of a
        # variadic operator (or a fold) is reported at its form, not at one of its arguments
    return True


def instantiate(n: A.Node, values: dict[A.Binding, A.Node]) -> A.Node:
    """A copy of the first-order tree n (after inline) in which each variable of `values` is
    replaced by its node and each variable n binds is a fresh one, so that the copies can sit
    side by side in one program: what inlining a call's body once more would give."""
    fresh: dict[A.Binding, A.Binding] = {}

    def bind(t: A.Binding | list) -> A.Binding | list:
        if isinstance(t, list):
            return [bind(x) for x in t]
        fresh[t] = A.Binding(t.name, t.span)
        return fresh[t]

    def copy(n: A.Node) -> A.Node:
        if isinstance(n, A.Var):
            return values[n.binding] if n.binding in values else A.Var(fresh.get(n.binding, n.binding), span=n.span)
        if isinstance(n, A.FnVal):
            return n
        # binders first: a Hood's key_binding is named in its key, a field before it
        changed = {k: bind(getattr(n, k)) for k in _BINDERS.get(type(n), ()) if getattr(n, k) is not None}
        for k, v in vars(n).items():
            if k in _NOT_CHILDREN or k in changed:
                continue
            if isinstance(v, list):
                changed[k] = [copy(x) if isinstance(x, A.Node) else x for x in v]
            elif isinstance(v, A.Node):
                changed[k] = copy(v)
        return replace(n, **changed)

    return copy(n)
