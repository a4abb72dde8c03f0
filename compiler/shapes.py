"""Static shapes: every expression is a number, a symbol, a tuple of shapes, or a finite stream.

A shape's width is how many float32 scalars it flattens to, which is all the VM ever sees;
pair_components says which scalars of two shapes an elementwise operation pairs.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property


@dataclass(frozen=True)
class Shape:
    @property
    def width(self) -> int:
        raise NotImplementedError


@dataclass(frozen=True)
class NumShape(Shape):
    @property
    def width(self) -> int:
        return 1

    def __str__(self) -> str:
        return "number"


@dataclass(frozen=True)
class SymShape(Shape):
    @property
    def width(self) -> int:
        return 1

    def __str__(self) -> str:
        return "symbol"


@dataclass(frozen=True)
class TupShape(Shape):
    items: tuple[Shape, ...]

    @cached_property
    def width(self) -> int:  # cached: shapes share parts, so a tuple of n tuples of ... is no exponential work
        return sum(s.width for s in self.items)

    @cached_property
    def size(self) -> int:
        """Parts of the shape, counted as a tree (numbers, symbols and tuples), each repeat again."""
        return 1 + sum(getattr(s, "size", 1) for s in self.items)

    def offset(self, i: int) -> int:
        return sum(s.width for s in self.items[:i])

    def __str__(self) -> str:
        return "(tup" + "".join(" " + str(s) for s in self.items) + ")"


@dataclass(frozen=True)
class StreamShape(Shape):
    """Lowered as (active, value...)."""

    value: Shape

    @property
    def width(self) -> int:
        return 1 + self.value.width

    @property
    def size(self) -> int:
        return 1 + getattr(self.value, "size", 1)

    def __str__(self) -> str:
        return f"(stream {self.value})"


NUM = NumShape()
SYM = SymShape()
NUL = TupShape(())


def tup(*items: Shape) -> TupShape:
    return TupShape(tuple(items))


VEC2 = tup(NUM, NUM)


def describe(s: Shape) -> str:
    if isinstance(s, TupShape):
        return f"a {len(s.items)}-tuple {s}" if s.items else "the empty tuple"
    return {NUM: "a number", SYM: "a symbol"}.get(s, f"a {s}")


def shape_depth(s: Shape) -> int:
    """How many tuples deep s nests (a number: 0), without recursion."""
    deepest, todo = 0, [(s, 0)]
    while todo:
        x, d = todo.pop()
        if isinstance(x, StreamShape):
            todo.append((x.value, d))
        elif isinstance(x, TupShape):
            deepest = max(deepest, d + 1)
            todo.extend((i, d + 1) for i in x.items)
    return deepest


def to_json(s: Shape) -> object:
    if s == NUM:
        return "num"
    if s == SYM:
        return "sym"
    if isinstance(s, TupShape):
        return [to_json(x) for x in s.items]
    if isinstance(s, StreamShape):
        return {"stream": to_json(s.value)}
    raise TypeError(s)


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
