"""The protocol of a control law inside a mode (issue 30): a motor torque tau_law(q, v, t)
that adds to the step-to-step controls u of the active torque interval,

    tau_motors = clip(u_i + tau_law(q, v, t), -effort, effort),

t the time since the mode's start (the law's clock starts with its mode, as the torque
intervals do). Kinds are found by name through :mod:`hybridkit.laws.registry`, the built-in
ones one module each in this package; a user's kind is a subclass registered before the
graph is read.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

__all__ = ["ControlLaw"]


@dataclass(frozen=True)
class ControlLaw:
    """A torque law on the graph's motors (their order, ``HybridSystem.motors``).

    Subclasses set ``kind`` (the YAML ``type``) and ``keys`` (the YAML keys they read beside
    ``type``) and implement :meth:`from_spec`, :meth:`torque` and :meth:`jacobian` (exact:
    the simulator's linearisation integrates it; tests compare it with central differences).
    """

    kind: ClassVar[str] = ""
    keys: ClassVar[frozenset] = frozenset()

    @classmethod
    def from_spec(cls, reader, doc: dict, path: tuple, motors: tuple[str, ...],
                  coordinates: np.ndarray) -> "ControlLaw":
        """The law of a mode's ``law:`` mapping ``doc`` (at YAML ``path``; ``reader`` raises
        SpecErrors at its line, :class:`~hybridkit.model.spec.GraphReader`). ``motors`` are
        the graph's motors, ``coordinates`` their rows c_m of theta_m = c_m . q (shape
        (motors, nv))."""
        raise NotImplementedError

    def torque(self, q: np.ndarray, v: np.ndarray, t: float) -> np.ndarray:
        """tau_law at (q, v), t s into the mode: shape (motors,), N m (N on a prismatic
        motor)."""
        raise NotImplementedError

    def jacobian(self, q: np.ndarray, v: np.ndarray, t: float):
        """(d tau/dq (motors, nv), d tau/dv (motors, nv), d tau/dt (motors,)) at (q, v, t)."""
        raise NotImplementedError

    @property
    def parameters(self) -> tuple[str, ...]:
        """Names of the law's parameters declared as step-to-step controls (event-based
        updates: u's entries after the torques offset them, once a step); none by default."""
        return ()

    def with_parameters(self, offsets: np.ndarray) -> "ControlLaw":
        """This law with its declared parameters offset by ``offsets`` (one per
        :attr:`parameters`, from the graph's values)."""
        return self

    def parameter_jacobian(self, q: np.ndarray, v: np.ndarray, t: float) -> np.ndarray:
        """d tau/d(offsets) at (q, v, t): shape (motors, len(parameters)); called only for a
        law with parameters, which must implement it."""
        raise NotImplementedError

    def linearization(self, q: np.ndarray, v: np.ndarray, t: float, parameters: bool = False):
        """(tau, (d tau/dq, d tau/dv, d tau/dt), d tau/d(offsets) or None without
        ``parameters``) at (q, v, t): what the variational flow evaluates at each state. The
        default calls :meth:`torque`, :meth:`jacobian` and :meth:`parameter_jacobian`; a law
        whose three share their work computes it once."""
        return (self.torque(q, v, t), self.jacobian(q, v, t),
                self.parameter_jacobian(q, v, t) if parameters else None)

    def with_dynamics(self, dynamics) -> "ControlLaw":
        """This law bound to its mode's :class:`~hybridkit.simulation.dynamics.ModeDynamics`
        (a law that needs the mode's M and h, as input-output linearisation does); the
        dynamics call it when built and again with each step's :meth:`with_parameters`. The
        default needs nothing and returns self."""
        return self

    def describe(self) -> str:
        """One line for ``hybridkit validate``."""
        return self.kind
