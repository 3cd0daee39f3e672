"""The two event protocols of a mode graph: a :class:`Guard` ends a mode, a :class:`Reset`
maps the state across the switch (paper eq. 17).

A guard is a scalar g(q, v, tau) that fires when it crosses zero from above (direction -1).
Beside its value it gives what each consumer needs: its gradient (the saltation of the exact
linearisation), its rows of the gait NLP, its margins for ``gait check`` and a description
for ``validate``. A reset gives its map and its Jacobian. Kinds are found by name through
:mod:`hybridkit.events.registry`; the built-in ones are one module each in this package.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from ..results import Status

__all__ = ["Guard", "Reset", "Jump", "NlpRows", "LabelledRows"]


class LabelledRows(list):
    """Constraint values that remember, one label each, the family they were added under."""

    def __init__(self, owner: "NlpRows"):
        super().__init__()
        self.owner = owner
        self.labels: list[str] = []

    def append(self, value) -> None:
        super().append(value)
        self.labels.append(self.owner.family)

    def extend(self, values) -> None:
        values = list(values)
        super().extend(values)
        self.labels.extend([self.owner.family] * len(values))


class NlpRows:
    """Constraint rows of the gait NLP under construction: equalities ``eq`` = 0 and
    inequalities ``ineq`` >= 0 (floats), with their gradients ``deq``, ``dineq`` in the
    NLP's unknowns z (arrays of shape (nz,)). Each value is labelled with ``family`` as it
    was when added (what the row is and its units), so a failed solve can name its most
    violated constraint."""

    def __init__(self):
        self.family = ""
        self.eq, self.ineq = LabelledRows(self), LabelledRows(self)
        self.deq: list = []
        self.dineq: list = []


@dataclass(frozen=True)
class Guard:
    """Event function of a transition: fires where its value crosses zero from above.

    Subclasses set ``kind`` (the YAML ``type``), ``keys`` (the YAML keys they read beside
    ``type``) and implement :meth:`from_spec`, :meth:`value` and :meth:`gradient`; the
    rest has defaults. ``min_time`` (s) ignores crossings before that time in the mode.

    Two capabilities tell the simulator how to watch a guard cheaply and completely:
    ``watched_frame`` names a frame whose height above the terrain *is* the guard's value
    (its heights and rates are then computed with the mode's other frames in one kinematics
    pass, and dips between integrator steps are found from the rate); a guard whose value
    depends on the motor torque (``depends_on_torque``) is checked at each torque switch
    and fires there when the new torque drops it to zero or below.
    """

    kind: ClassVar[str] = ""
    keys: ClassVar[frozenset] = frozenset({"min_time"})
    depends_on_torque: ClassVar[bool] = False
    has_rate: ClassVar[bool] = False

    min_time: float = 0.0

    # -- construction -----------------------------------------------------------------
    @classmethod
    def from_spec(cls, reader, doc: dict, path: tuple, contact: str | None) -> "Guard":
        """The guard from its YAML mapping ``doc`` at key ``path`` of a mode whose contact
        frame is ``contact`` (None in flight); ``reader`` (:class:`hybridkit.model.spec.GraphReader`)
        checks values and raises errors naming the file, line and key."""
        raise NotImplementedError

    @property
    def watched_frame(self) -> str | None:
        """A frame whose height above the terrain is this guard's value, else None."""
        return None

    # -- simulation -------------------------------------------------------------------
    def value(self, kin, dyn, q: np.ndarray, v: np.ndarray, tau: np.ndarray | None, *,
              after_step: bool = False) -> float:
        """g at (q, v) under the generalised motor force ``tau`` in the mode ``dyn``
        (:class:`~hybridkit.simulation.dynamics.ModeDynamics`); ``kin`` is the system's
        :class:`~hybridkit.simulation.kinematics.Kinematics`. With ``after_step`` the state is the one
        an integrator step just reached (``dyn``'s workspace holds its last evaluation)."""
        raise NotImplementedError

    def rate(self, kin, dyn, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> float:
        """dg/dt along the flow, for guards with ``has_rate``: where it goes from negative
        to positive over an integrator step the simulator brackets the step's minimum of g
        and fires on a dip below zero that the step's ends do not show."""
        raise NotImplementedError

    def accepts(self, kin, q: np.ndarray) -> bool:
        """Whether a crossing at configuration q counts (e.g. a heel strike ahead of the
        stance foot, not a scuff beside it)."""
        return True

    # -- linearisation and the gait NLP -----------------------------------------------
    def gradient(self, kin, dyn, q: np.ndarray, v: np.ndarray, torque: np.ndarray):
        """(g_y, g_u): the gradient in y = [q, v] (2 nq,) and in the mode's motor torques
        (n_motors,), for the saltation update of the exact linearisation."""
        raise NotImplementedError

    def nlp_rows(self, nlp, dyn, y_end, dy_end, torque, du, rows: NlpRows, *,
                 torque_rate=None) -> None:
        """Rows of the gait NLP that end a phase on this guard, crossing it the right way:
        y_end and its derivative dy_end in the NLP's unknowns, the active torque and its
        derivative du; ``nlp`` is the :class:`~hybridkit.gait.shooting.MultipleShooting`
        (its ``kinematics`` and ``spec``, the GaitConstraints). A guard that
        ``depends_on_torque``, in a mode with a control law, is also given ``torque_rate``
        = (tau_dot, d tau_dot/dz), the motor torques' rate along the flow
        (:func:`~hybridkit.simulation.law_phase_flow.law_torque_rate`); elsewhere the
        torques hold between switches and it is not passed."""
        raise NotImplementedError(f"guard kind '{self.kind}' has no gait-NLP rows: gait solve "
                                  f"cannot use it (simulation and linearisation can)")

    def kept_above(self) -> tuple[tuple[str, float], ...]:
        """(frame, least height) pairs the NLP keeps at its path samples until the guard
        fires (else the event-driven simulation would see an earlier crossing)."""
        return ()

    # -- reports ----------------------------------------------------------------------
    def margins(self, sim, record, u: np.ndarray, out: dict) -> None:
        """Add to ``out`` (``gait check``'s ``event_margins``) how far this guard's event in
        the recorded switch ``record`` (a :class:`~hybridkit.results.TransitionRecord` of
        the :class:`~hybridkit.simulation.simulate.Simulator` ``sim``, step controls u) is from failing."""

    def describe(self) -> str:
        """A short text for ``hybridkit validate`` (the kind and what it watches)."""
        return self.kind


@dataclass(frozen=True)
class Jump:
    """The outcome of a reset: the new state, the ground's impulse (paper X, Y, N s) if
    it was an impact, and a failure status with its message (the step then ends)."""

    q: np.ndarray
    v: np.ndarray
    impulse: np.ndarray | None = None
    status: Status = Status.OK
    message: str = ""


@dataclass(frozen=True)
class Reset:
    """Jump map applied at a transition; subclasses set ``kind`` and ``keys`` and
    implement :meth:`from_spec`, :meth:`apply` and :meth:`jacobian`."""

    kind: ClassVar[str] = ""
    keys: ClassVar[frozenset] = frozenset()

    @classmethod
    def from_spec(cls, reader, doc: dict, path: tuple) -> "Reset":
        """The reset from its YAML mapping (see :meth:`Guard.from_spec`)."""
        raise NotImplementedError

    def apply(self, kin, q: np.ndarray, v: np.ndarray) -> Jump:
        """(q+, v+) from (q-, v-), or a failure."""
        raise NotImplementedError

    def jacobian(self, kin, q: np.ndarray, v: np.ndarray):
        """(q+, v+, d y+ / d y-), the last of shape (2 nq, 2 nq)."""
        raise NotImplementedError

    def nlp_rows(self, nlp, y_end, dy_end, rows: NlpRows, *, nominal: bool) -> None:
        """Rows of the gait NLP that this reset must satisfy at the phase's end (e.g. an
        impact only pushes); none by default."""

    def leaving(self, contact: str | None, locked: tuple) -> "Reset":
        """This reset as applied on leaving a mode with contact frame ``contact`` and joints
        ``locked`` (:attr:`~hybridkit.model.graph.Mode.locked`): kinds whose map depends on
        what the mode holds (an impact keeps a locked joint rigid) store it; others return
        themselves."""
        return self

    def relabel(self, perm: np.ndarray) -> np.ndarray:
        """The coordinate permutation ``perm`` (new i <- old perm[i]) composed with this
        reset's relabelling of the coordinates (unchanged when it relabels none)."""
        return perm

    def margins(self, sim, record, out: dict) -> None:
        """Add to ``out`` how far this reset in the recorded switch is from failing."""
