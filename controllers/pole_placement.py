"""Pole placement on the linearised Poincare map (paper eq. 26, section 4.1).

Poles spread evenly in [0, r] (``radius``) or given explicitly (``poles``). With rank(B) < n
(6 < 8 on the constant-torque gaits) the poles leave the closed-loop eigenvectors free, and which ones are taken decides the
basin on the full model. ``eigenvectors`` names the rule:

- ``least_effort``: the least expected control effort over starts perturbed element by
  element in proportion to x* (the paper's start), see
  :mod:`hybridkit.controllers.least_effort`;
- ``robust``: python-control's ``place`` (SciPy's ``place_poles``, Tits-Yang), eigenvectors
  as orthogonal as possible;
- ``auto`` (default): decided on the full model when the design is given the gait's
  Poincare map (``attach(..., pmap=...)``, as ``run``, ``table3`` and ``reproduce`` do): both
  rules are designed and each runs from x* (1 + 0.05) and x* (1 - 0.05) for SCREEN_STEPS
  closed-loop steps; the rule whose runs settle soonest (fewest failed runs, then the
  smaller of the two settling steps' maximum; a tie keeps the rank rule's choice) is kept.
  The verdict is cached per gait and poles (keyed by the bytes of x*, u* and the poles) in
  memory, and ``describe()`` reports it (``eigenvector_screen``: each rule's steps to settle
  from +5 % and -5 %, or its run status). Without a map the rank rule decides:
  ``least_effort`` when rank(B) < n, ``robust`` when the controls reach every direction
  (rank(B) = n: the piecewise-constant gaits), where orthogonal eigenvectors cost no large
  gain. Measured on the shipped gaits (docs/results/robustness_vs_cot.csv): least effort is
  the better rule on the constant-torque gaits shipped before issue 18, robust on the 8 + 8
  and 4 + 4 interval gaits (+-10 % against +-2-3 %); on gaits/running_level_basin10.json
  ``place`` settles where least effort diverges (r = 0.1-0.3 and 0.6, issue 18), and on
  gaits/running_level_table3.json (torques within 200 N m) the screen keeps ``place`` at
  every r > 0.

On gaits/running_level_basin10.json both put the poles in [0, 0.2]; ``robust`` needs
|K| = 21 201 and a first correction of up to 1624 N m from the 5 % start (K x* 0.05), and the
run diverges from 0.5 %; ``least_effort`` needs |K| = 1 788 and 20 N m, and settles from
10 %. The price is a nearly defective eigenstructure (cond(V) ~ 1e8, reported as
``eigenvector_condition``): the poles are very sensitive to errors in A, B and K (a relative
change of 1e-6 in K moves them by up to ~1e-2; rounding, ~1e-8, by ~1e-4), so this rule checks
each closed-loop eigenvalue to within POLE_TOLERANCE of its pole and keeps V
(``closed_loop_eigenvectors``), whose residual |(A - B K) V - V diag(poles)| is the exact
check.

``radius: 0`` asks for
deadbeat control, eight poles at zero, which ``place`` refuses when rank(B) < n; it is solved
here exactly: with rank(B) = n, K = B^+ A gives A - B K = 0; otherwise, in the orthogonal
coordinates where B = [B1; 0], the closed loop [[F11, F12], [A21, A22]] is made nilpotent of
index two by F11 = -A21^+ A22 A21, F12 = -A21^+ A22^2 (which needs A21 of full row rank, i.e.
the pair reachable in two steps).
"""

from __future__ import annotations

import control
import numpy as np

from hybridkit.errors import quoted

from .base import (
    DesignError,
    ParameterError,
    StateFeedback,
    check_radius,
    number,
    uncontrollable_modes,
)
from .least_effort import least_effort_gain

__all__ = ["PolePlacement", "deadbeat_gain", "screen_score", "SCREEN_PERTURBATIONS"]

EIGENVECTOR_RULES = ("auto", "least_effort", "robust")
POLE_TOLERANCE = 1e-3          # least effort: |eig(A - B K) - pole|, matched in order
SCREEN_PERTURBATIONS = (0.05, -0.05)
SCREEN_STEPS = 50              # as Table 3's runs
_SCREEN_VERDICTS: dict = {}    # (x*, u*, poles, state weight, starts) bytes -> (rule, screen)


def deadbeat_gain(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """K with A - B K nilpotent of index <= 2 (see the module docstring)."""
    n = A.shape[0]
    u_b, s_b, vt_b = np.linalg.svd(B)
    rank = int(np.sum(s_b > s_b[0] * 1e-10))
    if rank == n:
        return np.linalg.pinv(B) @ A
    t = u_b                                            # orthogonal: t.T @ B = [B1; 0]
    a = t.T @ A @ t
    b1 = (t.T @ B)[:rank]
    a21, a22 = a[rank:, :rank], a[rank:, rank:]
    if np.linalg.matrix_rank(a21) < n - rank:
        raise DesignError(f"deadbeat: the pair (A, B) is not reachable in two steps (rank(B) = "
                          f"{rank}, n = {n}); use a radius > 0")
    a21_pinv = np.linalg.pinv(a21)
    f11 = -a21_pinv @ a22 @ a21
    f12 = -a21_pinv @ a22 @ a22
    top = np.hstack((a[:rank, :rank] - f11, a[:rank, rank:] - f12))
    k_t = np.linalg.lstsq(b1, top, rcond=None)[0]      # b1 K' = top (minimum norm)
    return k_t @ t.T


def _check_poles(given, n: int | None) -> None:
    """n finite real numbers inside the unit circle (any count when n is None)."""
    count = "" if n is None else f"{n} "
    expected = f"expected a list of {count}real numbers inside the unit circle"
    if not isinstance(given, list) or any(isinstance(p, bool) or not isinstance(p, (int, float))
                                          for p in given):
        raise ParameterError("poles", f"{expected}, got {quoted(given)}")
    if (n is not None and len(given) != n) or not given:
        raise ParameterError("poles", f"{expected}, got {len(given)} numbers")
    if not all(-1.0 < p < 1.0 for p in given):
        raise ParameterError("poles", f"{expected}, got {quoted(given)}")


class PolePlacement(StateFeedback):
    """u = u* - K dx with eig(A - B K) at the requested poles.

    Parameters: ``radius`` r (poles evenly spread in [0, r]) or ``poles`` (a list of n real
    numbers); ``eigenvectors`` (``auto``, ``least_effort`` or ``robust``, module docstring;
    the rule used is ``self.eigenvector_rule``); for least effort, ``state_weight`` q
    (Q = q I on the section state, default 0: effort alone) and ``starts`` (multi-start size,
    default 6).
    """

    PARAMETERS = ("radius", "poles", "eigenvectors", "state_weight", "starts")
    eigenvector_rule = expected_cost = closed_loop_eigenvectors = eigenvector_screen = None

    @property
    def eigenvector_condition(self) -> float | None:
        """cond(V) of the least-effort design's closed-loop eigenvectors (None otherwise)."""
        v = self.closed_loop_eigenvectors
        return None if v is None else float(np.linalg.cond(v))

    @classmethod
    def check_params(cls, params, n=None, m=None):
        if "poles" in params and "radius" in params:
            raise ParameterError("poles", "expected either radius or poles, got both")
        if "poles" in params:
            _check_poles(params["poles"], n)
        else:
            number(params, "radius", 0.2, low=0.0, high=1.0)
        if params.get("eigenvectors", "auto") not in EIGENVECTOR_RULES:
            raise ParameterError("eigenvectors", f"expected one of {', '.join(EIGENVECTOR_RULES)}"
                                 f", got {quoted(params['eigenvectors'])}")
        number(params, "state_weight", 0.0, low=0.0)
        number(params, "starts", 6, integer=True, low=1)

    def design(self, A, B):
        n = A.shape[0]
        self.eigenvector_rule = self.expected_cost = self.closed_loop_eigenvectors = None
        self.eigenvector_screen, self._screen_gains = None, {}
        poles = self._poles(n)
        rule = self.params.get("eigenvectors", "auto")
        q = self.params.get("state_weight", 0.0)
        starts = self.params.get("starts", 6)
        bad = uncontrollable_modes(A, B)
        if bad:
            raise DesignError("the linearised map is not controllable: PBH rank of "
                              f"[A - lambda I, B] < n at lambda = {', '.join(f'{b:.4g}' for b in bad)}")
        self.poles = poles
        if np.all(poles == 0.0):
            self.K = deadbeat_gain(A, B)
            closed = A - B @ self.K
            if np.linalg.norm(np.linalg.matrix_power(closed, n)) > 1e-8 * max(1.0, np.linalg.norm(A)) ** n:
                raise DesignError("deadbeat design failed: (A - B K)^n is not zero")
            return
        try:
            placed = np.asarray(control.place(A, B, poles))
        except ValueError as exc:
            raise DesignError(f"pole placement failed: {exc}") from None
        if rule == "auto":
            rank_rule = "robust" if np.linalg.matrix_rank(B) == n else "least_effort"
            rule = rank_rule if self.pmap is None else self._screened(A, B, poles, placed, q,
                                                                      starts, rank_rule)
        if rule == "robust":
            self.K = placed
            self.expected_cost = self.closed_loop_eigenvectors = None
            check_radius(self, float(np.max(np.abs(poles))), tol=1e-6)
        elif self.eigenvector_screen is None or "least_effort" not in self._screen_gains:
            self._least_effort(A, B, poles, placed, q, starts)
        else:                                        # designed by the screen just now
            self.K, self.expected_cost, self.closed_loop_eigenvectors = \
                self._screen_gains["least_effort"]
        self.eigenvector_rule = rule

    def _screened(self, A, B, poles, placed, q, starts, rank_rule) -> str:
        """``auto`` on the full model: the rule whose runs from x* (1 +- 5 %) settle soonest
        (module docstring), cached per gait and poles."""
        key = (self.x_star.tobytes(), self.u_star.tobytes(), np.asarray(poles).tobytes(),
               float(q), int(starts))
        self._screen_gains = {}
        if key not in _SCREEN_VERDICTS:
            gains = {"robust": placed}
            try:
                self._least_effort(A, B, poles, placed, q, starts)
                gains["least_effort"] = self.K
                self._screen_gains["least_effort"] = (self.K, self.expected_cost,
                                                      self.closed_loop_eigenvectors)
            except DesignError as exc:
                gains["least_effort"] = f"design failed: {exc}"
            screen = {name: _screen_runs(self, gain) for name, gain in gains.items()}
            order = [rank_rule] + [r for r in ("least_effort", "robust") if r != rank_rule]
            best = min(order, key=lambda name: (screen_score(screen[name]), order.index(name)))
            _SCREEN_VERDICTS[key] = (best, screen)
        rule, screen = _SCREEN_VERDICTS[key]
        self.eigenvector_screen = screen
        return rule

    def _poles(self, n):
        """The requested poles (checked by :meth:`check_params`), sorted."""
        given = self.params.get("poles")
        if given is None:
            return np.linspace(0.0, self.params.get("radius", 0.2), n)
        return np.sort(np.asarray(given, dtype=float))

    def _least_effort(self, A, B, poles, initial, q, starts):
        if not np.any(self.x_star):
            raise DesignError("eigenvectors: least_effort weighs the starts by x*, which is zero; "
                              "use eigenvectors: robust")
        n = A.shape[0]
        placed = least_effort_gain(A, B, poles, np.diag(self.x_star ** 2), Q=q * np.eye(n),
                                   starts=starts, initial=initial)
        eig = np.linalg.eigvals(A - B @ placed.K)
        miss = float(np.max(np.abs(eig[np.argsort(eig.real)] - poles)))
        if miss > POLE_TOLERANCE:
            raise DesignError(f"least-effort placement failed: a closed-loop eigenvalue is "
                              f"{miss:.3g} from its pole (tolerance {POLE_TOLERANCE:g})")
        self.K = placed.K
        self.expected_cost = placed.cost
        self.closed_loop_eigenvectors = placed.V

    def describe(self) -> dict:
        out = super().describe()
        if self.eigenvector_rule is not None:
            out["eigenvectors"] = self.eigenvector_rule
            if self.params.get("eigenvectors", "auto") == "auto":
                out["eigenvectors_decided_by"] = ("full model" if self.eigenvector_screen
                                                  else "rank B")
        if self.eigenvector_screen:
            out["eigenvector_screen"] = self.eigenvector_screen
        if self.closed_loop_eigenvectors is not None:
            out["eigenvector_condition"] = self.eigenvector_condition
            out["expected_cost"] = self.expected_cost
        return out


def _screen_runs(controller, gain) -> dict:
    """{"+5%": steps to settle or the run's status, "-5%": ...} of u = u* - gain dx from
    x* (1 +- 5 %) on the full model (``controller.pmap``), or the design's failure."""
    from hybridkit.control.closed_loop import run_closed_loop
    from hybridkit.gait.file import Gait

    if isinstance(gain, str):
        return {"design": gain}
    law = StateFeedback()
    law.x_star, law.u_star, law.A, law.B, law.K = (controller.x_star, controller.u_star,
                                                   controller.A, controller.B, gain)
    gait = Gait(path=None, system=controller.pmap.system, x=controller.x_star,
                u=controller.u_star, period=1, data={})
    out = {}
    for p in SCREEN_PERTURBATIONS:
        run = run_closed_loop(gait, law, p, SCREEN_STEPS, pmap=controller.pmap)
        out[f"{p:+.0%}"] = run.settled_at if run.settled else run.status.value
    return out


def screen_score(runs: dict) -> tuple:
    """(failed runs, slowest settling step) of the screen's runs from SCREEN_PERTURBATIONS
    (each a settling step, or a status): smaller is better."""
    steps = [s for s in runs.values() if isinstance(s, int)]
    failed = len(SCREEN_PERTURBATIONS) - len(steps)
    return failed, max(steps) if steps else 0
