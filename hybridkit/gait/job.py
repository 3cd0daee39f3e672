"""``gait solve`` as a library call: a :class:`GaitJob` says what to solve, :func:`solve_job`
solves it and checks the result against every constraint the job records, and
:meth:`GaitOutcome.write` writes only what is true to its label (issue 28).

A script does what the command does, with the same result::

    job = GaitJob(load_graph("gaits/running.yaml"), GaitConstraints(speed=10.0), starts=1)
    outcome = solve_job(job)
    outcome.write("gait.json")      # the gait if found; else a kept gait beside, or nothing
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ..laws.nominal import bind_nominal, laws_on_the_orbit
from ..model.graph import HybridSystem
from ..results import FixedPoint
from .file import Gait, save_gait
from .problem import objective_label
from .robust import (DEFAULT_ROBUST_CONTROLLER, ROBUST_ROUNDS, check_gain_controller,
                     robustness_check)
from .shooting import LAW_PARAMETER_BOUND, GaitConstraints
from .verify import Violation, constraint_violations, newton_reason
from .warm_start import check_warm_start, resample_controls, warm_start_chain

__all__ = ["GaitJob", "GaitOutcome", "solve_job", "solve_period_gait"]


@dataclass(frozen=True)
class GaitJob:
    """What ``gait solve`` solves: ``system`` (slope and control phases applied) under
    ``constraints``, from ``starts`` random starts (``seed``) or from ``warm_start`` (a gait
    file, with ``jitter``: more starts around it; with ``warm_state_only`` its section state
    and zero controls), as a fixed point of the ``period``-step map. A period > 1, or a mode
    ``newton_method`` asked (:attr:`newton`: a law's own orbit), is solved by Newton's method
    on the map, which holds the periodicity and the speed only; else the NLP, with any law
    on the orbit in the loop. A robust job
    (``constraints.robust_perturb`` > 0) checks its gaits with ``robust_controller`` (default
    :data:`~hybridkit.gait.robust.DEFAULT_ROBUST_CONTROLLER`) over ``robust_rounds`` rounds.
    ``command`` is recorded in the written file's provenance."""

    system: HybridSystem
    constraints: GaitConstraints = field(default_factory=GaitConstraints)
    starts: int = 8
    seed: int = 0
    warm_start: Gait | None = None
    jitter: float = 0.0
    period: int = 1
    max_iter: int = 400
    time_limit: float | None = None
    verbose: bool = False
    robust_controller: str | None = None
    robust_rounds: int = ROBUST_ROUNDS
    robust_from_warm_start: bool = False
    warm_state_only: bool = False
    newton_method: bool = False
    flat_iterations: int | None = None
    command: str | None = None

    def __post_init__(self):
        if self.warm_start is not None:
            check_warm_start(self.warm_start, self.system)
        if self.robust and self.constraints.robust_redesign:   # a gain to redesign
            check_gain_controller(self.robust_controller)

    @property
    def newton(self) -> bool:
        """Whether Newton's method on the map solves this job (a period > 1, or
        ``newton_method``) rather than the gait NLP."""
        return newton_reason(self.period, self.newton_method) is not None

    @property
    def robust(self) -> bool:
        return self.constraints.robust_perturb > 0

    @property
    def recorded_constraints(self) -> GaitConstraints:
        """The constraints a written gait records and meets (Newton's method: the speed)."""
        return self.constraints if not self.newton else GaitConstraints(
            speed=self.constraints.speed)

    def provenance(self, fp: FixedPoint, **robust_extra) -> dict:
        """The ``provenance`` block of a gait this job found (DESIGN.md section 3)."""
        import casadi

        laws = laws_on_the_orbit(self.system)
        return {"solver": (f"IPOPT via CasADi {casadi.__version__}, multiple shooting, exact "
                           f"Jacobians, limited-memory Hessian" if not self.newton else
                           f"Newton's method on the {self.period}-step map, exact Jacobians")
                          + (f", the control laws in the loop (modes {', '.join(laws)})"
                             if laws else ""),
                "command": self.command,
                **({"warm_start_chain": warm_start_chain(self.warm_start)}
                   if self.warm_start is not None else {}),
                "seed": self.seed, "starts": fp.starts, "seconds": round(fp.seconds, 2),
                **({"warm_state_only": True} if self.warm_state_only else {}),
                **({"stop_when_flat": self.flat_iterations}
                   if self.flat_iterations is not None else {}),
                **({"law_parameter_bound": LAW_PARAMETER_BOUND}     # the NLP's box on them
                   if self.system.law_parameters and not self.newton else {}),
                "constraints": (self.constraints.to_record() if not self.newton
                                else {"speed": self.constraints.speed}),
                **({"objective": objective_label(self.constraints.objective,
                                                 self.constraints.objective_weights,
                                                 self.constraints.regularise)}
                   if not self.newton else {}),
                "robust": None if not self.robust else {
                    "perturb": self.constraints.robust_perturb, "rounds": self.robust_rounds,
                    "controller": self.robust_controller or DEFAULT_ROBUST_CONTROLLER,
                    **({"from_warm_start": True} if self.robust_from_warm_start else {}),
                    **({"round_results": [r.to_json() for r in fp.rounds]} if fp.rounds else {}),
                    **robust_extra}}


@dataclass(frozen=True)
class GaitOutcome:
    """What :func:`solve_job` found. ``fixed_point`` is the solve's result; ``violations`` the
    recorded constraints its gait does not meet (:func:`~hybridkit.gait.verify.
    constraint_violations`, worst first); ``found`` only when it succeeded and meets them all.
    ``kept``: when nothing was found, a periodic gait within the constraints that a robust
    solve reached and its controller did not accept (``fixed_point.kept_round`` made it)."""

    job: GaitJob
    fixed_point: FixedPoint
    violations: tuple[Violation, ...] = ()
    kept: FixedPoint | None = None

    @property
    def found(self) -> bool:
        return self.fixed_point.success and not self.violations

    @property
    def stopped_on_time_limit(self) -> bool:
        return "time limit" in self.fixed_point.message or "WallTime" in self.fixed_point.message

    def kept_path(self, path: str | Path) -> Path:
        """Where a kept gait goes beside ``path``: NAME.roundK.json (K = 0: the nominal solve)."""
        path = Path(path)
        return path.with_name(f"{path.stem}.round{self.fixed_point.kept_round}{path.suffix}")

    def write(self, path: str | Path) -> Path | None:
        """Write what was found to ``path`` (atomically); else a kept gait to
        :meth:`kept_path`, its provenance marking it as not meeting the robustness asked; else
        nothing. Returns the path written, or None."""
        from .metrics import gait_metrics

        job = self.job
        if self.found:
            gait, target, extra = self.fixed_point, Path(path), {"met": True} if job.robust else {}
        elif self.kept is not None:
            gait, target = self.kept, self.kept_path(path)
            extra = {"met": False, "kept_round": self.fixed_point.kept_round,
                     "not_met": self.fixed_point.message}
            gait = replace(gait, rounds=self.fixed_point.rounds, starts=self.fixed_point.starts,
                           seconds=self.fixed_point.seconds)
        else:
            return None
        from ..map.poincare import PoincareMap

        system = bind_nominal(job.system, gait.x, gait.u)
        metrics = gait_metrics(PoincareMap(system), gait.x, gait.u, job.period)
        save_gait(target, job.system, gait.x, gait.u, metrics.file_block(),
                  job.provenance(gait, **extra), period=job.period)
        return target


def solve_job(job: GaitJob, progress=None) -> GaitOutcome:
    """Solve ``job`` (:func:`~hybridkit.gait.solve.solve_gait`, or Newton's method,
    :attr:`GaitJob.newton`) and check its gait against the constraints it records.
    ``progress(msg)`` gets the progress lines (default: stderr)."""
    from ..map.poincare import PoincareMap
    from .solve import solve_gait

    progress = progress or (lambda msg: print(msg, file=sys.stderr, flush=True))
    system, constraints = job.system, job.constraints
    initial = None if job.warm_start is None else (
        job.warm_start.x, np.zeros(system.n_controls) if job.warm_state_only
        else resample_controls(job.warm_start, system))
    n_starts = job.starts if initial is None or job.jitter > 0 else 1
    speed = "free speed" if constraints.speed is None else f"speed {constraints.speed:g} m/s"
    progress(f"solving {system.path} at slope {system.terrain.slope_deg:g} deg, {speed}, "
             f"{system.n_controls} controls, {n_starts} start(s)")
    if job.newton:
        fp = solve_period_gait(system, job.period, constraints.speed, initial, job.seed, progress)
    else:
        accept, gain = (robustness_check(system, constraints.robust_perturb,
                                         job.robust_controller,
                                         needs_gain=constraints.robust_redesign)
                        if job.robust else (None, None))
        fp = solve_gait(system, constraints, starts=job.starts, seed=job.seed, initial=initial,
                        progress=progress, accept=accept, jitter=job.jitter,
                        max_iter=job.max_iter, robust_gain=gain,
                        robust_rounds=job.robust_rounds, verbose=job.verbose,
                        time_limit=job.time_limit,
                        robust_from_start=job.robust_from_warm_start,
                        flat_iterations=job.flat_iterations)
    recorded = job.recorded_constraints

    def checked_map(gait):           # the map with the graph's laws toward this gait's step
        return PoincareMap(bind_nominal(system, gait.x, gait.u))
    violations = (tuple(constraint_violations(checked_map(fp), fp.x, fp.u, recorded,
                                              job.period, job.newton_method))
                  if fp.success else ())
    kept = None
    if not fp.success and fp.kept is not None and not constraint_violations(
            checked_map(fp.kept), fp.kept.x, fp.kept.u, replace(recorded, robust_perturb=0.0)):
        kept = fp.kept
    return GaitOutcome(job, fp, violations, kept)


def solve_period_gait(system: HybridSystem, period: int, speed, initial, seed: int,
                      progress=None) -> FixedPoint:
    """A period-``period`` gait by Newton's method on the p-step map, from a start that has
    followed the map (a stable period-p gait draws it in): ``initial`` = (x, u), or a random
    start drawn with ``seed``."""
    from ..map.periodic import SETTLE_STEPS, follow, periodic_start, solve_periodic
    from ..map.poincare import PoincareMap

    pmap = PoincareMap(system)
    if initial is None:
        x, u = periodic_start(pmap, np.random.default_rng(seed), period, speed)
    else:
        x, u = initial
        followed = follow(pmap, x, u, SETTLE_STEPS)
        x = x if followed is None else followed
        u = np.tile(u, period)
    if progress is not None:
        progress(f"period {period}: Newton's method from a start that followed the map "
                 f"{SETTLE_STEPS} steps")
    return solve_periodic(pmap, x, u, period, speed=speed)
