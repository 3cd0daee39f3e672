"""Load a YAML mode graph (format ``hybridkit.graph/1``) into a :class:`HybridSystem`.

Every key is checked: unknown keys, unknown names (modes, frames, joints, springs, motors),
wrong types or signs raise :class:`SpecError` with ``file:line: key.path: message``. Faults
in the URDF the graph names are reported with the graph's path first. See ``gaits/running.yaml``
for a commented example and README.md for the schema.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import UrdfError, quoted
from ..events.base import Guard, Reset
from ..events.registry import GUARD_KINDS, RESET_KINDS
from ..laws.registry import LAW_KINDS
from .graph import ControlPhase, GaitDefaults, HybridSystem, Mode, Section, Transition
from .robot import NO_STOP, Robot
from .terrain import Terrain
from .yaml_source import YamlSource

__all__ = ["GRAPH_FORMAT", "GraphReader", "load_graph"]

GRAPH_FORMAT = "hybridkit.graph/1"
_TOP_KEYS = {"format", "name", "robot", "gravity", "terrain", "section", "controls", "modes",
             "gait"}
_PROBLEM_KEYS = ("stop_margin", "min_step_length", "max_step_length", "min_step_duration",
                 "max_step_duration", "joint_bounds", "objective", "objective_weights",
                 "regularise")
"""The ``gait:`` keys of a declared gait problem (issue 29)."""
_MODE_KEYS = {"contact", "springs", "max_duration", "min_height", "transitions", "locked",
              "law"}


def load_graph(path: str | Path) -> HybridSystem:
    """Read and validate a mode graph; the URDF is found relative to the graph file."""
    src = YamlSource.load(path, ("mode graph", GRAPH_FORMAT))
    return GraphReader(src).read()


class GraphReader:
    """Reads a mode graph document; its typed getters (``mapping``, ``number``, ``integer``,
    ``string``, ``name``, ``frame``, ``sequence``) and ``src.error(path, message)`` raise
    :class:`~hybridkit.errors.SpecError` naming the file, line and key path. Event kinds
    (:mod:`hybridkit.events`) read their keys with them; ``robot`` is the loaded robot.
    """

    def __init__(self, src: YamlSource):
        self.src = src
        self.robot: Robot | None = None

    # -- small typed getters ----------------------------------------------------------
    def mapping(self, value: Any, path: tuple, allowed: set[str], required: set[str] = set()):
        if not isinstance(value, dict):
            raise self.src.error(path, f"expected a mapping, got {_kind(value)}")
        for key in value:
            if key not in allowed:
                raise self.src.error(path + (key,), f"unknown key; expected one of: "
                                     f"{', '.join(sorted(allowed))}")
        for key in sorted(required):
            if key not in value:
                raise self.src.error(path, f"missing key '{key}'")
        return value

    def number(self, value: Any, path: tuple, *, minimum: float | None = None,
               positive: bool = False) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not _finite(value):
            raise self.src.error(path, f"expected a finite number, got {_kind(value)}")
        if positive and value <= 0:
            raise self.src.error(path, f"expected a positive number, got {value:g}")
        if minimum is not None and value < minimum:
            raise self.src.error(path, f"expected a number >= {minimum:g}, got {value:g}")
        return float(value)

    def integer(self, value: Any, path: tuple, *, minimum: int) -> int:
        if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
            raise self.src.error(path, f"expected an integer >= {minimum}, got {value!r}")
        return value

    def string(self, value: Any, path: tuple) -> str:
        if not isinstance(value, str):
            raise self.src.error(path, f"expected a string, got {_kind(value)}")
        return value

    def name(self, value: Any, path: tuple, known: list[str] | tuple[str, ...], what: str) -> str:
        value = self.string(value, path)
        if value not in known:
            raise self.src.error(path, f"unknown {what} '{value}'; known {what}s: {', '.join(known)}")
        return value

    def sequence(self, value: Any, path: tuple) -> list:
        if not isinstance(value, list):
            raise self.src.error(path, f"expected a list, got {_kind(value)}")
        return value

    # -- the document -----------------------------------------------------------------
    def read(self) -> HybridSystem:
        data = self.src.data                         # the format first: another file's keys
        if isinstance(data, dict) and data.get("format", GRAPH_FORMAT) != GRAPH_FORMAT:
            raise self.src.error(("format",), f"expected '{GRAPH_FORMAT}', got "
                                 f"{quoted(data['format'])}")
        doc = self.mapping(data, (), _TOP_KEYS, {"format", "robot", "section", "controls", "modes"})
        self.robot = self.read_robot(doc["robot"])
        gravity = self.number(doc.get("gravity", 9.81), ("gravity",), positive=True)
        terrain = self.read_terrain(doc.get("terrain", {}))
        modes_doc = doc["modes"]
        if not isinstance(modes_doc, dict) or not modes_doc:
            raise self.src.error(("modes",), f"expected a mapping of mode names to modes, got "
                                 f"{'an empty mapping' if modes_doc == {} else _kind(modes_doc)}")
        mode_names = list(modes_doc)
        modes = {name: self.read_mode(name, body, mode_names) for name, body in modes_doc.items()}
        section = self.read_section(doc["section"], mode_names, modes)
        motors, phases = self.read_controls(doc["controls"], mode_names)
        for name, body in modes_doc.items():
            if isinstance(body, dict) and "law" in body:
                modes[name] = replace(modes[name], law=self.read_law(
                    body["law"], ("modes", name, "law"), motors))
        gait = self.read_gait(doc.get("gait", {}))
        system = HybridSystem(path=Path(self.src.file), robot=self.robot, terrain=terrain,
                              modes=modes, section=section, motors=motors, phases=phases,
                              gravity=gravity, gait=gait,
                              name=self.string(doc.get("name", Path(self.src.file).stem), ("name",)))
        self.check_cycle(system)
        self.check_problem(system)
        return system

    def read_gait(self, value: Any) -> GaitDefaults:
        """Defaults of ``hybridkit gait solve``: speed (m/s or null), clearance (m), friction,
        touchdown impulse (N s), and the declared gait problem (:meth:`read_problem`)."""
        path = ("gait",)
        doc = self.mapping(value, path, {"speed", "clearance", "friction", "touchdown_impulse"}
                           | set(_PROBLEM_KEYS))
        speed = doc.get("speed")
        friction = doc.get("friction")
        return GaitDefaults(
            **self.read_problem(doc, path),
            speed=None if speed is None else self.number(speed, path + ("speed",)),
            clearance=self.number(doc.get("clearance", 0.02), path + ("clearance",), minimum=0.0),
            friction=None if friction is None else self.number(friction, path + ("friction",),
                                                               positive=True),
            touchdown_impulse=self.number(doc.get("touchdown_impulse", 1.0),
                                          path + ("touchdown_impulse",), positive=True))

    def read_problem(self, doc: dict, path: tuple) -> dict:
        """The gait problem a ``gait:`` block declares, as GaitDefaults fields:
        ``joint_bounds: {MODE: {JOINT: [LO, HI]}}`` (rad or m), ``stop_margin`` (rad or m),
        ``min_step_length``, ``max_step_length`` (m), ``min_step_duration``,
        ``max_step_duration`` (s), ``objective`` (cot, torque or weighted),
        ``objective_weights: [COT_W, TORQUE_W]``, ``regularise`` (W). The modes and joints
        are checked against the step once the graph is read (:meth:`check_problem`)."""
        out = {}
        for key in _PROBLEM_KEYS[:5] + ("regularise",):
            if doc.get(key) is not None:
                out[key] = self.number(doc[key], path + (key,), positive=True)
        if "objective" in doc:
            out["objective"] = self.string(doc["objective"], path + ("objective",))
        if doc.get("objective_weights") is not None:
            weights = self.sequence(doc["objective_weights"], path + ("objective_weights",))
            if len(weights) != 2:
                raise self.src.error(path + ("objective_weights",), f"expected two weights "
                                     f"[COT_W, TORQUE_W], got {len(weights)}")
            out["objective_weights"] = tuple(
                self.number(w, path + ("objective_weights", i), minimum=0.0)
                for i, w in enumerate(weights))
        bounds = doc.get("joint_bounds", {})
        if not isinstance(bounds, dict):
            raise self.src.error(path + ("joint_bounds",), f"expected a mapping of mode: "
                                 f"{{joint: [LO, HI]}}, got {_kind(bounds)}")
        quads = []
        for mode, joints in bounds.items():
            mpath = path + ("joint_bounds", mode)
            if not isinstance(joints, dict):
                raise self.src.error(mpath, f"expected a mapping of joint: [LO, HI] (rad or "
                                     f"m), got {_kind(joints)}")
            for joint, pair in joints.items():
                jpath = mpath + (joint,)
                self.joint(joint, jpath)
                pair = self.sequence(pair, jpath)
                if len(pair) != 2:
                    raise self.src.error(jpath, f"expected [LO, HI], two numbers, got "
                                         f"{len(pair)}")
                lo, hi = (self.number(v, jpath + (i,)) for i, v in enumerate(pair))
                quads.append((str(mode), joint, lo, hi))
        if quads:
            out["joint_bounds"] = tuple(quads)
        from ..gait.problem import check_problem_settings      # lazily: gait builds on model
        try:
            check_problem_settings(out, "")
        except ValueError as exc:
            key, _, message = str(exc).partition(": ")
            raise self.src.error(path + (key,), message) from None
        return out

    def check_problem(self, system: HybridSystem) -> None:
        """The declared joint bounds against the step's modes and the joints' URDF stops, the
        stop margin against the stops (:func:`~hybridkit.gait.problem.check_joint_bounds`,
        :func:`~hybridkit.gait.problem.check_stop_margin`)."""
        from ..gait.problem import check_joint_bounds, check_stop_margin

        for quad in system.gait.joint_bounds:
            try:
                check_joint_bounds(system, (quad,))
            except ValueError as exc:
                raise self.src.error(("gait", "joint_bounds", quad[0]) + (
                    (quad[1],) if quad[0] in system.step_cycle() else ()), str(exc)) from None
        try:
            check_stop_margin(system, system.gait.stop_margin)
        except ValueError as exc:
            raise self.src.error(("gait", "stop_margin"), str(exc)) from None

    def read_robot(self, value: Any) -> Robot:
        rel = self.string(value, ("robot",))
        urdf = (Path(self.src.file).parent / rel)
        try:
            return Robot.from_urdf(urdf)
        except UrdfError as exc:
            raise self.src.error(("robot",), f"{exc}") from None

    def read_terrain(self, value: Any) -> Terrain:
        doc = self.mapping(value, ("terrain",), {"slope_deg"})
        slope = self.number(doc.get("slope_deg", 0.0), ("terrain", "slope_deg"))
        if abs(slope) >= 45:
            raise self.src.error(("terrain", "slope_deg"), f"expected |slope| < 45 degrees, got {slope:g}")
        return Terrain(slope)

    def frame(self, value: Any, path: tuple) -> str:
        return self.name(value, path, self.robot.frame_names, "frame")

    def joint(self, value: Any, path: tuple) -> str:
        """The name of a joint that owns a coordinate."""
        return self.name(value, path, self.robot.joint_names, "joint")

    def joint_stop(self, joint: str, value: Any, path: tuple) -> tuple[float, int]:
        """A joint position given as a number (rad or m; side 0) or as ``upper`` / ``lower``,
        the joint's URDF limit (side +1 / -1: a stop the joint rests against)."""
        model = self.robot.model
        index = self.robot.coordinate(joint)
        if value in ("upper", "lower"):
            side = 1 if value == "upper" else -1
            limit = float((model.upperPositionLimit if side > 0
                           else model.lowerPositionLimit)[index])
            if not np.isfinite(limit) or abs(limit) >= NO_STOP:
                raise self.src.error(path, f"joint '{joint}' has no finite {value} limit in "
                                     f"the URDF (<limit {value}=...>); expected one, or a number")
            return limit, side
        if isinstance(value, str):
            raise self.src.error(path, f"expected a number, 'upper' or 'lower' (the URDF "
                                 f"limit), got {value!r}")
        return self.number(value, path), 0

    def held_at(self, joint: str, value: Any, path: tuple) -> tuple[float, int]:
        """:meth:`joint_stop` of a joint held there (a lock, a section's fixed joint): a
        number must lie within the joint's URDF stops (a joint cannot be held beyond them)."""
        position, side = self.joint_stop(joint, value, path)
        stops = {s: limit for j, _, s, limit in self.robot.joint_stops() if j == joint}
        lower, upper = stops.get(-1, -np.inf), stops.get(1, np.inf)
        if not lower <= position <= upper:
            unit = "m" if self.robot.is_prismatic(joint) else "rad"
            raise self.src.error(path, f"expected a position within the URDF stops of joint "
                                 f"'{joint}', [{lower:g}, {upper:g}] {unit} (a joint cannot be "
                                 f"held beyond them), got {position:g} {unit}")
        return position, side

    def heights(self, value: Any, path: tuple) -> tuple[tuple[str, float], ...]:
        """A mapping frame -> height above terrain in m."""
        if not isinstance(value, dict):
            raise self.src.error(path, f"expected a mapping of frame: height (m), got {_kind(value)}")
        return tuple((self.frame(f, path + (f,)), self.number(h, path + (f,)))
                     for f, h in value.items())

    def read_mode(self, name: str, value: Any, mode_names: list[str]) -> Mode:
        path = ("modes", name)
        doc = self.mapping(value, path, _MODE_KEYS, {"transitions"})
        contact = doc.get("contact")
        if contact is not None:
            contact = self.frame(contact, path + ("contact",))
        stiffness = np.array([s.stiffness for s in self.robot.springs])
        springs = doc.get("springs", {})
        if not isinstance(springs, dict):
            raise self.src.error(path + ("springs",), f"expected a mapping of spring: stiffness "
                                 f"(N m/rad), got {_kind(springs)}")
        names = [s.name for s in self.robot.springs]
        for spring, k in springs.items():
            self.name(spring, path + ("springs", spring), names, "spring")
            stiffness[names.index(spring)] = self.number(k, path + ("springs", spring), minimum=0.0)
        max_duration = self.number(doc.get("max_duration", 10.0), path + ("max_duration",),
                                   positive=True)
        min_height = self.heights(doc.get("min_height", {}), path + ("min_height",))
        locked = self.read_locked(doc.get("locked", {}), path + ("locked",))
        transitions = tuple(
            self.read_transition(t, path + ("transitions", i), mode_names, contact, locked)
            for i, t in enumerate(self.sequence(doc["transitions"], path + ("transitions",))))
        if not transitions:
            raise self.src.error(path + ("transitions",), "expected at least one outgoing transition")
        return Mode(name, contact, stiffness, max_duration, min_height, transitions, locked)

    def read_locked(self, value: Any, path: tuple):
        """``locked: {joint: upper | lower | value}``: joints held rigid in the mode."""
        if not isinstance(value, dict):
            raise self.src.error(path, f"expected a mapping of joint: upper, lower or a value "
                                 f"(rad or m), got {_kind(value)}")
        locked = []
        for joint, stop in value.items():
            joint = self.joint(joint, path + (joint,))
            locked.append((joint, *self.held_at(joint, stop, path + (joint,))))
        if locked and len(locked) == self.robot.nv:
            raise self.src.error(path, "expected at least one joint left free")
        return tuple(locked)

    def read_transition(self, value: Any, path: tuple, mode_names: list[str],
                        contact: str | None, locked: tuple = ()) -> Transition:
        doc = self.mapping(value, path, {"guard", "resets", "target", "require_height"},
                           {"guard", "target"})
        guard = self.read_guard(doc["guard"], path + ("guard",), contact)
        resets = tuple(self.read_reset(r, path + ("resets", i)).leaving(contact, locked)
                       for i, r in enumerate(self.sequence(doc.get("resets", []), path + ("resets",))))
        target = self.name(doc["target"], path + ("target",), mode_names, "mode")
        require = self.heights(doc.get("require_height", {}), path + ("require_height",))
        return Transition(guard, resets, target, require)

    def read_guard(self, value: Any, path: tuple, contact: str | None) -> Guard:
        """A guard of a registered kind (:mod:`hybridkit.events.registry`), read by its class."""
        cls = self.event_kind(value, path, GUARD_KINDS, "guard type")
        return cls.from_spec(self, value, path, contact)

    def read_reset(self, value: Any, path: tuple) -> Reset:
        """A reset of a registered kind, read by its class."""
        cls = self.event_kind(value, path, RESET_KINDS, "reset type")
        return cls.from_spec(self, value, path)

    def read_law(self, value: Any, path: tuple, motors: tuple[str, ...]):
        """A mode's control law of a registered kind (:mod:`hybridkit.laws.registry`), read
        by its class."""
        cls = self.event_kind(value, path, LAW_KINDS, "control law type")
        coordinates = np.array([self.robot.motor(m).coefficients for m in motors]).reshape(
            len(motors), self.robot.nv)
        return cls.from_spec(self, value, path, motors, coordinates)

    def event_kind(self, value: Any, path: tuple, kinds: dict, what: str) -> type:
        """The class of an event mapping's ``type``, its other keys checked against the
        class's ``keys``."""
        doc = self.mapping(value, path, set(value) if isinstance(value, dict) else set(),
                           {"type"})
        cls = kinds[self.name(doc["type"], path + ("type",), sorted(kinds), what)]
        self.mapping(doc, path, {"type"} | set(cls.keys))
        return cls

    def read_section(self, value: Any, mode_names: list[str], modes: dict[str, Mode]) -> Section:
        path = ("section",)
        doc = self.mapping(value, path, {"mode", "coordinates", "anchor", "fixed"},
                           {"mode", "coordinates", "anchor"})
        mode = self.name(doc["mode"], path + ("mode",), mode_names, "mode")
        coords = tuple(self.name(j, path + ("coordinates", i), self.robot.joint_names, "joint")
                       for i, j in enumerate(self.sequence(doc["coordinates"], path + ("coordinates",))))
        if len(set(coords)) != len(coords) or not coords:
            raise self.src.error(path + ("coordinates",), "expected distinct joint names")
        anchor = self.frame(doc["anchor"], path + ("anchor",))
        if modes[mode].contact != anchor:
            raise self.src.error(path + ("anchor",), f"expected the contact frame of mode '{mode}' "
                                 f"({modes[mode].contact}), got '{anchor}'")
        fixed_doc = doc.get("fixed", {})
        if not isinstance(fixed_doc, dict):
            raise self.src.error(path + ("fixed",), f"expected a mapping of joint: value (rad "
                                 f"or m), got {_kind(fixed_doc)}")
        fixed = []
        for joint, value in fixed_doc.items():
            joint = self.joint(joint, path + ("fixed", joint))
            if joint in coords:
                raise self.src.error(path + ("fixed", joint), f"joint '{joint}' is a section "
                                     f"coordinate; expected a joint outside 'coordinates'")
            fixed.append((joint, self.held_at(joint, value, path + ("fixed", joint))[0]))
        held = set(coords) | {j for j, _ in fixed}
        for spring in self.robot.springs:            # a spring on the base would pull the world
            for j, joint in enumerate(self.robot.joint_names):
                if spring.coefficients[self.robot.coordinate(joint)] != 0 and joint not in held:
                    raise self.src.error(path + ("coordinates",), f"spring '{spring.name}' acts "
                                         f"on joint '{joint}', which is not a section "
                                         f"coordinate; expected springs on the section's "
                                         f"joints ({', '.join(coords)})")
        return Section(mode, coords, anchor, tuple(fixed))

    def read_controls(self, value: Any, mode_names: list[str]):
        path = ("controls",)
        doc = self.mapping(value, path, {"motors", "phases"}, {"motors"})
        motor_names = [m.name for m in self.robot.motors]
        motors = tuple(self.name(m, path + ("motors", i), motor_names, "motor")
                       for i, m in enumerate(self.sequence(doc["motors"], path + ("motors",))))
        phases = []
        for i, p in enumerate(self.sequence(doc.get("phases", []), path + ("phases",))):
            ppath = path + ("phases", i)
            pdoc = self.mapping(p, ppath, {"mode", "intervals", "dt"}, {"mode"})
            mode = self.name(pdoc["mode"], ppath + ("mode",), mode_names, "mode")
            if any(ph.mode == mode for ph in phases):
                raise self.src.error(ppath + ("mode",), f"expected one phase per mode, got a "
                                     f"second phase of mode '{mode}'")
            intervals = self.integer(pdoc.get("intervals", 1), ppath + ("intervals",), minimum=1)
            dt = pdoc.get("dt")
            if dt is not None:
                dt = self.number(dt, ppath + ("dt",), positive=True)
            elif intervals > 1:
                raise self.src.error(ppath + ("dt",), "expected the interval duration in s "
                                     "when intervals > 1")
            phases.append(ControlPhase(mode, intervals, dt))
        if motors and not phases:
            raise self.src.error(path + ("phases",), "expected at least one phase when there are motors")
        return motors, tuple(phases)

    def check_cycle(self, system: HybridSystem) -> None:
        """Every mode reachable from the section; the step cycle returns to the section."""
        reachable, todo = set(), [system.section.mode]
        while todo:
            m = todo.pop()
            if m not in reachable:
                reachable.add(m)
                todo += [t.target for t in system.modes[m].transitions]
        for name in system.modes:
            if name not in reachable:
                raise self.src.error(("modes", name), f"expected a mode reachable from the "
                                     f"section mode '{system.section.mode}', got one that no "
                                     f"transition from it leads to")
        cycle = system.step_cycle()
        last = system.modes[cycle[-1]].transitions[0].target
        if last != system.section.mode:
            raise self.src.error(("modes", cycle[-1], "transitions", 0, "target"),
                                 f"expected the step to return to the section mode "
                                 f"'{system.section.mode}', got a loop back to '{last}'")
        for i, phase in enumerate(system.phases):
            if phase.mode not in cycle:
                raise self.src.error(("controls", "phases", i, "mode"),
                                     f"mode '{phase.mode}' is not visited in a step")
        order = [p.mode for p in system.phases]
        if order != [m for m in cycle if m in order]:
            raise self.src.error(("controls", "phases"), f"expected phases in step order "
                                 f"({', '.join(cycle)})")


def _finite(value: int | float) -> bool:
    try:
        return bool(np.isfinite(float(value)))
    except OverflowError:  # an integer beyond the range of a float
        return False


def _kind(value: Any) -> str:
    if value is None:
        return "nothing (null)"
    return f"{type(value).__name__} {value!r}" if not isinstance(value, (dict, list)) \
        else type(value).__name__
