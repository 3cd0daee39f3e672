"""Every file in examples/ runs as its docstring says, and .ci/run finds the README's commands
(issue 28 item 1: the README's Quick start is the project's first test)."""

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = sorted(p for p in (ROOT / "examples").iterdir() if p.is_file())
CLI = [sys.executable, "-c", "import sys; from hybridkit.cli import main; sys.exit(main(sys.argv[1:]))"]


def _command(path: Path) -> list[str]:
    """How a user runs the example: a script with Python, a controller spec with ``run`` (as
    examples/saturated_control.py documents it)."""
    if path.suffix == ".py":
        return [sys.executable, str(path)]
    if path.suffix == ".yaml":
        return CLI + ["run", str(ROOT / "gaits" / "running_level.json"), "--controller",
                      str(path), "--perturb=-0.05", "--steps", "40"]
    raise AssertionError(f"{path}: no rule for running this kind of example; add one here")


@pytest.mark.parametrize("path", EXAMPLES, ids=[p.name for p in EXAMPLES])
def test_example_runs(path):
    done = subprocess.run(_command(path), cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, f"{path.name}: exit {done.returncode}\n{done.stderr}"


def test_one_step_example_completes_the_step():
    done = subprocess.run([sys.executable, str(ROOT / "examples" / "run_one_step.py")],
                          cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert done.stdout.startswith("status: ok"), done.stdout
    assert "stance -> flight" in done.stdout and "flight -> stance" in done.stdout


def test_ci_runs_the_readme_commands_as_written():
    sys.path.insert(0, str(ROOT / ".ci"))
    try:
        from readme_block import block_under
    finally:
        sys.path.pop(0)
    readme = (ROOT / "README.md").read_text()
    quick = block_under("Quick start", readme)
    assert "python examples/run_one_step.py" in quick and "hybridkit" in quick
    assert "pytest" in block_under("Tests", readme)
    lines = (ROOT / ".ci" / "run").read_text().splitlines()
    tests, quick = block_under("Tests", readme).strip(), quick.strip()
    assert tests in lines and quick in lines                   # README's commands, verbatim
    assert lines.index(tests) < lines.index(quick)             # the tests first, then the demo
