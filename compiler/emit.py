"""Pass 8, emit: instructions to a .psb container: code laid out, depths measured, debug info."""

from __future__ import annotations

from .asm import AsmError, Ins, assemble, stack_depths
from .bytecode import MAX_OUTPUT_NESTING, Bytecode, Debug, FunctionEntry
from .errors import Diagnostics, Span
from .fuse import fuse
from .limits import MAX_DEPTH_DEFAULT
from .lower import Lowered
from .shapes import shape_depth, to_json

MAX_CODE = 0xFFFF  # bytes of code: a function's offset and a jump are 16 bits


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


def _span(ins: Ins | None) -> Span | None:
    pos = ins.pos if ins is not None else None
    return Span(pos[0], pos[1], pos[2], pos[1], pos[2] + 1) if pos else None


def _assemble(items: list, base: int, diag: Diagnostics) -> tuple[bytes, list]:
    """assemble(), an operand the VM cannot encode reported where its instruction came from."""
    try:
        return assemble(items, base)
    except AsmError as e:
        diag.error(_span(e.ins), f"the VM cannot encode this: {e} (a value of more than 255 scalars?)")
        return b"", []


def _depths(items: list, start: int, calls: dict, diag: Diagnostics) -> tuple[int, int]:
    """stack_depths(), what the verifier would refuse for its own limits reported where it came from."""
    try:
        return stack_depths(items, start, calls)
    except AsmError as e:
        diag.error(_span(e.ins), str(e))
        return 0, 0


def emit_program(low: Lowered, file: str, diag: Diagnostics, max_depth: int = MAX_DEPTH_DEFAULT) -> Bytecode | None:
    """The program's bytecode; None if it exceeds what the VM can encode (the errors in diag)."""
    low.main = _merge_slides(low.main)
    low.functions = [(_merge_slides(items), nargs, nret) for items, nargs, nret in low.functions]
    calls = {i: (nargs, nret) for i, (_, nargs, nret) in enumerate(low.functions)}
    code, lines = _assemble(low.main, 0, diag)
    main_stack, max_f = _depths(low.main, 0, calls, diag)
    entries = []
    for items, nargs, nret in low.functions:
        fcode, flines = _assemble(items, len(code), diag)
        depth, fdepth = _depths(items, nargs, calls, diag)
        entries.append(FunctionEntry(len(code), nargs, nret, depth))
        code += fcode
        lines += flines
        max_f = max(max_f, fdepth)
    if len(code) > MAX_CODE:
        where = next((pos for pc, *pos in lines if pc >= MAX_CODE), None) or next(
            (pos for _, *pos in reversed(lines)), None)
        span = Span(where[0], where[1], where[2], where[1], where[2] + 1) if where else Span(file, 1, 1, 1, 2)
        diag.error(span, f"the program is {len(code)} bytes of code; the VM takes at most {MAX_CODE} "
                   "(this is where it passes that)")
    if diag:
        return None
    code = fuse(code, tuple(e.offset for e in entries))
    files = [file] + sorted({f for _, f, _, _ in lines} - {file})
    index = {f: i for i, f in enumerate(files)}
    output = to_json(low.out_shape) if shape_depth(low.out_shape) <= MAX_OUTPUT_NESTING else None
    debug = Debug(file, tuple((pc, index[f], ln, col) for pc, f, ln, col in lines), tuple(files),
                  tuple(low.probes), tuple(low.symbols), output)
    return Bytecode(code, tuple(low.consts), low.nstate, low.nexport, low.ndomain, low.out_width,
                    main_stack, max_f, tuple(entries), max_depth if entries else 0, len(low.probes),
                    tuple(low.mirrors), tuple(low.procs), debug)
