"""protoswarm.hal: the hardware abstraction layer's header (hal.h), shipped as data.

The simulator's implementation is sim/engine/sim_hal.c; the SwarmBot's lives in firmware_port/.
"""

import pathlib

SOURCE_DIR = pathlib.Path(__file__).parent
