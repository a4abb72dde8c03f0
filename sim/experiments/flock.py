"""Flocking by nbr-heading: the SwarmBots "determine the position and orientation of their
neighbors", and with the orientations a swarm can align. 100 SwarmBots facing every way, packed
at random in a 3 m square with no walls, run (mov (flock)) (examples/flock.proto: alignment
towards the neighbours' mean heading by nbr-heading, cohesion, separation) and turn towards
their velocity goals as a differential drive does (World.turn_rate, setting.TURN_RATE); beside
it, (mov (flock 0)), the same without the alignment term, only cohesion and separation.
Measured: the polarisation (the length of the mean unit heading of the live robots,
truth.polarisation, from the simulator's headings) every second. The figure: polarisation over
time, and the headings at the start and the end of one run.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from ..world import World
from . import plots, setting
from .runner import Run
from .truth import polarisation

TITLE = "Flocking: alignment by nbr-heading brings random headings to one"
CLAIM = ("SwarmBots determine the position and orientation of their neighbors: with the orientations "
         "(nbr-heading), alignment takes 100 robots facing every way to a polarisation of at least "
         "0.9 within 60 s; without it they do not get there")
VARIANTS = ("swarmbot", "loss", "noise", "failures", "emulated")
SEEDS, QUICK_SEEDS = 10, 2
# align: the weight of alignment, (flock align) (1 the library's, 0 none); side: the square (m)
# the robots start in; every: seconds between samples
PARAMS: dict[str, Any] = {"robots": 100, "align": 1, "side": 3.0, "seconds": 60.0, "every": 1.0,
                          "fail_at": 20.0, "turn_rate": setting.TURN_RATE}
POLARISED = 0.9


def points(quick: bool) -> list[dict[str, Any]]:
    # quick: alignment's runs (the emulated ones take 1.5 s a simulated second) end at 20 s, long
    # after they polarise; those without it, cheap, still run the whole minute
    return [{"align": 1, "seconds": 20.0} if quick else {"align": 1}, {"align": 0}]


def applies(params: dict[str, Any], variant: str) -> bool:
    return variant != "emulated" or params["align"] == 1   # the firmware's equality is tested; one is enough here


def program(align: float) -> str:
    """examples/flock.proto, (mov (flock)), with alignment weighted by align."""
    return "(mov (flock))" if align == 1 else f"(mov (flock {align:g}))"


def world(n: int, seed: int, side: float = 3.0, turn_rate: float = setting.TURN_RATE, **overrides: Any) -> World:
    """n SwarmBots at random in a side x side square (no walls), facing every way, turning."""
    pos = setting.scattered(n, seed, arena=(0.0, 0.0, side, side))
    return World(layout=pos, heading="random", turn_rate=turn_rate, **{**setting.SWARMBOT, **overrides})


def run(run: Run) -> list[dict[str, Any]]:
    p = run.params
    w = world(int(p["robots"]), run.seed, float(p["side"]), float(p["turn_rate"]), **run.overrides(p["fail_at"]))
    swarm = setting.swarm(program(float(p["align"])), w, run.seed, run.backend)
    start = np.array(swarm.heading, np.float64)
    rows = []
    every, limit = float(p["every"]), float(p["seconds"])
    while True:
        alive = np.asarray(swarm.alive, bool)
        rows.append({"t": round(swarm.time, 6), "alive": int(alive.sum()),
                     "polarisation": polarisation(swarm.heading, alive), "final": False})
        if swarm.time >= limit - 1e-9:
            break
        swarm.run(seconds=min(every, limit - swarm.time))
    reached = [r["t"] for r in rows if r["polarisation"] >= POLARISED]
    rows[-1].update(final=True, first_polarised=reached[0] if reached else math.inf,
                    best=max(r["polarisation"] for r in rows), _start=start,
                    _end=np.array(swarm.heading, np.float64), _pos=np.array(swarm.positions, np.float64),
                    _pos0=np.array(w.layout, np.float64))
    return rows


def summarise(rows: list[dict[str, Any]]) -> dict[str, Any]:
    by: dict[str, Any] = {}
    claims = []
    for align in sorted({r["align"] for r in rows}, reverse=True):
        for variant in VARIANTS:
            rs = [r for r in rows if r["final"] and r["variant"] == variant and r["align"] == align]
            if not rs:
                continue
            key = f"{variant} {_aligned(align)}"
            starts = [r["polarisation"] for r in rows if r["variant"] == variant and r["align"] == align
                      and r["t"] == 0]
            s = {"runs": len(rs), "variant": variant, "align": align, "seconds": rs[0]["t"],
                 "start": setting.stats(starts), "end": setting.stats(r["polarisation"] for r in rs),
                 "best": setting.stats(r["best"] for r in rs),
                 "first_polarised": setting.stats(r["first_polarised"] for r in rs),
                 "polarised_runs": sum(math.isfinite(r["first_polarised"]) for r in rs)}
            by[key] = s
            if align not in (0, 1):
                continue
            if align:
                holds = s["polarised_runs"] == len(rs)
                ours = (f"{s['polarised_runs']} of {len(rs)} runs reached {POLARISED} (from "
                        f"{s['start']['mean']:.2f} at the start), after {s['first_polarised']['mean']:.1f} s on "
                        f"average (at most {s['first_polarised']['max']:.0f} s); {s['end']['mean']:.3f} at "
                        f"{s['seconds']:g} s (min {s['end']['min']:.3f})")
            else:
                holds = s["polarised_runs"] == 0
                ours = (f"{s['polarised_runs']} of {len(rs)} runs reached {POLARISED}: at best "
                        f"{s['best']['max']:.2f}, {s['end']['mean']:.2f} at {s['seconds']:g} s")
            claims.append({"claim": CLAIM if align else "without alignment (nbr-heading read as 0) the "
                           f"polarisation stays below {POLARISED} for {s['seconds']:g} s", "variant": key,
                           "holds": holds, "ours": ours})
    return {"variants_summary": by, "claims": claims}


def _aligned(align: float) -> str:
    return "with alignment" if align == 1 else "without alignment" if align == 0 else f"alignment x{align:g}"


COLOURS = {"swarmbot": "tab:blue", "loss": "tab:orange", "noise": "tab:green", "failures": "tab:red",
           "emulated": "tab:purple"}


def _series(rows: list[dict[str, Any]], variant: str, align: int) -> tuple[np.ndarray, np.ndarray]:
    """The mean polarisation over seeds at each sample time."""
    rs = [r for r in rows if r["variant"] == variant and r["align"] == align]
    ts = np.array(sorted({r["t"] for r in rs}))
    return ts, np.array([np.mean([r["polarisation"] for r in rs if r["t"] == t]) for t in ts])


def plot(rows: list[dict[str, Any]], summary: dict[str, Any], path: Path) -> None:
    fig, (pol_ax, start_ax, end_ax) = plots.figure(3)
    for variant in VARIANTS:
        for align in sorted({r["align"] for r in rows}, reverse=True):
            t, v = _series(rows, variant, align)
            if len(t):
                pol_ax.plot(t, v, "-" if align == 1 else "--" if align == 0 else ":", color=COLOURS[variant],
                            linewidth=1.1, label=f"{variant}, {_aligned(align)}")
    pol_ax.axhline(POLARISED, color="grey", linewidth=0.6, linestyle=":")
    pol_ax.set_ylim(0, 1.02)
    pol_ax.set_xlabel("time (s)")
    pol_ax.set_ylabel("polarisation |mean unit heading|")
    pol_ax.set_title(f"mean over seeds (dotted: {POLARISED})", fontsize=9)
    pol_ax.legend(fontsize=6)
    ends = [r for r in rows if r["final"] and r["variant"] == "swarmbot" and r["align"] == 1]
    if ends:
        r = min(ends, key=lambda r: r["seed"])
        for ax, pos, h, when in ((start_ax, r["_pos0"], r["_start"], "the start"),
                                 (end_ax, r["_pos"], r["_end"], f"{r['t']:g} s")):
            ax.quiver(pos[:, 0], pos[:, 1], np.cos(h), np.sin(h), color="tab:blue", width=0.004, scale=25)
            plots.world(ax)
            ax.set_title(f"headings at {when} (swarmbot, seed {r['seed']}): polarisation "
                         f"{polarisation(h):.2f}", fontsize=9)
    plots.save(fig, path, TITLE)


def record(path: Path, quick: bool) -> None:
    setting.record(setting.swarm(program(1), world(100, 0), 0), path, seconds=20.0 if quick else 60.0,
                   every=1 if quick else 5)
