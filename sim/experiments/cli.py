"""`psc experiment NAME|all`: run the paper's experiments (docs/experiments.md).

bindings/psc.py owns the parser; it calls add_arguments(parser) and run(args). Each experiment
writes DIR/NAME/NAME.{csv,json,png,rrd}; a line per experiment on stdout says where and how many
of its claims hold, then each that does not. A bad name, sweep or option is a PscError (psc
reports it: one line on stderr, exit status 1).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from ...errors import PscError
from ...outputs import check_dir
from . import runner


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("name", metavar="NAME", help=f"an experiment ({', '.join(runner.NAMES)}) or all")
    p.add_argument("--out", metavar="DIR", default="out/experiments", help="where to write (default out/experiments)")
    p.add_argument("--seeds", metavar="K", default=None, help="seeds per variant, 1 to 10000 (default: the "
                   "experiment's)")
    p.add_argument("--quick", action="store_true", help="small worlds, few seeds, short runs (the tests' form)")
    p.add_argument("--sweep", metavar="KEY=V1,V2,...", action="append", default=[],
                   help="also vary a World field or an experiment parameter (repeatable: a grid)")
    p.add_argument("--workers", metavar="N", default=None,
                   help="processes running seeds in parallel, 1 to 1024 (default: one per core)")
    p.add_argument("--scheduler", metavar="ADDRESS", default=None,
                   help="run on a Dask cluster (dask.distributed scheduler address) instead of local processes")
    p.add_argument("--no-record", dest="record", action="store_false", help="write no rerun recording")
    p.add_argument("--quiet", action="store_true", help="no progress bar on stderr (it is drawn only on a terminal)")


def run(args: argparse.Namespace) -> int:
    try:
        if args.name != "all":
            runner.module(args.name)  # an unknown name is an error before anything runs
        check_dir(Path(args.out), "--out")  # so is a folder that cannot be written
        names = runner.NAMES if args.name == "all" else (args.name,)
        sweep = runner.parse_sweep(args.sweep)
        for name in names:
            res = runner.experiment(name, Path(args.out), seeds=args.seeds, quick=args.quick, workers=args.workers,
                                    scheduler=args.scheduler, sweep=sweep, record=args.record,
                                    progress=False if args.quiet else None)
            print(f"{name}: {len(res.rows)} rows in {res.seconds:.1f} s -> {res.files[0].parent}/: "
                  f"{runner.claims_line(res.summary['claims_count'])}; the JSON has each")
            for c in res.summary.get("claims", []):
                if not c["holds"]:
                    print(f"  does not hold: {c['ours']}")
        return 0
    except runner.ExperimentError as e:  # runner.py's own (a ValueError), reported as psc reports errors
        raise PscError(str(e)) from None
