"""psc experiment flock --quick: (mov (flock)) takes 100 SwarmBots facing every way to a
polarisation of 0.9 within seconds in every variant (emulated SwarmBots too); (mov (flock 0)),
without alignment, never gets there in a minute. The polarisation is measured from the
simulator's headings (truth.polarisation)."""

from __future__ import annotations

from test_experiments import run_quick


def test_flock_quick_polarises_with_alignment_and_not_without(tmp_path):
    rows, doc = run_quick(tmp_path, "flock")
    final = [r for r in rows if r["final"] == "1"]
    assert {(r["variant"], r["align"]) for r in final} == {
        *((v, "1") for v in ("swarmbot", "loss", "noise", "failures", "emulated")),
        *((v, "0") for v in ("swarmbot", "loss", "noise", "failures"))}
    assert len(final) == 9 * 2 and {r["backend"] for r in final if r["variant"] == "emulated"} == {"emulated"}
    for r in rows:
        if r["t"] == "0.0":
            assert float(r["polarisation"]) < 0.3            # facing every way at the start
    for r in final:
        if r["align"] == "1":
            assert float(r["first_polarised"]) <= 10 and float(r["polarisation"]) >= 0.9, r
        else:
            assert r["first_polarised"] == "inf" and float(r["best"]) < 0.7, r
            assert r["t"] == "60.0"
    assert all(int(r["alive"]) == 80 for r in final if r["variant"] == "failures")
    series = [float(r["t"]) for r in rows if r["variant"] == "swarmbot" and r["align"] == "0" and r["seed"] == "0"]
    assert series == [float(k) for k in range(61)]
    assert all(c["holds"] for c in doc["claims"]) and len(doc["claims"]) == 9
    assert doc["setting"]["radius"] == 0.065
