"""Gait optimisation: minimum-COT fixed points (x*, u*) with CasADi's IPOPT (paper 3.2); the
objective can be another (``GaitConstraints.objective``: integrated squared torque, a weighted
sum, a regulariser), the feasibility stage has none.

The NLP is :class:`~hybridkit.gait.shooting.MultipleShooting`; CasADi sees it through two
``casadi.Callback`` objects (constraints and objective) whose Jacobians are the exact ones of
the shooting formulation (no CasADi finite differences); the Hessian is IPOPT's limited-memory
quasi-Newton approximation. A cold start draws random touchdown states and torques until the
event-driven simulator completes a step, solves from there, and keeps the best of several
starts (multi-start). Each converged point is polished by Newton's method on P(x, u) = x
(exact A, B; minimum-norm steps that keep the speed) and confirmed by an event-driven
re-simulation, which also checks the event order.
"""

from __future__ import annotations

import sys
import time
from dataclasses import replace

import casadi as ca
import numpy as np

from ..errors import SimulationError
from ..laws.nominal import only_nominal_laws, without_laws
from ..map.linearize import linearize
from ..map.newton import damped_newton
from ..map.poincare import PoincareMap
from ..map.starts import random_start
from ..model.graph import HybridSystem
from ..results import FixedPoint, RobustRound
from ..simulation.simulate import Tolerances
from .shooting import GaitConstraints, MultipleShooting
from .verify import PERIODIC_RESIDUAL, between_samples_violations, bound_violations

__all__ = ["solve_gait", "polish_fixed_point"]

POLISH_VIOLATION = 1e-4
"""Largest constraint violation (scaled units) of an IPOPT point that Newton polishing may fix."""
REFINEMENTS = 3
"""Times the path samples are refined (and the COT stage re-run) when a dense check finds a
constraint broken between samples."""
WARM_VIOLATION = 1e-6
"""A start this close to feasible goes straight to the minimum-COT stage."""
SETTLE_STEPS = 40
"""Steps of the map that a cold start of a system without controls follows first."""
FEASIBLE_VIOLATION = 1e-7
"""An IPOPT iterate this close to feasible (scaled units) counts as a gait candidate."""
FLAT_OBJECTIVE = 1e-7
"""With ``flat_iterations`` N (SolveMonitor, ``gait solve --stop-when-flat N``): a stage stops
once N iterations near the feasible set (FLAT_VIOLATION) have not lowered the best feasible
objective by this fraction."""
FLAT_VIOLATION = 1e-4
"""An iterate further than this from feasibility (scaled units) is IPOPT exploring: the count
of flat iterations starts again after it."""
PROGRESS_SECONDS = 10.0
"""Seconds between two progress lines inside one IPOPT run."""


class _Jacobian(ca.Callback):
    def __init__(self, name, problem, key, n_out):
        ca.Callback.__init__(self)
        self.problem, self.key, self.n_out_ = problem, key, n_out
        self.construct(name, {})

    def get_n_in(self):
        return 2

    def get_n_out(self):
        return 1

    def get_sparsity_in(self, i):
        return ca.Sparsity.dense(self.problem.nz, 1) if i == 0 else ca.Sparsity.dense(self.n_out_, 1)

    def get_sparsity_out(self, i):
        return ca.Sparsity.dense(self.n_out_, self.problem.nz)

    def eval(self, arg):
        return [self.problem.jacobian(self.key, np.array(arg[0]).ravel())]


class _Function(ca.Callback):
    def __init__(self, name, problem, key, n_out):
        ca.Callback.__init__(self)
        self.problem, self.key, self.n_out_ = problem, key, n_out
        self.construct(name, {})

    def get_n_in(self):
        return 1

    def get_n_out(self):
        return 1

    def get_sparsity_in(self, i):
        return ca.Sparsity.dense(self.problem.nz, 1)

    def get_sparsity_out(self, i):
        return ca.Sparsity.dense(self.n_out_, 1)

    def eval(self, arg):
        return [self.problem.value(self.key, np.array(arg[0]).ravel())]

    def has_jacobian(self):
        return True

    def get_jacobian(self, name, inames, onames, opts):
        self._jac = _Jacobian(name, self.problem, self.key, self.n_out_)
        return self._jac


class _CasadiProblem:
    """Adapter: f (objective) and g = [g_eq; g_in] for CasADi in scaled unknowns zeta = z / s.

    A failed evaluation (a phase that cannot be integrated) returns NaN, which makes IPOPT
    shorten its step instead of aborting. Every evaluated point within ``FEASIBLE_VIOLATION``
    of feasibility is a candidate: ``best_feasible`` keeps the one with the least objective, so
    a run that stops on its iteration limit still returns the best gait it passed through.
    """

    def __init__(self, shooting: MultipleShooting):
        self.shooting = shooting
        self.nz = shooting.nz
        self.scale = shooting.scales()
        self.evaluations = 0
        self.n_out = None
        self.best_feasible: tuple[float, np.ndarray] | None = None
        self.failure: str | None = None

    def _eval(self, zeta):
        self.evaluations += 1
        z = zeta * self.scale
        try:
            e = self.shooting.evaluate(z)
        except (SimulationError, np.linalg.LinAlgError, ValueError) as exc:
            self.failure = str(exc)
            return None
        if not (np.all(np.isfinite(e["g_eq"])) and np.all(np.isfinite(e["g_in"]))):
            self.failure = worst_constraint(e)
        if (_violation_of(e) <= FEASIBLE_VIOLATION
                and (self.best_feasible is None or e["f"] < self.best_feasible[0])):
            self.best_feasible = (float(e["f"]), z.copy())
        return e

    def value(self, key, zeta):
        e = self._eval(zeta)
        if e is None:
            return np.full(1 if key == "f" else self.n_out, np.nan)
        return np.array([e["f"]]) if key == "f" else np.concatenate((e["g_eq"], e["g_in"]))

    def jacobian(self, key, zeta):
        e = self._eval(zeta)
        if e is None:
            return np.full((1 if key == "f" else self.n_out, self.nz), np.nan)
        jac = e["df"][None, :] if key == "f" else np.vstack((e["dg_eq"], e["dg_in"]))
        return jac * self.scale


class SolveMonitor:
    """What a solve tells its user: a progress line per IPOPT stage (and every
    PROGRESS_SECONDS within one: iteration, constraint violation, objective, elapsed), IPOPT's
    own output with ``verbose``, and a wall-time limit per start (``time_limit`` s, None:
    none) that each stage's IPOPT run gets what is left of (``ipopt.max_wall_time``). With
    ``flat_iterations`` N a stage stops once N iterates in a row, each within FLAT_VIOLATION of
    feasibility, have not lowered the objective of its best feasible point (within
    FEASIBLE_VIOLATION: what the stage returns unless it converges) by FLAT_OBJECTIVE: the
    objective has stopped moving while IPOPT's dual
    infeasibility, not smooth where a motor's rate crosses zero, keeps it from declaring
    convergence."""

    def __init__(self, progress, *, verbose: bool = False, time_limit: float | None = None,
                 flat_iterations: int | None = None):
        self.progress, self.verbose, self.time_limit = progress, verbose, time_limit
        self.flat_iterations = flat_iterations
        self.started = time.perf_counter()

    def start(self) -> None:
        """A new start: its clock and time limit begin now."""
        self.started = time.perf_counter()

    @property
    def elapsed(self) -> float:
        return time.perf_counter() - self.started

    def remaining(self) -> float | None:
        return None if self.time_limit is None else self.time_limit - self.elapsed


class _Iterations(ca.Callback):
    """IPOPT's iteration callback: a progress line every PROGRESS_SECONDS; with the monitor's
    ``flat_iterations`` it stops IPOPT on a flat objective (``stopped_flat``)."""

    def __init__(self, name, nz, ng, n_eq, monitor: SolveMonitor, stage: str,
                 problem: "_CasadiProblem"):
        ca.Callback.__init__(self)
        self.nz, self.ng, self.n_eq = nz, ng, n_eq
        self.monitor, self.stage, self.problem = monitor, stage, problem
        self.iteration, self.last = 0, time.perf_counter()
        self.improved = (0, np.inf)          # (iteration, best feasible objective) at the last
        self.stopped_flat = False            # improvement by FLAT_OBJECTIVE or exploration
        self.construct(name, {})

    def get_n_in(self):
        return ca.nlpsol_n_out()

    def get_n_out(self):
        return 1

    def get_name_in(self, i):
        return ca.nlpsol_out(i)

    def get_name_out(self, i):
        return "ret"

    def get_sparsity_in(self, i):
        name = ca.nlpsol_out(i)
        size = {"f": 1, "x": self.nz, "lam_x": self.nz, "g": self.ng, "lam_g": self.ng}
        return ca.Sparsity.dense(size[name], 1) if name in size else ca.Sparsity(0, 0)

    def eval(self, arg):
        self.iteration += 1
        now = time.perf_counter()
        g = np.array(arg[2]).ravel()
        violation = max(np.max(np.abs(g[:self.n_eq]), initial=0.0),
                        -min(0.0, np.min(g[self.n_eq:], initial=0.0)))
        f = float(np.array(arg[1]).ravel()[0])
        if now - self.last >= PROGRESS_SECONDS:
            self.last = now
            self.monitor.progress(f"  {self.stage}: iteration {self.iteration}, constraint "
                                  f"violation {violation:.2e}, objective {f:.4g}, "
                                  f"{self.monitor.elapsed:.0f} s")
        n, best = self.monitor.flat_iterations, self.problem.best_feasible
        if n is None or best is None:
            return [0]
        if (best[0] < self.improved[1] - FLAT_OBJECTIVE * abs(best[0])
                or violation > FLAT_VIOLATION):
            self.improved = (self.iteration, min(best[0], self.improved[1]))
        if self.iteration - self.improved[0] >= n:
            self.stopped_flat = True
            return [1]                                  # IPOPT: User_Requested_Stop
        return [0]


def worst_constraint(e: dict) -> str:
    """The most violated row of one evaluation of the shooting NLP: its label and value (the
    first non-finite row, if any, is named as such)."""
    values = np.concatenate((e["g_eq"], e["g_in"]))
    labels = list(e["eq_labels"]) + list(e["in_labels"])
    bad = np.flatnonzero(~np.isfinite(values))
    if bad.size:
        return f"{labels[bad[0]]} is not finite"
    n_eq = len(e["g_eq"])
    violation = np.concatenate((np.abs(values[:n_eq]), np.maximum(0.0, -values[n_eq:])))
    if not np.any(violation > 0.0):
        return "none violated"
    i = int(np.argmax(violation))
    return f"{labels[i]}: {values[i]:.3g}"


def _jittered(pmap: PoincareMap, initial, jitter: float, rng, tries: int = 50):
    """(x, u) scaled entry by entry by 1 + jitter N(0, 1), such that one step completes."""
    x0, u0 = (np.asarray(a, dtype=float) for a in initial)
    for _ in range(tries):
        x = x0 * (1.0 + jitter * rng.normal(size=x0.shape))
        u = u0 * (1.0 + jitter * rng.normal(size=u0.shape))
        if pmap(x, u).ok:
            return x, u
    return x0, u0


def polish_fixed_point(pmap: PoincareMap, x: np.ndarray, u: np.ndarray,
                       speed: float | None, iterations: int = 8, target: float = 1e-11):
    """Newton on P(x, u) - x = 0 (and speed(x) = V) with minimum-norm steps in (x, u).

    A step is halved (up to five times) until the step completes and the residual falls;
    otherwise the point is returned as it is, so polishing never makes a gait worse.
    """
    def section_speed(x):
        return pmap.simulator.kinematics.com_speed_gradient(pmap.section_map, x)
    n = len(x)

    def residual(z):
        r = pmap(z[:n], z[n:])
        if not r.ok:
            return None
        res = r.x_next - z[:n]
        if speed is not None:
            res = np.concatenate((res, [section_speed(z[:n])[0] - speed]))
        return res

    def jacobian(z):
        lin = linearize(pmap, z[:n], z[n:])
        jac = np.hstack((lin.A - np.eye(n), lin.B))
        if speed is not None:
            jac = np.vstack((jac, np.concatenate((section_speed(z[:n])[1],
                                                  np.zeros(len(z) - n)))))
        return jac

    z, _, _ = damped_newton(residual, jacobian, np.concatenate((x, u)), iterations, target)
    return z[:n], z[n:]


def solve_gait(system: HybridSystem, constraints: GaitConstraints = GaitConstraints(), *,
               starts: int = 8, seed: int = 0, initial: tuple | None = None,
               max_iter: int = 400, tolerances: Tolerances = Tolerances(),
               progress=None, accept=None, jitter: float = 0.0,
               robust_gain=None, robust_rounds: int = 4, verbose: bool = False,
               time_limit: float | None = None, robust_from_start: bool = False,
               flat_iterations: int | None = None) -> FixedPoint:
    """Minimum-COT fixed point of the active Poincare map of ``system``.

    With ``constraints.robust_perturb`` p > 0 each confirmed gait is re-solved with the
    closed-loop branches from x* (1 +- p) (see GaitConstraints), the feedback gain being
    ``robust_gain(x, u)`` (the robustness controller designed at the current gait; None:
    open loop), frozen per solve and redesigned at its result (earlier gains kept), for up to
    ``robust_rounds`` rounds or until ``accept`` passes; with ``robust_rounds`` = 0 the
    starts' gaits are only screened by ``accept`` (selection among multi-start solutions).

    ``initial`` = (x, u) warm-starts a single solve; otherwise ``starts`` random starts are
    tried and the lowest COT among the confirmed gaits is returned. ``progress(msg)`` gets a
    line per start (default: stderr). ``accept(fixed_point) -> (bool, str)`` can veto
    confirmed gaits (e.g. those a controller cannot bring back from a perturbed start).
    With ``initial`` and ``jitter`` > 0, ``starts`` - 1 further starts are drawn around it
    (every entry scaled by 1 + jitter N(0, 1)): a local multi-start among nearby minima.
    ``verbose`` shows IPOPT's own output; ``time_limit`` (s) bounds each start's IPOPT time;
    ``flat_iterations`` N stops a stage on a flat objective (:class:`SolveMonitor`).
    With ``robust_from_start`` a start that is already a confirmed gait within the nominal
    constraints goes to the robust rounds as it is, without its minimum-COT re-solve: a
    continuation in the robustness options keeps what the previous step reached (the nominal
    COT stage would first walk it back to the nearest COT minimum). A failed start's
    message names its most violated constraint (:func:`worst_constraint`).
    """
    progress = progress or (lambda msg: print(msg, file=sys.stderr, flush=True))
    system = _orbit_system(system, constraints)
    monitor = SolveMonitor(progress, verbose=verbose, time_limit=time_limit,
                           flat_iterations=flat_iterations)
    pmap = PoincareMap(system, tolerances)
    robust = constraints.robust_perturb > 0
    branches = robust and robust_rounds > 0
    # robust rounds bound the COT in their closed-loop solves only: a continuation rung's warm
    # start then goes to the branches as it is, not first back to the nominal COT minimum
    nominal = replace(constraints, robust_perturb=0.0,
                      max_cot=None if branches else constraints.max_cot)
    shooting = MultipleShooting(pmap, nominal)
    problem = _CasadiProblem(shooting)
    rng = np.random.default_rng(seed)
    t_start = time.perf_counter()
    best: FixedPoint | None = None
    kept = None              # (gait, round, rounds) of the lowest-COT gait kept by a start
    history = []
    if initial is None:
        candidates = [None] * starts
    else:
        candidates = [initial] + [_jittered(pmap, initial, jitter, rng)
                                  for _ in range(starts - 1 if jitter > 0 else 0)]
    for k, start in enumerate(candidates):
        monitor.start()
        progress(f"start {k + 1}/{len(candidates)}: "
                 + ("random" if start is None else "warm start" if k == 0 else "jittered"))
        try:
            x0, u0 = start if start is not None else random_start(
                pmap, rng, constraints.speed, settle=SETTLE_STEPS if pmap.n_controls == 0 else 0)
            z0 = shooting.initial_guess(x0, u0)
        except SimulationError as exc:
            progress(f"start {k + 1}/{len(candidates)}: {exc}")
            continue
        fp = None
        if robust_from_start and robust:
            fp = _confirmed_start(pmap, shooting, z0, nominal, progress)
        if fp is None:
            fp = _solve_from(pmap, shooting, problem, z0, nominal, max_iter, monitor)
        verdict = ""
        if fp.success and branches:
            fp, verdict = _robustify(pmap, constraints, fp, robust_gain, robust_rounds,
                                     max_iter, accept, monitor, shooting.held_stops)
        elif fp.success and accept is not None:
            accepted, verdict = accept(fp)
            if not accepted:
                fp = FixedPoint(fp.x, fp.u, fp.residual, fp.result, False,
                                f"{fp.message}; rejected: {verdict}", fp.iterations,
                                kept=fp, kept_round=0)
        if fp.kept is not None and (kept is None or _objective_of(shooting, fp.kept)
                                    < _objective_of(shooting, kept[0])):
            kept = (fp.kept, fp.kept_round, fp.rounds)
        history.append((fp.success, fp.residual, fp.cot))
        objective = ("" if not fp.success or _minimises_cot(shooting)
                     else f", objective {_objective_of(shooting, fp):.6g}")
        progress(f"start {k + 1}/{len(candidates)}: {fp.message}; residual {fp.residual:.2e}, "
                 f"COT {fp.cot:.4f}{objective}, {fp.iterations} iterations"
                 + (f"; {verdict}" if verdict and fp.success else ""))
        if fp.success and (best is None or not best.success
                           or _objective_of(shooting, fp) < _objective_of(shooting, best)):
            best = fp
        elif best is None or (not best.success and fp.residual < best.residual):
            best = fp
        if best.success and shooting.nu == 0:
            break                    # no controls, no objective: nothing to compare starts by
    if best is None:
        raise SimulationError(f"{system.path}: no start could be simulated")
    if best.success or kept is None:
        kept = (None, None, best.rounds)
    return FixedPoint(best.x, best.u, best.residual, best.result, best.success, best.message,
                      best.iterations, time.perf_counter() - t_start, len(candidates),
                      tuple(history), rounds=best.rounds if best.success else kept[2],
                      kept=kept[0], kept_round=kept[1])


def _orbit_system(system: HybridSystem, constraints: GaitConstraints) -> HybridSystem:
    """The system whose fixed points the NLP finds: without its laws when each of them
    tracks the nominal step (they add nothing on the orbit, so the gait is a fixed point
    with them too, :mod:`hybridkit.laws.nominal`); the closed-loop branches of --robust
    leave the orbit, where such a law acts, so they are refused with one. Laws on the orbit
    stay: the NLP integrates them (MultipleShooting)."""
    if not only_nominal_laws(system):
        return system
    if constraints.robust_perturb > 0:
        mode = next(name for name, m in system.modes.items() if m.law is not None)
        raise SimulationError(f"mode '{mode}' has a law toward the nominal step, which acts "
                              f"off the orbit: --robust is not supported with it")
    return without_laws(system)


def _confirmed_start(pmap, shooting, z0, constraints, progress) -> FixedPoint | None:
    """The start as a confirmed gait within ``constraints`` (:func:`_warm_gait`), or None
    (said by ``progress``)."""
    fp = _warm_gait(pmap, shooting, z0, constraints, "warm start kept")
    if fp is None:
        progress(f"  warm start not kept (constraint violation {_violation(shooting, z0):.2e}, "
                 f"or outside the bounds): solved first")
    elif not fp.success:
        progress(f"  warm start not kept ({fp.message}): solved first")
    else:
        progress(f"  warm start kept: a gait within the constraints (residual "
                 f"{fp.residual:.2e}, COT {fp.cot:.4f}); no minimum-COT re-solve")
        return fp
    return None


def _warm_gait(pmap, shooting, z0, constraints, status) -> FixedPoint | None:
    """z0 confirmed as a gait (:func:`_confirm`) when it is within the bounds and within
    ``WARM_VIOLATION`` of feasibility; None otherwise (it has to be solved)."""
    if _within_bounds(shooting, z0) and _violation(shooting, z0) <= WARM_VIOLATION:
        return _confirm(pmap, shooting, z0, constraints, status, 0)
    return None


def _robustify(pmap, constraints, fp, robust_gain, rounds, max_iter, accept, monitor,
               held_stops=None):
    """Re-solve ``fp`` with the closed-loop branches of the perturbed starts: (fixed point,
    verdict of ``accept``). Each round designs the feedback gain at the current gait and adds
    it to those of the earlier rounds, whose branches stay: a frozen gain moves the gait, the
    gait moves the gain, and holding every gain met so far stops the two from cycling. With
    ``constraints.robust_redesign`` there are no rounds: one solve whose branches use the gain
    designed at every iterate, ``robust_gain(x, u)``. ``held_stops``: the URDF joint stops the
    nominal solve held (:attr:`MultipleShooting.held_stops`); every round holds them too.

    Each round is recorded (:class:`~hybridkit.results.RobustRound`). When no round's gait is
    accepted, the result is unsuccessful and keeps (``kept``) the last periodic gait found:
    a round's, else ``fp``, the nominal gait the rounds started from."""
    verdict, gains, record = "", [], []
    kept, kept_round = fp, 0

    def unfinished(message, iterations):
        return FixedPoint(fp.x, fp.u, fp.residual, fp.result, False, message, iterations,
                          rounds=tuple(record), kept=kept, kept_round=kept_round)
    progress = monitor.progress
    redesign = constraints.robust_redesign
    if redesign and robust_gain is None:
        raise ValueError("GaitConstraints.robust_redesign: expected a robust_gain to redesign")
    for round_ in range(1, (1 if redesign else rounds) + 1):
        if redesign:
            shooting = MultipleShooting(pmap, constraints, redesigned_gain=robust_gain,
                                        held_stops=held_stops)
        else:
            try:                                        # a design may fail at a new gait
                gains += [robust_gain(fp.x, fp.u)] if robust_gain is not None else []
            except (ValueError, SimulationError) as exc:
                record.append(RobustRound(round_, False, None, f"design failed: {exc}", None))
                return unfinished(f"robust round {round_}: the robustness controller's "
                                  f"design failed ({exc})", fp.iterations), verdict
            shooting = MultipleShooting(pmap, constraints, gains, held_stops=held_stops)
        held_stops = shooting.held_stops                # the rounds keep what they hold
        progress(f"  robust round {round_}: {len(shooting.branches)} closed-loop branches of "
                 f"{constraints.robust_steps} step(s) from x* (1 +- {constraints.robust_perturb:g})"
                 + (", the gain redesigned at every iterate" if redesign else ""))
        try:
            z0 = shooting.initial_guess(fp.x, fp.u)
        except SimulationError as exc:
            record.append(RobustRound(round_, False, None, str(exc), None))
            return unfinished(f"robust round {round_}: {exc}", fp.iterations), verdict
        robust = _solve_from(pmap, shooting, _CasadiProblem(shooting), z0, constraints, max_iter,
                             monitor)
        if not robust.success:
            periodic = robust.result.ok and robust.residual <= PERIODIC_RESIDUAL
            record.append(RobustRound(round_, False, None, robust.message,
                                      robust.cot if periodic else None))
            return unfinished(f"robust round {round_}: {robust.message}",
                              fp.iterations + robust.iterations), verdict
        fp = FixedPoint(robust.x, robust.u, robust.residual, robust.result, True,
                        robust.message, fp.iterations + robust.iterations)
        kept, kept_round = fp, round_
        if accept is None:
            record.append(RobustRound(round_, True, None, robust.message, fp.cot))
            return replace(fp, rounds=tuple(record)), verdict
        accepted, verdict = accept(fp)
        record.append(RobustRound(round_, True, accepted, verdict, fp.cot))
        progress(f"  robust round {round_}: COT {fp.cot:.4f}; {verdict}")
        if accepted:
            return replace(fp, rounds=tuple(record)), verdict
    rounds_done = "one robust solve under the redesigned gain" if redesign else \
        f"{len(record)} robust rounds"
    return unfinished(f"{fp.message}; rejected after {rounds_done}: {verdict}",
                      fp.iterations), verdict


def _solve_from(pmap, shooting, problem, z0, constraints, max_iter, monitor) -> FixedPoint:
    """Two stages from z0: a feasible gait (no objective), then the least objective from
    there (the COT stage; another ``GaitConstraints.objective``: the objective stage).

    A start that is already a confirmed gait within this solve's bounds skips the first
    stage (one outside them, e.g. a warm start with torques above ``--max-torque``, does not:
    it would otherwise be returned unchanged whenever the bounded COT stage costs more).
    (IPOPT's own warm-start options, tried for the second stage, ended in
    Error_In_Step_Computation far more often along slope continuations, so they are not
    used.)"""
    feasible = _warm_gait(pmap, shooting, z0, constraints, "Solve_Succeeded")
    z_feasible, iterations = z0, 0
    if feasible is None or not feasible.success:   # e.g. a constraint broken between samples
        shooting.feasibility_only = True
        z_feasible, feasible, iterations = _refined_ipopt(pmap, shooting, problem, z0,
                                                          constraints, max_iter, 0, monitor,
                                                          "feasibility stage")
    if not feasible.success or shooting.nu == 0:     # no controls: no cost of transport
        return feasible
    shooting.feasibility_only = False
    stage = "COT stage" if _minimises_cot(shooting) else "objective stage"
    z_best, best, iterations = _refined_ipopt(pmap, shooting, problem, z_feasible, constraints,
                                              max_iter, iterations, monitor, stage)
    if best.success and shooting.near_switch(z_best):   # an event at a torque switch: move off
        z_kept, status, more = _ipopt(shooting, problem, z_best, max_iter, monitor,
                                      "re-solve off a torque switch", keep_intervals=True)
        iterations += more
        kept = _confirm(pmap, shooting, z_kept, constraints, status if more == 0 else
                        f"{status} (re-solved off a torque switch)", iterations)
        if kept.success:
            return kept
    if best.success and (_objective_of(shooting, best)           # ties go to the COT stage
                         <= _objective_of(shooting, feasible) * (1.0 + 1e-9)):
        return best
    return FixedPoint(feasible.x, feasible.u, feasible.residual, feasible.result, True,
                      f"feasible gait only ({stage}: {best.message})", iterations)


def _minimises_cot(shooting) -> bool:
    """Whether the NLP's objective is the cost of transport alone (the default)."""
    return shooting.spec.objective == "cot" and shooting.spec.regularise is None


def _objective_of(shooting, fp: FixedPoint) -> float:
    """What the solve minimises, of a confirmed gait: its COT by default, else the NLP's
    objective of its re-simulated step (:meth:`MultipleShooting.objective_value`)."""
    if _minimises_cot(shooting):
        return fp.cot
    return shooting.objective_value(fp.result, fp.u, fp.x)


def _refined_ipopt(pmap, shooting, problem, z0, constraints, max_iter, iterations, monitor,
                   stage: str):
    """IPOPT from z0, confirmed; re-run from z0 with refined path samples (up to REFINEMENTS
    times, while time is left) while a failed result breaks a constraint between samples:
    (z, confirmed fixed point, iterations including the earlier ``iterations``)."""
    for _ in range(REFINEMENTS + 1):
        z, status, more = _ipopt(shooting, problem, z0, max_iter, monitor, stage)
        iterations += more
        fp = _confirm(pmap, shooting, z, constraints, status, iterations)
        remaining = monitor.remaining()
        if fp.success or (remaining is not None and remaining <= 0.0) \
                or shooting.refine_samples(z) == 0:
            break          # a re-run with no time left would only hand back z0
    return z, fp, iterations


def _within_bounds(shooting, z) -> bool:
    """Whether z is inside the NLP's bounds, up to IPOPT's own relaxation of them (a solved
    gait sits on its torque bounds to ~1e-8 relative)."""
    lbz, ubz = shooting.bounds()
    slack = WARM_VIOLATION * np.maximum(1.0, np.abs(np.nan_to_num(z)))
    return bool(np.all(z >= lbz - slack) and np.all(z <= ubz + slack))


def _violation(shooting, z) -> float:
    """Largest constraint violation at z (scaled units), inf if z cannot be evaluated."""
    try:
        e = shooting.evaluate(z)
    except SimulationError:
        return np.inf
    return _violation_of(e)


def _violation_of(e: dict) -> float:
    """Largest constraint violation of one evaluation of the shooting NLP."""
    return float(max(np.max(np.abs(e["g_eq"]), initial=0.0),
                     -min(0.0, np.min(e["g_in"], initial=0.0))))


def _ipopt(shooting, problem, z0, max_iter, monitor: SolveMonitor, stage: str,
           keep_intervals: bool = False):
    """One IPOPT run from z0: (z, return status, iterations); with ``keep_intervals`` each
    phase ends inside the torque interval it ends in at z0. The stage's progress goes to
    ``monitor``; a status other than success says why (a failed evaluation: where)."""
    remaining = monitor.remaining()
    if remaining is not None and remaining <= 0.0:
        return z0, f"time limit of {monitor.time_limit:g} s reached before the {stage}", 0
    lbz, ubz = shooting.bounds(z0 if keep_intervals else None)
    e0 = shooting.evaluate(z0)
    n_eq, n_in = len(e0["g_eq"]), len(e0["g_in"])
    problem.n_out = n_eq + n_in
    scale = problem.scale
    z = ca.MX.sym("z", shooting.nz)
    f_cb = _Function("cot", problem, "f", 1)
    g_cb = _Function("constraints", problem, "g", n_eq + n_in)
    iterations_cb = _Iterations("iterations", shooting.nz, n_eq + n_in, n_eq, monitor, stage,
                                problem)
    opts = {"ipopt.hessian_approximation": "limited-memory", "ipopt.max_iter": max_iter,
            "ipopt.tol": 1e-9, "ipopt.constr_viol_tol": 1e-10, "ipopt.acceptable_tol": 1e-6,
            "ipopt.print_level": 5 if monitor.verbose else 0,
            "ipopt.sb": "yes", "print_time": False,
            # a failed evaluation (NaN: IPOPT shortens its step) is ours to report: the
            # stage's progress line names it; CasADi's own warning per NaN only with verbose
            "show_eval_warnings": monitor.verbose,
            "ipopt.mu_strategy": "adaptive", "ipopt.nlp_scaling_method": "gradient-based",
            "iteration_callback": iterations_cb}
    if remaining is not None:
        opts["ipopt.max_wall_time"] = remaining
    solver = ca.nlpsol("gait", "ipopt", {"x": z, "f": f_cb(z), "g": g_cb(z)}, opts)
    lbg = np.zeros(n_eq + n_in)
    ubg = np.concatenate((np.zeros(n_eq), np.full(n_in, np.inf)))
    start = np.clip(z0, lbz, ubz)
    problem.best_feasible, problem.failure = None, None
    try:
        sol = solver(x0=start / scale, lbx=lbz / scale, ubx=ubz / scale, lbg=lbg, ubg=ubg)
    except RuntimeError as exc:
        return z0, f"IPOPT stopped in the {stage}: {exc}", 0
    stats = solver.stats()
    status, z = stats.get("return_status", "?"), np.array(sol["x"]).ravel() * scale
    if status == "Maximum_WallTime_Exceeded":
        status = f"time limit of {monitor.time_limit:g} s reached in the {stage}"
    if iterations_cb.stopped_flat:
        status = (f"stopped on a flat objective ({monitor.flat_iterations} iterations near "
                  f"the feasible set without a feasible point {FLAT_OBJECTIVE:g} (relative) "
                  f"lower)")
    iterations = stats.get("iter_count", 0)
    if status != "Solve_Succeeded" and problem.best_feasible is not None and not (
            _violation(shooting, z) <= FEASIBLE_VIOLATION
            and shooting.evaluate(z)["f"] <= problem.best_feasible[0]):
        status, z = f"{status}, best feasible iterate", problem.best_feasible[1]
    failed = ("" if status == "Solve_Succeeded" or problem.failure is None
              else f"; an evaluation failed: {problem.failure}")
    monitor.progress(f"  {stage}: {status} after {iterations} iterations, constraint violation "
                     f"{_violation(shooting, z):.2e}, {monitor.elapsed:.0f} s{failed}")
    return z, status, iterations


def _confirm(pmap, shooting, z, constraints, status, iterations) -> FixedPoint:
    """Polish (x, u) to a fixed point and confirm it by event-driven re-simulation."""
    x, u, _, _, _ = shooting.unpack(z)
    violation = _violation(shooting, z)
    if not violation <= POLISH_VIOLATION:             # polish only what IPOPT made feasible
        try:
            worst = worst_constraint(shooting.evaluate(z))
        except SimulationError as exc:
            worst = str(exc)
        return _failed(pmap, x, u, f"{status}; constraint violation {violation:.2e}, worst: "
                       f"{worst}", iterations)
    outside = bound_violations(shooting, z)           # e.g. a warm start IPOPT never moved
    if outside:
        return _failed(pmap, x, u, f"{status}; {outside[0]}", iterations)
    x, u = polish_fixed_point(pmap, x, u, constraints.speed)
    result = pmap(x, u)
    if not result.ok:
        return _failed(pmap, x, u, f"{status}; re-simulation fails: {result.message}", iterations)
    residual = float(np.linalg.norm(result.x_next - x))
    between = (between_samples_violations(pmap, x, u, constraints)
               if residual <= PERIODIC_RESIDUAL else [])
    if between:
        return _failed(pmap, x, u, f"{status}; between path samples: {between[0]}", iterations)
    order_ok = tuple(t.source for t in result.transitions) == shooting.cycle
    # a confirmed fixed point is a gait even when IPOPT stopped before optimality
    success = residual <= PERIODIC_RESIDUAL and order_ok and status != "Infeasible_Problem_Detected"
    message = status if order_ok else f"{status}; event order differs on re-simulation"
    return FixedPoint(x, u, residual, result, success, message, iterations)


def _failed(pmap, x, u, message, iterations=0) -> FixedPoint:
    result = pmap(x, u)
    residual = float(np.linalg.norm(result.x_next - x)) if result.ok else float("inf")
    return FixedPoint(x, u, residual, result, False, message, iterations)
