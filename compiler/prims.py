"""The primitives the compiler knows by name: how many arguments each takes and what kind it is.

The kind decides how the shape pass types a primitive and how lowering emits it. Pointwise
functions take their opcode from the VM's table (opcodes.def) through `FN_OF`.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class PrimInfo:
    kind: str
    min_args: int
    max_args: int | None  # None: variadic
    fn: str | None = None  # the opcodes.def function for pointwise kinds


_TABLE: dict[str, PrimInfo] = {}


def _add(kind: str, names: str, lo: int, hi: int | None, fns: str | None = None) -> None:
    fn_names = fns.split() if fns else [None] * len(names.split())
    for name, fn in zip(names.split(), fn_names):
        _TABLE[name] = PrimInfo(kind, lo, hi, fn)


# elementwise arithmetic, variadic; on tuples elementwise with broadcasting and zero padding
_add("arith", "+ - * /", 0, None, "ADD SUB MUL DIV")
# select by (lexicographic) order
_add("minmax", "min max", 1, None, "MIN MAX")
# comparisons: lexicographic on tuples, 0 or 1
_add("compare", "< <= > >= =", 2, 2, "LT LE GT GE EQ")
_add("logic", "and or", 0, None, "AND OR")
_add("pointwise1", "not", 1, 1, "NOT")
_add("pointwise1", "neg abs floor ceil round sqrt exp log log10 sin cos tan asin acos atan "
     "sinh cosh tanh asinh acosh atanh", 1, 1,
     "NEG ABS FLOOR CEIL ROUND SQRT EXP LOG LOG10 SIN COS TAN ASIN ACOS ATAN "
     "SINH COSH TANH ASINH ACOSH ATANH")
_add("pointwise2", "pow atan2 mod rem logn", 2, 2, "POW ATAN2 MOD REM LOGN")
_add("constant", "pi e inf", 0, 0)
_add("tup", "tup", 0, None)
_add("nul-tup", "nul-tup", 0, 0)
_add("elt", "elt", 2, 2)
_add("nth", "1st 2nd 3rd", 1, 1)
_add("len", "len", 1, 1)
_add("find", "find", 2, 2)
_add("assoc", "assoc", 2, 2)
_add("sense", "id dt comm-range light button bump coord", 0, 0)
_add("actuate", "mov rgb red green blue", 1, 1)
_add("rnd", "rnd", 2, 2)
_add("probe", "probe", 2, 2)
_add("all", "all", 1, None)

# names with another spelling
ALIASES = {"min-hood+": "min-hood", "max-hood+": "max-hood", "sum-hood+": "sum-hood",
           "int-hood+": "int-hood", "any-hood+": "any-hood", "all-hood+": "all-hood"}

HOODS = {"min-hood": "MIN", "max-hood": "MAX", "sum-hood": "SUM", "int-hood": "INT",
         "any-hood": "ANY", "all-hood": "ALL"}

SENSE_OPS = {"id": "ID", "dt": "DT", "comm-range": "COMMRANGE", "light": "LIGHT", "button": "BUTTON",
             "bump": "BUMP", "coord": "COORD"}
ACTUATE_OPS = {"mov": ("MOV", 2), "rgb": ("RGB", 3), "red": ("RED", 1), "green": ("GREEN", 1),
               "blue": ("BLUE", 1)}
NTH = {"1st": 0, "2nd": 1, "3rd": 2}

SPECIAL_FORMS = ("def", "fun", "let", "let*", "rep", "once", "if", "mux", "nbr", "while", "loop", "wait",
                 "nbr-range", "nbr-vec", "nbr-lag", "fold", *HOODS, *ALIASES)


def info(name: str) -> PrimInfo | None:
    return _TABLE.get(name)


def names() -> list[str]:
    return list(_TABLE)
