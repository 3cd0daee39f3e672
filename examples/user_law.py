"""A control law kind of your own (docs/control_laws.md): viscous damping of chosen motors,
tau_m = -c theta_dot_m, registered like a guard kind, put in the biped's flight by a graph
that copies gaits/running.yaml, then simulated and linearised exactly.

Usage: python examples/user_law.py
"""

import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

import hybridkit
from hybridkit.laws import ControlLaw, register_law
from hybridkit.map.linearize import linearize

ROOT = Path(__file__).resolve().parent.parent


@register_law
@dataclass(frozen=True)
class MotorDamping(ControlLaw):
    """tau_m = -c theta_dot_m on the motors named in ``motors`` (c in N m s/rad)."""

    kind = "motor_damping"
    keys = frozenset({"c", "motors"})

    rows: np.ndarray = None      # c_m of theta_m = c_m . q, one row per graph motor
    damped: np.ndarray = None    # 1 for a damped motor, 0 otherwise
    c: float = 0.0

    @classmethod
    def from_spec(cls, reader, doc, path, motors, coordinates):
        names = reader.sequence(doc.get("motors", list(motors)), path + ("motors",))
        for k, name in enumerate(names):
            reader.name(name, path + ("motors", k), list(motors), "motor of the graph's controls")
        damped = np.array([1.0 if m in names else 0.0 for m in motors])
        return cls(rows=coordinates, damped=damped,
                   c=reader.number(doc.get("c", 0.0), path + ("c",), minimum=0.0))

    def torque(self, q, v, t):
        return -self.c * self.damped * (self.rows @ v)

    def jacobian(self, q, v, t):      # exact: d tau/dq, d tau/dv, d tau/dt
        return (np.zeros_like(self.rows), -self.c * self.damped[:, None] * self.rows,
                np.zeros(len(self.rows)))


doc = yaml.safe_load((ROOT / "gaits" / "running.yaml").read_text())
doc["robot"] = str((ROOT / "gaits" / doc["robot"]).resolve())
doc["modes"]["flight"]["law"] = {"type": "motor_damping", "c": 2.0, "motors": ["hip_motor"]}
with tempfile.TemporaryDirectory() as folder:
    graph = Path(folder) / "running_damped.yaml"
    graph.write_text(yaml.safe_dump(doc, sort_keys=False))
    system = hybridkit.load_graph(graph)
gait = hybridkit.load_gait(ROOT / "gaits" / "running_level.json")
x, u = gait.x, gait.u * 0.999              # inside the efforts: a law clips at them
pmap = hybridkit.PoincareMap(system)
step = pmap(x, u)
print(f"law: {system.modes['flight'].law.describe()}; the step: {step.status.value}, "
      f"flight {step.durations['flight']:.4f} s, ||P(x*, u*) - x*|| = "
      f"{np.linalg.norm(step.x_next - x):.3g} (the law is not zero on the orbit)")
lin = linearize(pmap, x, u)
h = 1e-6
columns = []
for i in range(len(x)):
    dx = np.zeros(len(x))
    dx[i] = h * max(1.0, abs(x[i]))
    columns.append((pmap(x + dx, u).x_next - pmap(x - dx, u).x_next) / (2 * dx[i]))
error = np.abs(lin.A - np.column_stack(columns)).max() / np.abs(lin.A).max()
print(f"exact A through the law against central differences: {error:.1e} relative; "
      f"max |eig| {np.abs(lin.eigenvalues).max():.3f}")
assert step.ok and error < 1e-6
