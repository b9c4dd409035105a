"""Cross-checks between a track's signals: a reported value that its neighbours and an
independent witness contradict is a data-quality finding, not a measurement to judge.

ADS-B carries the velocity (ground speed, track, vertical rate) in messages of its own,
beside the positions and the altitude.  Real recordings have single bad values in any of
them (a 151-kt ground speed between readings of 136 kt while the positions say 139; a
track 30° off the direction the positions move in; VLG8030's first altitude of 105000 ft),
and whole stretches where a column disagrees with the positions (a track column ~100°
off).  A specification must not be decided by such a value, so each signal is checked
against two witnesses:

- its neighbours: the value interpolated in time between the nearest good samples on
  either side (extrapolated from the two nearest on one side at the ends of the track);
- an independent measurement of the same quantity: a straight line fitted to the
  positions over ±8 s for the track (its direction) and the ground speed (its speed), the
  altitude's chord over the same span for the vertical rate, the previous good altitude
  carried by the vertical rate for the altitude (and, for a source without vertical rate,
  the extrapolations of the two samples on either side, each pair on its own).  The
  witness is shifted by its running median offset from the signal (a fit lags a
  decelerating aircraft by a knot or two), so that only what changes from one sample to
  the next is compared.

A sample is an *outlier* when it differs from its neighbours by more than the signal's
limit (the larger of a floor — 10°, 5 kt, 500 ft/min, 100 ft — and five robust standard
deviations of the track's own neighbour residuals), differs from the witness by more than
the limit too, and the witness sides with the neighbours (is closer to them than to the
sample).  Neighbours further than ``NEIGHBOUR_MAX_S`` (or three sampling periods) away
say nothing, so such samples are not checked.  An outlier is replaced by a straight line
fitted to up to three good samples on each side, rounded to the source's grid (1 kt, 25
ft, 64 ft/min) where it has one, and a finding names every line, with the values of the
first three and what the neighbours and the witness said.

A *stretch* of at least three consecutive samples where the track or the ground speed
disagrees with the positions by more than a stretch limit is not corrected (the neighbours
are wrong too): those values become unknown, with a finding, so that the specifications
that need them are unknown there, never decided by them.

Track and ground speed are checked only on airborne samples moving faster than
``MOVING_MPS`` (at taxi speed the positions give no usable direction, and readsb reports
the heading on the ground), the vertical rate and the altitude on airborne samples.

The check applies to ADS-B sources (the readers set ``meta["adsb"]``), whose velocity and
position come in separate messages; a log's GNSS fix gives both from one solution, where a
disagreement means a clock problem, not a bad value.

The functions work on arrays, so that a caller holding a window of samples (the live path,
one sample behind) can apply the same rule; :func:`cross_check` applies them to a cleaned
Trace.  Written here rather than with a filtering library: the rule is not a filter on one
signal (a Hampel or median filter would also flatten real changes), it is the agreement of
two independent witnesses, which no library offers.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from . import signals as S
from .median import median, nan_median
from .runways import EARTH_RADIUS_M
from .trace import Finding, Trace, float_column
from .units import FPM, FT, KT

MOVING_MPS = 20.0  # ~40 kt: below it (taxiing, a hover) the positions give no usable direction
BASELINE_S = 8.0  # half-span of the positions' fit (±8 s of 1-Hz ADS-B) and of the altitude's chord
NOISE_FACTOR = 5.0  # limit = max(floor, NOISE_FACTOR × robust spread of the neighbour residuals)
NEIGHBOUR_MAX_S = 15.0  # neighbours further away than this (or 3 sampling periods) say nothing of a sample
MAX_PASSES = 6
ECHO_ROWS = 2  # an outlier shows in the predictions of up to two samples on each side  # outliers next to each other are found one pass at a time
STRETCH_SAMPLES = 3  # this many consecutive disagreeing samples are a stretch, not an outlier
STRETCH_TRACK_DEG = 20.0  # beyond the largest drift a 1-Hz chord shows in a rate-one turn
STRETCH_SPEED_FRACTION = 0.25  # and 25 % of the speed (plus the outlier floor) for the ground speed


@dataclass(frozen=True)
class Rule:
    """How one signal is checked: its outlier floor (SI) and how to write its values."""

    signal: str
    what: str  # "track", "ground speed" ...
    floor: float  # the smallest neighbour disagreement that can make an outlier
    unit: str  # for messages
    scale: float  # SI value / scale = value in ``unit``
    angle: bool = False


RULES = (
    Rule(S.TRACK, "track", 10.0, "°", 1.0, angle=True),
    Rule(S.GROUNDSPEED, "ground speed", 5 * KT, "kt", KT),
    # the altitude before the vertical rate: the altitude is the vertical rate's witness, and an
    # outlier in the vertical rate cannot make a good altitude look bad (its neighbours agree)
    Rule(S.ALT, "altitude", 100 * FT, "ft", FT),
    Rule(S.VERTICAL_RATE, "vertical rate", 500 * FPM, "ft/min", FPM),
)


# --- the witnesses, on arrays -------------------------------------------------------------
def _wrap(a: np.ndarray) -> np.ndarray:
    return (a + 180.0) % 360.0 - 180.0


def _good_neighbours(idx: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """For each of ``n`` samples, the position in ``idx`` (the good samples, ascending) of the
    last good sample before it (-1 if none) and of the first good sample after it (``idx.size``
    if none); a good sample is neither its own before nor after."""
    i = np.arange(n)
    return np.searchsorted(idx, i, side="left") - 1, np.searchsorted(idx, i, side="right")


def neighbour_prediction(t: np.ndarray, v: np.ndarray, good: np.ndarray, angle: bool = False) -> np.ndarray:
    """Per sample, the value interpolated between the nearest ``good`` samples before and
    after it (never the sample itself); at the ends, extrapolated from the two nearest on
    the one side.  NaN where fewer than two good samples are around."""
    n = len(v)
    idx = np.flatnonzero(good & np.isfinite(v) & np.isfinite(t))
    out = np.full(n, np.nan)
    m = idx.size
    if m < 2:
        return out
    ka, kb = _good_neighbours(idx, n)  # in idx: the last good sample before i, the first after it
    # at the ends: the two nearest good samples on the one side, their slope carried no
    # further than their own spacing (held values make a far extrapolation wild)
    only_right, only_left = ka < 0, kb >= m
    ka = np.where(only_right, kb, np.where(only_left, ka - 1, ka))
    kb = np.where(only_right, kb + 1, np.where(only_left, kb - 1, kb))
    ok = (ka >= 0) & (kb < m) & (ka < kb)
    a, b = idx[np.maximum(np.minimum(ka, m - 1), 0)], idx[np.maximum(np.minimum(kb, m - 1), 0)]
    ta, tb, va, vb = t[a], t[b], v[a], v[b]
    with np.errstate(invalid="ignore", divide="ignore"):
        frac = (t - ta) / (tb - ta)
        frac = np.where(only_right, np.maximum(frac, -1.0), np.where(only_left, np.minimum(frac, 2.0), frac))
        step = _wrap(vb - va) if angle else vb - va
        pred = va + frac * step
    pred = pred % 360.0 if angle else pred
    out[ok] = pred[ok]
    return out


def _chord_ends(t: np.ndarray, span: float) -> tuple[np.ndarray, np.ndarray]:
    """For each sample, the last sample at least ``span`` s before it and the first at least
    ``span`` s after it (clipped to the track's ends)."""
    n = len(t)
    before = np.clip(np.searchsorted(t, t - span, side="right") - 1, 0, n - 1)
    after = np.clip(np.searchsorted(t, t + span, side="left"), 0, n - 1)
    return before, after


def position_velocity(t: np.ndarray, lat: np.ndarray, lon: np.ndarray,
                      span: float) -> tuple[np.ndarray, np.ndarray]:
    """(speed m/s, direction deg true) of the positions around each sample: the slope of a
    straight line fitted to the east and north positions within ±``span`` s.  A fit, not a
    chord: ADS-B positions arrive irregularly (OpenSky repeats a position until a new one
    comes), so two positions a few seconds apart can be a second off in time, a fit over
    all of them much less.  Sliding sums keep it O(n)."""
    lat0, lon0 = nan_median(lat), nan_median(lon)
    north = np.radians(lat - lat0) * EARTH_RADIUS_M
    east = np.radians(lon - lon0) * EARTH_RADIUS_M * np.cos(np.radians(lat0))
    tt = t - t[0]
    a = np.searchsorted(tt, tt - span, side="left")  # window [a, b)
    b = np.searchsorted(tt, tt + span, side="right")

    def windowed(values: np.ndarray) -> np.ndarray:
        c = np.concatenate([[0.0], np.cumsum(values)])
        return c[b] - c[a]

    n = (b - a).astype(float)
    st, stt = windowed(tt), windowed(tt * tt)
    var = stt - st * st / n
    with np.errstate(invalid="ignore", divide="ignore"):
        ve = (windowed(tt * east) - st * windowed(east) / n) / var
        vn = (windowed(tt * north) - st * windowed(north) / n) / var
    ok = (n >= 3) & (var > 0)
    speed = np.where(ok, np.hypot(ve, vn), np.nan)
    direction = np.where(ok, np.degrees(np.arctan2(ve, vn)) % 360.0, np.nan)
    return speed, direction


def altitude_slope(t: np.ndarray, alt: np.ndarray, span: float, good: np.ndarray) -> np.ndarray:
    """Rate of climb (m/s) of the altitude's chord over about ±``span`` around each sample,
    between good altitudes (one end is the sample's own at the ends of the track)."""
    n = len(t)
    a, b = _chord_ends(t, span)
    ok_idx = np.flatnonzero(good & np.isfinite(alt))
    out = np.full(n, np.nan)
    if ok_idx.size < 2:
        return out
    # move each end to the nearest good altitude outward
    ia = np.searchsorted(ok_idx, a, side="right") - 1
    ib = np.searchsorted(ok_idx, b, side="left")
    fine = (ia >= 0) & (ib < ok_idx.size)
    ja = ok_idx[np.clip(ia, 0, ok_idx.size - 1)]
    jb = ok_idx[np.clip(ib, 0, ok_idx.size - 1)]
    dt = t[jb] - t[ja]
    with np.errstate(invalid="ignore", divide="ignore"):
        slope = (alt[jb] - alt[ja]) / dt
    keep = fine & (dt > 0)
    out[keep] = slope[keep]
    return out


def carried_altitude(t: np.ndarray, alt: np.ndarray, rate: np.ndarray, good: np.ndarray) -> np.ndarray:
    """The altitude that the nearest good sample before each sample (after it, at the start
    of the track) and the vertical rate give there; NaN where there is none."""
    n = len(t)
    idx = np.flatnonzero(good & np.isfinite(alt))
    out = np.full(n, np.nan)
    if idx.size < 1:
        return out
    before, after = _good_neighbours(idx, n)
    has = (before >= 0) | (after < idx.size)
    j = np.where(before >= 0, idx[np.clip(before, 0, idx.size - 1)], idx[np.clip(after, 0, idx.size - 1)])
    r = 0.5 * (rate[j] + rate)  # the mean rate between the two samples (trapezoid)
    r = np.where(np.isfinite(r), r, rate[j])
    out[has] = (alt[j] + r * (t - t[j]))[has]
    return out


def one_sided_agreement(t: np.ndarray, v: np.ndarray, good: np.ndarray) -> np.ndarray:
    """Where a signal has no independent measurement: the value the two good samples before
    a sample extrapolate to, where the two after it extrapolate to the same (within the
    spread of the two); NaN where they disagree, so that nothing is corrected there."""
    n = len(v)
    idx = np.flatnonzero(good & np.isfinite(v))
    out = np.full(n, np.nan)
    if idx.size < 4:
        return out
    before, after = _good_neighbours(idx, n)
    ok = (before >= 1) & (after <= idx.size - 2)
    b1, b2 = idx[np.clip(before, 0, idx.size - 1)], idx[np.clip(before - 1, 0, idx.size - 1)]
    a1, a2 = idx[np.clip(after, 0, idx.size - 1)], idx[np.clip(after + 1, 0, idx.size - 1)]
    with np.errstate(invalid="ignore", divide="ignore"):
        from_before = v[b1] + (v[b1] - v[b2]) * (t - t[b1]) / (t[b1] - t[b2])
        from_after = v[a1] + (v[a2] - v[a1]) * (t - t[a1]) / (t[a2] - t[a1])
    agree = np.abs(from_before - from_after) <= 0.25 * np.abs(v - 0.5 * (from_before + from_after))
    keep = ok & agree
    out[keep] = 0.5 * (from_before + from_after)[keep]
    return out


REPLACEMENT_NEIGHBOURS = 3  # good samples on each side fitted for a replacement value


def replacement(t: np.ndarray, v: np.ndarray, good: np.ndarray, i: int, angle: bool = False) -> float:
    """The value at row ``i`` of a straight line fitted to up to three good samples on each
    side: closer to the truth than the two nearest alone, whose quantisation (1 kt, 25 ft)
    and held values would carry into the replacement."""
    idx = np.flatnonzero(good & np.isfinite(v))
    k = int(np.searchsorted(idx, i))
    left = idx[max(0, k - REPLACEMENT_NEIGHBOURS):k]
    right = idx[k + (1 if k < idx.size and idx[k] == i else 0):][:REPLACEMENT_NEIGHBOURS]
    rows = np.concatenate([left, right])
    if rows.size < 2 or not (len(left) and len(right)):
        return float("nan")
    vals = v[rows]
    if angle:  # unwrap around the nearest neighbour's value
        vals = v[rows[len(left) - 1]] + _wrap(vals - v[rows[len(left) - 1]])
    slope, intercept = np.polyfit(t[rows] - t[i], vals, 1)
    return float(intercept % 360.0) if angle else float(intercept)


def quantum(v: np.ndarray) -> float | None:
    """The step a source writes a signal in (1 kt, 25 ft, 64 ft/min), or None when its
    values are not on a grid: a replacement rounded to it is a value the source could have
    sent, and no closer to a bound than the data can say."""
    finite = v[np.isfinite(v)]
    levels = np.unique(finite)
    if levels.size < 3:
        return None
    step = float(np.min(np.diff(levels)))
    if step <= 0:
        return None
    ratio = finite / step
    on_grid = np.abs(ratio - np.round(ratio)) < 1e-6 * np.maximum(1.0, np.abs(ratio))
    return step if on_grid.mean() > 0.99 else None


def noise_limit(residual: np.ndarray, floor: float) -> float:
    """The outlier limit: a floor, or five robust standard deviations of the residuals."""
    r = residual[np.isfinite(residual)]
    if r.size < 10:
        return floor
    spread = 1.4826 * median(np.abs(r - median(r)))
    return max(floor, NOISE_FACTOR * spread)


BIAS_ROWS = 31  # the running median of the witness's offset: about half a minute of 1-Hz data


def running_offset(v: np.ndarray, wit: np.ndarray, use: np.ndarray, angle: bool = False) -> np.ndarray:
    """The witness's running median offset from the signal, to add to the witness: positions
    fitted over ±8 s lag a decelerating aircraft's speed by a knot or two, and OpenSky's
    position timing biases it too; with the offset added only what changes from one sample
    to the next is compared (a median over ~30 samples is not moved by the one outlier)."""
    offset = _wrap(v - wit) if angle else v - wit
    offset = np.where(use & np.isfinite(offset), offset, np.nan)
    bias = pd.Series(offset).rolling(BIAS_ROWS, center=True, min_periods=5).median().to_numpy()
    return np.nan_to_num(bias, nan=0.0)


def find_outliers(t: np.ndarray, v: np.ndarray, witness, checked: np.ndarray, floor: float,
                  angle: bool = False) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Samples that the neighbours and the ``witness`` contradict.

    ``witness(good)`` gives the independent measurement per sample (it may depend on which
    samples are still good, as the carried altitude does); ``checked`` says which samples
    are eligible.  Returns (outlier mask, the neighbours' value, the witness's value), the
    values at the outliers as they were when each was found.
    """
    n = len(v)
    outlier = np.zeros(n, bool)
    pred_at = np.full(n, np.nan)
    wit_at = np.full(n, np.nan)
    finite = np.isfinite(v)
    limit = bias = None
    for _ in range(MAX_PASSES):
        good = finite & ~outlier
        pred = neighbour_prediction(t, v, good, angle)
        diff = _wrap(v - pred) if angle else v - pred
        if limit is None:
            limit = noise_limit(diff[checked], floor)
        rough = checked & good & (np.abs(diff) > limit)
        if not rough.any():  # the usual case: no sample off its neighbours, no witness needed
            break
        raw = witness(good)
        if bias is None:  # the witness's slow offset, taken once (one outlier does not move it)
            bias = running_offset(v, raw, checked & good, angle)
        wit = (raw + bias) % 360.0 if angle else raw + bias
        off_wit = np.abs(_wrap(v - wit) if angle else v - wit)
        nb_wit = np.abs(_wrap(pred - wit) if angle else pred - wit)
        cand = rough & (nb_wit < off_wit) & (off_wit > limit)
        if not cand.any():
            break
        # of candidates within two rows only the worst: the others may be its echo (the
        # prediction of a sample uses up to two neighbours on a side); the next pass, without
        # it, says whether they are outliers of their own
        mag = np.where(cand, np.abs(diff), 0.0)
        padded = np.concatenate([np.zeros(ECHO_ROWS), mag, np.zeros(ECHO_ROWS)])
        peak = cand.copy()
        for k in range(1, ECHO_ROWS + 1):
            peak &= (mag >= padded[ECHO_ROWS - k:len(mag) + ECHO_ROWS - k]) & (mag > padded[ECHO_ROWS + k:len(mag) + ECHO_ROWS + k])
        if not peak.any():
            break
        outlier |= peak
        pred_at[peak], wit_at[peak] = pred[peak], wit[peak]
    return outlier, pred_at, wit_at


def disagreeing_stretches(off: np.ndarray, limit: np.ndarray | float, checked: np.ndarray) -> list[tuple[int, int]]:
    """Runs of at least ``STRETCH_SAMPLES`` consecutive checked samples whose disagreement
    with the positions exceeds ``limit``: (first, last) row."""
    bad = np.concatenate([[False], checked & (np.abs(off) > limit), [False]]).astype(np.int8)
    edges = np.diff(bad)
    starts, stops = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    return [(int(a), int(b) - 1) for a, b in zip(starts, stops) if b - a >= STRETCH_SAMPLES]


# --- a Trace ------------------------------------------------------------------------------------
def cross_check(trace: Trace) -> Trace:
    """Outliers replaced, disagreeing stretches made unknown, each with a finding."""
    d = trace.data
    present = set(d.columns)  # one look at the column index (a pandas membership test costs tens of µs)
    if len(d) < 4 or not {S.LAT, S.LON} <= present:
        return trace
    t = d[S.TIME].to_numpy(float)
    if np.any(np.diff(t) <= 0):  # cleaning orders time first; without it, nothing to say here
        return trace
    lines = d[S.LINE].to_numpy() if S.LINE in present else np.arange(len(d)) + 1
    cols = {c: d[c].to_numpy(float, na_value=np.nan).copy() for c in (r.signal for r in RULES) if c in present}
    changed, found = check_columns(t, d[S.LAT].to_numpy(float), d[S.LON].to_numpy(float),
                                   ~(_flag(d, present) > 0.5), cols, lines)
    if not changed:  # nothing found: the trace as it was
        return trace
    data = d.copy()
    for c in changed:
        data[c] = cols[c]
    return trace.with_(data=data, quality=list(trace.quality) + found)


def check_columns(t: np.ndarray, lat: np.ndarray, lon: np.ndarray, airborne: np.ndarray,
                  cols: dict[str, np.ndarray], lines: np.ndarray) -> tuple[set[str], list[Finding]]:
    """The rule on arrays (times increasing): ``cols`` (signal -> values, SI) corrected in
    place; returns the signals changed and the findings.  :func:`cross_check` calls it on a
    Trace, the live session on the samples it holds around the one it judges."""
    period = float(np.median(np.diff(t)))
    span = max(BASELINE_S, period)
    pos_speed, pos_dir = position_velocity(t, lat, lon, span)
    moving = airborne & (pos_speed > MOVING_MPS)
    findings: list[Finding] = []
    changed: set[str] = set()
    for rule in RULES:
        if rule.signal not in cols:
            continue
        v = cols[rule.signal]
        found = _witness(rule, t, v, cols, span, pos_speed, pos_dir, airborne, moving)
        if found is None:
            continue
        checked, witness, witness_name = found
        checked = checked & np.isfinite(v) & _close_neighbours(t, np.isfinite(v), max(NEIGHBOUR_MAX_S, 3 * period))
        if checked.sum() < 5:
            continue
        out, pred, wit = find_outliers(t, v, witness, checked, rule.floor, rule.angle)
        if out.any():
            changed.add(rule.signal)
            findings.append(_outlier_finding(rule, witness_name, t, lines, v, pred, wit, out))
            good = np.isfinite(v) & ~out
            step = None if rule.angle else quantum(v[good])
            for i in np.flatnonzero(out):
                fitted = replacement(t, v, good, int(i), rule.angle)
                fitted = fitted if np.isfinite(fitted) else pred[i]
                v[i] = np.round(fitted / step) * step if step else fitted
        if rule.signal in (S.TRACK, S.GROUNDSPEED):
            stretches = _stretches(rule, witness_name, t, lines, v, pos_dir if rule.angle else pos_speed, checked)
            if stretches:
                changed.add(rule.signal)
                findings.extend(stretches)
    return changed, findings


def _close_neighbours(t: np.ndarray, finite: np.ndarray, limit: float) -> np.ndarray:
    """Samples whose nearest valued neighbours (both, or the two on the one side at the
    track's ends) lie within ``limit`` seconds: only those can be contradicted by them."""
    idx = np.flatnonzero(finite)
    out = np.zeros(len(t), bool)
    if idx.size < 3:
        return out
    tt = t[idx]
    before = np.concatenate([[np.inf], np.diff(tt)])
    after = np.concatenate([np.diff(tt), [np.inf]])
    inner = (before <= limit) & (after <= limit)
    first = after[0] <= limit and after[1] <= limit
    last = before[-1] <= limit and before[-2] <= limit
    inner[0], inner[-1] = first, last
    out[idx] = inner
    return out


def _witness(rule: Rule, t, v, cols, span, pos_speed, pos_dir, airborne, moving):
    """(samples checked, the independent witness as a function of the good samples, its
    name) for one signal, or None when the track has no witness for it."""
    if rule.signal == S.TRACK:
        return moving, (lambda good: pos_dir), "the positions' direction"
    if rule.signal == S.GROUNDSPEED:
        return moving, (lambda good: pos_speed), "the positions' speed"
    if rule.signal == S.VERTICAL_RATE:
        if S.ALT not in cols:
            return None
        alt = cols[S.ALT]
        return airborne, (lambda good: altitude_slope(t, alt, span, np.isfinite(alt))), "the altitude's slope"
    if S.VERTICAL_RATE in cols:  # altitude: the vertical rate carried from the previous good sample
        rate = cols[S.VERTICAL_RATE]
        return airborne, (lambda good: carried_altitude(t, v, rate, good)), "the vertical rate"
    # no vertical rate (Flightradar24): the two samples on each side, each pair on its own
    return airborne, (lambda good: one_sided_agreement(t, v, good)), "the samples on either side"


def _flag(d: pd.DataFrame, present: set) -> np.ndarray:
    """The on-ground flag as 1.0 / 0.0, an unknown flag as 0.0 (airborne)."""
    if S.ONGROUND not in present:
        return np.zeros(len(d))
    return float_column(d[S.ONGROUND], na_value=0.0)


def _fmt(rule: Rule, value: float) -> str:
    if not np.isfinite(value):
        return "—"
    return f"{value / rule.scale:.0f}{rule.unit}" if rule.unit == "°" else f"{value / rule.scale:.0f} {rule.unit}"


def _outlier_finding(rule: Rule, witness: str, t, lines, v, pred, wit, out) -> Finding:
    """"3 track values contradicted … (lines 12, 40, 41; line 12: 91° where …)": every line,
    the values of the first three."""
    rows = np.flatnonzero(out)
    many = len(rows) > 1
    shown = "; ".join(f"line {int(lines[i])}: {_fmt(rule, v[i])} where the neighbours say {_fmt(rule, pred[i])} "
                      f"and {witness} {_fmt(rule, wit[i])}" for i in rows[:3])
    if many:
        listed = ", ".join(str(int(lines[i])) for i in rows[:20]) + (" …" if len(rows) > 20 else "")
        shown = f"lines {listed}; {shown}{' …' if len(rows) > 3 else ''}"
    return Finding("outlier", f"{len(rows)} {rule.what} value{'s' if many else ''} contradicted by "
                   f"{'their' if many else 'its'} neighbours and by {witness}, replaced by "
                   f"{'their' if many else 'its'} neighbours' fit ({shown})", float(t[rows[0]]),
                   float(t[rows[-1]]), "warning")


def _stretches(rule: Rule, witness: str, t, lines, v, ref, checked) -> list[Finding]:
    off = _wrap(v - ref) if rule.angle else v - ref
    limit = STRETCH_TRACK_DEG if rule.angle else rule.floor + STRETCH_SPEED_FRACTION * np.abs(ref)
    out = []
    for a, b in disagreeing_stretches(off, limit, checked):
        middle = float(np.median(off[a:b + 1]))
        v[a:b + 1] = np.nan
        out.append(Finding("disagreement", f"the {rule.what} disagrees with {witness} by "
                           f"{_fmt(rule, middle)} (median) over lines {int(lines[a])}–{int(lines[b])} "
                           f"({b - a + 1} samples): {rule.what} unknown there", float(t[a]), float(t[b]),
                           "warning"))
    return out
