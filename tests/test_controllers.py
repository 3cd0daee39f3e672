"""Controller designs verify their own results on random and real linearised maps."""

import numpy as np
import pytest
from hybridkit.controllers import (
    DLQR,
    DelayedFeedback,
    DesignError,
    LinearOGY,
    NonlinearOGY,
    PolePlacement,
    controller_from,
    load_controller,
)
from hybridkit.controllers.pole_placement import POLE_TOLERANCE, deadbeat_gain
from scipy.linalg import solve_discrete_are

from hybridkit.errors import SpecError
from hybridkit.gait.metrics import real_eigenvalues_above_one, tdfc_verdict

ROOT = __import__("pathlib").Path(__file__).resolve().parent.parent


@pytest.fixture
def pair(unstable_pair):
    return unstable_pair


def attach(ctrl, a, b, x_star=None):
    x_star = np.zeros(8) if x_star is None else x_star
    return ctrl.attach(x_star, np.zeros(b.shape[1]), a, b)


@pytest.mark.parametrize("rule", ["least_effort", "robust"])
@pytest.mark.parametrize("radius", [0.1, 0.2, 0.5, 0.9])
def test_pole_placement_places_poles(pair, radius, rule):
    a, b = pair
    c = attach(PolePlacement(radius=radius, eigenvectors=rule), a, b, x_star=np.ones(8))
    closed, poles = a - b @ c.K, np.linspace(0, radius, 8)
    if rule == "robust":
        np.testing.assert_allclose(np.sort(np.linalg.eigvals(closed).real), poles, atol=1e-6)
    else:       # nearly defective: the eigenvector residual is the exact check (module doc)
        v = c.closed_loop_eigenvectors
        assert np.linalg.norm(closed @ v - v * poles) <= 1e-10 * np.linalg.norm(closed) \
            * np.linalg.norm(v)
        assert np.max(np.abs(np.sort(np.linalg.eigvals(closed).real) - poles)) <= POLE_TOLERANCE


def test_deadbeat_is_nilpotent(pair):
    a, b = pair
    k = deadbeat_gain(a, b)
    closed = a - b @ k
    assert np.linalg.norm(closed @ closed) <= 1e-9 * np.linalg.norm(a) ** 2
    full = deadbeat_gain(a, np.hstack((b, b[:, :2] + 1.0, b[:, :1] * 2 + 0.3)))   # rank(B) = n
    assert full.shape == (9, 8)


def test_dlqr_matches_riccati(pair):
    a, b = pair
    q, r = np.eye(8), 0.1 * np.eye(6)
    c = attach(DLQR(Q=1.0, R=0.1), a, b)
    s = solve_discrete_are(a, b, q, r)
    k = np.linalg.solve(r + b.T @ s @ b, b.T @ s @ a)
    np.testing.assert_allclose(c.K, k, rtol=1e-6, atol=1e-9)
    assert np.max(np.abs(np.linalg.eigvals(a - b @ c.K))) < 1


@pytest.mark.parametrize("radius", [0.0, 0.2, 0.7])
def test_linear_ogy_radius_and_manifold(pair, radius):
    a, b = pair
    c = attach(LinearOGY(radius=radius, candidates=5, select="min_gain"), a, b)
    rho = np.max(np.abs(np.linalg.eigvals(a - b @ c.K)))
    assert rho <= radius + 1e-7
    np.testing.assert_allclose(c.K, np.linalg.solve(c.C @ b, c.C @ a))    # eq. 30
    # the next state lies on the manifold C dx = 0 for the linear model
    dx = np.random.default_rng(1).normal(size=8)
    assert np.linalg.norm(c.C @ (a @ dx - b @ (c.K @ dx))) <= 1e-9 * np.linalg.norm(dx) * np.linalg.norm(a)
    gains = sorted(np.linalg.norm(k) for _, k in c.candidates)
    assert np.linalg.norm(c.K) == pytest.approx(gains[0])


def test_ogy_refuses_more_controls_than_states(pair):
    a, _ = pair
    b = np.random.default_rng(2).normal(size=(8, 48))
    with pytest.raises(DesignError, match="no more controls than states"):
        attach(LinearOGY(radius=0.2), a, b)


def test_nonlinear_ogy_is_exact_on_a_linear_plant(pair):
    """On a linear plant rho = 0, so eq. 33 reduces to eq. 30."""
    a, b = pair
    lin = attach(LinearOGY(radius=0.3, candidates=3), a, b)
    non = attach(NonlinearOGY(radius=0.3, candidates=3), a, b)
    x = np.random.default_rng(3).normal(size=8) * 0.01
    for k in range(4):
        u_lin, u_non = lin(k, x), non(k, x)
        np.testing.assert_allclose(u_lin, u_non, atol=1e-12)
        x = a @ x + b @ u_lin
    assert max(np.linalg.norm(r) for r in non.rho) <= 1e-12


def test_delayed_feedback_and_ushio(pair):
    a, b = pair
    eig = np.linalg.eigvals(a)
    verdict = tdfc_verdict(eig)
    assert verdict["excluded"] == (real_eigenvalues_above_one(eig) % 2 == 1)
    c = attach(DelayedFeedback(starts=2, seed=0), a, b)
    if verdict["excluded"]:
        assert c.spectral_radius >= 1.0 - 1e-9          # Ushio: no K can stabilise it


def test_uncontrollable_pair_is_refused():
    a = np.diag([2.0, 0.5, 0.3])
    b = np.array([[0.0], [1.0], [1.0]])
    with pytest.raises(DesignError, match="not controllable"):
        PolePlacement(radius=0.2).attach(np.zeros(3), np.zeros(1), a, b)


def test_specs_load_and_user_class(tmp_path):
    for spec in sorted((ROOT / "controllers").glob("*.yaml")):
        ctrl, doc = load_controller(spec)
        assert type(ctrl).__name__ == doc["class"]
    bad = tmp_path / "bad.yaml"
    bad.write_text("class: Nope\n")
    with pytest.raises(SpecError, match="unknown controller 'Nope'"):
        load_controller(bad)
    ctrl = controller_from("hybridkit.controllers:PolePlacement", {"radius": 0.1})
    assert isinstance(ctrl, PolePlacement)
