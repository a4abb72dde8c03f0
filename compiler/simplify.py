"""Pass 5, simplify: substitute each pure value bound by `let` (or by inlining a call) and used
once at its use, so `(distance-to (= (id) 0))` needs no stack slot for its argument; then fold
constant arithmetic.

Only pure values move: no state, no neighbours, no effects, no randomness, so evaluating them
later, or not at all in an untaken branch, changes nothing. Only operations that IEEE-754
rounds exactly in float32 are folded (numpy float32 gives the bits the VM would), never a
transcendental function, whose result depends on the target's maths library."""

from __future__ import annotations

import math

import numpy as np

from . import ast as A
from .shapes import NUM
from .walk import children, pure, replace_children


def _f32_min(a: np.float32, b: np.float32) -> np.float32:  # ps_min: a NaN loses
    return b if np.isnan(a) else a if np.isnan(b) else min(a, b)


def _f32_max(a: np.float32, b: np.float32) -> np.float32:
    return b if np.isnan(a) else a if np.isnan(b) else max(a, b)


def _mod_floor(a: np.float32, b: np.float32) -> np.float32:
    r = np.fmod(a, b)
    return r + b if r != 0 and (r < 0) != (b < 0) else r


_FOLD = {
    "+": lambda a, b: a + b, "-": lambda a, b: a - b, "*": lambda a, b: a * b, "/": lambda a, b: a / b,
    "min": _f32_min, "max": _f32_max, "mod": _mod_floor, "rem": np.fmod,
    "<": lambda a, b: a < b, "<=": lambda a, b: a <= b, ">": lambda a, b: a > b, ">=": lambda a, b: a >= b,
    "=": lambda a, b: a == b, "and": lambda a, b: a != 0 and b != 0, "or": lambda a, b: a != 0 or b != 0,
    "neg": lambda a: -a, "abs": abs, "floor": np.floor, "ceil": np.ceil, "sqrt": np.sqrt,
    "not": lambda a: a == 0,
}
_CONSTANTS = {"pi": math.pi, "e": math.e, "inf": math.inf}


def _fold(n: A.Node) -> A.Node:
    if not isinstance(n, A.Prim) or n.shape != NUM:
        return n
    if n.name in _CONSTANTS:
        return A.Const(float(np.float32(_CONSTANTS[n.name])), span=n.span, shape=NUM)
    if n.name not in _FOLD or not all(isinstance(a, A.Const) and a.shape == NUM for a in n.args):
        return n
    with np.errstate(all="ignore"):
        value = _FOLD[n.name](*(np.float32(a.value) for a in n.args))  # type: ignore[attr-defined]
    return A.Const(float(np.float32(value)), span=n.span, shape=NUM)


def _targets(t: A.Binding | list) -> list[A.Binding]:
    return [t] if isinstance(t, A.Binding) else [b for x in t for b in _targets(x)]


def _count(n: A.Node, counts: dict[A.Binding, int], shared: set[A.Binding]) -> None:
    if isinstance(n, A.Var):
        counts[n.binding] = counts.get(n.binding, 0) + 1
    elif isinstance(n, A.Share):
        shared.update(_targets(n.target))
    for c in children(n):
        _count(c, counts, shared)


def _reads(n: A.Node, shared: set[A.Binding]) -> bool:
    """Whether n reads a share's variable. Such a value stays where it is bound: inside a
    neighbourhood operation the variable would mean the neighbours' values, not the robot's."""
    todo = [n]
    while todo:
        m = todo.pop()
        if isinstance(m, A.Var) and m.binding in shared:
            return True
        todo.extend(children(m))
    return False


def _rewrite(n: A.Node, subst: dict[A.Binding, A.Node], counts: dict[A.Binding, int],
             shared: set[A.Binding]) -> A.Node:
    if isinstance(n, A.Var) and n.binding in subst:
        return subst[n.binding]
    if isinstance(n, A.Let):
        value = _rewrite(n.value, subst, counts, shared)
        n.value = value
        if counts.get(n.binding, 0) == 1 and pure(value) and not isinstance(value, A.Var) and \
                not (shared and _reads(value, shared)):
            subst[n.binding] = value
            return _rewrite(n.body, subst, counts, shared)
        n.body = _rewrite(n.body, subst, counts, shared)  # the value once only: twice would be exponential
        return n
    replace_children(n, lambda c: _rewrite(c, subst, counts, shared))
    return _fold(n)


def simplify(node: A.Node) -> A.Node:
    counts: dict[A.Binding, int] = {}
    shared: set[A.Binding] = set()
    _count(node, counts, shared)
    return _rewrite(node, {}, counts, shared)
