"""Every shell and Python block of the README and docs/ is run by a test or says why not
(issue 16 item 5). Blocks marked ``<!-- run -->`` run here, in a copy of the repository."""

import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
RUN_ELSEWHERE = {"docs/tutorial.md": "tests/test_tutorial.py",
                 "docs/events.md": "tests/test_event_kinds.py"}
"""Pages whose every block another test runs."""
SHELL_OR_PYTHON = ("bash", "sh", "shell", "console", "python")
MARKER = re.compile(r"<!-- (run|run by (?P<by>\S+)|not run(?: as one block)?: (?P<why>.+)) -->")


def blocks():
    """(page, line, language, marker or None, text) of every fenced block."""
    pages = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
    for page in pages:
        lines = page.read_text().split("\n")
        i = 0
        while i < len(lines):
            if lines[i].startswith("```") and lines[i] != "```":
                end = next(j for j in range(i + 1, len(lines)) if lines[j].startswith("```"))
                before = next((lines[k] for k in range(i - 1, -1, -1) if lines[k].strip()), "")
                yield (page.relative_to(ROOT).as_posix(), i + 1, lines[i][3:].strip(),
                       MARKER.fullmatch(before.strip()), "\n".join(lines[i + 1:end]))
                i = end
            i += 1


CODE = [b for b in blocks() if b[2] in SHELL_OR_PYTHON and b[0] not in RUN_ELSEWHERE]


@pytest.mark.parametrize("page, line, language, marker, text", CODE,
                         ids=[f"{b[0]}:{b[1]}" for b in CODE])
def test_block_is_run_or_says_why_not(page, line, language, marker, text):
    assert marker is not None, f"{page}:{line}: expected <!-- run -->, <!-- run by FILE --> or " \
                               f"<!-- not run: reason --> before the block"
    if marker.group("by"):
        assert (ROOT / marker.group("by")).exists(), marker.group("by")
    for named in re.findall(r"tests/\w+\.py", marker.group(0)):
        assert (ROOT / named).exists(), f"{page}:{line}: {named} does not exist"


def test_pages_run_elsewhere_are_run():
    for page, test in RUN_ELSEWHERE.items():
        assert page in (ROOT / test).read_text(), f"{test} does not read {page}"


def _commands(text: str) -> list[list[str]]:
    """The block's command lines (continuations joined, comments dropped) as argv lists."""
    joined = re.sub(r"\\\n\s*", " ", text)
    out = []
    for line in joined.split("\n"):
        argv = shlex.split(line, comments=True)
        if argv:
            out.append(argv)
    return out


RUN = [b for b in CODE if b[3] is not None and b[3].group(1) == "run"]


@pytest.mark.parametrize("page, line, language, marker, text", RUN,
                         ids=[f"{b[0]}:{b[1]}" for b in RUN])
def test_run_blocks_succeed(tmp_path, page, line, language, marker, text):
    for folder in ("gaits", "urdf", "controllers", "examples"):
        shutil.copytree(ROOT / folder, tmp_path / folder)
    for argv in _commands(text):
        assert argv[0] in ("hybridkit", "python"), f"{page}:{line}: {argv[0]} is not run here"
        if argv[0] == "hybridkit":                   # the console script, by this interpreter
            argv[:1] = [sys.executable, "-c",
                        "import sys; from hybridkit.cli import main; sys.exit(main(sys.argv[1:]))"]
        else:
            argv[0] = sys.executable
        done = subprocess.run(argv, cwd=tmp_path, capture_output=True, text=True, timeout=300)
        assert done.returncode == 0, f"{page}:{line}: {' '.join(argv)}\n{done.stderr[-2000:]}"


LINK = re.compile(r'(?:<img [^>]*src="|\]\()(?P<target>[^")#\s]+)')


def test_relative_links_and_pictures_resolve():
    """Every relative link and picture of the README and docs/ names a file of the
    repository, relative to its page (a picture under docs/ written as docs/results/... is
    broken on GitHub)."""
    broken = []
    for page in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]:
        for match in LINK.finditer(page.read_text()):
            target = match["target"]
            if "://" in target or target.startswith("mailto:"):
                continue
            if not (page.parent / target).exists():
                broken.append(f"{page.relative_to(ROOT)}: {target}")
    assert not broken, broken
