"""The verdict vocabulary: what every part of specmon says about a specification.

Statuses (satisfied / violated / unknown), the :class:`Verdict` with its robustness
interval, violation :class:`Interval` runs, and the reasons a check is unknown, phrased
once here.  The offline evaluator (:mod:`specmon.monitor`), the online monitor
(:mod:`specmon.online`), the STL engine (:mod:`specmon.stl`), the live session, the reports
and the simulator's judge import them from this module, so that a reason reads the same
whichever path decided it, and so that the reports need none of the evaluators' internals.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

SATISFIED, VIOLATED, UNKNOWN = "satisfied", "violated", "unknown"


def status_of(lower: float, upper: float) -> str:
    """The status of a robustness interval: decided only when the whole interval is on one
    side of zero (unknown otherwise, never satisfied by default)."""
    if lower > 0:
        return SATISFIED
    if upper < 0:
        return VIOLATED
    return UNKNOWN


class Interval(NamedTuple):
    """A maximal run of samples with a negative margin.  A named tuple: a noisy trace has
    hundreds of these, and tuples are built several times faster than dataclass objects."""

    t_start: float
    t_end: float
    x_start: float
    x_end: float
    worst: float  # most negative margin in the run (m or m/s)

    def to_dict(self) -> dict:
        return self._asdict()


class Intervals(Sequence):
    """A verdict's violation intervals, found on first use from the verdict's margin (itself
    computed when first read, see :class:`PerSample`): a noisy 10⁴-sample trace has hundreds,
    while fleet and falsification runs read none of them.  Compares equal to the list of the
    same intervals; pickles as that list."""

    __slots__ = ("_source", "_items")

    def __init__(self, margin, times, x: np.ndarray | None):
        """``margin()``: the judged samples' margins; ``times()``: their times."""
        self._source = (margin, times, x)
        self._items: list[Interval] | None = None

    def _list(self) -> list[Interval]:
        if self._items is None:
            margin, times, x = self._source
            self._items = violation_intervals(margin(), times(), x)
            self._source = None
        return self._items

    def __len__(self) -> int:
        return len(self._list())

    def __getitem__(self, i):
        return self._list()[i]

    def __iter__(self):
        return iter(self._list())

    def __eq__(self, other) -> bool:
        return isinstance(other, Sequence) and not isinstance(other, str) and self._list() == list(other)

    def __repr__(self) -> str:
        return repr(self._list())

    def __reduce__(self):
        return list, (self._list(),)


class PerSample:
    """A verdict's per-sample arrays, (margin, normalised margin, envelope), computed when
    first read.  Plots and diagnostics read them; fleet runs and falsification runs read none.
    Kept from the evaluation instead, 12–18 arrays per evaluation stay alive until the
    verdicts go, and the memory they leave behind goes back to the OS and returns as page
    faults: a third of an evaluation at 10⁴ samples (bench/bench_offline.py).  The recipe
    evaluates the same operations in the same order on the window's columns, so the arrays
    are those the verdict was judged on, bit for bit, as long as the trace's data are not
    changed in place in between (tests/test_rtamt_equivalence.py)."""

    __slots__ = ("_recipe", "_arrays")

    def __init__(self, recipe=None, arrays: tuple | None = None):
        self._recipe, self._arrays = recipe, arrays

    def arrays(self) -> tuple:
        if self._arrays is None:
            self._arrays, self._recipe = self._recipe(), None
        return self._arrays


@dataclass
class Verdict:
    id: str
    name: str
    formula: str
    status: str  # satisfied | violated | unknown
    robustness: float | None  # exact when decided on complete data; else on the known samples
    lower: float | None = None  # robustness interval, with unknowns at −∞ / +∞
    upper: float | None = None
    normalised: float | None = None  # worst normalised margin in the window
    first_violation: dict | None = None  # {t, x, h, margin}
    intervals: Sequence[Interval] = field(default_factory=list)
    reason: str = ""  # why unknown, or a note on how it was judged
    signal: str = ""  # the bounded signal (for plots)
    per_sample: PerSample | None = field(default=None, repr=False, compare=False)

    @property
    def margin(self) -> np.ndarray | None:
        """Margin per sample of the window (for plots)."""
        return self.per_sample.arrays()[0] if self.per_sample is not None else None

    @property
    def normalised_margin(self) -> np.ndarray | None:
        return self.per_sample.arrays()[1] if self.per_sample is not None else None

    @property
    def envelope(self) -> tuple[np.ndarray | float, np.ndarray | float] | None:
        """(lower, upper) bound per sample, or a number where the bound is constant."""
        return self.per_sample.arrays()[2] if self.per_sample is not None else None

    @classmethod
    def blocked(cls, id: str, name: str, formula: str, reasons: Sequence[str]) -> "Verdict":
        """A specification that cannot be judged at all (a signal or parameter missing)."""
        return cls(id, name, formula, UNKNOWN, None, reason="; ".join(reasons))

    def to_dict(self) -> dict:
        out = {k: getattr(self, k) for k in ("id", "name", "formula", "status", "robustness", "lower",
                                            "upper", "normalised", "first_violation", "reason", "signal")}
        out["intervals"] = [i.to_dict() for i in self.intervals]
        return {k: _clean(v) for k, v in out.items()}


def _clean(v):
    if isinstance(v, float) and not np.isfinite(v):
        return None
    if isinstance(v, (np.floating,)):
        return _clean(float(v))
    if isinstance(v, dict):
        return {k: _clean(x) for k, x in v.items()}
    return v


# --- why a check is unknown ------------------------------------------------------------------
# Every "unknown because ..." of the evaluators, in one place: the offline and the online
# monitor give the same reasons for the same samples (tests/test_online.py holds them equal).

OPEN_END = "the data end before h ≤ h_f"
VSO_UNKNOWN = "V_so unknown: give --aircraft TYPE or --vso SPEED"


def parameter_missing(names: Iterable[str]) -> str:
    return f"parameter {', '.join(names)} has no value"


def samples_lacking(n: int) -> str:
    return f"{n} samples lack a value"


def within_datum(h_uncertainty: float) -> str:
    return f"the margin is within the altitude datum's uncertainty (±{h_uncertainty:.1f} m)"


def unseen_start(x: float, h: float | None = None) -> str:
    """A track whose first sample is already inside the window (what came before is unseen)."""
    where = f"x = {x:.0f} m" + (f", h = {h:.0f} m" if h is not None else "")
    return f"the track starts inside the window (first sample at {where}): what came before it is unseen"


def gate_in_gap(seconds: float) -> str:
    """The gate was passed during a gap in the data before the window's first sample."""
    return f"gap of {seconds:.0f} s in the data before the window's first sample, where the gate was passed"


def gap_in_data(seconds: float, x: float, missing: int = 0) -> str:
    """A gap longer than the maximum gap, at the sample before it (x of that sample);
    ``missing``: the samples in it that have a time but no position or height."""
    holes = f" ({missing} samples with missing values)" if missing else ""
    return f"gap of {seconds:.0f} s in the data{holes} at x = {x:.0f} m"


def blockers(needs: Iterable[str], unavailable: Mapping[str, str], present: Iterable[str]) -> list[str]:
    """What keeps a specification that needs ``needs`` (signals and parameters) from being
    judged: each unavailable one's reason, then the signals absent from the data."""
    needs = list(needs)
    present = set(present)
    out = [unavailable[k] for k in needs if k in unavailable]
    absent = [k for k in needs if k not in present and k not in unavailable]
    if absent:
        out.append(f"no signal {', '.join(absent)} in the data")
    return out


def unknown_reasons(unknown_samples: int, gap_reasons: Sequence[str], open_end: bool,
                    datum_spread: float) -> str:
    """Why an undecided verdict is undecided: samples without a value, the gaps, data that
    end before the window does, else (for a bound on h) a margin within the datum's ±
    ``datum_spread`` (0: no datum uncertainty applies)."""
    reasons: list[str] = []
    if unknown_samples:
        reasons.append(samples_lacking(unknown_samples))
    reasons.extend(gap_reasons)
    if open_end:
        reasons.append(OPEN_END)
    if datum_spread and not reasons:
        reasons.append(within_datum(datum_spread))
    return "; ".join(reasons)


def settle_conjunction(phi: "Verdict", conjuncts: Sequence["Verdict"], until_signal: str,
                       unavailable: Mapping[str, str]) -> "Verdict":
    """Φ after its conjuncts: unknown with the reason when the until's own signal is
    unavailable, its upper bound no more than its conjuncts' (violated when one of them is:
    Φ and its conjuncts never disagree); else, when unknown, the reasons of the conjuncts
    that could not be judged."""
    if until_signal in unavailable:
        # the window then ends by distance (ψ −∞ before that end), the conjuncts judged over the
        # same window: ρ(Φ) ≤ ρ(Φi) for each, so Φ is violated when one of them is
        # (OnlineMonitor's running interval applies the same bound)
        uppers = [v.upper for v in conjuncts if v.upper is not None]
        if uppers and (phi.upper is None or min(uppers) < phi.upper):
            phi.upper = min(uppers)
            if phi.lower is not None and phi.lower > phi.upper:
                phi.lower = phi.upper
        violated = [v.id for v in conjuncts if v.status == VIOLATED]
        phi.status = VIOLATED if violated and phi.upper is not None and phi.upper < 0 else UNKNOWN
        phi.reason = (f"{', '.join(violated)} violated in the window; " if phi.status == VIOLATED else "") \
            + unavailable[until_signal]
    else:
        blocked = [v for v in conjuncts if v.status == UNKNOWN and v.reason]
        if blocked and phi.status == UNKNOWN:
            phi.reason = "; ".join(dict.fromkeys(f"{v.id}: {v.reason}" for v in blocked))
    return phi


# --- violation intervals ------------------------------------------------------------------------

def _negative_runs(margin: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """First and last index and minimum of each maximal run of negative margins."""
    bad = margin < 0
    if not bad.any():
        empty = np.array([], dtype=int)
        return empty, empty, np.array([])
    change = np.flatnonzero(bad[1:] != bad[:-1]) + 1  # where a run ends and the next begins
    edges = np.concatenate([[0], change, [len(bad)]])
    first_bad = 0 if bad[0] else 1  # runs alternate: bad, good, bad, ... from the first one
    starts, stops = edges[first_bad:-1:2], edges[first_bad + 1::2] - 1
    worst = np.minimum.reduceat(margin, edges[:-1])[first_bad::2]  # each run's minimum, in one call
    return starts, stops, worst


def violation_intervals(margin: np.ndarray, t: np.ndarray, x: np.ndarray | None) -> list[Interval]:
    starts, stops, worst = _negative_runs(margin)
    ts, te = t[starts].tolist(), t[stops].tolist()
    xs, xe = (x[starts].tolist(), x[stops].tolist()) if x is not None else ([np.nan] * len(starts),) * 2
    return list(map(Interval._make, zip(ts, te, xs, xe, worst.tolist())))
