"""Pole placement on the linearised Poincare map (paper eq. 26, section 4.1).

Poles spread evenly in [0, r] (``radius``) or given explicitly (``poles``). With rank(B) < n
(6 < 8 on the constant-torque gaits) the poles leave the closed-loop eigenvectors free, and which ones are taken decides the
basin on the full model. ``eigenvectors`` names the rule:

- ``least_effort``: the least expected control effort over starts perturbed element by
  element in proportion to x* (the paper's start), see
  :mod:`hybridkit.controllers.least_effort`;
- ``robust``: python-control's ``place`` (SciPy's ``place_poles``, Tits-Yang), eigenvectors
  as orthogonal as possible;
- ``auto`` (default): ``least_effort`` when rank(B) < n, ``robust`` when the controls reach
  every direction (rank(B) = n: the piecewise-constant gaits), where orthogonal eigenvectors
  cost no large gain. Measured on the shipped gaits (docs/results/robustness_vs_cot.csv):
  least effort is the better rule on every constant-torque gait, robust on the 8 + 8 and
  4 + 4 interval gaits (+-10 % against +-2-3 %).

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

from .base import DesignError, ParameterError, StateFeedback, check_radius, number, \
    uncontrollable_modes
from .least_effort import least_effort_gain

__all__ = ["PolePlacement", "deadbeat_gain"]

EIGENVECTOR_RULES = ("auto", "least_effort", "robust")
POLE_TOLERANCE = 1e-3          # least effort: |eig(A - B K) - pole|, matched in order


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
    eigenvector_rule = expected_cost = closed_loop_eigenvectors = None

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
            rule = "robust" if np.linalg.matrix_rank(B) == n else "least_effort"
        if rule == "robust":
            self.K = placed
            check_radius(self, float(np.max(np.abs(poles))), tol=1e-6)
        else:
            self._least_effort(A, B, poles, placed, q, starts)
        self.eigenvector_rule = rule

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
        if self.closed_loop_eigenvectors is not None:
            out["eigenvector_condition"] = self.eigenvector_condition
            out["expected_cost"] = self.expected_cost
        return out
