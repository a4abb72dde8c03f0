"""The C VM as Python sees it: loading (verifying) programs, statuses, host-owned memory.

Everything crosses through protoswarm._native (cffi, API mode, built from the real headers by
bindings/ffi_build.py). A program that the VM refuses raises LoadError with the VM's own
status name, byte offset and message; bad bytes never reach a round.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ._native import ffi, lib
from .compiler.bytecode import BytecodeError, Debug
from .compiler.opcodes import table

ALIGN = int(lib.PS_ALIGN)
DEFAULT_BUDGET = int(lib.PS_DEFAULT_BUDGET)


def status_name(status: int) -> str:
    """The VM's name for a ps_status, e.g. 'PS_ERR_BUDGET'."""
    if not 0 <= status < lib.PS_STATUS_COUNT:
        return f"PS_STATUS_{status}"
    return ffi.string(lib.ps_status_name(status)).decode()


def status_word(status: int) -> str:
    """The VM's name for a ps_status in lower case without its prefix: 'ok', 'budget', 'depth'
    (what psc sim's JSON says of each robot's round)."""
    return status_name(status).removeprefix("PS_ERR_").removeprefix("PS_").lower()


class LoadError(BytecodeError):
    """The VM refused a program: `status_name` (e.g. PS_ERR_JUMP), `offset`, `message`."""

    def __init__(self, status: int, offset: int, message: str) -> None:
        self.status = status
        self.status_name = status_name(status)
        self.offset = offset
        self.message = message
        super().__init__(f"{self.status_name} at byte {offset}: {message}")


def aligned_zeros(nbytes: int, align: int = ALIGN) -> np.ndarray:
    """nbytes zeroed bytes whose address is a multiple of align (the view keeps its base alive)."""
    raw = np.zeros(nbytes + align, dtype=np.uint8)
    start = (-raw.ctypes.data) % align
    return raw[start:start + nbytes]


def ptr(ctype: str, arr: np.ndarray) -> Any:
    """A C pointer into a contiguous numpy array (the caller keeps the array alive)."""
    if not arr.flags.c_contiguous:
        raise ValueError("arrays handed to C must be contiguous")
    return ffi.cast(ctype, arr.ctypes.data)


def program_bytes(program: Any) -> bytes:
    """The .psb bytes of bytes-like input or of anything with .to_bytes() (a compiled program)."""
    if hasattr(program, "to_bytes") and not isinstance(program, (bytes, bytearray)):
        program = program.to_bytes()
    if not isinstance(program, (bytes, bytearray, memoryview)):
        raise TypeError(f"expected .psb bytes or a compiled program, got {type(program).__name__}")
    return bytes(program)


class Program:
    """A program the VM has loaded and verified. Its bytes live as long as this object."""

    def __init__(self, program: Any) -> None:
        data = program_bytes(program)
        if len(data) >= 1 << 32:
            raise BytecodeError("a program must be shorter than 4 GiB")
        self.data = data
        self._buf = ffi.new("uint8_t[]", max(len(data), 1))
        ffi.memmove(self._buf, data, len(data))
        self.c = ffi.new("ps_program *")
        err = ffi.new("ps_error *")
        st = lib.ps_program_load(self.c, self._buf, len(data), err)
        if st != lib.PS_OK:
            msg = ffi.string(err.message).decode(errors="replace") if err.message != ffi.NULL else ""
            raise LoadError(int(st), int(err.offset), msg)
        self.debug = self._read_debug()

    def _read_debug(self) -> Debug | None:
        if self.c.debug == ffi.NULL:
            return None
        try:
            return Debug.from_bytes(bytes(ffi.buffer(self.c.debug, self.c.debug_len)))
        except BytecodeError:
            return None  # the VM ignores the debug section; so do we when it is unreadable

    def __getattr__(self, name: str) -> int:
        # header fields of the loaded program: nstate, nexport, out_width, nprobe, hash, ...
        if name in ("code_len", "nconst", "nfunc", "hash", "nstate", "nexport", "ndomain", "out_width",
                    "max_stack", "max_fstack", "max_depth", "nprobe", "flags"):
            return int(getattr(self.c, name))
        raise AttributeError(name)

    @property
    def code(self) -> bytes:
        return bytes(ffi.buffer(self.c.code, self.c.code_len))

    def vm_size(self) -> int:
        return int(lib.ps_vm_size(self.c))

    def scratch_size(self, nbr_capacity: int) -> int:
        return int(lib.ps_scratch_size(self.c, nbr_capacity))

    def probe_widths(self) -> list[int]:
        """How many values each probe id shows: the widest PROBE instruction naming it."""
        widths = [0] * self.nprobe
        t = table()
        code, pc = self.code, 0
        while pc < len(code):  # verified code is a run of whole instructions, fused ones by their parts
            op = t.first(code[pc])
            if op.name == "PROBE" and code[pc + 1] < self.nprobe:
                widths[code[pc + 1]] = max(widths[code[pc + 1]], code[pc + 2])
            pc += op.size
        return widths

    def probe_names(self) -> list[str]:
        names = list(self.debug.probes) if self.debug else []
        return [names[i] if i < len(names) else f"probe{i}" for i in range(self.nprobe)]
