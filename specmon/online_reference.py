"""The online monitor's kernel as plain Python: the reference the compiled kernel is held to.

:class:`specmon.online.OnlineMonitor` compiles its per-sample work into one straight-line
function for speed (a few µs a sample).  This module performs the same operators on the same
named state (:data:`specmon.online.ITEM_STATE`, :data:`specmon.online.GLOBAL_STATE`) as
ordinary code, one sample at a time: the margins by the offline evaluator itself
(:func:`specmon.monitor.spec_margins` on a one-sample column), then Φ's until, the judging
of the window's samples and the decisions, each a short method that reads as the
semantics in :mod:`specmon.online`'s docstring.  It is about a hundred times slower and is
used by the tests only: ``OnlineMonitor(..., kernel="reference")`` runs on it, and
tests/test_online.py requires the compiled kernel's status after every sample, and its
verdicts at the end, to equal the reference's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import TYPE_CHECKING, Any, Mapping

import numpy as np

from . import signals as S
from .monitor import spec_margins

if TYPE_CHECKING:  # the monitor whose plan (items, specifications, spreads) this runs
    from .online import OnlineMonitor

INF, NAN = math.inf, math.nan


@dataclass
class _Item:
    """One judged item's state: the names of :data:`specmon.online.ITEM_STATE`."""

    exact: bool = True
    prefix: float = INF
    best: float = -INF
    prefix_low: float = INF
    best_low: float = -INF
    prefix_high: float = INF
    best_high: float = -INF
    prefix_known: float = INF
    best_known: float = -INF
    known: int = 0
    worst: float = INF
    unsure: bool = False
    in_run: bool = False
    run_t: float = NAN
    run_x: float = NAN
    run_worst: float = NAN
    first: tuple | None = None
    runs: list = field(default_factory=list)
    lacking: int = 0
    decided: int = 0

    def step(self, track: str, margin: float, psi: float) -> None:
        """One step of the until on a track ('' the exact one, '_low', '_high', '_known'):
        best = max(best, min(ψ, prefix)), then prefix = min(prefix, φ)."""
        prefix = getattr(self, "prefix" + track)
        candidate = psi if psi < prefix else prefix
        if candidate > getattr(self, "best" + track):
            setattr(self, "best" + track, candidate)
        if margin < prefix:
            setattr(self, "prefix" + track, margin)

    def leave_exact(self, samples: int) -> None:
        """The first unknown: the one track becomes the lower, upper and known-only ones."""
        self.exact = False
        self.prefix_low = self.prefix_high = self.prefix_known = self.prefix
        self.best_low = self.best_high = self.best_known = self.best
        self.known = samples

    def unknown_step(self, low: float, high: float, psi: float, psi_known: bool) -> None:
        """A sample whose φ or ψ is unknown: at −∞ on the lower track, +∞ on the upper."""
        self.step("_low", low if low == low else -INF, psi if psi_known else -INF)
        self.step("_high", high if high == high else INF, psi if psi_known else INF)

    def close_run(self, prev_t: float, prev_x: float) -> None:
        if self.in_run:
            self.in_run = False
            self.runs.append((self.run_t, prev_t, self.run_x, prev_x, self.run_worst))


def _nan_min(values: list[float]) -> float:
    """np.minimum folded: NaN as soon as one value is NaN."""
    out = values[0]
    for v in values[1:]:
        if v != v or v < out:
            out = v
    return out


class ReferenceKernel:
    """``update``, ``gap``, ``start`` and ``get_state`` of one monitor, in plain Python."""

    def __init__(self, mon: "OnlineMonitor"):
        self.mon = mon
        f = mon.spec.formula
        self.until = [it.spec is None for it in mon.items]
        self.state = [_Item(exact=not (u and mon._phi_spread)) for u in self.until]
        self.samples = self.slow_samples = self.end = 0
        self.judging = True
        self.prev_t = self.prev_x = NAN
        self.last_gap = -1
        self.undecided = sum(1 for it in mon.items if it.decidable)
        self.hist: list[tuple] = []
        self.conjuncts = list(f.conjuncts) if f is not None else []

    # --- one sample ---------------------------------------------------------------------------
    def read(self, sample: Mapping[str, Any]) -> dict[str, float]:
        """The needed signals; a missing one or a non-number: the slow way (unknown, NaN)."""
        try:
            row = {k: sample[k] for k in self.mon._names}
            for v in row.values():
                v + 0.0  # a non-number fails here, as in the compiled kernel
            return row
        except (KeyError, TypeError):
            self.slow_samples += 1
            return self.mon._clean(sample)

    def margins(self, row: dict[str, float]) -> dict[str, float]:
        """Each active specification's margin at this sample, by the offline evaluator."""
        cols = {k: np.array([float(v)]) for k, v in row.items()}
        with np.errstate(all="ignore"):
            return {sp.id: float(spec_margins(sp, cols, self.mon.values)[0][0]) for sp in self.mon.active}

    def psi(self, row: dict[str, float]) -> float:
        f, key = self.mon.spec.formula, self.mon.psi_key
        if f is None:
            return -INF
        if key is not None:
            return float(row[key]) + 0.0
        cols = {k: np.array([float(v)]) for k, v in row.items()}
        with np.errstate(all="ignore"):
            return float(np.asarray(f.upper.bind(self.mon.values)(cols), dtype=float).reshape(-1)[0]
                         - float(row[f.signal]))

    def update(self, sample: Mapping[str, Any]):
        from .online import OnlineStatus

        row = self.read(sample)
        m = self.margins(row)
        psi = self.psi(row)
        psi_known = psi == psi
        item_margin = []
        for it in self.mon.items:
            if it.spec is None:  # Φ: the conjunction, a blocked conjunct unknown throughout
                parts = [m.get(c, NAN) for c in self.conjuncts]
                item_margin.append(_nan_min(parts) if parts else INF)
            else:
                item_margin.append(m[it.id])
        t, x, h = row[S.TIME], row[S.X], row[S.H]
        for i, st in enumerate(self.state):
            if self.until[i]:
                self.until_step(st, item_margin[i], m, psi, psi_known)
        self.judge(item_margin, psi, t, x, h)
        self.samples += 1
        self.prev_t, self.prev_x = t, x
        self.hist.append(tuple(row[k] for k in self.mon._names))
        bounds, changes = self.decide(item_margin, t, x, h)
        return OnlineStatus(self.mon.ids, bounds, changes, self.mon._undecidable)

    def spread_ends(self, m: dict[str, float]) -> tuple[float, float]:
        """Φ's margin at the two ends of the datum's uncertainty (its bounds on h widened)."""
        spread = self.mon.spread
        lows = [m[c] - spread[c] if c in m and spread.get(c) else m.get(c, NAN) for c in self.conjuncts]
        highs = [m[c] + spread[c] if c in m and spread.get(c) else m.get(c, NAN) for c in self.conjuncts]
        return _nan_min(lows), _nan_min(highs)

    def until_step(self, st: _Item, margin: float, m: dict[str, float], psi: float, psi_known: bool) -> None:
        low, high = self.spread_ends(m) if self.mon._phi_spread else (margin, margin)
        if margin == margin and psi_known:
            if st.exact:
                st.step("", margin, psi)
            else:
                st.step("_low", low, psi)
                st.step("_high", high, psi)
                st.step("_known", margin, psi)
                st.known += 1
        else:
            if st.exact:
                st.leave_exact(self.samples)
            st.unknown_step(low, high, psi, psi_known)

    def judge(self, item_margin: list[float], psi: float, t: float, x: float, h: float) -> None:
        """The window's samples (before ψ ≥ 0): runs, first violation, unknowns, invariants."""
        if not self.judging:
            return
        if psi >= 0:  # the window ends here: the open runs close at the sample before
            self.judging, self.end = False, self.samples
            for st in self.state:
                st.close_run(self.prev_t, self.prev_x)
            if self.samples == 0:
                for i, st in enumerate(self.state):
                    if not self.until[i]:
                        st.unsure = True
            return
        for i, st in enumerate(self.state):
            mg, invariant = item_margin[i], not self.until[i]
            if mg >= 0:
                st.close_run(self.prev_t, self.prev_x)
            elif mg < 0:
                if not st.in_run:
                    st.in_run, st.run_t, st.run_x, st.run_worst = True, t, x, mg
                    if st.first is None:
                        st.first = (t, x, h, mg)
                elif mg < st.run_worst:
                    st.run_worst = mg
            else:  # unknown
                st.lacking += 1
                st.close_run(self.prev_t, self.prev_x)
                if invariant:
                    st.unsure = True
                continue
            if invariant and mg < st.worst:
                st.worst = mg

    def interval(self, i: int, judging: bool) -> tuple[float, float]:
        """Item ``i``'s running robustness interval (the future unknown)."""
        st = self.state[i]
        if self.until[i]:
            if st.exact:
                lower, upper = st.best, st.best if st.best > st.prefix else st.prefix
            else:
                lower, upper = st.best_low, st.best_high if st.best_high > st.prefix_high else st.prefix_high
            if not self.mon.items[i].decidable:
                # the until's signal unavailable (the window ends by distance): Φ is no more than
                # any of its conjuncts (specmon.verdict.settle_conjunction)
                for j, it in enumerate(self.mon.items):
                    if not self.until[j] and it.id in self.mon._conjunct_ids:
                        upper = min(upper, self.interval(j, judging)[1])
                lower = min(lower, upper)
            return lower, upper
        spread = self.mon.spread[self.mon.items[i].id]
        upper = st.worst + spread if spread else st.worst
        lower = -INF if st.unsure else (st.worst - spread if spread else st.worst)
        return (-INF if judging else lower), upper

    def decide(self, item_margin: list[float], t: float, x: float, h: float) -> tuple[tuple, tuple]:
        changes = []
        bounds: list[float] = []
        for i, it in enumerate(self.mon.items):
            lower, upper = self.interval(i, self.judging)
            bounds += [lower, upper]
            st = self.state[i]
            if not it.decidable or st.decided or not self.undecided:
                continue
            # while the window runs, an invariant can only be violated; Φ's interval decides it
            sure_lower = lower if self.until[i] or not self.judging else -INF
            if sure_lower > 0:
                st.decided = 1
            elif upper < 0:
                st.decided = -1
            else:
                continue
            self.undecided -= 1
            changes.append(self.mon._change(i, st.decided, lower if st.decided > 0 else upper, item_margin[i],
                                            t, x, h))
        return tuple(bounds), tuple(changes)

    # --- a gap, and the state ---------------------------------------------------------------
    def gap(self, force: bool = False) -> bool:
        if force:
            self.last_gap = -1
        if self.samples == 0 or self.last_gap == self.samples:
            return False
        self.last_gap = self.samples
        for i, st in enumerate(self.state):
            if self.until[i]:
                if st.exact:
                    st.leave_exact(self.samples)
                # a gap hides behaviour, not the window's end (ψ −∞ there, as offline); the
                # unknown future of an open end (``force``) may end it (ψ unknown)
                if force:
                    st.unknown_step(NAN, NAN, NAN, False)
                else:
                    st.unknown_step(NAN, NAN, -INF, True)
            elif self.judging:
                st.unsure = True
        return True

    def start(self) -> bool:
        """A phantom unknown sample before the first one (the track starts inside the window)."""
        if self.samples != 0:
            return False
        for i, st in enumerate(self.state):
            if self.until[i]:
                if st.exact:
                    st.leave_exact(self.samples)
                st.unknown_step(NAN, NAN, -INF, True)
            else:
                st.unsure = True
        return True

    def get_state(self) -> dict:
        out = {f"{f.name}_{i}": getattr(st, f.name) for i, st in enumerate(self.state) for f in fields(st)}
        out.update(samples=self.samples, slow_samples=self.slow_samples, judging=self.judging, end=self.end,
                   prev_t=self.prev_t, prev_x=self.prev_x, last_gap=self.last_gap, undecided=self.undecided,
                   HIST=self.hist)
        return out
