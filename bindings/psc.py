"""psc: the command line. Follows compiler conventions: results to -o or stdout, messages on
stderr, exit status 0 on success, 1 on any error in the user's input, 2 on bad usage.

Every subcommand raises what the user got wrong as a protoswarm.errors.PscError (status 1, or 2
for a UsageError) and handled() reports it, for all of them, as one line `psc: error: MESSAGE`;
compile errors are listed as a C compiler lists them (`file:line:col: error: ...`), then counted.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import argcomplete

from . import __version__
from .compiler import Compiled, CompileErrors, compile_source
from .compiler.bytecode import Bytecode, BytecodeError
from .compiler.disasm import listing
from .compiler.limits import MAX_CALL_DEPTH, MAX_DEPTH_DEFAULT
from .compiler.pipeline import decode_source
from .errors import Parser, PscError, handled
from .firmware.build import TARGETS as FIRMWARE_TARGETS
from .native import Program
from .outputs import Output, check_dir

NBR_CAPACITY_REPORTED = 16  # the neighbour count RAM figures are given for


def _ram(data: bytes, capacity: int) -> tuple[int, int]:
    """(state bytes, scratch bytes) as the VM reports them."""
    p = Program(data)
    return p.vm_size(), p.scratch_size(capacity)


def _read_source(path: Path) -> str:
    try:
        data = path.read_bytes()
    except OSError as e:
        raise PscError(f"cannot read {path}: {e.strerror}") from None
    try:
        return decode_source(data, str(path))
    except CompileErrors as e:
        raise PscError(f"cannot read {path}: {e.errors[0].message} (line {e.errors[0].span.line}, "  # type: ignore[union-attr]
                       f"column {e.errors[0].span.col})") from None  # type: ignore[union-attr]


def _compiled(text: str, file: str, **kw) -> Compiled:
    """compile_source, its warnings listed on stderr as errors are (`file:line:col: warning: ...`), then counted."""
    compiled = compile_source(text, file, **kw)
    if compiled.warnings:
        n = len(compiled.warnings)
        print(f"{compiled.format_warnings()}\n{n} warning{'s' if n != 1 else ''}", file=sys.stderr)
    return compiled


def _verified(path: Path, data: bytes) -> None:
    """Have the VM's own verifier check the code, so a tool never lists what a robot refuses."""
    try:
        Program(data)
    except BytecodeError as e:
        raise PscError(f"{path}: {e}") from None


def cmd_compile(args: argparse.Namespace) -> int:
    if not 0 <= args.max_depth <= MAX_CALL_DEPTH:
        raise PscError(f"--max-depth must be an integer from 0 to {MAX_CALL_DEPTH}, not {args.max_depth}")
    src = Path(args.source)
    out = Path(args.output) if args.output else src.with_suffix(".psb")
    if out.exists() and src.exists() and out.samefile(src):
        raise PscError(f"the output {out} is the source file; give another with -o")
    text = _read_source(src)
    with Output(out, "-o" if args.output else None) as output:  # checked now; written whole, or not at all
        compiled = _compiled(text, str(src), max_depth=args.max_depth)
        data = compiled.to_bytes(strip=args.strip)
        try:
            state, scratch = _ram(data, NBR_CAPACITY_REPORTED)  # the VM's verifier, before anything is written
        except BytecodeError as e:
            raise PscError(f"the VM refuses the compiled program ({e}); this is a compiler bug, please report "
                           "it") from None
        output.write(data)
        output.commit()
    bc = compiled.bytecode
    stripped = len(bc.stripped().to_bytes())
    report = [f"{out}: {len(data)} bytes ({stripped} stripped; code {len(bc.code)})"]
    report.append(f"RAM per robot {state + scratch} bytes ({state} state + {scratch} scratch "
                  f"for {NBR_CAPACITY_REPORTED} neighbours)")
    report.append(f"export {4 * bc.nexport} bytes per round ({15 + 4 * bc.nexport} as a radio packet)")
    print("; ".join(report), file=sys.stderr)
    if args.listing:
        print(listing(bc))
    return 0


def _read_psb(path: Path) -> tuple[Bytecode, bytes]:
    """A .psb file, read and checked by the Python reader and by the VM's verifier."""
    try:
        data = path.read_bytes()
    except OSError as e:
        raise PscError(f"cannot read {path}: {e.strerror}") from None
    try:
        bc = Bytecode.from_bytes(data)
    except BytecodeError as e:
        raise PscError(f"{path}: {e}") from None
    _verified(path, data)
    return bc, data


def cmd_disasm(args: argparse.Namespace) -> int:
    bc, _ = _read_psb(Path(args.program))
    print(listing(bc))  # verified code decodes: the verifier refuses unknown and truncated opcodes
    return 0


def cmd_sim(args: argparse.Namespace) -> int:
    from .sim.cli import simulate as sim_cli

    if args.expr is not None:
        if args.program is not None:
            raise PscError("give a program file or -e EXPR, not both")
        data = _compiled(args.expr, "<-e>").to_bytes()
    elif args.program is None:
        if getattr(args, "scenario", None):
            return sim_cli.run(args, None)  # the scenario file names the program
        raise PscError("psc sim needs a program: SRC.proto, OUT.psb, -e EXPR or --scenario FILE.json")
    elif args.program.endswith(".psb"):
        data = _read_psb(Path(args.program))[1]
    else:
        path = Path(args.program)
        data = _compiled(_read_source(path), str(path)).to_bytes()
    return sim_cli.run(args, data)


def cmd_view(args: argparse.Namespace) -> int:
    from .sim.cli import view

    return view.run(args)


def cmd_firmware(args: argparse.Namespace) -> int:
    """psc firmware build: the program linked into flash images for a target (firmware_port/)."""
    from .firmware import BuildError, build_firmware

    path = Path(args.program)
    check_dir(Path(args.output or "."), "-o")  # before anything is compiled
    if path.suffix == ".psb":
        data = _read_psb(path)[1]
    else:
        data = _compiled(_read_source(path), str(path)).to_bytes(strip=True)
    try:
        img = build_firmware(data, args.target, args.output or ".", name=path.stem,
                             nbr_capacity=args.neighbours)
    except BuildError as e:
        raise PscError(f"{path}: {e}") from None
    print(img.report())
    return 0


def cmd_lsp(args: argparse.Namespace) -> int:
    from .compiler.lsp import serve  # imported late: pygls is loaded only by the language server

    serve()
    return 0


def parser() -> argparse.ArgumentParser:
    p = Parser(prog="psc", description="The Protoswarm compiler and simulator.")
    p.add_argument("--version", action="version", version=f"psc (protoswarm) {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True

    c = sub.add_parser("compile", help="compile SRC.proto to bytecode")
    c.add_argument("source", metavar="SRC.proto")
    c.add_argument("-o", dest="output", metavar="OUT.psb", help="output file (default: SRC.psb)")
    c.add_argument("--strip", action="store_true", help="leave out the debug section")
    c.add_argument("--listing", action="store_true", help="print the disassembly to stdout")
    c.add_argument("--max-depth", type=int, default=MAX_DEPTH_DEFAULT, metavar="N",
                   help=f"call depth allowed for recursive functions, 0 to {MAX_CALL_DEPTH} "
                   f"(default {MAX_DEPTH_DEFAULT})")
    c.set_defaults(run=cmd_compile)

    d = sub.add_parser("disasm", help="print the instructions of a .psb file")
    d.add_argument("program", metavar="OUT.psb")
    d.set_defaults(run=cmd_disasm)

    s = sub.add_parser("sim", help="run a program on a simulated swarm")
    s.add_argument("program", nargs="?", metavar="SRC.proto|OUT.psb")
    s.add_argument("-e", dest="expr", metavar="EXPR", help="the program as an expression")
    from .sim.cli import options as sim_options

    sim_options.add_arguments(s)
    s.set_defaults(run=cmd_sim)

    v = sub.add_parser("view", help="open a rerun recording of a run (psc sim --rerun) in the viewer")
    from .sim.cli import view

    view.add_arguments(v)
    v.set_defaults(run=cmd_view)

    e = sub.add_parser("experiment", help="reproduce one of the paper's experiments (docs/experiments.md)")
    from .sim.experiments import cli as experiment_cli

    experiment_cli.add_arguments(e)
    e.set_defaults(run=experiment_cli.run)

    f = sub.add_parser("firmware", help="build robot firmware with a program linked in")
    fsub = f.add_subparsers(dest="action", metavar="ACTION")
    fsub.required = True
    fb = fsub.add_parser("build", help="ELF, raw binary and Intel HEX images for a target; prints flash and RAM use")
    fb.add_argument("program", metavar="SRC.proto|OUT.psb")
    fb.add_argument("--target", required=True, choices=list(FIRMWARE_TARGETS))
    fb.add_argument("-o", dest="output", metavar="DIR", help="output directory (default: .)")
    fb.add_argument("--neighbours", type=int, default=NBR_CAPACITY_REPORTED, metavar="N",
                    help=f"neighbour table size (default {NBR_CAPACITY_REPORTED})")
    fb.set_defaults(run=cmd_firmware)

    lsp = sub.add_parser("lsp", help="the language server for editors, on standard input and output (docs/editors.md)")
    lsp.set_defaults(run=cmd_lsp)
    return p


def main(argv: list[str] | None = None) -> int:
    return handled(_main, argv)  # the parser too: whatever goes wrong anywhere is one line


def _main(argv: list[str] | None) -> int:
    p = parser()
    argcomplete.autocomplete(p)  # a shell asking for completions (docs/cli.md) is answered here, and exits
    args = p.parse_args(argv)
    return args.run(args)


if __name__ == "__main__":
    sys.exit(main())
