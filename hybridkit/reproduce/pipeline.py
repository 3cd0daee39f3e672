"""``reproduce``: run the two stages of steps through the cache, then write the report."""

from __future__ import annotations

import shutil
import sys
import time
import traceback
from pathlib import Path

from ..executor import make_executor
from .cache import Cache, Entry, step_key
from .experiments import execute, plan_stage1, plan_stage2
from .progress import bar
from .report import write_report

__all__ = ["reproduce"]


def _safe_execute(item, executor=None) -> dict:
    """:func:`execute`, with a step's exception turned into a ``failed`` result."""
    try:
        return execute(item, executor)
    except Exception as exc:  # noqa: BLE001 -- reported per step, never cached
        lines = traceback.format_exception_only(type(exc), exc)
        return {"failed": lines[-1].strip()}


def _run_steps(cache: Cache, steps, executor, label: str) -> dict:
    """{step name: Entry}: cache hits as they are, misses computed and committed."""
    entries, todo = {}, []
    for step in steps:
        key = step_key(step.kind, step.params, step.files)
        hit = cache.lookup(step.name, key)
        if hit is not None:
            entries[step.name] = hit
        else:
            todo.append((step, key, cache.scratch(step.name)))
    print(f"{label}: {len(steps) - len(todo)} of {len(steps)} steps from the cache",
          file=sys.stderr, flush=True)

    def item(step, scratch):
        return (step.kind, step.params, {k: str(v) for k, v in step.files.items()}, str(scratch))

    pooled = [t for t in todo if t[0].pooled]
    results = executor.map(_safe_execute, [item(s, d) for s, _, d in pooled],
                           progress=bar(label), label="steps") if pooled else []
    done = list(zip(pooled, results))
    for step, key, scratch in (t for t in todo if not t[0].pooled):
        print(f"{label}: {step.name} ...", file=sys.stderr, flush=True)
        done.append(((step, key, scratch), _safe_execute(item(step, scratch), executor)))
    for (step, key, scratch), result in done:
        if "failed" in result:
            print(f"{step.name}: failed: {result['failed']}", file=sys.stderr, flush=True)
            shutil.rmtree(scratch, ignore_errors=True)
            entries[step.name] = Entry(None, result, False)
        else:
            entries[step.name] = cache.commit(scratch, step.name, key, result)
    return {s.name: entries[s.name] for s in steps}


def reproduce(output: str | Path, *, quick: bool = False, fresh: bool = False,
              workers: int | None = None, scheduler: str | None = None) -> dict:
    """Run every experiment, write ``output/index.html`` and ``output/README.md``.

    Returns the report's summary (results.json): per step whether it was cached, the
    comparison rows and the wall time.
    """
    output = Path(output)
    start = time.perf_counter()
    cache = Cache(output / ".cache", fresh=fresh)
    with make_executor(scheduler, workers) as executor:
        steps, missing = plan_stage1(quick)
        entries = _run_steps(cache, steps, executor, "gaits and sweeps")
        gait_files = {name.removeprefix("gait-"): e.path / "gait.json"
                      for name, e in entries.items()
                      if name.startswith("gait-") and e.path is not None}
        entries |= _run_steps(cache, plan_stage2(quick, gait_files), executor,
                              "closed-loop runs and Table 3")
    return write_report(output, entries, missing, quick=quick,
                        seconds=time.perf_counter() - start)
