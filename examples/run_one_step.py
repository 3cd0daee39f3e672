"""Simulate one running step of the kneed biped and print what happened.

Usage: python examples/run_one_step.py [GRAPH.yaml]
"""

import sys
from pathlib import Path

import numpy as np

import hybridkit

graph = Path(sys.argv[1]) if len(sys.argv) > 1 else \
    Path(__file__).resolve().parent.parent / "gaits" / "running.yaml"
system = hybridkit.load_graph(graph)
# A touchdown state (rad, rad/s) and constant torques (N m) for stance and flight (eq. 22).
x0 = np.array([0.229, -1.014, -0.46, -1.493, -5.307, -2.382, -0.027, 3.513])
u = np.array([13.7, 17.6, -20.7, 9.5, -38.0, 26.5])
run = hybridkit.simulate(system, x0, u, steps=1)
print(f"status: {run.status.value} {run.message}")
for tr in run.transitions:
    impulse = "" if tr.impulse is None else f", impulse {np.round(tr.impulse, 3)} N s"
    print(f"  t = {tr.time:.6f} s: {tr.source} -> {tr.target}{impulse}")
print("x(0) =", np.round(run.sections[0], 4))
if len(run.sections) > 1:
    print("x(1) =", np.round(run.sections[1], 4))
