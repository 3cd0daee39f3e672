"""Argument types of the command-line verbs: every number checked, with a one-line message.

Each verb's numeric options use one of these as their argparse ``type``, so a bad value is
refused (exit 2, naming the option) while the arguments are parsed, before any work starts:
counts have a least value (and some a largest), real numbers are finite and, where the
option has a range, inside it.
"""

from __future__ import annotations

import argparse
import math

from .errors import quoted

__all__ = ["finite_float", "float_in", "int_at_least", "int_in", "mode_joint_range",
           "mode_seconds", "name_torque", "non_negative_float", "non_negative_int",
           "objective_weights", "positive_float", "positive_int"]


def int_in(low: int, high: int | None = None):
    """An argparse type: an integer in [``low``, ``high``] (no upper bound when None)."""
    expected = ({0: "a non-negative integer", 1: "a positive integer"}.get(low, f"an integer >= {low}")
                if high is None else f"an integer in {low}..{high}")

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {expected}, got {quoted(text)}") from None
        if value < low or (high is not None and value > high):
            raise argparse.ArgumentTypeError(f"expected {expected}, got {quoted(text)}")
        return value
    return parse


def int_at_least(low: int):
    """An argparse type: an integer >= ``low``."""
    return int_in(low)


positive_int = int_at_least(1)
non_negative_int = int_at_least(0)


def float_in(low: float = -math.inf, high: float = math.inf, *, low_open: bool = False,
             high_open: bool = False, expected: str | None = None):
    """An argparse type: a finite number in the interval from ``low`` to ``high`` (each end
    open or closed); ``expected`` words the message ("a positive number", ...)."""
    if expected is None:
        expected = "a finite number" if (low, high) == (-math.inf, math.inf) else \
            f"a number in {'(' if low_open else '['}{low:g}, {high:g}{')' if high_open else ']'}"

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {expected}, got {quoted(text)}") from None
        inside = (math.isfinite(value) and (value > low if low_open else value >= low)
                  and (value < high if high_open else value <= high))
        if not inside:
            raise argparse.ArgumentTypeError(f"expected {expected}, got {quoted(text)}")
        return value
    return parse


finite_float = float_in()
positive_float = float_in(0.0, low_open=True, expected="a positive number")
non_negative_float = float_in(0.0, expected="a non-negative number")


def _pair(text: str, what: str, number, unit: str) -> tuple[str, float]:
    """``what`` = NAME=VALUE split, VALUE read by the argparse type ``number``."""
    name, sep, value = text.partition("=")
    if not sep or not name:
        raise argparse.ArgumentTypeError(f"expected {what}, got {quoted(text)}")
    try:
        return name, number(value)
    except argparse.ArgumentTypeError:
        raise argparse.ArgumentTypeError(f"expected {what} with {unit}, got "
                                         f"{quoted(text)}") from None


def mode_seconds(text: str) -> tuple[str, float]:
    """An argparse type: MODE=S, a mode name and a positive duration in seconds."""
    return _pair(text, "MODE=SECONDS", positive_float, "a positive number of seconds")


def name_torque(text: str) -> tuple[str, float]:
    """An argparse type: NAME=NM, a name and a positive torque in N m."""
    return _pair(text, "PHASE:MOTOR=NM", positive_float, "a positive number of N m")


def name_value(text: str) -> tuple[str, float]:
    """An argparse type: NAME=VALUE, a name and a finite number."""
    return _pair(text, "NAME=VALUE", finite_float, "a finite number")


def _numbers(text: str, count: int, number) -> tuple[float, ...] | None:
    """``count`` comma-separated numbers read by the argparse type ``number``, or None."""
    parts = text.split(",")
    if len(parts) != count:
        return None
    try:
        return tuple(number(part) for part in parts)
    except argparse.ArgumentTypeError:
        return None


def mode_joint_range(text: str) -> tuple[str, str, float, float]:
    """An argparse type: MODE:JOINT=LO,HI, a mode, a joint and two finite numbers LO < HI
    (rad or m): (mode, joint, lo, hi)."""
    key, sep, value = text.partition("=")
    mode, colon, joint = key.partition(":")
    if not (sep and colon and mode and joint):
        raise argparse.ArgumentTypeError(f"expected MODE:JOINT=LO,HI, got {quoted(text)}")
    pair = _numbers(value, 2, finite_float)
    if pair is None or not pair[0] < pair[1]:
        raise argparse.ArgumentTypeError(f"expected MODE:JOINT=LO,HI with two finite numbers "
                                         f"LO < HI (rad or m), got {quoted(text)}")
    return mode, joint, pair[0], pair[1]


def objective_weights(text: str) -> tuple[float, float]:
    """An argparse type: COT_W,TORQUE_W, two non-negative numbers, not both zero."""
    pair = _numbers(text, 2, non_negative_float)
    if pair is None or not any(pair):
        raise argparse.ArgumentTypeError(f"expected COT_W,TORQUE_W, two non-negative numbers "
                                         f"not both zero, got {quoted(text)}")
    return pair
