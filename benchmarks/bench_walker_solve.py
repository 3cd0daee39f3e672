"""Speed of the five-link walker's gait solve (issue 29 item 6: cold < 120 s, warm < 20 s).

Usage: python benchmarks/bench_walker_solve.py [--profile]

Runs make_gaits.sh's ``five-link`` commands in this process (``hybridkit gait guess``, then
``hybridkit gait solve gaits/five_link_walker.yaml --warm-start GUESS --clearance-of
stance:foot_2=0.02``) into a temporary folder, then the warm re-solve from the shipped gait
(``--warm-start gaits/five_link_walker.json``), without and with ``--stop-when-flat 15`` (the
COT stage from an optimum ends once its objective stops moving instead of on --max-iter),
and prints each one's wall time. With
``--profile`` each runs under cProfile and the time splits into the NLP's evaluations
(``MultipleShooting.evaluate``: the shooting flows with their sensitivities, of which
``phase_flow``), the confirmation by re-simulation and linearisation, and the rest (IPOPT
and CasADi), with IPOPT's iteration count.
"""

import argparse
import cProfile
import pstats
import sys
import tempfile
import time
from pathlib import Path

from hybridkit.cli import main as hybridkit

ROOT = Path(__file__).resolve().parent.parent
GRAPH = str(ROOT / "gaits" / "five_link_walker.yaml")
GUESS = ["gait", "guess", GRAPH, "--posture", "torso=0.05", "--posture", "knee_1=-0.3",
         "--posture", "knee_2=-0.5", "--step-length", "0.3", "--step-duration", "0.45"]
SOLVE = ["gait", "solve", GRAPH, "--clearance-of", "stance:foot_2=0.02"]
PARTS = (("NLP evaluations", "evaluate", "shooting.py"), ("  of which phase flows",
         "phase_flow", "phase_flow.py"), ("confirmation (re-simulation, A)", "_confirm",
         "solve.py"))


def _timed(argv, profile: bool) -> float:
    """Wall time (s) of one hybridkit command; with ``profile`` its split is printed."""
    profiler = cProfile.Profile() if profile else None
    t0 = time.perf_counter()
    code = profiler.runcall(hybridkit, argv) if profile else hybridkit(argv)
    seconds = time.perf_counter() - t0
    if code != 0:
        sys.exit(f"bench_walker_solve: hybridkit {' '.join(argv)} exited {code}")
    if profile:
        stats = pstats.Stats(profiler).stats
        for label, name, file in PARTS:
            cumulative = sum(v[3] for (f, _, n), v in stats.items()
                             if n == name and f.endswith(file))
            print(f"    {label:34s} {cumulative:7.1f} s ({cumulative / seconds:.0%})")
    return seconds


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--profile", action="store_true")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        guess, cold, warm = (str(Path(tmp) / n) for n in ("guess.json", "cold.json",
                                                            "warm.json"))
        t_guess = _timed(GUESS + ["-o", guess], args.profile)
        print(f"gait guess            {t_guess:7.1f} s")
        t_cold = _timed(SOLVE + ["--warm-start", guess, "-o", cold], args.profile)
        print(f"cold solve from it    {t_cold:7.1f} s (guess + solve {t_guess + t_cold:.1f} s)")
        shipped = ["--warm-start", str(ROOT / "gaits" / "five_link_walker.json")]
        t_warm = _timed(SOLVE + shipped + ["-o", warm], args.profile)
        print(f"warm re-solve         {t_warm:7.1f} s")
        t_flat = _timed(SOLVE + shipped + ["--stop-when-flat", "15", "-o", warm], args.profile)
        print(f"  --stop-when-flat 15 {t_flat:7.1f} s")


if __name__ == "__main__":
    main()
