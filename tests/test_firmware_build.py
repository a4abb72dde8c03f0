"""The firmware port builds for both targets, within the size budgets of issue #5.

Budgets: the VM plus the HAL at most 16 KB of Thumb code; distance-to with 16 neighbours at
most 2 KB of RAM (static data, the robot's arena, and the stack as measured by running it).
"""

from __future__ import annotations

import shutil

import numpy as np
import pytest

from protoswarm.compiler import compile_source
from protoswarm.firmware.emulated import encode_packet
from protoswarm.native import Program
from protoswarm.psc import main as psc_main

pytestmark = pytest.mark.skipif(shutil.which("arm-none-eabi-gcc") is None, reason="no ARM cross compiler")

fw = pytest.importorskip("protoswarm.firmware")
machine = pytest.importorskip("protoswarm.firmware.machine")

DISTANCE_TO = "(paper-distance-to (= (id) 0))"  # the gradient the budgets were set for (issue 5)
TARGETS = ["swarmbot", "cortex-m0"]


def psb(src: str) -> bytes:
    return compile_source(src).to_bytes(strip=True)


@pytest.fixture(scope="module", params=TARGETS)
def distance_to(request, tmp_path_factory):
    out = tmp_path_factory.mktemp(request.param)
    return fw.build_firmware(psb(DISTANCE_TO), request.param, out, name="distance-to")


def test_images_are_written(distance_to):
    img = distance_to
    assert img.elf.read_bytes()[:4] == b"\x7fELF"
    assert img.code < img.bin.stat().st_size <= img.flash_size
    lines = img.hex.read_text().splitlines()
    assert lines and all(ln.startswith(":") for ln in lines) and lines[-1] == ":00000001FF"
    assert img.flash_used <= img.flash_size
    assert "ready" in img.boot_log


def test_code_sizes(distance_to):
    """Everything fits flash; the HAL and main loop stay small; the maths is the VM's own."""
    img = distance_to
    parts = img.code_by_part
    assert img.flash_used <= img.flash_size
    assert parts["firmware"] <= 3 * 1024, img.report()
    assert parts["maths"] > 0 and parts.get("libc", 0) <= 512, img.report()   # memcpy/memset only
    # the parts count each byte once (merged strings overlap in the map): they add up to the
    # code but for alignment fill
    assert img.code - 64 <= sum(parts.values()) <= img.code, img.report()


def test_code_budget(distance_to):
    """VM plus HAL within 16 KB of Thumb code (the VM's maths and the C runtime counted apart)."""
    img = distance_to
    assert img.code_by_part["vm"] + img.code_by_part["firmware"] <= fw.build.BUDGET_CODE, img.report()


def _run_with_neighbours(img, rounds: int = 3, n: int = 16):
    """One robot hearing n neighbours' packets each round; returns the machine."""
    m = machine.Machine(img.elf, img.target, robot_id=5)
    assert m.boot()["halt"] == 0
    p = Program(psb(DISTANCE_TO))
    for k in range(1, rounds + 1):
        for j in range(n):
            m.deliver(encode_packet(p.hash, 100 + j, k, [float(j)] * p.nexport), 0.5 + j / 100, 0.0, 0.5, 0.0)
        m.round((k - 1) * 100_000)
    return m


def test_ram_budget(distance_to):
    """distance-to with 16 neighbours: static + arena + the stack it really uses <= 2 KB."""
    img = distance_to
    m = _run_with_neighbours(img)
    st = m.stats()
    assert st["rx_accepted"] == 3 * 16 and st["round_status"] == 0
    ram = img.ram_static + img.ram_robot + m.stack_peak()
    assert ram <= fw.build.BUDGET_RAM, (img.report(), m.stack_peak())
    assert m.stack_peak() <= img.stack


def test_psc_firmware_build(tmp_path, capsys):
    src = tmp_path / "dl.proto"
    src.write_text("(dilate (elect-leader (id)) 0.8)\n")
    for target in TARGETS:
        assert psc_main(["firmware", "build", str(src), "--target", target, "-o", str(tmp_path / target)]) == 0
        out = capsys.readouterr().out
        assert "flash:" in out and "RAM:" in out
        for ext in ("elf", "bin", "hex"):
            assert (tmp_path / target / f"dl.{ext}").exists()


def test_psc_firmware_build_refuses_what_does_not_fit(tmp_path, capsys):
    src = tmp_path / "g.proto"
    src.write_text("(gradcast (elect-leader (id)) (id))\n")
    rc = psc_main(["firmware", "build", str(src), "--target", "cortex-m0", "--neighbours", "255",
                   "-o", str(tmp_path)])
    assert rc == 1
    err = capsys.readouterr().err
    assert "does not fit" in err and "RAM" in err


def test_wide_exports_do_not_fit_the_radio(tmp_path):
    wide = "(min-hood (nbr (tup " + " ".join(f"(+ (id) {i})" for i in range(30)) + ")))"
    with pytest.raises(fw.BuildError, match="does not fit"):
        fw.build_firmware(psb(wide), "swarmbot", tmp_path)


def test_bad_target(tmp_path):
    with pytest.raises(fw.BuildError, match="unknown target"):
        fw.build_firmware(psb(DISTANCE_TO), "pdp-11", tmp_path)


def test_same_vm_sources():
    """The firmware compiles vm/*.c unchanged: every VM source but the disassembler is linked."""
    from protoswarm.firmware import build as b

    vm = b._find("vm")
    assert {p.name for p in vm.glob("*.c")} - set(b.VM_SOURCES) <= {"disasm.c"}
    assert np.all([s.endswith(".c") for s in b.VM_SOURCES])
