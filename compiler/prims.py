"""The primitives the compiler knows by name: what kind each is and how many arguments it takes.

Every name that is an opcode comes from the VM's table, vm/opcodes.def (read by opcodes.py):
each FN1 entry is a unary pointwise primitive and each FN2 entry a binary one, under its
spelling; each HOOD entry is a neighbourhood operation (and `min-hood+` and the like its second
spelling); a sensor or an actuator takes its opcode, and its width from that opcode's stack
effect, from the OP entry of its name. What stays here is what opcodes.def cannot say, because
no opcode holds it: which binary functions are variadic, select or compare (lexicographically
on tuples), which OP entries a program may name as sensors and actuators, the names that are no
opcode (tup, elt, 1st, len, pi, ...), and every name's arity.
"""

from __future__ import annotations

from dataclasses import dataclass

from .opcodes import table


@dataclass(frozen=True)
class PrimInfo:
    kind: str
    min_args: int
    max_args: int | None  # None: variadic
    op: str | None = None  # the opcodes.def entry: the function (pointwise kinds), sensor or actuator
    width: int = 1  # a sensor's scalars pushed, an actuator's taken


# FN2 functions with a rule of their own; every other FN2 is "pointwise2", every FN1 "pointwise1"
_FN2_KINDS = {
    "+ - * /": ("arith", 0, None),  # variadic; on tuples elementwise, broadcasting and zero padding
    "min max": ("minmax", 1, None),  # select by (lexicographic) order
    "< <= > >= =": ("compare", 2, 2),  # lexicographic on tuples, 0 or 1
    "and or": ("logic", 0, None),
}
# OP entries a program names: the opcode is the name upper-cased without hyphens (comm-range: COMMRANGE)
SENSORS = "id dt comm-range light button bump coord"
ACTUATORS = "mov rgb red green blue"
# names that are no opcode
_OTHERS = [
    ("constant", "pi e inf", 0, 0),
    ("tup", "tup", 0, None),
    ("nul-tup", "nul-tup", 0, 0),
    ("elt", "elt", 2, 2),
    ("nth", "1st 2nd 3rd", 1, 1),
    ("len", "len", 1, 1),
    ("find", "find", 2, 2),
    ("assoc", "assoc", 2, 2),
    ("rnd", "rnd", 2, 2),
    ("probe", "probe", 2, 2),
    ("all", "all", 1, None),
]
NTH = {"1st": 0, "2nd": 1, "3rd": 2}
# the neighbour sensors are special forms (no arguments, only inside a neighbourhood operation)
NBR_SENSE = {"nbr-range": "FRANGE", "nbr-vec": "FVEC", "nbr-lag": "FLAG", "nbr-heading": "FHEADING"}


def _opcode_of(name: str) -> str:
    op = name.upper().replace("-", "")
    if op not in {o.name for o in table().opcodes}:
        raise ValueError(f"prims.py: '{name}' has no opcode {op} in opcodes.def")
    return op


def _build() -> dict[str, PrimInfo]:
    t = table()
    out: dict[str, PrimInfo] = {}
    rules = {s: rule for spellings, rule in _FN2_KINDS.items() for s in spellings.split()}
    for f in t.functions:
        kind, lo, hi = ("pointwise1", 1, 1) if f.arity == 1 else rules.pop(f.spelling, ("pointwise2", 2, 2))
        out[f.spelling] = PrimInfo(kind, lo, hi, f.name)
    if rules:
        raise ValueError(f"prims.py: no opcodes.def function spells {' '.join(rules)}")
    for name in SENSORS.split():
        op = _opcode_of(name)
        out[name] = PrimInfo("sense", 0, 0, op, t.op(op).effect("push", ()))
    for name in ACTUATORS.split():
        op = _opcode_of(name)
        out[name] = PrimInfo("actuate", 1, 1, op, t.op(op).effect("pop", ()))
    for kind, names, lo, hi in _OTHERS:
        for name in names.split():
            out[name] = PrimInfo(kind, lo, hi)
    return out


_TABLE = _build()

# neighbourhood operations: spelling -> fold kind (the HOOD entry's name), and their second spellings
HOODS = {h.spelling: h.name for h in table().hoods}
ALIASES = {f"{spelling}+": spelling for spelling in HOODS}

SPECIAL_FORMS = ("def", "fun", "let", "let*", "rep", "share", "once", "if", "mux", "nbr", "while", "loop", "wait",
                 "spawn",
                 *NBR_SENSE, "fold", *HOODS, *ALIASES)


def info(name: str) -> PrimInfo | None:
    return _TABLE.get(name)


def names() -> list[str]:
    return list(_TABLE)
