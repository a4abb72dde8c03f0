"""protoswarm.sim: swarms of robots running one program, stepped in C over numpy arrays.

World (world.py) describes a simulated world; Swarm (swarm.py) runs a program in one, stepped
in C (engine/world.c and its files, docs/simulator.md). layouts.py places robots; cli/simulate.py
is `psc sim`; positions.py measures where the robots are.
"""

from . import layouts
from .swarm import Swarm
from .world import World

__all__ = ["Swarm", "World", "layouts"]
