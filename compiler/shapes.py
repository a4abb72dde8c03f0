"""Static shapes: every expression is a number, a symbol, a tuple of shapes, or a finite stream.

A shape's width is how many float32 scalars it flattens to, which is all the VM ever sees.
"""

from __future__ import annotations

from dataclasses import dataclass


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

    @property
    def width(self) -> int:
        return sum(s.width for s in self.items)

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


def components(s: Shape) -> list[Shape]:
    """The scalar shapes a shape flattens to, in order."""
    if isinstance(s, TupShape):
        return [c for item in s.items for c in components(item)]
    if isinstance(s, StreamShape):
        return [NUM, *components(s.value)]
    return [s]
