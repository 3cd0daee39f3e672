"""The controller protocol: one decision per step, at the Poincare section (DESIGN.md 5).

A controller is designed on the linearised map dx(k+1) = A dx(k) + B du(k) about the gait
(x*, u*) and then, once per step, maps the section state x(k) (and its own history) to the
controls u(k) of the whole next step. Subclass :class:`Controller` and implement
:meth:`design` and :meth:`control`; name the subclass in a spec as ``module:Class``.

A controller that plans on the full map sets ``NEEDS_MAP``: :meth:`Controller.attach` then
takes the :class:`~hybridkit.map.poincare.PoincareMap` (``pmap``), which :meth:`Controller.predict`
(P(x, u) with the step's status and events) and :meth:`Controller.linearize_at` (the exact
(A, B) there) evaluate. :meth:`Controller.step_report` adds keys to the run file's step entry.
"""

from __future__ import annotations

import difflib

import numpy as np

from hybridkit.errors import ControlError, quoted

__all__ = ["Controller", "DesignError", "ParameterError", "number"]


class DesignError(ValueError):
    """A controller design that cannot be done (uncontrollable pair, singular CB, ...)."""


class ParameterError(DesignError):
    """A spec parameter outside its domain: bad input (the command line exits 2), not a
    design that failed. ``key`` names the parameter, ``message`` what was expected."""

    def __init__(self, key: str, message: str):
        self.key, self.message = key, message
        super().__init__(f"{key}: {message}")


def _finite(value) -> bool:
    try:
        return bool(np.isfinite(float(value)))
    except OverflowError:                          # an integer beyond a float's range
        return False


def number(params: dict, key: str, default, *, low: float | None = None,
           high: float | None = None, integer: bool = False):
    """``params[key]`` (else ``default``): a finite number (an integer if ``integer``) in
    [low, high) (each bound optional); ParameterError otherwise."""
    value = params.get(key, default)
    kind = int if integer else (int, float)
    ok = (not isinstance(value, bool) and isinstance(value, kind) and _finite(value)
          and (low is None or value >= low) and (high is None or value < high))
    if not ok:
        what = "an integer" if integer else "a number"
        where = (f" in [{low:g}, {high:g})" if low is not None and high is not None else
                 f" >= {low:g}" if low is not None else f" < {high:g}" if high is not None else "")
        raise ParameterError(key, f"expected {what}{where}, got {quoted(value)}")
    return value


class Controller:
    """Base class. ``params`` are the spec's parameters; :meth:`design` fills in the gains.

    Attributes after design: ``x_star``, ``u_star``, ``A``, ``B``. ``history`` holds the
    (x, u) pairs of the steps so far; :meth:`reset` clears it before a run.
    """

    PARAMETERS: tuple[str, ...] | None = None
    """Names of the spec parameters; None accepts any name (a user class checks its own)."""
    NEEDS_MAP: bool = False
    """Whether :meth:`design` and :meth:`control` evaluate the Poincare map (``pmap``)."""

    def __init__(self, **params):
        self.params = params
        self.history: list[tuple[np.ndarray, np.ndarray]] = []
        self.x_star = self.u_star = self.A = self.B = None
        self.pmap = None

    @classmethod
    def validate(cls, params: dict, n: int | None = None, m: int | None = None) -> None:
        """Raise ParameterError for an unknown parameter (with the closest known name) or one
        outside its domain (:meth:`check_params`); ``n``, ``m`` the numbers of states and
        controls when known."""
        for key in params:
            if cls.PARAMETERS is not None and key not in cls.PARAMETERS:
                lower = {name.lower(): name for name in cls.PARAMETERS}
                close = difflib.get_close_matches(str(key).lower(), lower, n=1)
                hint = f"did you mean '{lower[close[0]]}'? " if close else ""
                raise ParameterError(str(key), f"unknown parameter of {cls.__name__}; {hint}"
                                     f"expected one of: {', '.join(cls.PARAMETERS)}")
        cls.check_params(params, n, m)

    @classmethod
    def check_params(cls, params: dict, n: int | None = None, m: int | None = None) -> None:
        """Raise ParameterError for a parameter outside its domain (shapes too when ``n`` and
        ``m`` are given). The base class accepts everything."""

    # -- to implement -----------------------------------------------------------------
    def design(self, A: np.ndarray, B: np.ndarray) -> None:
        """Compute the gains from the linearised map; raise DesignError if impossible."""
        raise NotImplementedError

    def control(self, k: int, x: np.ndarray) -> np.ndarray:
        """Controls u(k) for the step starting at section state x(k)."""
        raise NotImplementedError

    # -- provided ---------------------------------------------------------------------
    def attach(self, x_star: np.ndarray, u_star: np.ndarray, A: np.ndarray, B: np.ndarray,
               *, pmap=None):
        """Design about the fixed point (x*, u*) with A = dP/dx, B = dP/du; returns self.

        ``pmap`` is the gait's :class:`~hybridkit.map.poincare.PoincareMap` (required when
        ``NEEDS_MAP``; DesignError without it)."""
        if self.NEEDS_MAP and pmap is None:
            raise DesignError(f"{type(self).__name__} plans on the Poincare map: expected "
                              "attach(..., pmap=PoincareMap(gait.system)), got no map "
                              "(hybridkit.control.closed_loop.design_controller passes it)")
        self.x_star = np.asarray(x_star, dtype=float)
        self.u_star = np.asarray(u_star, dtype=float)
        self.A, self.B = np.asarray(A, dtype=float), np.asarray(B, dtype=float)
        self.pmap = pmap
        self.validate(self.params, *self.B.shape)
        self.design(self.A, self.B)
        return self

    def predict(self, x: np.ndarray, u: np.ndarray):
        """P(x, u) on the full model: a :class:`~hybridkit.map.poincare.PoincareResult` (its
        ``status`` says whether the step fails, ``transitions`` holds its events)."""
        return self.pmap(x, u)

    def linearize_at(self, x: np.ndarray, u: np.ndarray):
        """The exact (A, B) of P at (x, u): a :class:`~hybridkit.map.linearize.LinearMap` (its
        ``result`` the step, ``events`` the pre-reset sensitivities); SimulationError when
        the step fails."""
        from hybridkit.map.linearize import linearize
        return linearize(self.pmap, x, u)

    def spec_inputs(self) -> dict:
        """{path: what} of the files the spec's parameters refer to (inputs a command may not
        overwrite); none by default."""
        return {}

    def step_report(self) -> dict:
        """Keys the last :meth:`control` call adds to its run-file step entry (DESIGN.md
        section 6: finite numbers, strings, None); none by default."""
        return {}

    def reset(self) -> None:
        self.history = []

    def __call__(self, k: int, x: np.ndarray) -> np.ndarray:
        u = np.asarray(self.control(k, np.asarray(x, dtype=float)), dtype=float)
        if self.u_star is not None and (u.shape != self.u_star.shape or not np.all(np.isfinite(u))):
            raise ControlError(f"{type(self).__name__}.control at step {k}: expected "
                               f"{self.u_star.size} finite controls, got {quoted(u.tolist())}")
        self.history.append((np.asarray(x, dtype=float).copy(), u.copy()))
        return u

    def closed_loop_matrix(self) -> np.ndarray | None:
        """A - B K for linear state feedback (None when the law is not of that form)."""
        gain = getattr(self, "K", None)
        return None if gain is None else self.A - self.B @ gain

    def closed_loop_eigenvalues(self) -> np.ndarray | None:
        m = self.closed_loop_matrix()
        return None if m is None else np.linalg.eigvals(m)

    def describe(self) -> dict:
        """What the design achieved, for run files and tables."""
        eig = self.closed_loop_eigenvalues()
        out = {"class": type(self).__name__, "params": self.params}
        if eig is not None:
            out["closed_loop_spectral_radius"] = float(np.max(np.abs(eig)))
            out["gain_norm"] = float(np.linalg.norm(self.K))
        return out


class StateFeedback(Controller):
    """u = u* - K (x - x*) (paper eq. 26, with DESIGN.md's sign convention)."""

    K: np.ndarray

    def control(self, k: int, x: np.ndarray) -> np.ndarray:
        return self.u_star - self.K @ (x - self.x_star)


def uncontrollable_modes(A: np.ndarray, B: np.ndarray, tol: float = 1e-9) -> list[complex]:
    """Eigenvalues lambda of A with rank [A - lambda I, B] < n (Popov-Belevitch-Hautus).

    The PBH test is used instead of the rank of [B, AB, ...], whose powers of A make the rank
    decision meaningless when |eig(A)| is large.
    """
    n = A.shape[0]
    out = []
    for lam in np.linalg.eigvals(A):
        s = np.linalg.svd(np.hstack((A - lam * np.eye(n), B)), compute_uv=False)
        if s[-1] <= tol * s[0]:
            out.append(complex(lam))
    return out


def check_radius(controller: Controller, radius: float, tol: float = 1e-6) -> None:
    """Design verification: the closed-loop spectral radius is within ``radius``."""
    eig = controller.closed_loop_eigenvalues()
    rho = float(np.max(np.abs(eig)))
    if rho > radius + tol:
        raise DesignError(f"{type(controller).__name__}: closed-loop spectral radius {rho:.4g} "
                          f"exceeds the requested {radius:.4g}")
