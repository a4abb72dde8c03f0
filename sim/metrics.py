"""Metrics: the numbers a run reports about its robots, from plain data (a scenario's "metrics",
`psc sim --metric NAME=SPEC`) or from Python.

    m = metrics.metric({"mean": "output"})          # checked, then a function of a swarm
    m(swarm)                                        # its value now
    metrics.values({"d": m}, swarm)                 # {"d": value}, what every report prints

One module for all of it: the specs' rules (docs/scenarios.md, Metrics), the functions they
build, the check against a swarm before a run (its probes, its robot count), and the values the
summary, the JSON, the CSV and the recording report. Position metrics measure with
sim/positions.py. Errors are FieldErrors naming the metric (`metric 'm': ...`), which scenario
files prefix with their path and psc sim with its option.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from . import positions as ps
from .rules import Bad, FieldError, Number, checked, show
from .world import RULES, obstacle, robots

EQUALS = Number("a finite number", np.isfinite)

# The position metrics: KIND -> the keys it takes besides "position".
POSITION_KINDS: dict[str, frozenset[str]] = {
    "spread": frozenset(), "nearest-mean": frozenset(), "nearest-min": frozenset(),
    "groups": frozenset({"range"}), "polarisation": frozenset(), "distance": frozenset({"between"}),
    "light": frozenset({"above"}), "inside": frozenset({"shape"}),
}
FORMS = ("{'count': PROBE, 'equals': V}, {'mean': PROBE}, {'error': PROBE, 'distance_to': [ids]} or "
         f"{{'position': KIND, ...}} ({', '.join(POSITION_KINDS)})")


@dataclass(frozen=True)
class Metric:
    """A metric: its function of a swarm, and what it reads, so that a run can check it against
    the program's probes and the robot count before it starts (check)."""

    fn: Callable[[Any], float]
    column: str                 # "output", a probe's name, or "" (a position metric reads none)
    robots: tuple[int, ...]     # the robots it names (distance_to, between)

    def __call__(self, swarm: Any) -> float:
        return self.fn(swarm)


def metric(spec: Any, name: str = "metric") -> Metric:
    """The metric a spec describes, its values checked first; FieldError("metric", "'NAME' ...")."""
    if not re.fullmatch(r"[A-Za-z0-9_.-]+", str(name)):
        raise FieldError("metric", f"name {show(str(name))}: use letters, digits, '_', '-' or '.' "
                         "(it names a plot in the recording and a CSV column)")
    if not isinstance(spec, dict):
        raise FieldError("metric", f"{name!r} must be an object, got {show(spec)}")
    try:
        return _position(spec) if "position" in spec else _of_column(spec)
    except (Bad, FieldError) as e:
        raise FieldError("metric", f"{name!r}: {e}") from None


def check(name: str, m: Any, swarm: Any) -> None:
    """A FieldError(NAME, problem) for a metric that cannot read this swarm: a probe it does not
    report (the swarm's own words: a program without it, or a backend that reports none), a robot
    beyond the count."""
    if not isinstance(m, Metric):
        return
    try:
        column(swarm, m.column) if m.column else None
    except Bad as e:
        raise FieldError(name, str(e)) from None
    far = [i for i in m.robots if i >= swarm.n]
    if far:
        raise FieldError(name, f"measures the distance to robot {far[0]}, but there are {swarm.n} robots "
                         f"(ids 0..{swarm.n - 1})")


def values(metrics: dict[str, Callable[[Any], float]], swarm: Any) -> dict[str, float]:
    """Each metric's value now: what the recording plots and psc sim reports (a FieldError names
    a metric that cannot read this swarm)."""
    out: dict[str, float] = {}
    for name, fn in metrics.items():
        try:
            out[name] = float(fn(swarm))
        except Bad as e:
            raise FieldError("metric", f"{name!r}: {e}") from None
    return out


def live(swarm: Any) -> np.ndarray:
    """(N,) bool: the robots not failed by an event whose latest round ran without a VM error."""
    alive = getattr(swarm, "alive", None)
    ok = np.asarray(swarm.status) == 0
    return ok if alive is None else ok & np.asarray(alive, bool)


def column(swarm: Any, name: str) -> np.ndarray:
    """(N,) the output's column 0, or a probe's; Bad in the swarm's words if it has no such probe."""
    if name == "output":
        return np.asarray(swarm.outputs, np.float64)[:, 0]
    try:
        return np.asarray(swarm.probe(name), np.float64)[:, 0]
    except KeyError as e:
        raise Bad(e.args[0]) from None


# the specs ---------------------------------------------------------------------------------

def _of_column(spec: dict[str, Any]) -> Metric:
    """count, mean and error: numbers about the output's or a probe's values."""
    keys = set(spec)
    name = next((spec[k] for k in ("count", "mean", "error") if k in spec), None)
    if name is not None and not (isinstance(name, str) and name):
        raise Bad(f"must name \"output\" or a probe, got {show(name)}")
    if keys <= {"count", "equals"} and "count" in keys:
        value = checked("equals", EQUALS, spec["equals"]) if "equals" in spec else 1.0
        return Metric(lambda s: float(np.count_nonzero((column(s, name) == value) & live(s))), name, ())
    if keys == {"mean"}:
        def mean(s: Any) -> float:
            v = column(s, name)[live(s)]
            v = v[np.isfinite(v)]
            return float(v.mean()) if v.size else math.nan
        return Metric(mean, name, ())
    if keys == {"error", "distance_to"}:
        ids = robots(spec["distance_to"])
        if not isinstance(ids, (int, tuple)):
            raise Bad(f"must have a distance_to that is a list of robot ids, got {show(spec['distance_to'])}")
        sources = (ids,) if isinstance(ids, int) else ids
        return Metric(_error(name, np.asarray(sources, np.int64)), name, sources)
    raise Bad(f"must be {FORMS}, got {show(spec)}")


def _error(name: str, sources: np.ndarray) -> Callable[[Any], float]:
    """The mean |value - d| over live robots with a finite value, d the straight-line distance
    to the nearest live robot of the sources (what distance-to estimates)."""
    def error(s: Any) -> float:
        alive = live(s)
        src = sources[(sources >= 0) & (sources < s.n)]
        src = src[alive[src]]
        v = column(s, name)
        ok = alive & np.isfinite(v)
        if not src.size or not ok.any():
            return math.nan
        p = np.asarray(s.positions, np.float64)
        d = np.full(s.n, np.inf)
        for i in src:  # few sources: O(N) each
            d = np.minimum(d, np.hypot(*(p - p[i]).T))
        return float(np.abs(v[ok] - d[ok]).mean())
    return error


def _position(spec: dict[str, Any]) -> Metric:
    """{"position": KIND, ...}: where the live robots are (sim/positions.py), each value checked
    by the rule of its kind (a range as the World's comm_range, a shape as an obstacle)."""
    kind = spec["position"]
    if not isinstance(kind, str) or kind not in POSITION_KINDS:
        raise Bad(f"has 'position' {show(kind)}: it must be one of {', '.join(POSITION_KINDS)}")
    extra = sorted(set(spec) - {"position"} - POSITION_KINDS[kind])
    if extra:
        takes = ", ".join(repr(k) for k in sorted(POSITION_KINDS[kind])) or "no other key"
        raise Bad(f"is a {kind!r} metric, which takes {takes}, not {', '.join(map(repr, extra))}")
    if kind == "spread":
        return Metric(lambda s: ps.spread(s.positions, live(s)), "", ())
    if kind in ("nearest-mean", "nearest-min"):
        pick = np.mean if kind == "nearest-mean" else np.min

        def near(s: Any) -> float:
            d = ps.nearest(s.positions, live(s))
            return float(pick(d)) if len(d) else math.nan
        return Metric(near, "", ())
    if kind == "groups":
        reach = checked("range", RULES["comm_range"], spec["range"]) if "range" in spec else None
        return Metric(lambda s: float(ps.groups(s.positions, s.world.comm_range if reach is None else reach,
                                                live(s))), "", ())
    if kind == "polarisation":
        return Metric(lambda s: ps.polarisation(s.heading, live(s)), "", ())
    if kind == "distance":
        ids = robots(spec["between"]) if "between" in spec else None
        if not (isinstance(ids, tuple) and len(ids) == 2 and all(isinstance(i, int) for i in ids)):
            got = f", got {show(spec['between'])}" if "between" in spec else ""
            raise Bad(f"is a 'distance' metric: give 'between', two robot ids{got}")
        a, b = ids
        return Metric(lambda s: ps.distance(s.positions, a, b), "", ids)
    if kind == "light":
        above = checked("above", EQUALS, spec["above"]) if "above" in spec else ps.LIT

        def light(s: Any) -> float:
            d = ps.to_lit(s.positions, ps.lit_disks(s.world.lights, above), live(s))
            return float(d.mean()) if len(d) else math.nan
        return Metric(light, "", ())
    if "shape" not in spec:
        raise Bad("is an 'inside' metric: give its 'shape', [x, y, r] or [x0, y0, x1, y1]")
    shape = checked("shape", obstacle, spec["shape"])

    def share(s: Any) -> float:
        inn = ps.inside(s.positions, shape, live(s))
        return float(inn.mean()) if len(inn) else math.nan
    return Metric(share, "", ())
