"""psc experiment fig3 in --quick form: cluster-to's arrows point towards the lit disk, contour-field's
pull in from outside the 0.5 m contour and run along it near it, and robots that follow it with
mov gather about the contour and circle it."""

from __future__ import annotations

import pytest
from test_experiments import num, run_quick

from protoswarm.sim.experiments import fig3
from protoswarm.sim.experiments.runner import Run


def test_fig3_quick_fields_point_at_and_around_the_light(tmp_path):
    rows, doc = run_quick(tmp_path, "fig3")
    assert {r["variant"] for r in rows} == {"swarmbot", "loss", "noise", "failures"}
    assert len(rows) == 3 * doc["runs"] == 24 and {r["robots"] for r in rows} == {"500"}
    for r in rows:
        failures = r["variant"] == "failures"
        assert num(r, "alive") == (400 if failures else 500) and num(r, "measured") > 250
        if r["field"] == "cluster-to":
            assert num(r, "towards") >= (0.95 if failures else 0.97) and num(r, "cos_mean") > 0.8
            assert num(r, "zero") == 0
        elif r["field"] == "contour-field":
            assert num(r, "in_outside") >= 0.9 and num(r, "radial_outside") < -0.5
            assert num(r, "radial_inside") > 0  # pushes out, on the whole (a small part: section notes)
            assert num(r, "tangent_near") > 0.85 and num(r, "anticlockwise_near") >= 0.9
            assert num(r, "zero_unlit") == 0 and num(r, "near") > 0
        else:  # moving: from ~2.8 m off the contour to about it, circling anticlockwise
            assert abs(num(r, "edge_median") - fig3.LEVEL) < 0.15
            assert num(r, "off_mean") < 0.2 * num(r, "start_off") and num(r, "off_mean") > num(r, "packing_off")
            assert num(r, "anticlockwise") >= 0.95 and num(r, "turn_rate") > 0.02
    assert doc["claims"] and all(c["holds"] for c in doc["claims"])


@pytest.mark.parametrize(("field", "program"), [
    ("cluster-to", "(* -1 (cluster-to (is-light)))"),                 # away from the light
    ("cluster-to", "(tup (2nd (cluster-to (is-light))) (1st (cluster-to (is-light))))"),  # mirrored
    ("contour-field", "(contour-field (distance-to (is-light)) 3.0)"),  # another contour
    ("contour-field", "(* -1 (contour-field (distance-to (is-light)) 0.5))"),
])
def test_fig3_catches_a_wrong_field(monkeypatch, field, program):
    monkeypatch.setattr(fig3, "FIELDS", {field: program})
    (row,) = fig3.run(Run("fig3", "swarmbot", 0, True, dict(fig3.PARAMS)))
    if field == "cluster-to":
        assert row["towards"] < 0.8
    else:
        assert row["in_outside"] < 0.8 or row["anticlockwise_near"] < 0.5
