"""The emulated HAL: the firmware image itself under unicorn, inside the simulator's C world.

For the same program, world and seed, every emulated robot's output, LED, velocity goal and
position equal the native simulator's bit for bit, every round: in lockstep worlds and in
asynchronous ones with their own clocks, loss, noise, failures and reboots (the same radio
events reach both). Corrupt packets and packets of another program reaching an emulated robot
are dropped and counted.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

import protoswarm
from protoswarm.compiler import compile_source, opcodes
from protoswarm.compiler.bytecode import Bytecode
from protoswarm.compiler.disasm import instructions

pytestmark = pytest.mark.skipif(shutil.which("arm-none-eabi-gcc") is None, reason="no ARM cross compiler")
emulated = pytest.importorskip("protoswarm.firmware.emulated")

ROOT = Path(__file__).resolve().parent.parent
DILATE_LEADER = (ROOT / "examples" / "dilate-leader.proto").read_text()


def psb(src: str) -> bytes:
    return compile_source(src).to_bytes(strip=True)


def bits(a) -> np.ndarray:
    return np.ascontiguousarray(a, np.float32).view(np.uint32)


def assert_lockstep_equal(data: bytes, pos, rounds: int, target: str = "swarmbot", comm_range: float = 2.0,
                          seed: int = 1, nbr_capacity: int | None = None, setup=None):
    emu = emulated.EmulatedSwarm(data, pos, comm_range=comm_range, seed=seed, target=target,
                                 nbr_capacity=nbr_capacity or 16)
    nat = protoswarm.Swarm(data, pos, comm_range=comm_range, seed=seed, nbr_capacity=emu.nbr_capacity)
    if setup:
        setup(emu, nat)
    for k in range(1, rounds + 1):
        nat.run(1)
        emu.run(1)
        assert emu.round == nat.round == k
        for what in ("outputs", "rgb", "velocity"):
            a, b = bits(getattr(emu, what)), bits(getattr(nat, what))
            bad = np.nonzero((a != b).any(axis=1))[0]
            assert bad.size == 0, f"round {k}: {what} of robots {bad[:8]} differ: {getattr(emu, what)[bad[:3]]} " \
                                  f"vs {getattr(nat, what)[bad[:3]]}"
        assert not np.any(emu.status), emu.status
    return emu, nat


def test_paper_robot_experiment_40_swarmbots():
    """Section V-B: 40 SwarmBots elect a leader, distance-to from it, dilate 0.8 around it."""
    pos = protoswarm.layouts.random(40, seed=1)
    emu, nat = assert_lockstep_equal(psb(DILATE_LEADER), pos, rounds=30)
    c = emu.counters()
    assert c["tx_sent"] == 40 * 30 and c["rx_corrupt"] == c["rx_foreign"] == 0
    assert 0 < int(nat.outputs.sum()) < 40       # a region around the leader, not everyone


def test_cortex_m0_equal_native():
    pos = protoswarm.layouts.random(12, seed=3)
    assert_lockstep_equal(psb(DILATE_LEADER), pos, rounds=12, target="cortex-m0")


def test_share_equal_native():
    """SHARE and SHAREN (a share's state and export in one step) run on the robot as natively."""
    src = """(tup (share d (inf) (mux (= (id) 0) 0 (min-hood (+ d (nbr-range)))))
                  (share (tup a b) (tup 0 (id)) (tup (+ a 1) (min b (min-hood b)))))"""
    pos = protoswarm.layouts.random(20, seed=4)
    emu, nat = assert_lockstep_equal(psb(src), pos, rounds=8)
    assert np.isfinite(nat.outputs[:, 0]).sum() > 1     # the gradient spread


def test_spawn_equal_native():
    """Processes (SPAWN, PROCKEY, PROCEND, FBEGINKEY) run on the robot as natively, the ones refused
    for want of room counted alike: alarms from every fifth robot, two instances at each robot."""
    src = """(spawn 2 (fun (k) (let ((d (distance-to (= (id) k))))
                                  (tup (tup d (sum-hood (nbr (* k (id)))))
                                       (mux (< d 2.5) (if (< d 1) (internal) (border)) (external)))))
                     (mux (= (mod (id) 5) 0) (id) (inf)))"""
    pos = protoswarm.layouts.random(30, seed=5)
    emu, nat = assert_lockstep_equal(psb(src), pos, rounds=10)
    assert emu.process_drops == nat.process_drops > 0
    assert np.isfinite(nat.outputs[:, 0]).sum() > 10     # the processes spread


def test_hood_let_fields_equal_native():
    """A let's field inside a neighbourhood kept past the let (FSLIDE over an alias of a dropped
    field, whose buffer another kept field is copied into): the robot's build, which never skips
    the slide, agrees with native."""
    src = "(min-hood (* 1 (let ((x (nbr (+ (id) 0.5)))) (tup (+ x 1) x (* x x)))))"
    emu, nat = assert_lockstep_equal(psb(src), protoswarm.layouts.random(12, seed=7), rounds=3)
    finite = np.isfinite(nat.outputs[:, 0])
    assert finite.any() and np.all(nat.outputs[finite, 0] == nat.outputs[finite, 1] + 1)


def test_maths_equal_native():
    """Transcendental functions give the same bits on the robot as in the simulator."""
    src = """(let ((x (+ 0.37 (* 0.731 (id)))))
      (tup (sin x) (cos x) (tan x) (exp (- x 3)) (log x) (log10 x) (pow x 1.37) (atan2 x -2.5)
           (asin (/ x 40)) (acos (/ x 40)) (atan x) (sinh (/ x 4)) (cosh (/ x 4)) (tanh (/ x 9))
           (asinh x) (acosh (+ 1 x)) (atanh (/ x 40)) (sqrt x) (rem x 1.3) (mod (- x) 1.3) (round x)
           (min-hood (nbr (sin (* x x))))))"""
    pos = protoswarm.layouts.random(20, seed=2)
    assert_lockstep_equal(psb(src), pos, rounds=3)


def every_function(arity: int) -> str:
    """Each FN1 (arity 1) or FN2 function of opcodes.def as its scalar opcode, over a tuple (VUN,
    VBIN) and over a field (FUN, FBIN), on values of both signs, zero and beyond the domains."""
    terms = []
    for f in opcodes.table().functions:
        if f.arity != arity:
            continue
        s = f.spelling
        if arity == 1:
            terms += [f"({s} x)", f"({s} (tup x y))", f"(sum-hood ({s} (nbr x)))"]
        else:
            terms += [f"({s} x y)", f"(sum-hood ({s} (nbr x) (nbr-range)))"]
            if s not in ("and", "or"):   # the language has no tuple form of these
                terms.append(f"({s} (tup x y) (tup y x))")
    return f"(let ((x (- (* 0.731 (id)) 2.2)) (y (- 1.9 (* 0.41 (id))))) (tup {' '.join(terms)}))"


@pytest.mark.parametrize("target", ["swarmbot", "cortex-m0"])
@pytest.mark.parametrize("arity", [1, 2])
def test_every_pointwise_function_equal_native(arity, target):
    """The firmware's VM (-Os: PS_FN_INLINE 0, every function once in ps_fn1/ps_fn2, the scalar
    opcodes dispatched by function id) gives the bits of the simulator's (each function inline),
    for every function in each of its forms."""
    data = psb(every_function(arity))
    ops = {d.op.name: d for d in instructions(Bytecode.from_bytes(data).code)}
    fns = [f for f in opcodes.table().functions if f.arity == arity]
    assert {f.name for f in fns} <= set(ops)                             # every scalar opcode
    field_fids = {d.args[0] for d in instructions(Bytecode.from_bytes(data).code) if d.op.name in ("FUN", "FBIN")}
    assert field_fids == {f.fid for f in fns}                            # every field form
    assert ("VUN" if arity == 1 else "VBIN") in ops
    pos = protoswarm.layouts.random(12, seed=5)
    emu, nat = assert_lockstep_equal(data, pos, rounds=2, target=target)
    assert len(np.unique(bits(nat.outputs), axis=0)) == 12                # the robots' values differ


def test_nans_are_the_same_bits():
    """NaNs made at run time (x86 makes 0xFFC00000, ARM's soft-float 0x7FC00000) leave the VM as
    0x7FC00000 on both: in outputs, in the exports neighbours sum, and in the LED."""
    src = """(let* ((z (- (id) (id))) (nan (/ z z)) (inf (/ 1 z)))
      (red (neg (- inf inf)))
      (tup nan (neg nan) (- inf inf) (* z inf) (sum-hood (nbr (neg nan))) (abs (neg nan))))"""
    pos = protoswarm.layouts.random(12, seed=4)
    emu, nat = assert_lockstep_equal(psb(src), pos, rounds=3)
    assert np.all(bits(nat.outputs) == 0x7FC00000), bits(nat.outputs)[:2]
    assert np.all(bits(nat.rgb[:, 0]) == 0x7FC00000)


def test_more_neighbours_than_the_table():
    """A dense swarm: each robot keeps its 16 lowest-id neighbours, as the native runner does (the
    world's radio reports them), and a robot told of more keeps the lowest ids itself."""
    pos = protoswarm.layouts.random(30, seed=4) * 0.25
    assert_lockstep_equal(psb("(distance-to (= (id) 7))"), pos, rounds=6, nbr_capacity=16)
    from protoswarm.firmware.build import cache_build
    from protoswarm.firmware.machine import Machine

    data = psb("(sum-hood (nbr (id)))")
    prog = protoswarm.Program(data)
    m = Machine(cache_build(data, "swarmbot", 16).elf, robot_id=99)
    assert m.boot()["halt"] == 0
    for j in range(40, 10, -1):                  # 30 neighbours, highest id first
        assert m.deliver(emulated.encode_packet(prog.hash, j, 0, [float(j)] * prog.nexport), 0.5, 0.0, 0.5, 0.0)
    m.round(0)
    st = m.stats()
    assert st["rx_accepted"] == 30 and st["rx_table_full"] == 14
    assert m.output()[0] == sum(range(11, 27))   # the 16 lowest: 11 .. 26


def test_the_radio_reports_each_neighbours_heading():
    """The receive entry's heading reaches the VM as nbr-heading, with its own sender: entries
    reported out of id order are kept in order (their headings move with them), and a sender not
    reported at the next tick leaves the table with its heading."""
    from protoswarm.firmware.build import cache_build
    from protoswarm.firmware.machine import Machine

    data = psb("(tup (sum-hood (nbr-heading)) (min-hood (tup (nbr (id)) (nbr-heading))) "
               "(max-hood (tup (nbr (id)) (nbr-heading))))")
    prog = protoswarm.Program(data)
    m = Machine(cache_build(data, "swarmbot", 16).elf, robot_id=0)
    assert m.boot()["halt"] == 0
    heard = {3: 0.5, 1: -2.0, 2: 3.0}
    for j, h in heard.items():
        assert m.deliver(emulated.encode_packet(prog.hash, j, 0, [float(j)] * prog.nexport), 0.5, 0.0, 0.5, 0.0,
                         heading=h)
    m.round(0)
    out = m.output()
    assert out.tolist() == [np.float32(1.5), 1.0, -2.0, 3.0, 0.5]
    for j in (1, 3):
        m.deliver(emulated.encode_packet(prog.hash, j, 1, [float(j)] * prog.nexport), 0.5, 0.0, 0.5, 0.0,
                  heading=-heard[j])
    m.round(100_000)
    assert m.output().tolist() == [1.5, 1.0, 2.0, 3.0, -0.5]


def test_headings_and_turning_equal_native():
    """Robots facing every way, each turning towards its velocity goal (turn_rate), flocking by
    nbr-heading over a noisy, lossy radio on their own clocks: every robot's output, velocity goal,
    position and heading equal native at every check, and the flock did turn."""
    world = protoswarm.World(layout=protoswarm.layouts.random(30, seed=2, arena=(0, 0, 2, 2), clearance=0.13),
                             sync=False, comm_range=1.0, period=0.1, jitter=0.1, drift=0.01, loss=0.05, noise=0.02,
                             radius=0.065, max_speed=0.3, turn_rate=4.6, heading="random")
    src = (ROOT / "examples" / "flock.proto").read_text()
    data = psb(src.replace("(mov (flock))", "(tup (mov (flock)) (max-hood (nbr-heading)))"))
    emu = emulated.EmulatedSwarm(data, world, seed=3)
    nat = protoswarm.Swarm(data, world, seed=3, nbr_capacity=emu.nbr_capacity)
    start = nat.heading.copy()
    for k in range(12):
        nat.run(seconds=0.25)
        emu.run(seconds=0.25)
        for what in ("outputs", "velocity", "positions", "heading"):
            assert np.array_equal(bits(getattr(emu, what)), bits(getattr(nat, what))), \
                f"{(k + 1) * 0.25} s: {what} differ"
    turned = np.abs(np.angle(np.exp(1j * (nat.heading.astype(np.float64) - start))))
    assert np.median(turned) > 0.3 and np.all(np.abs(nat.heading) <= np.float32(np.pi))
    assert np.count_nonzero(nat.outputs[:, 2]) > 20 and emu.counters()["rx_accepted"] > 0


def test_sensors_and_actuators_equal_native():
    src = "(let ((l (light))) (mov (tup l (button))) (rgb (tup (bump) l 0.25)) (+ l (sum-hood (nbr l))))"

    def setup(emu, nat):
        for s in (emu, nat):
            s.light[:] = np.linspace(0, 1, s.n, dtype=np.float32)
            s.button[::3] = 1
            s.bump[1::4] = 1

    assert_lockstep_equal(psb(src), protoswarm.layouts.random(10, seed=5), rounds=4, setup=setup)


def test_bad_packets_are_dropped_and_counted():
    """Corrupt packets and another program's are dropped and counted; results stay native."""
    data = psb(DILATE_LEADER)
    other = protoswarm.Program(psb("(distance-to (= (id) 0))"))
    prog = protoswarm.Program(data)
    pos = protoswarm.layouts.random(40, seed=1)
    rng = np.random.default_rng(0)
    sent = {"corrupt": 0, "foreign": 0}

    def inject_all(emu):
        good = emulated.encode_packet(prog.hash, 1, 0, np.zeros(prog.nexport, np.float32))
        for i in range(0, emu.n, 3):
            flipped = bytearray(good)
            flipped[int(rng.integers(1, len(good)))] ^= 1 << int(rng.integers(0, 8))
            emu.inject(i, bytes(flipped))                                # a bit error: CRC fails
            emu.inject(i, good[:-3])                                     # truncated
            emu.inject(i, bytes(rng.integers(0, 256, 200, dtype=np.uint8)))   # too long for the radio
            emu.inject(i, b"")                                           # empty
            sent["corrupt"] += 4
            emu.inject(i, emulated.encode_packet(other.hash, 39 - i, 0, [0.0] * other.nexport))  # wrong program
            sent["foreign"] += 1

    emu = emulated.EmulatedSwarm(data, pos, comm_range=2.0, seed=1)
    nat = protoswarm.Swarm(data, pos, comm_range=2.0, seed=1, nbr_capacity=emu.nbr_capacity)
    for _ in range(10):
        inject_all(emu)
        emu.run(1)
        nat.run(1)
        assert np.array_equal(bits(emu.outputs), bits(nat.outputs))
    c = emu.counters()
    assert c["rx_foreign"] >= sent["foreign"]
    # a random bit flip in the hash bytes reads as another program's packet; all are dropped
    assert c["rx_corrupt"] + c["rx_foreign"] == sent["corrupt"] + sent["foreign"]
    assert c["rx_corrupt"] >= sent["corrupt"] * 3 // 4
    assert not np.any(emu.status)


def test_instruction_counts():
    """Counting works and the paper's robot program fits a 0.1 s round at 40 MHz many times."""
    pos = protoswarm.layouts.random(12, seed=1)
    emu = emulated.EmulatedSwarm(psb(DILATE_LEADER), pos, comm_range=2.0, seed=1, count=True)
    per_round = []
    for _ in range(4):
        emu.run(1)
        per_round.append(emu.instructions()["latest"])
    n = emu.instructions()
    assert list(n["rounds"]) == [4] * 12 and (n["total"] == np.sum(per_round, axis=0)).all()
    assert np.min(per_round) > 100 and (n["most"] == np.max(per_round, axis=0)).all()
    assert all(1 <= k <= 4 for k in n["most_round"])
    assert n["most"].max() / 40e6 < 0.1 / 10


def test_register_map_documented_as_regs_h():
    """firmware_port/README.md's register map is the one regs.h defines and the emulated machine
    models: every register at its offset and absolute address on both boards, the rings, the
    entry layout, the halt codes and the boards' memory."""
    import re

    from protoswarm.firmware import machine

    readme = (ROOT / "firmware_port" / "README.md").read_text()
    R = machine.R
    regs = {k[2:]: v for k, v in R.items() if k.startswith("R_")}
    rows = re.findall(r"^\| `(0x[0-9A-F]+)` \| `(0x[0-9A-F]+)` \| `(0x[0-9A-F]+)` \| `?([A-Z_]+|[TR]X ring)`? \|",
                      readme, re.M)
    documented = {name.replace(" ring", "_RING"): tuple(int(x, 16) for x in (off, a, b)) for off, a, b, name in rows}
    assert set(documented) == set(regs) and len(rows) == len(regs)
    boards = {t: machine.board(t) for t in ("swarmbot", "cortex-m0")}
    bases = boards["swarmbot"]["periph"], boards["cortex-m0"]["periph"]
    for name, (off, a, b) in documented.items():
        assert (off, a, b) == (regs[name], bases[0] + off, bases[1] + off), name
    assert f"`PS_TX_SLOTS` = {R['TX_SLOTS']} entries of {R['RADIO_ENTRY']} bytes" in readme
    assert f"`PS_RX_SLOTS` = {R['RX_SLOTS']} entries of {R['RADIO_ENTRY']} bytes" in readme
    assert R["R_RX_RING"] + R["RX_SLOTS"] * R["RADIO_ENTRY"] <= machine.PERIPH_SIZE   # the rings fit the block
    assert f"`PS_PERIPH_SIZE` = {machine.PERIPH_SIZE // 1024} KB" in readme
    fields = dict((k, int(v)) for v, k in re.findall(r"^\| `(\d+)` \| (\w+) \| (?:u32|f32|bytes) \|", readme, re.M))
    assert fields == {"length": R["RX_LEN"], "rx_tick": R["RX_TICK"], "range": R["RX_RANGE"],
                      "bearing": R["RX_BEARING"], "x": R["RX_X"], "y": R["RX_Y"], "age": R["RX_AGE"],
                      "heading": R["RX_HEADING"], "payload": R["RADIO_PAYLOAD"]}
    assert f"`PS_RADIO_MAX` = {R['RADIO_ENTRY'] - R['RADIO_PAYLOAD']}" in readme
    assert f"`0x{R['SYS_MAGIC_VALUE']:08X}`" in readme
    for code, name in ((R["HALT_LOAD"], "LOAD"), (R["HALT_MEMORY"], "MEMORY"), (R["HALT_BOARD"], "BOARD")):
        assert f"| {code} | `PS_HALT_{name}`" in readme
    for t, b in boards.items():
        kb = {k: b[f"{k}_size"] // 1024 for k in ("flash", "ram")}
        assert (f"| {kb['flash']} KB at `0x{b['flash']:08X}` | {kb['ram']} KB at `0x{b['ram']:08X}` | "
                f"`0x{b['periph']:08X}` |") in readme, t


def test_contact_and_a_scripted_robot_equal_native():
    """The emulated swarm moves through the simulator's own physics (the same C world): robots that
    gather until they touch, and a scripted robot pushing among them, equal native every round."""
    world = protoswarm.World(robots=14, layout="random", comm_range=1.2, sync=True, radius=0.12, max_speed=0.6,
                             arena=(0, 0, 2.5, 2.5), drive=[(3, [(0, 0.3, 0.3), (1.5, 2.0, 2.0), (3.0, 0.3, 2.0)])])
    data = psb("(mov (mux (= (id) 5) (cluster-to (= (id) 0)) (cluster)))")
    emu = emulated.EmulatedSwarm.from_world(data, world, seed=2)
    nat = protoswarm.Swarm(data, world, seed=2)
    bumped = 0
    for k in range(1, 31):
        nat.run(1)
        emu.run(1)
        for what in ("positions", "velocity", "bump", "outputs"):
            a, b = bits(getattr(emu, what)), bits(getattr(nat, what))
            assert np.array_equal(a, b), f"round {k}: {what} differ"
        bumped += int(nat.bump.sum())
    p = nat.positions.astype(np.float64)
    d = np.hypot(*(p[:, None] - p[None]).transpose(2, 0, 1))[np.triu_indices(14, 1)]
    assert d.min() >= 0.24 - 1e-6 and bumped > 0
    assert np.hypot(*(nat.positions[3] - [0.3, 2.0])) < 1.5  # the scripted robot went its way


@pytest.mark.parametrize("threads", [1, 2])
def test_async_lossy_world_with_failures_equal_native(threads):
    """Own clocks (phases, jitter, drift), 10% loss growing with distance, a delay, noise, moving
    robots, failures, a reboot and late arrivals: both backends hear the same radio events, so
    every robot equals native at every check, and the same on one thread and two."""
    world = protoswarm.World(robots=70, layout="random", comm_range=1.5, sync=False, jitter=0.1, drift=0.02,
                             loss=0.1, loss_growth=0.2, delay=0.03, noise=0.02, max_speed=0.2, radius=0.05,
                             events=[(1.0, "fail", [0, 3, 9]), (2.0, "revive", [3]), (1.5, "arrive", [20, 21])],
                             threads=threads)
    data = psb("(2nd (tup (mov (disperse)) (tup (distance-to (= (id) 0)) (max-hood (nbr-lag)))))")
    emu = emulated.EmulatedSwarm(data, world, seed=5)
    nat = protoswarm.Swarm(data, world.replace(threads=1), seed=5, nbr_capacity=emu.nbr_capacity)
    assert emu.threads == threads        # an emulated world's rounds use the threads however few the robots
    for k in range(12):
        nat.run(seconds=0.25)
        emu.run(seconds=0.25)
        for what in ("outputs", "rgb", "velocity", "positions", "alive", "status"):
            a, b = getattr(emu, what), getattr(nat, what)
            assert np.array_equal(bits(a) if a.dtype == np.float32 else a, bits(b) if b.dtype == np.float32 else b), \
                f"{(k + 1) * 0.25} s: {what} differ"
    assert nat.alive.sum() == 70 - 2 and emu.counters()["rx_accepted"] > 0 and emu.refused == 0
    lags = nat.outputs[:, 1][np.isfinite(nat.outputs[:, 1])]
    assert lags.size > 40 and lags.max() > 0.05                # neighbours heard late, as the lag says


def test_an_emulated_robot_counts_its_boards_memory():
    pos = protoswarm.layouts.grid(4, arena=2.0)
    emu = emulated.EmulatedSwarm(psb("(id)"), pos, comm_range=1.5, seed=1)
    nat = protoswarm.Swarm(psb("(id)"), pos, comm_range=1.5, seed=1, nbr_capacity=emu.nbr_capacity)
    ram = emu.machines.image.board["ram_size"]
    assert emu.nbytes - nat.nbytes >= 4 * ram  # each robot's RAM at least, beside the world's arrays



BLOCKS = {  # each within the SwarmBot radio's 22 exports (104-byte packets)
    "collect": "(tup (collect-count (= (id) 0)) (timer 1))",
    "choice": "(tup (gossip-min (id)) (gossip-max (id)) (sparse-choice 1.5))",
    "multi": "(tup (collect-multi-count (= (id) 0)))",
    "average": "(average (= (id) 0) (id))",
    "swarm-average": "(swarm-average (id))",
}


@pytest.mark.parametrize("name", BLOCKS)
def test_building_blocks_on_swarmbots_equal_native(name):
    """The library's building blocks (tests/test_blocks.py) on 30 emulated SwarmBots in the
    setting of the paper's experiments (own clocks, 5% loss, 2 cm noise): every robot equals
    native every 0.5 s, no round fails, and the longest round fits the 0.1 s round many times
    at 40 MHz (instructions at the ARM7TDMI model's 1.6 cycles each)."""
    from protoswarm.sim.experiments.setting import SWARMBOT, scattered

    world = protoswarm.World(layout=scattered(30, 2, arena=(0, 0, 3.5, 3.5)), **SWARMBOT)
    data = psb(BLOCKS[name])
    emu = emulated.EmulatedSwarm(data, world, seed=3, count=True)
    nat = protoswarm.Swarm(data, world, seed=3, nbr_capacity=emu.nbr_capacity)
    for k in range(8):
        nat.run(seconds=0.5)
        emu.run(seconds=0.5)
        assert np.array_equal(bits(emu.outputs), bits(nat.outputs)), f"{(k + 1) * 0.5} s: outputs differ"
    assert not np.any(emu.status) and emu.errors() == {}
    if name in ("collect", "multi"):
        assert nat.outputs[0, 0] > 20     # the source counts most of the 30
    elif name in ("average", "swarm-average"):
        assert np.all(np.abs(nat.outputs[:, 0] - 14.5) < 0.5)   # the mean id (measured: exact at 4 s)
    else:
        assert np.all(nat.outputs[:, 0] == 0) and np.all(nat.outputs[:, 1] == 29)
    assert emu.instructions()["most"].max() * 1.6 / 40e6 < 0.1 / 10
