"""Section III-A: gradcast broadcasts values from sources, "points receive values from nearest
sources". 1,000 SwarmBots at random (one per m², a 2 m range), five of them sources chosen by the
seed, each broadcasting its id: which robots hold the id of their nearest source along the
neighbour graph (Dijkstra from every source at once), for the library's gradcast and for the
paper's literal code run beside it in the same swarm. The figure: robots coloured by the source
they hold, the wrong ones marked, and the fraction right per variant. The ground truth is
sim/experiments/truth.py's.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ..world import World
from . import plots, setting
from .runner import Run
from .truth import dijkstra, neighbour_graph, second_nearest

TITLE = "Section III-A: gradcast gives each robot its nearest source's value"
CLAIM = "Points receive values from nearest sources."
# the paper's gradcast word for word (tests/test_behaviours.py): a neighbour's distance alone is the key
PAPER_GRADCAST = """(def gradcast-paper (src val)
  (rep res val (mux src val (2nd (min-hood (nbr (tup (distance-to src) res)) 1st)))))
"""
VARIANTS = ("swarmbot", "loss", "noise", "failures")
SEEDS, QUICK_SEEDS = 10, 2
PARAMS: dict[str, Any] = {"robots": 1000, "sources": 5, "seconds": 30.0, "fail_at": 10.0}
RANGE = 2.0     # one robot per m² at the SwarmBot's 1 m range is below percolation (about 3 neighbours)
# a robot's nearest source wins "by a clear margin" when the next source is farther along the
# graph by more than MARGIN x noise x sqrt(hops + 1): range noise adds up along the path like a
# random walk, and the wrong robots measured had at most 2.8 of that
MARGIN = 5.0
SAMPLES = 10    # the steady-state numbers: one sample a second over the last SAMPLES seconds


def points(quick: bool) -> list[dict[str, Any]]:
    # the failures: the samples start 10 s after them (a dead source's robots need up to about 8 s)
    return [{"seconds": 25.0, "fail_at": 5.0}] if quick else [{}]


# the experiment --------------------------------------------------------------------------------


def source_expr(ids: Any) -> str:
    return "(or " + " ".join(f"(= (id) {int(k)})" for k in ids) + ")"


def sources(n: int, k: int, seed: int) -> np.ndarray:
    return np.sort(np.random.default_rng(seed).choice(n, k, replace=False))


def program(srcs: np.ndarray) -> str:
    src = source_expr(srcs)
    return f"{PAPER_GRADCAST}(tup (gradcast {src} (id)) (gradcast-paper {src} (id)))"


def truth(pos: np.ndarray, r: float, alive: np.ndarray, srcs: np.ndarray) -> dict[str, np.ndarray]:
    """Over the live robots and live sources, per robot (all robots; -1/inf where dead): the
    nearest source (owner), its distance, the hops of that path, and the next source's distance."""
    g = neighbour_graph(pos, r, alive)
    live = [int(s) for s in srcs if alive[s]]
    paths = dijkstra(g, live)
    return {"owner": paths.owner, "dist": paths.dist, "hops": paths.hops,
            "second": second_nearest(g, live, paths.owner)}


def margins(t: dict[str, np.ndarray], noise: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Which robots reach a source, by how much their nearest source beats the next one (graph
    metres), and which win by a clear margin under this noise (the rest are near-ties)."""
    reach = np.isfinite(t["dist"])
    with np.errstate(invalid="ignore"):   # inf - inf where no source is reachable
        margin = t["second"] - t["dist"]
    return reach, margin, reach & (margin > MARGIN * noise * np.sqrt(np.maximum(t["hops"], 0) + 1))


def score(out: np.ndarray, t: dict[str, np.ndarray], noise: float) -> dict[str, Any]:
    """How many robots hold their nearest source's id (column 0: the library's gradcast, 1: the
    paper's): all reachable, and those whose nearest source wins by a clear margin."""
    reach, margin, clear = margins(t, noise)
    ours, paper = out[:, 0], out[:, 1]
    wrong, paper_wrong = reach & (ours != t["owner"]), reach & (paper != t["owner"])
    nr, nc = int(reach.sum()), int(clear.sum())

    def frac(bad: np.ndarray, of: int) -> float:
        return 1.0 - int(bad.sum()) / of if of else float("nan")

    return {"reachable": nr, "clear": nc, "near_ties": nr - nc,
            "wrong": int(wrong.sum()), "wrong_clear": int((wrong & clear).sum()),
            "right": frac(wrong, nr), "right_clear": frac(wrong & clear, nc),
            "paper_wrong": int(paper_wrong.sum()), "paper_wrong_clear": int((paper_wrong & clear).sum()),
            "paper_right": frac(paper_wrong, nr), "paper_right_clear": frac(paper_wrong & clear, nc),
            # how close to a tie the worst wrong robot was (graph metres; nan: none wrong)
            "wrong_margin_max": float(margin[wrong].max()) if wrong.any() else float("nan"),
            "paper_wrong_margin_max": float(margin[paper_wrong].max()) if paper_wrong.any() else float("nan"),
            "_ours_wrong": wrong, "_paper_wrong": paper_wrong, "_near": reach & ~clear}


def run(run: Run) -> list[dict[str, Any]]:
    n, seed = int(run.params["robots"]), run.seed
    pos = setting.scattered(n, seed)
    srcs = sources(n, int(run.params["sources"]), seed)
    world = World(layout=pos, **{**setting.SWARMBOT, "comm_range": RANGE,
                                 **run.overrides(run.params["fail_at"])})
    rows = []
    if run.variant == "swarmbot":
        # the ideal world beside the setting: lockstep rounds, a perfect radio; exact answers expected
        ideal = world.replace(sync=True)
        t = truth(pos, ideal.comm_range, np.ones(n, bool), srcs)
        swarm = setting.swarm(program(srcs), ideal, seed)
        rounds = 2 * int(t["hops"].max()) + 10
        swarm.run(rounds=rounds)
        rows.append(_row("sync", swarm, t, 0.0, srcs, pos, rounds=rounds))
    swarm = setting.swarm(program(srcs), world, seed)
    steady = []
    start = float(run.params["seconds"]) - SAMPLES
    swarm.run(seconds=start)
    for _ in range(SAMPLES):
        swarm.run(seconds=1.0)
        t = truth(pos, world.comm_range, np.asarray(swarm.alive, bool), srcs)   # over the survivors
        steady.append(score(swarm.outputs, t, float(world.noise)))
    row = _row("async", swarm, t, float(world.noise), srcs, pos, rounds=swarm.round)
    for k in ("right", "right_clear", "paper_right", "paper_right_clear"):
        row[f"{k}_steady"] = float(np.mean([s[k] for s in steady]))
    row["wrong_clear_any"] = int(max(s["wrong_clear"] for s in steady))  # worst sample of the last seconds
    rows.append(row)
    return rows


def _row(mode: str, swarm: Any, t: dict[str, np.ndarray], noise: float, srcs: np.ndarray, pos: np.ndarray,
         rounds: int) -> dict[str, Any]:
    alive = np.asarray(swarm.alive, bool)
    s = score(swarm.outputs, t, noise)
    return {"mode": mode, "rounds": int(rounds), "alive": int(alive.sum()), "live_sources": int(alive[srcs].sum()),
            "hops_max": int(t["hops"].max()), **s, "_pos": pos, "_alive": alive, "_sources": srcs,
            "_ours": swarm.outputs[:, 0].copy(), "_paper": swarm.outputs[:, 1].copy(),
            "_owner": t["owner"]}


# the summary and the figure --------------------------------------------------------------------


GROUPS = (("ideal", "swarmbot", "sync"), ("swarmbot", "swarmbot", "async"), ("loss", "loss", "async"),
          ("noise", "noise", "async"), ("failures", "failures", "async"))


def _group(rows: list[dict[str, Any]], variant: str, mode: str) -> list[dict[str, Any]]:
    return [r for r in rows if r["variant"] == variant and r["mode"] == mode]


def _nanmax(xs: list[float]) -> float:
    xs = [x for x in xs if np.isfinite(x)]
    return max(xs) if xs else float("nan")


def summarise(rows: list[dict[str, Any]]) -> dict[str, Any]:
    by: dict[str, Any] = {}
    for name, variant, mode in GROUPS:
        rs = _group(rows, variant, mode)
        if not rs:
            continue

        def total(key: str, rs: list[dict[str, Any]] = rs) -> int:
            return int(sum(r[key] for r in rs))

        by[name] = {"runs": len(rs), "mode": mode, "reachable": total("reachable"), "clear": total("clear"),
                    "near_ties": total("near_ties"), "wrong": total("wrong"), "wrong_clear": total("wrong_clear"),
                    "right": 1 - total("wrong") / total("reachable"),
                    "right_clear": 1 - total("wrong_clear") / max(total("clear"), 1),
                    "paper_wrong": total("paper_wrong"), "paper_wrong_clear": total("paper_wrong_clear"),
                    "paper_right": 1 - total("paper_wrong") / total("reachable"),
                    "paper_wrong_per_run_min": min(r["paper_wrong"] for r in rs),
                    "paper_wrong_per_run_max": max(r["paper_wrong"] for r in rs),
                    "runs_with_paper_wrong": sum(r["paper_wrong"] > 0 for r in rs),
                    "live_sources_min": min(r["live_sources"] for r in rs),
                    "wrong_margin_max": _nanmax([r["wrong_margin_max"] for r in rs]),
                    "paper_wrong_margin_max": _nanmax([r["paper_wrong_margin_max"] for r in rs])}
        if mode == "async":
            by[name]["wrong_clear_any_sample"] = max(r["wrong_clear_any"] for r in rs)
            by[name]["right_steady_mean"] = float(np.mean([r["right_steady"] for r in rs]))
    claims = []
    for name, s in by.items():
        if s["mode"] == "sync":
            ours = (f"{s['wrong']} of {s['reachable']} reachable robots off their nearest source ({s['runs']} runs, "
                    f"lockstep, perfect radio); the paper's literal code: {s['paper_wrong']} "
                    f"({s['paper_wrong_per_run_min']}-{s['paper_wrong_per_run_max']} a run)")
            holds = s["wrong"] == 0
        else:
            ours = (f"{s['wrong_clear']} of {s['clear']} robots whose nearest source wins clearly are off it "
                    f"at the end, at most {s['wrong_clear_any_sample']} at once in the last {SAMPLES} s "
                    f"(all robots: {s['right']:.4f} right, {s['near_ties']} near-ties); paper's code "
                    f"{s['paper_right']:.4f} right ({name})")
            holds = s["wrong_clear"] == 0
        claims.append({"claim": CLAIM, "variant": name, "ours": ours, "holds": holds})
    return {"variants_summary": by, "claims": claims}


def plot(rows: list[dict[str, Any]], summary: dict[str, Any], path: Path) -> None:
    import matplotlib.pyplot as plt

    fig, (left, mid, right) = plots.figure(3)
    shown = _group(rows, "swarmbot", "async")
    if shown:
        r = min(shown, key=lambda r: r["seed"])
        colours = plt.get_cmap("tab10")
        for ax, held, wrong, who in ((left, r["_ours"], r["_ours_wrong"], "library gradcast"),
                                     (mid, r["_paper"], r["_paper_wrong"], "paper's literal code")):
            pos, alive = r["_pos"], r["_alive"]
            idx = {int(s): k for k, s in enumerate(r["_sources"])}
            c = [colours(idx.get(int(v) if np.isfinite(v) else -1, 9)) for v in held]
            ax.scatter(*pos[alive].T, s=6, c=[c[i] for i in np.flatnonzero(alive)], linewidths=0)
            ax.scatter(*pos[~alive].T, s=6, color="lightgrey", linewidths=0)
            ax.scatter(*pos[r["_sources"]].T, s=140, marker="*", c=[colours(k) for k in range(len(r["_sources"]))],
                       edgecolors="black", linewidths=0.8, zorder=3)
            ax.scatter(*pos[r["_near"]].T, s=22, facecolors="none", edgecolors="grey", linewidths=0.6, label="near-tie")
            ax.scatter(*pos[wrong].T, s=40, marker="x", color="red", linewidths=1.2,
                       label=f"not the nearest source ({int(wrong.sum())})")
            plots.world(ax)
            ax.set_title(f"{who}: colour = source held (swarmbot, seed {r['seed']})", fontsize=9)
            ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=2)
    by = summary["variants_summary"]
    names = list(by)
    x = np.arange(len(names))
    width = 0.28
    for k, (key, label) in enumerate((("right_clear", "library, clear margin"), ("right", "library, all"),
                                      ("paper_right", "paper's literal, all"))):
        vals = [by[v][key] for v in names]
        bars = right.bar(x + (k - 1) * width, vals, width, label=label)
        right.bar_label(bars, [f"{v:.3f}" for v in vals], fontsize=6, rotation=90, padding=2)
    right.set_xticks(x, names, fontsize=8)
    right.set_ylim(0.9, 1.012)
    right.set_ylabel("fraction holding the nearest source's id")
    right.set_title("reachable robots holding their nearest source's id", fontsize=9)
    right.legend(fontsize=7, loc="lower left")
    plots.save(fig, path, TITLE)


def record(path: Path, quick: bool) -> None:
    n = PARAMS["robots"]
    srcs = sources(n, PARAMS["sources"], 0)
    world = World(layout=setting.scattered(n, 0), **{**setting.SWARMBOT, "comm_range": RANGE})
    setting.record(setting.swarm(program(srcs), world, 0), path, seconds=10.0 if quick else 20.0)
