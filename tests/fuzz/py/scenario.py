"""Harness: the scenario loader (sim/scenario.py): the bytes as a scenario file, load(), then
layout_of() for its positions, as `psc sim --scenario` does before it builds the swarm.
Expected: a Scenario, or a PscError (ScenarioError, LayoutError, FieldError) naming the file.

The scenario's folder holds a positions file and a waypoints file, so that "layout": "pos.csv"
and a drive's "file": "way.csv" reach the files they name."""

from __future__ import annotations

import tempfile
from pathlib import Path

from protoswarm.sim import scenario

HERE = Path(tempfile.mkdtemp(prefix="fuzz-scenario-"))
(HERE / "pos.csv").write_text("x,y\n0,0\n1,0\n0,1\n")
(HERE / "way.csv").write_text("t,x,y\n0,0,0\n1,1,1\n")
FILE = HERE / "scen.json"


def one_input(data: bytes) -> None:
    FILE.write_bytes(data)
    sc = scenario.load(FILE)
    scenario.layout_of(sc.fields)
