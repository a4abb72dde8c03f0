"""Running an experiment: its runs (points x sweep x variants x seeds) in parallel, one table.

Each experiment is a module of this package (NAMES) with:

    TITLE, CLAIM        what the paper's figure shows and what the paper says of it
    VARIANTS            which of setting.VARIANTS it runs (the 40-robot ones also "emulated")
    SEEDS, QUICK_SEEDS  how many seeds by default, and with --quick
    PARAMS              its own parameters and their defaults (--sweep may vary them)
    points(quick)       the grid it always runs (e.g. [{"robots": 100}, {"robots": 1000}])
    applies(params, variant)    (optional) whether a variant runs at a point (default: all do)
    run(run: Run)       one run -> a list of rows (dicts of numbers and strings; keys starting
                        with "_" carry data for the plot and stay out of the CSV and JSON)
    summarise(rows)     the numbers of the JSON, by variant, and "claims": [{claim, ours, holds}]
                        (with --sweep, also called on each sweep point's rows alone: the JSON's
                        claims are every point's, each tagged with its point)
    plot(rows, summary, path)   the PNG
    record(path, quick)         a rerun recording of one representative run

The runner crosses the points with the sweep, the variants and the seeds into Runs and maps
run_run over them with a concurrent.futures executor: a local process pool (workers), or a Dask
cluster's (scheduler: dask.distributed's Client(address).get_executor()), the same code path,
so a sweep that outgrows one machine needs only an address.
"""

from __future__ import annotations

import csv
import dataclasses
import importlib
import json
import math
import os
import time
from collections.abc import Iterable, Iterator
from concurrent.futures import Executor, ProcessPoolExecutor, ThreadPoolExecutor
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from types import ModuleType
from typing import Any

from ...outputs import Output, check_dir
from ..cli.progress import Progress
from ..rules import Bad, FieldError, cut, from_text, show, whole
from ..world import World
from . import setting

NAMES = ("fig2", "fig3", "fig5", "fig6", "fig7", "disperse", "gradcast", "scaling", "flock", "heal")


class ExperimentError(ValueError):
    """A bad experiment name, sweep or option (one line, for psc's error handler)."""


def module(name: str) -> ModuleType:
    if name not in NAMES:
        raise ExperimentError(f"no experiment {name!r} (experiments: {', '.join(NAMES)}, or all)")
    return importlib.import_module(f"{__package__}.{name}")


@dataclass(frozen=True)
class Run:
    """One run: an experiment at one point of its grid and sweep, one variant, one seed."""
    experiment: str
    variant: str
    seed: int
    quick: bool
    params: dict[str, Any] = field(default_factory=dict)     # the experiment's PARAMS, swept or not
    world: dict[str, Any] = field(default_factory=dict)      # World fields the sweep sets

    @property
    def backend(self) -> str:
        return "emulated" if self.variant == "emulated" else "native"

    def overrides(self, fail_at: float | None = None) -> dict[str, Any]:
        """The World fields of this run: its variant's, then the sweep's."""
        return {**setting.variant(self.variant, fail_at), **self.world}


WORLD_FIELDS = {f.name for f in dataclasses.fields(World)}
SEEDS = whole(1, 10_000)        # seeds 0..K-1 of each variant: every run is listed before any starts
WORKERS = whole(1, 1024)        # processes (or threads), local


def option(flag: str, rule: Any, value: Any) -> Any:
    """An option's value (text, as psc gives it, or a number) by its rule, or an ExperimentError
    naming the option."""
    try:
        return rule(from_text(value) if isinstance(value, str) else value)
    except Bad as e:
        raise ExperimentError(f"{flag} {e}") from None


def parse_sweep(items: Iterable[str]) -> dict[str, list[Any]]:
    """--sweep KEY=V1,V2,... (repeatable): each KEY's values, numbers where they read as numbers."""
    out: dict[str, list[Any]] = {}
    for item in items:
        key, sep, values = item.partition("=")
        key = key.strip().replace("-", "_")
        if not sep or not key or not values.strip():
            raise ExperimentError(f"--sweep must be KEY=V1,V2,..., got {item!r}")
        if key in out:
            raise ExperimentError(f"--sweep {key} is given twice")
        out[key] = [_value(v.strip()) for v in values.split(",")]
        for text, v in zip(values.split(","), out[key]):
            if key in WORLD_FIELDS:  # World's rule, before anything runs (a parameter is its experiment's)
                try:
                    World.check(key, v)
                except FieldError as e:
                    raise ExperimentError(f"--sweep {key}={cut(text.strip())}: {e.problem}") from None
    return out


def _value(text: str) -> Any:
    v = from_text(text)
    if isinstance(v, float) and not math.isfinite(v):
        raise ExperimentError(f"--sweep values must be finite, got {show(text)}")
    return v


def runs(name: str, seeds: int | None, quick: bool, sweep: dict[str, list[Any]]) -> list[Run]:
    """Every run of an experiment, in a fixed order (the table's)."""
    mod = module(name)
    for key in sweep:
        if key not in mod.PARAMS and key not in WORLD_FIELDS:
            raise ExperimentError(f"--sweep {key}: not a parameter of {name} ({', '.join(mod.PARAMS) or 'none'}) "
                                  f"nor a World field")
    n = option("--seeds", SEEDS, seeds if seeds is not None else (mod.QUICK_SEEDS if quick else mod.SEEDS))
    grid: list[dict[str, Any]] = [{}]
    for key, values in sweep.items():
        grid = [{**g, key: v} for g in grid for v in values]
    out: list[Run] = []
    seen: set[str] = set()
    for point in mod.points(quick):
        for g in grid:
            params = {**mod.PARAMS, **point, **{k: v for k, v in g.items() if k in mod.PARAMS}}
            world = {k: v for k, v in g.items() if k not in mod.PARAMS}
            for variant in mod.VARIANTS:
                if not getattr(mod, "applies", lambda p, v: True)(params, variant):
                    continue
                for seed in range(n):
                    run = Run(name, variant, seed, quick, params, world)
                    if repr(run) not in seen:  # a swept value that one of the points also sets
                        seen.add(repr(run))
                        out.append(run)
    return out


def run_run(run: Run) -> list[dict[str, Any]]:
    """One run's rows, each labelled with the run (a top-level function: executors pickle it). A
    world the simulator refuses (a swept value out of range, say) is an ExperimentError naming the
    run."""
    try:
        rows = module(run.experiment).run(run)
    except ValueError as e:
        point = ", ".join(f"{k}={v}" for k, v in {**run.params, **run.world}.items())
        raise ExperimentError(f"{run.experiment}, {run.variant}, seed {run.seed} ({point}): {e}") from None
    label = {"experiment": run.experiment, "variant": run.variant, "backend": run.backend, "seed": run.seed,
             **run.params, **run.world}
    return [{**label, **row} for row in rows]


@contextmanager
def executor(workers: int | None, scheduler: str | None) -> Iterator[Executor]:
    """Where runs go: a Dask cluster's executor (the client closed after), a process pool, or
    (workers 1) this process."""
    if scheduler is not None:
        try:
            from distributed import Client
        except ImportError:
            raise ExperimentError("--scheduler needs dask.distributed (pip install 'dask[distributed]')") from None
        try:
            client = Client(scheduler, timeout=30)
        except (OSError, TimeoutError, ValueError) as e:
            raise ExperimentError(f"--scheduler {scheduler}: cannot reach the Dask scheduler: {e}") from None
        try:
            with client.get_executor() as pool:
                yield pool
        finally:
            client.close()
        return
    n = os.cpu_count() or 1 if workers is None else option("--workers", WORKERS, workers)
    with ThreadPoolExecutor(1) if n == 1 else ProcessPoolExecutor(n) as pool:
        yield pool


def run_all(todo: list[Run], pool: Executor, bar: Progress | None = None) -> list[dict[str, Any]]:
    """Every run's rows, in the order of todo; bar (if given) counts the runs done."""
    rows: list[dict[str, Any]] = []
    for done, part in enumerate(pool.map(run_run, todo), 1):
        rows.extend(part)
        if bar is not None:
            bar.update(done)
    return rows


# output -------------------------------------------------------------------------------------


def public(row: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in row.items() if not k.startswith("_")}


def write_csv(rows: list[dict[str, Any]], path: Path) -> None:
    cols: list[str] = []
    for row in rows:
        cols.extend(k for k in public(row) if k not in cols)
    with Output(path) as out:  # written whole or not at all
        try:
            w = csv.DictWriter(out.open(), fieldnames=cols)
            w.writeheader()
            for row in rows:
                w.writerow({k: _cell(v) for k, v in public(row).items()})
        except OSError as e:
            raise out.error(e) from None
        out.commit()


def write_text(text: str, path: Path) -> None:
    with Output(path) as out:
        out.write(text)
        out.commit()


def _cell(v: Any) -> Any:
    if hasattr(v, "item") and not isinstance(v, (str, bytes)):  # a numpy scalar: its Python value
        v = v.item()
    if isinstance(v, bool):
        return int(v)
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else ("nan" if math.isnan(v) else ("inf" if v > 0 else "-inf"))
    return v


def jsonable(v: Any) -> Any:
    """Numbers as JSON takes them, numpy scalars as Python ones. A non-finite float stays one:
    json.dumps writes `Infinity`, `-Infinity` and `NaN`, which Python's json, numpy and pandas read
    back as numbers (docs/simulator.md, "JSON")."""
    if isinstance(v, dict):
        return {str(k): jsonable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [jsonable(x) for x in v]
    if hasattr(v, "item") and not isinstance(v, (str, bytes)):
        return v.item()
    return v


def swept_claims(mod: ModuleType, rows: list[dict[str, Any]], sweep: dict[str, list[Any]]) -> list[dict[str, Any]]:
    """Every sweep point's claims: the experiment's summary of that point's rows alone (its own
    grid and every variant), each claim tagged with the point ("sweep") and led by it in "ours".
    One summary of the whole table would pool the points and count each claim once."""
    out: list[dict[str, Any]] = []
    points = list(dict.fromkeys(tuple(row[k] for k in sweep) for row in rows))
    for point in points:
        part = [row for row in rows if tuple(row[k] for k in sweep) == point]
        where = dict(zip(sweep, point))
        label = ", ".join(f"{k}={v}" for k, v in where.items())
        claims = mod.summarise(part).get("claims", [])
        out.extend({**c, "sweep": where, "ours": f"{label}: {c['ours']}"} for c in claims)
    return out


def count_claims(claims: list[dict[str, Any]], todo: list[Run], sweep: dict[str, list[Any]]) -> dict[str, Any]:
    """How many claims hold, of how many, over which variants and sweep points (those run): the
    printed line's numbers, in the JSON too."""
    points = {tuple({**r.params, **r.world}[k] for k in sweep) for r in todo}
    return {"held": sum(bool(c["holds"]) for c in claims), "total": len(claims),
            "variants": list(dict.fromkeys(r.variant for r in todo)), "sweep_points": len(points)}


def claims_line(count: dict[str, Any]) -> str:
    """'3 of 4 claims hold (2 variants, 2 sweep points)'."""
    where = [f"{len(count['variants'])} variant{'s' * (len(count['variants']) != 1)}"] if count["variants"] else []
    if count["sweep_points"] > 1:
        where.append(f"{count['sweep_points']} sweep points")
    return f"{count['held']} of {count['total']} claims hold" + (f" ({', '.join(where)})" if where else "")


@dataclass
class Result:
    name: str
    rows: list[dict[str, Any]]
    summary: dict[str, Any]
    files: list[Path]
    seconds: float


def experiment(name: str, out: Path, seeds: int | None = None, quick: bool = False, workers: int | None = None,
               scheduler: str | None = None, sweep: dict[str, list[Any]] | None = None,
               record: bool = True, progress: bool | None = None) -> Result:
    """Run experiment `name` into out/NAME/: NAME.csv (one row per run, or per sample), NAME.json
    (the summary and the setting), NAME.png, and NAME.rrd (a representative run, unless record is
    False). The output folder is made and checked before anything runs. progress: a bar of the
    runs done on stderr (None: when stderr is a terminal; psc experiment --quiet: False)."""
    mod = module(name)
    todo = runs(name, seeds, quick, sweep or {})
    where = check_dir(out / name)  # OutputError (a PscError) before anything runs
    start = time.monotonic()
    with executor(workers, scheduler) as pool, Progress(len(todo), enabled=progress, label=f"{name} runs",
                                                        at_least=1) as bar:
        rows = run_all(todo, pool, bar)
    summary = mod.summarise(rows)
    if sweep:
        summary["claims"] = swept_claims(mod, rows, sweep)
    summary["claims_count"] = count_claims(summary.get("claims", []), todo, sweep or {})
    paths = {kind: where / f"{name}.{kind}" for kind in ("csv", "json", "png", "rrd")}
    write_csv(rows, paths["csv"])
    mod.plot(rows, summary, paths["png"])
    files = [paths["csv"], paths["json"], paths["png"]]
    if record:
        mod.record(paths["rrd"], quick)
        files.append(paths["rrd"])
    seconds = time.monotonic() - start
    doc = {"experiment": name, "title": mod.TITLE, "claim": mod.CLAIM, "quick": quick,
           "seeds": len({r.seed for r in todo}), "runs": len(todo), "variants": list(mod.VARIANTS),
           "sweep": sweep or {}, "params": mod.PARAMS, "points": mod.points(quick), "setting": setting.SWARMBOT,
           "seconds": round(seconds, 2), **summary}
    write_text(json.dumps(jsonable(doc), indent=1) + "\n", paths["json"])
    return Result(name, rows, summary, files, seconds)
