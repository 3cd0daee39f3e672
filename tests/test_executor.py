"""The executor interface: order, progress, errors, unreachable schedulers, sweeps through it."""

import socket
from pathlib import Path

import pytest

from hybridkit.cli import main
from hybridkit.executor import DaskExecutor, LocalExecutor, SchedulerError, make_executor

ROOT = Path(__file__).resolve().parent.parent


def _square(x):
    return x * x


def _fail_on_three(x):
    if x == 3:
        raise ValueError("three")
    return x


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.parametrize("workers", [1, 2])
def test_local_map_keeps_order_and_reports_progress(workers):
    messages = []
    with LocalExecutor(workers) as ex:
        assert ex.map(_square, range(7), progress=messages.append, label="sq") == \
            [x * x for x in range(7)]
    assert messages[-1] == "sq: 7/7" and len(messages) == 7


def test_progress_is_throttled_and_bad_worker_counts_are_refused():
    messages = []
    with LocalExecutor(1) as ex:
        ex.map(_square, range(45), progress=messages.append)
    assert len(messages) <= 20 and messages[-1] == "runs: 45/45"
    for workers in (0, -2, 1.5):
        with pytest.raises(ValueError, match="workers: expected a positive integer"):
            LocalExecutor(workers)


def test_task_error_is_raised():
    with LocalExecutor(2) as ex, pytest.raises(ValueError, match="three"):
        ex.map(_fail_on_three, range(5))


def test_make_executor_picks_local_without_scheduler():
    with make_executor(None, 3) as ex:
        assert isinstance(ex, LocalExecutor) and ex.workers == 3


def test_unreachable_scheduler_is_one_clear_error(capsys):
    address = f"tcp://127.0.0.1:{_free_port()}"
    with pytest.raises(SchedulerError, match=f"cannot reach the Dask scheduler at {address}"):
        DaskExecutor(address, timeout=2)
    with pytest.raises(SchedulerError, match="expected a scheduler address tcp://HOST:PORT"):
        DaskExecutor("127.0.0.1", timeout=2)
    code = main(["basin", str(ROOT / "gaits" / "running_level.json"), "--controller",
                 str(ROOT / "controllers" / "dlqr.yaml"), "--scheduler", address])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 1
    assert err == [f"hybridkit: cannot reach the Dask scheduler at {address} (Connection refused)"]


class _Recording(LocalExecutor):
    """An inline executor that remembers what it was asked to map."""

    def __init__(self):
        super().__init__(1)
        self.calls = []

    def map(self, fn, items, **kw):
        items = list(items)
        self.calls.append((fn.__name__, len(items)))
        return super().map(fn, items, **kw)


def test_slope_sweep_goes_through_the_executor():
    from hybridkit.gait.file import load_gait
    from hybridkit.gait.shooting import GaitConstraints
    from hybridkit.gait.sweeps import slope_sweep

    gait = load_gait(ROOT / "gaits" / "running_level.json")
    system = gait.system
    constraints = GaitConstraints(speed=system.gait.speed, clearance=system.gait.clearance)
    ex = _Recording()
    points = slope_sweep(system, gait.x, gait.u, [0.0], constraints, executor=ex,
                         progress=lambda m: None)
    assert ex.calls == [("_branch", 1)]              # one branch (upward from 0 deg)
    assert [p.slope_deg for p in points] == [0.0] and points[0].metrics is not None
    assert points[0].metrics.residual < 1e-6
