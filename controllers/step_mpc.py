"""Nonlinear step-to-step MPC on the full Poincare map (issue 19).

At each section state x(k) the controls of the next H steps are planned on the full hybrid
model,

    min  sum_{j<H} |x_{j+1} - x*|_{W_j}^2 + |u_j - u*|_R^2,   W_j = Q, W_{H-1} = ``terminal``
    s.t. x_0 = x(k),  x_{j+1} = P(x_j, u_j),  |u_j| <= effort,  c(x_j, u_j) >= 0,

by multiple shooting over steps (the states x_1..x_H are unknowns joined by equality rows)
and sequential quadratic programming: each stage is linearised exactly at its guess
(:func:`hybridkit.map.linearize.linearize`, through :meth:`Controller.linearize_at`), the QP
(CasADi's ``conic`` with its active-set ``qrqp``, the interface under ``qpsol``) gives the step, and
the first step's new controls are accepted only if P simulates them without failure (halved
up to ``backtracks`` times otherwise). A QP rather than an equality-constrained least-squares
solve because the effort limits and event margins are inequalities.

``c`` are the event margins ``gait solve`` holds its gait to, with their gradients from the
guards' and resets' own gait-NLP rows (:mod:`hybridkit.events`) at each recorded switch
(along the guard, by the pre-reset sensitivities of ``linearize``): a positive normal force at
the stance start, N falling through zero at take-off, the touchdown impulse pushing and the
foot arriving moving down; and the lifted foot accelerating away from the ground
(:meth:`~hybridkit.simulation.kinematics.Kinematics.normal_acceleration_gradient`). Path clearance has
no gradient here: the simulation's status guards it (the backtracking). The margins are soft
(an L1 penalty ``margin_penalty``), so a QP on a linearisation that cannot meet them all
still gives a step to check.

The terminal cost is ``terminal_weight`` W times S within ``terminal_radius`` r of x*
(e = ||x(k) - x*|| <= r), W (r / e)^2 (at least 1) beyond: near x* a heavy terminal cost makes
the two-step plan nearly deadbeat (rank [B, AB] = 8, so two steps reach x* on the
linearisation), where plain DARE leaves the tail of an LQR whose slowest pole is 0.83 on the
default gait; far from x* a heavy one asks for corrections the map's curvature spoils.
``iterations: 1`` is the real-time iteration (one SQP iteration per step); the shipped spec
runs up to 4, which stop early when the control step is below ``STEP_TOLERANCE`` (the
real-time iteration with the same weights falls from -15 %, docs/controllers.md). The guess
is the previous solution shifted by one step (the last stage under the fallback law); a stage whose
step fails at every guess (shifted, fallback law, u*) is planned on the linearisation at the
fixed point instead, the QP carrying the offset to x. For the first stage that is a
recovery: while its checked step fails, up to ``recovery`` more iterations move its point
half way (else a quarter, an eighth) towards x(k), where a step under the last QP's controls
succeeds. When no checked step is found, the step applies the ``fallback`` law and reports
it; a fall under it is still a fall (the run simulates whatever is applied).

``fallback`` names a linear controller spec (a name in controllers/, ``dlqr``, or a YAML path
relative to the StepMPC spec's folder). Without one, the fallback is a DLQR designed on the
same (A, B) for the robot at hand, its weights by Bryson's rule from the gait and the motors
(:func:`default_fallback_weights`): Q = diag(1 / s_i^2), s_i = max(|x*_i|, the mean |x*| of
its half of x: the coordinates, else the rates), and R = diag(1 / (``FALLBACK_EFFORT_SHARE``
effort_j)^2) with the efforts StepMPC plans within (``max_torque`` included). A deviation of
the state's own size weighs as much as a tenth of a motor's effort: on the biped that gives
Q within 0.5-0.8 on the angles and 0.012 on the rates, as the hand-set controllers/dlqr.yaml;
at the full effort (Bryson's share 1) the loop is slower and the running gait falls from +5 %.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import control
import numpy as np

from hybridkit.errors import SimulationError, SpecError, quoted
from hybridkit.events.base import NlpRows
from hybridkit.gait.shooting import GaitConstraints
from hybridkit.map.linearize import reset_jacobian
from hybridkit.simulation.dynamics import frame_position

from .base import Controller, DesignError, ParameterError, number
from .dlqr import _weight

__all__ = ["StepMPC"]

TERMINAL_RULES = ("dare", "Q")
STEP_TOLERANCE = 1e-3
"""N m: an SQP iteration whose largest control change is below this ends the solve."""
TOWARDS = (0.5, 0.25, 0.125)
"""Recovery: shares of the way from the first stage's point to x tried in turn."""
REGULARISATION = 1e-9
"""Added to the QP Hessian's diagonal (the slacks enter linearly)."""
FALLBACK_EFFORT_SHARE = 0.1
"""The default fallback's control scale: this share of each control's effort limit (Bryson's
rule, module docstring)."""
DEFAULT_FALLBACK = "default_dlqr"
"""The name the run file's ``fallback`` gives the default fallback law."""


@dataclass(frozen=True)
class _EventRows:
    """What a guard's or reset's ``nlp_rows`` reads of the gait NLP: the kinematics, the
    margins (:class:`~hybridkit.gait.shooting.GaitConstraints`) and the system."""

    kinematics: object
    spec: GaitConstraints
    system: object


@dataclass
class _Stage:
    """Step j linearised: x_{j+1} ~ f + A dx + B du, margins g + G [dx; du] >= 0."""

    x: np.ndarray
    u: np.ndarray
    f: np.ndarray
    A: np.ndarray
    B: np.ndarray
    g: np.ndarray
    G: np.ndarray


class StepMPC(Controller):
    """Nonlinear MPC over ``horizon`` steps of the full Poincare map (module docstring).

    Parameters: ``horizon`` H (steps, >= 1), ``Q`` (section state) and ``R`` (torques) as
    DLQR's, ``terminal`` (``dare``: the DLQR cost-to-go S of (A, B, Q, R) on x_H; ``Q``),
    ``terminal_weight`` (its multiplier W near x*) and ``terminal_radius`` (r: W within r
    of x*, W (r / e)^2 beyond, at least 1; null: W everywhere),
    ``iterations`` (SQP iterations per step; 1: real-time iteration), ``recovery`` (further
    iterations while the first step fails at every guess), ``trust_radius``
    (N m, the largest control change of one iteration), ``max_torque`` (N m, tightens the
    URDF's effort limits), ``margin_penalty`` (weight of the event margins' violation),
    ``lift_acceleration`` (m/s^2, the lifted foot's least acceleration away from the
    ground; default g), ``backtracks`` (halvings of a step that fails), ``fallback`` (a
    linear controller spec: a name in controllers/ or a path relative to the spec's folder;
    none or null: a DLQR of the map by Bryson's rule, module docstring), ``deadline`` (s of
    wall time per step, null: none: no SQP iteration starts once it has passed, one under way finishes,
    and the best checked plan so far is applied, else the fallback law; each step reports
    ``deadline_hit``, whether it stopped one; the shipped spec has none, so that runs are the
    same on any machine).
    """

    NEEDS_MAP = True
    PARAMETERS = ("horizon", "Q", "R", "terminal", "terminal_weight", "terminal_radius",
                  "iterations", "recovery", "trust_radius",
                  "max_torque", "margin_penalty", "lift_acceleration", "backtracks", "fallback",
                  "deadline")

    @classmethod
    def check_params(cls, params, n=None, m=None):
        number(params, "horizon", 2, integer=True, low=1, high=11)
        _weight(params.get("Q", 1.0), n, "Q", positive=False)
        _weight(params.get("R", 1e-4), m, "R", positive=True)
        if params.get("terminal", "dare") not in TERMINAL_RULES:
            raise ParameterError("terminal", f"expected one of {', '.join(TERMINAL_RULES)}, "
                                 f"got {quoted(params['terminal'])}")
        if number(params, "terminal_weight", 1.0, low=0.0) <= 0.0:
            raise ParameterError("terminal_weight", "expected a positive number, got 0")
        if params.get("terminal_radius") is not None:
            number(params, "terminal_radius", None, low=0.0)
        number(params, "iterations", 1, integer=True, low=1, high=101)
        number(params, "recovery", 6, integer=True, low=0, high=101)
        if number(params, "trust_radius", 100.0, low=0.0) <= 0.0:
            raise ParameterError("trust_radius", "expected a positive number (N m), got 0")
        if params.get("max_torque") is not None and number(params, "max_torque", None, low=0.0) <= 0:
            raise ParameterError("max_torque", "expected a positive number (N m) or null, got 0")
        number(params, "margin_penalty", 1e3, low=0.0)
        if params.get("lift_acceleration") is not None:
            number(params, "lift_acceleration", None, low=0.0)
        number(params, "backtracks", 3, integer=True, low=0, high=31)
        if params.get("fallback") is not None:
            _fallback_law(params["fallback"], n, m, folder=_spec_folder())
        if params.get("deadline") is not None:
            number(params, "deadline", None, low=0.0)

    def __init__(self, **params):
        super().__init__(**params)
        self.spec_folder = _spec_folder()
        """The folder a relative ``fallback`` path is read from: the spec's when loaded from
        one (:func:`~hybridkit.controllers.load_controller`), else None (the current
        directory)."""

    def attach(self, x_star, u_star, A, B, *, pmap=None):
        """:meth:`Controller.attach`, a relative ``fallback`` read from :attr:`spec_folder`."""
        from . import _in_spec_folder

        if pmap is not None and any(m.law is not None for m in pmap.system.modes.values()):
            raise DesignError("StepMPC plans with the controls as the motors' torques; a "
                              "graph with a control law in a mode is not supported")
        with _in_spec_folder(self.spec_folder):
            return super().attach(x_star, u_star, A, B, pmap=pmap)

    # -- design -----------------------------------------------------------------------
    def design(self, A, B):
        n, m = B.shape
        p = self.params
        self.horizon = p.get("horizon", 2)
        self.Q = _weight(p.get("Q", 1.0), n, "Q", positive=False)
        self.R = _weight(p.get("R", 1e-4), m, "R", positive=True)
        self.terminal = self.Q
        if p.get("terminal", "dare") == "dare":
            try:
                self.terminal = np.asarray(control.dlqr(A, B, self.Q, self.R)[1])
            except (ValueError, np.linalg.LinAlgError) as exc:
                raise DesignError(f"StepMPC: terminal cost (DARE) failed: {exc}") from None
        self.effort = self.pmap.system.control_efforts(p.get("max_torque"))   # N m per control
        self.fallback_name, self.fallback = self._fallback()
        system = self.pmap.system
        self.events = _EventRows(self.pmap.simulator.kinematics, GaitConstraints(), system)
        lift = p.get("lift_acceleration")
        self.lift_acceleration = system.gravity if lift is None else float(lift)
        self.fixed_point = self._linearised(self.x_star, self.u_star)
        if self.fixed_point is None:
            raise DesignError("StepMPC: the gait's own step fails at (x*, u*)")
        self._solvers = {}
        self.reset()

    def _fallback(self):
        """(name, designed controller) of the fallback: the spec's (its file stem), else the
        default DLQR (:data:`DEFAULT_FALLBACK`, :func:`default_fallback_weights`)."""
        from .dlqr import DLQR

        value = self.params.get("fallback")
        if value is None:
            q, r = default_fallback_weights(self.x_star, self.u_star, self.effort)
            law = DLQR(Q=[float(a) for a in q], R=[float(a) for a in r])
            try:
                law.attach(self.x_star, self.u_star, self.A, self.B)
            except DesignError as exc:
                raise DesignError(f"StepMPC: the default fallback (a DLQR by Bryson's rule; "
                                  f"name a linear spec as fallback:) failed: {exc}") from None
            return DEFAULT_FALLBACK, law
        path, law = _fallback_law(value, len(self.x_star), len(self.u_star),
                                  folder=self.spec_folder)
        law.attach(self.x_star, self.u_star, self.A, self.B)
        return path.stem, law

    def spec_inputs(self) -> dict:
        """The fallback spec and the files it refers to (none for the default fallback)."""
        from . import controller_inputs

        if self.params.get("fallback") is None:
            return {}
        path, law = _fallback_law(self.params["fallback"], folder=self.spec_folder)
        return controller_inputs(path, law, "the StepMPC fallback spec")

    def describe(self) -> dict:
        """The base description and, once designed, the fallback law's (``name`` as the run
        file's ``fallback`` gives it; the default's Q and R diagonals among its params)."""
        out = super().describe()
        if getattr(self, "fallback", None) is not None:
            out["fallback"] = {"name": self.fallback_name} | self.fallback.describe()
        return out

    def reset(self) -> None:
        super().reset()
        self._warm = None           # (states x_1..x_H, controls u_0..u_{H-1}) of the last plan
        self._report = {}
        self._weight_now = 1.0      # the terminal cost's multiplier at this step

    # -- the control law --------------------------------------------------------------
    def control(self, k, x):
        clock = _Clock()
        self._deadline_cut = False
        x = np.asarray(x, dtype=float)
        self._weight_now = self._terminal_scale(x)
        stages = self._stages(self._initial_plan(x, clock), clock)
        found, iterations = self._iterate(x, stages, clock)
        if found is None:
            return self._fall_back(k, x, iterations, clock)
        plan, result = found
        self._warm = plan
        self._report = {"iterations": iterations, "fallback": None,
                        "predicted_next_state": [float(a) for a in result.x_next],
                        "seconds_by_part": clock.parts(), **self._deadline_report(clock)}
        return plan[1][0]

    def _past_deadline(self, clock) -> bool:
        deadline = self.params.get("deadline")
        return deadline is not None and clock.elapsed() >= deadline

    def _deadline_report(self, clock) -> dict:
        """{"deadline_hit": whether the deadline stopped an iteration from starting} when the
        spec sets a deadline, else nothing."""
        if self.params.get("deadline") is None:
            return {}
        return {"deadline_hit": self._deadline_cut}

    def _iterate(self, x, stages, clock):
        """((plan, first step's result) or None, QP iterations): ``iterations`` SQP
        iterations; while the first stage is linearised away from x (every guess failed
        there), up to ``recovery`` more, each moving its point half way towards x."""
        budget = self.params.get("iterations", 1)
        recovery = self.params.get("recovery", 6)
        found, done = None, 0
        while done < budget + (recovery if not np.array_equal(stages[0].x, x) else 0):
            if self._past_deadline(clock):
                self._deadline_cut = True
                break
            step = self._solve(x, stages, clock)
            done += 1
            if step is None:
                return None, done
            at_x = np.array_equal(stages[0].x, x)
            trial = self._line_search(x, stages, step, clock, tries=None if at_x else 1)
            if trial is not None:
                plan, result, size = trial
                found = (plan, result)
                if done >= budget or size < STEP_TOLERANCE:
                    break
                stages = self._stages(plan, clock)
            elif at_x:
                break
            else:
                nearer = self._towards(x, stages[0], stages[0].u + step[0][0], clock)
                if nearer is None:
                    break
                stages[0] = nearer
        return found, done

    def step_report(self) -> dict:
        return dict(self._report)

    def _terminal_scale(self, x) -> float:
        """The terminal cost's multiplier at x: ``terminal_weight`` W within
        ``terminal_radius`` r of x* (e = ||x - x*||), beyond it W (r / e)^2, at least 1."""
        weight, radius = float(self.params.get("terminal_weight", 1.0)), self.params.get("terminal_radius")
        error = float(np.linalg.norm(x - self.x_star))
        if radius is None or error <= radius:
            return weight
        return max(1.0, weight * (radius / error) ** 2) if weight > 1.0 else weight

    def _fall_back(self, k, x, iterations, clock):
        """The fallback law's controls for this step, reported (its predicted state too:
        None when the step fails)."""
        u = np.asarray(self.fallback.control(k, x), dtype=float)
        with clock("check"):
            result = self.predict(x, u)
        self._warm = None
        self._report = {"iterations": iterations, "fallback": self.fallback_name,
                        "predicted_next_state": (None if not result.ok else
                                                 [float(a) for a in result.x_next]),
                        "seconds_by_part": clock.parts(), **self._deadline_report(clock)}
        return u

    # -- plan, stages -----------------------------------------------------------------
    def _law(self, x) -> np.ndarray:
        return np.clip(self.fallback.control(0, x), -self.effort, self.effort)

    def _initial_plan(self, x, clock):
        """(states x_0..x_H, controls u_0..u_{H-1}): the last plan shifted by one step, the
        new last control by the fallback law; without one, a rollout of that law (linear
        prediction about the fixed point where the step fails)."""
        x = np.asarray(x, dtype=float)
        if self._warm is not None:
            states, controls = self._warm
            controls = list(controls[1:]) + [self._law(states[-1])]
            return [x] + list(states[2:]) + [states[-1]], controls
        states, controls = [x], []
        for _ in range(self.horizon):
            u = self._law(states[-1])
            with clock("check"):
                result = self.predict(states[-1], u)
            controls.append(u)
            states.append(result.x_next if result.ok else self._linear(states[-1], u))
        return states, controls

    def _linear(self, x, u) -> np.ndarray:
        return self.x_star + self.A @ (x - self.x_star) + self.B @ (u - self.u_star)

    def _stages(self, plan, clock) -> list[_Stage]:
        """Each step of the plan linearised at its guess (the shifted control, else the
        fallback law, else u*), or at the fixed point when all three fail (the stage's
        ``x`` is then not the plan's state: the QP carries the offset)."""
        states, controls = plan
        stages = []
        for x, u in zip(states[:-1], controls):
            stage, tried = None, []
            for guess in (u, self._law(x), np.clip(self.u_star, -self.effort, self.effort)):
                if stage is None and not any(np.array_equal(guess, t) for t in tried):
                    tried.append(guess)
                    stage = self._linearised(x, guess, clock)
            stages.append(stage if stage is not None else self.fixed_point)
        return stages

    def _linearised(self, x, u, clock=None) -> _Stage | None:
        """The stage at (x, u): exact (A, B) and the event margins; None if the step fails."""
        clock = clock or _Clock()
        with clock("linearize"):
            try:
                lin = self.linearize_at(x, u)
            except SimulationError:
                return None
        with clock("margins"):
            g, G = self._margins(x, u, lin)
        return _Stage(np.asarray(x, float), np.asarray(u, float), lin.result.x_next,
                      lin.A, lin.B, g, G)

    def _towards(self, x, stage, u, clock) -> _Stage | None:
        """Recovery when the first step fails at every guess: the stage linearised at a
        point between stage.x and x (half way, else a quarter, an eighth) under u or the
        fallback law there, the first whose step succeeds; None if none does."""
        for share in TOWARDS:
            point = stage.x + share * (x - stage.x)
            for guess in (u, self._law(point)):
                nearer = self._linearised(point, np.clip(guess, -self.effort, self.effort), clock)
                if nearer is not None:
                    return nearer
        return None

    # -- event margins ----------------------------------------------------------------
    def _margins(self, x, u, lin):
        """Margin rows g >= 0 and their gradients G in [x, u] (module docstring)."""
        system, sim = self.pmap.system, self.pmap.simulator
        n, m = len(x), len(u)
        entry, d_entry = self._entry_force(x, u)
        g, G = [entry], [d_entry]
        for record, jac in zip(lin.result.transitions, lin.events):
            transition = system.transition(record.source, record.target)
            dyn = sim.dynamics[record.source]
            y_end = np.concatenate((record.q_before, record.v_before))
            rows = NlpRows()
            if not record.at_switch:
                torque, du = self._active_torque(record.source, u, record.time, n, m, lin)
                transition.guard.nlp_rows(self.events, dyn, y_end, jac, torque, du, rows)
            for reset in transition.resets:
                reset.nlp_rows(self.events, y_end, jac, rows, nominal=False)
            g += rows.ineq
            G += rows.dineq
            if dyn.contact_frame is not None and sim.dynamics[record.target].contact_frame is None:
                value, grad = self._lift_off(record, transition, jac, u, n, m)
                g.append(value)
                G.append(grad)
        return np.array(g, dtype=float), np.array(G, dtype=float).reshape(len(g), n + m)

    def _entry_force(self, x, u):
        """Normal force at the stance start minus the least one, in body weights."""
        system, sim = self.pmap.system, self.pmap.simulator
        mode = system.section.mode
        dyn, kin = sim.dynamics[mode], sim.kinematics
        q, v = self.pmap.section_map.to_full(x)
        dyn.set_anchor(frame_position(sim.model, sim.data,
                                      system.robot.frame_id(dyn.contact_frame), q))
        dy = np.hstack((self.pmap.section_map.tangent(x), np.zeros((2 * sim.nq, len(u)))))
        torque, du = self._interval_torque(mode, u, 0, len(x))
        lam, dlam = kin.reaction(dyn, np.concatenate((q, v)), torque, dy, du)
        weight = system.robot.total_mass * system.gravity
        least = self.events.spec.min_normal_force
        return (kin.normal @ lam - least) / weight, kin.normal @ dlam / weight

    def _interval_torque(self, mode, u, interval, n):
        """Motor torques of ``mode``'s interval and their derivative in [x, u]."""
        system = self.pmap.system
        phase, sl = system.phase(mode)
        motors = len(system.motors)
        du = np.zeros((motors, n + len(u)))
        if phase is None:
            return np.zeros(motors), du
        cols = n + sl.start + interval * motors + np.arange(motors)
        du[np.arange(motors), cols] = 1.0
        return u[cols - n], du

    def _active_torque(self, mode, u, event_time, n, m, lin):
        """The torques active at ``mode``'s event (its interval from the mode's start)."""
        phase, _ = self.pmap.system.phase(mode)
        start = 0.0
        for record in lin.result.transitions:
            if record.source == mode:
                break
            start = record.time
        interval = 0
        if phase is not None and phase.dt is not None:
            interval = min(int(np.floor((event_time - start) / phase.dt)), phase.intervals - 1)
        return self._interval_torque(mode, u, interval, n)

    def _lift_off(self, record, transition, jac, u, n, m):
        """The released foot's acceleration away from the ground just after take-off, less
        ``lift_acceleration``, in g (the gait NLP's lift row)."""
        sim, system = self.pmap.simulator, self.pmap.system
        frame = sim.dynamics[record.source].contact_frame
        _, _, r_y = reset_jacobian(sim, transition, record.q_before, record.v_before)
        y = np.concatenate((record.q_after, record.v_after))
        torque, du = self._interval_torque(record.target, u, 0, n)
        acc, dacc_dy, dacc_du = sim.kinematics.normal_acceleration_gradient(
            sim.dynamics[record.target], frame, y, torque)
        grad = dacc_dy @ (r_y @ jac) + dacc_du @ du
        return (acc - self.lift_acceleration) / system.gravity, grad / system.gravity

    # -- the QP -----------------------------------------------------------------------
    def _solve(self, x, stages, clock):
        """(du_j, dx_{j+1}) of the QP on the linearised stages from x, or None if it fails.

        The unknowns are deviations from the stages' points (x_j, u_j); the first stage's
        state deviation is the fixed x - x_0 (zero unless the stage is linearised elsewhere).
        """
        n, m = self.B.shape
        h = len(stages)
        rows = [len(s.g) for s in stages]
        nd = h * (m + n) + sum(rows)
        hess, grad = np.zeros((nd, nd)), np.zeros(nd)
        lbx, ubx = np.full(nd, -np.inf), np.full(nd, np.inf)
        a_eq, b_eq, a_in, b_in = [], [], [], []
        trust = self.params.get("trust_radius", 100.0)
        penalty = self.params.get("margin_penalty", 1e3)
        slack = h * (m + n)
        next_states = [s.x for s in stages[1:]] + [stages[-1].f]
        offset = x - stages[0].x
        for j, stage in enumerate(stages):
            iu, ix = j * m + np.arange(m), h * m + j * n + np.arange(n)
            ip = None if j == 0 else h * m + (j - 1) * n + np.arange(n)
            weight = self._weight_now * self.terminal if j == h - 1 else self.Q
            hess[np.ix_(iu, iu)] += 2 * self.R
            grad[iu] += 2 * self.R @ (stage.u - self.u_star)
            hess[np.ix_(ix, ix)] += 2 * weight
            grad[ix] += 2 * weight @ (next_states[j] - self.x_star)
            lbx[iu], ubx[iu] = _control_box(self.effort, stage.u, trust)
            row = np.zeros((n, nd))                # dx_{j+1} - A dx_j - B du_j = f - x_{j+1}
            row[:, ix] = np.eye(n)
            row[:, iu] = -stage.B
            block = np.zeros((rows[j], nd))        # g + Gx dx_j + Gu du_j + t >= 0
            block[:, iu] = stage.G[:, n:]
            known = np.zeros(n) if ip is not None else offset
            if ip is not None:
                row[:, ip] = -stage.A
                block[:, ip] = stage.G[:, :n]
            a_eq.append(row)
            b_eq.append(stage.f - next_states[j] + stage.A @ known)
            it = slack + sum(rows[:j]) + np.arange(rows[j])
            block[np.arange(rows[j]), it] = 1.0
            grad[it] = penalty
            lbx[it] = 0.0
            a_in.append(block)
            b_in.append(-stage.g - stage.G[:, :n] @ known)
        hess += REGULARISATION * np.eye(nd)
        a = np.vstack(a_eq + a_in)
        lba = np.concatenate(b_eq + b_in)
        uba = np.concatenate(b_eq + [np.full(len(b), np.inf) for b in b_in])
        with clock("qp"):
            solver = self._solver(hess.shape, a.shape)
            try:
                out = solver(h=ca.DM(hess), g=ca.DM(grad), a=ca.DM(a), lba=lba, uba=uba,
                             lbx=lbx, ubx=ubx)
            except RuntimeError:                 # CasADi refuses an ill-posed QP
                return None
            ok = solver.stats()["success"]
        z = np.asarray(out["x"]).ravel()
        if not ok or not np.all(np.isfinite(z)):
            return None
        return ([z[j * m:(j + 1) * m] for j in range(h)],
                [z[h * m + j * n: h * m + (j + 1) * n] for j in range(h)])

    def _solver(self, h_shape, a_shape):
        """CasADi's active-set QP solver (qrqp) for dense QPs of these shapes, built once per
        shape (qpOASES prints a banner on the first solve)."""
        key = (h_shape, a_shape)
        if key not in self._solvers:
            self._solvers[key] = ca.conic("step_mpc", "qrqp",
                                          {"h": ca.Sparsity.dense(*h_shape),
                                           "a": ca.Sparsity.dense(*a_shape)},
                                          {"print_iter": False, "print_header": False,
                                           "print_info": False, "error_on_fail": False})
        return self._solvers[key]

    def _line_search(self, x, stages, step, clock, tries=None):
        """(plan, first step's result, control step size) with the first step from x checked
        on the full model, the QP step halved up to ``backtracks`` times (``tries`` checks
        if given); None if all fail."""
        states = [s.x for s in stages[1:]] + [stages[-1].f]
        du, dx = step
        alpha = 1.0
        for _ in range(tries or self.params.get("backtracks", 3) + 1):
            controls = [np.clip(s.u + alpha * d, -self.effort, self.effort)
                        for s, d in zip(stages, du)]
            with clock("check"):
                result = self.predict(x, controls[0])
            if result.ok:
                plan = ([x, result.x_next] + [s + alpha * d for s, d in zip(states[1:], dx[1:])],
                        controls)
                return plan, result, alpha * max(float(np.max(np.abs(d))) for d in du)
            alpha /= 2
        return None


class _Clock:
    """Wall time per part of a control call (``with clock("qp"): ...``)."""

    def __init__(self):
        self.seconds = {}
        self._part = None
        self._created = time.perf_counter()

    def elapsed(self) -> float:
        """Wall time (s) since the control call began."""
        return time.perf_counter() - self._created

    def __call__(self, part):
        self._part = part
        return self

    def __enter__(self):
        self._started = time.perf_counter()

    def __exit__(self, *exc):
        self.seconds[self._part] = self.seconds.get(self._part, 0.0) + time.perf_counter() - self._started

    def parts(self) -> dict:
        return {k: float(v) for k, v in self.seconds.items()}


def _control_box(effort, u, trust):
    """Bounds on du: u + du within the effort limits, |du| <= trust unless reaching the
    limits from a u beyond them needs more."""
    low, high = -effort - u, effort - u
    return np.maximum(low, np.minimum(-trust, high)), np.minimum(high, np.maximum(trust, low))


def default_fallback_weights(x_star, u_star, effort) -> tuple[np.ndarray, np.ndarray]:
    """(diag Q, diag R) of the default fallback DLQR by Bryson's rule (module docstring):
    Q_i = 1 / s_i^2 with s_i = max(|x*_i|, the mean |x*| over x*'s half holding i: the section
    coordinates, else their rates; 1 where that half is all zero); R_j = 1 / (FALLBACK_EFFORT_SHARE
    effort_j)^2, for a control without an effort limit (inf) its scale as the states' from u*."""
    x_star, u_star = np.abs(np.asarray(x_star, float)), np.abs(np.asarray(u_star, float))
    effort = np.asarray(effort, float)
    half = len(x_star) // 2
    scale = np.concatenate([_magnitudes(part) for part in (x_star[:half], x_star[half:])])
    control = np.where(np.isfinite(effort), FALLBACK_EFFORT_SHARE * effort, _magnitudes(u_star))
    return 1.0 / scale ** 2, 1.0 / control ** 2


def _magnitudes(values: np.ndarray) -> np.ndarray:
    """Each of ``values`` (non-negative), at least their mean; 1 where all are zero."""
    mean = float(np.mean(values)) if len(values) else 0.0
    return np.maximum(values, mean) if mean > 0.0 else np.ones_like(values)


def _spec_folder() -> Path | None:
    """The folder of the spec being loaded (:func:`~hybridkit.controllers.load_controller`),
    else None."""
    from . import _SPEC_FOLDER

    return _SPEC_FOLDER.get()


def _fallback_law(value, n: int | None = None, m: int | None = None, *,
                  folder: Path | None = None) -> tuple[Path, Controller]:
    """(path, loaded law) of the fallback spec (:func:`_fallback_path`, relative to
    ``folder``), read and checked as any spec is (its sizes against ``n`` states and ``m``
    controls when given), a law that does not plan on the map; ParameterError on
    ``fallback`` with the spec's own error."""
    from . import _read_spec, load_controller

    path = _fallback_path(value, folder)
    try:
        cls = _read_spec(path)[3]
        if cls.NEEDS_MAP:
            raise ParameterError("fallback", f"expected a law that does not plan on the map, "
                                 f"got {cls.__name__} ({path})")
        law, _ = load_controller(path, n_state=n, n_controls=m)
    except SpecError as exc:
        raise ParameterError("fallback", f"the fallback spec is refused: {exc}") from exc
    return path, law


def _fallback_path(value, folder: Path | None = None) -> Path:
    """The fallback spec: a name of a spec in controllers/ (``dlqr``: no .yaml/.yml suffix)
    or a path to one, relative to ``folder`` (the StepMPC spec's; None: the current
    directory)."""
    if not isinstance(value, str) or not value:
        raise ParameterError("fallback", f"expected a controller spec name or path (or null: "
                             f"the default DLQR), got {quoted(value)}")
    path = Path(value)
    if path.suffix not in (".yaml", ".yml"):
        path = Path(__file__).parent / f"{value}.yaml"
        missing = f"no file {value}.yaml in controllers/"
    else:
        path = path if folder is None else Path(folder) / path
        missing = f"no file {value}" + ("" if folder is None or Path(value).is_absolute() else
                                        f" (relative to the spec's folder {folder})")
    if not path.is_file():
        raise ParameterError("fallback", f"expected a controller spec (a name in controllers/ "
                             f"or a YAML path), got {quoted(value)}: {missing}")
    return path
