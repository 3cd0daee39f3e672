"""The meshcat scene of a played trajectory: geometry as data, independent of any viewer.

Links are capsules (a cylinder and two spheres) between the frames of
:func:`~hybridkit.model.robot.link_segments`, at their current length in every frame (a prismatic
link stretches); point masses (bodies without rotational inertia) are spheres at their centre
of mass, motors are dark discs and springs violet rings at the joint they act on first. Links
on the chain from a mode's contact frame to the root are drawn in the stance colour during
that mode. The terrain is a strip of alternating tiles at the terrain slope;
the centre-of-mass path is red in flight and green in contact (paper Fig. 2); take-offs and
touchdowns are yellow balls and cyan rings at the foot. Frames are expressed in the URDF world
frame (z up), shifted so that the camera follows the centre of mass.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..model.robot import link_segments, segments_on_chain
from .playback import Frames, Playback

__all__ = ["COLORS", "ROOT", "Scene", "build_scene"]

ROOT = "/meshcat/hybridkit"
"""Scene-tree path under which everything is drawn (moved each frame to follow the robot)."""

COLORS = {
    "stance_leg": 0x1f4fe0, "swing_leg": 0xf07818, "point_mass": 0x505050, "motor": 0x202020,
    "spring": 0x9040c0, "com_flight": 0xe02020, "com_contact": 0x20a040, "take-off": 0xffc000,
    "touchdown": 0x00a8c0, "tile_light": 0xd8d8d8, "tile_dark": 0xa8a8a8,
}
"""Colours (0xRRGGBB) of the scene's elements."""

LINK_RADIUS = 0.025
POINT_MASS_RADIUS = 0.055
MOTOR_RADIUS, MOTOR_WIDTH = 0.045, 0.07
SPRING_RADIUS, SPRING_TUBE = 0.07, 0.01
COM_TUBE = 0.008
EVENT_RADIUS = 0.035
TILE = (0.5, 0.8, 0.02)
"""Terrain tile length along the slope, width across the plane, thickness (m)."""
FOCUS_HEIGHT = 0.5
"""Height (m) above the terrain under the centre of mass that the camera looks at."""
CAMERA = [0.0, 0.35, 2.6]
"""Camera position relative to the focus, in meshcat's y-up camera frame: 2.6 m to the side."""


@dataclass(frozen=True)
class Scene:
    """Static meshcat commands plus per-frame animated values.

    ``commands``: SetObject / SetTransform / SetProperty commands that build the scene;
    ``transforms[path]`` (n, 4, 4) homogeneous transforms per frame; ``visible[path]`` (n,)
    booleans per frame; ``fps`` frames per second of simulated time.
    """

    commands: tuple
    transforms: dict
    visible: dict
    fps: float

    @property
    def n_frames(self) -> int:
        return len(next(iter(self.transforms.values())))


def build_scene(playback: Playback, frames: Frames) -> Scene:
    """Geometry, materials and per-frame poses of ``playback`` sampled at ``frames``."""
    from meshcat import geometry as g
    from meshcat.commands import SetObject, SetProperty, SetTransform
    from meshcat.path import Path

    from ._geometry import Torus

    def path(p):
        return Path().append(p)

    def solid(p, geometry, color, transform=None):
        cmds.append(SetObject(geometry, g.MeshPhongMaterial(color=color), path(p)))
        if transform is not None:
            cmds.append(SetTransform(transform, path(p)))

    def mesh(p, vertices, faces, color):
        solid(p, g.TriangularMeshGeometry(vertices, faces), color)

    def place(p, matrices):
        """A static transform if it is the same in every frame, else an animated one."""
        if np.ptp(matrices, axis=0).max() < 1e-12:
            cmds.append(SetTransform(matrices[0], path(p)))
        else:
            transforms[p] = matrices

    def capsule(p, lengths, color):
        """A unit cylinder along meshcat's axis y, stretched to the link's length in each
        frame, and two spherical caps."""
        solid(f"{p}/joint_cap", g.Sphere(LINK_RADIUS), color)
        solid(f"{p}/body", g.Cylinder(1.0, LINK_RADIUS), color)
        solid(f"{p}/end_cap", g.Sphere(LINK_RADIUS), color)
        place(f"{p}/body", np.array([_stretch(length) for length in lengths]))
        place(f"{p}/end_cap", np.array([_translation([0.0, length, 0.0]) for length in lengths]))

    system = playback.system
    robot = system.robot
    model = robot.model
    data = model.createData()
    cmds = [SetProperty("visible", False, path("/Grid")),
            SetProperty("visible", False, path("/Axes")),
            SetProperty("top_color", [0.97, 0.97, 0.97], path("/Background")),
            SetProperty("bottom_color", [0.8, 0.8, 0.8], path("/Background")),
            SetProperty("position", CAMERA, path("/Cameras/default/rotated/<object>"))]

    segments = link_segments(model)
    ends, joint_poses = _poses(model, data, frames.q,
                               [(robot.frame_id(a), robot.frame_id(b)) for a, b in segments])
    on_chain = {name: segments_on_chain(model, segments, mode.contact)
                for name, mode in system.modes.items() if mode.contact is not None}
    transforms, visible, nodes = {}, {}, {}
    for i, (a, b) in enumerate(segments):
        node = f"{ROOT}/robot/{a}-{b}"
        transforms[node], lengths = _link_poses(ends[:, i])
        in_stance = np.array([m in on_chain and on_chain[m][i] for m in frames.mode])
        capsule(f"{node}/swing", lengths, COLORS["swing_leg"])
        if in_stance.any():
            capsule(f"{node}/stance", lengths, COLORS["stance_leg"])
            visible[f"{node}/stance"] = in_stance
            visible[f"{node}/swing"] = ~in_stance
    for j in range(1, model.njoints):
        inertia = model.inertias[j]
        if inertia.mass > 0 and not inertia.inertia.any():
            nodes[j] = f"{ROOT}/robot/{_body_name(model, j)}"
            solid(f"{nodes[j]}/mass", g.Sphere(POINT_MASS_RADIUS), COLORS["point_mass"],
                  _translation(inertia.lever))
    for kind, items in (("motor", robot.motors), ("spring", robot.springs)):
        for item in items:
            j = _joint_of(model, item.coefficients)
            nodes.setdefault(j, f"{ROOT}/robot/{_body_name(model, j)}")
            shape = (g.Cylinder(MOTOR_WIDTH, MOTOR_RADIUS) if kind == "motor"
                     else Torus(SPRING_RADIUS, SPRING_TUBE))
            solid(f"{nodes[j]}/{item.name}", shape, COLORS[kind])

    terrain = system.terrain
    tangent = np.array([terrain.tangent[0], 0.0, terrain.tangent[1]])
    normal = np.array([terrain.normal[0], 0.0, terrain.normal[1]])
    along = frames.p_WC[:, [0, 2]] @ terrain.tangent
    for shade, tiles in zip(("tile_light", "tile_dark"), _tiles(along.min() - 2.0, along.max() + 2.0)):
        rotation = np.column_stack((tangent, [0.0, 1.0, 0.0], normal))
        boxes = [box_mesh(s * tangent - 0.5 * TILE[2] * normal, rotation, TILE) for s in tiles]
        mesh(f"{ROOT}/terrain/{shade}", *_merge(boxes), COLORS[shade])
    for i, (mode, points) in enumerate(playback.com_paths()):
        color = COLORS["com_flight" if system.modes[mode].contact is None else "com_contact"]
        tube = tube_mesh(points, COM_TUBE)
        if tube is not None:
            mesh(f"{ROOT}/com_path/{i:03d}_{mode}", *tube, color)
    for i, event in enumerate(playback.events()):
        shape = (Torus(EVENT_RADIUS, 0.3 * EVENT_RADIUS) if event.kind == "touchdown"
                 else g.Sphere(0.6 * EVENT_RADIUS))
        solid(f"{ROOT}/events/{i:03d}_{event.kind}", shape, COLORS[event.kind],
              _translation(event.p_WF))

    transforms.update({node: joint_poses[:, j] for j, node in nodes.items()})
    x_c = frames.p_WC[:, 0]
    focus = np.column_stack((x_c, np.zeros_like(x_c), x_c * np.tan(terrain.slope_rad) + FOCUS_HEIGHT))
    transforms[ROOT] = np.array([_translation(-f) for f in focus])
    for p, matrices in transforms.items():
        cmds.append(SetTransform(matrices[0], path(p)))
    for p, flags in visible.items():
        cmds.append(SetProperty("visible", bool(flags[0]), path(p)))
    return Scene(tuple(cmds), transforms, visible, frames.fps)


def _poses(model: pin.Model, data: pin.Data, q: np.ndarray,
           links) -> tuple[np.ndarray, np.ndarray]:
    """World positions of the links' end frames (n, links, 2, 3) and joint placements oMi
    (n, njoints, 4, 4) at configurations ``q`` (n, nq); ``links`` are frame-id pairs."""
    ends = np.empty((len(q), len(links), 2, 3))
    joints = np.empty((len(q), model.njoints, 4, 4))
    for n, qn in enumerate(q):
        pin.framesForwardKinematics(model, data, qn)
        for i, (a, b) in enumerate(links):
            ends[n, i] = data.oMf[a].translation, data.oMf[b].translation
        joints[n] = [m.homogeneous for m in data.oMi]
    return ends, joints


def _link_poses(ends: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Poses (n, 4, 4) of a link from its ends (n, 2, 3): at the first end, meshcat's axis y
    towards the second (unchanged at zero length); and its lengths (n,)."""
    axis = ends[:, 1] - ends[:, 0]
    lengths = np.linalg.norm(axis, axis=1)
    poses = np.tile(np.eye(4), (len(ends), 1, 1))
    poses[:, :3, 3] = ends[:, 0]
    for pose, a, length in zip(poses, axis, lengths):
        if length > 1e-12:
            pose[:3, :3] = _rotation_between(np.array([0.0, 1.0, 0.0]), a / length)
    return poses, lengths


def _stretch(length: float) -> np.ndarray:
    """The unit cylinder (centred, along y) scaled to ``length`` from the origin along y."""
    out = np.diag([1.0, max(length, 1e-6), 1.0, 1.0])
    out[1, 3] = length / 2
    return out


def _body_name(model: pin.Model, joint: int) -> str:
    return next((f.name for f in model.frames if f.parentJoint == joint and f.type == pin.FrameType.BODY),
                model.names[joint])


def _joint_of(model: pin.Model, coefficients: np.ndarray) -> int:
    """The joint of the first coordinate a spring or motor acts on."""
    index = int(np.flatnonzero(coefficients)[0])
    return next(j for j in range(1, model.njoints) if model.joints[j].idx_v == index)


def _tiles(start: float, stop: float) -> tuple[list[float], list[float]]:
    """Centres (m along the terrain) of the light and the dark tiles covering [start, stop]."""
    k = np.arange(np.floor(start / TILE[0]), np.ceil(stop / TILE[0]) + 1)
    centres = (k + 0.5) * TILE[0]
    light = (k % 2) == 0
    return list(centres[light]), list(centres[~light])


def _translation(p) -> np.ndarray:
    out = np.eye(4)
    out[:3, 3] = p
    return out


def _merge(meshes) -> tuple[np.ndarray, np.ndarray]:
    vertices, faces, offset = [], [], 0
    for v, f in meshes:
        vertices.append(v)
        faces.append(f + offset)
        offset += len(v)
    return np.concatenate(vertices), np.concatenate(faces)


def _grid_faces(rings: int, n: int) -> np.ndarray:
    """Triangles joining ``rings`` rings of ``n`` vertices (ring k + 1 after ring k)."""
    faces = []
    for k in range(rings - 1):
        for j in range(n):
            a, b = k * n + j, k * n + (j + 1) % n
            c, d = a + n, b + n
            faces += [(a, b, d), (a, d, c)]
    return np.array(faces)


def _rotation_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The rotation taking unit vector ``a`` to unit vector ``b`` (a half turn if opposite)."""
    c = float(a @ b)
    if c < -1.0 + 1e-12:
        axis = np.cross(a, [1.0, 0.0, 0.0] if abs(a[0]) < 0.9 else [0.0, 0.0, 1.0])
        axis /= np.linalg.norm(axis)
        return 2.0 * np.outer(axis, axis) - np.eye(3)
    v = np.cross(a, b)
    vx = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + vx + vx @ vx / (1.0 + c)


def box_mesh(center: np.ndarray, rotation: np.ndarray, size) -> tuple[np.ndarray, np.ndarray]:
    """A box of ``size`` (3,) with flat faces (4 vertices each), rotated and centred."""
    half = np.asarray(size, float) / 2
    vertices, faces = [], []
    for axis in range(3):
        for sign in (-1.0, 1.0):
            u, w = [i for i in range(3) if i != axis]
            corners = []
            for cu, cw in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
                p = np.zeros(3)
                p[axis], p[u], p[w] = sign * half[axis], cu * half[u], cw * half[w]
                corners.append(p)
            base = len(vertices)
            vertices += corners
            faces += [(base, base + 1, base + 2), (base, base + 2, base + 3)]
    return np.array(vertices) @ rotation.T + center, np.array(faces)


def tube_mesh(points: np.ndarray, radius: float, n: int = 8, spacing: float = 0.03):
    """A tube along a polyline in the x-z plane through points at least ``spacing`` apart
    (and the last one), or None when fewer than 2 remain."""
    keep = [0]
    for i in range(1, len(points)):
        if np.linalg.norm(points[i] - points[keep[-1]]) >= spacing:
            keep.append(i)
    if np.linalg.norm(points[-1] - points[keep[-1]]) > 1e-6:
        keep.append(len(points) - 1)
    points = points[keep]
    if len(points) < 2:
        return None
    tangent = np.gradient(points, axis=0)
    tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
    side = np.array([0.0, 1.0, 0.0])
    normal = np.cross(tangent, side)
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    theta = 2 * np.pi * np.arange(n) / n
    vertices = (points[:, None, :] + radius * (np.cos(theta)[None, :, None] * side
                                               + np.sin(theta)[None, :, None] * normal[:, None, :]))
    return vertices.reshape(-1, 3), _grid_faces(len(points), n)
