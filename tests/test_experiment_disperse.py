"""psc experiment disperse --quick: (mov (disperse)) spreads packed SwarmBots into a connected
lattice whose nearest neighbours are about 0.87 ranges apart and alike, in every variant; springs
of half the range contract them until they touch."""

from __future__ import annotations

from test_experiments import run_quick


def test_disperse_quick_spreads_connected_and_uniform_and_half_the_range_contracts(tmp_path):
    rows, doc = run_quick(tmp_path, "disperse")
    final = [r for r in rows if r["final"] == "1"]
    assert {r["variant"] for r in final} == {"swarmbot", "loss", "noise", "failures"}
    assert len(final) == 3 * 4 * 2
    start = {(r["variant"], r["robots"], r["rest"], r["seed"]): float(r["nn_mean"]) for r in rows if r["t"] == "0.0"}
    for r in final:
        assert float(r["gap_min"]) >= 0.13 - 1e-6   # SwarmBots are disks: never overlapping
        nn0 = start[(r["variant"], r["robots"], r["rest"], r["seed"])]
        assert nn0 < 0.3                         # packed: 4 robots per m²
        if r["rest"] == "0.9":
            assert float(r["spread_ratio"]) > 1.4
            assert 0.8 < float(r["nn_over_range"]) < 0.92 and float(r["nn_mean"]) > 2.5 * nn0
            assert float(r["nn_cv"]) < 0.08 and float(r["nn_min"]) > 0.5
            assert r["components"] == "1"
        else:
            assert float(r["spread_ratio"]) < 0.5 and float(r["nn_mean"]) < 0.2   # contracted to contact
    assert all(int(r["alive"]) == int(r["robots"]) * 4 // 5 for r in final if r["variant"] == "failures")
    # a time series: a sample every 2 s from 0 to the end
    series = [float(r["t"]) for r in rows if r["variant"] == "swarmbot" and r["robots"] == "200" and r["seed"] == "0"]
    assert series == [2.0 * k for k in range(61)]
    assert all(c["holds"] for c in doc["claims"]) and len(doc["claims"]) == 12
