"""Argument types of the command-line verbs: numbers checked with a one-line message."""

from __future__ import annotations

import argparse
import math

__all__ = ["int_at_least", "mode_seconds", "non_negative_int", "positive_float", "positive_int"]


def int_at_least(low: int):
    """An argparse type: an integer >= ``low``."""
    expected = {0: "a non-negative integer", 1: "a positive integer"}.get(low,
                                                                       f"an integer >= {low}")

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {expected}, got {text!r}") from None
        if value < low:
            raise argparse.ArgumentTypeError(f"expected {expected}, got {text!r}")
        return value
    return parse


positive_int = int_at_least(1)
non_negative_int = int_at_least(0)


def positive_float(text: str) -> float:
    """An argparse type: a finite number > 0."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}") from None
    if not value > 0 or not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}")
    return value


def mode_seconds(text: str) -> tuple[str, float]:
    """An argparse type: MODE=S, a mode name and a positive duration in seconds."""
    mode, sep, value = text.partition("=")
    if not sep or not mode:
        raise argparse.ArgumentTypeError(f"expected MODE=SECONDS, got {text!r}")
    try:
        return mode, positive_float(value)
    except argparse.ArgumentTypeError:
        raise argparse.ArgumentTypeError(f"expected MODE=SECONDS with a positive number of "
                                         f"seconds, got {text!r}") from None
