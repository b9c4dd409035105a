"""Planted perception faults: a constant bias on what the controllers see.

``BiasedSource(inner, {"y": 12.0})`` passes the inner source's estimate on with 12 m added
to y inside the monitored window (x < x0, where the paper's disturbances act).  It is the
simplest perception fault whose cause is known by construction, which is what the
root-cause diagnosis is tested against (tests/test_falsify_diagnose.py); a campaign
declares it with ``bias.STATE`` parameters.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping

from specmon.errors import InputError

from ..seam import CONTROL_STATES, AircraftState, StateSource, TruthSource


@dataclass
class BiasedSource:
    bias: Mapping[str, float]
    inner: StateSource = field(default_factory=TruthSource)
    x0: float = 800.0

    def __post_init__(self):
        unknown = sorted(set(self.bias) - set(CONTROL_STATES))
        if unknown:
            raise InputError(f"unknown biased state(s) {', '.join(unknown)}; known: {', '.join(CONTROL_STATES)}",
                             "bias")
        self.name = f"{getattr(self.inner, 'name', 'source')}+bias"

    def reset(self, runway, seed: int) -> None:
        self.inner.reset(runway, seed)

    def observe(self, truth: AircraftState) -> AircraftState:
        seen = self.inner.observe(truth)
        if truth.x >= self.x0:
            return seen
        return seen.with_(**{k: getattr(seen, k) + b for k, b in self.bias.items()})

    def describe(self) -> dict:
        inner = getattr(self.inner, "describe", None)
        return {"bias": dict(self.bias), "x0": self.x0, "inner": getattr(self.inner, "name", "")} | (
            {"inner_describe": inner()} if callable(inner) else {})
