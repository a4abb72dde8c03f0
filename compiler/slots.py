"""Part of pass 6, lower: where values live. A `Loc` says where one value is (a stack slot, a
state slot, a field of a neighbourhood section, or constants known at compile time); `Slots`
hands out what all the functions of one program share: constants, state slots, export slots
(domain flags first), mirrors, probe and symbol ids. The VM addresses each with one byte."""

from __future__ import annotations

import struct
from dataclasses import dataclass

from . import ast as A
from .errors import CompileError, Span
from .infer import Typed
from .walk import children, contains_hood

MAX_SLOT = 256


class TooMany(CompileError):
    """A VM limit is exceeded: every later use would exceed it again, so lowering stops here."""


@dataclass(frozen=True)
class Loc:
    kind: str  # "S" stack slot, "REP" state slot, "F" field slot, "K" constants
    pos: int = 0
    width: int = 1
    values: tuple[float, ...] = ()  # for "K"
    hood: int = -1  # for "F": which field section it belongs to

    def part(self, offset: int, width: int) -> Loc:
        """Components [offset, offset+width) of this value."""
        if self.kind == "K":
            return Loc("K", 0, width, self.values[offset:offset + width])
        return Loc(self.kind, self.pos + offset, width, (), self.hood)


def f32(x: float) -> float:
    return struct.unpack("<f", struct.pack("<f", x))[0]


def _count_domains(n: A.Node, memo: dict[int, bool]) -> int:
    """Domain flags: one per branch of an if (or stage of a loop) that holds a neighbourhood operation."""
    own = 0
    if isinstance(n, A.If):
        own = int(contains_hood(n.then, memo)) + int(contains_hood(n.orelse, memo))
    elif isinstance(n, A.Loop):
        own = sum(int(contains_hood(s, memo)) for s in n.stages)
    return own + sum(_count_domains(c, memo) for c in children(n))


class Slots:
    """What all functions of one program share: constants, slots, probes, symbols."""

    def __init__(self, typed: Typed):
        self.consts: list[float] = []
        self.nstate = 0
        self.hood_memo: dict[int, bool] = {}
        self.ndomain = _count_domains(typed.main, self.hood_memo)
        self.next_domain = 0
        self.nexport = self.ndomain
        self.probe_ids = {name: i for i, (name, _) in enumerate(typed.probes)}
        self.symbol_ids = {name: i for i, name in enumerate(typed.symbols)}
        self.hood_uid = 0
        self.mirrors: list[tuple[int, int]] = []

    def const(self, x: float) -> int:
        bits = struct.pack("<f", x)
        for i, c in enumerate(self.consts):
            if struct.pack("<f", c) == bits:
                return i
        if len(self.consts) >= MAX_SLOT:
            raise TooMany(None, f"the program needs more than {MAX_SLOT} distinct constants")
        self.consts.append(f32(x))
        return len(self.consts) - 1

    def alloc(self, what: str, width: int, span: Span | None) -> int:
        """`width` consecutive "state" or "export" slots; the first one's number."""
        if what == "state":
            pos, self.nstate = self.nstate, self.nstate + width
            total = self.nstate
        else:
            pos, self.nexport = self.nexport, self.nexport + width
            total = self.nexport
        if total > MAX_SLOT:
            raise TooMany(span, f"the program needs more than {MAX_SLOT} {what} slots")
        return pos

    def domain(self) -> int:
        d = self.next_domain
        self.next_domain += 1
        return d

    def new_hood(self) -> int:
        """A number for the next field section, to tell its fields from another's."""
        self.hood_uid += 1
        return self.hood_uid
