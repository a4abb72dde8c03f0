"""protoswarm.sim: swarms of robots running one program, stepped in C over numpy arrays.

Swarm (swarm.py) is the synchronous runner: every robot one round per step, round k seeing
round k-1's exports. layouts.py places robots; cli.py is `psc sim`.
"""

from . import layouts
from .swarm import Swarm
from .world import World

__all__ = ["Swarm", "World", "layouts"]
