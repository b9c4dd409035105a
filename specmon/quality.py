"""Data quality: find and remove what is not a real sample, and say so.

Real ADS-B has repeated stale positions, duplicate timestamps, time going backwards and
spikes.  A removed sample is never lost silently: each removal is a :class:`Finding`
naming the source line.  Gaps are not filled here: the monitor turns a gap longer than
``max_gap`` (:func:`max_gap`: three sampling periods) into unknown behaviour (see
:class:`specmon.monitor.Window`); samples with missing values count as no samples.

The limits are declared once, here, and each test is a function on arrays of consecutive
samples: :func:`clean` applies them to a whole track, the live session
(:mod:`specmon.live`) to the few samples it holds around the newest one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from . import signals as S
from .median import median
from .runways import haversine_m
from .trace import Finding, Trace, float_column, fresh_index

MAX_SPEED_MPS = 400.0  # faster than any aircraft on approach: a position spike
MAX_CLIMB_MPS = 60.0  # ~12000 ft/min between consecutive fixes: an altitude spike
STALE_SPEED_MPS = 5.0  # a position repeated while moving faster than this is stale (not parked)
GAP_PERIODS = 3.0  # a silence longer than this many (median) sampling periods is a gap


@dataclass(frozen=True)
class StaleRows:
    """The rows :func:`clean` drops as stale positions, whose altitude and on-ground flag are
    often fresh (OpenSky keeps sending them after the position freezes on the ground): kept
    in ``meta["stale_rows"]`` for the datum estimate and the approach's outcome."""

    t: np.ndarray
    alt: np.ndarray | None  # NaN where unknown; None without an altitude column
    onground: np.ndarray | None  # 1.0 on the ground, 0.0 airborne, NaN unknown; None without flags
    lines: np.ndarray

    def __len__(self) -> int:
        return len(self.t)


def _lines(lines: np.ndarray, mask: np.ndarray, limit: int = 6) -> str:
    idx = lines[mask]
    shown = ", ".join(str(int(v)) for v in idx[:limit])
    return f"line{'s' if len(idx) > 1 else ''} {shown}{' …' if len(idx) > limit else ''}"


def clean(trace: Trace) -> Trace:
    """Drop duplicate/backwards timestamps, stale repeated positions and spikes; keep findings.

    The tests run on arrays of the rows still kept, one after the other; the table is cut
    once at the end (each cut of a pandas table costs more than the tests)."""
    d = trace.data
    findings = list(trace.quality)
    if len(d) == 0:
        return trace
    present = set(d.columns)  # one look at the column index (a pandas membership test costs µs)
    t = d[S.TIME].to_numpy(dtype=float)
    rows = np.arange(len(d))  # the rows of ``d`` still kept
    source_lines = d[S.LINE].to_numpy() if S.LINE in present else None

    def lines(kept: np.ndarray) -> np.ndarray:  # without a line column: the row among those kept, from 1
        return source_lines[kept] if source_lines is not None else np.arange(len(kept)) + 1

    backwards, dup = out_of_order(t)
    if backwards.any():
        findings.append(Finding("backwards", f"time goes backwards at {_lines(lines(rows), backwards)}: "
                                f"{int(backwards.sum())} samples dropped", float(t[backwards][0]), None, "warning"))
    if dup.any():
        findings.append(Finding("duplicate", f"{int(dup.sum())} duplicate timestamps dropped "
                                f"({_lines(lines(rows), dup)})", float(t[dup][0]), None, "info"))
    if backwards.any() or dup.any():
        rows = rows[~(backwards | dup)]

    # stale positions: the same lat/lon repeated while time advances (the position is old)
    geodetic = {S.LAT, S.LON} <= present
    if geodetic:
        lat, lon = d[S.LAT].to_numpy(float)[rows], d[S.LON].to_numpy(float)[rows]
    if geodetic and len(rows) > 1:
        gs = d[S.GROUNDSPEED].to_numpy(float)[rows] if S.GROUNDSPEED in present else None
        stale = stale_positions(lat, lon, gs)
        if stale.any():
            findings.append(Finding("stale", f"{int(stale.sum())} stale repeated positions dropped "
                                    f"({_lines(lines(rows), stale)})", float(t[rows][np.flatnonzero(stale)[0]]),
                                    None, "info"))
            # the altitude of a stale row is often fresh (OpenSky keeps sending it after the
            # position freezes on the ground): keep those rows aside for the datum estimate
            at = rows[stale]
            stale_rows = StaleRows(t[at], d[S.ALT].to_numpy(float, na_value=np.nan)[at] if S.ALT in present else None,
                                   float_column(d[S.ONGROUND])[at] if S.ONGROUND in present
                                   else None, lines(at))
            trace = trace.with_(meta=dict(trace.meta, stale_rows=stale_rows))
            rows, lat, lon = rows[~stale], lat[~stale], lon[~stale]

    # spikes: a fix that implies an impossible speed from both neighbours
    if geodetic and len(rows) > 2:
        alt = d[S.ALT].to_numpy(float)[rows] if S.ALT in present else np.zeros(len(rows))
        spike = spikes(t[rows], lat, lon, alt)
        if spike.any():
            findings.append(Finding("spike", f"{int(spike.sum())} position/altitude spikes dropped "
                                    f"({_lines(lines(rows), spike)})", float(t[rows][spike][0]), None, "warning"))
            rows = rows[~spike]
    if len(rows) < len(d) or not isinstance(d.index, pd.RangeIndex) or d.index.start != 0 or d.index.step != 1:
        d = fresh_index(d.take(rows), d)
    return trace.with_(data=d, quality=findings)


# Each test is written once, on a sample and what came before it, and works on floats (the live
# session, one sample at a time) and on arrays (clean(), a whole track at once).

def time_fault(t, latest_before):
    """(backwards, duplicate): the sample's time is before, or equal to, the latest before it.
    The first sample of each instant is kept, in arrival (file) order."""
    return t < latest_before, t == latest_before


def repeated_while_moving(lat, lon, prev_lat, prev_lon, groundspeed):
    """The previous sample's position again while the aircraft moves: a stale position."""
    return (lat == prev_lat) & (lon == prev_lon) & (groundspeed > STALE_SPEED_MPS)


def impossible_step(dt, distance, climb):
    """From one sample to the next faster than any aircraft, horizontally or vertically (an
    unknown altitude proves nothing: NaN compares false)."""
    return (distance / dt > MAX_SPEED_MPS) | (abs(climb) / dt > MAX_CLIMB_MPS)


def out_of_order(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(backwards, duplicate) per sample of a track (:func:`time_fault`)."""
    latest = np.concatenate([[-np.inf], np.maximum.accumulate(t)[:-1]])
    return time_fault(t, latest)


def stale_positions(lat: np.ndarray, lon: np.ndarray, groundspeed: np.ndarray | None) -> np.ndarray:
    """Per sample of a track: :func:`repeated_while_moving`.  Without a ground speed every
    repeat is stale."""
    gs = groundspeed if groundspeed is not None else np.full(len(lat), np.inf)
    return np.concatenate([[False], repeated_while_moving(lat[1:], lon[1:], lat[:-1], lon[:-1], gs[1:])])


def impossible_steps(t: np.ndarray, lat: np.ndarray, lon: np.ndarray, alt: np.ndarray) -> np.ndarray:
    """Per pair of consecutive samples of a track: :func:`impossible_step`."""
    dt = np.diff(t)
    dist = haversine_m(lat[:-1], lon[:-1], lat[1:], lon[1:])
    with np.errstate(invalid="ignore", divide="ignore"):
        fast = impossible_step(dt, dist, np.diff(alt))
    return np.nan_to_num(fast, nan=False).astype(bool)


def spikes(t: np.ndarray, lat: np.ndarray, lon: np.ndarray, alt: np.ndarray) -> np.ndarray:
    """Per sample: a spike, a fix whose links to both neighbours are impossible (the first
    and the last sample never are: each has one neighbour)."""
    fast = impossible_steps(t, lat, lon, alt)
    spike = np.zeros(len(t), bool)
    spike[1:-1] = fast[:-1] & fast[1:]
    return spike


GROUND_SPEED_MPS = 25.0  # ~50 kt: below any aircraft's approach speed that ADS-B reports


def ground_only(trace: Trace) -> bool:
    """No airborne sample: every sample flagged on the ground, or (without flags) every ground
    speed below an approach speed at one altitude (a taxi, a parked transponder)."""
    d = trace.data
    if not len(d):
        return False
    if S.ONGROUND in d.columns:
        column = d[S.ONGROUND]
        if column.dtype == bool:  # every flag known (the usual case): no nullable copy
            return bool(column.to_numpy().all())
        flags = column.astype("boolean")
        if flags.notna().any():
            return bool(flags.fillna(True).all())
    if S.GROUNDSPEED in d.columns and S.ALT in d.columns:
        gs, alt = d[S.GROUNDSPEED].to_numpy(float), d[S.ALT].to_numpy(float)
        level = np.isfinite(alt).any() and float(np.nanmax(alt) - np.nanmin(alt)) < 30.0
        return bool(np.isfinite(gs).any() and np.nanmax(gs) < GROUND_SPEED_MPS and level)
    return False


def gaps(t: np.ndarray, max_gap: float) -> np.ndarray:
    """Bool per sample: the interval after it is longer than ``max_gap`` seconds."""
    if len(t) < 2:
        return np.zeros(len(t), bool)
    return np.append(np.diff(t) > max_gap, False)


def max_gap(periods) -> float:
    """The longest interval that still counts as continuous data: three median sampling
    periods (1-Hz ADS-B 3 s, 10-s Flightradar24 exports 30 s, a 25-Hz log 0.12 s), so that a
    gap hides as many samples whatever the data's rate; the one gap rule (README, --max-gap
    help).  ``periods``: the intervals between consecutive samples; none: no gap to find."""
    steps = np.asarray(periods, dtype=float)
    steps = steps[np.isfinite(steps) & (steps > 0)]
    return GAP_PERIODS * median(steps) if steps.size else float("inf")


def default_max_gap(t: np.ndarray) -> float:
    """:func:`max_gap` of a track's sampling times."""
    return max_gap(np.diff(np.asarray(t, dtype=float)))
