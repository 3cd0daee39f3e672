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
the pair reachable in two steps); with a single input direction (rank(B) = 1) Ackermann's
formula (python-control's ``acker``) puts all the poles at zero instead.

**Stabilisable pairs.** A walker's map is never controllable: the post-impact state lies on
the impact surface, so the map's image, and the range of A and B, lie in that surface's
tangent space, and A has a structural eigenvalue 0 that no control reaches. When the PBH test
(:func:`~hybridkit.controllers.base.uncontrollable_modes`, relative tolerance 1e-9 of
[A - lambda I, B]'s largest singular value) finds such modes, :func:`controllable_split`
builds the controllability staircase: orthonormal T = [Tc, Tu] with T' A T = [[Acc, Acu],
[0, Auu]], T' B = [Bc; 0]. Its rank decisions are relative (a new direction counts above
RANK_TOLERANCE = 1e-9 times |B| for the first block, |A| for the later ones), and must agree
with the PBH test's modes (DesignError otherwise). When every eigenvalue of Auu has
|lambda| < 1 - STABILITY_MARGIN (1e-6), those modes are left where they are: each takes the
requested pole nearest it (least total distance), the other requested poles are placed on
(Acc, Bc) by the same rules (least effort with the start covariance and Q restricted to the
controllable subspace, deadbeat on the controllable part), and K = Kc Tc', so the closed loop
has the placed poles and the left modes. ``describe()`` reports them under
``uncontrollable_modes_left``. A mode on or outside that circle is refused, named: the pair
is not stabilisable. A controllable pair takes none of this path (its gains are unchanged).
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np
import scipy.linalg
from scipy.optimize import linear_sum_assignment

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

__all__ = ["PolePlacement", "deadbeat_gain", "screen_score", "SCREEN_PERTURBATIONS",
           "ControllableSplit", "controllable_split"]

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
        if rank == 1:                                  # one input direction v: Ackermann
            v = vt_b[0]
            k = np.asarray(control.acker(A, (B @ v)[:, None], np.zeros(n)))
            return np.outer(v, k.ravel())
        raise DesignError(f"deadbeat: the pair (A, B) is not reachable in two steps (rank(B) = "
                          f"{rank}, n = {n}); use a radius > 0")
    a21_pinv = np.linalg.pinv(a21)
    f11 = -a21_pinv @ a22 @ a21
    f12 = -a21_pinv @ a22 @ a22
    top = np.hstack((a[:rank, :rank] - f11, a[:rank, rank:] - f12))
    k_t = np.linalg.lstsq(b1, top, rcond=None)[0]      # b1 K' = top (minimum norm)
    return k_t @ t.T


RANK_TOLERANCE = 1e-9      # the staircase's rank decisions, relative (as the PBH test's)
STABILITY_MARGIN = 1e-6    # an uncontrollable mode is left only when |lambda| < 1 - this
MODE_MATCH = 1e-6          # |PBH mode - staircase mode| <= this max(1, |A|): the two agree


@dataclass(frozen=True)
class ControllableSplit:
    """(A, B) in the orthonormal coordinates T = [basis, complement] of the controllability
    staircase: T' A T = [[A, coupling], [0, A_uu]], T' B = [B; 0] (module docstring).

    ``A``, ``B``: the controllable part (dimension ``dimension``); ``left``: the eigenvalues
    of A_uu, the uncontrollable modes, which no feedback moves; ``residual``: |A_uc| / |A|,
    what the rank decisions dropped."""

    basis: np.ndarray
    complement: np.ndarray
    A: np.ndarray
    B: np.ndarray
    coupling: np.ndarray
    A_uu: np.ndarray
    left: np.ndarray
    residual: float

    @property
    def dimension(self) -> int:
        return self.basis.shape[1]

    @property
    def stabilisable(self) -> bool:
        """Every uncontrollable mode strictly inside the unit circle (by STABILITY_MARGIN)."""
        return bool(np.all(np.abs(self.left) < 1.0 - STABILITY_MARGIN))


def controllable_split(A: np.ndarray, B: np.ndarray, tol: float = RANK_TOLERANCE,
                       modes=None) -> ControllableSplit:
    """The controllable subspace of (A, B) and the pair in its staircase coordinates.

    The subspace is grown block by block, each block orthonormal (the controllability
    staircase, as SLICOT's AB01ND): the range of B, then of A times the last block with the
    subspace so far projected out, until no new direction appears. A direction counts when its
    singular value exceeds ``tol`` times |B| (the first block) or |A| (the later ones, whose
    inputs are orthonormal): relative, so independent of the units of u and of the state's
    overall scale, and never the powers A^k B of the controllability matrix (python-control's
    ``ctrb``), whose columns grow as |lambda|^k (|eig| ~ 50 on a walker) and drown the rank
    decision. ``modes`` (the PBH test's uncontrollable eigenvalues) are checked against the
    staircase's: a DesignError says when the two rank decisions disagree (a pair too close to
    uncontrollable to decide)."""
    n = A.shape[0]
    norm_a = max(float(np.linalg.norm(A, 2)), np.finfo(float).tiny)
    if B.size == 0 or not np.any(B):
        basis = np.zeros((n, 0))
    else:
        basis = scipy.linalg.orth(B, rcond=tol)
    block = basis
    while block.shape[1] and basis.shape[1] < n:
        grown = A @ block
        for _ in range(2):                             # twice is enough (Kahan-Parlett)
            grown = grown - basis @ (basis.T @ grown)
        u_g, s_g, _ = np.linalg.svd(grown, full_matrices=False)
        block = u_g[:, s_g > tol * norm_a]
        basis = np.hstack((basis, block))
    complement = (scipy.linalg.null_space(basis.T) if basis.shape[1] else np.eye(n))
    nc = basis.shape[1]
    t = np.hstack((basis, complement))
    a_t, b_t = t.T @ A @ t, t.T @ B
    left = np.sort_complex(np.linalg.eigvals(a_t[nc:, nc:])) if nc < n else np.zeros(0, complex)
    split = ControllableSplit(basis, complement, a_t[:nc, :nc], b_t[:nc], a_t[:nc, nc:],
                              a_t[nc:, nc:], left,
                              float(np.linalg.norm(a_t[nc:, :nc], 2)) / norm_a if nc < n else 0.0)
    if modes is not None:
        near = MODE_MATCH * max(1.0, norm_a)
        if (len(modes) and not len(left)) or any(np.min(np.abs(left - lam)) > near
                                                  for lam in modes):
            raise DesignError(
                "the PBH test and the controllability staircase disagree on the uncontrollable "
                f"modes (PBH: lambda = {_eigenvalue_list(modes)}; staircase: "
                f"{_eigenvalue_list(left) or 'none'}, at the relative tolerance {tol:g}): the "
                "pair is too close to uncontrollable to decide")
        if nc and uncontrollable_modes(split.A, split.B):
            raise DesignError(
                "the controllability staircase left an uncontrollable mode in the controllable "
                f"part (at lambda = {_eigenvalue_list(uncontrollable_modes(split.A, split.B))}): "
                "the pair is too close to uncontrollable to decide")
    return split


def _eigenvalue_list(values) -> str:
    """'0.5, 1.2+0.3j' (4 significant digits; real when the imaginary part is zero)."""
    out = []
    for lam in values:
        lam = complex(lam)
        out.append(f"{lam.real:.4g}" if lam.imag == 0.0 else f"{lam.real:.4g}{lam.imag:+.4g}j")
    return ", ".join(out)


def _poles_for(requested: np.ndarray, left: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(placed, unused): each uncontrollable mode takes the requested pole nearest it (least
    total distance, scipy's linear_sum_assignment), the others are placed; both sorted."""
    if not len(left):
        return requested, requested[:0]
    rows, _ = linear_sum_assignment(np.abs(np.subtract.outer(requested, left)))
    taken = np.zeros(len(requested), dtype=bool)
    taken[rows] = True
    return requested[~taken], requested[taken]


class _Part:
    """The pair a design places its poles on: (A, B) itself (``basis`` None), or the
    controllable part of a stabilisable pair, whose gains are lifted by K = K_c basis'."""

    def __init__(self, A, B, basis=None):
        self.A, self.B, self.basis = A, B, basis

    def lift(self, K):
        return K if self.basis is None else K @ self.basis.T

    def restrict(self, M):
        """A quadratic form on the state, restricted to the part (basis' M basis)."""
        return M if self.basis is None else self.basis.T @ M @ self.basis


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

    On a stabilisable pair that is not controllable (a walker's map) the poles are placed on
    the controllable part and the uncontrollable modes left (module docstring): ``poles``
    then holds the placed ones, ``left_modes`` and ``unused_poles`` the others, ``split`` the
    :class:`ControllableSplit`.

    Parameters: ``radius`` r (poles evenly spread in [0, r]) or ``poles`` (a list of n real
    numbers); ``eigenvectors`` (``auto``, ``least_effort`` or ``robust``, module docstring;
    the rule used is ``self.eigenvector_rule``); for least effort, ``state_weight`` q
    (Q = q I on the section state, default 0: effort alone) and ``starts`` (multi-start size,
    default 6).
    """

    PARAMETERS = ("radius", "poles", "eigenvectors", "state_weight", "starts")
    eigenvector_rule = expected_cost = closed_loop_eigenvectors = eigenvector_screen = None
    split = left_modes = unused_poles = None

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
        self.split = self.left_modes = self.unused_poles = None
        poles = self._poles(n)
        bad = uncontrollable_modes(A, B)
        if not bad:                                  # controllable: placed on (A, B) itself
            self._place(_Part(A, B), poles)
            return
        split = controllable_split(A, B, modes=bad)
        if not split.stabilisable:
            outside = [lam for lam in split.left if abs(lam) >= 1.0 - STABILITY_MARGIN]
            raise DesignError(
                "the linearised map is not stabilisable: its mode(s) at lambda = "
                f"{_eigenvalue_list(outside)} are not controllable (PBH rank of "
                "[A - lambda I, B] < n there) and not inside |lambda| < 1 - "
                f"{STABILITY_MARGIN:g}, so no state feedback can move them")
        if split.dimension == 0:
            raise DesignError(
                "nothing to place: no direction of the state is reachable by the controls "
                f"(rank B = 0); the linearised map's eigenvalues {_eigenvalue_list(split.left)} "
                "are all uncontrollable and inside the unit circle: the open loop "
                "(controllers/open_loop.yaml) is already stable")
        self.split, self.left_modes = split, split.left
        used, self.unused_poles = _poles_for(poles, split.left)
        self._place(_Part(split.A, split.B, split.basis), used)

    def _place(self, part: "_Part", poles):
        """Place ``poles`` on ``part`` (the whole pair, or its controllable part) by the rule
        of ``eigenvectors``; sets K (in the full coordinates) and the rule's reports."""
        A, B, n = part.A, part.B, part.A.shape[0]
        rule = self.params.get("eigenvectors", "auto")
        q = self.params.get("state_weight", 0.0)
        starts = self.params.get("starts", 6)
        self.poles = poles
        if np.all(poles == 0.0):
            gain = deadbeat_gain(A, B)
            self.K = part.lift(gain)
            closed = A - B @ gain
            if np.linalg.norm(np.linalg.matrix_power(closed, n)) > 1e-8 * max(1.0, np.linalg.norm(A)) ** n:
                raise DesignError("deadbeat design failed: (A - B K)^n is not zero"
                                  + ("" if part.basis is None else " on the controllable part"))
            return
        try:
            placed = np.asarray(control.place(A, B, poles))
        except ValueError as exc:
            raise DesignError(f"pole placement failed: {exc}") from None
        if rule == "auto":
            rank_rule = "robust" if np.linalg.matrix_rank(B) == n else "least_effort"
            rule = rank_rule if self.pmap is None else self._screened(part, poles, placed, q,
                                                                      starts, rank_rule)
        if rule == "robust":
            self.K = part.lift(placed)
            self.expected_cost = self.closed_loop_eigenvectors = None
            radius = float(np.max(np.abs(poles)))
            if self.left_modes is not None:
                radius = max(radius, float(np.max(np.abs(self.left_modes))))
            check_radius(self, radius, tol=1e-6)
        elif self.eigenvector_screen is None or "least_effort" not in self._screen_gains:
            self._least_effort(part, poles, placed, q, starts)
        else:                                        # designed by the screen just now
            self.K, self.expected_cost, self.closed_loop_eigenvectors = \
                self._screen_gains["least_effort"]
        self.eigenvector_rule = rule

    def _screened(self, part, poles, placed, q, starts, rank_rule) -> str:
        """``auto`` on the full model: the rule whose runs from x* (1 +- 5 %) settle soonest
        (module docstring), cached per gait and poles."""
        key = (self.x_star.tobytes(), self.u_star.tobytes(), np.asarray(poles).tobytes(),
               float(q), int(starts))
        self._screen_gains = {}
        if key not in _SCREEN_VERDICTS:
            gains = {"robust": part.lift(placed)}
            try:
                self._least_effort(part, poles, placed, q, starts)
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

    def _least_effort(self, part, poles, initial, q, starts):
        if not np.any(self.x_star):
            raise DesignError("eigenvectors: least_effort weighs the starts by x*, which is zero; "
                              "use eigenvectors: robust")
        A, B, n = part.A, part.B, part.A.shape[0]
        placed = least_effort_gain(A, B, poles, part.restrict(np.diag(self.x_star ** 2)),
                                   Q=q * np.eye(n), starts=starts, initial=initial)
        eig = np.linalg.eigvals(A - B @ placed.K)
        miss = float(np.max(np.abs(eig[np.argsort(eig.real)] - poles)))
        if miss > POLE_TOLERANCE:
            raise DesignError(f"least-effort placement failed: a closed-loop eigenvalue is "
                              f"{miss:.3g} from its pole (tolerance {POLE_TOLERANCE:g})")
        self.K = part.lift(placed.K)
        self.expected_cost = placed.cost
        self.closed_loop_eigenvectors = (placed.V if part.basis is None
                                         else part.basis @ placed.V)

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
        if self.split is not None:
            out["uncontrollable_modes_left"] = {
                "eigenvalues": [[float(lam.real), float(lam.imag)] for lam in self.left_modes],
                "controllable_dimension": self.split.dimension,
                "placed_poles": [float(p) for p in self.poles],
                "requested_poles_not_placed": [float(p) for p in self.unused_poles],
                "note": "uncontrollable modes inside the unit circle are left where they are; "
                        "the requested pole nearest each was not placed",
            }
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
