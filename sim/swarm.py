"""Swarm: N robots running one program in lockstep rounds, stepped by C over numpy arrays.

Python allocates every array once (sim/swarm.h says which); each round is one C call
(ps_swarm_step) over all robots, with no per-robot Python. The arrays are exposed as numpy
views, so a result is read without copying; positions and sensors may be written between rounds.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..native import ALIGN, DEFAULT_BUDGET, Program, ffi, lib, ptr, status_name
from ..native import aligned_zeros as _aligned

U32_MAX = 0xFFFFFFFF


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


class Swarm:
    """Robots at `positions` (N x 2, metres) running `program` (.psb bytes or a compiled program).

    comm_range: radio range in metres; a robot hears the robots within it.
    seed: the run seed (each robot's random generator mixes it with the robot's id).
    nbr_capacity: the most neighbours a robot hears, the lowest ids first; None takes the
        largest neighbour count of any robot at the start.
    period: seconds per round (robot clocks and `(dt)` follow it).
    budget: instructions per robot per round; timeout: seconds after which a neighbour's
        export is too old to count (default one period: round k sees round k-1 only).
    """

    def __init__(self, program: Any, positions: Any, comm_range: float = 2.0, seed: int = 0,
                 nbr_capacity: int | None = None, period: float = 0.1, budget: int | None = None,
                 timeout: float | None = None) -> None:
        self.program = program if isinstance(program, Program) else Program(program)
        prog = self.program
        pos = np.array(positions, dtype=np.float32, order="C", copy=True)
        if pos.ndim != 2 or pos.shape[1] != 2:
            raise ValueError(f"positions must be an N x 2 array, got shape {pos.shape}")
        n = pos.shape[0]
        if not 1 <= n < U32_MAX:
            raise ValueError(f"a swarm needs between 1 and {U32_MAX - 1} robots, got {n}")
        if not comm_range >= 0:
            raise ValueError(f"comm_range must be >= 0, got {comm_range}")
        period_us = _micros(period, "period")
        timeout_us = period_us if timeout is None else _micros(timeout, "timeout")
        budget = DEFAULT_BUDGET if budget is None else int(budget)
        if not 1 <= budget <= U32_MAX:
            raise ValueError(f"budget must be between 1 and {U32_MAX}, got {budget}")
        self.n = n

        a: dict[str, np.ndarray] = {}  # every array C sees, kept alive here
        a["pos"] = pos
        for name in ("heading", "light", "button", "bump"):
            a[name] = np.zeros(n, np.float32)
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
        for name in ("published", "outbox"):
            a[name] = np.zeros((n, max(prog.nexport, 1)), np.float32)
        for name in ("published_round", "outbox_round"):
            a[name] = np.zeros(n, np.uint32)
        cap_cells = min(max(2 * n, 16), U32_MAX - 1)
        a["cell_start"] = np.zeros(cap_cells + 1, np.uint32)
        a["order"] = np.zeros(n, np.uint32)
        a["cell_of"] = np.zeros(n, np.uint32)
        self._vm_stride = -(-prog.vm_size() // ALIGN) * ALIGN
        if n * self._vm_stride >= 1 << 62:
            raise MemoryError("too many robots")
        a["vm_mem"] = _aligned(n * self._vm_stride)
        self._a = a

        sw = ffi.new("ps_swarm *")
        sw.prog = prog.c
        sw.n = n
        sw.vm_stride = self._vm_stride
        sw.budget = budget
        sw.seed = int(seed) & U32_MAX
        sw.period_us = period_us
        sw.timeout_us = timeout_us
        sw.comm_range = comm_range
        sw.vm_mem = ptr("uint8_t *", a["vm_mem"])
        for name in ("pos", "heading", "light", "button", "bump", "outputs", "rgb", "velocity", "probes",
                     "published", "outbox"):
            setattr(sw, name, ptr("float *", a[name]))
        for name in ("probe_offset", "probe_width", "pc", "published_round", "outbox_round"):
            setattr(sw, name, ptr("uint32_t *", a[name]))
        sw.status = ptr("int32_t *", a["status"])
        sw.probe_stride = self._probe_stride
        sw.grid.cap_cells = cap_cells
        for name in ("cell_start", "order", "cell_of"):
            setattr(sw.grid, name, ptr("uint32_t *", a[name]))
        self._sw = sw

        if nbr_capacity is None:
            lib.ps_swarm_regrid(sw)
            nbr_capacity = max(1, int(lib.ps_swarm_max_degree(sw)))
        if not 0 <= nbr_capacity < 1 << 24:
            raise ValueError(f"nbr_capacity must be between 0 and {1 << 24}, got {nbr_capacity}")
        sw.nbr_capacity = nbr_capacity
        self._worker = self._make_worker(nbr_capacity)
        st = lib.ps_swarm_init(sw)
        if st != lib.PS_OK:
            raise MemoryError(f"the VM refused the swarm's memory: {status_name(st)}")

    def _make_worker(self, cap: int) -> Any:
        size = self.program.scratch_size(cap)
        mem = _aligned(size)
        w = ffi.new("ps_worker *")
        w.scratch = lib.ps_scratch_init(ptr("void *", mem), size, self.program.c, cap)
        if w.scratch == ffi.NULL:
            raise MemoryError("the VM refused the scratch memory")
        k = max(cap, 1)
        arrays = {"scratch": mem, "nbr_index": np.zeros(k, np.uint32), "nbr_exports": np.zeros(k, np.uintp)}
        w.nbr_index = ptr("uint32_t *", arrays["nbr_index"])
        w.nbr_exports = ptr("const float **", arrays["nbr_exports"])
        for name in ("nbr_range", "nbr_vec_x", "nbr_vec_y", "nbr_lag"):
            arrays[name] = np.zeros(k, np.float32)
            setattr(w, name, ptr("float *", arrays[name]))
        self._worker_arrays = arrays
        return w

    # stepping

    def run(self, rounds: int) -> int:
        """Run `rounds` lockstep rounds. Returns how many robots' latest round failed."""
        rounds = int(rounds)
        if rounds < 0:
            raise ValueError(f"rounds must be >= 0, got {rounds}")
        failed = 0
        for _ in range(rounds):
            failed = int(lib.ps_swarm_step(self._sw, self._worker))
        return failed if rounds else self.failed

    @property
    def round(self) -> int:
        """Rounds completed."""
        return int(self._sw.round)

    # results, as numpy views

    @property
    def positions(self) -> np.ndarray:
        """(N, 2) float32, writable: move robots between rounds."""
        return self._a["pos"]

    @property
    def heading(self) -> np.ndarray:
        """(N,) radians, writable: each robot's frame (nbr-vec, mov) is turned by it."""
        return self._a["heading"]

    @property
    def light(self) -> np.ndarray:
        return self._a["light"]

    @property
    def button(self) -> np.ndarray:
        return self._a["button"]

    @property
    def bump(self) -> np.ndarray:
        return self._a["bump"]

    @property
    def outputs(self) -> np.ndarray:
        """(N, out_width) float32: each robot's output in its latest round."""
        return _readonly(self._a["outputs"])

    @property
    def rgb(self) -> np.ndarray:
        return _readonly(self._a["rgb"])

    @property
    def velocity(self) -> np.ndarray:
        """(N, 2): each robot's velocity goal (robot frame); the sync runner does not move robots."""
        return _readonly(self._a["velocity"])

    @property
    def status(self) -> np.ndarray:
        """(N,) int32 ps_status of each robot's latest round (0 = PS_OK; see status_name)."""
        return _readonly(self._a["status"])

    @property
    def pc(self) -> np.ndarray:
        return _readonly(self._a["pc"])

    @property
    def failed(self) -> int:
        return int(np.count_nonzero(self._a["status"]))

    def errors(self) -> dict[str, int]:
        """How many robots' latest round ended in each error status."""
        codes, counts = np.unique(self._a["status"][self._a["status"] != 0], return_counts=True)
        return {status_name(int(c)): int(k) for c, k in zip(codes, counts)}

    @property
    def nbr_capacity(self) -> int:
        return int(self._sw.nbr_capacity)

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
            pid = int(name_or_id)
            if not 0 <= pid < self.program.nprobe:
                raise KeyError(f"no probe {pid}: the program has {self.program.nprobe}")
        off = int(self._a["probe_offset"][pid])
        return _readonly(self._a["probes"][:, off:off + self._probe_widths[pid]])

    def value(self, i: int) -> Any:
        """Robot i's output shaped as the program's output (debug section), for printing."""
        debug = self.program.debug
        return shaped(self._a["outputs"][i], debug.output if debug else None, debug.symbols if debug else ())

    def neighbours(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        """Robot i's neighbours by position now (indices ascending, up to nbr_capacity) and ranges."""
        if not 0 <= i < self.n:
            raise IndexError(f"robot {i} out of range 0..{self.n - 1}")
        cap = max(self.nbr_capacity, 1)
        idx, rng = np.zeros(cap, np.uint32), np.zeros(cap, np.float32)
        lib.ps_swarm_regrid(self._sw)
        m = lib.ps_swarm_neighbours(self._sw, i, ptr("uint32_t *", idx), ptr("float *", rng),
                                    self.nbr_capacity)
        return idx[:m].copy(), rng[:m].copy()

    def memory_per_robot(self) -> int:
        """Bytes of VM state per robot (its ps_vm, padded to the alignment)."""
        return self._vm_stride

    @property
    def nbytes(self) -> int:
        """All the host memory of the swarm: VM states and every per-robot array."""
        arrays = [*self._a.values(), *self._worker_arrays.values()]
        return int(sum(a.nbytes for a in arrays))


def _micros(seconds: float, what: str) -> int:
    us = seconds * 1e6
    if not (math.isfinite(us) and 0 < round(us) <= U32_MAX):
        raise ValueError(f"{what} must be between 1 microsecond and {U32_MAX / 1e6:.0f} s, got {seconds}")
    return int(round(us))
