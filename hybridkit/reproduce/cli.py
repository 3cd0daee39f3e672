"""``hybridkit reproduce -o report/ [--quick] [--fresh]``."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..argtypes import positive_int
from ..files import check_outputs, dumps_strict

__all__ = ["add_reproduce_parser"]


def _shipped_inputs() -> dict:
    """{folder: what} of the shipped files the experiments read (the package's data folders
    and, in a checkout, the repository's): ``-o`` may be none of them nor lie in one."""
    from .. import controllers
    from ..data import data_path
    from .experiments import ROOT

    inputs = {data_path("gaits", "running.yaml").parent: "the shipped gaits folder",
              data_path("urdf", "kneed_biped.urdf").parent: "the shipped URDF folder",
              Path(controllers.__file__).parent: "the shipped controllers folder"}
    for kind, what in (("gaits", "the shipped gaits folder"), ("urdf", "the shipped URDF folder")):
        if (ROOT / kind).is_dir():
            inputs.setdefault(ROOT / kind, what)
    results = ROOT / "docs" / "results"
    if results.is_dir():
        inputs[results] = "the shipped results folder (sweep CSVs)"
    return inputs


def _reproduce(args: argparse.Namespace) -> int:
    from .pipeline import reproduce
    from .report import MANAGED

    check_outputs(_shipped_inputs(), folders=[("-o", args.output, (*MANAGED, ".cache"))])
    summary = reproduce(args.output, quick=args.quick, fresh=args.fresh, workers=args.workers,
                        scheduler=args.scheduler)
    failed = [s["step"] for s in summary["steps"] if s["failed"]]
    cached = sum(s["cached"] for s in summary["steps"])
    if args.json:
        print(dumps_strict({"output": str(args.output), "seconds": summary["seconds"],
                          "steps": len(summary["steps"]), "cached": cached, "failed": failed}))
    else:
        agree = sum(r["verdict"].startswith("agrees") for r in summary["comparison"])
        print(f"wrote {args.output}/index.html and README.md in {summary['seconds']:.0f} s: "
              f"{len(summary['steps'])} steps ({cached} from the cache"
              + (f", failed: {', '.join(failed)}" if failed else "") + f"); "
              f"{agree} of {len(summary['comparison'])} paper values agree")
    if failed:
        print(f"hybridkit reproduce: {len(failed)} step(s) failed; see the report", file=sys.stderr)
    return 1 if failed else 0


def add_reproduce_parser(sub) -> None:
    """Register ``reproduce`` on the ``hybridkit`` subcommand parsers ``sub``."""
    p = sub.add_parser("reproduce", help="every experiment of the paper, with a report",
                       description="Run the paper's experiments and write OUTPUT/index.html and "
                       "OUTPUT/README.md: every figure, and every number of the paper beside "
                       "ours. Steps are cached in OUTPUT/.cache by the hash of their inputs.")
    p.add_argument("-o", "--output", default="report", help="report folder (default report/)")
    p.add_argument("--quick", action="store_true", help="re-simulate the shipped gaits and use "
                   "the shipped sweep CSVs instead of re-solving (a few minutes)")
    p.add_argument("--fresh", action="store_true", help="recompute every step (ignore the cache)")
    p.add_argument("--workers", type=positive_int, help="local processes (default: all cores)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="Dask scheduler tcp://host:port")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_reproduce)
