"""A small progress bar on stderr for the long steps (sweeps, Table 3, the step pools).

``bar(label)`` returns a ``progress(message)`` callable as hybridkit's sweeps and executors
take: a message ending in ``done/total`` moves the bar, any other message is printed on its
own line. On a terminal the bar redraws in place; otherwise it prints at most ten lines.
"""

from __future__ import annotations

import re
import sys
import time

__all__ = ["bar"]

WIDTH = 30
_COUNT = re.compile(r"(\d+)/(\d+)\s*$")


def bar(label: str, stream=None):
    """A progress callable drawing ``label [#####-----] done/total elapsed``."""
    stream = stream or sys.stderr
    start = time.perf_counter()
    state = {"tenth": -1}
    tty = stream.isatty()

    def progress(message: str) -> None:
        match = _COUNT.search(message)
        if match is None:
            stream.write(("\n" if tty and state["tenth"] >= 0 else "") + f"{label}: {message}\n")
            stream.flush()
            return
        done, total = int(match.group(1)), max(1, int(match.group(2)))
        filled = WIDTH * done // total
        line = (f"{label} [{'#' * filled}{'-' * (WIDTH - filled)}] {done}/{total} "
                f"{time.perf_counter() - start:.0f} s")
        tenth = 10 * done // total
        if tty:
            stream.write("\r" + line + ("\n" if done >= total else ""))
        elif tenth > state["tenth"]:
            stream.write(line + "\n")
        state["tenth"] = tenth
        stream.flush()
    return progress
