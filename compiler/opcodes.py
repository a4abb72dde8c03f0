"""The instruction set, read from vm/opcodes.def: the one table the C VM also expands.

Nothing here lists an opcode by hand. Opcodes are numbered OP, FUSE, FN1 and FN2 entries
together in file order; function ids count FN1 and FN2 entries together; fold kinds count HOOD
entries. A FUSE entry (a fused instruction) is an Opcode with parts: the instructions it stands
for, encoded byte for byte as they are but for the first, its own opcode.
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
class Part:
    """One instruction of a fused one: its opcode name and its operand bytes, each a fixed value
    or None (an operand of the fused instruction)."""

    op: str
    operands: tuple[int | None, ...]


@dataclass(frozen=True)
class Opcode:
    name: str
    code: int
    operands: str  # operand kinds, one letter each (see OPERAND_SIZE)
    pop: str  # stack effects as expressions over A, B, C; "-1" = special ("" for a fused one)
    push: str
    fpop: str
    fpush: str
    meaning: str
    parts: tuple[Part, ...] = ()  # a fused instruction's; () for any other
    template: tuple[int | None, ...] = ()  # a fused one's bytes after its opcode: fixed, or None (an operand)

    @property
    def size(self) -> int:
        if self.parts:
            return 1 + len(self.template)
        return 1 + sum(OPERAND_SIZE[k] for k in self.operands)

    @property
    def operand_at(self) -> tuple[int, ...]:
        """Where each operand starts, in bytes from the opcode."""
        if self.parts:
            return tuple(i + 1 for i, v in enumerate(self.template) if v is None)
        at, out = 1, []
        for k in self.operands:
            out.append(at)
            at += OPERAND_SIZE[k]
        return tuple(out)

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

    def expand(self, op: Opcode, args: tuple) -> list[tuple[str, tuple]]:
        """The instructions (name, operands) a fused instruction with operands args stands for;
        any other instruction is itself."""
        if not op.parts:
            return [(op.name, tuple(args))]
        free = iter(args)
        return [(p.op, tuple(next(free) if v is None else v for v in p.operands)) for p in op.parts]

    def first(self, code: int) -> Opcode:
        """The opcode of the first part of the instruction whose opcode byte is code: a fused
        instruction's first part, any other itself. Walking code by first parts (pc += size)
        visits every part of every instruction, since the parts after the first are their own
        bytes."""
        op = self.opcodes[code]
        return self.op(op.parts[0].op) if op.parts else op

    @property
    def fused(self) -> tuple[Opcode, ...]:
        return tuple(o for o in self.opcodes if o.parts)


_LINE = re.compile(r"^\s*(OP|FN1|FN2|HOOD|FUSE)\((.*)\)\s*(/\*.*\*/)?\s*$")
_PART = re.compile(r"O([0-3])\(([^()]*(?:\([^()]*\)[^()]*)*)\)")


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


def _fused(name: str, code: int, parts_text: str, meaning: str, ops: dict[str, Opcode],
           functions: list[Function], hoods: list[Hood]) -> Opcode:
    """A FUSE entry: its parts (instructions already defined above it), template and operand kinds."""
    fids = {f.name: f.fid for f in functions}
    kinds = {h.name: h.kind for h in hoods}
    parts: list[Part] = []
    template: list[int | None] = []
    operands = ""
    matches = list(_PART.finditer(parts_text))
    if not matches or _PART.sub("", parts_text).strip():
        raise ValueError(f"opcodes.def: cannot read the parts of {name}: {parts_text!r}")
    for m in matches:
        args = _split_args(m.group(2))
        pname, vals = args[0], args[1:]
        if pname not in ops or ops[pname].parts or len(vals) != int(m.group(1)):
            raise ValueError(f"opcodes.def: {name}: {m.group(0)} is not an instruction above it")
        part = ops[pname]
        if len(vals) != len(part.operands) or "j" in part.operands or part.pop == "-1":
            raise ValueError(f"opcodes.def: {name}: {pname} cannot be a part (operands, jump, call or return)")
        if parts:
            template.append(part.code)
        fixed: list[int | None] = []
        for kind, v in zip(part.operands, vals):
            if v == "ANY":
                fixed.append(None)
                operands += kind
            elif v.startswith("FN("):
                fixed.append(fids[v[3:-1]])
            elif v.startswith("KIND("):
                fixed.append(kinds[v[5:-1]])
            else:
                fixed.append(int(v))
        if any(v is not None and not 0 <= v < 255 for v in fixed):
            raise ValueError(f"opcodes.def: {name}: a fixed byte outside 0..254 (255 is the C template's ANY)")
        template += fixed
        parts.append(Part(pname, tuple(fixed)))
    return Opcode(name, code, operands, "", "", "", "", meaning, tuple(parts), tuple(template))


def parse(text: str) -> Table:
    opcodes: list[Opcode] = []
    functions: list[Function] = []
    hoods: list[Hood] = []
    pending: list[tuple[int, list[str], dict[str, Opcode]]] = []
    in_comment = False
    for line in text.splitlines():
        stripped = line.strip()
        if in_comment:
            in_comment = "*/" not in stripped
            continue
        if stripped.startswith("/*"):
            in_comment = "*/" not in stripped
            continue
        if stripped.startswith("#"):  # the FUSE default for C files that define none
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
        elif kind == "FUSE":  # read once the functions and fold kinds it may name are known
            pending.append((len(opcodes), args, {o.name: o for o in opcodes}))
            opcodes.append(Opcode(args[0], len(opcodes), "", "", "", "", "", ""))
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
    for code, (name, parts_text, meaning), ops in pending:
        opcodes[code] = _fused(name, code, parts_text, _unquote(meaning), ops, functions, hoods)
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
