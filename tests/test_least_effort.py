"""Least-effort pole placement: the poles it places, its exact cost gradient, its optimality."""

import control
import numpy as np
import pytest
from hybridkit.controllers import DesignError, PolePlacement
from hybridkit.controllers.least_effort import (
    _eigenvector_bases,
    _gain,
    _log_cost_and_gradient,
    expected_cost,
    least_effort_gain,
    lyapunov_sum,
)
from scipy.linalg import solve_discrete_lyapunov

from hybridkit.control.closed_loop import design_controller
from hybridkit.gait.file import load_gait

ROOT = __import__("pathlib").Path(__file__).resolve().parent.parent

POLES = np.linspace(0.0, 0.2, 8)


@pytest.fixture
def pair(unstable_pair):
    """The shared random pair and a start covariance Sigma = diag(s^2), s in [0.5, 2]."""
    sigma = np.diag(np.random.default_rng(5).uniform(0.5, 2.0, size=8) ** 2)
    return (*unstable_pair, sigma)


def test_expected_cost_is_the_sum_over_steps(pair):
    """J = E sum_k (dx' Q dx + du' R du) over dx_0 ~ Sigma, summed step by step."""
    a, b, sigma = pair
    k = np.asarray(control.place(a, b, POLES))
    q, r = 3.0 * np.eye(8), np.diag(np.linspace(1.0, 2.0, 6))
    closed, p, total = a - b @ k, sigma.copy(), 0.0
    for _ in range(200):                           # poles <= 0.2: 200 steps is the whole sum
        total += np.trace((q + k.T @ r @ k) @ p)
        p = closed @ p @ closed.T
    assert expected_cost(a, b, k, sigma, q, r)[0] == pytest.approx(total, rel=1e-9)


def test_log_cost_gradient_in_null_space_coordinates(pair):
    """The optimiser's log J is the expected cost, and its gradient (pulled back through
    K = W V^-1) matches central differences in the null-space coordinates."""
    a, b, sigma = pair
    q, r = 0.5 * np.eye(8), np.eye(6)
    bases = _eigenvector_bases(a, b, POLES)
    z = np.random.default_rng(1).standard_normal(sum(x.shape[1] for x in bases))
    value, grad = _log_cost_and_gradient(z, a, b, bases, sigma, q, r)
    k, _, _ = _gain(z, bases)
    assert value == pytest.approx(np.log(expected_cost(a, b, k, sigma, q, r)[0]), rel=1e-12)
    direction = np.random.default_rng(2).standard_normal(z.size)
    h = 1e-6
    central = (_log_cost_and_gradient(z + h * direction, a, b, bases, sigma, q, r)[0]
               - _log_cost_and_gradient(z - h * direction, a, b, bases, sigma, q, r)[0]) / (2 * h)
    assert grad @ direction == pytest.approx(central, rel=1e-6)


def test_doubling_sum_is_exact_at_a_nearly_defective_optimum():
    """At the basin10 gait's least-effort gain (cond(V) ~ 1e8) the doubling sum equals the
    step-by-step sum and SciPy's Lyapunov solver; a closed form through V^-1 was 39 % off."""
    gait = load_gait(ROOT / "gaits" / "running_level_basin10.json")
    controller = design_controller(PolePlacement(radius=0.2), gait)
    assert controller.eigenvector_condition > 1e6
    closed = controller.A - controller.B @ controller.K
    sigma = np.diag(gait.x ** 2)
    total, term = np.zeros((8, 8)), sigma.copy()
    for _ in range(600):                           # poles <= 0.2 and a transient: 600 is all
        total += term
        term = closed @ term @ closed.T
    doubled = lyapunov_sum(closed, sigma)
    assert np.linalg.norm(doubled - total) <= 1e-10 * np.linalg.norm(total)
    assert np.linalg.norm(solve_discrete_lyapunov(closed, sigma) - total) \
        <= 1e-8 * np.linalg.norm(total)
    assert lyapunov_sum(1.01 * np.eye(2), np.eye(2))[0, 0] == np.inf     # not Schur


def test_expected_cost_gradient_in_K(pair):
    """dJ/dK = 2 (R K - B' S A_cl) P against central differences."""
    a, b, sigma = pair
    k = np.asarray(control.place(a, b, POLES))
    q, r = np.eye(8), np.eye(6)
    _, grad = expected_cost(a, b, k, sigma, q, r)
    d = np.random.default_rng(3).standard_normal(k.shape)
    h = 1e-7
    central = (expected_cost(a, b, k + h * d, sigma, q, r)[0]
               - expected_cost(a, b, k - h * d, sigma, q, r)[0]) / (2 * h)
    assert np.sum(grad * d) == pytest.approx(central, rel=1e-5)


def test_places_the_poles_with_less_effort_than_place(pair):
    a, b, sigma = pair
    robust = np.asarray(control.place(a, b, POLES))
    placed = least_effort_gain(a, b, POLES, sigma, initial=robust)
    closed = a - b @ placed.K
    assert np.linalg.norm(closed @ placed.V - placed.V * POLES) <= 1e-9 * np.linalg.norm(closed) \
        * np.linalg.norm(placed.V)
    robust_cost = expected_cost(a, b, robust, sigma, np.zeros((8, 8)), np.eye(6))[0]
    assert placed.cost < 0.5 * robust_cost


def test_pole_placement_rules_and_errors(pair):
    a, b, _ = pair
    x_star = np.linspace(1.0, 2.0, 8)
    least = PolePlacement(radius=0.2).attach(x_star, np.zeros(6), a, b)      # auto, rank B = 6
    robust = PolePlacement(radius=0.2, eigenvectors="robust").attach(x_star, np.zeros(6), a, b)
    assert np.linalg.norm(least.K) < np.linalg.norm(robust.K)
    info = least.describe()
    assert info["closed_loop_spectral_radius"] == pytest.approx(0.2, abs=1e-3)
    assert info["eigenvector_condition"] >= 1.0 and info["expected_cost"] > 0
    assert info["eigenvectors"] == "least_effort" and robust.describe()["eigenvectors"] == "robust"
    assert "eigenvector_condition" not in robust.describe()
    full = np.hstack((b, a[:, :2]))                                           # rank B = 8
    assert PolePlacement(radius=0.2).attach(x_star, np.zeros(8), a, full).eigenvector_rule == "robust"
    with pytest.raises(DesignError, match="eigenvectors: expected one of auto, least_effort, robust"):
        PolePlacement(radius=0.2, eigenvectors="orthogonal").attach(x_star, np.zeros(6), a, b)
    with pytest.raises(DesignError, match="state_weight"):
        PolePlacement(radius=0.2, state_weight=-1).attach(x_star, np.zeros(6), a, b)
    with pytest.raises(DesignError, match="x\\*, which is zero"):
        PolePlacement(radius=0.2).attach(np.zeros(8), np.zeros(6), a, b)
    bad = [({"poles": [0.1j] * 8}, "poles: expected a list of 8 real numbers"),
           ({"poles": 0.3}, "poles: expected a list of 8"),
           ({"poles": [1.5] * 8}, "inside the unit circle"),
           ({"radius": 0, "eigenvectors": "x"}, "eigenvectors: expected one of"),
           ({"state_weight": True}, "state_weight: expected a number"),
           ({"state_weight": float("nan")}, "state_weight: expected a number"),
           ({"starts": 0}, "starts: expected an integer >= 1"),
           ({"radius": "a"}, "radius: expected a number")]
    for params, message in bad:
        with pytest.raises(DesignError, match=message):
            PolePlacement(**params).attach(x_star, np.zeros(6), a, b)
    with pytest.raises(ValueError, match="starts: expected at least 1"):
        least_effort_gain(a, b, POLES, np.eye(8), starts=0)
    assert PolePlacement(radius=0.2).describe()["class"] == "PolePlacement"   # before design
    least.params["eigenvectors"] = "robust"                                   # redesign
    least.design(a, b)
    assert least.eigenvector_condition is None and least.eigenvector_rule == "robust"
