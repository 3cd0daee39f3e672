"""The five-link walker with a torso (urdf/five_link_walker.urdf, gaits/five_link_walker.yaml)
against an independent model (issue 29 item 3), as tests/test_hopper.py and
tests/test_kneed_walker.py check theirs.

The independent model uses nothing of hybridkit's or Pinocchio's dynamics. Its numbers are
read from the URDF with ``xml.etree`` (links' masses, centres of mass and pitch inertias
``iyy``, joint origins and axes) and its settings from the YAML (gravity, touchdown rule,
control intervals, relabelling); its equations are derived with sympy:

- Planar kinematics (x forward, z up; ROS REP 103). A revolute joint about URDF axis
  (0, s, 0) turns its child by s q about +y; a rotation by th about +y takes a sagittal
  vector (a_x, a_z) to (a_x cos th + a_z sin th, -a_x sin th + a_z cos th) (eq. W1), so the
  torso (axis +y) leans forward for torso > 0 and a thigh (axis -y) puts its knee forward
  for hip_i > 0, as the URDF's comments say.
- Floating coordinates q_e = (hip_x, hip_z, torso, hip_1, knee_1, hip_2, knee_2): kinetic
  energy T = sum_k 1/2 m_k |c_k'|^2 + 1/2 I_k th_k'^2 over the five bodies' centres of
  mass c_k and absolute pitch angles th_k, D_e(q_e) = d^2 T / dq_e'^2 (eq. W2).
- Stance: the stance foot pinned at the origin, hip = -(foot_1 - hip)(q), q = (torso,
  hip_1, knee_1, hip_2, knee_2) (the section's coordinates). Lagrange's equations of
  L = T - V, V = g sum m_k c_kz: M(q) q'' + h(q, q') = S u with M = d^2 T/dq'^2,
  h = d/dq(dT/dq') q' - dT/dq + dV/dq (eq. W3).
- Motors: each motor acts on the relative angle of the two bodies it joins, phi = th_A -
  th_B (torso - thigh_i at hip i, thigh_i - shank_i at knee i), its generalised force
  S = (d phi / dq)^T (virtual work, eq. W4); that these columns are the URDF's
  ``hybridkit:motor`` terms (hip_i + torso, knee_i) is checked, not assumed.
- Touchdown: the swing foot's height falls through 0 (solve_ivp event, direction -1), more
  than ``min_ahead`` ahead of the stance foot. The plastic impact is solved in the floating
  coordinates, the stance foot free (the extended-coordinates impact of Westervelt, Grizzle
  et al., Feedback Control of Dynamic Bipedal Robot Locomotion, 2007, ch. 3):
  D_e (q_e'+ - q_e'-) = E_2^T F, E_2 q_e'+ = 0, E_2 the swing foot's Jacobian (eq. W5);
  then the legs are relabelled.

Integrated by scipy's DOP853 at rtol = atol = 1e-11, piecewise-constant torques (4 intervals
of 0.1 s, the last held until the touchdown).
"""

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import sympy as sp
import yaml
from scipy.integrate import solve_ivp

import hybridkit
from hybridkit.simulation.dynamics import ModeDynamics

ROOT = Path(__file__).resolve().parent.parent
URDF = ROOT / "urdf" / "five_link_walker.urdf"
GRAPH = ROOT / "gaits" / "five_link_walker.yaml"
URDF_NS = {"hk": "https://github.com/hybridkit/hybridkit/urdf"}
RTOL = ATOL = 1e-11

# The test's step (x, u): test data, not a gait. Found with hybridkit (the project's random
# starts rarely complete a step on this robot): posture_guess(system, {"torso": 0.1,
# "knee_1": -0.3, "knee_2": -0.5}, 0.5, step_length=0.25) -- the swing foot on the ground
# 0.25 m behind the stance foot, leaving it at 0.043 m/s, the rates at 0.7 m/s -- with its
# torques scaled by 1.2 and its rates by 1.0, picked from a grid of postures (torso 0, 0.1,
# 0.2; knee_1 -0.1, -0.3; knee_2 -0.2, -0.5; step length 0.25, 0.35 m; step duration 0.3,
# 0.5 s) x torque scalings (0.8, 1, 1.2) x rate scalings (0.7, 1, 1.4), where 56 of 432
# complete a step, as one whose stance (0.444 s) crosses all three torque switches and holds
# the last interval past its end, with a 0.376 m step and a clean landing (0.72 m/s down,
# 44 ms after the last switch). x = [torso, hip_1, knee_1, hip_2, knee_2] and their rates;
# u = 4 intervals x (hip_1, knee_1, hip_2, knee_2 motors), N m.
X = np.array([0.1, 0.3727720240541452, -0.3, 0.15278258112919424, -0.5,
              0.0, -0.6657245935638252, -0.5068475262552848, 0.47622909561189636,
              0.3816318079186709])
U = np.array([-28.526904740361847, -1.0157007671798766, 14.573293719413101, -1.4489617844993177,
              -19.683369557060505, 9.590046027567302, 10.953546486602848, -1.0580048366838695,
              -10.804036908598531, 20.15837517987404, 7.313725272086883, -0.6595873701416167,
              -1.935528919715036, 30.615055756285017, 3.6745738854292567, -0.25651882474181775])

# RABBIT (Chevallereau et al. 2003, Table 1): mass (kg), length (m), centre of mass from the
# joint at the link's hip end (m; the torso's above the hip), inertia about it (kg m^2).
RABBIT = {"torso_link": (12.0, 0.625, 0.2, 1.33), "thigh": (6.8, 0.4, 0.163, 0.47),
          "shank": (3.2, 0.4, 0.128, 0.2)}


# -- the URDF, read independently ---------------------------------------------------------

def _vector(text, default="0 0 0"):
    return np.array([float(s) for s in (text or default).split()])


def read_urdf(path):
    """(links, joints, motors) of a planar URDF: links name -> {mass, com, iyy} (None
    without inertia), joints in file order, motors name -> {effort, terms}."""
    root = ET.parse(path).getroot()
    links = {}
    for link in root.findall("link"):
        inertial = link.find("inertial")
        if inertial is None:
            links[link.get("name")] = None
            continue
        origin, inertia = inertial.find("origin"), inertial.find("inertia")
        assert not np.any(_vector(origin.get("rpy"))), "a rotated inertial frame"
        assert all(float(inertia.get(k)) == 0.0 for k in ("ixy", "ixz", "iyz"))
        links[link.get("name")] = dict(mass=float(inertial.find("mass").get("value")),
                                       com=_vector(origin.get("xyz")),
                                       iyy=float(inertia.get("iyy")))
    joints = []
    for joint in root.findall("joint"):
        origin, axis = joint.find("origin"), joint.find("axis")
        xyz = _vector(None if origin is None else origin.get("xyz"))
        assert not np.any(_vector(None if origin is None else origin.get("rpy")))
        assert xyz[1] == 0.0, "a joint off the sagittal plane"
        joints.append(dict(name=joint.get("name"), type=joint.get("type"),
                           parent=joint.find("parent").get("link"),
                           child=joint.find("child").get("link"), origin=xyz,
                           axis=_vector(None if axis is None else axis.get("xyz"), "1 0 0")))
    motors = {m.get("name"): dict(effort=float(m.get("effort")),
                                  terms={t.get("joint"): float(t.get("coefficient"))
                                         for t in m.findall("hk:term", URDF_NS)})
              for m in root.findall("hk:motor", URDF_NS)}
    return links, joints, motors


def _rotate(theta, vec):
    """Eq. W1: the sagittal vector (x, z) turned by theta about +y."""
    c, s = sp.cos(theta), sp.sin(theta)
    return sp.Matrix([c * vec[0] + s * vec[1], -s * vec[0] + c * vec[1]])


def planar_poses(joints, symbols):
    """Each link's (origin (x, z), pitch about +y) in the world, sympy expressions of the
    joint coordinates ``symbols`` (joint name -> symbol)."""
    pose = {"world": (sp.zeros(2, 1), sp.Integer(0))}
    pending = list(joints)
    while pending:
        joint = next(j for j in pending if j["parent"] in pose)
        pending.remove(joint)
        p, th = pose[joint["parent"]]
        p = p + _rotate(th, joint["origin"][[0, 2]])
        axis = joint["axis"]
        if joint["type"] == "prismatic":
            assert axis[1] == 0.0
            p = p + symbols[joint["name"]] * _rotate(th, axis[[0, 2]])
        elif joint["type"] in ("revolute", "continuous"):
            assert axis[0] == 0.0 and axis[2] == 0.0 and abs(axis[1]) == 1.0
            th = th + axis[1] * symbols[joint["name"]]
        else:
            assert joint["type"] == "fixed", joint["type"]
        pose[joint["child"]] = (p, th)
    return pose


# -- the independent model ----------------------------------------------------------------

class IndependentWalker:
    """Eqs. W1-W5, derived with sympy once and lambdified (see the module docstring)."""

    def __init__(self):
        links, joints, motors = read_urdf(URDF)
        spec = yaml.safe_load(GRAPH.read_text())
        self.links, self.urdf_motors = links, motors
        self.gravity = float(spec["gravity"])
        assert float(spec["terrain"]["slope_deg"]) == 0.0
        mode = spec["modes"]["stance"]
        (transition,) = mode["transitions"]
        guard = transition["guard"]
        self.stance_foot, self.swing_foot = mode["contact"], guard["frame"]
        assert guard["type"] == "touchdown" and guard["ahead_of"] == self.stance_foot
        self.min_ahead = float(guard["min_ahead"])
        self.max_duration = float(mode["max_duration"])
        self.min_height = {k: float(v) for k, v in mode["min_height"].items()}
        (phase,) = spec["controls"]["phases"]
        self.intervals, self.dt = int(phase["intervals"]), float(phase["dt"])
        self.section = list(spec["section"]["coordinates"])
        assert spec["section"]["anchor"] == self.stance_foot
        impact, relabel = transition["resets"]
        assert impact == {"type": "plastic_impact", "frame": self.swing_foot}
        perm = list(range(len(self.section)))
        for a, b in relabel["swap"]:
            ia, ib = self.section.index(a), self.section.index(b)
            perm[ia], perm[ib] = ib, ia
        self.perm = np.array(perm)                       # new i <- old perm[i]
        self.motors = list(spec["controls"]["motors"])

        moving = [j["name"] for j in joints if j["type"] != "fixed"]
        self.floating = [n for n in moving if n not in self.section] + self.section
        assert self.floating[:2] == ["hip_x", "hip_z"] and len(self.floating) == 7
        qe, dqe = sp.symbols("qe0:7"), sp.symbols("dqe0:7")
        pose = planar_poses(joints, dict(zip(self.floating, qe)))
        bodies = [(name, body) for name, body in links.items() if body is not None]
        self.total_mass = sum(body["mass"] for _, body in bodies)
        centres = {name: pose[name][0] + _rotate(pose[name][1], body["com"][[0, 2]])
                   for name, body in bodies}

        def energies(q, dq, subs):
            """(T, V) in coordinates q (rates dq), the floating ones replaced by ``subs``."""
            kinetic, potential = 0, 0
            for name, body in bodies:
                c, th = centres[name].subs(subs), pose[name][1].subs(subs)
                c_dot = c.jacobian(q) * sp.Matrix(dq)
                th_dot = (sp.Matrix([th]).jacobian(q) * sp.Matrix(dq))[0]
                kinetic += body["mass"] * (c_dot.T * c_dot)[0] / 2 + body["iyy"] * th_dot ** 2 / 2
                potential += body["mass"] * self.gravity * c[1]
            return kinetic, potential

        kinetic_e, _ = energies(qe, dqe, {})
        mass_e = sp.hessian(kinetic_e, dqe)                                       # eq. W2
        stance_e, swing_e = pose[self.stance_foot][0], pose[self.swing_foot][0]
        px, pz = sp.symbols("px pz")
        momentum = 0                       # angular momentum about (px, pz), about +y
        for name, body in bodies:
            c, th = centres[name], pose[name][1]
            c_dot = c.jacobian(qe) * sp.Matrix(dqe)
            th_dot = (sp.Matrix([th]).jacobian(qe) * sp.Matrix(dqe))[0]
            momentum += (body["mass"] * ((c[1] - pz) * c_dot[0] - (c[0] - px) * c_dot[1])
                         + body["iyy"] * th_dot)
        com_e = sum((body["mass"] * centres[name] for name, body in bodies),
                    sp.zeros(2, 1)) / self.total_mass

        q, dq, ddq = qe[2:], dqe[2:], sp.symbols("ddq0:5")
        foot = stance_e.subs({qe[0]: 0, qe[1]: 0})             # stance foot from the hip
        pinned = {qe[0]: -foot[0], qe[1]: -foot[1]}
        kinetic, potential = energies(q, dq, pinned)
        mass = sp.hessian(kinetic, dq)                                            # eq. W3
        bias = (sp.Matrix([kinetic]).jacobian(dq).T.jacobian(q) * sp.Matrix(dq)
                - sp.Matrix([kinetic]).jacobian(q).T + sp.Matrix([potential]).jacobian(q).T)
        joined = {"hip": ("torso_link", "thigh_{}"), "knee": ("thigh_{}", "shank_{}")}
        phi = []
        for motor in self.motors:                  # hip_<leg>_motor, knee_<leg>_motor
            kind, leg, _ = motor.split("_")
            a, b = (link.format(leg) for link in joined[kind])
            phi.append(pose[a][1] - pose[b][1])
        phi = sp.Matrix(phi)
        self.motor_matrix_e = np.array(phi.jacobian(qe).T, dtype=float)          # eq. W4
        self.motor_matrix = self.motor_matrix_e[2:]
        hip = sp.Matrix([pinned[qe[0]], pinned[qe[1]]])
        com = com_e.subs(pinned)
        com_acc = (com.jacobian(q) * sp.Matrix(ddq)
                   + (com.jacobian(q) * sp.Matrix(dq)).jacobian(q) * sp.Matrix(dq))
        heights = sp.Matrix([pose[f][0][1].subs(pinned) for f in self.min_height])

        def fn(args, expr):
            return sp.lambdify(args, expr, modules="numpy", cse=True)
        self.mass = fn([q], mass)
        self.bias = fn([q, dq], bias)
        self.swing = fn([q], swing_e.subs(pinned))          # (ahead, height) of the swing foot
        self.hip = fn([q], hip)
        self.hip_jacobian = fn([q], hip.jacobian(q))
        self.com_acceleration = fn([q, dq, ddq], com_acc)
        self.heights = fn([q], heights)                     # of the min_height frames
        self.mass_e = fn([qe], mass_e)
        self.swing_jacobian_e = fn([qe], swing_e.jacobian(qe))
        self.feet_e = fn([qe], sp.Matrix.hstack(stance_e, swing_e))
        self.angular_momentum_e = fn([qe, dqe, px, pz], momentum)
        self.com_velocity_e = fn([qe, dqe], com_e.jacobian(qe) * sp.Matrix(dqe))

    # -- dynamics -----------------------------------------------------------------------
    def acceleration(self, q, dq, u):
        """q'' of eq. W3 under the motor torques u."""
        return np.linalg.solve(self.mass(q), self.motor_matrix @ u - self.bias(q, dq).ravel())

    def ground_force(self, q, dq, u):
        """The ground's force on the stance foot, (x, z), N: m_total (c'' - g)."""
        acc = self.com_acceleration(q, dq, self.acceleration(q, dq, u)).ravel()
        return self.total_mass * (acc + np.array([0.0, self.gravity]))

    def to_floating(self, q, dq):
        """(q_e, q_e') with the stance foot pinned at the origin, at rest."""
        return (np.concatenate((self.hip(q).ravel(), q)),
                np.concatenate((self.hip_jacobian(q) @ dq, dq)))

    def impact(self, qe, dqe):
        """Eq. W5: (q_e'+, F), F the impulse on the swing foot (x, z), N s."""
        d, e2 = self.mass_e(qe), self.swing_jacobian_e(qe)
        kkt = np.block([[d, -e2.T], [e2, np.zeros((2, 2))]])
        sol = np.linalg.solve(kkt, np.concatenate((d @ dqe, np.zeros(2))))
        return sol[:7], sol[7:]

    def relabel(self, qe):
        """Floating coordinates with the legs' labels swapped (the sliders and torso kept)."""
        return np.concatenate((qe[:2], qe[2:][self.perm]))

    def step(self, x, u, *, dense=False):
        """P(x, u): stance under the torques, touchdown, impact, relabelling. Returns a dict
        with ``x_next``, the stance time ``t``, the pre- and post-impact floating states,
        the impulse, the step length and the stance segments [(solve_ivp solution, u_i)]."""
        y, t = np.asarray(x, dtype=float), 0.0
        rows = np.asarray(u, dtype=float).reshape(self.intervals, len(self.motors))
        segments = []

        def touchdown(_t, y):
            return self.swing(y[:5])[1, 0]
        touchdown.terminal, touchdown.direction = True, -1
        for i, tau in enumerate(rows):
            t_end = self.max_duration if i == len(rows) - 1 else (i + 1) * self.dt

            def rhs(_t, y, tau=tau):
                return np.concatenate((y[5:], self.acceleration(y[:5], y[5:], tau)))
            sol = solve_ivp(rhs, (t, t_end), y, method="DOP853", rtol=RTOL, atol=ATOL,
                            events=touchdown, dense_output=dense)
            segments.append((sol, tau))
            if sol.t_events[0].size:
                y, t = sol.y_events[0][0], float(sol.t_events[0][0])
                break
            y, t = sol.y[:, -1], t_end
        else:
            raise AssertionError(f"no touchdown within {self.max_duration} s")
        q, dq = y[:5], y[5:]
        ahead = self.swing(q)[0, 0]
        # a crossing at most min_ahead ahead would be a scuff that hybridkit ignores; the
        # test's steps have none (test_the_test_step_is_a_clean_step)
        assert ahead > self.min_ahead, f"swing foot crossed the ground {ahead:.3g} m ahead"
        qe, dqe = self.to_floating(q, dq)
        dqe_plus, impulse = self.impact(qe, dqe)
        x_next = np.concatenate((q[self.perm], dqe_plus[2:][self.perm]))
        return dict(x_next=x_next, t=t, qe=qe, dqe_minus=dqe, dqe_plus=dqe_plus,
                    impulse=impulse, step_length=ahead, segments=segments)


# -- fixtures -----------------------------------------------------------------------------

@pytest.fixture(scope="module")
def walker():
    return IndependentWalker()


@pytest.fixture(scope="module")
def system():
    return hybridkit.load_graph(GRAPH)


@pytest.fixture(scope="module")
def pmap(system):
    return hybridkit.PoincareMap(system)


@pytest.fixture(scope="module")
def result(pmap):
    result = pmap(X, U)
    assert result.ok, result.message
    return result


@pytest.fixture(scope="module")
def independent(walker):
    return walker.step(X, U, dense=True)


def _floating_index(system, walker):
    """Index in Pinocchio's q of each of the independent model's floating coordinates."""
    model = system.robot.model
    return np.array([model.joints[model.getJointId(name)].idx_q for name in walker.floating])


# -- the model's inputs -------------------------------------------------------------------

def test_the_urdf_holds_rabbits_parameters(walker):
    """The numbers the independent model read from the URDF are RABBIT's Table 1."""
    links = walker.links
    mass, length, com, inertia = RABBIT["torso_link"]
    torso = links["torso_link"]
    assert (torso["mass"], torso["iyy"]) == (mass, inertia)
    assert np.array_equal(torso["com"], [0.0, 0.0, com])
    joints = {j["name"]: j for j in read_urdf(URDF)[1]}
    assert joints["head_joint"]["origin"][2] == length
    for leg in ("1", "2"):
        for link, knee_or_foot in (("thigh", "knee"), ("shank", "foot")):
            mass, length, com, inertia = RABBIT[link]
            body = links[f"{link}_{leg}"]
            assert (body["mass"], body["iyy"]) == (mass, inertia)
            assert np.array_equal(body["com"], [0.0, 0.0, -com])
            end = joints[f"{knee_or_foot}_{leg}" + ("_joint" if knee_or_foot == "foot" else "")]
            assert np.array_equal(end["origin"], [0.0, 0.0, -length])
    assert walker.total_mass == pytest.approx(32.0, abs=1e-12)
    assert [walker.urdf_motors[m]["effort"] for m in walker.motors] == [150.0] * 4


def test_motor_columns_are_the_urdfs_and_hybridkits(walker, system):
    """Eq. W4's columns (relative angles of the joined bodies) are the URDF's motor terms
    (hip_i + torso, knee_i) and hybridkit's motor matrix."""
    for k, name in enumerate(walker.motors):
        terms = walker.urdf_motors[name]["terms"]
        column = dict(zip(walker.floating, walker.motor_matrix_e[:, k]))
        assert column == {j: terms.get(j, 0.0) for j in walker.floating}, name
    idx = _floating_index(system, walker)
    assert np.array_equal(system.motor_matrix()[idx], walker.motor_matrix_e)


def test_mass_matrices_match_pinocchio_at_random_configurations(walker, system, pmap):
    """D_e of eq. W2 against Pinocchio's CRBA of the URDF (floating coordinates), and the
    pinned stance's M of eq. W3 against the CRBA reduced through hybridkit's section map."""
    model = system.robot.model
    data = model.createData()
    idx = _floating_index(system, walker)
    rng = np.random.default_rng(29)
    for _ in range(5):
        qe = rng.uniform(-1.5, 1.5, 7)
        q = np.zeros(model.nq)
        q[idx] = qe
        crba = pin.crba(model, data, q)
        crba = np.triu(crba) + np.triu(crba, 1).T
        assert np.abs(walker.mass_e(qe) - crba[np.ix_(idx, idx)]).max() < 1e-10
        x = np.concatenate((qe[2:], rng.uniform(-2.0, 2.0, 5)))
        q, _ = pmap.section_map.to_full(x)
        tangent = pmap.section_map.tangent(x)[:model.nv, :5]
        crba = pin.crba(model, data, q)
        crba = np.triu(crba) + np.triu(crba, 1).T
        assert np.abs(walker.mass(x[:5]) - tangent.T @ crba @ tangent).max() < 1e-10
        assert np.abs(q[idx[:2]] - walker.hip(x[:5]).ravel()).max() < 1e-12


# -- the step -----------------------------------------------------------------------------

def test_the_test_step_is_a_clean_step(walker, independent, result):
    """(X, U) is a genuine step of the independent model, with margins: a step > 0.1 m and
    a stance > 0.1 s crossing every torque switch; the swing foot above the ground between
    lift-off and landing (no scuff), the knees off their stops, the hip and head above
    their minimum heights, the ground pushing on the stance foot, and a landing moving down
    with a positive normal impulse."""
    assert independent["step_length"] > 0.1 and result.step_length > 0.1
    assert independent["t"] > walker.intervals * walker.dt       # the last interval held
    low = dict(zip(walker.min_height, [np.inf] * len(walker.min_height)))
    swing_low = knee_high = force_low = np.inf
    for sol, tau in independent["segments"]:
        for t in np.linspace(sol.t[0], sol.t[-1], 400):
            y = sol.sol(t)
            q, dq = y[:5], y[5:]
            if 0.005 < t < independent["t"] - 0.005:
                swing_low = min(swing_low, walker.swing(q)[1, 0])
            knee_high = min(knee_high, -max(q[2], q[4]))
            for frame, h in zip(walker.min_height, walker.heights(q).ravel()):
                low[frame] = min(low[frame], h - walker.min_height[frame])
            force_low = min(force_low, walker.ground_force(q, dq, tau)[1])
    assert swing_low > 1e-4
    assert knee_high > 0.2                                             # rad from the stops
    assert min(low.values()) > 0.1                                     # m above the limits
    assert force_low > 100.0                                           # N
    qe, dqe = independent["qe"], independent["dqe_minus"]
    assert (walker.swing_jacobian_e(qe) @ dqe)[1] < -0.5               # m/s down at landing
    assert independent["impulse"][1] > 1.0                             # N s


def test_stance_time_and_map_match_the_independent_model(independent, result):
    assert abs(result.durations["stance"] - independent["t"]) < 1e-9
    assert np.abs(result.x_next - independent["x_next"]).max() < 1e-8
    assert abs(result.step_length - independent["step_length"]) < 1e-9


def test_ground_force_along_the_stance_matches(walker, independent, system):
    """hybridkit's contact force (Pinocchio's constraint dynamics) at its own samples beside
    m_total (c'' - g) of the independent model at the same times."""
    segment = hybridkit.simulate(system, X, U, 1).segments[0]
    worst = 0.0
    for t, force, tau in zip(segment.t, segment.contact_force, segment.motor_torque):
        sol = next(s for s, u in independent["segments"] if np.array_equal(u, tau))
        y = sol.sol(t)
        worst = max(worst, np.abs(walker.ground_force(y[:5], y[5:], tau) - force).max())
    assert worst < 1e-6                                                # N, of ~300 N


def _impact_record(result, system, walker):
    """hybridkit's touchdown as floating states of the independent model: (q_e-, q_e'-,
    q_e+, q_e'+, impulse (x, z))."""
    (record,) = result.transitions
    idx = _floating_index(system, walker)
    return (record.q_before[idx], record.v_before[idx], record.q_after[idx],
            record.v_after[idx], np.asarray(record.impulse))


def test_impact_map_matches_the_independent_model(walker, system, result):
    """Eq. W5 then the relabelling, at hybridkit's own pre-impact state."""
    qe, dqe, qe_after, dqe_after, impulse = _impact_record(result, system, walker)
    dqe_plus, independent_impulse = walker.impact(qe, dqe)
    assert np.array_equal(qe_after, walker.relabel(qe))
    assert np.abs(dqe_after - walker.relabel(dqe_plus)).max() < 1e-9
    assert np.abs(impulse - independent_impulse).max() < 1e-9
    feet = walker.feet_e(qe_after)
    assert np.abs(walker.swing_jacobian_e(walker.relabel(qe_after)) @
                  walker.relabel(dqe_after)).max() < 1e-12     # the landed foot at rest
    assert abs(feet[1, 1]) < 1e-10             # the old stance foot (now swing) on the ground


def test_impact_conserves_angular_momentum_about_the_landing_foot(walker, system, result):
    """Only the landing foot's impulse acts in the impact, so hybridkit's impact keeps the
    angular momentum about that foot, and changes it about any other point p by
    (foot - p) x F and the linear momentum by F."""
    qe, dqe, qe_after, dqe_after, impulse = _impact_record(result, system, walker)
    (stance, landing) = walker.feet_e(qe).T
    before = walker.angular_momentum_e(qe, dqe, *landing)
    after = walker.angular_momentum_e(qe_after, dqe_after, *landing)
    assert abs(after - before) < 1e-12 * abs(before)
    # hybridkit's own measure (counter-clockwise in the paper's frame: about -y) agrees
    dyn = ModeDynamics(system, "stance")
    (record,) = result.transitions
    for q, v, mine in ((record.q_before, record.v_before, before),
                       (record.q_after, record.v_after, after)):
        assert dyn.angular_momentum(q, v, landing) == pytest.approx(-mine, rel=1e-12)
    # about the stance foot it changes, by the impulse's moment (not a trivial invariant)
    r = landing - stance
    moment = r[1] * impulse[0] - r[0] * impulse[1]
    change = (walker.angular_momentum_e(qe_after, dqe_after, *stance)
              - walker.angular_momentum_e(qe, dqe, *stance))
    assert abs(moment) > 0.5                                           # kg m^2/s
    assert change == pytest.approx(moment, rel=1e-10)
    momentum_change = walker.total_mass * (walker.com_velocity_e(qe_after, dqe_after)
                                           - walker.com_velocity_e(qe, dqe)).ravel()
    assert np.abs(momentum_change - impulse).max() < 1e-10


# -- exact Jacobians ----------------------------------------------------------------------

H_X, H_U = 1e-6, 1e-4
"""Central-difference steps in x (rad, rad/s) and u (N m). The difference's error is its
truncation, (h^2/6) P''', plus the integration's noise, ~eps/h with eps ~ 1e-13 (the map at
rtol 1e-11 is smooth to that level). Measured on this step, the truncation of A at h = 1e-4,
1e-5, 1e-6 is 1.5e-3, 1.5e-5, 1.5e-7 (h^2 exactly) and at h = 1e-7 the noise takes over
(7e-7), so 1e-6 is about the best step for x. P moves ~70x less per N m than per rad (|B|
1.2, |A| 82) with a third derivative ~4e5x smaller, so u's best step is ~1e-4 N m (truncation
4e-9, noise 5e-10; with 1e-6 N m the noise, 6e-8, would dominate)."""


@pytest.fixture(scope="module")
def differences(walker):
    """Central differences of the independent map at steps h and 2h, (A, B) each."""
    z = np.concatenate((X, U))
    n = len(X)
    steps = np.concatenate((np.full(n, H_X), np.full(len(U), H_U)))

    def columns(scale):
        cols = []
        for i, h in enumerate(scale * steps):
            dz = np.zeros_like(z)
            dz[i] = h
            plus, minus = z + dz, z - dz
            cols.append((walker.step(plus[:n], plus[n:])["x_next"]
                         - walker.step(minus[:n], minus[n:])["x_next"]) / (2 * h))
        jac = np.column_stack(cols)
        return jac[:, :n], jac[:, n:]
    return columns(1.0), columns(2.0)


@pytest.mark.parametrize("which", ["A", "B"])
def test_exact_jacobians_match_central_differences(which, pmap, differences):
    """hybridkit's exact (A, B) (sensitivity equations and saltation) against central
    differences of the independent map. The tolerance is the differences' own error,
    estimated from the same differences at 2h: their truncation error at h is
    (FD(2h) - FD(h)) / 3 entry by entry (Richardson), so |exact - FD(h)| must stay within
    twice its largest entry (room for the noise, about half of it at these steps); that
    estimate itself is held below 1e-8 of |A| or |B| (so it cannot grow unnoticed), and the
    Richardson-extrapolated differences must come closer still."""
    lin = hybridkit.linearize(pmap, X, U)
    exact = lin.A if which == "A" else lin.B
    k = 0 if which == "A" else 1
    fd_h, fd_2h = differences[0][k], differences[1][k]
    truncation = np.abs(fd_2h - fd_h).max() / 3
    assert truncation < 1e-8 * np.abs(exact).max()
    error = np.abs(exact - fd_h).max()
    assert error < 2 * truncation
    extrapolated = (4 * fd_h - fd_2h) / 3
    assert np.abs(exact - extrapolated).max() < error


# -- the shipped gait (issue 29 item 3) ---------------------------------------------------

def test_the_shipped_gait_is_periodic_and_meets_its_problem_in_the_independent_model(walker):
    """gaits/five_link_walker.json in the independent model: P(x*, u*) = x* (hybridkit's
    1e-8 periodicity), a step of at least 0.3 m at 0.7 m/s, every torque interval inside the
    stance, and over the whole stance (sampled densely, between the NLP's samples too) the
    torso within 0.2 rad of upright, the knees at least 0.05 rad from their stops at 0 and the
    swing foot above the ground (its 2 cm clearance margin ramps at lift-off and landing)."""
    gait = hybridkit.load_gait(ROOT / "gaits" / "five_link_walker.json")
    step = walker.step(gait.x, gait.u, dense=True)
    assert np.abs(step["x_next"] - gait.x).max() < 1e-8
    assert step["step_length"] >= 0.3 - 1e-9
    assert step["t"] > walker.intervals * walker.dt
    torso = knee = swing_mid = np.inf
    for sol, _ in step["segments"]:
        for t in np.linspace(sol.t[0], sol.t[-1], 2000):
            q = sol.sol(t)[:5]
            torso = min(torso, 0.2 - abs(q[0]))
            knee = min(knee, -max(q[2], q[4]) - 0.05)
            if 0.25 * step["t"] < t < 0.75 * step["t"]:
                swing_mid = min(swing_mid, walker.swing(q)[1, 0])
            elif 0.0 < t < step["t"]:
                assert walker.swing(q)[1, 0] > 0.0, f"swing foot at the ground at t = {t}"
    assert torso >= -1e-6 and knee >= -1e-6                  # rad: NLP rows hold 1e-6
    assert swing_mid >= 0.02 - 1e-3                           # m: the clearance, sampled


@pytest.mark.parametrize("perturb", [0.05, -0.05, 0.1, -0.1])
def test_the_shipped_dlqr_brings_the_gait_back_on_the_full_model(perturb):
    """controllers/five_link_walker_dlqr.yaml from x* (1 +- 5 %) and x* (1 +- 10 %), kept on
    the section surface (the swing foot on the ground): settled within 20 steps on the full
    hybrid model, every correction within the motors' 150 N m."""
    from hybridkit.controllers import load_controller
    from hybridkit.results import RunStatus

    gait = hybridkit.load_gait(ROOT / "gaits" / "five_link_walker.json")
    controller = hybridkit.design_controller(
        load_controller(ROOT / "controllers" / "five_link_walker_dlqr.yaml")[0], gait)
    run = hybridkit.run_closed_loop(gait, controller, perturb, 20)
    assert run.status is RunStatus.SETTLED and run.settled_at <= 20
    assert not any("beyond_effort" in entry for entry in run.steps)


def test_the_shipped_pole_placement_brings_the_gait_back_on_the_full_model():
    """controllers/five_link_walker_pole_placement.yaml (designed once, its least-effort
    search takes 10-15 s): the unstable modes (209.5, 11.2, 4.6) placed at 0.5, 0.3, 0.2,
    the stable ones kept, least-effort eigenvectors under a state weight of 1e4. From
    x* (1 + 5 %) and x* (1 - 5 %) it settles in 4 steps on the full model, within the motors'
    150 N m, and the closed loop has the placed poles and the uncontrollable impact-surface
    mode left at 0."""
    import yaml

    from hybridkit.control.closed_loop import settled_for_good
    from hybridkit.controllers import load_controller
    from hybridkit.results import RunStatus

    spec = ROOT / "controllers" / "five_link_walker_pole_placement.yaml"
    gait = hybridkit.load_gait(ROOT / "gaits" / "five_link_walker.json")
    controller = hybridkit.design_controller(load_controller(spec)[0], gait)
    closed = np.linalg.eigvals(controller.A - controller.B @ controller.K)
    poles = np.sort(yaml.safe_load(spec.read_text())["params"]["poles"])
    assert np.abs(closed.imag).max() < 1e-6
    assert np.abs(np.sort(closed.real) - poles).max() < 1e-6
    for perturb in (0.05, -0.05):
        run = hybridkit.run_closed_loop(gait, controller, perturb, 20,
                                        stop_within=settled_for_good(controller))
        assert run.status is RunStatus.SETTLED and run.settled_at <= 4, perturb
        assert not any("beyond_effort" in entry for entry in run.steps)
