"""Swarm: a World of robots running one program, stepped by C over numpy arrays.

Python allocates every array once (sim/engine/world.h says which) and never loops over robots: a run
is a few C calls (ps_world_run, many ticks each), broken only where an event, a callback, a
breakpoint or a trace needs Python between ticks. The arrays are exposed as numpy views;
results are read without copying, and positions, headings, sensors and `alive` may be written
between ticks (they take effect in the next one).

    Swarm(program, World(robots=1000, loss=0.2), seed=1)      # a world
    Swarm(program, positions, comm_range=2.0, period=0.1)     # the older form: a sync world
"""

from __future__ import annotations

import warnings
import weakref
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import ProtoswarmWarning
from ..native import ALIGN, DEFAULT_BUDGET, Program, ffi, lib, ptr, status_name
from .binding import Binding
from .recording import Recorder
from .rules import MAX_TIME, MAX_TIME_US, U32_MAX, FieldError, Number, checked, show
from .world import RUN, World
from .world import select_robots as _robots

TRACE_DTYPE = np.dtype([("time_us", "<u8"), ("seq", "<u4"), ("sender", "<u4"), ("receiver", "<u4"),
                        ("lost", "<u4")])


def _readonly(a: np.ndarray) -> np.ndarray:
    v = a.view()
    v.flags.writeable = False
    return v


def _shape_width(shape: Any) -> int | None:
    if shape in ("num", "sym"):
        return 1
    if isinstance(shape, list):
        widths = [_shape_width(s) for s in shape]
        return None if None in widths else sum(widths)  # type: ignore[arg-type]
    return None


def shaped(row: np.ndarray, shape: Any, symbols: tuple[str, ...] = ()) -> Any:
    """A robot's flat output row as a Python value: a float, a symbol's name, or nested lists."""
    values = [float(x) for x in row]

    def build(s: Any, at: int) -> tuple[Any, int]:
        if s == "sym":
            v = values[at]
            if v.is_integer() and 0 <= v < len(symbols):
                return symbols[int(v)], at + 1
            return v, at + 1
        if s == "num":
            return values[at], at + 1
        out = []
        for sub in s:
            v, at = build(sub, at)
            out.append(v)
        return out, at

    if shape is not None and _shape_width(shape) == len(values):
        return build(shape, 0)[0]
    return values[0] if len(values) == 1 else values


@dataclass
class Stopped:
    """Where a breakpoint stopped a run: the nominal round, the time, the robots where it held."""
    round: int
    time: float
    robots: np.ndarray


class Trace:
    """Messages sent and received by some robots (Swarm.trace). One row per record:
    time (s), round (the message's sequence number: its sender's sends so far), sender,
    receiver (-1 for a send, heard by whoever hears it), values (the export), lost (this receiver
    lost it and used an older one, if any). A receive is recorded at each round of the receiver,
    for each neighbour in range: the newest message that has arrived and, when that was lost,
    each older one down to the one used."""

    def __init__(self, swarm: Swarm, robots: np.ndarray) -> None:
        self.robots = robots
        self._swarm = weakref.ref(swarm)
        self._recs: list[np.ndarray] = []
        self._vals: list[np.ndarray] = []
        self._nexport = max(swarm.program.nexport, 1)
        self.dropped = 0
        self.active = True

    def _add(self, recs: np.ndarray, vals: np.ndarray) -> None:
        self._recs.append(recs)
        self._vals.append(vals)

    def stop(self) -> None:
        s = self._swarm()
        if s is not None and s._trace is self:
            s._stop_trace()
        self.active = False

    def _all(self) -> tuple[np.ndarray, np.ndarray]:
        if not self._recs:
            return np.zeros(0, TRACE_DTYPE), np.zeros((0, self._nexport), np.float32)
        recs, vals = np.concatenate(self._recs), np.concatenate(self._vals)
        order = np.lexsort((recs["lost"], recs["seq"], recs["receiver"], recs["sender"], recs["time_us"]))
        self._recs, self._vals = [recs[order]], [vals[order]]
        return self._recs[0], self._vals[0]

    def __len__(self) -> int:
        return int(sum(len(r) for r in self._recs))

    @property
    def time(self) -> np.ndarray:
        return self._all()[0]["time_us"] * 1e-6

    @property
    def round(self) -> np.ndarray:
        return self._all()[0]["seq"].astype(np.int64)

    @property
    def sender(self) -> np.ndarray:
        return self._all()[0]["sender"].astype(np.int64)

    @property
    def receiver(self) -> np.ndarray:
        r = self._all()[0]["receiver"].astype(np.int64)
        r[r == U32_MAX] = -1
        return r

    @property
    def lost(self) -> np.ndarray:
        return self._all()[0]["lost"] != 0

    @property
    def values(self) -> np.ndarray:
        return self._all()[1]

    @property
    def sends(self) -> np.ndarray:
        """A mask of the send records."""
        return self.receiver < 0


# run()'s lengths: any number of rounds or seconds (fractions too), ending by world.MAX_TIME
LENGTH = Number("a non-negative finite number", lambda x: np.isfinite(x) & (x >= 0))
EVERY = Number("a positive finite number", lambda x: np.isfinite(x) & (x > 0))

# A moving world runs at most this many ticks per C call: its lists can outgrow their arrays (robots
# that gather), and only the host can grow them, between calls; until then rounds query the grid.
LIST_TICKS = 16


class Swarm:
    """Robots of `world` running `program` (.psb bytes or a compiled program).

    Swarm(program, world=None, positions=None, seed=0, **overrides): overrides are World fields.
    Swarm(program, positions, comm_range=..., period=..., ...): the older form, a sync world at
    those positions whose robots do not move (max_speed 0) and face along x (heading 0).
    seed: the run seed (layout, phases, drifts, headings, loss, noise, jitter, event fractions,
    and each robot's random generator, mixed with its id).
    """

    def __init__(self, program: Any, world: Any = None, positions: Any = None, seed: int = 0,
                 **overrides: Any) -> None:
        self.program = program if isinstance(program, Program) else Program(program)
        if world is not None and not isinstance(world, World):
            if positions is not None:
                raise TypeError("give positions either as the second argument or as positions=, not both")
            world, positions = None, world
        if world is None:
            world = World(sync=True, max_speed=0.0, heading="zero") if positions is not None else World()
        world = world.replace(**overrides) if overrides else world
        if positions is not None:
            world = world.replace(layout=positions)
        self.world = world
        self.seed = checked("seed", RUN["seed"], seed)
        self._stuck_said = False
        self._links_cap = 1024  # links() grows it to what the world needs
        try:
            self._build(world)
        except MemoryError as e:  # numpy's says how much one array wanted; this says for what
            raise MemoryError(self._no_memory(world, e)) from None

    def _no_memory(self, world: World, e: MemoryError) -> str:
        n = getattr(self, "n", None) or world.count()
        why = str(e) or "out of memory"
        if not n:
            return f"no memory for the swarm: {why}"
        vm = -(-self.program.vm_size() // ALIGN) * ALIGN
        return (f"no memory for {n:,} robots (their VM states alone take {n * vm / 1e9:.3g} GB, {vm:,} bytes a "
                f"robot; docs/simulator.md has the memory a robot needs): {why}")

    # construction

    def _rng(self, purpose: int) -> np.random.Generator:
        return np.random.default_rng([self.seed, purpose])

    def _build(self, world: World) -> None:
        self.concrete = c = world.resolve(self.seed, DEFAULT_BUDGET)
        self.n = c.n
        self._period_us = c.period_us
        self._trace: Trace | None = None
        self._traced: np.ndarray | None = None
        self.stopped: Stopped | None = None
        self._breakpoint: Callable[[Swarm], Any] | None = None
        self._timeline = list(c.timeline)
        self._presses = np.zeros(self.n, np.int32) if c.buttons else None
        self._binding = b = Binding(self.program, c, self, self._attach, self._refused)
        self._a, self._w = b.arrays, b.struct
        self._probe_widths, self._probe_stride, self._vm_stride = b.probe_widths, b.probe_stride, b.vm_stride
        self.threads = b.threads
        self._apply_due()  # events at time 0

    def _attach(self, binding: Binding) -> None:
        """The robots' machines, for a swarm whose robots are not native VMs (EmulatedSwarm): set
        on the binding's struct and workers before the world starts. A native swarm has none."""

    def _refused(self, status: int) -> Exception:
        """The error for a world that did not start (ps_world_init's status)."""
        return MemoryError(f"the VM refused the swarm's memory: {status_name(status)}")

    def _apply_due(self) -> None:
        now = int(self._w.now_us)
        while self._timeline and self._timeline[0][0] <= now:
            _, _, action, robots = self._timeline.pop(0)
            if action == "fail":
                self._a["alive"][robots] = 0
            elif action in ("revive", "arrive"):
                self.revive(robots)
            else:
                assert self._presses is not None
                np.add.at(self._presses, robots, 1 if action == "press" else -1)
                self._a["button"][robots] = (self._presses[robots] > 0).astype(np.float32)

    # stepping

    def run(self, rounds: float | None = None, seconds: float | None = None, every: float | None = None,
            callback: Callable[[Swarm], Any] | None = None,
            until: Callable[[Swarm], Any] | None = None) -> int:
        """Run `rounds` nominal rounds (the world's mean period each; in a sync world, rounds) or
        `seconds` of simulated time. callback(swarm) is called every `every` rounds (or seconds,
        with seconds=); until(swarm) -> bool or a boolean array over robots stops the run at the
        first tick boundary where it holds (swarm.stopped says where). Returns how many robots'
        latest round has failed."""
        w = self._w
        tick = int(w.tick_us)
        target, unit = self._span(rounds, seconds)
        end_tick = max(int(w.ticks), -(-target // tick))
        every_us = None
        if every is not None or callback is not None:
            span = checked("every", EVERY, 1 if every is None else every) * unit
            if not round(min(span, 2.0 ** 63)) >= 1:  # (a span past the clock's end: no call, as any past the run)
                raise FieldError("every", f"must be at least a microsecond of world time, got {show(every)}")
            every_us = int(round(min(span, 2.0 ** 63)))
        next_call = int(w.now_us) + every_us if every_us is not None else None
        until = until or self._breakpoint
        self.stopped = None
        while int(w.ticks) < end_tick:
            self._apply_due()
            now = int(w.now_us)
            k = end_tick - int(w.ticks)
            if self._timeline:
                k = min(k, max(1, -(-(self._timeline[0][0] - now) // tick)))
            if next_call is not None:
                k = min(k, max(1, -(-(next_call - now) // tick)))
            if until is not None or self._trace is not None:
                k = 1
            elif w.list_pos != ffi.NULL:
                k = min(k, LIST_TICKS)  # lists that outgrow their arrays wait at most this long
            lib.ps_world_run(w, min(k, U32_MAX))  # ps_world_run counts its ticks in 32 bits
            if w.csr_needed > w.csr_cap:
                self._binding.grow_lists(int(w.csr_needed))
            if self._trace is not None:
                self._drain_trace()
            if next_call is not None and int(w.now_us) >= next_call:
                next_call += every_us  # type: ignore[operator]
                callback(self) if callback is not None else None
            if until is not None and self._check(until):
                break
        self._apply_due()
        self._warn_if_stuck()
        return int(w.failed)

    def _warn_if_stuck(self) -> None:
        """Once a swarm: robots that asked to move (mov) in a world whose max_speed is 0, where
        nothing moves them (the older Swarm(program, positions) form makes such a world)."""
        if self._stuck_said or float(self.world.max_speed) > 0 or not np.any(self._a["velocity"]):
            return
        self._stuck_said = True
        warnings.warn(ProtoswarmWarning(
            "robots called mov, but the world's max_speed is 0, so none moves: give max_speed "
            "(Swarm(program, positions, max_speed=0.5), psc sim --max-speed 0.5)"), stacklevel=3)

    def span(self, rounds: float | None = None, seconds: float | None = None) -> float:
        """The world time in seconds a run of `rounds` or `seconds` from now would end at; a
        FieldError naming rounds or seconds when that is not a length or ends beyond the
        simulator's clock (world.MAX_TIME). run() checks it; psc sim asks before it starts."""
        return self._span(rounds, seconds)[0] * 1e-6

    def _span(self, rounds: float | None, seconds: float | None) -> tuple[int, int]:
        """(the end in world microseconds, the run's unit in microseconds: a round or a second)."""
        if (rounds is None) == (seconds is None):
            raise ValueError("give either rounds or seconds")
        now = int(self._w.now_us)
        if rounds is not None:
            name, value, unit = "rounds", rounds, self._period_us
            end = (self.round + checked(name, LENGTH, rounds)) * unit
        else:
            name, value, unit = "seconds", seconds, 1_000_000
            end = now + checked(name, LENGTH, seconds) * 1e6
        if not end <= MAX_TIME_US:  # (inf too: a length beyond even a double)
            of = f" of {unit / 1e6:g} s" if name == "rounds" else ""
            raise FieldError(name, f"must end the run within the simulator's clock, {MAX_TIME:.6g} s of world time "
                             f"(about 285 years): {show(value)} {name}{of} from {now / 1e6:g} s end at "
                             f"{end / 1e6:.6g} s")
        return int(round(end)), unit

    def _check(self, until: Callable[[Swarm], Any]) -> bool:
        held = until(self)
        if isinstance(held, np.ndarray) and held.shape == (self.n,):
            robots = np.flatnonzero(held)
            if not len(robots):
                return False
        elif held:
            robots = np.zeros(0, np.int64)
        else:
            return False
        self.stopped = Stopped(self.round, self.time, robots)
        return True

    def breakpoint(self, condition: Callable[[Swarm], Any] | None) -> None:
        """A condition every later run stops at (as until=); None removes it."""
        self._breakpoint = condition

    def fail(self, robots: Any) -> None:
        """Fail robots now: no rounds, no sends, no moves (their neighbours time them out)."""
        self._a["alive"][_robots(robots, self.n, self._rng(7), "fail")] = 0

    def revive(self, robots: Any) -> None:
        """Reboot robots now: a fresh VM, its first round within one period."""
        for i in _robots(robots, self.n, self._rng(8), "revive"):
            lib.ps_world_reset_robot(self._w, int(i))
            self._a["alive"][i] = 1

    @property
    def round(self) -> int:
        """Nominal rounds elapsed: the time over the world's mean period (in sync, rounds run)."""
        return int(self._w.now_us) // self._period_us

    @property
    def time(self) -> float:
        """Simulated seconds elapsed."""
        return int(self._w.now_us) * 1e-6

    @property
    def ticks(self) -> int:
        return int(self._w.ticks)

    @property
    def tick(self) -> float:
        return int(self._w.tick_us) * 1e-6

    # tracing

    def trace(self, robots: Any) -> Trace:
        """Record every message these robots send and receive from now on (Trace)."""
        if self._trace is not None:
            self._stop_trace()
        ids = _robots(robots, self.n, self._rng(9), "trace")
        flags = np.zeros(self.n, np.uint8)
        flags[ids] = 1
        self._traced = flags
        cap = 2 * (self.nbr_capacity + 2) * (int(self._w.history) + 1) * max(len(ids), 1) + 64
        cap = min(cap, 1 << 22)
        nexport = max(self.program.nexport, 1)
        for k, arrays in enumerate(self._binding.worker_arrays):
            arrays["trace"] = np.zeros(cap, TRACE_DTYPE)
            arrays["trace_values"] = np.zeros((cap, nexport), np.float32)
            wk = self._binding.workers[k]
            wk.trace = ptr("ps_trace_rec *", arrays["trace"])
            wk.trace_values = ptr("float *", arrays["trace_values"])
            wk.trace_cap, wk.trace_len, wk.trace_dropped = cap, 0, 0
        self._w.traced = ptr("uint8_t *", flags)
        self._trace = Trace(self, ids)
        return self._trace

    def _drain_trace(self) -> None:
        assert self._trace is not None
        for k, arrays in enumerate(self._binding.worker_arrays):
            wk = self._binding.workers[k]
            m = int(wk.trace_len)
            if m:
                self._trace._add(arrays["trace"][:m].copy(), arrays["trace_values"][:m].copy())
            self._trace.dropped += int(wk.trace_dropped)
            wk.trace_len, wk.trace_dropped = 0, 0

    def _stop_trace(self) -> None:
        self._drain_trace()
        self._w.traced = ffi.NULL
        for k in range(self.threads):
            self._binding.workers[k].trace = ffi.NULL
        self._trace.active = False  # type: ignore[union-attr]
        self._trace = None

    # results and pokes, as numpy views

    @property
    def positions(self) -> np.ndarray:
        """(N, 2) float32, writable: move robots between ticks."""
        return self._a["pos"]

    @property
    def heading(self) -> np.ndarray:
        """(N,) radians, writable: each robot's frame (nbr-vec, nbr-heading, mov) is the world's turned
        by it; with the world's turn_rate the robots turn it themselves, kept in [-pi, pi)."""
        return self._a["heading"]

    @property
    def light(self) -> np.ndarray:
        """(N,) writable; recomputed every tick from the world's lights when it has any."""
        return self._a["light"]

    @property
    def button(self) -> np.ndarray:
        return self._a["button"]

    @property
    def bump(self) -> np.ndarray:
        return self._a["bump"]

    @property
    def alive(self) -> np.ndarray:
        """(N,) uint8, writable: 0 pauses a robot (no rounds, sends or moves), 1 resumes it."""
        return self._a["alive"]

    @property
    def outputs(self) -> np.ndarray:
        """(N, out_width) float32: each robot's output in its latest round."""
        return _readonly(self._a["outputs"])

    @property
    def rgb(self) -> np.ndarray:
        return _readonly(self._a["rgb"])

    @property
    def velocity(self) -> np.ndarray:
        """(N, 2) writable: each robot's velocity goal (robot frame, m/s), as (mov) last set it."""
        return self._a["velocity"]

    @property
    def status(self) -> np.ndarray:
        """(N,) int32 ps_status of each robot's latest round (0 = PS_OK; see status_name)."""
        return _readonly(self._a["status"])

    @property
    def pc(self) -> np.ndarray:
        return _readonly(self._a["pc"])

    @property
    def probes(self) -> np.ndarray:
        """(N, probe columns): every probe's values side by side (probe() picks one)."""
        return _readonly(self._a["probes"])

    @property
    def failed(self) -> int:
        return int(np.count_nonzero(self._a["status"]))

    @property
    def process_drops(self) -> int:
        """Processes (spawn) the robots refused for want of room in their tables, during the run."""
        return int(self._w.process_drops)

    @property
    def failed_rounds(self) -> int:
        """Robot-rounds that failed (any status but PS_OK) since the swarm was made: a round that
        failed once counts here though the robot's latest one ran (failed counts only those)."""
        return int(self._w.failed_rounds)

    def errors(self) -> dict[str, int]:
        """How many robots' latest round ended in each error status."""
        codes, counts = np.unique(self._a["status"][self._a["status"] != 0], return_counts=True)
        return {status_name(int(c)): int(k) for c, k in zip(codes, counts)}

    @property
    def nbr_capacity(self) -> int:
        return int(self._w.nbr_capacity)

    @property
    def probe_names(self) -> list[str]:
        return self.program.probe_names()

    def probe(self, name_or_id: str | int) -> np.ndarray:
        """(N, width) values of a probe (by name from the debug section, or by id); NaN until set."""
        if isinstance(name_or_id, str):
            names = self.probe_names
            if name_or_id not in names:
                raise KeyError(f"no probe named {name_or_id!r} (the program's probes: {', '.join(names) or 'none'})")
            pid = names.index(name_or_id)
        else:
            if not isinstance(name_or_id, (int, np.integer)) or isinstance(name_or_id, (bool, np.bool_)):
                raise TypeError(f"a probe is a name or an id (an int), got {show(name_or_id)}")
            pid = int(name_or_id)
            if not 0 <= pid < self.program.nprobe:
                raise KeyError(f"no probe {pid}: the program has {self.program.nprobe}")
        off = int(self._a["probe_offset"][pid])
        return _readonly(self._a["probes"][:, off:off + self._probe_widths[pid]])

    def robot(self, i: Any) -> int:
        """i as a robot id: an int from 0 to n - 1 (TypeError for anything but an int, IndexError
        naming the count for one out of range: -1 is no robot, as it is no id)."""
        if not isinstance(i, (int, np.integer)) or isinstance(i, (bool, np.bool_)):
            raise TypeError(f"a robot id is a whole number (an int), got {show(i)}")
        if not 0 <= i < self.n:
            raise IndexError(f"no robot {show(i)}: the swarm has {self.n} robots (ids 0..{self.n - 1})")
        return int(i)

    def value(self, i: int) -> Any:
        """Robot i's output shaped as the program's output (debug section), for printing."""
        debug = self.program.debug
        i = self.robot(i)
        return shaped(self._a["outputs"][i], debug.output if debug else None, debug.symbols if debug else ())

    def record(self, path: str | None = None, *, spawn: bool = False, every: int = 1, **options: Any) -> Any:
        """Start a rerun recording of this swarm (sim/recording.py; docs/recording.md), logging its
        state now. Pass it as the callback of run, then close it:

            rec = swarm.record("run.rrd", every=5)
            swarm.run(rounds=100, every=1, callback=rec)
            rec.close(swarm)
        """
        rec = Recorder(self, path=path, spawn=spawn, every=every, **options)
        rec.record(self)
        return rec

    def neighbours(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        """Robot i's neighbours by position now (indices ascending, up to nbr_capacity) and ranges."""
        i = self.robot(i)
        cap = max(self.nbr_capacity, 1)
        idx, rng = np.zeros(cap, np.uint32), np.zeros(cap, np.float32)
        m = lib.ps_world_neighbours(self._w, i, ptr("uint32_t *", idx), ptr("float *", rng), self.nbr_capacity)
        return idx[:m].copy(), rng[:m].copy()

    def links(self) -> np.ndarray:
        """(M, 2) int64 pairs i < j of live robots within comm_range of each other now, by position
        (what the world's grid finds, in float32 as the robots measure; ascending i, then j)."""
        n = self.n
        idx, d2 = np.zeros(max(n, 1), np.uint32), np.zeros(max(n, 1), np.float32)
        cap = self._links_cap
        while True:
            pairs = np.zeros((max(cap, 1), 2), np.uint32)
            m = int(lib.ps_world_links(self._w, ptr("uint32_t *", pairs), cap, ptr("uint32_t *", idx),
                                       ptr("float *", d2)))
            if m <= cap:
                return pairs[:m].astype(np.int64)
            cap = self._links_cap = m + m // 8

    def memory_per_robot(self) -> int:
        """Bytes of VM state per robot (its ps_vm, padded to the alignment)."""
        return self._vm_stride

    def memory_breakdown(self) -> dict[str, float]:
        """Host bytes per robot by part: vm, radio (history ring), neighbours (grid and lists),
        world (every other per-robot array), threads (scratch and tables, shared), total."""
        n = self.n
        a = self._a
        parts = {"vm": a["vm_mem"].nbytes, "radio": a["msg"].nbytes + a["pub"].nbytes + a["pub_sent"].nbytes,
                 "neighbours": sum(a[k].nbytes for k in ("cell_start", "order", "cell_of", "csr_start", "csr_list",
                                                         "csr_range", "grid_pos")),
                 "threads": sum(x.nbytes for arrays in self._binding.worker_arrays for x in arrays.values())}
        parts["world"] = sum(x.nbytes for x in a.values()) - sum(parts[k] for k in ("vm", "radio", "neighbours"))
        out = {k: v / n for k, v in parts.items()}
        out["total"] = self.nbytes / n
        return out

    @property
    def nbytes(self) -> int:
        """All the host memory of the swarm: VM states, rings, neighbour lists, every array."""
        arrays = [*self._a.values(), *(x for arrays in self._binding.worker_arrays for x in arrays.values())]
        return int(sum(a.nbytes for a in arrays))
