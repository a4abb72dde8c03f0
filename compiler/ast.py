"""The core language every pass after `expand` works on.

Nodes are compared by identity (eq=False): passes key dictionaries on them. `shape` is None
until the shape pass fills it in (it returns new nodes rather than mutating old ones).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from .errors import Span
from .shapes import Shape


@dataclass(eq=False)
class Node:
    span: Span | None = field(default=None, kw_only=True)
    shape: Shape | None = field(default=None, kw_only=True)


@dataclass(eq=False)
class Binding:
    """One variable. Every use of the name points at the same Binding."""

    name: str
    span: Span | None = None


# ---- values -----------------------------------------------------------------------------------

@dataclass(eq=False)
class Const(Node):
    value: float


@dataclass(eq=False)
class SymConst(Node):
    name: str


@dataclass(eq=False)
class Var(Node):
    binding: Binding


@dataclass(eq=False)
class Tup(Node):
    items: list[Node]


@dataclass(eq=False)
class Prim(Node):
    """A primitive operation; see prims.py for the names and what they take."""

    name: str
    args: list[Node]


# ---- binding and functions (Lambda, refs and Apply gone after `inline`, Fold after `infer`) ---

@dataclass(eq=False)
class Let(Node):
    binding: Binding
    value: Node
    body: Node


@dataclass(eq=False)
class Param:
    binding: Binding
    default: Node | None = None


@dataclass(eq=False)
class Lambda(Node):
    params: list[Param]
    body: Node
    name: str = "fun"


@dataclass(eq=False)
class FunRef(Node):
    """A reference to a `def`d function (user or library)."""

    name: str
    target: object = None  # the expand.Def it names


@dataclass(eq=False)
class PrimRef(Node):
    """A primitive used as a value, e.g. the + in (fold + 0 t)."""

    name: str


@dataclass(eq=False)
class Apply(Node):
    fn: Node
    args: list[Node]


@dataclass(eq=False)
class CallRec(Node):
    """A call of a recursive function: compiled to a real CALL, not inlined."""

    name: str
    args: list[Node]
    instance: object = None  # filled by the shape pass: the typed instance to call


@dataclass(eq=False)
class Fold(Node):
    """(fold f init t), unrolled once t's size is known (by the shape pass). `fn` is f before
    inlining; inlining makes it `step`, f's body called with the variables `acc` and `elt`,
    which the shape pass copies once per element of t."""

    init: Node
    tup: Node
    fn: Node | None = None
    step: Node | None = None
    acc: Binding | None = None
    elt: Binding | None = None


# ---- state, choice, streams ------------------------------------------------------------------

@dataclass(eq=False)
class Rep(Node):
    """(rep x init update); `target` is a Binding or a nested list of them (tuple destructuring)."""

    target: Binding | list
    init: Node
    update: Node


@dataclass(eq=False)
class Share(Rep):
    """(share x init body): a rep whose value is also this robot's export. In `update`, `x` inside a
    neighbourhood operation is the field of the neighbours' latest share values; elsewhere it is
    this robot's own (docs/language.md, section 4)."""


@dataclass(eq=False)
class If(Node):
    cond: Node
    then: Node
    orelse: Node


@dataclass(eq=False)
class Mux(Node):
    cond: Node
    then: Node
    orelse: Node


@dataclass(eq=False)
class MakeStream(Node):
    """A finite stream: active flag and value (what `while` and `wait` build)."""

    active: Node
    value: Node


@dataclass(eq=False)
class StreamPart(Node):
    """`active` or `value` of a stream; `active` of a plain number is the number itself."""

    part: str
    stream: Node


@dataclass(eq=False)
class Loop(Node):
    """(loop s1 s2 ...): run each finite stream until it ends, then the next, forever."""

    stages: list[Node]


@dataclass(eq=False)
class Spawn(Node):
    """(spawn capacity process keys): up to `capacity` keyed instances of `process` at once
    (docs/language.md, aggregate processes). Inlining makes `step`, the process's body called with
    the variable `key`; the shape pass copies it once per instance (`copies`, each called with its
    own variable of `copy_keys`)."""

    capacity: int
    keys: Node
    fn: Node | None = None
    step: Node | None = None
    key: Binding | None = None
    copies: list[Node] = field(default_factory=list)
    copy_keys: list[Binding] = field(default_factory=list)


# ---- neighbourhoods ---------------------------------------------------------------------------

@dataclass(eq=False)
class Nbr(Node):
    value: Node


@dataclass(eq=False)
class NbrSense(Node):
    """nbr-range, nbr-vec, nbr-lag or nbr-heading."""

    what: str


@dataclass(eq=False)
class Hood(Node):
    """A fold over the neighbours. With a key, `key_binding` names each element in `key`."""

    kind: str  # MIN MAX SUM INT ANY ALL
    body: Node
    key: Node | None = None
    key_binding: Binding | None = None
    fn_key: Node | None = None  # the key function before inlining


@dataclass(eq=False)
class FnVal(Node):
    """A function known at compile time (lambda with its environment, def, or primitive)."""

    kind: str  # "lambda", "def" or "prim"
    target: object  # Lambda, expand.Def or primitive name
    env: dict | None = None  # for lambdas: the bindings in force where it was made
    lets: list | None = None  # (Binding, value) the closure captured; bound again where it is called
