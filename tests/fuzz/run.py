"""The fuzzing runner: builds the libFuzzer harnesses (clang), runs every harness, one after the
other, and prints one line per harness. Exit status 1 if any harness found a crash.

    python tests/fuzz/run.py --seconds 120            (make fuzz FUZZ_SECONDS=120)
    python tests/fuzz/run.py --runs 2000 --work DIR   (tests/test_fuzz.py: a bounded run)
    python tests/fuzz/run.py --only compile,psb --seconds 30

A harness's seeds (HARNESSES below: the committed corpus, the examples, the golden programs) are
copied into WORK/NAME/seeds; what it finds worth keeping goes to WORK/NAME/corpus (kept between
runs, so fuzzing picks up where it stopped); crash inputs and the fuzzer's log go to
OUT/NAME/ (crash-*, timeout-*, oom-*, leak-*: libFuzzer's names). WORK defaults to
build/fuzz, OUT to out/fuzz: neither is in the source tree's tracked files. After a crash a
timed harness starts again, with what it has found, until its time is up (at most
MAX_CRASHES crashes a harness); a bounded one (--runs) stops at its first.

docs/reliability.md "Fuzzing" says how a crash becomes a regression test.
"""

from __future__ import annotations

import argparse
import glob
import hashlib
import os
import re
import shutil
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
CFLAGS = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-g", "-O1", "-ffp-contract=off",
          "-fsanitize=fuzzer,address,undefined", "-fno-sanitize-recover=all", "-DPS_CHECKED"]
MAX_CRASHES = 5
TIMEOUT = {"c": 10, "py": 30}  # seconds one input may take before it counts as a hang


@dataclass(frozen=True)
class Harness:
    name: str
    kind: str  # "c": a libFuzzer binary built from sources; "py": tests/fuzz/py/NAME.py under atheris
    seeds: tuple[str, ...]  # globs, relative to the repository
    sources: tuple[str, ...] = ()  # C sources (globs), relative to the repository
    target: str = ""  # a Python harness's file, if not tests/fuzz/py/NAME.py


HARNESSES = (
    Harness("vm_round", "c", ("tests/fuzz/corpus/psb/*",), ("vm/*.c", "tests/fuzz/c/vm_round.c")),
    Harness("packet", "c", ("tests/fuzz/corpus/packet/*",), ("vm/*.c", "tests/fuzz/c/packet.c")),
    Harness("fw_radio", "c", ("tests/fuzz/corpus/radio/*",),
            ("vm/*.c", "firmware_port/radio.c", "tests/fuzz/c/fw_radio.c")),
    Harness("compile", "py", ("tests/fuzz/corpus/source/*", "examples/*.proto", "tests/golden/*.proto")),
    Harness("scenario", "py", ("tests/fuzz/corpus/scenario/*", "examples/*.json")),
    Harness("layout", "py", ("tests/fuzz/corpus/layout/*",)),
    Harness("psb", "py", ("tests/fuzz/corpus/psb/*",)),
)


@dataclass
class Result:
    name: str
    runs: int = 0
    seconds: float = 0.0
    corpus: int = 0
    crashes: list[tuple[Path, str]] = field(default_factory=list)  # (input, what happened)
    not_run: str = ""  # why the harness could not be built (a failure too)

    def line(self) -> str:
        if self.not_run:
            return f"{self.name}: not run: {self.not_run}"
        head = f"{self.name}: {self.runs} runs in {self.seconds:.0f} s, corpus {self.corpus}"
        if not self.crashes:
            return f"{head}: ok"
        first = self.crashes[0]
        more = f" (+{len(self.crashes) - 1} more)" if len(self.crashes) > 1 else ""
        return f"{head}: CRASH {first[0]}: {first[1]}{more}"


def _files(globs: tuple[str, ...]) -> list[Path]:
    return sorted(Path(p) for g in globs for p in glob.glob(str(ROOT / g)) if Path(p).is_file())


def build(h: Harness, bindir: Path) -> Path:
    """The harness's binary. Each source is compiled to an object once (the VM's are shared by
    the harnesses) and again only when it or a header is newer."""
    clang = shutil.which("clang")
    if clang is None:
        raise FileNotFoundError("clang is not installed (make system installs it)")
    headers = _files(("vm/*.h", "vm/*.def", "hal/*.h", "firmware_port/*.h", "tests/fuzz/c/*.h"))
    newest_header = max(p.stat().st_mtime for p in headers)
    objs = []
    for src in _files(h.sources):
        rel = src.relative_to(ROOT) if src.is_relative_to(ROOT) else Path(src.name)
        obj = bindir / "obj" / ("__".join(rel.with_suffix("").parts) + ".o")
        if not obj.exists() or obj.stat().st_mtime < max(src.stat().st_mtime, newest_header):
            obj.parent.mkdir(parents=True, exist_ok=True)
            subprocess.run([clang, *CFLAGS, f"-I{HERE / 'c'}", "-c", str(src), "-o", str(obj)], check=True)
        objs.append(obj)
    exe = bindir / h.name
    subprocess.run([clang, *CFLAGS, *map(str, objs), "-lm", "-o", str(exe)], check=True)
    return exe


def dictionary(h: Harness, work: Path) -> Path | None:
    """A libFuzzer dictionary of the words a harness's inputs are made of, written from the
    project's own tables so it never drifts from them."""
    if h.name == "compile":
        from protoswarm.compiler import prims

        library = (ROOT / "compiler" / "library.proto").read_text()
        words = {*prims.names(), *prims.SPECIAL_FORMS, *re.findall(r"\(def\s+([^\s()]+)", library),
                 "(", ")", "'", "#|", "|#", ";", "(tup ", "(def f (x) ", "((x 1) y)", "1e39", "3.4028235e38",
                 "-0", "0.5", "4294967296", "true", "false"}
    elif h.name == "scenario":
        from protoswarm.sim import layouts, scenario

        words = {*(f'"{k}":' for k in scenario.KEYS), *(f'"{n}"' for n in layouts.NAMES),
                 '"pos.csv"', '"way.csv"', '{"robot": 0, "file": "way.csv"}', '{"robot": 0, "path": [[0, 0, 0]]}',
                 "[", "]", "{", "}", ",", "null", "true", "false", "1e39", "-1", "0.5", "4294967296", "1e400"}
    else:
        return None
    path = work / f"{h.name}.dict"
    path.parent.mkdir(parents=True, exist_ok=True)
    esc = {"\\": "\\\\", '"': '\\"'}
    lines = ['"' + "".join(esc.get(c, c) if " " <= c <= "~" else f"\\x{ord(c):02x}" for c in w) + '"'
             for w in sorted(words)]
    path.write_text("\n".join(lines) + "\n")
    return path


def _signature(log: str) -> str:
    """What the crash was, in one line: the Python exception's last line, the harness's failed
    check, the sanitizer's summary, or libFuzzer's word for it (timeout, out-of-memory, ...)."""
    m = re.search(r"=== Uncaught Python exception: ===\n(.*)", log)
    if m:
        return m.group(1)[:300]
    for pattern in (r"fuzz check failed: .*", r"SUMMARY: \w+Sanitizer: .*", r"ERROR: libFuzzer: .*"):
        m = re.search(pattern, log)
        if m:
            return m.group(0)[:300]
    return "exited abnormally (see the log)"


def fuzz(h: Harness, args: argparse.Namespace) -> Result:
    work = Path(args.work) / h.name
    out = Path(args.out) / h.name
    res = Result(h.name)
    try:
        cmd = [str(build(h, Path(args.work) / "bin"))] if h.kind == "c" else \
            [sys.executable, str(HERE / "pyfuzz.py"), h.target or h.name]
    except (FileNotFoundError, subprocess.CalledProcessError) as e:
        res.not_run = str(e)
        return res
    seeds, corpus = work / "seeds", work / "corpus"
    shutil.rmtree(seeds, ignore_errors=True)
    seeds.mkdir(parents=True)
    corpus.mkdir(parents=True, exist_ok=True)
    out.mkdir(parents=True, exist_ok=True)
    for old in out.glob("log-*.txt"):  # this run's logs only; earlier crash inputs stay
        old.unlink()
    for f in _files(h.seeds):  # seeds named by content: the same file from two globs is one seed
        shutil.copyfile(f, seeds / hashlib.sha1(f.read_bytes()).hexdigest())
    flags = [f"-artifact_prefix={out}/", f"-timeout={TIMEOUT[h.kind]}", "-print_final_stats=1"]
    d = dictionary(h, Path(args.work))
    if d:
        flags.append(f"-dict={d}")
    env = {**os.environ, "PYTHONHASHSEED": "0"}
    if args.ignore:
        env["PS_FUZZ_IGNORE"] = "|".join(f"(?:{r})" for r in args.ignore)
    start = time.monotonic()
    deadline = start + (args.seconds or 0)
    attempt = 0
    while True:
        attempt += 1
        if args.runs is not None:
            budget = [f"-runs={args.runs}", "-seed=1"]
        else:
            budget = [f"-max_total_time={max(1, int(deadline - time.monotonic()))}"]
        before = set(out.iterdir())
        log = out / f"log-{attempt}.txt"
        with open(log, "w") as f:
            p = subprocess.run([*cmd, *flags, *budget, str(corpus), str(seeds)], stdin=subprocess.DEVNULL, stdout=f,
                               stderr=subprocess.STDOUT, cwd=ROOT, env=env)
        text = log.read_text(errors="replace")
        res.runs += sum(int(n) for n in re.findall(r"stat::number_of_executed_units: (\d+)", text))
        new = sorted(a for a in set(out.iterdir()) - before if not a.name.startswith("log-"))
        if p.returncode != 0:
            res.crashes.append((new[0] if new else log, _signature(text)))
        if args.runs is not None or p.returncode == 0 or len(res.crashes) >= MAX_CRASHES \
                or time.monotonic() >= deadline - 1:
            break
    res.seconds = time.monotonic() - start
    res.corpus = sum(1 for _ in corpus.iterdir())
    return res


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    budget = ap.add_mutually_exclusive_group(required=True)
    budget.add_argument("--seconds", type=int, help="how long to fuzz each harness")
    budget.add_argument("--runs", type=int, help="how many inputs each harness runs (its seeds included)")
    ap.add_argument("--only", help="comma-separated harness names (default: all): "
                    + ", ".join(h.name for h in HARNESSES))
    ap.add_argument("--work", default=str(ROOT / "build" / "fuzz"), help="binaries and corpora (build/fuzz)")
    ap.add_argument("--out", default=str(ROOT / "out" / "fuzz"), help="crash inputs and logs (out/fuzz)")
    ap.add_argument("--ignore", action="append", default=[], metavar="REGEX",
                    help="Python harnesses: absorb exceptions whose 'Type: message' matches, to fuzz on past a "
                    "defect already reported (repeatable)")
    args = ap.parse_args(argv)
    chosen = HARNESSES
    if args.only:
        names = args.only.split(",")
        unknown = sorted(set(names) - {h.name for h in HARNESSES})
        if unknown:
            ap.error(f"no harness named {', '.join(unknown)}")
        chosen = tuple(h for h in HARNESSES if h.name in names)
    failed = False
    for h in chosen:
        r = fuzz(h, args)
        print(r.line(), flush=True)
        for path, what in r.crashes[1:]:
            print(f"    {path}: {what}", flush=True)
        failed |= bool(r.crashes or r.not_run)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
