"""Shared fixtures: the shipped robot and mode graph, the reference data."""

import json
from pathlib import Path

import numpy as np
import pytest

import hybridkit

ROOT = Path(__file__).resolve().parent.parent
DATA = Path(__file__).resolve().parent / "data"


@pytest.fixture(scope="session")
def running():
    return hybridkit.load_graph(ROOT / "gaits" / "running.yaml")


@pytest.fixture(scope="session")
def reference():
    return json.loads((DATA / "kneed_biped_reference.json").read_text())


@pytest.fixture
def unstable_pair():
    """A random (A, B) with one real unstable mode, 8 states and 6 controls (rank B = 6)."""
    rng = np.random.default_rng(4)
    a = rng.normal(size=(8, 8)) * 0.8
    a[0, 0] = 3.0
    return a, rng.normal(size=(8, 6))


def rel_err(a, b) -> float:
    """||a - b|| / ||b|| (DESIGN.md section 1)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    return float(np.linalg.norm(a - b) / np.linalg.norm(b))
