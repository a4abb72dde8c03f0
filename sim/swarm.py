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

import math
import os
import warnings
import weakref
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..compiler.opcodes import table
from ..errors import ProtoswarmWarning
from ..native import ALIGN, DEFAULT_BUDGET, Program, ffi, lib, ptr, status_name
from ..native import aligned_zeros as _aligned
from .recording import Recorder
from .world import MAX_NBR_CAPACITY, MAX_TIME, MAX_TIME_US, RUN, FieldError, Number, World, checked, show
from .world import select_robots as _robots

U32_MAX = 0xFFFFFFFF
MIN_ROBOTS_PER_THREAD = 32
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


def _us(seconds: float) -> int:
    """Seconds as whole microseconds (World's rules keep the C's 32-bit ones in range)."""
    return int(round(float(seconds) * 1e6))


def _uses(prog: Program) -> int:
    """Which neighbour columns (PS_USES_*) the program's code reads."""
    t = table()
    code, pc, uses = prog.code, 0, 0
    flags = {"FRANGE": lib.PS_USES_RANGE, "FVEC": lib.PS_USES_VEC, "FLAG": lib.PS_USES_LAG,
             "FHEADING": lib.PS_USES_HEADING}
    while pc < len(code):  # verified code is a run of whole instructions, fused ones by their parts
        op = t.first(code[pc])
        uses |= flags.get(op.name, 0)
        pc += op.size
    return uses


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
        prog = self.program
        pos = world.positions(self.seed)
        n = pos.shape[0]
        world.validate(n)  # each field is checked as it is set; these join fields, for this count
        self.n = n
        sync = world.sync
        period = world.per_robot("period", n)
        self._period_us = max(1, int(round(float(period.mean()) * 1e6)))
        tick = (float(period[0]) if sync else
                world.tick if world.tick is not None else float(period.min()) / 4)
        tick_us = max(1, _us(tick))
        if sync:
            phase = np.zeros(n)
            jitter = np.zeros(n)
            drift = np.zeros(n)
            loss = growth = noise = 0.0
            delay_us = 0
        else:
            if isinstance(world.phase, str):
                phase = self._rng(1).uniform(0, 1, n) * period if world.phase == "random" else np.zeros(n)
            else:
                phase = world.per_robot("phase", n)
            jitter = world.per_robot("jitter", n)
            if np.ndim(world.drift) == 0:
                d = float(world.drift)
                drift = self._rng(2).uniform(-d, d, n) if d else np.zeros(n)
            else:
                drift = world.per_robot("drift", n)
            loss, growth, noise = world.loss, world.loss_growth, world.noise
            delay_us = _us(world.delay)
        timeout = world.timeout if world.timeout is not None else float(period.max()) * (1 if sync else 3)
        timeout_us = min(_us(timeout), U32_MAX)
        if world.history is not None:
            history = world.history
        else:  # enough messages to cover the timeout and the delay at the fastest rate
            shortest = float((period * (1 - jitter) / (1 + drift)).min()) * 1e6
            history = 1 if sync else min(64, max(2, math.ceil((timeout_us + delay_us) / max(shortest, 1.0)) + 1))
        budget = DEFAULT_BUDGET if world.budget is None else world.budget
        radius, max_speed = world.radius, world.max_speed
        threads = world.threads if world.threads is not None else (os.cpu_count() or 1)
        threads = max(1, min(threads, n // MIN_ROBOTS_PER_THREAD))

        a: dict[str, np.ndarray] = {}  # every array C sees, kept alive here
        a["pos"] = pos
        a["grid_pos"] = np.zeros_like(pos)
        if isinstance(world.heading, str):
            a["heading"] = (self._rng(3).uniform(-np.pi, np.pi, n) if world.heading == "random"
                            else np.zeros(n)).astype(np.float32)
        else:
            a["heading"] = world.per_robot("heading", n).astype(np.float32)
        for name in ("light", "button", "bump"):
            a[name] = np.zeros(n, np.float32)
        a["alive"] = np.ones(n, np.uint8)
        a["period"] = period.astype(np.float32)
        a["jitter"] = jitter.astype(np.float32)
        a["drift"] = drift.astype(np.float32)
        a["next_us"] = np.round(phase * 1e6).astype(np.uint64)
        a["outputs"] = np.zeros((n, prog.out_width), np.float32)
        a["rgb"] = np.zeros((n, 3), np.float32)
        a["velocity"] = np.zeros((n, 2), np.float32)
        widths = prog.probe_widths()
        self._probe_widths = widths
        a["probe_width"] = np.array(widths or [0], np.uint32)
        a["probe_offset"] = np.array(np.cumsum([0, *widths])[:-1] if widths else [0], np.uint32)
        self._probe_stride = int(sum(widths))
        a["probes"] = np.full((n, max(self._probe_stride, 1)), np.nan, np.float32)
        a["status"] = np.zeros(n, np.int32)
        a["pc"] = np.zeros(n, np.uint32)
        a["drops"] = np.zeros(n, np.uint32)
        msg_stride = int(lib.ps_world_msg_stride(history, prog.nexport))
        a["msg"] = _aligned(n * msg_stride)
        a["pub"] = np.zeros((n, max(prog.nexport, 1)), np.float32)
        a["pub_sent"] = np.zeros(n, np.int64)
        cap_cells = min(max(2 * n, 16), U32_MAX - 1)
        a["cell_start"] = np.zeros(cap_cells + 1, np.uint32)
        a["order"] = np.zeros(n, np.uint32)
        a["cell_of"] = np.zeros(n, np.uint32)
        a["csr_start"] = np.zeros(n + 1, np.uint32)
        self._vm_stride = -(-prog.vm_size() // ALIGN) * ALIGN
        if n * (self._vm_stride + msg_stride) >= 1 << 62:
            raise MemoryError("too many robots")
        a["vm_mem"] = _aligned(n * self._vm_stride)
        arena = world.arena_rect()
        a["circles"] = np.array(world.circles() or [(0, 0, 0)], np.float32)
        a["rects"] = np.array(world.rectangles() or [(0, 0, 0, 0)], np.float32)
        a["lights"] = np.array(world.light_sources() or [(0, 0, 0, 1, 0)], np.float32)
        scripts = world.scripts(n)
        for robot, path in scripts:  # a scripted robot starts at its first waypoint
            pos[robot] = path[0, 1:]
        if scripts:
            a["drive_robot"] = np.array([robot for robot, _ in scripts], np.uint32)
            a["drive_start"] = np.cumsum([0] + [len(path) for _, path in scripts]).astype(np.uint32)
            a["drive_path"] = np.ascontiguousarray(np.concatenate([path for _, path in scripts]), np.float32)
            a["driven"] = np.zeros(n, np.uint8)
            a["driven"][a["drive_robot"]] = 1
        moving = max_speed > 0 or bool(scripts)
        if moving:  # motion.c's proposed moves, and how far each turns aside
            a["goal"] = np.zeros((n, 2), np.float32)
            a["avoid"] = np.zeros((n, 2), np.float32)
        if moving and radius > 0:  # contact's own grid, of cells as wide as a contact reaches
            for name in ("cell_start", "order", "cell_of"):
                a[f"contact_{name}"] = np.zeros_like(a[name])
        skin = (world.comm_range / 5 if world.skin is None else float(world.skin)) if moving else 0.0
        if skin > 0:  # the moving world's lists (Verlet lists): where the robots were, binned
            a["list_pos"] = np.zeros((n, 2), np.float32)
            for name in ("cell_start", "order", "cell_of"):
                a[f"list_{name}"] = np.zeros_like(a[name])
        self._a = a

        w = ffi.new("ps_world *")
        w.prog = prog.c
        w.n = n
        w.vm_stride = self._vm_stride
        w.budget = budget
        w.seed = self.seed
        w.tick_us = tick_us
        w.comm_range = world.comm_range
        w.loss, w.loss_growth, w.noise = loss, growth, noise
        w.delay_us, w.timeout_us = delay_us, timeout_us
        w.history, w.msg_stride = history, msg_stride
        w.radius, w.max_speed, w.turn_rate = radius, max_speed, world.turn_rate
        if arena is not None:
            w.has_arena = 1
            for k in range(4):
                w.arena[k] = arena[k]
        w.ncircles, w.nrects, w.nlights = len(world.circles()), len(world.rectangles()), len(world.light_sources())
        if "goal" in a:
            w.goal = ptr("float *", a["goal"])
            w.avoid = ptr("float *", a["avoid"])
        if scripts:
            w.ndriven = len(scripts)
            w.drive_robot = ptr("uint32_t *", a["drive_robot"])
            w.drive_start = ptr("uint32_t *", a["drive_start"])
            w.drive_path = ptr("float *", a["drive_path"])
            w.driven = ptr("uint8_t *", a["driven"])
        for name in ("vm_mem", "msg", "alive"):
            setattr(w, name, ptr("uint8_t *", a[name]))
        for name in ("pos", "grid_pos", "heading", "light", "button", "bump", "outputs", "rgb", "velocity",
                     "probes", "period", "jitter", "drift", "circles", "rects", "lights"):
            setattr(w, name, ptr("float *", a[name]))
        for name in ("probe_offset", "probe_width", "pc", "drops", "csr_start"):
            setattr(w, name, ptr("uint32_t *", a[name]))
        w.next_us = ptr("uint64_t *", a["next_us"])
        w.pub = ptr("float *", a["pub"])
        w.pub_sent = ptr("int64_t *", a["pub_sent"])
        w.uses = _uses(prog)
        w.status = ptr("int32_t *", a["status"])
        w.probe_stride = self._probe_stride
        w.grid.cap_cells = cap_cells
        for name in ("cell_start", "order", "cell_of"):
            setattr(w.grid, name, ptr("uint32_t *", a[name]))
        a["grid_at"] = np.zeros((n, 2), np.float32)  # positions in the grid's order: queries read them in a row
        w.grid.at = ptr("float *", a["grid_at"])
        if "contact_cell_start" in a:
            w.contact_grid.cap_cells = cap_cells
            for name in ("cell_start", "order", "cell_of"):
                setattr(w.contact_grid, name, ptr("uint32_t *", a[f"contact_{name}"]))
        w.skin = skin
        if skin > 0:
            w.list_pos = ptr("float *", a["list_pos"])
            w.list_grid.cap_cells = cap_cells
            for name in ("cell_start", "order", "cell_of"):
                setattr(w.list_grid, name, ptr("uint32_t *", a[f"list_{name}"]))
            a["list_at"] = np.zeros((n, 2), np.float32)
            w.list_grid.at = ptr("float *", a["list_at"])
        self._w = w

        pool = ffi.NULL  # first: the neighbour count runs on its threads
        if threads > 1:
            pool = lib.ps_pool_create(threads)
            if pool == ffi.NULL:
                threads = 1
            else:
                weakref.finalize(self, lib.ps_pool_destroy, pool)
        w.pool = pool
        most = int(lib.ps_world_max_degree(w, total := ffi.new("uint64_t *")))
        r = world.comm_range
        reach = ((r + skin) / r) ** 2 if skin > 0 and r > 0 and math.isfinite((r + skin) / r) else 1
        self._grow_csr(int(total[0] * reach))  # a moving world's lists reach comm_range + skin
        nbr_capacity = world.nbr_capacity if world.nbr_capacity is not None else min(max(1, most), MAX_NBR_CAPACITY)
        w.nbr_capacity = nbr_capacity

        self.threads = threads
        self._workers = ffi.new("ps_worker[]", threads)
        self._worker_arrays = [self._make_worker(self._workers[k], nbr_capacity) for k in range(threads)]
        w.workers = self._workers
        w.nworkers = threads
        self._trace: Trace | None = None
        self._traced: np.ndarray | None = None
        self.stopped: Stopped | None = None
        self._breakpoint: Callable[[Swarm], Any] | None = None
        self._timeline = self._events(world)
        self._attach(w)
        st = lib.ps_world_init(w)
        if st != lib.PS_OK:
            raise self._refused(st)
        lib.ps_world_lists(w)  # the first round reads lists, not the grid
        self._apply_due()  # events at time 0, and the absent arrivals

    def _attach(self, w: Any) -> None:
        """The robots' machines, for a swarm whose robots are not native VMs (EmulatedSwarm):
        set on the world (and its workers) before it starts. A native swarm has none."""

    def _refused(self, status: int) -> Exception:
        """The error for a world that did not start (ps_world_init's status)."""
        return MemoryError(f"the VM refused the swarm's memory: {status_name(status)}")

    def _make_worker(self, wk: Any, cap: int) -> dict[str, np.ndarray]:
        size = self.program.scratch_size(cap)
        mem = _aligned(size)
        wk.scratch = lib.ps_scratch_init(ptr("void *", mem), size, self.program.c, cap)
        if wk.scratch == ffi.NULL:
            raise MemoryError("the VM refused the scratch memory")
        k = max(cap, 1)
        arrays = {"scratch": mem, "nbr_index": np.zeros(k, np.uint32), "nbr_exports": np.zeros(k, np.uintp)}
        wk.nbr_index = ptr("uint32_t *", arrays["nbr_index"])
        wk.nbr_exports = ptr("const float **", arrays["nbr_exports"])
        for name in ("nbr_range", "nbr_vec_x", "nbr_vec_y", "nbr_lag", "nbr_heading", "nbr_d2"):
            arrays[name] = np.zeros(k, np.float32)
            setattr(wk, name, ptr("float *", arrays[name]))
        return arrays

    def _grow_csr(self, needed: int) -> None:
        cap = min(needed + needed // 8 + 16, U32_MAX)
        if needed > U32_MAX:
            cap = 16  # lists that do not fit in 32-bit offsets: the grid path only
        self._a["csr_list"] = np.zeros(cap, np.uint32)
        self._a["csr_range"] = np.zeros(cap, np.float32)
        self._w.csr_list = ptr("uint32_t *", self._a["csr_list"])
        self._w.csr_range = ptr("float *", self._a["csr_range"])
        if self._w.uses & lib.PS_USES_VEC:  # still robots' vectors, turned once at the lists' build
            for name in ("csr_vec_x", "csr_vec_y"):
                self._a[name] = np.zeros(cap, np.float32)
                setattr(self._w, name, ptr("float *", self._a[name]))
            if "list_heading" not in self._a:
                self._a["list_heading"] = np.zeros(self.n, np.float32)
                self._w.list_heading = ptr("float *", self._a["list_heading"])
        self._w.csr_cap = cap
        self._w.csr_needed = 0 if needed <= U32_MAX else needed

    def _events(self, world: World) -> list[tuple[int, int, str, np.ndarray]]:
        """The schedule, sorted: (time_us, order, action, robots); arrivals start absent."""
        out: list[tuple[int, int, str, np.ndarray]] = []
        for k, (t, action, spec) in enumerate(world.events):
            robots = _robots(spec, self.n, self._rng(100 + k), f"event {k}")
            if action == "arrive":
                self._a["alive"][robots] = 0
            out.append((_us(t), len(out), action, robots))
        for k, (t, duration, spec) in enumerate(world.buttons):
            robots = _robots(spec, self.n, self._rng(200 + k), f"button press {k}")
            start = _us(t)
            out.append((start, len(out), "press", robots))
            out.append((start + _us(duration), len(out), "release", robots))
        self._presses = np.zeros(self.n, np.int32) if world.buttons else None
        return sorted(out, key=lambda e: (e[0], e[1]))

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
                self._grow_csr(int(w.csr_needed))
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
        for k, arrays in enumerate(self._worker_arrays):
            arrays["trace"] = np.zeros(cap, TRACE_DTYPE)
            arrays["trace_values"] = np.zeros((cap, nexport), np.float32)
            wk = self._workers[k]
            wk.trace = ptr("ps_trace_rec *", arrays["trace"])
            wk.trace_values = ptr("float *", arrays["trace_values"])
            wk.trace_cap, wk.trace_len, wk.trace_dropped = cap, 0, 0
        self._w.traced = ptr("uint8_t *", flags)
        self._trace = Trace(self, ids)
        return self._trace

    def _drain_trace(self) -> None:
        assert self._trace is not None
        for k, arrays in enumerate(self._worker_arrays):
            wk = self._workers[k]
            m = int(wk.trace_len)
            if m:
                self._trace._add(arrays["trace"][:m].copy(), arrays["trace_values"][:m].copy())
            self._trace.dropped += int(wk.trace_dropped)
            wk.trace_len, wk.trace_dropped = 0, 0

    def _stop_trace(self) -> None:
        self._drain_trace()
        self._w.traced = ffi.NULL
        for k in range(self.threads):
            self._workers[k].trace = ffi.NULL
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
                raise KeyError(f"no probe named {name_or_id!r} (probes: {', '.join(names) or 'none'})")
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
                 "threads": sum(x.nbytes for arrays in self._worker_arrays for x in arrays.values())}
        parts["world"] = sum(x.nbytes for x in a.values()) - sum(parts[k] for k in ("vm", "radio", "neighbours"))
        out = {k: v / n for k, v in parts.items()}
        out["total"] = self.nbytes / n
        return out

    @property
    def nbytes(self) -> int:
        """All the host memory of the swarm: VM states, rings, neighbour lists, every array."""
        arrays = [*self._a.values(), *(x for arrays in self._worker_arrays for x in arrays.values())]
        return int(sum(a.nbytes for a in arrays))
