"""The VM's hot path against hand-written C: builds benchmarks/vm_micro.c and prints a table.

Compiles the paper's distance-to (paper-distance-to: the gradient vm_micro.c also writes by hand;
the library's distance-to heals, at a cost bench_sim.py's heal row measures), gradcast and
disperse with psc (stripped) into a temporary directory,
builds vm_micro.c with the VM's sources (gcc -O2 -std=c99 -ffp-contract=off), and runs it for
N = 1,000 and 100,000 robots with about K = 8, 16, 30, 60 neighbours each. No thresholds: it
measures. See docs/performance.md.
    python benchmarks/bench_vm.py [--seconds S] [--reps R] [--sizes N,N] [--ks K,K]
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PROGRAMS = {
    "dist": "(paper-distance-to (= (id) 0))",
    "grad": "(gradcast (= (id) 0) (id))",
    "disp": "(mov (disperse))",
}
CFLAGS = ["-O2", "-std=c99", "-ffp-contract=off"]


def psc() -> list[str]:
    local = Path(sys.executable).parent / "psc"
    if local.exists():
        return [str(local)]
    found = shutil.which("psc")
    if found:
        return [found]
    return [sys.executable, "-m", "protoswarm.psc"]


def build(tmp: Path) -> Path:
    cc = os.environ.get("CC") or shutil.which("gcc") or "cc"
    exe = tmp / "vm_micro"
    srcs = [str(ROOT / "benchmarks" / "vm_micro.c"), *map(str, sorted((ROOT / "vm").glob("*.c")))]
    subprocess.run([cc, *CFLAGS, "-o", str(exe), *srcs, "-lm"], check=True)
    return exe


def compile_programs(tmp: Path) -> list[Path]:
    out = []
    for name, text in PROGRAMS.items():
        src, psb = tmp / f"{name}.proto", tmp / f"{name}.psb"
        src.write_text(text + "\n")
        subprocess.run([*psc(), "compile", str(src), "--strip", "-o", str(psb)], check=True,
                       capture_output=True)
        out.append(psb)
    return out


def machine() -> str:
    model = "?"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{model}, {os.cpu_count()} cpus"


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=0.3, help="minimum seconds per timed run")
    ap.add_argument("--reps", type=int, default=3, help="timed runs per figure (the best is kept)")
    ap.add_argument("--sizes", default="1000,100000")
    ap.add_argument("--ks", default="8,16,30,60")
    args = ap.parse_args(argv)
    sizes = [int(s) for s in args.sizes.split(",")]
    ks = [float(k) for k in args.ks.split(",")]
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        exe = build(tmp)
        psbs = compile_programs(tmp)
        pairs = [str(x) for n in sizes for k in ks for x in (n, k)]
        cmd = [str(exe), "--seconds", str(args.seconds), "--reps", str(args.reps), *map(str, psbs), *pairs]
        print(f"machine: {machine()}; one thread; best of {args.reps} runs of >= {args.seconds} s")
        print("robot-rounds/s; dist = (paper-distance-to (= (id) 0)), C = the same by hand over the same CSR lists")
        head = (f"{'N':>7} {'K':>3} {'deg':>5} {'dist VM':>11} {'dist C':>11} {'VM/C':>5} "
                f"{'ns/rr VM':>8} {'ns/nbr VM':>9} {'ns/nbr C':>8} {'grad VM':>10} {'disp VM':>10}")
        print(head)
        with subprocess.Popen(cmd, stdout=subprocess.PIPE, text=True) as proc:
            assert proc.stdout is not None
            for line in proc.stdout:
                r = {k: float(v) for k, v in (kv.split("=") for kv in line.split())}
                deg = r["deg"]
                ratio = r["dist_c"] / r["dist_vm"]
                ns_vm, ns_c = 1e9 / r["dist_vm"], 1e9 / r["dist_c"]
                print(f"{int(r['n']):>7} {int(r['k']):>3} {deg:>5.1f} {r['dist_vm']:>11,.0f} "
                      f"{r['dist_c']:>11,.0f} {ratio:>5.2f} {ns_vm:>8.1f} {ns_vm / deg:>9.2f} "
                      f"{ns_c / deg:>8.2f} {r['grad_vm']:>10,.0f} {r['disp_vm']:>10,.0f}", flush=True)
        if proc.returncode != 0:
            return proc.returncode
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
