"""psc experiment scaling --quick (40 and 1,000 robots): in lockstep every program's output
settles on the ground truth (Dijkstra's distance and owner, the least id of each component)
within the hops of the longest shortest path; the asynchronous SwarmBot setting converges too.
Speeds and memory are reported, never asserted."""

from __future__ import annotations

from test_experiments import read

from protoswarm.compiler.psc import main as psc


def test_scaling_quick_converges_to_the_ground_truth_in_about_the_hops(tmp_path):
    assert psc(["experiment", "scaling", "--quick", "--out", str(tmp_path), "--workers", "2"]) == 0
    rows, doc = read(tmp_path, "scaling")
    for kind in ("csv", "json", "png", "rrd"):
        assert (tmp_path / "scaling" / f"scaling.{kind}").stat().st_size > 100
    assert {(r["robots"], r["program"], r["mode"]) for r in rows} == {
        (n, p, m) for n in ("40", "1000") for p in ("distance", "gradcast", "leader", "leader-60s")
        for m in ("sync", "async")}
    for r in rows:
        assert r["converged"] == "1", r
        assert float(r["robot_rounds_per_s"]) > 0 and float(r["bytes_per_robot"]) > 0
        if r["program"].startswith("leader"):
            assert r["leaders"] == r["sources_truth"]   # one leader per component
    for r in (r for r in rows if r["mode"] == "sync"):
        rounds, ecc, path, diameter = (int(float(r[k])) for k in ("rounds", "hop_ecc", "path_hops", "hop_diameter"))
        assert r["right_end"] == "1.0" and r["wrong_end"] == "0"   # every output equals the ground truth
        assert rounds <= path + 1 <= diameter + 3                  # about the hops
        if not r["program"].startswith("leader"):
            assert ecc <= rounds                                     # a value travels a hop a round
    for r in (r for r in rows if r["mode"] == "async"):
        assert float(r["right_after"]) >= 0.99 and float(r["right_end"]) >= 0.99
    assert all(c["holds"] for c in doc["claims"]) and len(doc["claims"]) == 16
