"""The instruction set, read from vm/opcodes.def: the one table the C VM also expands.

Nothing here lists an opcode by hand. Opcodes are numbered OP, FN1 and FN2 entries together in
file order; function ids count FN1 and FN2 entries together; fold kinds count HOOD entries.
"""

from __future__ import annotations

import ast
import re
from collections.abc import Callable
from dataclasses import dataclass
from functools import cache
from importlib import resources
from pathlib import Path

OPERAND_SIZE = {"b": 1, "c": 1, "f": 1, "k": 1, "j": 2}


@dataclass(frozen=True)
class Opcode:
    name: str
    code: int
    operands: str  # operand kinds, one letter each (see OPERAND_SIZE)
    pop: str  # stack effects as expressions over A, B, C; "-1" = special
    push: str
    fpop: str
    fpush: str
    meaning: str

    @property
    def size(self) -> int:
        return 1 + sum(OPERAND_SIZE[k] for k in self.operands)

    def effect(self, which: str, args: tuple[int, ...]) -> int:
        return _eval_effect(getattr(self, which), args)


@dataclass(frozen=True)
class Function:
    name: str  # opcode name, e.g. ADD
    spelling: str  # source spelling, e.g. "+"
    arity: int
    fid: int  # function id, the operand of VUN/VBIN/FUN/FBIN
    c_expr: str


@dataclass(frozen=True)
class Hood:
    name: str
    spelling: str
    kind: int


@dataclass(frozen=True)
class Table:
    opcodes: tuple[Opcode, ...]
    functions: tuple[Function, ...]
    hoods: tuple[Hood, ...]

    def __post_init__(self) -> None:
        object.__setattr__(self, "_ops", {o.name: o for o in self.opcodes})
        object.__setattr__(self, "_fns", {f.name: f for f in self.functions})
        object.__setattr__(self, "_hoods", {h.name: h for h in self.hoods})

    def op(self, name: str) -> Opcode:
        return self._ops[name]  # type: ignore[attr-defined]

    def function(self, name: str) -> Function:
        return self._fns[name]  # type: ignore[attr-defined]

    def hood(self, name: str) -> Hood:
        return self._hoods[name]  # type: ignore[attr-defined]


_LINE = re.compile(r"^\s*(OP|FN1|FN2|HOOD)\((.*)\)\s*(/\*.*\*/)?\s*$")


def _split_args(text: str) -> list[str]:
    """Split a macro argument list on top-level commas, respecting quotes and parentheses."""
    args, depth, quote, cur = [], 0, False, []
    for ch in text:
        if ch == '"':
            quote = not quote
        elif not quote and ch == "(":
            depth += 1
        elif not quote and ch == ")":
            depth -= 1
        if ch == "," and depth == 0 and not quote:
            args.append("".join(cur).strip())
            cur = []
        else:
            cur.append(ch)
    args.append("".join(cur).strip())
    return args


def _unquote(s: str) -> str:
    if not (s.startswith('"') and s.endswith('"')):
        raise ValueError(f"expected a string literal, got {s}")
    return s[1:-1]


def parse(text: str) -> Table:
    opcodes: list[Opcode] = []
    functions: list[Function] = []
    hoods: list[Hood] = []
    in_comment = False
    for line in text.splitlines():
        stripped = line.strip()
        if in_comment:
            in_comment = "*/" not in stripped
            continue
        if stripped.startswith("/*"):
            in_comment = "*/" not in stripped
            continue
        m = _LINE.match(line)
        if not m:
            if stripped:
                raise ValueError(f"opcodes.def: cannot read line: {line!r}")
            continue
        kind, args = m.group(1), _split_args(m.group(2))
        if kind == "OP":
            name, operands, pop, push, fpop, fpush, meaning = args
            opcodes.append(
                Opcode(name, len(opcodes), _unquote(operands), pop, push, fpop, fpush, _unquote(meaning))
            )
        elif kind in ("FN1", "FN2"):
            name, spelling, expr = args
            arity = 1 if kind == "FN1" else 2
            functions.append(Function(name, _unquote(spelling), arity, len(functions), expr))
            effect = ("1", "1") if arity == 1 else ("2", "1")
            meaning = f"{_unquote(spelling)} of the top {arity}"
            opcodes.append(Opcode(name, len(opcodes), "", *effect, "0", "0", meaning))
        else:
            name, spelling = args
            hoods.append(Hood(name, _unquote(spelling), len(hoods)))
    if len(opcodes) > 256:
        raise ValueError("opcodes.def: more than 256 opcodes")
    return Table(tuple(opcodes), tuple(functions), tuple(hoods))


_ALLOWED = (ast.Expression, ast.BinOp, ast.UnaryOp, ast.Name, ast.Constant, ast.Add, ast.Sub,
            ast.Mult, ast.USub, ast.Load)


@cache
def _compile_effect(expr: str) -> Callable[[dict[str, int]], int]:
    tree = ast.parse(expr, mode="eval")
    for node in ast.walk(tree):
        if not isinstance(node, _ALLOWED) or (isinstance(node, ast.Name) and node.id not in "ABC"):
            raise ValueError(f"opcodes.def: stack effect {expr!r} is not an expression over A, B, C")
    code = compile(tree, "<opcodes.def>", "eval")
    return lambda env: int(eval(code, {"__builtins__": {}}, env))


def _eval_effect(expr: str, args: tuple[int, ...]) -> int:
    env = dict(zip("ABC", args))
    for k in "ABC":
        env.setdefault(k, 0)
    return _compile_effect(expr)(env)


def def_path() -> Path:
    """Where opcodes.def is: shipped in the package, or beside us in a source checkout."""
    try:
        p = resources.files("protoswarm.vm") / "opcodes.def"
        if p.is_file():
            return Path(str(p))
    except ModuleNotFoundError:
        pass
    return Path(__file__).resolve().parent.parent / "vm" / "opcodes.def"


@cache
def table() -> Table:
    return parse(def_path().read_text(encoding="utf-8"))
