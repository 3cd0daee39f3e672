"""``hybridkit basin GAIT --controller SPEC ...``: the verb's options and its summary.

The basin computation (:mod:`hybridkit.control.basin`, NumPy and Pinocchio) loads only when
the verb runs; this module imports from it, never the reverse.
"""

from __future__ import annotations

import sys

from ..argtypes import int_at_least, int_in, name_value, positive_float
from ..lazy import lazy_exports

__all__ = ["MAX_GRID", "default_axes", "register"]

MAX_GRID = 101
"""Most grid points per axis (101^2 runs per controller: hours on a few cores)."""

# default_axes lives in the library (hybridkit.control.basin); kept importable from here
__getattr__ = lazy_exports(__name__, {"hybridkit.control.basin": ("default_axes",)})[1]


def _check_cli_files(args) -> None:
    """The gait, its graph and URDF, the specs (checked against the gait's sizes) and their
    modules are inputs, which the output folder's files must not be."""
    from ..controllers import controller_inputs, load_controller
    from ..files import check_outputs
    from ..gait.file import gait_inputs, load_gait
    from .basin import output_names

    gait = load_gait(args.gait)
    inputs = gait_inputs(gait)
    for spec in args.controller:
        controller, _ = load_controller(spec, n_state=len(gait.x), n_controls=len(gait.u))
        inputs |= controller_inputs(spec, controller)
    check_outputs(inputs, folders=[("-o", args.output, output_names(args.controller))])


def _cli(args) -> int:
    from ..controllers import DesignError
    from ..executor import make_executor
    from ..files import dumps_strict
    from .basin import settled_fraction, basin_map, write_basin

    def progress(message):
        print(message, file=sys.stderr, flush=True)

    _check_cli_files(args)
    with make_executor(args.scheduler, args.workers) as executor:
        try:
            basin = basin_map(args.gait, args.controller, axes=args.axes, span=args.range,
                              grid=args.grid, steps=args.steps, start_offset=args.offset or (),
                              executor=executor,
                              progress=progress)
        except DesignError as exc:
            print(f"{exc}", file=sys.stderr)
            return 1
    written = write_basin(args.output, basin)
    summary = {"output": str(args.output), "seconds": round(basin.seconds, 2),
               "coordinates": list(basin.coordinates),
               "settled_fraction": {c["name"]: settled_fraction(basin.cells[c["name"]])
                                    for c in basin.controllers}}
    if args.json:
        print(dumps_strict(summary))
    else:
        for name, frac in summary["settled_fraction"].items():
            print(f"{name}: {frac:.0%} of {args.grid}x{args.grid} starts settle within "
                  f"{args.steps} steps ({basin.coordinates[0]} x {basin.coordinates[1]}, "
                  f"+-{args.range:.0%})")
        print(f"wrote {', '.join(p.name for p in written)} to {args.output} in "
              f"{basin.seconds:.1f} s")
    return 0


def register(sub) -> None:
    """Add the ``basin`` verb to the CLI's subparsers."""
    p = sub.add_parser("basin", help="basin of attraction: closed-loop runs from a grid of starts")
    p.add_argument("gait", help="gait file (JSON)")
    p.add_argument("--controller", action="append", required=True,
                   help="controller spec (YAML); repeat for more maps")
    p.add_argument("--axes", type=int, nargs=2, default=None, metavar=("I", "J"),
                   help="section coordinates perturbed (default: the first and the last rate, "
                   "n/2 and n - 1; on the running biped 4 7, dhip_1 and dknee_2)")
    p.add_argument("--range", type=positive_float, default=0.1,
                   help="relative perturbations in [-range, range] (default 0.1)")
    p.add_argument("--grid", type=int_in(2, MAX_GRID), default=11,
                   help=f"points per axis (default 11, at most {MAX_GRID})")
    p.add_argument("--steps", type=int_at_least(1), default=50, help="steps per run (default 50)")
    p.add_argument("--offset", type=name_value, action="append", metavar="NAME=VALUE",
                   help="absolute offset of every start in a section coordinate (rad, rad/s, "
                   "m or m/s; e.g. dhip_1=0.5); repeatable")
    p.add_argument("-o", "--output", default="basin", help="output folder (default basin/)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="Dask scheduler (tcp://host:port); "
                   "default: local processes")
    p.add_argument("--workers", type=int_at_least(1), help="local processes (default: all cores)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_cli)
