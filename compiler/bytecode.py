"""The .psb container (docs/bytecode.md): writing, reading, stripping. No instruction knowledge here."""

from __future__ import annotations

import json
import struct
from dataclasses import dataclass, field, replace
from typing import NamedTuple

MAGIC = b"PS"
FORMAT_VERSION = 4
FLAG_DEBUG = 0x01
FLAG_PROCS = 0x02  # the header has nproc and the body a process table (programs with a spawn)
HEADER_FIELDS = ("code_len", "nconst", "nstate", "nexport", "ndomain", "out_width", "max_stack",
                 "max_fstack", "nfunc", "max_depth", "nprobe", "nmirror", "nproc")
VARINT_MAX = 1 << 21  # at most 3 LEB128 bytes
MAX_OUTPUT_NESTING = 64  # an output shape nesting deeper is left out of the debug section


class BytecodeError(Exception):
    """A .psb file that cannot be read: truncated, not bytecode, or corrupt."""


def fnv1a(data: bytes) -> int:
    h = 0x811C9DC5
    for b in data:
        h = ((h ^ b) * 0x01000193) & 0xFFFFFFFF
    return h


def varint(n: int) -> bytes:
    if not 0 <= n < VARINT_MAX:
        raise ValueError(f"header value {n} out of range")
    out = bytearray()
    while True:
        byte = n & 0x7F
        n >>= 7
        if n:
            out.append(byte | 0x80)
        else:
            out.append(byte)
            return bytes(out)


@dataclass(frozen=True)
class FunctionEntry:
    offset: int
    nargs: int
    nret: int
    max_stack: int


class ProcEntry(NamedTuple):
    """One spawn form's table of process instances (docs/bytecode.md "Processes"): how many, the
    first instance's export block and state slots, and the stride of each; its flags per instance."""

    capacity: int
    export: int
    export_stride: int
    nflag: int
    state: int
    state_stride: int


@dataclass(frozen=True)
class Debug:
    """What tools need to speak of a program in source terms; never read by the VM."""

    file: str = ""  # the program's source file
    lines: tuple[tuple[int, int, int, int], ...] = ()  # (pc, file index, line, col)
    files: tuple[str, ...] = ()  # the files `lines` index: the program's, the library's
    probes: tuple[str, ...] = ()
    symbols: tuple[str, ...] = ()
    output: object = "num"  # the output shape, as shapes.to_json gives it; None: not told (too deep)

    def to_bytes(self) -> bytes:
        d = {"file": self.file, "files": list(self.files), "lines": [list(t) for t in self.lines],
             "probes": list(self.probes), "symbols": list(self.symbols)}
        if self.output is not None:
            d["output"] = self.output
        return json.dumps(d, separators=(",", ":")).encode()

    @staticmethod
    def from_bytes(data: bytes) -> Debug:
        """The section as to_bytes writes it; anything else is a BytecodeError saying what is wrong
        (the VM ignores this section, so a tool that can do without it may catch that)."""
        try:
            d = json.loads(data.decode("utf-8"))
        except RecursionError:
            raise BytecodeError("unreadable debug section: its JSON nests too deep") from None
        except (ValueError, UnicodeDecodeError) as e:  # a JSONDecodeError is a ValueError
            raise BytecodeError(f"unreadable debug section: {e}") from None
        if not isinstance(d, dict):
            raise BytecodeError("unreadable debug section: not a JSON object")
        files = _strings(d, "files")
        lines = d.get("lines", [])
        if not (isinstance(lines, list) and all(isinstance(t, list) and len(t) == 4 and all(_small(x) for x in t)
                                                and t[1] < max(len(files), 1) for t in lines)):
            raise BytecodeError("unreadable debug section: 'lines' must be [pc, file index, line, column] "
                                "entries of small non-negative integers")
        file = d.get("file", "")
        if not isinstance(file, str):
            raise BytecodeError("unreadable debug section: 'file' must be a string")
        return Debug(file, tuple(tuple(t) for t in lines), files, _strings(d, "probes"), _strings(d, "symbols"),
                     _output(d.get("output")))


def _small(x: object) -> bool:
    return type(x) is int and 0 <= x < 1 << 32


def _strings(d: dict, key: str) -> tuple[str, ...]:
    v = d.get(key, [])
    if not (isinstance(v, list) and all(isinstance(x, str) for x in v)):
        raise BytecodeError(f"unreadable debug section: '{key}' must be a list of strings")
    return tuple(v)


def _output(shape: object) -> object:
    """A shape as shapes.to_json writes it ("num", "sym", lists of shapes), checked without
    recursion and at most MAX_OUTPUT_NESTING deep; None (absent) stays None."""
    todo = [(shape, 0)] if shape is not None else []
    while todo:
        s, depth = todo.pop()
        if isinstance(s, list) and depth < MAX_OUTPUT_NESTING:
            todo.extend((x, depth + 1) for x in s)
        elif s not in ("num", "sym"):
            raise BytecodeError("unreadable debug section: 'output' must be \"num\", \"sym\" or a list of "
                                f"those, nested at most {MAX_OUTPUT_NESTING} deep")
    return shape


@dataclass(frozen=True)
class Bytecode:
    code: bytes
    consts: tuple[float, ...] = ()
    nstate: int = 0
    nexport: int = 0
    ndomain: int = 0
    out_width: int = 1
    max_stack: int = 0
    max_fstack: int = 0
    functions: tuple[FunctionEntry, ...] = ()
    max_depth: int = 0
    nprobe: int = 0
    mirrors: tuple[tuple[int, int], ...] = ()  # (export slot, state slot): sent as the state ends the round
    procs: tuple[ProcEntry, ...] = ()  # the spawn forms' instance tables
    debug: Debug | None = field(default=None, compare=False)
    hash: int = 0  # filled in by to_bytes/from_bytes

    def header_values(self) -> dict[str, int]:
        return {"code_len": len(self.code), "nconst": len(self.consts), "nstate": self.nstate,
                "nexport": self.nexport, "ndomain": self.ndomain, "out_width": self.out_width,
                "max_stack": self.max_stack, "max_fstack": self.max_fstack,
                "nfunc": len(self.functions), "max_depth": self.max_depth, "nprobe": self.nprobe,
                "nmirror": len(self.mirrors), "nproc": len(self.procs)}

    def body(self) -> bytes:
        out = bytearray()
        for name in HEADER_FIELDS if self.procs else HEADER_FIELDS[:-1]:  # nproc only with a process table
            out += varint(self.header_values()[name])
        out += self.code
        for c in self.consts:
            out += struct.pack("<f", c)
        for f in self.functions:
            out += struct.pack("<4H", f.offset, f.nargs, f.nret, f.max_stack)
        for e, s in self.mirrors:
            out += bytes([e, s])
        for p in self.procs:
            out += bytes(p)
        return bytes(out)

    def to_bytes(self) -> bytes:
        body = self.body()
        flags = (FLAG_DEBUG if self.debug is not None else 0) | (FLAG_PROCS if self.procs else 0)
        out = MAGIC + bytes([FORMAT_VERSION, flags]) + struct.pack("<I", fnv1a(body)) + body
        if self.debug is not None:
            out += self.debug.to_bytes()
        return out

    def program_hash(self) -> int:
        return fnv1a(self.body())

    def stripped(self) -> Bytecode:
        return replace(self, debug=None)

    @staticmethod
    def from_bytes(data: bytes) -> Bytecode:
        if len(data) < 8:
            raise BytecodeError(f"truncated: {len(data)} bytes is shorter than the 8-byte header")
        if data[:2] != MAGIC:
            raise BytecodeError("not Protoswarm bytecode (bad magic)")
        if data[2] != FORMAT_VERSION:
            raise BytecodeError(f"format version {data[2]}, this tool reads version {FORMAT_VERSION}")
        flags = data[3]
        (hash_,) = struct.unpack_from("<I", data, 4)
        pos = 8
        vals: dict[str, int] = {"nproc": 0}
        for name in HEADER_FIELDS if flags & FLAG_PROCS else HEADER_FIELDS[:-1]:
            n, shift = 0, 0
            while True:
                if pos >= len(data):
                    raise BytecodeError("truncated in the header")
                b = data[pos]
                pos += 1
                n |= (b & 0x7F) << shift
                shift += 7
                if not b & 0x80:
                    break
                if shift >= 21:
                    raise BytecodeError(f"header field {name} is too long")
            vals[name] = n
        end = pos + vals["code_len"] + 4 * vals["nconst"] + 8 * vals["nfunc"] + 2 * vals["nmirror"] + \
            6 * vals["nproc"]
        if end > len(data):
            raise BytecodeError(f"truncated: the header promises {end} bytes, the file has {len(data)}")
        if fnv1a(data[8:end]) != hash_:
            raise BytecodeError("corrupt: the body does not match the program hash")
        code = bytes(data[pos:pos + vals["code_len"]])
        pos += vals["code_len"]
        consts = struct.unpack_from(f"<{vals['nconst']}f", data, pos)
        pos += 4 * vals["nconst"]
        funcs = tuple(FunctionEntry(*struct.unpack_from("<4H", data, pos + 8 * i)) for i in range(vals["nfunc"]))
        pos += 8 * vals["nfunc"]
        mirrors = tuple((data[pos + 2 * i], data[pos + 2 * i + 1]) for i in range(vals["nmirror"]))
        pos += 2 * vals["nmirror"]
        procs = tuple(ProcEntry(*data[pos + 6 * i:pos + 6 * i + 6]) for i in range(vals["nproc"]))
        debug = None
        if flags & FLAG_DEBUG:
            debug = Debug.from_bytes(bytes(data[end:]))
        elif end != len(data):
            raise BytecodeError(f"{len(data) - end} stray bytes after the body")
        return Bytecode(code, tuple(consts), vals["nstate"], vals["nexport"], vals["ndomain"],
                        vals["out_width"], vals["max_stack"], vals["max_fstack"], funcs,
                        vals["max_depth"], vals["nprobe"], mirrors, procs, debug, hash_)
