"""docs/notebooks/quickstart.ipynb, executed cell by cell in a real Jupyter kernel (nbclient), so
the notebook a user opens cannot rot: every cell runs without an error, the numbers it prints say
what its text says, its figures are drawn and the rerun viewer is shown."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")

NOTEBOOK = Path(__file__).resolve().parent.parent / "docs" / "notebooks" / "quickstart.ipynb"


@pytest.fixture(scope="module")
def executed(tmp_path_factory):
    nb = nbformat.read(NOTEBOOK, as_version=4)
    assert all(not c.get("outputs") for c in nb.cells if c.cell_type == "code"), "commit the notebook without outputs"
    nbclient.NotebookClient(nb, timeout=900, kernel_name="python3",
                            resources={"metadata": {"path": str(tmp_path_factory.mktemp("nb"))}}).execute()
    return [c for c in nb.cells if c.cell_type == "code"]


def text(cells) -> str:
    return "".join(o.get("text", "") for c in cells for o in c.outputs if o.output_type == "stream")


def test_every_cell_runs(executed):
    assert not [o for c in executed for o in c.outputs if o.output_type == "error"]


def test_the_gradient_reaches_every_robot_near_the_straight_line(executed):
    m = re.search(r"(\d+) of (\d+) robots reached; estimate / straight line: median ([\d.]+)", text(executed))
    assert m and m[1] == m[2] == "400"
    assert 1.0 <= float(m[3]) < 1.15   # the graph distance: never below the straight line, close to it


def test_dispersal_spreads_the_robots(executed):
    m = re.search(r"spread ([\d.]+) m -> ([\d.]+) m; nearest neighbour ([\d.]+) m -> ([\d.]+) m", text(executed))
    assert m and float(m[2]) > 1.5 * float(m[1]) and float(m[4]) > 1.5 * float(m[3])


def test_figures_and_the_rerun_viewer_are_shown(executed):
    kinds = [set(o.get("data", {})) for c in executed for o in c.outputs if o.output_type == "display_data"]
    assert sum("image/png" in k for k in kinds) == 2
    last = executed[-1].outputs
    assert any("application/vnd.jupyter.widget-view+json" in o.get("data", {}) for o in last)


def test_a_notebook_recorder_sends_to_its_viewer_only():
    import protoswarm
    from protoswarm.sim.recording import Recorder, RecordingError

    swarm = protoswarm.Swarm(protoswarm.compile("(id)"), protoswarm.World(robots=5), seed=1)
    with pytest.raises(RecordingError, match="notebook viewer only"):
        Recorder(swarm, path="x.rrd", notebook=True)
    rec = Recorder(swarm, notebook=True)
    swarm.run(3, every=1, callback=rec.record)
    rec.close(swarm)
    assert rec.rounds == [1, 2, 3] and rec.path is None and rec.viewer is not None
