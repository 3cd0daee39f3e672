"""Virtual constraints fitted to a gait's own step: the ``law:`` block of a mode's
``virtual_constraints`` law (hybridkit.laws.fit, issue 30), printed as YAML.

Usage: python scripts/fit_virtual_constraints.py GAIT.json --mode MODE
       --phase JOINT=WEIGHT [--phase ...] --degree M --kp KP --kd KD
       [--control MOTOR=K,K ...]

The phase variable is theta = sum of WEIGHT * JOINT (monotone over the mode), normalised from
its value at the mode's start to its value at its end; each motor's coordinate gets a Bezier
polynomial of degree M in it, by least squares over the step's samples. ``--control`` declares
that motor's coefficients K (from 0) as step-to-step controls (event-based updates). The block made
gaits/five_link_walker_hzd.yaml's law (its header repeats the command; a test re-runs it).
"""

import argparse
import sys

import yaml

from hybridkit import load_gait
from hybridkit.errors import SimulationError
from hybridkit.laws.fit import fit_virtual_constraints


def _weight(text: str) -> tuple[str, float]:
    joint, sep, weight = text.partition("=")
    if not sep:
        raise argparse.ArgumentTypeError(f"expected JOINT=WEIGHT, got '{text}'")
    return joint, float(weight)


def _controls(text: str) -> tuple[str, list[int]]:
    motor, sep, indices = text.partition("=")
    try:
        return motor, [int(k) for k in indices.split(",")] if sep else []
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected MOTOR=K,K, got '{text}'") from None


def _servo(text: str) -> tuple[str, str]:
    motor, sep, joint = text.partition("=")
    if not sep or not joint:
        raise argparse.ArgumentTypeError(f"expected MOTOR=JOINT, got '{text}'")
    return motor, joint


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("gait")
    parser.add_argument("--mode", required=True)
    parser.add_argument("--phase", type=_weight, action="append", required=True,
                        metavar="JOINT=WEIGHT")
    parser.add_argument("--degree", type=int, required=True)
    parser.add_argument("--kp", type=float, required=True,
                        help="1/s^2 (N m/rad with --servo)")
    parser.add_argument("--kd", type=float, required=True, help="1/s (N m s/rad with --servo)")
    parser.add_argument("--control", type=_controls, action="append", default=[],
                        metavar="MOTOR=K,K")
    parser.add_argument("--servo", type=_servo, action="append", default=[],
                        metavar="MOTOR=JOINT", help="a pd law: MOTOR servoes JOINT")
    args = parser.parse_args(argv)
    servo = dict(args.servo) or None
    loose = [motor for motor, _ in args.control if servo and motor not in servo]
    if loose:
        parser.error(f"--control {loose[0]}: expected a motor given by --servo "
                     f"({', '.join(servo)}); a pd law references only those")
    gait = load_gait(args.gait)
    try:
        law, gap = fit_virtual_constraints(gait.system, gait.x, gait.u, args.mode,
                                           dict(args.phase), args.degree, servo=servo)
    except (ValueError, SimulationError) as exc:
        parser.error(str(exc))
    controls = {"controls": dict(args.control)} if args.control else {}
    if servo:
        motors = {m: {"kp": args.kp, "kd": args.kd, "joint": servo[m]} | fit
                  for m, fit in law["outputs"].items()}
        block = {"law": {"type": "pd", "phase": law["phase"], "motors": motors} | controls}
    else:
        block = {"law": {"type": "virtual_constraints", "phase": law["phase"], "kp": args.kp,
                         "kd": args.kd, "outputs": law["outputs"]} | controls}
    print(f"# fitted to {args.gait}, mode {args.mode}: largest gap {gap:.4f} rad",
          file=sys.stderr)
    print(yaml.safe_dump(block, sort_keys=False, default_flow_style=None, width=80), end="")
    return 0


if __name__ == "__main__":
    sys.exit(main())
