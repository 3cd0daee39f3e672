"""The phase variable of a law's references (issue 30 item 1): s, normalised over the step,
affine in the configuration and the mode's time,

    s(q, t) = sigma . q + sigma_t t + s_0,

either time, s = t / T (``phase: {duration: T}``), or a monotone configuration quantity
theta = c . q, s = (theta - theta_start) / (theta_end - theta_start) (``phase: {coordinates:
{JOINT: c_j, ...}, start: theta_start, end: theta_end}``), for a walker the stance leg's
absolute angle, as in HZD (Westervelt et al. 2007, section 6.2). Its rate is s_dot = sigma . v
+ sigma_t, and s_ddot = sigma . a. Nothing clamps s: a Bezier reference continues as its
polynomial past s = 1, so the law stays smooth when a step runs long.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Phase", "read_phase"]


@dataclass(frozen=True)
class Phase:
    """s = ``row`` . q + ``rate`` t + ``offset``; ``label`` says what it is."""

    row: np.ndarray
    rate: float
    offset: float
    label: str

    def value(self, q: np.ndarray, t: float) -> float:
        return float(self.row @ q + self.rate * t + self.offset)

    def speed(self, v: np.ndarray) -> float:
        """ds/dt along the motion, sigma . v + sigma_t."""
        return float(self.row @ v + self.rate)


def read_phase(reader, doc, path: tuple, nv: int) -> Phase:
    """The ``phase:`` mapping ``doc`` at YAML ``path`` (``reader``: the graph's reader)."""
    if not isinstance(doc, dict):
        raise reader.src.error(path, "expected 'phase: {duration: <s>}' or 'phase: "
                               "{coordinates: {JOINT: weight, ...}, start: <rad>, end: <rad>}'")
    if "duration" in doc:
        doc = reader.mapping(doc, path, {"duration"}, {"duration"})
        duration = reader.number(doc["duration"], path + ("duration",), positive=True)
        return Phase(np.zeros(nv), 1.0 / duration, 0.0, f"t / {duration:g} s")
    doc = reader.mapping(doc, path, {"coordinates", "start", "end"},
                         {"coordinates", "start", "end"})
    weights = doc["coordinates"]
    if not isinstance(weights, dict) or not weights:
        raise reader.src.error(path + ("coordinates",), "expected a mapping JOINT: weight "
                               "(theta = sum of weight * joint coordinate)")
    c = np.zeros(nv)
    for joint, weight in weights.items():
        j = reader.joint(joint, path + ("coordinates", joint))
        c[reader.robot.coordinate(j)] += reader.number(weight, path + ("coordinates", joint))
    if not c.any():
        raise reader.src.error(path + ("coordinates",), "expected a weight other than 0 on at "
                               "least one joint (theta = c . q would be constant)")
    start = reader.number(doc["start"], path + ("start",))
    end = reader.number(doc["end"], path + ("end",))
    if end == start:
        raise reader.src.error(path + ("end",), f"expected an end other than the start "
                               f"({start:g}): s = (theta - start) / (end - start)")
    terms = " + ".join(f"{w:g} {j}" for j, w in weights.items())
    return Phase(c / (end - start), 0.0, -start / (end - start),
                 f"({terms} - {start:g}) / ({end:g} - {start:g})")
