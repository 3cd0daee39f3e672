"""docs/tutorial.md runs as written: its ```python and ```bash blocks, in order, in a copy of
the shipped data folders; an ```output block lists lines that the block before it prints.

Python blocks share one namespace (like a notebook); bash blocks run in a subprocess and must
exit 0. In an output block ``...`` stands for any text, and each number must match the printed
one to the last digit shown (one unit of tolerance, for rounding).
"""

import re
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
TUTORIAL = ROOT / "docs" / "tutorial.md"
FENCE = re.compile(r"^```(\w*)[^\n]*\n(.*?)^```[ \t]*$", re.S | re.M)
NUMBER = r"[-+]?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?"


def tutorial_blocks():
    """[(language, code, first line, expected output or None)] of the runnable blocks."""
    text = TUTORIAL.read_text()
    blocks = []
    for match in FENCE.finditer(text):
        lang, body = match.group(1), match.group(2)
        line = text.count("\n", 0, match.start()) + 2
        if lang in ("python", "bash"):
            blocks.append([lang, body, line, None])
        elif lang == "output":
            assert blocks and blocks[-1][3] is None, f"docs/tutorial.md:{line}: an output block " \
                "must follow a python or bash block"
            blocks[-1][3] = body
    return blocks


def _pattern(expected_line: str):
    """Regex of an expected line (numbers captured, ``...`` any text) and its numbers."""
    parts, numbers = [], []
    for chunk in (c.strip() for c in expected_line.split("...")):
        pos = 0
        for m in re.finditer(NUMBER, chunk):
            parts.append(r"\s+".join(map(re.escape, chunk[pos:m.start()].split(" "))))
            parts.append(f"({NUMBER})")
            numbers.append(m.group(0))
            pos = m.end()
        parts.append(r"\s+".join(map(re.escape, chunk[pos:].split(" "))))
        parts.append(".*?")
    return re.compile("".join(parts[:-1])), numbers


def _tolerance(token: str) -> float:
    mantissa, _, exponent = token.lower().partition("e")
    decimals = len(mantissa.partition(".")[2]) if "." in mantissa else 0
    return 10.0 ** (int(exponent or 0) - decimals) if "." in mantissa or exponent else 0.0


def check_output(expected: str, actual: str, where: str) -> None:
    """Every expected line matches an actual line, in order, numbers to their printed digits."""
    lines = actual.splitlines()
    pos = 0
    for want in filter(str.strip, expected.splitlines()):
        pattern, numbers = _pattern(want)
        for i in range(pos, len(lines)):
            m = pattern.search(lines[i])
            if m and all(abs(float(got) - float(n)) <= 1.000001 * _tolerance(n)
                         for got, n in zip(m.groups(), numbers)):
                pos = i + 1
                break
        else:
            raise AssertionError(f"{where}: expected a line like\n  {want}\nin the output\n{actual}")


@pytest.mark.parametrize("line, text, ok", [
    ("step 0.7345 s ... COT 0.0000", "step 0.73451 s, residual 1e-14, COT 0.0", True),
    ("step 0.7345 s", "step 0.7347 s", False),
    ("settled at step 23", "settled at step 24", False),
    ("eig 1.2e-3", "eig 0.00125", True),
])
def test_output_matching(line, text, ok):
    if ok:
        check_output(line, text, "here")
    else:
        with pytest.raises(AssertionError):
            check_output(line, text, "here")


def test_tutorial_runs(tmp_path, monkeypatch, capsys):
    for folder in ("gaits", "urdf", "controllers"):
        shutil.copytree(ROOT / folder, tmp_path / folder)
    monkeypatch.chdir(tmp_path)
    namespace = {"__name__": "__tutorial__"}
    blocks = tutorial_blocks()
    assert any(b[0] == "bash" for b in blocks) and any(b[3] for b in blocks)
    for lang, code, line, expected in blocks:
        where = f"docs/tutorial.md:{line}"
        if lang == "python":
            capsys.readouterr()
            exec(compile("\n" * (line - 1) + code, str(TUTORIAL), "exec"), namespace)
            out = capsys.readouterr().out
        else:
            proc = subprocess.run(["bash", "-euo", "pipefail", "-c", code], cwd=tmp_path,
                                  capture_output=True, text=True, timeout=300)
            assert proc.returncode == 0, f"{where}: exit {proc.returncode}\n{proc.stderr}"
            out = proc.stdout
        if expected:
            check_output(expected, out, where)
