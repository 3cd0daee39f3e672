"""The robot: a Pinocchio model built from a URDF, plus its spring and motor annotations.

Annotations are namespaced URDF elements (namespace :data:`URDF_NAMESPACE`) that Pinocchio's
URDF parser ignores::

    <hybridkit:spring name="hip_spring" stiffness="200" rest="0">
      <hybridkit:term joint="hip_2" coefficient="1"/>
      <hybridkit:term joint="hip_1" coefficient="-1"/>
    </hybridkit:spring>
    <hybridkit:motor name="hip_motor" effort="500" label="u1 hip (q3 - q1)">
      ...terms...
    </hybridkit:motor>

A spring or motor acts on the linear combination ``s = c . q`` of joint coordinates (paper
eq. 2, the columns of B_s). A spring adds the generalised force ``-K (s - rest) c``; a motor
with torque ``u`` adds ``u c``. A motor's optional ``label`` is its legend text in figures
(default: its name).
"""

from __future__ import annotations

import os
import sys
import tempfile
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..errors import UrdfError

__all__ = ["URDF_NAMESPACE", "Spring", "Motor", "Robot", "link_segments", "segments_on_chain"]

URDF_NAMESPACE = "https://github.com/hybridkit/hybridkit/urdf"
NO_STOP = 1e3
"""A URDF position limit of this magnitude or more (rad or m) is no stop (a free slider)."""
_SUPPORTED_JOINTS = ("JointModelPX", "JointModelPY", "JointModelPZ", "JointModelRX",
                     "JointModelRY", "JointModelRZ", "JointModelPrismaticUnaligned",
                     "JointModelRevoluteUnaligned")


@dataclass(frozen=True)
class Spring:
    """Torsion or linear spring on ``s = coefficients . q``: force ``-stiffness (s - rest)``.

    ``coefficients`` has shape (nv,); ``stiffness`` in N m/rad (or N/m), ``rest`` in rad (or m).
    """

    name: str
    coefficients: np.ndarray
    stiffness: float
    rest: float


@dataclass(frozen=True)
class Motor:
    """Motor whose torque ``u`` (N m) adds the generalised force ``u * coefficients``;
    ``label`` is its legend text in figures (the name unless the URDF gives one)."""

    name: str
    coefficients: np.ndarray
    effort: float | None
    label: str


@dataclass(frozen=True)
class Robot:
    """Immutable description: Pinocchio model, springs, motors. Per-call ``pin.Data`` lives elsewhere.

    Use :meth:`from_urdf`. Joint coordinates are addressed by joint name
    (:meth:`coordinate`), frames by name (:meth:`frame_id`).
    """

    name: str
    urdf_path: Path
    model: pin.Model
    springs: tuple[Spring, ...]
    motors: tuple[Motor, ...]

    # -- construction -----------------------------------------------------------------
    @classmethod
    def from_urdf(cls, path: str | Path) -> "Robot":
        """Build the robot from a URDF file with hybridkit annotations.

        Raises :class:`UrdfError` naming the file and element on any defect.
        """
        path = Path(path)
        if not path.is_file():
            raise UrdfError(path, "", "URDF file not found")
        try:
            root = ET.parse(path).getroot()
        except ET.ParseError as exc:
            raise UrdfError(path, "", f"not well-formed XML ({exc})") from None
        if root.tag != "robot":
            raise UrdfError(path, f"<{root.tag}>", "expected a <robot> root element")
        model = _build_model(path)
        for link in root.findall("link"):
            _check_inertial(path, link)
        if model.nq != model.nv:
            raise UrdfError(path, "<joint>", f"expected joints with nq == nv (prismatic or "
                            f"revolute), got nq = {model.nq}, nv = {model.nv}")
        for jid in range(1, model.njoints):
            shortname = model.joints[jid].shortname()
            if shortname not in _SUPPORTED_JOINTS:
                raise UrdfError(path, f"<joint name='{model.names[jid]}'>",
                                f"expected a prismatic or revolute joint, got {shortname}")
            index = model.joints[jid].idx_q
            lower, upper = model.lowerPositionLimit[index], model.upperPositionLimit[index]
            if not lower < upper:
                raise UrdfError(path, f"<joint name='{model.names[jid]}'> <limit>",
                                f"lower = {lower:g}, upper = {upper:g}: the limits are stops "
                                "the joint cannot pass (both are 0 when not given); expected "
                                "lower < upper")
        springs = tuple(_parse_spring(path, el, model) for el in _annotations(path, root, "spring"))
        motors = tuple(_parse_motor(path, el, model) for el in _annotations(path, root, "motor"))
        for kind, items in (("spring", springs), ("motor", motors)):
            names = [item.name for item in items]
            for name in names:
                if names.count(name) > 1:
                    raise UrdfError(path, f"<hybridkit:{kind} name='{name}'>",
                                    "expected unique names, this one is used twice")
        return cls(root.get("name", path.stem), path, model, springs, motors)

    # -- lookup -----------------------------------------------------------------------
    @property
    def nq(self) -> int:
        return self.model.nq

    @property
    def nv(self) -> int:
        return self.model.nv

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Names of the joints that own coordinates, in Pinocchio's coordinate order."""
        return tuple(self.model.names[j] for j in range(1, self.model.njoints))

    @property
    def frame_names(self) -> tuple[str, ...]:
        return tuple(f.name for f in self.model.frames)

    @property
    def total_mass(self) -> float:
        """Total mass in kg."""
        return float(sum(inertia.mass for inertia in self.model.inertias))

    def joint_stops(self) -> tuple[tuple[str, int, int, float], ...]:
        """The URDF position limits a joint cannot pass, (joint, index in q, side, limit):
        side +1 for ``upper``, -1 for ``lower``. A limit of 1000 (rad or m) or more in
        magnitude is no stop (the convention of the free base's sliders)."""
        stops = []
        for joint in self.joint_names:
            index = self.coordinate(joint)
            for side, limits in ((-1, self.model.lowerPositionLimit),
                                 (1, self.model.upperPositionLimit)):
                limit = float(limits[index])
                if np.isfinite(limit) and abs(limit) < NO_STOP:
                    stops.append((joint, index, side, limit))
        return tuple(stops)

    def velocity_limit(self, joint: str) -> float:
        """The joint's URDF velocity limit (rad/s or m/s); inf when it is 0 or less (unset)."""
        limit = float(self.model.velocityLimit[self.coordinate(joint)])
        return limit if limit > 0.0 else np.inf

    def coordinate(self, joint: str) -> int:
        """Index in q (and v) of a one-degree-of-freedom joint's coordinate."""
        if not self.model.existJointName(joint) or joint == "universe":
            raise KeyError(joint)
        return self.model.joints[self.model.getJointId(joint)].idx_q

    def is_prismatic(self, joint: str) -> bool:
        """Whether a joint's coordinate is a length (m) rather than an angle (rad)."""
        return self.model.joints[self.model.getJointId(joint)].shortname() in _PRISMATIC

    def spring_unit(self, spring: Spring) -> str:
        """The stiffness unit of a spring: N/m on prismatic joints only, else N m/rad."""
        joints = [j for j in self.joint_names if spring.coefficients[self.coordinate(j)] != 0]
        return "N/m" if joints and all(self.is_prismatic(j) for j in joints) else "N m/rad"

    def frame_id(self, frame: str) -> int:
        if not self.model.existFrame(frame):
            raise KeyError(frame)
        return self.model.getFrameId(frame)

    def spring(self, name: str) -> Spring:
        return next(s for s in self.springs if s.name == name)

    def motor(self, name: str) -> Motor:
        return next(m for m in self.motors if m.name == name)


def _build_model(path: Path) -> pin.Model:
    """Pinocchio's model of the URDF. Its parser (urdfdom) logs faults on the C stderr, several
    lines each, and may go on without the faulty element (a link without its inertial): the log
    is captured and its first error raised as one line."""
    sys.stderr.flush()
    with tempfile.TemporaryFile() as log:
        saved = os.dup(2)
        os.dup2(log.fileno(), 2)
        try:
            model, failure = pin.buildModelFromUrdf(str(path)), None
        except (RuntimeError, ValueError) as exc:
            model, failure = None, str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        finally:
            os.dup2(saved, 2)
            os.close(saved)
        log.seek(0)
        text = log.read().decode(errors="replace")
    errors = [line.strip()[len("Error:"):].strip() for line in text.splitlines()
              if line.strip().startswith("Error:")]
    if errors or failure:
        raise UrdfError(path, "<robot>", f"Pinocchio could not parse it: "
                        f"{errors[0] if errors else failure}")
    sys.stderr.write(text)  # warnings, if any, pass through
    return model


INERTIA_TOLERANCE = 1e-9
"""Relative tolerance of the inertia checks (eigenvalues >= 0, triangle inequality)."""


def _check_inertial(path: Path, link: ET.Element) -> None:
    """A link's <inertial>: mass > 0; inertia symmetric positive semi-definite with principal
    moments obeying the triangle inequality (a point mass, or a thin rod about its axis,
    has zero moments). A link without <inertial> is a massless frame."""
    inertial = link.find("inertial")
    if inertial is None:
        return
    where = f"<link name='{link.get('name')}'>"
    mass = inertial.find("mass")
    if mass is None:
        raise UrdfError(path, f"{where} <inertial>", "missing <mass value=...>")
    m = _number(path, f"{where} <mass>", mass, "value")
    if not m > 0:
        raise UrdfError(path, f"{where} <mass>", f"attribute 'value': expected a mass > 0 kg, "
                        f"got {m:g}")
    el = inertial.find("inertia")
    if el is None:
        return
    i = {k: _number(path, f"{where} <inertia>", el, k, required=False) or 0.0
         for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")}
    tensor = np.array([[i["ixx"], i["ixy"], i["ixz"]], [i["ixy"], i["iyy"], i["iyz"]],
                       [i["ixz"], i["iyz"], i["izz"]]])
    moments = np.linalg.eigvalsh(tensor)
    tol = INERTIA_TOLERANCE * max(np.abs(moments).max(), 1e-300)
    if moments[0] < -tol:
        raise UrdfError(path, f"{where} <inertia>", f"expected a positive semi-definite inertia, "
                        f"got principal moments {', '.join(f'{v:.4g}' for v in moments)} kg m^2")
    if moments[2] > moments[0] + moments[1] + tol:
        raise UrdfError(path, f"{where} <inertia>", "expected principal moments that satisfy the "
                        f"triangle inequality (each <= the sum of the other two), got "
                        f"{', '.join(f'{v:.4g}' for v in moments)} kg m^2")


def _annotations(path: Path, root: ET.Element, kind: str) -> list[ET.Element]:
    """The top-level hybridkit:<kind> elements; an unknown or misplaced hybridkit:* element is
    an error (springs and motors are children of <robot>, terms children of those)."""
    prefix = f"{{{URDF_NAMESPACE}}}"
    parents = {child: parent for parent in root.iter() for child in parent}
    for el in root.iter():
        if not el.tag.startswith(prefix):
            continue
        name = el.tag[len(prefix):]
        if name not in ("spring", "motor", "term"):
            raise UrdfError(path, f"<hybridkit:{name}>",
                            "unknown annotation; expected hybridkit:spring or hybridkit:motor")
        parent = parents[el]
        if name == "term":
            inside, placed = "<hybridkit:spring> or <hybridkit:motor>", \
                parent.tag in (prefix + "spring", prefix + "motor")
        else:
            inside, placed = "<robot>", parent is root
        if not placed:
            raise UrdfError(path, f"<hybridkit:{name}>", f"expected it directly inside {inside}, "
                            f"got it inside <{parent.tag.replace(prefix, 'hybridkit:')}>")
    return root.findall(prefix + kind)


def _attributes(path: Path, where: str, el: ET.Element, allowed: tuple[str, ...]) -> None:
    for attr in el.attrib:
        if attr not in allowed:
            raise UrdfError(path, where, f"unknown attribute '{attr}'; expected one of: "
                            f"{', '.join(allowed)}")


def _number(path: Path, where: str, el: ET.Element, attr: str, *, required: bool = True,
            minimum: float | None = None) -> float | None:
    text = el.get(attr)
    if text is None:
        if required:
            raise UrdfError(path, where, f"missing attribute '{attr}' (a number)")
        return None
    try:
        value = float(text)
    except ValueError:
        raise UrdfError(path, where, f"attribute '{attr}': expected a number, got {text!r}") from None
    if not np.isfinite(value):
        raise UrdfError(path, where, f"attribute '{attr}': expected a finite number, got {text!r}")
    if minimum is not None and value < minimum:
        raise UrdfError(path, where, f"attribute '{attr}': expected >= {minimum:g}, got {value:g}")
    return value


def _parse_terms(path: Path, where: str, el: ET.Element, model: pin.Model) -> np.ndarray:
    coefficients = np.zeros(model.nv)
    terms = el.findall(f"{{{URDF_NAMESPACE}}}term")
    if not terms:
        raise UrdfError(path, where, "expected at least one <hybridkit:term joint=... coefficient=...>")
    for term in terms:
        joint = term.get("joint")
        twhere = f"{where} <hybridkit:term joint='{joint}'>"
        if joint is None:
            raise UrdfError(path, f"{where} <hybridkit:term>", "missing attribute 'joint'")
        _attributes(path, twhere, term, ("joint", "coefficient"))
        if not model.existJointName(joint) or joint == "universe":
            known = ", ".join(model.names[j] for j in range(1, model.njoints))
            raise UrdfError(path, twhere, f"unknown joint '{joint}'; known joints: {known}")
        coefficient = _number(path, twhere, term, "coefficient")
        coefficients[model.joints[model.getJointId(joint)].idx_v] += coefficient
    return coefficients


def _parse_spring(path: Path, el: ET.Element, model: pin.Model) -> Spring:
    name = el.get("name")
    if not name:
        raise UrdfError(path, "<hybridkit:spring>", "missing attribute 'name'")
    where = f"<hybridkit:spring name='{name}'>"
    _attributes(path, where, el, ("name", "stiffness", "rest"))
    stiffness = _number(path, where, el, "stiffness", minimum=0.0)
    rest = _number(path, where, el, "rest")
    return Spring(name, _parse_terms(path, where, el, model), stiffness, rest)


def _parse_motor(path: Path, el: ET.Element, model: pin.Model) -> Motor:
    name = el.get("name")
    if not name:
        raise UrdfError(path, "<hybridkit:motor>", "missing attribute 'name'")
    where = f"<hybridkit:motor name='{name}'>"
    _attributes(path, where, el, ("name", "effort", "label"))
    effort = _number(path, where, el, "effort", required=False, minimum=0.0)
    label = el.get("label", name)
    if not label.strip():
        raise UrdfError(path, where, "attribute 'label': expected legend text, got an empty string")
    return Motor(name, _parse_terms(path, where, el, model), effort, label)


# -- drawing ---------------------------------------------------------------------------------
_PRISMATIC = ("JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned")


def link_segments(model: pin.Model) -> tuple[tuple[str, str], ...]:
    """The links that figures and the meshcat scene draw: (from, to) frame names, depth first.

    Drawing starts at the root body, the first body below the world that has mass or more
    than one child joint (a planar base's massless sliders are not drawn; its BODY frame names
    the root point). Every joint below it is a point (its JOINT frame) joined to its parent's
    point, except a revolute joint at its parent's origin, which shares that point. Every leaf
    link (a BODY frame no other frame hangs from, e.g. a foot) is joined to its joint's point.
    Positions come from ``data.oMf``: a link ending at a prismatic joint has its current length.
    """
    if model.njoints < 2:
        return ()
    children = {j: [c for c in range(1, model.njoints) if model.parents[c] == j]
                for j in range(model.njoints)}
    root = children[0][0]
    while model.inertias[root].mass == 0.0 and len(children[root]) == 1:
        root = children[root][0]
    hung = {f.parentFrame for i, f in enumerate(model.frames) if i > 0}
    leaves = [f for i, f in enumerate(model.frames) if f.type == pin.FrameType.BODY
              and i not in hung and np.linalg.norm(f.placement.translation) > 1e-12]
    point = {root: next(f.name for f in model.frames
                        if f.parentJoint == root and f.type == pin.FrameType.BODY)}
    segments = []
    for j in range(root, model.njoints):
        parent = model.parents[j]
        if j != root and parent in point:
            if (model.joints[j].shortname() in _PRISMATIC
                    or np.linalg.norm(model.jointPlacements[j].translation) > 1e-12):
                point[j] = model.names[j]
                segments.append((point[parent], point[j]))
            else:
                point[j] = point[parent]
        segments += [(point[j], f.name) for f in leaves if j in point and f.parentJoint == j]
    return tuple(segments)


def segments_on_chain(model: pin.Model, segments, frame: str) -> tuple[bool, ...]:
    """For each (from, to) segment, whether it lies on the chain from ``frame`` up to the root
    (a contact frame's support chain): its end moves with a joint of that chain."""
    chain, j = set(), model.frames[model.getFrameId(frame)].parentJoint
    while j > 0:
        chain.add(j)
        j = model.parents[j]
    return tuple(model.frames[model.getFrameId(end)].parentJoint in chain for _, end in segments)
