"""Shared exports (compiler/exports.py, docs/sizes.md): nbr sites that provably send the same
value send one export. First the slot counts of small programs, those that share and those that
must not; then the values: a program whose exports are now shared gives, bit for bit, the outputs
of the same program compiled with every site's own export, every round, in lockstep and on own
clocks with loss and noise, natively and on emulated SwarmBots."""

from __future__ import annotations

import shutil

import numpy as np
import pytest

import protoswarm
from protoswarm.compiler import compile_source, pipeline
from protoswarm.compiler.bytecode import Bytecode
from protoswarm.compiler.exports import Sharing
from protoswarm.sim.experiments.setting import SWARMBOT, scattered


def shared(src: str) -> Bytecode:
    return compile_source(src).bytecode


def unshared(src: str) -> Bytecode:
    """src as the compiler gave it before exports were shared: every site its own export (a rep
    variable's sites their mirror)."""
    real = pipeline.share_exports
    pipeline.share_exports = lambda main: Sharing()
    try:
        return compile_source(src).bytecode
    finally:
        pipeline.share_exports = real


def values_sent(b: Bytecode) -> int:
    """Export slots less the domain flags: the values a robot sends."""
    return b.nexport - b.ndomain


# ---- slot counts ---------------------------------------------------------------------------------

SHARED = [  # (program, values sent shared, values sent each site its own)
    ("(tup (min-hood (nbr (id))) (max-hood (nbr (id))))", 1, 2),
    ("(min-hood (+ (nbr (+ (id) 1)) (nbr (+ (id) 1))))", 1, 2),  # twice in one neighbourhood
    ("(tup (min-hood (nbr (tup (id) (dt)))) (max-hood (nbr (tup (id) (dt)))))", 2, 4),
    ("(let ((x (rnd 0 1))) (tup (min-hood (nbr x)) (max-hood (nbr x))))", 1, 2),  # one x: one value
    ("(def f (x) (min-hood (nbr x))) (tup (f (id)) (f (id)))", 1, 2),  # two calls, the same argument
    ("(if (= (id) 0) (tup (min-hood (nbr (id))) (max-hood (nbr (id)))) (tup 0 0))", 1, 2),  # one branch
    ("(rep x 0 (+ (min-hood (nbr (* x 2))) (max-hood (nbr (* x 2)))))", 1, 2),  # the old state, twice
    # a rep's value outside its body: its mirror, however many sites read it
    ("(let ((d (rep x 0 (+ x 1)))) (tup (min-hood (nbr d)) (max-hood (nbr d))))", 1, 2),
    ("(let ((t (rep (tup a b) (tup 0 1) (tup (+ a 1) (* b 2))))) (min-hood (+ (nbr (2nd t)) (nbr (1st t)))))", 2, 2),
    ("(let ((d (rep x 0 (+ x (min-hood (nbr x)))))) (max-hood (nbr d)))", 1, 2),  # the mirror x already has
    ("(let ((s (share x 0 (+ 1 (max-hood x))))) (min-hood (nbr s)))", 1, 2),  # the share's own export
    # a neighbourhood operation is no value to share, its own sites are
    ("(tup (min-hood (nbr (min-hood (nbr (id))))) (max-hood (nbr (min-hood (nbr (id))))))", 3, 4),
    ("(collect-count (= (id) 0))", 9, 15),
]
APART = [  # (program, values sent): nothing here may share
    ("(let ((x (rnd 0 1))) (tup (min-hood (nbr x)) (let ((x (rnd 0 1))) (max-hood (nbr x)))))", 2),  # shadowed
    ("(def f (x) (min-hood (nbr x))) (tup (f (rnd 0 1)) (f (rnd 0 1)))", 2),  # two calls, two values
    ("(tup (min-hood (nbr (rnd 0 1))) (max-hood (nbr (rnd 0 1))))", 2),  # two draws
    # a closure's captured argument is bound again, and drawn again, at each call
    ("(def mk (x) (fun () (min-hood (nbr x)))) (let ((f (mk (rnd 0 1)))) (tup (f) (f)))", 2),
    ("(tup (min-hood (nbr (light))) (max-hood (nbr (light))))", 2),  # the HAL reads a sensor each time
    ("(tup (min-hood (nbr (id))) (max-hood (nbr (+ (id) 1))))", 2),
    ("(if (= (id) 0) (min-hood (nbr (id))) (max-hood (nbr (id))))", 2),  # two branches
    ("(tup (min-hood (nbr (id))) (if (= (id) 0) (max-hood (nbr (id))) 0))", 2),  # outside and inside a branch
    ("(rep x (min-hood (nbr (id))) (max-hood (nbr (id))))", 2),  # a rep's init runs in its first round only
    ("(let ((d (rep x 0 (+ x 1)))) (rep y (min-hood (nbr d)) (+ y 1)))", 1),  # d through a rep's init: no mirror
    # a rep inside the site runs as the site exports it: no mirror before it (it compiled to a crash)
    ("(max-hood (nbr (rep c 0 (+ c 1))))", 1),
    ("(max-hood (nbr (let ((x (rep c 0 (+ c 1)))) (* x 2))))", 1),
]


@pytest.mark.parametrize("src,after,before", SHARED)
def test_sites_of_one_value_send_one_export(src: str, after: int, before: int) -> None:
    assert values_sent(shared(src)) == after
    assert values_sent(unshared(src)) == before


@pytest.mark.parametrize("src,sent", APART)
def test_sites_that_may_differ_keep_their_own_export(src: str, sent: int) -> None:
    assert values_sent(shared(src)) == values_sent(unshared(src)) == sent


def test_a_rep_value_read_outside_its_body_reads_the_mirror() -> None:
    b = shared("(let ((d (rep x 0 (+ x 1)))) (tup (min-hood (nbr d)) (max-hood (nbr d))))")
    assert b.mirrors == ((0, 0),) and b.nexport == 1  # export 0 sends state 0 as the round leaves it
    b = shared("(let ((d (rep x 0 (+ x 1)))) (rep y (min-hood (nbr d)) (+ y 1)))")
    assert b.mirrors == ()  # inside the init the site exports d itself


SPAWN = """(tup (min-hood (nbr (id)))
                (spawn 3 (fun (k) (tup (+ (min-hood (nbr (id))) (max-hood (nbr (id)))
                                          (if (= (id) k) (sum-hood (nbr (id))) (any-hood (nbr (id)))))
                                       (internal)))
                       (mux (= (id) 0) 1 (inf))))"""


def test_process_instances_share_within_themselves_only() -> None:
    """Each instance's block sends (nbr (id)) once for its body and once for each branch, and the
    program once outside: 3 instances x (key, status, 2 flags, 3 values) + 1."""
    b = shared(SPAWN)
    (proc,) = b.procs
    assert proc.nflag == 2 and proc.export_stride == 2 + 2 + 3
    assert b.nexport == 1 + 3 * proc.export_stride
    assert unshared(SPAWN).procs[0].export_stride == 2 + 2 + 4


# ---- values ----------------------------------------------------------------------------------------

R = SWARMBOT["comm_range"]
SRC = "(> (light) 0.5)"
PROGRAMS = {  # each shares exports, and each shared export is read by robots whose values differ
    "collect": f"(tup (collect-count {SRC}) (collect-multi-count {SRC}))",
    "average": f"(average {SRC} (mod (* (id) 37) 101))",
    "broadcast": f"(broadcast-along (distance-to {SRC}) {SRC} (mod (* (id) 37) 101))",
    "swarm-average": "(swarm-average (mod (* (id) 37) 101))",
    # the sites of one value, a rep's value in and beside a branch, and a rep's value through the
    # init of a rep restarted by a branch every third round, phased by id (a site that must export)
    "mixed": """(let* ((r (rnd 0 1)) (c (rep t 0 (+ t 1))) (d (rep x (id) (min x (+ 1 (min-hood (nbr x)))))))
                  (tup (min-hood (+ (nbr r) (nbr-range))) (max-hood (nbr r))
                       (if (> (mod (+ c (id)) 3) 0) (tup (min-hood (nbr d)) (sum-hood (nbr (* d 2)))
                                                          (rep y (min-hood (nbr d)) y))
                           (tup (max-hood (nbr (* d 2))) (sum-hood (nbr (* d 2))) -1))
                       (max-hood (nbr d))))""",
    # a share's value through its own export, a rep's tuple elements through their mirrors
    "share": """(let ((s (share x (id) (min x (+ 1 (min-hood x)))))
                      (t (rep (tup a b) (tup 0 (id)) (tup (+ a (dt)) (max b (max-hood (nbr b)))))))
                  (tup s (min-hood (+ (nbr s) (nbr-range))) (sum-hood (nbr (2nd t))) (max-hood (nbr (1st t)))))""",
    "spawn": SPAWN,
}


def scene(name: str) -> np.ndarray:
    return scattered(120 if name != "swarm-average" else 80, 2, arena=(0, 0, 6, 6))


def lit(swarm: protoswarm.Swarm) -> None:
    swarm.light[:] = 0
    swarm.light[[0, 7]] = 1


def bits(a) -> np.ndarray:
    return np.ascontiguousarray(a, np.float32).view(np.uint32)


def assert_same_outputs(a: protoswarm.Swarm, b: protoswarm.Swarm, steps: int, **run) -> None:
    seen = set()
    for k in range(steps):
        a.run(**run)
        b.run(**run)
        assert np.array_equal(bits(a.outputs), bits(b.outputs)), f"step {k + 1}: outputs differ"
        assert a.failed == b.failed == 0
        seen.update(map(bytes, bits(a.outputs)))
    assert len(seen) > 1  # the robots held different values: not a run that shows nothing


@pytest.mark.parametrize("name", PROGRAMS)
@pytest.mark.parametrize("setting", ["lockstep", "swarmbot"])
def test_shared_exports_give_the_unshared_outputs(name: str, setting: str) -> None:
    src = PROGRAMS[name]
    new, old = shared(src), unshared(src)
    assert values_sent(new) < values_sent(old)  # something is shared, else this proves nothing
    pos = scene(name)
    world = protoswarm.World(layout=pos, comm_range=R, period=SWARMBOT["period"], sync=True) \
        if setting == "lockstep" else protoswarm.World(layout=pos, **SWARMBOT)
    a = protoswarm.Swarm(new.to_bytes(), world, seed=4)
    b = protoswarm.Swarm(old.to_bytes(), world, seed=4)
    lit(a)
    lit(b)
    if setting == "lockstep":
        assert_same_outputs(a, b, 40, rounds=1)
    else:
        assert_same_outputs(a, b, 12, seconds=0.5)


@pytest.mark.skipif(shutil.which("arm-none-eabi-gcc") is None, reason="no ARM cross compiler")
@pytest.mark.parametrize("name", ["collect", "average", "mixed"])
def test_shared_exports_on_swarmbots_give_the_unshared_native_outputs(name: str) -> None:
    """The shared program on 30 emulated SwarmBots in the paper's setting equals the unshared one
    run natively, every 0.5 s."""
    emulated = pytest.importorskip("protoswarm.firmware.emulated")
    src = PROGRAMS[name]
    new, old = shared(src), unshared(src)
    world = protoswarm.World(layout=scattered(30, 2, arena=(0, 0, 3.5, 3.5)), **SWARMBOT)
    emu = emulated.EmulatedSwarm(new.stripped().to_bytes(), world, seed=3)
    nat = protoswarm.Swarm(old.to_bytes(), world, seed=3, nbr_capacity=emu.nbr_capacity)
    lit(emu)
    lit(nat)
    assert_same_outputs(emu, nat, 8, seconds=0.5)
    assert not np.any(emu.status) and emu.errors() == {}
