"""``hybridkit plot KIND INPUT -o OUT_STEM``: a figure as OUT_STEM.png and OUT_STEM.svg.

The figure modules are imported by the handlers, so registering the parser costs nothing.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..argtypes import non_negative_int, positive_int
from ..errors import SpecError
from ..files import check_outputs, dumps_strict

__all__ = ["KINDS", "add_plot_parser"]

KINDS = ("stick", "phase", "effort", "cot-slope", "cot-intervals", "eigenvalues")


def _stick(args):
    from ..simulation.trajectory import load_source
    from .stick import stick_data, stick_diagram

    src = load_source(args.input)
    if src.is_run:
        n = len(src.run_controls)
        if args.step >= n:
            raise SpecError(src.path, "steps", f"--step {args.step}: the run has steps 0..{n - 1}")
    d = stick_data(src, step=args.step)
    return stick_diagram(d), {"step": d.k, "snapshots": len(d.times)}, \
        f"step {d.k}, {len(d.times)} snapshots 10 ms apart"


def _phase(args):
    from .phase import phase_data, phase_portrait

    d = phase_data(args.input, steps=args.steps)
    steps = len({c.k for c in d.curves})
    return phase_portrait(d), {"steps": steps, "events": len(d.events)}, \
        f"{steps} steps, {len(d.events)} events P/Q/R/S marked"


def _effort(args):
    from .effort import effort_data, effort_plot

    d = effort_data(args.input, steps=args.steps)
    return effort_plot(d), {"steps": d.steps}, f"{d.steps} steps, {len(d.motors)} motors"


def _cot_slope(args):
    from .cot import cot_slope_plot

    return cot_slope_plot(args.input), {}, "COT versus slope"


def _cot_intervals(args):
    from .cot import cot_intervals_plot

    return cot_intervals_plot(args.input), {}, "COT versus interval size"


def _eigenvalues(args):
    from .eigen import NoClosedLoop, eigen_data, eigenvalue_plot

    try:
        d = eigen_data(args.input, args.controller)
    except NoClosedLoop as exc:               # a controller class without a linear closed loop
        raise SpecError(args.controller or args.input, "class" if args.controller else
                        "controller.class", str(exc)) from None
    info = {"max_abs_eigenvalue": float(abs(d.open_loop).max())}
    text = f"max |eig(A)| {info['max_abs_eigenvalue']:.4g}"
    if d.closed_loop is not None:
        info["closed_loop_max_abs_eigenvalue"] = float(abs(d.closed_loop).max())
        text += f", max |eig({d.closed_label})| {info['closed_loop_max_abs_eigenvalue']:.4g}"
    return eigenvalue_plot(d), info, text


CSV_KINDS = ("cot-slope", "cot-intervals")


def _inputs(args) -> dict:
    """{path: what} of the figure's inputs: the CSV, or the gait or run file with its graph
    and URDF, and the controller spec (checked against the gait's sizes)."""
    from ..controllers import controller_inputs, load_controller
    from ..gait.file import gait_inputs
    from ..simulation.trajectory import load_source

    if args.kind in CSV_KINDS:
        return {Path(args.input): "the input CSV"}
    src = load_source(args.input)
    inputs = gait_inputs(src.gait) | {src.path: "the run file" if src.is_run else "the gait file"}
    if args.controller:
        controller, _ = load_controller(args.controller, n_state=len(src.gait.x),
                                        n_controls=len(src.gait.u))
        inputs |= controller_inputs(args.controller, controller)
    return inputs


HANDLERS = {"stick": _stick, "phase": _phase, "effort": _effort, "cot-slope": _cot_slope,
            "cot-intervals": _cot_intervals, "eigenvalues": _eigenvalues}


def _plot(args: argparse.Namespace) -> int:
    from ..controllers import DesignError, ParameterError
    from ..simulation.trajectory import replay_warnings_to
    from .output import FORMATS, output_stem, save_figure

    if args.controller and args.kind != "eigenvalues":
        raise SpecError(args.input, "--controller", f"only the 'eigenvalues' figure takes a "
                        f"controller, not '{args.kind}'")
    stem = output_stem(args.output)
    check_outputs(_inputs(args), files=[("-o", stem.parent / f"{stem.name}.{fmt}")
                                        for fmt in FORMATS])
    try:
        with replay_warnings_to(lambda line: print(line, file=sys.stderr, flush=True)):
            ax, info, text = HANDLERS[args.kind](args)
    except ParameterError as exc:                 # a user class's own parameter check
        raise SpecError(args.controller or args.input, f"params.{exc.key}", exc.message) \
            from None
    except DesignError as exc:
        print(f"{args.controller or args.input}: design failed: {exc}", file=sys.stderr)
        return 1
    png, svg = save_figure(ax.figure, stem)
    if args.json:
        print(dumps_strict({"kind": args.kind, "input": str(args.input), "png": str(png),
                          "svg": str(svg), **info}))
    else:
        print(f"wrote {png} and {svg}: {args.kind} of {args.input}, {text}")
    return 0


def add_plot_parser(sub) -> None:
    """Register ``plot`` on the ``hybridkit`` subcommand parsers ``sub``."""
    p = sub.add_parser("plot", help="figures like the paper's, as PNG and SVG",
                       description="Write OUT_STEM.png and OUT_STEM.svg. stick, phase, effort: "
                       "from a gait file (re-simulated from x*) or a run file (replayed); "
                       "eigenvalues: from a gait or run file; cot-slope, cot-intervals: from a CSV.")
    p.add_argument("kind", choices=KINDS, help="the figure")
    p.add_argument("input", help="gait file, run file (JSON) or CSV, as the figure needs")
    p.add_argument("-o", "--output", required=True, metavar="OUT_STEM",
                   help="output path without extension (.png/.svg are added)")
    p.add_argument("--step", type=non_negative_int, default=0, help="stick: the step to draw (default 0)")
    p.add_argument("--steps", type=positive_int, help="phase, effort: steps of a gait run open loop "
                   "from x* (default: phase one leg cycle, effort 1), or the first steps of a run")
    p.add_argument("--controller", metavar="SPEC.yaml", help="eigenvalues: also those of the "
                   "closed loop A - B K with this controller (a run file's own by default)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_plot)
