"""Recording a swarm to rerun (rerun-sdk), to watch a run live or later (docs/recording.md).

A Recorder logs one Swarm: the world once (static), then at each recorded round whole columns
(one send_columns call per entity, never a Python loop over robots) on two timelines, `round`
(sequence) and `time` (simulated seconds):

    world                 Transform3D: y up (rerun's 2D views draw y down)
    world/arena           Boxes2D: the walls          world/obstacles/{circles,rects}: Points2D, Boxes2D
    world/lights          Points2D (filled, alpha = level); world/lights/outline: Ellipses2D
    world/robots          Points2D: positions, LED colours, radius, id labels (shown on demand)
    world/robots/velocity Arrows2D: velocity goals in the world frame, metres per second
    world/robots/failed   Points2D: a red ring around every failed robot (VM error or failure event)
    world/links           LineStrips2D: pairs within comm_range (links=True only)
    world/output          Points2D coloured by output column 0, with the raw `value` columns
    world/probes/NAME     Points2D coloured by the probe, with the raw `value` columns
    plots/output, plots/probes/NAME   Scalars: mean, min, max (over finite values) per column
    plots/failed, plots/metrics/NAME  Scalars: failed robots; each metric fn(swarm) -> float

    rec = Recorder(swarm, path="run.rrd", every=10)     # or spawn=True for a live viewer
    for _ in range(100):
        swarm.run(1)
        rec.record(swarm)          # records only every 10th round; force=True records now
    rec.close(swarm)               # records the last round too, flushes the file

or in one call: record(swarm, "run.rrd", rounds=100, every=10). `python -m protoswarm.sim.cli.record
PROGRAM -o run.rrd` runs a program on a random layout and records it.
"""

from __future__ import annotations

import importlib.util
import math
import os
import re
import shutil
import socket
import sys
import time
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import PscError, debugging
from ..outputs import Output, OutputError
from .metrics import live
from .metrics import values as metric_values

APPLICATION_ID = "protoswarm"
LED_OFF = (96, 96, 96)          # a robot with every LED off (black would vanish on the dark background)
FAILED = (230, 40, 40)          # the ring around a failed robot
NAN_COLOUR = (60, 60, 60)       # a probe never set on that robot
INF_COLOUR = (235, 235, 235)    # an infinite value (e.g. distance-to an unreachable source)
OBSTACLE = (120, 120, 130)
LIGHT = (255, 220, 80)
LINK = (80, 120, 170, 140)
# viridis at 9 evenly spaced stops; values in between are interpolated
_VIRIDIS = np.array([[68, 1, 84], [71, 44, 122], [59, 81, 139], [44, 113, 142], [33, 144, 141],
                     [39, 173, 129], [92, 200, 99], [170, 220, 50], [253, 231, 37]], np.float64)


class RecordingError(PscError, ValueError):
    """A recording option or destination is unusable (the message names the option)."""


def _rr() -> Any:
    quiet = "rerun" not in sys.modules and "RUST_LOG" not in os.environ and not debugging()
    if quiet:  # the SDK reads its log filter once, at import: no log lines of its own (a failed
        os.environ["RUST_LOG"] = "off"  # write is our one line instead), and none for PSC_DEBUG=1
    try:
        import rerun as rr
    except ImportError:
        raise RecordingError("recording needs rerun-sdk: pip install 'rerun-sdk==0.41.*'") from None
    finally:
        if quiet:
            del os.environ["RUST_LOG"]  # not the viewers' it starts
    return rr


# colours, packed as 0xRRGGBBAA uint32 so rerun takes them without converting ----------------

def _pack(rgb: np.ndarray, alpha: int = 255) -> np.ndarray:
    c = rgb.astype(np.uint32)
    return (c[:, 0] << 24) | (c[:, 1] << 16) | (c[:, 2] << 8) | np.uint32(alpha)


def _pack1(rgb: tuple[int, ...]) -> int:
    a = rgb[3] if len(rgb) == 4 else 255
    return (rgb[0] << 24) | (rgb[1] << 16) | (rgb[2] << 8) | a


def led_colours(rgb: np.ndarray) -> np.ndarray:
    """(N,) 0xRRGGBBAA of LEDs (N, 3) in [0, 1]: round(255 x clip(rgb)); all off is LED_OFF."""
    c = np.rint(np.clip(np.nan_to_num(np.asarray(rgb, np.float32), nan=0.0), 0.0, 1.0) * 255.0)
    c[~c.any(axis=1)] = LED_OFF
    return _pack(c)


def colour_map(values: np.ndarray) -> tuple[np.ndarray, float, float]:
    """(N,) 0xRRGGBBAA of viridis over the finite values' [lo, hi]; NaN and infinities get
    NAN_COLOUR and INF_COLOUR. Returns the colours and lo, hi (NaN when nothing is finite)."""
    v = np.asarray(values, np.float64)
    finite = np.isfinite(v)
    out = np.empty((v.shape[0], 3), np.float64)
    out[np.isnan(v)] = NAN_COLOUR
    out[np.isinf(v)] = INF_COLOUR
    if not finite.any():
        return _pack(out), math.nan, math.nan
    lo, hi = float(v[finite].min()), float(v[finite].max())
    t = (v[finite] - lo) / (hi - lo) if hi > lo else np.full(int(finite.sum()), 0.5)
    x = t * (len(_VIRIDIS) - 1)
    i = np.minimum(x.astype(np.int64), len(_VIRIDIS) - 2)
    f = (x - i)[:, None]
    out[finite] = _VIRIDIS[i] * (1 - f) + _VIRIDIS[i + 1] * f
    return _pack(np.rint(out)), lo, hi


def summary(values: np.ndarray) -> list[float]:
    """[mean, min, max] of each column's finite values (NaN when a column has none)."""
    v = np.asarray(values, np.float64)
    v = v[:, None] if v.ndim == 1 else v
    out: list[float] = []
    for k in range(v.shape[1]):
        f = v[:, k][np.isfinite(v[:, k])]
        out += [float(f.mean()), float(f.min()), float(f.max())] if f.size else [math.nan] * 3
    return out


def _strips(segments: np.ndarray) -> Any:
    """One row of M line strips (M, 2, 2) as a LineStrips2D:strips column, built in arrow directly
    (rerun's own converter loops over the strips in Python)."""
    import pyarrow as pa

    rr = _rr()
    point = pa.list_(pa.field("item", pa.float32(), nullable=False), 2)
    strip = pa.list_(pa.field("item", point, nullable=False))
    m = len(segments)
    points = pa.FixedSizeListArray.from_arrays(pa.array(segments.reshape(-1).astype(np.float32)), type=point)
    strips = pa.ListArray.from_arrays(pa.array(np.arange(0, 2 * m + 1, 2, dtype=np.int32)), points, type=strip)
    row = pa.ListArray.from_arrays(pa.array(np.array([0, m], np.int32)), strips)
    return rr.AnyBatchValue.column(rr.LineStrips2D.descriptor_strips(), row)


class Recorder:
    """Log `swarm` to a rerun recording: a file at `path`, a viewer it spawns (`spawn=True`), or both;
    or, in a Jupyter notebook, rerun's notebook viewer (`notebook=True`: show `recorder.viewer`).

    every: record a round only when at least `every` rounds have passed since the last recorded one.
    links: also log the pairs of robots within comm_range (costs O(links) per recorded round).
    labels: show each robot's id next to it (the ids are logged either way, to switch on in the viewer).
    metrics: {name: fn(swarm) -> float}, each plotted at plots/metrics/NAME.
    probes: log the per-robot colour map of every probe and of the output (False: only the plots).
    world: the World the swarm runs in, if the swarm does not say (swarm.world).
    """

    def __init__(self, swarm: Any, path: str | Path | Output | None = None, spawn: bool = False, every: int = 1,
                 links: bool = False, labels: bool = False, metrics: dict[str, Callable[[Any], float]] | None = None,
                 probes: bool = True, world: Any = None, recording_id: str | None = None,
                 notebook: bool = False, height: int = 480) -> None:
        rr = _rr()
        if notebook and (path is not None or spawn):
            raise RecordingError("a notebook Recorder sends to its notebook viewer only: give no path and no spawn")
        if path is None and not spawn and not notebook:
            raise RecordingError("a Recorder needs a path to write, spawn=True, both, or notebook=True")
        if int(every) < 1:
            raise RecordingError(f"every must be at least 1, got {every}")
        self.every, self.links, self.labels, self.probes = int(every), bool(links), bool(labels), bool(probes)
        self.metrics = dict(metrics or {})
        self.world = world if world is not None else getattr(swarm, "world", None)
        self.n = int(swarm.n)
        self.radius = float(getattr(self.world, "radius", 0.05) or 0.05)
        self.probe_names = list(swarm.probe_names)
        self.rounds: list[int] = []       # the rounds recorded so far
        self.seconds = 0.0                # wall time spent in record() and close()
        self._moving = False              # whether the last velocity arrows logged were non-zero
        self._closed = False
        # the file: written under a temporary name beside it, renamed over it by close()
        self.out = path if isinstance(path, Output) or path is None else _output(Path(path))
        self.path = None if self.out is None else self.out.path
        self.viewer: Any = None  # notebook=True: rerun's notebook widget, which the recording streams to
        try:
            self.rec = rr.RecordingStream(APPLICATION_ID, recording_id=recording_id)
            if notebook:
                from rerun.notebook import Viewer  # rerun-notebook, the notebook extra (docs/notebooks/)

                self.viewer = Viewer(height=int(height))
                self.viewer.add_recording(self.rec, blueprint=self.blueprint())
            else:
                sinks = [rr.GrpcSink(_spawn_viewer())] if spawn else []
                if self.out is not None:
                    sinks.append(rr.FileSink(str(self.out.temp)))
                self._connect(sinks)
            self._log_static(swarm)
        except BaseException as e:
            self.discard()
            if isinstance(e, RuntimeError) and self.out is not None:  # the file sink could not write
                raise self._write_error(e) from None
            raise

    def _connect(self, sinks: list[Any]) -> None:
        """The sinks, with the blueprint as their default. rerun's own default_blueprint= builds
        the blueprint in a stream whose memory sink holds the stream itself, never disconnected:
        two threads and its memory left behind by every recording. This builds it the same way
        and disconnects that stream once the sinks hold its messages."""
        rr = _rr()
        stream = rr.RecordingStream._from_native(rr.bindings.new_blueprint(
            application_id=APPLICATION_ID, make_default=False, make_thread_default=False, default_enabled=True))
        try:
            stream.set_time("blueprint", sequence=0)
            self.blueprint().to_blueprint()._log_to_stream(stream)
            storage = stream.memory_recording().storage
            rr.bindings.set_sinks(sinks, default_blueprint=storage, recording=self.rec.to_native())
        finally:
            stream.disconnect()

    def _write_error(self, e: BaseException) -> RecordingError:
        """The file could not be written: the system's reason, which rerun's writer keeps to its
        log, found by writing where it stopped (a full disk, a size limit), else rerun's words."""
        assert self.out is not None
        code = re.search(r"\(os error (\d+)\)", str(e))
        if code:
            return RecordingError(str(self.out.error(OSError(int(code[1]), os.strerror(int(code[1]))))))
        try:
            with open(self.out.temp, "ab") as f:
                f.write(b"\0" * 65536)
                f.flush()
                os.fsync(f.fileno())
        except OSError as probe:
            return RecordingError(str(self.out.error(probe)))
        except ValueError:
            pass
        return RecordingError(f"{self.out.label}cannot write {self.out.path}: the recording's writer failed "
                              f"({' '.join(str(e).split())})")

    # the layout of views the viewer opens with

    def blueprint(self) -> Any:
        import rerun.blueprint as rrb

        scenery = ["+ /world/arena", "+ /world/obstacles/**", "+ /world/lights/**", "+ /world/robots/failed"]
        leds = rrb.Spatial2DView(name="robots (LEDs)", origin="/",
                                 contents=["+ /world/**", "- /world/output", "- /world/probes/**"])
        fields = [rrb.Spatial2DView(name="output", origin="/", contents=[*scenery, "+ /world/output"])]
        fields += [rrb.Spatial2DView(name=f"probe {p}", origin="/", contents=[*scenery, f"+ /world/probes/{p}"])
                   for p in self.probe_names]
        plots = [rrb.TimeSeriesView(name="output", origin="/plots/output")]
        plots += [rrb.TimeSeriesView(name=f"probe {p}", origin=f"/plots/probes/{p}") for p in self.probe_names]
        plots += [rrb.TimeSeriesView(name=m, origin=f"/plots/metrics/{m}") for m in self.metrics]
        plots.append(rrb.TimeSeriesView(name="failed robots", origin="/plots/failed"))
        columns = [leds, rrb.Tabs(*fields)] if self.probes else [leds]
        return rrb.Blueprint(rrb.Horizontal(*columns, rrb.Vertical(*plots), column_shares=[2] * len(columns) + [1.5]),
                             rrb.TimePanel(timeline="round"), collapse_panels=False)

    def _log_static(self, swarm: Any) -> None:
        rr, log = _rr(), self.rec.log
        log("world", rr.Transform3D(scale=[1.0, -1.0, 1.0]), static=True)  # metres, y up
        ids = [str(i) for i in range(self.n)]
        log("world/robots", rr.Points2D.from_fields(radii=[self.radius], labels=ids, show_labels=self.labels,
                                                   draw_order=30.0), static=True)
        log("world/robots/failed", rr.Points2D.from_fields(radii=[1.6 * self.radius], colors=[_pack1(FAILED)],
                                                          draw_order=29.0), static=True)
        log("world/robots/velocity", rr.Arrows2D.from_fields(colors=[_pack1((255, 255, 255))],
                                                                  radii=[0.2 * self.radius], draw_order=31.0),
            static=True)
        for target in ("world/output", *(f"world/probes/{p}" for p in self.probe_names)):
            log(target, rr.Points2D.from_fields(radii=[self.radius]), static=True)
        columns = len(summary(np.asarray(swarm.outputs))) // 3
        log("plots/output", rr.SeriesLines(names=_series_names(columns)), static=True)
        for p in self.probe_names:
            log(f"plots/probes/{p}", rr.SeriesLines(names=_series_names(swarm.probe(p).shape[1])), static=True)
        log("plots/failed", rr.SeriesLines(names=["failed"], colors=[_pack1(FAILED)]), static=True)
        for m in self.metrics:
            log(f"plots/metrics/{m}", rr.SeriesLines(names=[m]), static=True)
        if self.links:
            log("world/links", rr.LineStrips2D.from_fields(radii=[0.1 * self.radius], colors=[_pack1(LINK)],
                                                          draw_order=20.0), static=True)
        self._log_world()

    def _log_world(self) -> None:
        w = self.world
        if w is None:
            return
        rr, log = _rr(), self.rec.log
        arena = w.arena_rect()
        if arena is not None:
            x0, y0, x1, y1 = arena
            log("world/arena", rr.Boxes2D(mins=[(x0, y0)], sizes=[(x1 - x0, y1 - y0)], colors=[_pack1(OBSTACLE)],
                                          radii=[2 * self.radius], draw_order=5.0), static=True)
        circles = w.circles()
        if circles:
            c = np.array(circles, np.float32)
            log("world/obstacles/circles", rr.Points2D(c[:, :2], radii=c[:, 2], colors=[_pack1(OBSTACLE)],
                                                       draw_order=10.0), static=True)
        rects = w.rectangles()
        if rects:
            r = np.array(rects, np.float32)
            log("world/obstacles/rects", rr.Boxes2D(mins=r[:, :2], sizes=r[:, 2:] - r[:, :2],
                                                    colors=[_pack1(OBSTACLE)], draw_order=10.0), static=True)
        lights = w.light_sources()
        if lights:
            s = np.array(lights, np.float32)  # kind, x, y, r, level
            alpha = np.rint(np.clip(s[:, 4], 0, 1) * 90 + 20).astype(np.uint32)
            fill = np.array([_pack1(LIGHT)], np.uint32) & np.uint32(0xFFFFFF00) | alpha
            kinds = ["disk" if k == 0 else "point" for k in s[:, 0]]
            log("world/lights", rr.Points2D(s[:, 1:3], radii=s[:, 3], colors=fill, draw_order=1.0), static=True)
            log("world/lights/outline", rr.Ellipses2D(centers=s[:, 1:3], half_sizes=np.repeat(s[:, 3:4], 2, axis=1),
                                                      colors=[_pack1(LIGHT)], labels=[f"{k} {v:g}" for k, v in
                                                                                      zip(kinds, s[:, 4])],
                                                      draw_order=2.0), static=True)

    # each round

    def due(self, swarm: Any) -> bool:
        """Whether record(swarm) would record now."""
        return not self.rounds or int(swarm.round) - self.rounds[-1] >= self.every

    def record(self, swarm: Any, force: bool = False) -> bool:
        """Log the swarm's current state if it is due (or force). Returns whether it logged."""
        if self._closed:
            raise RecordingError("this recording is closed")
        rnd = int(swarm.round)
        if not (force or self.due(swarm)) or (self.rounds and self.rounds[-1] == rnd):
            return False
        start = time.perf_counter()
        rr, n, rec = _rr(), self.n, self.rec
        index = [rr.TimeColumn("round", sequence=[rnd]), rr.TimeColumn("time", duration=[float(swarm.time)])]

        def send(entity: str, columns: Any, rows: int) -> None:
            rr.send_columns(entity, indexes=index, columns=columns.partition([rows]), recording=rec)

        # copies: rerun keeps the arrays it is given and serialises them later, while the swarm's
        # are views that the next round overwrites
        pos = np.array(swarm.positions, np.float32)
        send("world/robots", rr.Points2D.columns(positions=pos, colors=led_colours(swarm.rgb)), n)
        vel = np.asarray(swarm.velocity, np.float32)
        moving = bool(vel.any())
        if moving or self._moving:
            h = np.asarray(getattr(swarm, "heading", np.zeros(n)), np.float32)
            c, s = np.cos(h), np.sin(h)
            world_vel = np.stack([vel[:, 0] * c - vel[:, 1] * s, vel[:, 0] * s + vel[:, 1] * c], axis=1)
            send("world/robots/velocity", rr.Arrows2D.columns(origins=pos, vectors=world_vel), n)
        self._moving = moving
        alive = live(swarm)
        failed = np.flatnonzero(~alive)
        send("world/robots/failed", rr.Points2D.columns(positions=pos[failed]), len(failed))
        rr.send_columns("plots/failed", indexes=index, columns=rr.Scalars.columns(scalars=[float(len(failed))]),
                        recording=rec)
        if self.links:
            pairs = swarm.links()  # the world's own grid, as the robots measure
            strips = _strips(pos[pairs[alive[pairs[:, 0]] & alive[pairs[:, 1]]]])
            rr.send_columns("world/links", indexes=index, columns=[strips], recording=rec)
        self._field("output", np.asarray(swarm.outputs), pos, index)
        for p in self.probe_names:
            self._field(f"probes/{p}", np.asarray(swarm.probe(p)), pos, index)
        for name, value in metric_values(self.metrics, swarm).items():
            rr.send_columns(f"plots/metrics/{name}", indexes=index,
                            columns=rr.Scalars.columns(scalars=[value]), recording=rec)
        self.rounds.append(rnd)
        self.seconds += time.perf_counter() - start
        return True

    __call__ = record  # a callback for swarm.run(..., every=k, callback=recorder)

    def _field(self, name: str, values: np.ndarray, pos: np.ndarray, index: list[Any]) -> None:
        """A per-robot value: coloured points with the raw values at world/NAME, the summary at plots/NAME."""
        rr = _rr()
        v = values.reshape(self.n, -1)
        stats = summary(v) if v.shape[1] else []
        if stats:
            rr.send_columns(f"plots/{name}", indexes=index, columns=rr.Scalars.columns(scalars=[stats]),
                            recording=self.rec)
        if not self.probes or not v.shape[1]:
            return
        import pyarrow as pa  # rerun's own dependency; an arrow array spares AnyValues a per-value loop

        names = ["value"] if v.shape[1] == 1 else [f"value{k}" for k in range(v.shape[1])]
        columns = [*rr.Points2D.columns(positions=pos, colors=colour_map(v[:, 0])[0]),
                   *(rr.AnyBatchValue.column(name, pa.array(v[:, k].copy())) for k, name in enumerate(names))]
        rr.send_columns(f"world/{name}", indexes=index, columns=rr.ComponentColumnList(columns).partition([self.n]),
                        recording=self.rec)

    def close(self, swarm: Any = None) -> None:
        """Record swarm's latest round if it was not yet, then flush the recording, put the file
        in its place and let go of rerun's stream (and its threads). A write that failed on the
        way is a RecordingError, and then no file is left (an older one at the path stays)."""
        if self._closed:
            return
        try:
            if swarm is not None and (not self.rounds or self.rounds[-1] != int(swarm.round)):
                self.record(swarm, force=True)
            start = time.perf_counter()
            try:
                self.rec.flush()
                self.rec.disconnect()  # the file's footer is written here
                if self.out is not None and not self.out.in_place and not _rr().bindings.check_for_rrd_footer(
                        str(self.out.temp)):  # a writer that failed at the end says nothing
                    raise RuntimeError("the file ends before the recording's footer")
            except RuntimeError as e:
                raise self._write_error(e) from None
            if self.out is not None:
                self.out.commit()
            self.seconds += time.perf_counter() - start
        finally:
            self.discard()

    def discard(self) -> None:
        """Stop recording without keeping the file (close() keeps it): for a run that failed."""
        self._closed = True
        rec, self.rec = getattr(self, "rec", None), None
        if rec is not None:
            try:
                rec.disconnect()
            except RuntimeError:
                pass  # a writer that already failed: its file is dropped below
            del rec
            _release_streams()
        if self.out is not None:
            self.out.discard()

    def __enter__(self) -> Recorder:
        return self

    def __exit__(self, *exc: Any) -> None:
        if exc[0] is None or issubclass(exc[0], (KeyboardInterrupt, BrokenPipeError)):
            self.close()
        else:
            self.discard()


def _output(path: Path) -> Output:
    try:
        return Output(path)
    except OutputError as e:
        raise RecordingError(str(e)) from None


def _release_streams() -> None:
    """Let rerun drop the streams no one refers to any more. The SDK keeps every stream in a list
    of its own and a dropped one in another, "orphaned", until rerun.init or the process's exit
    empties it: a recording's two threads (its batcher, its writer) and its buffers stay till
    then. Its cleanup also unsets the global recording, which is put back as it was."""
    rr = _rr()
    keep = rr.get_global_data_recording()
    try:
        rr.bindings.flush_and_cleanup_orphaned_recordings()
    except RuntimeError:
        pass  # another stream's sink failed to flush: that stream is its owner's to report
    finally:
        rr.set_global_data_recording(keep)


def _series_names(columns: int) -> list[str]:
    stats = ("mean", "min", "max")
    return list(stats) if columns == 1 else [f"{s}[{k}]" for k in range(columns) for s in stats]


# the rerun viewer a recording streams to (spawn=True), and that psc view starts -----------------

HOST = "127.0.0.1"


def rerun_program() -> str:
    """The `rerun` executable of the installed rerun-sdk."""
    spec = importlib.util.find_spec("rerun_cli")
    if spec is not None and spec.origin:
        exe = Path(spec.origin).parent / "rerun"
        if exe.is_file() and os.access(exe, os.X_OK):
            return str(exe)
    for candidate in (Path(sys.executable).parent / "rerun", shutil.which("rerun")):
        if candidate and Path(candidate).is_file():
            return str(candidate)
    raise PscError("the rerun viewer is not installed: pip install 'rerun-sdk==0.41.*'")


def free_port(port: int = 0) -> int:
    """`port` if it is free on HOST (any free port for 0); PscError if it is taken."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        try:
            s.bind((HOST, port))
        except OSError:
            raise PscError(f"port {port} on {HOST} is in use: choose another with --port") from None
        return int(s.getsockname()[1])


def listening(port: int) -> bool:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.settimeout(0.5)
        return s.connect_ex((HOST, port)) == 0


def _spawn_viewer() -> str:
    """Start the installed rerun viewer (on 127.0.0.1, a free port; it outlives the run) and
    return the address to stream to."""
    import subprocess

    if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise RecordingError("no display for a live viewer: record with --rerun PATH and open it with psc view --web")
    try:
        port = free_port(0)
        viewer = subprocess.Popen([rerun_program(), "--bind", HOST, "--port", str(port),
                                   "--hide-welcome-screen", "--expect-data-soon"], stdin=subprocess.DEVNULL,
                                  start_new_session=True)
    except PscError as e:  # no viewer installed, no free port
        raise RecordingError(str(e)) from None
    wait_listening(viewer, (port,), 20, "the rerun viewer")
    return f"rerun+http://{HOST}:{port}/proxy"


def wait_listening(proc: Any, ports: tuple[int, ...], seconds: float, what: str) -> None:
    """Wait until the process `proc` (a viewer just started) listens on every port on HOST;
    RecordingError if it stops first or is not listening within `seconds` (then it is stopped)."""
    deadline = time.monotonic() + seconds
    while not all(listening(p) for p in ports):
        if proc.poll() is not None:
            raise RecordingError(f"{what} stopped at once (exit status {proc.returncode})")
        if time.monotonic() > deadline:
            proc.terminate()
            raise RecordingError(f"{what} did not start within {seconds:g} s")
        time.sleep(0.1)


def verify(path: Path) -> None:
    """That the file at `path` is a whole rerun recording: its footer is there (a file cut short
    has none) and every message of every store in it decodes (a corrupt byte fails lz4 or a CRC).
    RecordingError names the file otherwise. It reads the whole file, as the viewer will, in a
    process of its own: rerun's decoder can abort the process on some corrupt bytes (a Rust
    panic in arrow's reader), and that must be this one line, not psc's end."""
    import subprocess

    env = {**os.environ, "RUST_LOG": "off", "RUST_BACKTRACE": "0"}
    done = subprocess.run([sys.executable, "-c", "import sys; from protoswarm.sim.recording import read_whole; "
                           "sys.exit(read_whole(sys.argv[1]))", str(path)],
                          capture_output=True, text=True, env=env, stdin=subprocess.DEVNULL)
    said = done.stdout.strip().splitlines()
    if done.returncode == 0:
        return
    if done.returncode == 3 and said:
        raise RecordingError(said[-1])
    how = f"signal {-done.returncode}" if done.returncode < 0 else f"exit status {done.returncode}"
    raise RecordingError(f"{path} is corrupt: rerun's decoder crashed on it ({how})")


def read_whole(path: str | Path) -> int:
    """verify's child: 0 if the file reads whole, else 3 with the reason on stdout."""
    try:
        _read_whole(Path(path))
    except RecordingError as e:
        print(e)
        return 3
    return 0


def _read_whole(path: Path) -> None:
    rr = _rr()
    from rerun.chunk import RrdReader

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # rerun's warning for a file without a footer: ours is below
        try:
            whole = rr.bindings.check_for_rrd_footer(str(path))
            reader = RrdReader(path) if whole else None
            if reader is not None:
                for store in [*reader.recordings(), *reader.blueprints()]:
                    for _ in reader.stream(store=store):
                        pass
        except (RuntimeError, ValueError, OSError) as e:
            what = " ".join(str(e).split()).replace(f"Failed to read RRD file at {path}: ", "")
            raise RecordingError(f"{path} is corrupt: {what[:300]}") from None
    if reader is None:
        raise RecordingError(f"{path} is truncated: it ends before the recording's footer (a run that was "
                             "stopped before it closed the file, or a partial copy)")
    if not reader.recordings():
        raise RecordingError(f"{path} holds no recording")


def record(swarm: Any, path: str | Path, rounds: int, every: int = 1, **options: Any) -> Recorder:
    """Run `rounds` rounds of `swarm`, recording its state before the first and every `every`
    rounds after (and the last), to the rerun file `path`. Options as Recorder's."""
    rec = Recorder(swarm, path=path, every=every, **options)
    with rec:  # closed when the rounds are done (or Ctrl-C stops them), dropped on an error
        rec.record(swarm)
        done = 0
        while done < rounds:
            k = min(rec.every, rounds - done)
            swarm.run(k)
            done += k
            rec.record(swarm)
        rec.close(swarm)
    return rec
