"""protoswarm.vm: the C sources of the Protoswarm VM and its opcode table, shipped as data.

Tools and tests find vm/opcodes.def, the headers and the .c files here, in a source checkout
and in an installed package alike. The compiled VM itself is protoswarm._native.
"""

import pathlib

SOURCE_DIR = pathlib.Path(__file__).parent
