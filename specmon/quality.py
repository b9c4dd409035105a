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

import numpy as np
import pandas as pd

from . import signals as S
from .runways import haversine_m
from .trace import Finding, Trace

MAX_SPEED_MPS = 400.0  # faster than any aircraft on approach: a position spike
MAX_CLIMB_MPS = 60.0  # ~12000 ft/min between consecutive fixes: an altitude spike
STALE_SPEED_MPS = 5.0  # a position repeated while moving faster than this is stale (not parked)
GAP_PERIODS = 3.0  # a silence longer than this many (median) sampling periods is a gap


def _lines(d: pd.DataFrame, mask: np.ndarray, limit: int = 6) -> str:
    col = d[S.LINE] if S.LINE in d.columns else pd.Series(np.arange(len(d)) + 1)
    idx = col.to_numpy()[mask]
    shown = ", ".join(str(int(v)) for v in idx[:limit])
    return f"line{'s' if len(idx) > 1 else ''} {shown}{' …' if len(idx) > limit else ''}"


def clean(trace: Trace) -> Trace:
    """Drop duplicate/backwards timestamps, stale repeated positions and spikes; keep findings."""
    d = trace.data
    findings = list(trace.quality)
    if len(d) == 0:
        return trace
    t = d[S.TIME].to_numpy(dtype=float)

    backwards, dup = out_of_order(t)
    if backwards.any():
        findings.append(Finding("backwards", f"time goes backwards at {_lines(d, backwards)}: "
                                f"{int(backwards.sum())} samples dropped", float(t[backwards][0]), None, "warning"))
    if dup.any():
        findings.append(Finding("duplicate", f"{int(dup.sum())} duplicate timestamps dropped "
                                f"({_lines(d, dup)})", float(t[dup][0]), None, "info"))
    d = d[~(backwards | dup)].reset_index(drop=True)

    # stale positions: the same lat/lon repeated while time advances (the position is old)
    if {S.LAT, S.LON} <= set(d.columns) and len(d) > 1:
        gs = d[S.GROUNDSPEED].to_numpy(float) if S.GROUNDSPEED in d else None
        stale = stale_positions(d[S.LAT].to_numpy(float), d[S.LON].to_numpy(float), gs)
        if stale.any():
            findings.append(Finding("stale", f"{int(stale.sum())} stale repeated positions dropped "
                                    f"({_lines(d, stale)})", float(d[S.TIME].iloc[np.flatnonzero(stale)[0]]),
                                    None, "info"))
            # the altitude of a stale row is often fresh (OpenSky keeps sending it after the
            # position freezes on the ground): keep those rows aside for the datum estimate
            stale_rows = d[stale][[c for c in (S.TIME, S.ALT, S.ONGROUND, S.LINE) if c in d.columns]]
            meta = dict(trace.meta, stale_rows=stale_rows.reset_index(drop=True))
            trace = trace.with_(meta=meta)
            d = d[~stale].reset_index(drop=True)

    # spikes: a fix that implies an impossible speed from both neighbours
    if {S.LAT, S.LON} <= set(d.columns) and len(d) > 2:
        d, spike_findings = _drop_spikes(d)
        findings.extend(spike_findings)
    return trace.with_(data=d, quality=findings)


def out_of_order(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(backwards, duplicate) per sample: its time is before, or equal to, an earlier one's.
    The first sample of each instant is kept, in arrival (file) order."""
    running = np.maximum.accumulate(t)
    backwards = np.concatenate([[False], t[1:] < running[:-1]])
    dup = np.concatenate([[False], (t[1:] == running[:-1]) & ~backwards[1:]])
    return backwards, dup


def stale_positions(lat: np.ndarray, lon: np.ndarray, groundspeed: np.ndarray | None) -> np.ndarray:
    """Per sample: the previous sample's position repeated while the aircraft moves (the
    position is old).  Without a ground speed every repeat is stale."""
    moving = groundspeed > STALE_SPEED_MPS if groundspeed is not None else np.ones(len(lat), bool)
    return np.concatenate([[False], (lat[1:] == lat[:-1]) & (lon[1:] == lon[:-1]) & moving[1:]])


def impossible_steps(t: np.ndarray, lat: np.ndarray, lon: np.ndarray, alt: np.ndarray) -> np.ndarray:
    """Per pair of consecutive samples: faster than any aircraft, horizontally or vertically
    (an unknown altitude or time step proves nothing)."""
    dt = np.diff(t)
    dist = haversine_m(lat[:-1], lon[:-1], lat[1:], lon[1:])
    with np.errstate(invalid="ignore", divide="ignore"):
        fast = (dist / dt > MAX_SPEED_MPS) | (np.abs(np.diff(alt)) / dt > MAX_CLIMB_MPS)
    return np.nan_to_num(fast, nan=False).astype(bool)


def spikes(t: np.ndarray, lat: np.ndarray, lon: np.ndarray, alt: np.ndarray) -> np.ndarray:
    """Per sample: a spike, a fix whose links to both neighbours are impossible (the first
    and the last sample never are: each has one neighbour)."""
    fast = impossible_steps(t, lat, lon, alt)
    spike = np.zeros(len(t), bool)
    spike[1:-1] = fast[:-1] & fast[1:]
    return spike


def _drop_spikes(d: pd.DataFrame) -> tuple[pd.DataFrame, list[Finding]]:
    t = d[S.TIME].to_numpy(float)
    alt = d[S.ALT].to_numpy(float) if S.ALT in d else np.zeros(len(d))
    spike = spikes(t, d[S.LAT].to_numpy(float), d[S.LON].to_numpy(float), alt)
    out = []
    if spike.any():
        out.append(Finding("spike", f"{int(spike.sum())} position/altitude spikes dropped ({_lines(d, spike)})",
                           float(t[spike][0]), None, "warning"))
    return d[~spike].reset_index(drop=True), out


GROUND_SPEED_MPS = 25.0  # ~50 kt: below any aircraft's approach speed that ADS-B reports


def ground_only(trace: Trace) -> bool:
    """No airborne sample: every sample flagged on the ground, or (without flags) every ground
    speed below an approach speed at one altitude (a taxi, a parked transponder)."""
    d = trace.data
    if not len(d):
        return False
    if S.ONGROUND in d.columns:
        flags = d[S.ONGROUND].astype("boolean")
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
    return GAP_PERIODS * float(np.median(steps)) if steps.size else float("inf")


def default_max_gap(t: np.ndarray) -> float:
    """:func:`max_gap` of a track's sampling times."""
    return max_gap(np.diff(np.asarray(t, dtype=float)))
