"""The cost of a control law (issue 30 item 4): P(x, u) and exact (A, B) with a law against
without, on the same gait.

Usage: python benchmarks/bench_law.py

On the Table 3 gait (gaits/running_level_table3.json) with a swing-knee PD toward the gait's
own step in flight (kp = 50, kd = 5; docs/control_laws.md), and on the five-link walker
(gaits/five_link_walker.json) with one on its swing knee in stance: the median wall time of
30 evaluations of P and of 10 linearisations, without the law and with it (the gait's own
graph with the law added, in a temporary folder), and their ratio. Then the HZD walker
(gaits/five_link_walker_hzd.json, virtual constraints in stance by input-output
linearisation) beside the open-loop walker it was fitted to: another gait of the same robot,
each step about as long; and one evaluation of the gait NLP (objective, rows and their
exact Jacobians) of each under the five-link walker's gait problem, the law in the loop for
the HZD walker (hybridkit.simulation.law_phase_flow).
"""

import json
import tempfile
from pathlib import Path

import yaml
from bench_poincare import median_time          # this folder's timer (run as a script)

from hybridkit import PoincareMap, linearize, load_gait
from hybridkit.gait.shooting import GaitConstraints, MultipleShooting

ROOT = Path(__file__).resolve().parent.parent
CASES = (("running_level_table3.json", "running.yaml", "flight", "knee_2_motor"),
         ("five_link_walker.json", "five_link_walker.yaml", "stance", "knee_2_motor"))


def with_law(folder: Path, gait_file: str, graph: str, mode: str, motor: str):
    """The shipped gait as a gait of its graph with a nominal PD on ``motor`` in ``mode``."""
    doc = yaml.safe_load((ROOT / "gaits" / graph).read_text())
    doc["robot"] = str((ROOT / "gaits" / doc["robot"]).resolve())
    doc["modes"][mode]["law"] = {"type": "pd", "reference": "nominal",
                                 "motors": {motor: {"kp": 50, "kd": 5}}}
    (folder / graph).write_text(yaml.safe_dump(doc, sort_keys=False))
    data = json.loads((ROOT / "gaits" / gait_file).read_text())
    data["graph"] = graph
    (folder / gait_file).write_text(json.dumps(data))
    return load_gait(folder / gait_file)


def main():
    with tempfile.TemporaryDirectory() as tmp:
        for gait_file, graph, mode, motor in CASES:
            rows = []
            for gait in (load_gait(ROOT / "gaits" / gait_file),
                         with_law(Path(tmp), gait_file, graph, mode, motor)):
                pmap = PoincareMap(gait.system)
                rows.append((median_time(lambda: pmap(gait.x, gait.u), 30),
                             median_time(lambda: linearize(pmap, gait.x, gait.u), 10)))
            (p0, l0), (p1, l1) = rows
            print(f"{gait_file} ({mode} PD on {motor}): P {p0 * 1e3:.1f} -> {p1 * 1e3:.1f} ms "
                  f"({p1 / p0:.1f}x), (A, B) {l0 * 1e3:.1f} -> {l1 * 1e3:.1f} ms ({l1 / l0:.1f}x)")
    rows = []
    problem = GaitConstraints(speed=0.7, joint_bounds=(("stance", "torso", -0.2, 0.2),),
                              min_step_length=0.3, stop_margin=0.05)
    for gait_file in ("five_link_walker.json", "five_link_walker_hzd.json"):
        gait = load_gait(ROOT / "gaits" / gait_file)
        pmap = PoincareMap(gait.system)
        shooting = MultipleShooting(pmap, problem)
        z = shooting.initial_guess(gait.x, gait.u)
        rows.append((median_time(lambda: pmap(gait.x, gait.u), 10),
                     median_time(lambda: linearize(pmap, gait.x, gait.u), 3),
                     median_time(lambda: shooting._evaluate(z), 3)))
    (p0, l0, n0), (p1, l1, n1) = rows
    print(f"five_link_walker.json -> five_link_walker_hzd.json (virtual constraints): P "
          f"{p0 * 1e3:.1f} -> {p1 * 1e3:.1f} ms ({p1 / p0:.1f}x), (A, B) {l0 * 1e3:.1f} -> "
          f"{l1 * 1e3:.1f} ms ({l1 / l0:.1f}x), one NLP evaluation {n0 * 1e3:.0f} -> "
          f"{n1 * 1e3:.0f} ms ({n1 / n0:.1f}x)")


if __name__ == "__main__":
    main()
