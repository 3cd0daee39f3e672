"""The ``hybridkit`` command line (DESIGN.md section 4).

Exit status: 0 done, 1 computation failed, 2 bad input (one line starting with the file).
Summaries go to stdout, progress to stderr; ``--json`` prints exactly one JSON object.
"""

from __future__ import annotations

import argparse
import json
import sys

from .errors import HybridkitError, SpecError
from .spec import load_graph

__all__ = ["main"]


def _validate(args: argparse.Namespace) -> int:
    system = load_graph(args.graph)
    robot = system.robot
    summary = {
        "graph": str(system.path),
        "robot": robot.name,
        "urdf": str(robot.urdf_path),
        "total_mass_kg": robot.total_mass,
        "dof": robot.nv,
        "joints": list(robot.joint_names),
        "slope_deg": system.terrain.slope_deg,
        "modes": {name: {"contact": m.contact,
                         "max_duration_s": m.max_duration,
                         "stiffness": {s.name: float(k) for s, k in zip(robot.springs, m.stiffness)},
                         "transitions": [{"guard": t.guard.kind, "frame": t.guard.frame,
                                          "resets": [r.kind for r in t.resets], "target": t.target}
                                         for t in m.transitions]}
                  for name, m in system.modes.items()},
        "springs": [{"name": s.name, "rest": s.rest,
                     "acts_on": _combination(robot, s.coefficients)} for s in robot.springs],
        "motors": [{"name": m.name, "acts_on": _combination(robot, m.coefficients)}
                   for m in robot.motors],
        "section": {"mode": system.section.mode, "anchor": system.section.anchor,
                    "state": [f"{c}" for c in system.section.coordinates]
                    + [f"d{c}" for c in system.section.coordinates]},
        "controls": {"motors": list(system.motors), "n_controls": system.n_controls,
                     "phases": [{"mode": p.mode, "intervals": p.intervals, "dt": p.dt}
                                for p in system.phases]},
        "step_cycle": list(system.step_cycle()),
    }
    if args.json:
        print(json.dumps(summary))
        return 0
    print(f"{system.path}: valid mode graph '{system.name}'")
    print(f"  robot      {robot.name} ({robot.urdf_path}), {robot.nv} dof, {robot.total_mass:g} kg")
    print(f"  joints     {', '.join(robot.joint_names)}")
    print(f"  terrain    slope {system.terrain.slope_deg:g} deg")
    for name, mode in summary["modes"].items():
        exits = "; ".join(f"{t['guard']}{'(' + t['frame'] + ')' if t['frame'] and t['guard'] != 'contact_release' else ''}"
                          f" -> {'+'.join(t['resets']) or 'no reset'} -> {t['target']}"
                          for t in mode["transitions"])
        print(f"  mode       {name}: contact {mode['contact']}, {exits}")
    for s in summary["springs"]:
        ks = ", ".join(f"{m} {summary['modes'][m]['stiffness'][s['name']]:g}" for m in system.modes)
        print(f"  spring     {s['name']} on {s['acts_on']}, rest {s['rest']:.4g}, K ({ks}) N m/rad")
    for m in summary["motors"]:
        print(f"  motor      {m['name']} on {m['acts_on']}")
    print(f"  section    entry of '{system.section.mode}', anchor {system.section.anchor} at the "
          f"origin, x = [{', '.join(summary['section']['state'])}]")
    print(f"  controls   {system.n_controls} per step: "
          + ", ".join(f"{p.mode} {p.intervals} x {p.dt if p.dt else 'whole phase'}" for p in system.phases))
    return 0


def _combination(robot, coefficients) -> str:
    terms = []
    for joint in robot.joint_names:
        c = coefficients[robot.coordinate(joint)]
        if c:
            sign = "-" if c < 0 else "+"
            mag = "" if abs(c) == 1 else f"{abs(c):g} "
            terms.append(f"{sign} {mag}{joint}")
    text = " ".join(terms)
    return text[2:] if text.startswith("+ ") else text


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="hybridkit", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("validate", help="load and check a robot and its mode graph")
    p.add_argument("graph", help="mode graph YAML file")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_validate)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except SpecError as exc:
        print(str(exc).splitlines()[0] if str(exc) else type(exc).__name__, file=sys.stderr)
        return 2
    except HybridkitError as exc:
        print(f"hybridkit: {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
