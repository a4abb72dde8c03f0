"""Write the generated part of the fuzzers' seed corpus (tests/fuzz/corpus/): run it again
after a change to the bytecode format (tests/test_fuzz.py says when the seeds no longer load).

    python tests/fuzz/seeds.py

  corpus/psb/     examples/*.proto compiled by psc, with their debug section and --strip'ed;
                  tests/golden/*.proto (which use every opcode) --strip'ed
  corpus/packet/  valid radio packets in c/packet.c's input form: export count, flags, packet
  corpus/radio/   receive rings in c/fw_radio.c's input form: a few ticks of packets

The other folders (source/, scenario/, layout/) are written by hand; the runner adds the
examples and tests/golden/ to them (run.py, SEEDS).
"""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
CORPUS = Path(__file__).resolve().parent / "corpus"

# c/packet.c's and c/fw_radio.c's program hashes
PACKET_HASH = 0x5EEDC0DE
RADIO_HASH = 0xC0FFEE11


def psb() -> dict[str, bytes]:
    from protoswarm.compiler import CompileErrors, compile_file

    out = {}
    for src in sorted((ROOT / "examples").glob("*.proto")):
        compiled = compile_file(src)
        out[f"{src.stem}.psb"] = compiled.to_bytes()
        out[f"{src.stem}.stripped.psb"] = compiled.to_bytes(strip=True)
    for src in sorted((ROOT / "tests" / "golden").glob("*.proto")):
        try:
            compiled = compile_file(src)
        except CompileErrors:
            continue  # a golden program that checks an error message
        out[f"golden-{src.stem}.stripped.psb"] = compiled.to_bytes(strip=True)
    return out


def _packet(prog_hash: int, sender: int, seq: int, exports: list[float]) -> bytes:
    from protoswarm.firmware.emulated import encode_packet

    return encode_packet(prog_hash, sender, seq, exports)


def packets() -> dict[str, bytes]:
    out = {}
    for n in (0, 1, 3, 22):
        exports = [0.5 * k - 1.0 for k in range(n)]
        out[f"valid-{n}"] = bytes([n, 0]) + _packet(PACKET_HASH, 7 + n, 300 + n, exports)
    out["nan-inf"] = bytes([3, 0]) + _packet(PACKET_HASH, 0xFFFFFFFF, 0xFFFF,
                                              [float("nan"), float("inf"), -0.0])
    return out


def _entry(packet: bytes, flags: int = 0) -> bytes:
    return bytes([len(packet), flags]) + packet


def rings() -> dict[str, bytes]:
    out = {}
    for n, cap in ((1, 3), (4, 2)):
        ticks = b""
        for tick in range(3):
            entries = [_packet(RADIO_HASH, s, tick, [float(s + k) for k in range(n)]) for s in (5, 2, 9, 2, 0)]
            ticks += bytes([len(entries)]) + b"".join(_entry(e) for e in entries)
        # robot 0 hears itself, a foreign packet, a corrupt one, one too long
        own = _packet(RADIO_HASH, 0, 1, [1.0] * n)
        foreign = _packet(RADIO_HASH ^ 1, 3, 1, [1.0] * n)
        corrupt = bytearray(_packet(RADIO_HASH, 4, 1, [1.0] * n))
        corrupt[-1] ^= 1
        ticks += bytes([4]) + _entry(own) + _entry(foreign) + _entry(bytes(corrupt)) + bytes([200, 0]) + bytes(200)
        out[f"ring-{n}-cap{cap}"] = bytes([n, 0, cap - 1]) + ticks
    return out


def main() -> int:
    for folder, files in (("psb", psb()), ("packet", packets()), ("radio", rings())):
        d = CORPUS / folder
        d.mkdir(parents=True, exist_ok=True)
        for old in d.iterdir():
            old.unlink()
        for name, data in files.items():
            (d / name).write_bytes(data)
        print(f"{d.relative_to(ROOT)}: {len(files)} files, {sum(map(len, files.values()))} bytes")
    return 0


if __name__ == "__main__":
    sys.exit(main())
