"""The ``hybridkit`` command line (DESIGN.md section 4).

Exit status: 0 done, 1 computation failed, 2 bad input (one line starting with the file).
Summaries go to stdout, progress to stderr; ``--json`` prints exactly one JSON object.
"""

from __future__ import annotations

import argparse
import json
import sys
import traceback
from pathlib import Path

from .argtypes import (
    finite_float,
    float_in,
    mode_joint_range,
    mode_seconds,
    name_torque,
    name_value,
    non_negative_float,
    non_negative_int,
    objective_weights,
    positive_float,
    positive_int,
)
from .errors import HybridkitError, SpecError, capped
from .files import check_outputs, dumps_strict, sigterm_as_exit
from .viz.cli import add_play_parser

__all__ = ["main"]


def _limit_text(limit) -> str:
    return "-" if limit is None else f"{limit:g}"


def _joint_stops(robot) -> dict:
    """{joint: {"lower": rad or m, "upper": ...}} of the URDF limits that are stops
    (:meth:`hybridkit.model.robot.Robot.joint_stops`)."""
    stops = {}
    for joint, _, side, limit in robot.joint_stops():
        stops.setdefault(joint, {})["upper" if side > 0 else "lower"] = limit
    return stops


def _validate(args: argparse.Namespace) -> int:
    from .model.spec import load_graph

    system = load_graph(args.graph)
    robot = system.robot
    summary = {
        "graph": str(system.path),
        "robot": robot.name,
        "urdf": str(robot.urdf_path),
        "total_mass_kg": robot.total_mass,
        "dof": robot.nv,
        "joints": list(robot.joint_names),
        "joint_stops": _joint_stops(robot),
        "slope_deg": system.terrain.slope_deg,
        "modes": {name: {"contact": m.contact,
                         "max_duration_s": m.max_duration,
                         "stiffness": {s.name: float(k) for s, k in zip(robot.springs, m.stiffness)},
                         "transitions": [{"guard": t.guard.kind, "event": t.guard.describe(),
                                          "resets": [r.kind for r in t.resets], "target": t.target}
                                         for t in m.transitions],
                         "law": None if m.law is None else m.law.describe()}
                  for name, m in system.modes.items()},
        "springs": [{"name": s.name, "rest": s.rest, "unit": robot.spring_unit(s),
                     "acts_on": _combination(robot, s.coefficients)} for s in robot.springs],
        "motors": [{"name": m.name, "acts_on": _combination(robot, m.coefficients)}
                   for m in robot.motors],
        "section": {"mode": system.section.mode, "anchor": system.section.anchor,
                    "state": [f"{c}" for c in system.section.coordinates]
                    + [f"d{c}" for c in system.section.coordinates]},
        "controls": {"motors": list(system.motors), "n_controls": system.n_controls,
                     "phases": [{"mode": p.mode, "intervals": p.intervals, "dt": p.dt}
                                for p in system.phases],
                     "law_parameters": [f"{mode}:{name}" for mode, name in system.law_parameters]},
        "step_cycle": list(system.step_cycle()),
    }
    if args.json:
        print(json.dumps(summary))
        return 0
    print(f"{system.path}: valid mode graph '{system.name}'")
    print(f"  robot      {robot.name} ({robot.urdf_path}), {robot.nv} dof, {robot.total_mass:g} kg")
    print(f"  joints     {', '.join(robot.joint_names)}")
    print("  stops      " + (", ".join(
        f"{joint} [{_limit_text(stop.get('lower'))}, {_limit_text(stop.get('upper'))}] "
        f"{'m' if robot.is_prismatic(joint) else 'rad'}"
        for joint, stop in summary["joint_stops"].items()) or "none"))
    print(f"  terrain    slope {system.terrain.slope_deg:g} deg")
    for name, mode in summary["modes"].items():
        exits = "; ".join(f"{t['event']} -> {'+'.join(t['resets']) or 'no reset'} -> {t['target']}"
                          for t in mode["transitions"])
        law = f"; law: {mode['law']}" if mode["law"] else ""
        print(f"  mode       {name}: contact {mode['contact']}, {exits}{law}")
    for s in summary["springs"]:
        ks = ", ".join(f"{m} {summary['modes'][m]['stiffness'][s['name']]:g}" for m in system.modes)
        print(f"  spring     {s['name']} on {s['acts_on']}, rest {s['rest']:.4g}, K ({ks}) "
              f"{s['unit']}")
    for m in summary["motors"]:
        print(f"  motor      {m['name']} on {m['acts_on']}")
    print(f"  section    entry of '{system.section.mode}', anchor {system.section.anchor} at the "
          f"origin, x = [{', '.join(summary['section']['state'])}]")
    laws = summary["controls"]["law_parameters"]
    print(f"  controls   {system.n_controls} per step: "
          + ", ".join(f"{p.mode} {p.intervals} x {p.dt if p.dt else 'whole phase'}" for p in system.phases)
          + (f"; then law parameters {', '.join(laws)} (offsets)" if laws else ""))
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


def _progress(message: str) -> None:
    print(message, file=sys.stderr, flush=True)


def _phases_from_args(system, args):
    """Control phases with the command line's interval options applied."""
    from .model.graph import ControlPhase
    phases = []
    for phase in system.phases:
        n = getattr(args, f"{phase.mode}_intervals", None) or phase.intervals
        dt = getattr(args, f"{phase.mode}_dt", None) or phase.dt
        if n > 1 and dt is None:
            raise SpecError(system.path, f"controls.phases.{phase.mode}",
                            f"--{phase.mode}-intervals {n} needs --{phase.mode}-dt")
        phases.append(ControlPhase(phase.mode, n, dt if n > 1 or dt else None))
    return tuple(phases)


def _mode_triples(system, option: str, form: str, pairs, check) -> tuple:
    """``option``'s MODE:NAME=VALUE pairs (``form``, e.g. --clearance-of MODE:FRAME=M) as
    (mode, name, value), checked by ``check(triples)``: its ValueError becomes the option's
    SpecError."""
    triples = []
    for key, value in pairs or ():
        mode, sep, name = key.partition(":")
        if not sep:
            raise SpecError(system.path, option,
                            f"expected {form}, got {key + '=' + format(value, 'g')!r}")
        triples.append((mode, name, value))
    try:
        check(tuple(triples))
    except ValueError as exc:
        raise SpecError(system.path, option, str(exc)) from None
    return tuple(triples)


def _mode_durations(system, least, most) -> tuple[tuple, tuple]:
    """--min-duration and --max-duration MODE=S pairs, checked
    (hybridkit.gait.shooting.check_mode_min_durations, check_mode_max_durations)."""
    from .gait.shooting import check_mode_max_durations, check_mode_min_durations
    least, most = tuple(least or ()), tuple(most or ())
    for option, check in (("--min-duration", lambda: check_mode_min_durations(system, least)),
                          ("--max-duration", lambda: check_mode_max_durations(system, most, least))):
        try:
            check()
        except ValueError as exc:
            raise SpecError(system.path, option, str(exc)) from None
    return least, most


PROBLEM_OPTIONS = {"joint_bounds": "--joint-bound", "stop_margin": "--stop-margin",
                   "min_step_length": "--min-step-length", "max_step_length": "--max-step-length",
                   "min_step_duration": "--min-step-duration",
                   "max_step_duration": "--max-step-duration", "objective": "--objective",
                   "objective_weights": "--objective-weights", "regularise": "--regularise"}
"""The declared gait problem's options of ``gait solve``, by GaitConstraints field."""


def _gait_problem(system, args) -> dict:
    """The graph's declared gait problem with the options given in its place
    (hybridkit.gait.problem.declared_problem), checked: a SpecError names the option."""
    from .gait.problem import (check_joint_bounds, check_problem_settings, check_stop_margin,
                               declared_problem)

    problem = declared_problem(system.gait, **{name: getattr(args, name)
                                               for name in PROBLEM_OPTIONS})
    try:
        check_problem_settings(problem, "")
    except ValueError as exc:
        name, _, message = str(exc).partition(": ")
        raise SpecError(system.path, PROBLEM_OPTIONS.get(name, name), message) from None
    for option, check in (("--joint-bound", lambda: check_joint_bounds(system, args.joint_bounds
                                                                       or ())),
                          ("--stop-margin", lambda: check_stop_margin(system, args.stop_margin))):
        try:
            check()
        except ValueError as exc:
            raise SpecError(system.path, option, str(exc)) from None
    return problem


def _gait_solve(args: argparse.Namespace) -> int:
    if args.verbose and args.json:
        raise SpecError(args.graph, "--verbose", "IPOPT writes its output to stdout, which "
                        "--json keeps for its one object; expected one of the two")
    import numpy as np

    from .gait.file import load_gait
    from .gait.job import GaitJob, solve_job
    from .gait.robust import ROBUST_ROUNDS
    from .gait.shooting import GaitConstraints, check_frame_clearances
    from .model.spec import load_graph

    system = load_graph(args.graph)
    if args.slope is not None:
        system = system.with_slope(args.slope)
    system = system.with_phases(_phases_from_args(system, args))
    warm = load_gait(args.warm_start) if args.warm_start else None
    _check_solve_outputs(args, system, warm)
    speed = system.gait.speed if args.speed is None else args.speed
    if args.speed is not None and system.gait.speed is None:
        raise SpecError(system.path, "gait.speed", "this graph has no speed constraint; "
                        "expected no --speed")
    least_durations, most_durations = _mode_durations(system, args.min_duration, args.max_duration)
    constraints = GaitConstraints(
        speed=speed,
        clearance=system.gait.clearance if args.clearance is None else args.clearance,
        friction=system.gait.friction if args.friction is None else args.friction,
        entry_force=args.entry_force, robust_perturb=args.robust or 0.0,
        robust_contraction=args.robust_contraction, robust_steps=args.robust_steps or 1,
        robust_within_effort=args.robust_within_effort, robust_redesign=args.robust_redesign,
        lift_acceleration=args.lift_acceleration, max_torque=args.max_torque,
        min_impact_speed=(GaitConstraints.min_impact_speed if args.impact_speed is None
                          else args.impact_speed),
        impulse_friction=args.impulse_friction,
        min_impulse=(system.gait.touchdown_impulse if args.touchdown_impulse is None
                     else args.touchdown_impulse),
        mode_min_durations=least_durations, mode_max_durations=most_durations,
        frame_clearances=_mode_triples(              # checked against the step's modes
            system, "--clearance-of", "MODE:FRAME=M", args.clearance_of,
            lambda triples: check_frame_clearances(system, triples)),
        motor_max_torques=_mode_triples(             # checked against the control phases
            system, "--max-torque-of", "PHASE:MOTOR=NM", args.max_torque_of,
            lambda triples: system.control_efforts(motor_max_torques=triples)),
        max_cot=args.max_cot, urdf_velocity=args.urdf_velocity, segments=args.segments,
        **_gait_problem(system, args))               # the graph's, the options in its place
    _check_solve_options(args, system)
    job = GaitJob(system, constraints, starts=args.starts, seed=args.seed, warm_start=warm,
                  jitter=args.jitter, period=args.period, max_iter=args.max_iter,
                  time_limit=args.time_limit, verbose=args.verbose,
                  robust_controller=args.robust_controller,
                  robust_rounds=ROBUST_ROUNDS if args.robust_rounds is None else args.robust_rounds,
                  robust_from_warm_start=args.robust_from_warm_start,
                  warm_state_only=args.warm_start_state_only, newton_method=args.newton,
                  flat_iterations=args.stop_when_flat,
                  command=" ".join(args.command_line))
    outcome = solve_job(job, _progress)
    fp = outcome.fixed_point
    written = outcome.write(args.output) if args.output else None
    summary = {"success": outcome.found,
               "residual": fp.residual if np.isfinite(fp.residual) else None, "message": fp.message,
               "cot": fp.cot if fp.result.ok else None, "seconds": fp.seconds,
               "time_limit_reached": outcome.stopped_on_time_limit}
    if outcome.violations:
        summary["violations"] = [{"constraint": v.constraint, "amount": v.amount}
                                 for v in outcome.violations]
    if fp.rounds:
        summary["robust_rounds"] = [r.to_json() for r in fp.rounds]
    if not outcome.found:
        summary["output"] = None if written is None else str(written)
        print(dumps_strict(summary) if args.json else _not_found_text(outcome, args, written))
        return 1
    from .gait.metrics import gait_metrics, mode_durations_text
    from .laws.nominal import bind_nominal
    metrics = gait_metrics(_pmap(bind_nominal(system, fp.x, fp.u)), fp.x, fp.u, args.period)
    summary["metrics"] = metrics.to_json()
    if written is not None:
        summary["output"] = str(written)
    if args.json:
        print(dumps_strict(summary))
    else:
        m = metrics
        limit = (f" ({fp.message}: a gait within the constraints, perhaps not the least COT)"
                 if outcome.stopped_on_time_limit else "")
        print(f"fixed point found in {fp.seconds:.1f} s{limit}: residual {fp.residual:.2e}, COT "
              f"{m.cot:.4f}, speed {m.speed:.3f} m/s, {mode_durations_text(system, fp.result)}, "
              f"step {m.step_length:.4f} m, Froude "
              f"{m.froude:.2f}, max |eig| {m.max_abs_eigenvalue:.3f}, friction "
              f"{m.max_friction_ratio:.3f}" + (f"; written to {written}" if written else ""))
        if args.period > 1:
            print(_period_line(m))
    return 0


def _not_found_text(outcome, args, written) -> str:
    """The line of a solve that wrote no gait to -o: why, and what was kept instead."""
    fp = outcome.fixed_point
    if outcome.violations:
        worst = outcome.violations[0]
        text = (f"no gait meets the constraints it would record: the solve's gait "
                f"(residual {fp.residual:.2e}) breaks {len(outcome.violations)}, the worst "
                f"{worst.constraint}, beyond by {worst.amount:.3g}")
    else:
        text = f"no fixed point found: best residual {fp.residual:.3e} ({fp.message})"
    if outcome.stopped_on_time_limit and "time limit" not in text:
        text += f" (the time limit of {args.time_limit:g} s per start was reached)"
    if written is not None:
        return (f"{text}; the periodic gait of "
                + ("the nominal solve" if fp.kept_round == 0 else f"robust round {fp.kept_round}")
                + f" (COT {outcome.kept.cot:.4f}), which does not meet --robust "
                f"{args.robust:g}, written to {written}")
    return f"{text}; {'nothing written' if args.output else 'no output requested'}"


def _check_solve_options(args, system) -> None:
    """The option combinations ``gait solve`` refuses (SpecError naming the option)."""
    from .gait.verify import newton_reason
    from .laws.nominal import laws_on_the_orbit

    newton = newton_reason(args.period, args.newton)   # why Newton's method solves it, if it does
    with_law = laws_on_the_orbit(system)
    if with_law and not newton and args.robust:
        raise SpecError(system.path, "--robust", f"the control law of mode '{with_law[0]}': "
                        "the NLP's robustness branches integrate piecewise-constant torques "
                        "only; expected no --robust")
    if with_law and not newton and args.segments != 1:
        raise SpecError(system.path, "--segments", f"the control law of mode '{with_law[0]}': "
                        "the NLP integrates a law's phase as one shooting segment; expected "
                        "--segments 1")
    if newton and args.robust:
        raise SpecError(system.path, "--robust", f"{newton}: the gait is solved by Newton's "
                        "method on the map, and the robustness check is the NLP's; expected no "
                        "--robust")
    unheld = _unheld_by_period(args) if newton else []
    if unheld:
        raise SpecError(system.path, unheld[0], f"{newton}: the gait is solved by Newton's "
                        "method on the map, which holds the periodicity and the speed only; "
                        f"expected no {unheld[0]}")
    declared = [name for name in PROBLEM_OPTIONS if newton
                and getattr(system.gait, name) not in (None, (), "cot")]
    if declared:                                   # the graph's gait problem, likewise
        raise SpecError(system.path, f"gait.{declared[0]}", f"{newton}: the gait is solved by "
                        "Newton's method on the map, which holds the periodicity and the speed "
                        "only, not the gait problem the graph declares; expected a graph "
                        f"without gait.{declared[0]}")
    if args.warm_start_state_only and not args.warm_start:
        raise SpecError(system.path, "--warm-start-state-only", "it takes the section state of "
                        "--warm-start's gait; expected --warm-start GAIT.json with it")
    if args.robust_from_warm_start and not (args.robust and args.warm_start):
        raise SpecError(system.path, "--robust-from-warm-start", "it hands the warm start to "
                        "--robust's rounds as it is; expected --robust P and --warm-start with it")
    if args.robust_redesign and not args.robust:
        raise SpecError(system.path, "--robust-redesign", "it redesigns the gain of --robust's "
                        "branches; expected --robust P with it")
    robust_only = [flag for flag, given in (
        ("--robust-contraction", args.robust_contraction is not None),
        ("--robust-steps", args.robust_steps is not None),
        ("--robust-within-effort", args.robust_within_effort),
        ("--robust-controller", args.robust_controller is not None),
        ("--robust-rounds", args.robust_rounds is not None)) if given]
    if robust_only and not args.robust:
        raise SpecError(system.path, robust_only[0], "it sets --robust's closed-loop check and "
                        "branches, which do not run without it; expected --robust P with it")


def _check_solve_outputs(args, system, warm) -> None:
    """``gait solve -o``: not the graph, its URDF, the warm start (and its graph and URDF)
    or the robustness controller's spec."""
    from .gait.file import gait_inputs, graph_inputs

    inputs = graph_inputs(system)
    if warm is not None:
        inputs |= gait_inputs(warm, "the warm start")
    if args.robust and args.robust_controller:
        inputs |= _spec_inputs(args.robust_controller, system.n_state, system.n_controls)
    check_outputs(inputs, files=[("-o", args.output)] if args.output else [])


def _spec_inputs(spec, n_state: int, n_controls: int) -> dict:
    """A controller spec loaded and checked against the sizes; its input files."""
    from .controllers import controller_inputs, load_controller

    controller, _ = load_controller(spec, n_state=n_state, n_controls=n_controls)
    return controller_inputs(spec, controller)


def _unheld_by_period(args) -> list[str]:
    """The NLP's options given on the command line, which Newton's method on the map
    (``--period p`` > 1, or ``--newton``) does not hold: they are refused rather than
    recorded unmet."""
    given = (("--clearance", args.clearance is not None), ("--clearance-of", args.clearance_of),
             ("--friction", args.friction is not None), ("--entry-force", args.entry_force),
             ("--lift-acceleration", args.lift_acceleration is not None),
             ("--impact-speed", args.impact_speed is not None),
             ("--touchdown-impulse", args.touchdown_impulse is not None),
             ("--impulse-friction", args.impulse_friction is not None),
             ("--min-duration", args.min_duration), ("--max-duration", args.max_duration),
             ("--max-torque", args.max_torque is not None),
             ("--max-torque-of", args.max_torque_of), ("--max-cot", args.max_cot is not None),
             ("--urdf-velocity", args.urdf_velocity), ("--segments", args.segments != 1),
             *((option, getattr(args, name) is not None and getattr(args, name) != [])
               for name, option in PROBLEM_OPTIONS.items()),
             ("--time-limit", args.time_limit is not None), ("--verbose", args.verbose),
             ("--stop-when-flat", args.stop_when_flat is not None))
    return [flag for flag, is_given in given if is_given]


def _period_line(metrics) -> str:
    return "  steps " + "; ".join(f"{k + 1}: stance {s['stance_time']:.4f} s, flight "
                                  f"{s['flight_time']:.4f} s, length {s['step_length']:.4f} m"
                                  for k, s in enumerate(metrics.steps))


def _pmap(system):
    from .map.poincare import PoincareMap
    return PoincareMap(system)


def _gait_guess(args: argparse.Namespace) -> int:
    from .gait.file import graph_inputs, save_gait
    from .gait.guess import completing_guess
    from .gait.metrics import gait_metrics, mode_durations_text
    from .model.spec import load_graph

    system = load_graph(args.graph)
    check_outputs(graph_inputs(system), files=[("-o", args.output)])
    posture = dict(args.posture or ())
    try:
        x, u, result = completing_guess(system, posture, args.step_duration,
                                        step_length=args.step_length, speed=args.speed)
    except SpecError:
        raise
    except ValueError as exc:                # no scaling completes a step: a failed computation
        print(f"{system.path}: no guess written: {exc}")
        return 1
    metrics = gait_metrics(_pmap(system), x, u)
    save_gait(args.output, system, x, u, metrics.file_block(), {
        "command": " ".join(args.command_line),
        "guess": {"posture": posture, "step_duration": args.step_duration,
                  "step_length": args.step_length, "speed": args.speed,
                  "periodic": False}})
    print(f"guess written to {args.output}: its step completes ({mode_durations_text(system, result)}, "
          f"step {result.step_length:.4f} m, speed {result.speed:.3f} m/s), not periodic "
          f"(||P(x, u) - x|| = {metrics.residual:.3g}); a start for gait solve --warm-start")
    return 0


def _gait_check(args: argparse.Namespace) -> int:
    import math

    from .gait.file import load_gait
    from .gait.joint_speeds import fastest_joints
    from .gait.metrics import (event_margins, gait_metrics, mode_durations_text,
                               real_eigenvalues_above_one, tdfc_verdict)
    from .gait.penetration import below_terrain
    from .simulation.trajectory import gait_trajectory

    gait = load_gait(args.gait)
    pmap = _pmap(gait.system)
    metrics = gait_metrics(pmap, gait.x, gait.u, gait.period)
    eig = metrics.eigenvalues
    out = metrics.file_block()
    out["real_eigenvalues_above_one"] = real_eigenvalues_above_one(eig)
    out["tdfc"] = tdfc_verdict(eig)
    out["margins"] = event_margins(pmap, gait.x, gait.u[:pmap.n_controls])
    trajectory = gait_trajectory(gait, gait.period)
    out["below_terrain"] = [vars(e) for e in below_terrain(trajectory)]
    speeds = fastest_joints(trajectory)
    out["joint_speeds"] = {s.joint: {"max": s.speed, "urdf_velocity": s.limit if
                                     math.isfinite(s.limit) else None,          # inf: none
                                     "time": s.time, "mode": s.mode, "step": s.step}
                           for s in speeds}
    ok = metrics.residual <= 1e-6
    if args.update and ok:
        from .gait.file import update_metrics
        update_metrics(gait, metrics.file_block(), " ".join(args.command_line))
        _progress(f"metrics of {gait.path} updated")
    if args.json:
        print(dumps_strict(out))
    else:
        print(f"{gait.path}: residual {out['residual']:.3e} "
              f"({'periodic' if ok else 'NOT periodic: above 1e-6'}"
              + (f", period {gait.period})" if gait.period > 1 else ")"))
        if gait.period > 1:
            print(_period_line(metrics))
        print(f"  COT {out['cot']:.4f}, speed {out['speed']:.4f} m/s, "
              f"{mode_durations_text(gait.system, pmap(gait.x, gait.u[:pmap.n_controls]))}")
        print(f"  step length {out['step_length']:.4f} m, Froude {out['froude']:.3f}")
        print(f"  friction |T|/N max {out['max_friction_ratio']:.3f}, at impact "
              f"{out['impulse_friction_ratio']:.3f}")
        margins = out["margins"]
        parts = [f"lift-off {f} {a:.1f} m/s^2" for f, a in margins["lift_off"].items()]
        parts += [f"touchdown {f} {t['speed']:.2f} m/s down, impulse {t['normal_impulse']:.1f} N s"
                  for f, t in margins["touchdown"].items()]
        parts += [f"stop {j} {t['speed']:.2f} into it, impulse {t['stop_impulse']:.3g}"
                  for j, t in margins.get("joint_stop", {}).items()]
        parts.append("least height above limit " + ", ".join(
            f"{f} {h:.4f} m" for f, h in margins["least_height"].items()))
        print("  margins: " + "; ".join(parts))
        robot = gait.system.robot
        units = {s.joint: "m/s" if robot.is_prismatic(s.joint) else "rad/s" for s in speeds}
        print("  joint speeds (largest |dq|): " + ", ".join(
            f"{s.joint} {s.speed:.2f} {units[s.joint]}" for s in speeds))
        for s in speeds:
            if s.beyond:
                print(f"  warning: {s.joint} reaches {s.speed:.2f} {units[s.joint]} at t = "
                      f"{s.time:.4f} s ({s.mode}, step {s.step}), beyond its URDF velocity "
                      f"limit {s.limit:g} {units[s.joint]}: the motors are ideal torque "
                      "sources, and nothing holds it")
        for e in out["below_terrain"]:
            depth = (f"{e['depth'] * 1e3:.3g} mm" if e["depth"] >= 1e-3
                     else f"{e['depth'] * 1e6:.3g} um")
            print(f"  warning: {e['frame']} {depth} below the terrain at t = {e['time']:.4f} s "
                  f"({e['mode']}, step {e['step']})")
        print("  eigenvalues " + ", ".join(f"{e.real:.4f}{e.imag:+.4f}j" for e in eig))
        print(f"  max |eigenvalue| {out['max_abs_eigenvalue']:.4f}; real eigenvalues > 1: "
              f"{out['real_eigenvalues_above_one']}; TDFC: "
              f"{'excluded' if out['tdfc']['excluded'] else 'not excluded'} ({out['tdfc']['reason']})")
    return 0 if ok else 1


def _run(args: argparse.Namespace) -> int:
    from .control.closed_loop import design_controller, run_closed_loop
    from .controllers import ParameterError, controller_inputs, load_controller
    from .gait.file import gait_inputs, load_gait, write_json_atomic
    from .model.section import section_offset

    gait = load_gait(args.gait)
    offsets = dict(args.offset or ())
    try:                                              # refused before any work
        offset = section_offset(gait.system, args.offset or ())
    except ValueError as exc:
        raise SpecError(args.gait, "--offset", str(exc)) from None
    controller, spec = load_controller(args.controller, n_state=len(gait.x),
                                       n_controls=len(gait.u))
    check_outputs(gait_inputs(gait) | controller_inputs(args.controller, controller),
                  files=[(option, path) for option, path in (("-o", args.output),
                                                             ("--html", args.html)) if path])
    try:
        design_controller(controller, gait)
    except ParameterError as exc:                     # a user class's own parameter check
        raise SpecError(args.controller, f"params.{exc.key}", exc.message) from None
    except ValueError as exc:                         # DesignError: the design is impossible
        print(f"{args.controller}: design failed: {capped(exc)}", file=sys.stderr)
        return 1
    _progress(f"running {args.steps} steps from {args.perturb:+.1%}"
              + "".join(f", {k} {v:+g}" for k, v in offsets.items())
              + f" with {type(controller).__name__}")
    result = run_closed_loop(gait, controller, args.perturb, args.steps, offset=offset,
                             record=bool(args.html))
    if result.start is not None and result.start.frames:
        _progress(f"x(0) {result.start.describe()}")
    data = result.to_json(str(args.gait), {"class": spec["class"], "params": spec.get("params", {}),
                                           "design": controller.describe()}, args.perturb,
                          offsets)
    if args.output:
        write_json_atomic(args.output, data)
    if args.html:
        from .viz.meshcat_player import write_run_html
        from .viz.playback import playback_from_records
        size = write_run_html(args.html, playback_from_records(args.gait, gait.system, result.records,
                                                               data["steps"][-1]["status"]))
        _progress(f"animation written to {args.html} ({size / 1e6:.2f} MB)")
    if args.json:
        print(dumps_strict({k: data[k] for k in ("status", "settled_at")} |
                           {"errors": [s["error"] for s in data["steps"]]}))
    else:
        errors = ", ".join(f"{s['error']:.3g}" for s in data["steps"])
        print(f"{data['status']}" + (f" at step {data['settled_at']}" if data["settled_at"] is not None
                                     else "") + f"; ||x(k) - x*|| = {errors}")
        last = data["steps"][-1]
        if last["status"] != "ok":
            print(f"  step {last['k']}: {last.get('message', last['status'])}")
    over = [s for s in data["steps"] if s.get("beyond_effort")]
    if over:
        worst = max(over, key=lambda s: abs(s["beyond_effort"]["torque"])
                    / s["beyond_effort"]["effort"])
        w = worst["beyond_effort"]
        _progress(f"warning: {len(over)} step(s) ask beyond the URDF effort limits, applied "
                  f"unsaturated (the simulator does not clip); the most: step {worst['k']}, "
                  f"{w['motor']} {w['torque']:.4g} against its {w['effort']:g}")
    return 1 if data["status"] in ("fell", "diverged") else 0


def _table3(args: argparse.Namespace) -> int:
    from .control.table3 import PAPER_TABLE3, table3, write_table3
    from .executor import make_executor
    from .gait.file import gait_inputs, load_gait

    gait = load_gait(args.gait)
    inputs = gait_inputs(gait)
    for spec in args.controller or ():
        inputs |= _spec_inputs(spec, len(gait.x), len(gait.u))
    if args.output:
        check_outputs(inputs, files=[("-o", args.output),
                                     ("-o", Path(args.output).with_suffix(".md"))])
    with make_executor(args.scheduler, args.workers) as executor:
        _progress(f"table3 on {executor!r}")
        rows, spread = table3(args.gait, steps=args.steps, progress=_progress, executor=executor,
                              controllers=args.controller or ())
    if args.output:
        write_table3(args.output, rows, spread)
    if args.json:
        print(dumps_strict({"rows": rows, "spread": spread}))
    else:
        from .control.table3 import markdown_table3
        print(markdown_table3(rows, spread, PAPER_TABLE3))
    return 0


SLOPE = float_in(-90.0, 90.0, low_open=True, high_open=True,
                 expected="a slope in signed degrees in (-90, 90)")
PERTURBATION = float_in(0.0, 1.0, low_open=True, high_open=True,
                        expected="a relative perturbation in (0, 1)")
RUN_PERTURBATION = float_in(-1.0, 1.0, expected="a relative perturbation in [-1, 1] "
                            "(x* (1 + p): -1 is the zero state)")


class Parser(argparse.ArgumentParser):
    """argparse with its error as one line naming the option (exit 2); usage with --help."""

    def error(self, message):
        self.exit(2, f"{self.prog}: {capped(message)} (--help for the usage)\n")


def _add_debug(parser: argparse.ArgumentParser) -> None:
    """``--debug`` before or after any verb (a subcommand's default leaves the global one)."""
    for action in parser._actions:                 # argparse has no public walk of its verbs
        if isinstance(action, argparse._SubParsersAction):
            for sub in action.choices.values():
                sub.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                                 help="on an error, also print its traceback")
                _add_debug(sub)


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(prog="hybridkit", description=__doc__.splitlines()[0])
    parser.add_argument("--debug", action="store_true",
                        help="on an error, also print its traceback")
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("validate", help="load and check a robot and its mode graph")
    p.add_argument("graph", help="mode graph YAML file")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_validate)

    gait = sub.add_parser("gait", help="solve or check gaits (fixed points of the Poincare map)")
    gsub = gait.add_subparsers(dest="gait_command", required=True)
    p = gsub.add_parser("solve", help="minimum-COT fixed point with IPOPT")
    p.add_argument("graph", help="mode graph YAML file")
    p.add_argument("--speed", type=finite_float, help="speed at the section, m/s (graph default)")
    p.add_argument("--slope", type=SLOPE, help="terrain slope, signed degrees (graph default)")
    p.add_argument("--clearance", type=non_negative_float, help="foot clearance margin, m (graph default)")
    p.add_argument("--clearance-of", type=name_value, action="append", metavar="MODE:FRAME=M",
                   help="one frame's clearance margin in one mode (e.g. stance:foot_2=0.2, the "
                   "swing foot in stance only); repeatable")
    p.add_argument("--friction", type=positive_float, help="bound on |T|/N at the stance foot")
    p.add_argument("--entry-force", type=non_negative_float, default=0.0, metavar="W",
                   help="least normal force at touchdown, in body weights (default 0)")
    p.add_argument("--lift-acceleration", type=finite_float, metavar="A", help="the foot that has "
                   "just left the ground starts accelerating away from it at least at A m/s^2")
    p.add_argument("--impact-speed", type=non_negative_float, metavar="V", help="the landing foot arrives "
                   "moving down at least at V m/s (default 0.05): a grazing touchdown makes "
                   "the map's touchdown time, and so the map, very sensitive")
    p.add_argument("--touchdown-impulse", type=positive_float, metavar="J", help="the landing "
                   "foot's normal impulse is at least J N s (graph default, else 1): the first touchdown "
                   "under a large correction can otherwise ask the ground to pull")
    p.add_argument("--impulse-friction", type=positive_float, metavar="MU", help="bound on |T|/N of "
                   "the touchdown impulse (small: the foot lands at the ground's speed)")
    p.add_argument("--min-duration", type=mode_seconds, action="append", metavar="MODE=S",
                   help="the gait's MODE phase lasts at least S seconds (repeatable; e.g. "
                   "stance=0.056, the paper's stance time)")
    p.add_argument("--max-duration", type=mode_seconds, action="append", metavar="MODE=S",
                   help="the gait's MODE phase lasts at most S seconds (repeatable; e.g. "
                   "flight=0.104, the paper's flight time)")
    p.add_argument("--urdf-velocity", action="store_true",
                   help="hold every joint within its URDF velocity limit (the motors are ideal "
                   "torque sources and hold none otherwise; gait check reports the speeds)")
    p.add_argument("--max-torque", type=positive_float, metavar="NM",
                   help="tighter bound on every motor torque (N m; default: URDF efforts)")
    p.add_argument("--max-torque-of", type=name_torque, action="append", metavar="PHASE:MOTOR=NM",
                   help="one motor's bound in one control phase instead of --max-torque (at "
                   "most its URDF effort; e.g. flight:knee_1_motor=300); repeatable")
    p.add_argument("--max-cot", type=positive_float, metavar="C", help="the gait's cost of "
                   "transport is at most C (a constraint: continuation in COT, lowering C rung "
                   "by rung with --warm-start, keeps what the other constraints hold)")
    p.add_argument("--joint-bound", dest="joint_bounds", type=mode_joint_range, action="append",
                   metavar="MODE:JOINT=LO,HI", help="hold a joint within [LO, HI] (rad or m) at "
                   "every path sample of MODE and at its end (e.g. stance:knee_1=-1.2,-0.05); "
                   "repeatable; replaces the graph's gait.joint_bounds entry of MODE and JOINT")
    p.add_argument("--stop-margin", type=positive_float, metavar="M", help="keep every joint "
                   "at least M (rad or m) inside its URDF stops in every mode (graph default; "
                   "else each stop is held 1e-3 inside once a sample nears it)")
    for what, unit in (("length", "m"), ("duration", "s")):
        for side in ("min", "max"):
            p.add_argument(f"--{side}-step-{what}", type=positive_float, metavar=unit.upper(),
                           help=f"the step's {what} is at {'least' if side == 'min' else 'most'} "
                           f"this, {unit} (" + ("anchor to anchor along the terrain" if what ==
                                                "length" else "the phases' durations summed")
                           + "; graph default)")
    p.add_argument("--objective", choices=("cot", "torque", "weighted"), help="what the solve "
                   "minimises: cot, the cost of transport (default); torque, the integrated "
                   "squared torque per distance; weighted, their sum under --objective-weights "
                   "(graph default)")
    p.add_argument("--objective-weights", type=objective_weights, metavar="COT_W,TORQUE_W",
                   help="with --objective weighted: COT_W * COT + TORQUE_W * integrated squared "
                   "torque per distance (N^2 m s)")
    p.add_argument("--regularise", type=positive_float, metavar="W", help="add W ||u||^2 / n_u "
                   "(u in N m) to the objective (graph default; none)")
    p.add_argument("--segments", type=positive_int, default=1, metavar="S",
                   help="shooting segments per phase, each with its own start state (default "
                   "1; more for an unstable phase, e.g. a walker's stance)")
    p.add_argument("--starts", type=positive_int, default=8, help="random starts (default 8)")
    p.add_argument("--seed", type=non_negative_int, default=0, help="random seed of the starts")
    p.add_argument("--warm-start", metavar="GAIT.json", help="start from this gait instead")
    p.add_argument("--warm-start-state-only", action="store_true", help="with --warm-start: "
                   "its section state, with zero controls (a graph whose control law makes "
                   "the torques, its controls offsets to it, from another graph's gait)")
    p.add_argument("--period", type=positive_int, default=1, metavar="P", help="steps of the map whose "
                   "fixed point is sought (default 1; 2: a period-two gait, by Newton's method "
                   "from a start that has followed the map)")
    p.add_argument("--newton", action="store_true", help="find the gait by Newton's method on "
                   "the map (the periodicity and the speed only; a control law's own orbit) "
                   "rather than by the NLP")
    p.add_argument("--max-iter", type=positive_int, default=400, metavar="N",
                   help="IPOPT iterations per stage and refinement (default 400)")
    p.add_argument("--time-limit", type=positive_float, metavar="S",
                   help="wall-clock seconds of IPOPT per start (default: no limit)")
    p.add_argument("--stop-when-flat", type=positive_int, metavar="N", help="end an IPOPT "
                   "stage once N iterates in a row, each within 1e-4 of feasibility, have not "
                   "lowered its best feasible objective by 1e-7 (relative), returning that "
                   "point (default: IPOPT's own convergence test only; e.g. 15 for a re-solve "
                   "from a gait that is already optimal)")
    p.add_argument("--verbose", action="store_true", help="show IPOPT's own output (stdout)")
    p.add_argument("--jitter", type=non_negative_float, default=0.0, metavar="S", help="with --warm-start: "
                   "--starts - 1 more starts around it, entries scaled by 1 + S N(0, 1)")
    for mode in ("stance", "flight"):
        p.add_argument(f"--{mode}-intervals", type=positive_int, help=f"torque intervals in {mode}")
        p.add_argument(f"--{mode}-dt", type=positive_float, help=f"interval duration in {mode}, s")
    p.add_argument("--robust", type=PERTURBATION, metavar="P", help="the first closed-loop step "
                   "from x* (1 +- P) under the robustness controller must be feasible (extra "
                   "shooting branches, gain redesigned per round); keep only gaits that the "
                   "controller brings back from there")
    p.add_argument("--robust-contraction", type=positive_float, metavar="C", help="with --robust: "
                   "the first closed-loop step must also shrink the error, ||x(1) - x*|| <= "
                   "C ||x(0) - x*||")
    p.add_argument("--robust-steps", type=positive_int, metavar="S",
                   help="with --robust: closed-loop steps per branch (default 1; the "
                   "contraction is then asked after S steps)")
    p.add_argument("--robust-within-effort", action="store_true",
                   help="with --robust: the controller's torques in the closed-loop branches "
                   "must stay within the motors' efforts (URDF, or --max-torque and --max-torque-of)")
    p.add_argument("--robust-redesign", action="store_true",
                   help="with --robust: the branches' gain is the controller's, redesigned at "
                   "every iterate (its derivative by forward differences, n + m + 1 designs per "
                   "iterate), not frozen per round; one robust solve, no rounds")
    p.add_argument("--robust-from-warm-start", action="store_true",
                   help="with --robust and --warm-start: a warm start that is a gait within "
                   "the constraints goes to the robust rounds as it is, without first "
                   "re-solving it for minimum COT (continuation in --robust, "
                   "--robust-contraction: keep the robustness the warm start has)")
    p.add_argument("--robust-controller", metavar="SPEC.yaml", help="controller of --robust "
                   "(default controllers/pole_placement.yaml)")
    p.add_argument("--robust-rounds", type=non_negative_int, metavar="N",
                   help="with --robust: re-solves with the closed-loop branches per start "
                   "(default 4); 0: no branches, keep the lowest-COT start the controller "
                   "brings back (selection among starts)")
    p.add_argument("-o", "--output", help="gait file to write (atomically; only on success)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_gait_solve)
    p = gsub.add_parser("guess", help="a start for --warm-start from a posture, a step length "
                        "and a step duration (hybridkit.gait.guess)")
    p.add_argument("graph", help="mode graph YAML file")
    p.add_argument("--posture", type=name_value, action="append", metavar="JOINT=ANGLE",
                   help="a section joint's angle at the section (rad or m; repeatable; the "
                   "others at rest, those free placing the feet)")
    p.add_argument("--step-duration", type=positive_float, required=True, metavar="S",
                   help="the step's duration, s")
    p.add_argument("--step-length", type=positive_float, metavar="M", help="the feet's distance "
                   "at the section, m (a graph whose step leaves a foot on the ground)")
    p.add_argument("--speed", type=finite_float, help="section speed, m/s (graph default)")
    p.add_argument("-o", "--output", required=True, help="gait file to write (atomically)")
    p.set_defaults(func=_gait_guess)
    p = gsub.add_parser("check", help="re-simulate a gait: residual, COT, eigenvalues, TDFC")
    p.add_argument("gait", help="gait file (JSON)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--update", action="store_true", help="rewrite the file's metrics with "
                   "these (x, u and the solve's provenance kept; the command is recorded); "
                   "only for a periodic gait")
    p.set_defaults(func=_gait_check)

    p = sub.add_parser("run", help="closed-loop run on the full nonlinear hybrid model")
    p.add_argument("gait", help="gait file (JSON)")
    p.add_argument("--controller", required=True, help="controller spec (YAML)")
    p.add_argument("--perturb", type=RUN_PERTURBATION, default=0.05,
                   help="x(0) = x* (1 + p), p in [-1, 1] (default 0.05)")
    p.add_argument("--offset", type=name_value, action="append", metavar="NAME=VALUE",
                   help="plus an absolute offset of x(0) in a section coordinate (rad, rad/s, m "
                   "or m/s; e.g. dhip_1=0.5 or knee_1=-0.01); repeatable")
    p.add_argument("--steps", type=positive_int, default=15, help="steps to run (default 15)")
    p.add_argument("-o", "--output", help="run file to write")
    p.add_argument("--html", metavar="OUT.html", help="also write a self-contained HTML animation")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_run)

    add_play_parser(sub)

    p = sub.add_parser("table3", help="the paper's Table 3 sweep")
    p.add_argument("gait", help="gait file (JSON)")
    p.add_argument("-o", "--output", help="CSV file (a Markdown table is written beside it)")
    p.add_argument("--steps", type=positive_int, default=50, help="steps per run (default 50)")
    p.add_argument("--workers", type=positive_int, default=None, help="processes (default: all cores)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="Dask scheduler (tcp://host:port) "
                   "instead of local processes; an unreachable one exits 1")
    p.add_argument("--controller", action="append", metavar="SPEC.yaml", help="extra "
                   "controller (e.g. a user's module:Class), one column per perturbation")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_table3)

    from .control.basin_cli import register as register_basin
    register_basin(sub)

    from .figures.cli import add_plot_parser
    add_plot_parser(sub)

    from .reproduce.cli import add_reproduce_parser
    add_reproduce_parser(sub)
    _add_debug(parser)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run one verb; the exit status of DESIGN.md section 4 (tracebacks only with --debug)."""
    argv = sys.argv[1:] if argv is None else list(argv)
    args = build_parser().parse_args(argv)
    args.command_line = ["hybridkit", *argv]
    with sigterm_as_exit():
        try:
            return args.func(args)
        except Exception as exc:  # noqa: BLE001 - every error ends as one line and a status
            if args.debug:
                traceback.print_exception(exc)
            line, status = _error_line(exc)
            print(line, file=sys.stderr)
            return status


def _error_line(exc: Exception) -> tuple[str, int]:
    """The one-line message and exit status of an error: 2 bad input, 1 a failure."""
    from .controllers import DesignError, ParameterError

    if isinstance(exc, SpecError):
        return str(exc) or type(exc).__name__, 2
    if isinstance(exc, ParameterError):
        return f"hybridkit: controller parameter {capped(exc)}", 2
    if isinstance(exc, (HybridkitError, DesignError)):
        return f"hybridkit: {capped(exc)}", 1
    return (f"hybridkit: unexpected error: {type(exc).__name__}: {capped(exc)} (--debug shows "
            "the traceback)", 1)


if __name__ == "__main__":
    sys.exit(main())
