"""Central differences of the gait NLP's values in its unknowns, for the tests of its exact
Jacobians (tests/test_shooting.py, test_gait_problem.py, test_segments.py)."""

import numpy as np


def central_columns(values, z, columns, relative_step: float = 1e-6) -> np.ndarray:
    """(values(z + h e_i) - values(z - h e_i)) / 2h for each i in ``columns``, one column
    each, with h = relative_step * max(1, |z_i|)."""
    cols = []
    for i in columns:
        h = relative_step * max(1.0, abs(z[i]))
        plus, minus = z.copy(), z.copy()
        plus[i] += h
        minus[i] -= h
        cols.append((values(plus) - values(minus)) / (2 * h))
    return np.column_stack(cols)
