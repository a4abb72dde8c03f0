"""psc experiment scaling --quick (40 and 1,000 robots): in lockstep every program's output
settles on the ground truth (Dijkstra's distance and owner, the least id of each component)
within the hops of the longest shortest path; the asynchronous SwarmBot setting converges too,
and so it does with 10% loss and with 5 cm noise. With failures (20% of the robots, once
converged) every run settles again on the survivors' ground truth within the bound the
experiment derives: the hops of the survivors' shortest paths plus the rise of the distances
over the shortest edge (distance-to, gradcast); for elect-leader, which heals, the failure's news
down the old leader's tree plus the new leader's hops plus the radio's timeout and its patience,
far inside its news cap (5 s, 60 s: 50, 600 rounds). Asynchronously the leader converges with
every true leader leading and 99% of the robots right: the false leaders (followers that think
themselves leader for a round or a few) are counted, and must stay rare. Speeds and memory are
reported, never asserted."""

from __future__ import annotations

from test_experiments import num, read

from protoswarm.psc import main as psc
from protoswarm.sim.experiments import scaling

PROGRAMS = ("distance", "gradcast", "leader", "leader-60s")


def test_scaling_quick_converges_to_the_ground_truth_in_about_the_hops(tmp_path):
    assert psc(["experiment", "scaling", "--quick", "--out", str(tmp_path), "--workers", "2"]) == 0
    rows, doc = read(tmp_path, "scaling")
    for kind in ("csv", "json", "png", "rrd"):
        assert (tmp_path / "scaling" / f"scaling.{kind}").stat().st_size > 100
    # the radio variants asynchronously only (a lockstep radio is perfect); failures in both modes
    grid = {(n, p, m) for n in ("40", "1000") for p in PROGRAMS for m in ("sync", "async")}
    want = {(*point, v) for point in grid for v in ("swarmbot", "failures")}
    want |= {(*point, v) for point in grid if point[2] == "async" for v in ("loss", "noise")}
    assert {(r["robots"], r["program"], r["mode"], r["variant"]) for r in rows} == want
    assert len(rows) == 2 * len(want)   # two seeds
    for r in rows:
        assert r["converged"] == "1", r   # failures: both before and after them
        assert num(r, "bytes_per_robot") > 0
        assert (r["variant"] == "swarmbot") == (r["robot_rounds_per_s"] != "")   # timed in swarmbot only
        if r["variant"] == "swarmbot":
            assert num(r, "robot_rounds_per_s") > 0
        if r["program"].startswith("leader"):
            assert r["leaders_true"] == r["sources_truth"]   # every component's least id leads
            if r["mode"] == "sync":
                assert r["leaders"] == r["sources_truth"]    # and no other robot
            else:   # false leaders: a few at a time, in few of the watched rounds (measured: 24% at 5 cm)
                assert int(num(r, "false_watched")) > 0 and int(num(r, "false_max")) <= 10, r
                assert num(r, "false_rate") <= 1e-3, r
    for r in (r for r in rows if r["mode"] == "sync"):
        rounds, ecc, path, diameter = (int(num(r, k)) for k in ("rounds", "hop_ecc", "path_hops", "hop_diameter"))
        before = "_before" if r["variant"] == "failures" else ""
        assert r[f"right_end{before}"] == "1.0" and r[f"wrong_end{before}"] == "0"   # every output the truth
        assert rounds <= path + 1 <= diameter + 3                  # about the hops
        if not r["program"].startswith("leader"):
            assert ecc <= rounds                                     # a value travels a hop a round
    for r in (r for r in rows if r["mode"] == "async"):
        assert num(r, "right_after") >= 0.99
        if r["variant"] != "failures":
            assert num(r, "right_end") >= 0.99
    # failures: once converged, the same as without them up to the failure (the same seed)
    base = {(r["robots"], r["program"], r["mode"], r["seed"]): r for r in rows if r["variant"] == "swarmbot"}
    failed = [r for r in rows if r["variant"] == "failures"]
    for r in failed:
        b = base[(r["robots"], r["program"], r["mode"], r["seed"])]
        assert r["converged_before"] == "1" and r["rounds"] == b["rounds"]
        assert int(num(r, "fail_round")) == int(num(r, "path_hops")) + 1 + 2 * scaling.QUIET
        assert int(num(r, "alive_after")) == round(0.8 * int(r["robots"]))
        after, low, bound = (num(r, k) for k in ("rounds_after_failure", "bound_low", "bound_after"))
        assert r["converged_after"] == "1" and low <= after <= bound, r
        if r["mode"] == "sync":   # the survivors' truth exactly: Dijkstra, its owner, the least ids
            assert r["right_end"] == "1.0" and r["wrong_end"] == "0", r
        else:
            assert num(r, "right_after_failure") >= 0.99 and num(r, "right_end") >= 0.99, r
        if r["program"].startswith("leader"):
            # the leader fails: every survivor re-elects, every survivors' component's least id
            # leads (lockstep: and no one else), long before the news cap (50 rounds at 5 s)
            assert int(r["reelect"]) > 0 and r["leaders_true_after"] == r["sources_truth_after"], r
            if r["mode"] == "sync":
                assert r["leaders_after"] == r["sources_truth_after"], r
            radio = 1 if r["mode"] == "sync" else 3
            assert bound == radio + int(r["tree_hops"]) + scaling.PATIENCE + int(r["hop_ecc_after"]) + 1 + (
                r["mode"] == "async"), r
            assert after < 50, r
        else:
            assert r["live_sources"] == ("1" if r["program"] == "distance" else r["sources_truth_after"])
            assert num(r, "edge_min") >= 0.13 - 1e-6   # robots are 13 cm disks, no two overlapping
    claims = doc["claims"]
    assert all(c["holds"] for c in claims), [c for c in claims if not c["holds"]]
    assert len(claims) == len(want) and {c["variant"] for c in claims} == {
        f"{v} {m} {p} n={n}" for n, p, m, v in want}
