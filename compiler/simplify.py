"""Between infer and lower: substitute each pure value bound by `let` (or by inlining a call)
and used once at its use, so `(distance-to (= (id) 0))` needs no stack slot for its argument.

Only pure values move: no state, no neighbours, no effects, no randomness, so evaluating them
later, or not at all in an untaken branch, changes nothing."""

from __future__ import annotations

from . import ast as A
from .lower import _children, _pure


def _count(n: A.Node, counts: dict[A.Binding, int]) -> None:
    if isinstance(n, A.Var):
        counts[n.binding] = counts.get(n.binding, 0) + 1
    for c in _children(n):
        _count(c, counts)


def _rewrite(n: A.Node, subst: dict[A.Binding, A.Node], counts: dict[A.Binding, int]) -> A.Node:
    if isinstance(n, A.Var) and n.binding in subst:
        return subst[n.binding]
    if isinstance(n, A.Let) and counts.get(n.binding, 0) == 1 and _pure(n.value) \
            and not isinstance(n.value, A.Var):
        subst[n.binding] = _rewrite(n.value, subst, counts)
        return _rewrite(n.body, subst, counts)
    for k, v in vars(n).items():
        if k in ("span", "shape", "instance"):
            continue
        if isinstance(v, list):
            setattr(n, k, [_rewrite(x, subst, counts) if isinstance(x, A.Node) and not isinstance(x, A.FnVal)
                           else x for x in v])
        elif isinstance(v, A.Node) and not isinstance(v, A.FnVal):
            setattr(n, k, _rewrite(v, subst, counts))
    return n


def simplify(node: A.Node) -> A.Node:
    counts: dict[A.Binding, int] = {}
    _count(node, counts)
    return _rewrite(node, {}, counts)
