"""psc experiment gradcast --quick: every reachable robot holds its nearest source's id (all of
them in lockstep, those whose nearest source wins clearly in the SwarmBot setting), where the
paper's literal code puts some on a farther source. The ground truth it measures against
(sim/experiments/truth.py) is tests/test_experiment_truth.py's."""

from __future__ import annotations

from test_experiments import run_quick


def test_gradcast_quick_holds_the_nearest_sources_id(tmp_path):
    rows, doc = run_quick(tmp_path, "gradcast")
    assert {(r["variant"], r["mode"]) for r in rows} == {("swarmbot", "sync"), ("swarmbot", "async"),
                                                       ("loss", "async"), ("noise", "async"), ("failures", "async")}
    assert len(rows) == 2 * 5 and all(r["robots"] == "1000" for r in rows)
    for r in rows:
        reach, clear = int(r["reachable"]), int(r["clear"])
        assert reach > 900 * int(r["alive"]) / 1000 and clear > 0.8 * reach
        assert r["wrong_clear"] == "0"      # every robot whose nearest source wins clearly holds its id
        assert float(r["right"]) > 0.98     # and the near-ties mostly too
    for r in (r for r in rows if r["mode"] == "sync"):
        assert r["wrong"] == "0" and r["near_ties"] == "0" and float(r["right"]) == 1.0
        assert int(r["paper_wrong"]) > 0    # the paper's literal code puts some on a farther source
    for r in (r for r in rows if r["mode"] == "async"):
        assert int(r["wrong_clear_any"]) <= 2   # in each of the last seconds too: a flip is rare
    assert sum(int(r["paper_wrong_clear"]) for r in rows if r["variant"] == "swarmbot" and r["mode"] == "async") > 0
    failed = [r for r in rows if r["variant"] == "failures"]
    assert all(int(r["alive"]) == 800 and int(r["reachable"]) <= 800 for r in failed)
    assert all(c["holds"] for c in doc["claims"]) and len(doc["claims"]) == 5
