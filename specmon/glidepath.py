"""The vertical profile of a run of samples aligned with a runway: is it a final approach?

A final approach descends towards the runway on a glide path (the paper's α = 3°; model
strips fly 8° and steeper in the last metres), and a go-around is such a descent with a climb after it.  An aircraft in
level flight along a runway's axis (a pass at 2000 ft, a holding leg) or climbing along it
(a departure) is aligned with the runway but flies no approach, whatever its heights are
once a datum is found.  The profile needs no datum: it is the slope of the altitude
against the distance to the threshold, which a constant altitude offset does not change.

See :func:`vertical_profile` for the rule; the overall slope is the Theil–Sen estimate
(the median of the pairwise slopes, robust to the odd altitude spike and to 25-ft steps:
:func:`theil_sen_slope`, scipy's :func:`scipy.stats.theilslopes` slope).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .median import median

DESCENT, LEVEL, CLIMB, UNKNOWN = "descent", "level", "climb", "unknown"
MIN_PATH_DEG = 1.0  # shallower than this over the run: level flight, not a glide path
MIN_SAMPLES = 5  # airborne samples before the threshold needed to tell a profile
MIN_DROP_M = 15.0  # the altitude must change at least this much over the run to say "descent"
# a slope (altitude against distance to go) above this one is no climb of MIN_PATH_DEG: tan(-1°)
# moved towards 0 by a part in 10⁹, far more than the rounding of atan and degrees
CLIMB_SLOPE = math.tan(math.radians(-MIN_PATH_DEG)) * (1 - 1e-9)
FINAL_S = 30.0  # the final stretch judged: 2 km of an airliner's final, 1 km of a light aircraft's
LEVEL_STEP_M = 7.62  # one 25-ft altitude step: level flight's altitudes differ by this


@dataclass(frozen=True)
class Profile:
    kind: str  # descent | level | climb | unknown
    angle_deg: float  # the path angle, positive descending towards the runway; NaN if unknown
    samples: int  # the samples it was fitted on
    x_from: float  # their distances to the threshold, m
    x_to: float

    @property
    def is_approach(self) -> bool:
        """A descent consistent with a glide path."""
        return self.kind == DESCENT

    def describe(self) -> str:
        span = f"from x = {self.x_from:.0f} m to {self.x_to:.0f} m"
        if self.kind == UNKNOWN:
            return (f"its vertical profile cannot be told ({self.samples} airborne sample"
                    f"{'s' if self.samples != 1 else ''} with an altitude before the threshold)")
        if self.kind == LEVEL:
            return f"level flight along its axis ({self.angle_deg:+.1f}° {span}), not a descent to it"
        if self.kind == CLIMB:
            return f"a climb along its axis ({-self.angle_deg:.1f}° up {span}), not a descent to it"
        return f"a {self.angle_deg:.1f}° descent {span}"


def theil_sen_slope(y: np.ndarray, x: np.ndarray, at_most: float | None = None) -> float | None:
    """The Theil–Sen slope of y against x: the median of the slopes between every two points
    with different x.  The value of :func:`scipy.stats.theilslopes` (the same operations:
    a test holds them equal), written here because scipy's also sorts the slopes for a
    confidence interval and computes an intercept, which doubles the cost on every aligned
    run of every flight of a fleet (300 samples: 3.2 ms against 1.7 ms, measured).

    ``at_most``: None instead when the slope is above it, told without the median where no
    more than half the slopes are at most ``at_most`` (the median of a sorted middle pair
    lies between them): the climb test asks only that of most runs."""
    dx = x[:, np.newaxis] - x
    dy = y[:, np.newaxis] - y
    ahead = dx > 0
    slopes = dy[ahead] / dx[ahead]
    if at_most is not None and np.count_nonzero(slopes <= at_most) <= (slopes.size - 1) // 2:
        return None
    slope = float(np.median(slopes))
    return slope if at_most is None or slope <= at_most else None


def vertical_profile(t: np.ndarray, x: np.ndarray, alt: np.ndarray, airborne: np.ndarray) -> Profile:
    """The profile of one aligned run: ``x`` distance to the threshold (m, positive before
    it), ``alt`` the source altitude in any datum, ``airborne`` per sample.

    The run climbs when its altitude rises towards the runway (the Theil–Sen slope over all
    its airborne samples before the threshold); otherwise its profile is the path angle of
    its final stretch: the last ``FINAL_S`` seconds before its lowest point (where a
    go-around turns), from the median altitude of its first three samples to that of its
    last three.  A final stretch, not the whole run: a circuit's short final (a light
    aircraft level at circuit height until 500 m out, then down at 5°) is a final approach,
    and a long level intermediate segment before a 3° final does not make it level."""
    t, x, alt = np.asarray(t, float), np.asarray(x, float), np.asarray(alt, float)
    use = airborne & np.isfinite(alt) & np.isfinite(x) & (x > 0)
    n = int(use.sum())
    if n < MIN_SAMPLES:
        return Profile(UNKNOWN, math.nan, n, math.nan, math.nan)
    rows = np.flatnonzero(use)
    xs, hs = x[rows], alt[rows]
    slope = theil_sen_slope(hs, xs, at_most=CLIMB_SLOPE) if np.ptp(xs) > 0 else None
    overall = math.degrees(math.atan(slope)) if slope is not None else 0.0  # 0: no climb
    if overall <= -MIN_PATH_DEG and float(np.ptp(hs)) >= MIN_DROP_M:
        return Profile(CLIMB, overall, n, float(xs.max()), float(xs.min()))
    # the lowest point: the last sample within a 25-ft step of the minimum (level flight has no
    # one lowest sample; a go-around's bottom is where it turns)
    low = rows[np.flatnonzero(hs <= hs.min() + LEVEL_STEP_M)[-1]]
    final = rows[(rows <= low) & (t[rows] >= t[low] - FINAL_S)]
    if len(final) < MIN_SAMPLES:
        final = rows[rows <= low][-MIN_SAMPLES:]
    if len(final) < MIN_SAMPLES:
        return Profile(UNKNOWN, math.nan, len(final), math.nan, math.nan)
    head, tail = final[:3], final[-3:]
    dx = median(x[head]) - median(x[tail])  # finite: the rows used
    drop = median(alt[head]) - median(alt[tail])
    x_from, x_to = float(x[final[0]]), float(x[final[-1]])
    if dx <= 0:
        return Profile(UNKNOWN, math.nan, len(final), x_from, x_to)
    angle = math.degrees(math.atan(drop / dx))
    if angle >= MIN_PATH_DEG and drop >= MIN_DROP_M:
        kind = DESCENT
    elif angle <= -MIN_PATH_DEG:
        kind = CLIMB
    else:
        kind = LEVEL
    return Profile(kind, angle, len(final), x_from, x_to)
