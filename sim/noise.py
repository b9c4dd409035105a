"""Truth plus bounded noise per state: the falsifier's knob (Breach's noise inputs).

Each noisy state gets a signal in [−b, b]: either piecewise constant (a new level every
``hold_s`` seconds, as Breach's noise generators with control points) or sampled afresh at
every control step.  Levels are drawn uniformly from a seeded generator, or given
explicitly (``levels``, numbers in [−1, 1] scaled by the bound) so that an optimiser can
choose them.  Noise acts only inside the disturbance window (x < x0, paper §IV.C).

A bound is absolute (``y=6.5``, metres or degrees or m/s) or relative (``x=15%``: 15 % of
|x|; ``h=16%``: 16 % of the height above the touchdown elevation h_td, as in Table 2).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Mapping, Sequence

import numpy as np

from specmon.errors import InputError

from .seam import CONTROL_STATES, AircraftState

NOISE_MODES = ("piecewise", "sampled")


@dataclass(frozen=True)
class Bound:
    value: float
    relative: bool = False  # a fraction of |x| (x) or of the height above h_td (h)

    def amplitude(self, state: str, s: AircraftState, h_offset: float) -> float:
        if not self.relative:
            return self.value
        if state == "x":
            return self.value * abs(s.x)
        if state == "h":
            return self.value * abs(s.h + h_offset)
        return self.value * abs(getattr(s, state))

    def __str__(self) -> str:
        return f"{self.value * 100:g}%" if self.relative else f"{self.value:g}"


def parse_noise(items: Sequence[str], source: str = "--noise") -> dict[str, Bound]:
    """``["y=6.5", "x=15%"]`` -> bounds; unknown state names and bad numbers are an InputError."""
    out: dict[str, Bound] = {}
    for item in items:
        name, sep, text = item.partition("=")
        name = name.strip()
        if not sep:
            raise InputError(f"expected STATE=BOUND (e.g. y=6.5 or x=15%), got {item!r}", source)
        if name not in CONTROL_STATES:
            raise InputError(f"unknown state {name!r} in {item!r}; the controllers read "
                             f"{', '.join(CONTROL_STATES)}", source)
        text = text.strip()
        relative = text.endswith("%")
        try:
            value = float(text[:-1] if relative else text)
        except ValueError:
            raise InputError(f"bound {text!r} for {name} is not a number", source) from None
        if not math.isfinite(value) or value < 0:
            raise InputError(f"bound for {name} must be a finite number >= 0, got {text!r}", source)
        out[name] = Bound(value / 100.0 if relative else value, relative)
    return out


@dataclass
class NoisySource:
    """Truth plus bounded noise on the named states, inside the window x < ``x0``."""

    bounds: Mapping[str, Bound]
    mode: str = "piecewise"
    hold_s: float = 1.0
    x0: float = 800.0
    h_offset: float = 0.0  # threshold elevation − h_td, for relative h bounds
    levels: Mapping[str, Sequence[float]] | None = None  # chosen levels in [−1, 1]
    name: str = "noisy-truth"
    _rngs: dict | None = field(default=None, init=False, repr=False)
    _steps: int = field(default=0, init=False, repr=False)
    _t_start: float | None = field(default=None, init=False, repr=False)
    _drawn: dict[str, list[float]] = field(default_factory=dict, init=False, repr=False)

    def __post_init__(self):
        unknown = sorted(set(self.bounds) - set(CONTROL_STATES))
        if unknown:
            raise InputError(f"unknown noisy state(s) {', '.join(unknown)}; "
                             f"known: {', '.join(CONTROL_STATES)}", "noise")
        if self.mode not in NOISE_MODES:
            raise InputError(f"unknown noise mode {self.mode!r}; known: {', '.join(NOISE_MODES)}", "noise")
        if self.hold_s <= 0:
            raise InputError("noise hold time must be positive", "noise")

    def reset(self, runway, seed: int) -> None:
        # one generator per state, keyed by the state's name: adding a second noisy state
        # leaves the first one's sequence unchanged
        self._rngs = {k: np.random.default_rng([seed, CONTROL_STATES.index(k)]) for k in self.bounds}
        self._t_start = None
        self._steps = 0
        self._drawn = {k: [] for k in self.bounds}

    def _level(self, state: str, k: int) -> float:
        if self.levels is not None and state in self.levels:
            seq = self.levels[state]
            return float(np.clip(seq[min(k, len(seq) - 1)], -1.0, 1.0)) if len(seq) else 0.0
        drawn = self._drawn[state]
        while len(drawn) <= k:
            drawn.append(float(self._rngs[state].uniform(-1.0, 1.0)))
        return drawn[k]

    def observe(self, truth: AircraftState) -> AircraftState:
        if self._rngs is None:
            self.reset(None, 0)
        if truth.x >= self.x0:
            return truth
        if self._t_start is None:
            self._t_start = truth.t
        if self.mode == "piecewise":
            k = int((truth.t - self._t_start) / self.hold_s + 1e-9)
        else:
            k = self._steps
        self._steps += 1
        changes = {state: getattr(truth, state) + self._level(state, k) * bound.amplitude(state, truth, self.h_offset)
                   for state, bound in self.bounds.items()}
        return truth.with_(**changes)

    def describe(self) -> dict:
        return {"mode": self.mode, "hold_s": self.hold_s, "x0": self.x0,
                "bounds": {k: str(b) for k, b in self.bounds.items()}}
