"""Part of pass 7, lower: where values live. A `Loc` says where one value is (a stack slot, a
state slot, a field of a neighbourhood section, or constants known at compile time); `Slots`
hands out what all the functions of one program share: constants, state slots, export slots
(domain flags first), mirrors and the exports nbr sites share (exports.py), probe and symbol ids.
The VM addresses each with one byte."""

from __future__ import annotations

import struct
from dataclasses import dataclass

from . import ast as A
from .bytecode import ProcEntry
from .errors import CompileError, Span
from .exports import Sharing
from .infer import Typed
from .walk import children, contains_hood

MAX_SLOT = 256


class TooMany(CompileError):
    """A VM limit is exceeded: every later use would exceed it again, so lowering stops here."""


@dataclass(frozen=True)
class Loc:
    kind: str  # "S" stack slot, "REP" state slot, "SHARE" a share's state slot, "F" field slot, "K" constants
    pos: int = 0
    width: int = 1
    values: tuple[float, ...] = ()  # for "K"
    hood: int = -1  # for "F": which field section it belongs to
    export: int = -1  # for "SHARE": the export slot neighbours read it from

    def part(self, offset: int, width: int) -> Loc:
        """Components [offset, offset+width) of this value."""
        if self.kind == "K":
            return Loc("K", 0, width, self.values[offset:offset + width])
        return Loc(self.kind, self.pos + offset, width, (), self.hood,
                   self.export + offset if self.kind == "SHARE" else -1)


def f32(x: float) -> float:
    return struct.unpack("<f", struct.pack("<f", x))[0]


def domain_branches(n: A.Node, memo: dict[int, bool], out: list[A.Node]) -> list[A.Node]:
    """The branches that own a domain flag: each branch of an if (or stage of a loop) that holds a
    neighbourhood operation, in the order lowering meets them. Those inside a process are its
    instances' flags, not the program's."""
    if isinstance(n, A.Spawn):
        return domain_branches(n.keys, memo, out)
    if isinstance(n, A.If):
        out += [b for b in (n.then, n.orelse) if contains_hood(b, memo)]
    elif isinstance(n, A.Loop):
        out += [s for s in n.stages if contains_hood(s, memo)]
    for c in children(n):
        domain_branches(c, memo, out)
    return out


class Slots:
    """What all functions of one program share: constants, slots, probes, symbols."""

    def __init__(self, typed: Typed, sharing: Sharing):
        self.consts: list[float] = []
        self.const_ids: dict[bytes, int] = {}  # by the float32's bits
        self.nstate = 0
        self.hood_memo: dict[int, bool] = {}
        branches = domain_branches(typed.main, self.hood_memo, [])
        if len(branches) > MAX_SLOT:  # the flags are export slots, sent every round
            raise TooMany(branches[MAX_SLOT].span, f"more than {MAX_SLOT} branches of if or loop hold a neighbourhood "
                          "operation; each needs a domain flag, an export slot of its own")
        self.ndomain = len(branches)
        self.next_domain = 0
        self.nexport = self.ndomain
        self.probe_ids = {name: i for i, (name, _) in enumerate(typed.probes)}
        self.symbol_ids = {name: i for i, name in enumerate(typed.symbols)}
        self.hood_uid = 0
        self.mirrors: list[tuple[int, int]] = []
        self.mirrored: dict[tuple, int] = {}  # (process instance or None, state slot): its mirror's export slot
        self.sharing = sharing
        self.shared: dict[int, int] = {}  # a class of nbr sites (exports.py): the export slot its first site wrote
        self.reps: dict[int, tuple] = {}  # a rep's id: its state slot, export slot (a share's, else -1), process
        self.procs: list[ProcEntry] = []  # one per spawn, filled once its instances are laid out

    def const(self, x: float, span: Span | None) -> int:
        bits = struct.pack("<f", x)
        if bits not in self.const_ids:
            if len(self.consts) >= MAX_SLOT:
                raise TooMany(span, f"the program needs more than {MAX_SLOT} distinct constants (numbers other "
                              "than small integers, and symbols beyond the first 128)")
            self.const_ids[bits] = len(self.consts)
            self.consts.append(f32(x))
        return self.const_ids[bits]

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

    def mirror(self, proc: tuple | None, state: int, span: Span | None) -> int:
        """The export slot that sends state slot `state` as the round leaves it (in a process
        instance, one of its own block): one per state slot however many neighbourhoods read it."""
        key = (proc, state)
        if key not in self.mirrored:
            self.mirrored[key] = self.alloc("export", 1, span)
            self.mirrors.append((self.mirrored[key], state))
        return self.mirrored[key]

    def domain(self) -> int:
        d = self.next_domain
        self.next_domain += 1
        return d

    def new_hood(self) -> int:
        """A number for the next field section, to tell its fields from another's."""
        self.hood_uid += 1
        return self.hood_uid
