"""The engine binding: a concrete world (sim/concrete.py) marshalled into the C engine's
`ps_world` (sim/engine/world.h) and the arrays it points at, allocated once.

Swarm (sim/swarm.py) runs and observes; this owns the C side: the struct, every array C reads or
writes (kept alive here), the thread pool, the workers' scratch, and the neighbour lists that
only the host can grow. A swarm whose robots are not native VMs (EmulatedSwarm) gets, before the
world starts, this binding's subclass interface: `struct`, `workers`, `worker_arrays` and
`concrete`, and nothing else of it.
"""

from __future__ import annotations

import math
import weakref
from collections.abc import Callable
from typing import Any

import numpy as np

from ..compiler.opcodes import table
from ..native import ALIGN, Program, ffi, lib, ptr
from ..native import aligned_zeros as _aligned
from .concrete import Concrete
from .rules import U32_MAX
from .world import MAX_NBR_CAPACITY


def uses(prog: Program) -> int:
    """Which neighbour columns (PS_USES_*) the program's code reads."""
    t = table()
    code, pc, out = prog.code, 0, 0
    flags = {"FRANGE": lib.PS_USES_RANGE, "FVEC": lib.PS_USES_VEC, "FLAG": lib.PS_USES_LAG,
             "FHEADING": lib.PS_USES_HEADING}
    while pc < len(code):  # verified code is a run of whole instructions, fused ones by their parts
        op = t.first(code[pc])
        out |= flags.get(op.name, 0)
        pc += op.size
    return out


class Binding:
    """`Binding(program, concrete, owner, attach, refused)`: the C world of `concrete`, started.

    owner: the object whose lifetime the thread pool follows (the Swarm). attach(binding), if
    given, is called once the struct and the workers exist and before the world starts: the
    place to set machines on them (EmulatedSwarm). refused(status) makes the error for a world
    that did not start."""

    def __init__(self, program: Program, c: Concrete, owner: Any, attach: Callable[[Binding], None] | None,
                 refused: Callable[[int], Exception]) -> None:
        self.program, self.concrete, self.n = program, c, c.n
        n = c.n
        self.probe_widths = program.probe_widths()
        self.probe_stride = int(sum(self.probe_widths))
        self.vm_stride = -(-program.vm_size() // ALIGN) * ALIGN
        self.msg_stride = int(lib.ps_world_msg_stride(c.history, program.nexport))
        if n * (self.vm_stride + self.msg_stride) >= 1 << 62:
            raise MemoryError("too many robots")
        self.cap_cells = min(max(2 * n, 16), U32_MAX - 1)
        self.arrays = self._arrays()
        self.struct = w = self._struct()
        pool = ffi.NULL  # first: the neighbour count runs on its threads
        threads = c.threads
        if threads > 1:
            pool = lib.ps_pool_create(threads)
            if pool == ffi.NULL:
                threads = 1
            else:
                weakref.finalize(owner, lib.ps_pool_destroy, pool)
        w.pool = pool
        most = int(lib.ps_world_max_degree(w, total := ffi.new("uint64_t *")))
        r = c.comm_range
        reach = ((r + c.skin) / r) ** 2 if c.skin > 0 and r > 0 and math.isfinite((r + c.skin) / r) else 1
        self.grow_lists(int(total[0] * reach))  # a moving world's lists reach comm_range + skin
        w.nbr_capacity = c.nbr_capacity if c.nbr_capacity is not None else min(max(1, most), MAX_NBR_CAPACITY)
        self.threads = threads
        self.workers = ffi.new("ps_worker[]", threads)
        self.worker_arrays = [self._worker(self.workers[k], int(w.nbr_capacity)) for k in range(threads)]
        w.workers = self.workers
        w.nworkers = threads
        self.arrays["alive"][c.absent] = 0  # after the neighbour count: a capacity for when they arrive
        if attach is not None:
            attach(self)
        st = lib.ps_world_init(w)
        if st != lib.PS_OK:
            raise refused(st)
        lib.ps_world_lists(w)  # the first round reads lists, not the grid

    def _arrays(self) -> dict[str, np.ndarray]:
        """Every array C sees: the robots' state, their VMs' memory, the radio's rings, the grids."""
        c, prog, n = self.concrete, self.program, self.n
        a: dict[str, np.ndarray] = {"pos": c.positions, "grid_pos": np.zeros_like(c.positions), "heading": c.heading}
        for name in ("light", "button", "bump"):
            a[name] = np.zeros(n, np.float32)
        a["alive"] = np.ones(n, np.uint8)  # the robots that arrive later leave once the capacity is known
        a["period"] = c.period.astype(np.float32)
        a["jitter"] = c.jitter.astype(np.float32)
        a["drift"] = c.drift.astype(np.float32)
        a["next_us"] = np.round(c.phase * 1e6).astype(np.uint64)
        a["outputs"] = np.zeros((n, prog.out_width), np.float32)
        a["rgb"] = np.zeros((n, 3), np.float32)
        a["velocity"] = np.zeros((n, 2), np.float32)
        widths = self.probe_widths
        a["probe_width"] = np.array(widths or [0], np.uint32)
        a["probe_offset"] = np.array(np.cumsum([0, *widths])[:-1] if widths else [0], np.uint32)
        a["probes"] = np.full((n, max(self.probe_stride, 1)), np.nan, np.float32)
        a["status"] = np.zeros(n, np.int32)
        a["pc"] = np.zeros(n, np.uint32)
        a["drops"] = np.zeros(n, np.uint32)
        a["msg"] = _aligned(n * self.msg_stride)
        a["pub"] = np.zeros((n, max(prog.nexport, 1)), np.float32)
        a["pub_sent"] = np.zeros(n, np.int64)
        a["cell_start"] = np.zeros(self.cap_cells + 1, np.uint32)
        a["order"] = np.zeros(n, np.uint32)
        a["cell_of"] = np.zeros(n, np.uint32)
        a["csr_start"] = np.zeros(n + 1, np.uint32)
        a["vm_mem"] = _aligned(n * self.vm_stride)
        a["circles"] = np.array(c.circles or [(0, 0, 0)], np.float32)
        a["rects"] = np.array(c.rects or [(0, 0, 0, 0)], np.float32)
        a["lights"] = np.array(c.lights or [(0, 0, 0, 1, 0)], np.float32)
        if c.scripts:
            a["drive_robot"] = np.array([robot for robot, _ in c.scripts], np.uint32)
            a["drive_start"] = np.cumsum([0] + [len(path) for _, path in c.scripts]).astype(np.uint32)
            a["drive_path"] = np.ascontiguousarray(np.concatenate([path for _, path in c.scripts]), np.float32)
            a["driven"] = np.zeros(n, np.uint8)
            a["driven"][a["drive_robot"]] = 1
        if c.moving:  # motion.c's proposed moves, and how far each turns aside
            a["goal"] = np.zeros((n, 2), np.float32)
            a["avoid"] = np.zeros((n, 2), np.float32)
        if c.moving and c.radius > 0:  # contact's own grid, of cells as wide as a contact reaches
            for name in ("cell_start", "order", "cell_of"):
                a[f"contact_{name}"] = np.zeros_like(a[name])
        if c.skin > 0:  # the moving world's lists (Verlet lists): where the robots were, binned
            a["list_pos"] = np.zeros((n, 2), np.float32)
            for name in ("cell_start", "order", "cell_of"):
                a[f"list_{name}"] = np.zeros_like(a[name])
            a["list_at"] = np.zeros((n, 2), np.float32)
        a["grid_at"] = np.zeros((n, 2), np.float32)  # positions in the grid's order: queries read them in a row
        return a

    def _struct(self) -> Any:
        """The ps_world, every field from the concrete world and every pointer into the arrays."""
        c, a = self.concrete, self.arrays
        w = ffi.new("ps_world *")
        w.prog = self.program.c
        w.n = self.n
        w.vm_stride = self.vm_stride
        w.budget = c.budget
        w.seed = c.seed
        w.tick_us = c.tick_us
        w.comm_range = c.comm_range
        w.loss, w.loss_growth, w.noise = c.loss, c.loss_growth, c.noise
        w.delay_us, w.timeout_us = c.delay_us, c.timeout_us
        w.history, w.msg_stride = c.history, self.msg_stride
        w.radius, w.max_speed, w.turn_rate = c.radius, c.max_speed, c.turn_rate
        if c.arena is not None:
            w.has_arena = 1
            for k in range(4):
                w.arena[k] = c.arena[k]
        w.ncircles, w.nrects, w.nlights = len(c.circles), len(c.rects), len(c.lights)
        if "goal" in a:
            w.goal = ptr("float *", a["goal"])
            w.avoid = ptr("float *", a["avoid"])
        if c.scripts:
            w.ndriven = len(c.scripts)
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
        w.uses = uses(self.program)
        w.status = ptr("int32_t *", a["status"])
        w.probe_stride = self.probe_stride
        w.grid.cap_cells = self.cap_cells
        for name in ("cell_start", "order", "cell_of"):
            setattr(w.grid, name, ptr("uint32_t *", a[name]))
        w.grid.at = ptr("float *", a["grid_at"])
        if "contact_cell_start" in a:
            w.contact_grid.cap_cells = self.cap_cells
            for name in ("cell_start", "order", "cell_of"):
                setattr(w.contact_grid, name, ptr("uint32_t *", a[f"contact_{name}"]))
        w.skin = c.skin
        if c.skin > 0:
            w.list_pos = ptr("float *", a["list_pos"])
            w.list_grid.cap_cells = self.cap_cells
            for name in ("cell_start", "order", "cell_of"):
                setattr(w.list_grid, name, ptr("uint32_t *", a[f"list_{name}"]))
            w.list_grid.at = ptr("float *", a["list_at"])
        return w

    def _worker(self, wk: Any, cap: int) -> dict[str, np.ndarray]:
        """A thread's scratch memory and neighbour columns, for `cap` neighbours."""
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

    def grow_lists(self, needed: int) -> None:
        """Room for `needed` neighbour-list entries (C asks, in csr_needed, when its lists outgrew them)."""
        a, w = self.arrays, self.struct
        cap = min(needed + needed // 8 + 16, U32_MAX)
        if needed > U32_MAX:
            cap = 16  # lists that do not fit in 32-bit offsets: the grid path only
        a["csr_list"] = np.zeros(cap, np.uint32)
        a["csr_range"] = np.zeros(cap, np.float32)
        w.csr_list = ptr("uint32_t *", a["csr_list"])
        w.csr_range = ptr("float *", a["csr_range"])
        if w.uses & lib.PS_USES_VEC:  # still robots' vectors, turned once at the lists' build
            for name in ("csr_vec_x", "csr_vec_y"):
                a[name] = np.zeros(cap, np.float32)
                setattr(w, name, ptr("float *", a[name]))
            if "list_heading" not in a:
                a["list_heading"] = np.zeros(self.n, np.float32)
                w.list_heading = ptr("float *", a["list_heading"])
        w.csr_cap = cap
        w.csr_needed = 0 if needed <= U32_MAX else needed
