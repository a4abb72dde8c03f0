"""protoswarm.firmware: the SwarmBot firmware port (firmware_port/ in the checkout).

build.py cross-compiles the VM, the SwarmBot HAL and a linked-in program into ELF, binary and
Intel HEX images per target; machine.py runs such an image under unicorn with the register map
backed by a model (the emulated HAL). README.md documents the register and memory maps.
"""

from .build import TARGETS, BuildError, FirmwareImage
from .build import build as build_firmware

__all__ = ["TARGETS", "BuildError", "FirmwareImage", "build_firmware"]
