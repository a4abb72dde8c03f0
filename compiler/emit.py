"""Pass 7, emit: instructions to a .psb container: code laid out, depths measured, debug info."""

from __future__ import annotations

from .asm import AsmError, Ins, assemble, stack_depths
from .bytecode import Bytecode, Debug, FunctionEntry
from .errors import Diagnostics, Span
from .lower import Lowered
from .shapes import to_json

MAX_DEPTH_DEFAULT = 16


def _merge_slides(items: list) -> list:
    """SLIDE k a; SLIDE k b is SLIDE k (a+b) (and the same for FSLIDE): one dispatch, not two."""
    out: list = []
    for it in items:
        prev = out[-1] if out else None
        if (isinstance(it, Ins) and isinstance(prev, Ins) and it.op == prev.op and it.op in ("SLIDE", "FSLIDE")
                and it.args[0] == prev.args[0] and prev.args[1] + it.args[1] <= 0xFF):
            out[-1] = Ins(it.op, (it.args[0], prev.args[1] + it.args[1]), prev.pos)
        else:
            out.append(it)
    return out


def _assemble(items: list, base: int, diag: Diagnostics) -> tuple[bytes, list]:
    """assemble(), an operand the VM cannot encode reported where its instruction came from."""
    try:
        return assemble(items, base)
    except AsmError as e:
        pos = e.ins.pos if e.ins is not None else None
        span = Span(pos[0], pos[1], pos[2], pos[1], pos[2] + 1) if pos else None
        diag.error(span, f"the VM cannot encode this: {e} (a value of more than 255 scalars?)")
        return b"", []


def emit_program(low: Lowered, file: str, diag: Diagnostics, max_depth: int = MAX_DEPTH_DEFAULT) -> Bytecode | None:
    """The program's bytecode; None if it exceeds what the VM can encode (the errors in diag)."""
    low.main = _merge_slides(low.main)
    low.functions = [(_merge_slides(items), nargs, nret) for items, nargs, nret in low.functions]
    calls = {i: (nargs, nret) for i, (_, nargs, nret) in enumerate(low.functions)}
    code, lines = _assemble(low.main, 0, diag)
    main_stack, max_f = stack_depths(low.main, 0, calls)
    entries = []
    for items, nargs, nret in low.functions:
        fcode, flines = _assemble(items, len(code), diag)
        depth, fdepth = stack_depths(items, nargs, calls)
        entries.append(FunctionEntry(len(code), nargs, nret, depth))
        code += fcode
        lines += flines
        max_f = max(max_f, fdepth)
    if len(code) > 0xFFFF:
        diag.error(None, f"the program is {len(code)} bytes of code; the VM takes at most 65535")
    if main_stack > 0xFFFF:
        diag.error(None, "the program needs too deep a stack")
    if diag:
        return None
    files = [file] + sorted({f for _, f, _, _ in lines} - {file})
    index = {f: i for i, f in enumerate(files)}
    debug = Debug(file, tuple((pc, index[f], ln, col) for pc, f, ln, col in lines), tuple(files),
                  tuple(low.probes), tuple(low.symbols), to_json(low.out_shape))
    return Bytecode(code, tuple(low.consts), low.nstate, low.nexport, low.ndomain, low.out_width,
                    main_stack, max_f, tuple(entries), max_depth if entries else 0, len(low.probes),
                    tuple(low.mirrors), debug)
