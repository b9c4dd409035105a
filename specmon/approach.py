"""Approaches in a track: which runway, where each approach starts and ends, the altitude
datum, and the final-approach window that the specifications judge.

Detection uses the track alone: a sample is *aligned* with a runway when it lies in a
cone around the extended centreline (wider than Φ4's, so that the specification, not the
detector, judges lateral deviations), heads along the landing direction and is not far
above the field.  Runs of aligned samples are approaches when they descend towards the
runway on a glide path (:func:`run_profile`, :mod:`specmon.glidepath`): a level pass along
a runway's axis or a departure climbing along it is no approach; overlapping runs for
parallel runways go to the runway the aircraft is closest to over the last few kilometres.

The rules themselves -- the alignment cone (:class:`Alignment`), the window's gate and end
(:class:`WindowGate`), the go-around climb (:func:`climbed_away`) and the datum
(:func:`qnh_datum`, :func:`usable`, :func:`height_unknown`) and the vertical profile
(:func:`run_profile`) -- are written once here and
work on whole tracks (numpy arrays) and on single samples alike: the offline checker calls
them on a track's arrays, the live session (:mod:`specmon.live`) on each sample it holds.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass, field

import numpy as np

from . import frame
from . import signals as S
from .errors import NoApproachError
from .glidepath import UNKNOWN as PROFILE_UNKNOWN, Profile, vertical_profile
from .median import median
from .runways import Runway, RunwayDatabase
from .trace import Datum, Trace
from .units import FT, pressure_to_qnh_offset_m

ALIGN_CONE_DEG = 3.0  # detection cone half-angle around the centreline (Φ4 uses 2°)
ALIGN_CONE_BASE_M = 3048.0  # the cone's apex past the threshold when the runway length is unknown (Φ4's d_r)
ALIGN_HEADING_DEG = 30.0  # track within this of the runway heading
MAX_APPROACH_X_M = 25_000.0
MAX_APPROACH_H_M = 1500.0  # above the threshold (generous: the datum is not known yet)
ON_RUNWAY_HEADING_DEG = 60.0  # on the runway itself (the roll-out) the track may wander more
MIN_RUNWAY_WIDTH_M = 45.0  # the on-runway test's half-width, at least (the database's widths vary)
UNKNOWN_LENGTH_M = 3000.0  # a runway of unknown length, for the on-runway test
GO_AROUND_CLIMB_M = 150.0  # climbing this far above the lowest point: the approach was abandoned
MIN_WINDOW_SAMPLES = 3  # a final-approach window of fewer samples is not judged
# how far past an approach's last aligned sample its outcome and touchdown datum look: on-ground
# samples up to this many rows later, stale on-ground altitudes up to this many seconds later
DATUM_ROWS_AFTER = 30
STALE_AFTER_S = 120.0
GO_AROUND_END = "go-around (lowest point; h ≤ h_f never reached)"  # how such a window ends
MERGE_GAP_S = 30.0  # aligned runs closer than this are one approach
SEARCH_RADIUS_M = 30_000.0
DATUM_MAX_UNCERTAINTY_M = 30.0  # beyond this (100 ft) heights are not used at all
# Pressure altitude reported on the ground differs from the runway elevation by more than the
# 25-ft steps: antenna and static-port height, ground effect on the static pressure. The 20
# OpenSky landings of 2021-10-07 at Paris give offsets with a spread of about 5 m for one QNH.
GROUND_ALT_ERROR_M = 5.0
QNH_UNCERTAINTY_M = 12.5 * FT / 2  # a given QNH: the rounding of 25-ft altitude steps


@dataclass
class Segment:
    """One approach: rows [start, stop] of the cleaned track, towards ``runway``."""

    runway: Runway
    start: int
    stop: int
    outcome: str  # landed | touch-and-go | go-around | truncated
    median_abs_y: float
    score: int
    profile: Profile | None = None  # the run's vertical profile (a descent, or not told)


@dataclass
class TrackArrays:
    """The columns detection reads, as numpy arrays taken once per track (not per runway), and
    the track in each runway's frame as first asked for (a track is tried against every runway
    near it, then its approach is framed, its datum estimated and its outcome told)."""

    t: np.ndarray
    lat: np.ndarray
    lon: np.ndarray
    alt: np.ndarray
    track: np.ndarray | None  # deg true, None when the source has no usable track
    onground: np.ndarray  # bool
    groundspeed: np.ndarray  # m/s, NaN when unknown
    positions: frame.Positions | None = None
    _frames: dict = field(default_factory=dict, repr=False)

    @classmethod
    def of(cls, trace: Trace) -> "TrackArrays":
        d = trace.data
        n = len(d)
        present = set(d.columns)  # one look at the column index (a pandas membership test costs µs)
        track = d[S.TRACK].to_numpy(dtype=float) if S.TRACK in present else None
        if track is not None and np.isnan(track).all():
            track = None
        lat, lon = d[S.LAT].to_numpy(float), d[S.LON].to_numpy(float)
        return cls(trace.t, lat, lon, d[S.ALT].to_numpy(float), track,
                   d[S.ONGROUND].to_numpy(dtype=float) > 0.5 if S.ONGROUND in present else np.zeros(n, bool),
                   d[S.GROUNDSPEED].to_numpy(float) if S.GROUNDSPEED in present else np.full(n, np.nan),
                   frame.Positions.of(lat, lon))

    def __getstate__(self) -> dict:  # the frames are a cache: recomputed where they are needed
        return {**self.__dict__, "_frames": {}}

    def xy(self, runway: Runway) -> tuple[np.ndarray, np.ndarray]:
        """x and y in ``runway``'s frame (:func:`specmon.frame.position`'s)."""
        if id(runway) not in self._frames:
            self.remember(runway, *self.positions.xy(runway))
        return self._frames[id(runway)][1:]

    def remember(self, runway: Runway, x: np.ndarray, y: np.ndarray) -> None:
        self._frames[id(runway)] = (runway, x, y)  # the runway kept with them: its id stays its own


@dataclass(frozen=True)
class Alignment:
    """Whether samples are aligned with one runway: in the cone around its extended
    centreline, heading along it and not far above the field -- or on the runway itself.

    Every test takes numpy arrays (a track) or floats (one live sample) and answers in kind;
    ``rel`` is the track relative to the runway heading (:meth:`relative`)."""

    runway: Runway | None  # None for several runways' alignments stacked (:meth:`stacked`)
    length_m: float  # the on-runway test's length
    cone_base_m: float  # the cone's apex lies this far past the threshold
    width_m: float  # the on-runway test's half-width
    heading_deg: float  # the runway's

    @classmethod
    def of(cls, runway: Runway) -> "Alignment":
        # the cone's apex sits a runway length past the threshold (where a localizer would be),
        # so that a 100-m strip gets a narrow cone and a 3-km runway one like Φ4's
        known = runway.length_m > 0
        return cls(runway, runway.length_m if known else UNKNOWN_LENGTH_M,
                   runway.length_m if known else ALIGN_CONE_BASE_M,
                   max(runway.width_m if runway.width_m > 0 else MIN_RUNWAY_WIDTH_M, MIN_RUNWAY_WIDTH_M),
                   runway.heading_deg)

    @classmethod
    def stacked(cls, runways: list[Runway]) -> "Alignment":
        """The alignments of several runways as one, each parameter a column (one row per
        runway): its tests take (runways × samples) arrays and answer row by row as each
        runway's own alignment would, element for element."""
        one = [cls.of(r) for r in runways]

        def column(name: str) -> np.ndarray:
            return np.array([getattr(a, name) for a in one], dtype=float)[:, np.newaxis]

        return cls(None, column("length_m"), column("cone_base_m"), column("width_m"), column("heading_deg"))

    def relative(self, track_deg):
        """The track relative to the runway heading; an unknown track (NaN) counts as along it."""
        if isinstance(track_deg, float):  # one live sample: numpy's call overhead is most of the cost
            rel = frame.wrap_degrees(track_deg - self.heading_deg)
            return 0.0 if rel != rel else rel
        rel = frame.wrap_degrees(np.asarray(track_deg, dtype=float) - self.heading_deg)
        return np.where(np.isnan(rel), 0.0, rel)

    def cone(self, x):
        """The cone's half-width at ``x`` (it does not narrow past the threshold)."""
        before = (x if x > 0.0 else 0.0) if isinstance(x, float) else np.maximum(x, 0.0)
        return (before + self.cone_base_m) * math.tan(math.radians(ALIGN_CONE_DEG))

    def heading_along(self, rel):
        return abs(rel) < ALIGN_HEADING_DEG

    def on_final(self, x, y, h, rel):
        """In the cone, heading along the runway, not far above it (an unknown height counts
        as low: FR24 writes no altitude on the ground)."""
        low = ~(np.asarray(h) > MAX_APPROACH_H_M)
        return ((x > -self.length_m) & (x < MAX_APPROACH_X_M) & (abs(y) < self.cone(x))
                & self.heading_along(rel) & low)

    def on_runway(self, x, y, rel):
        return (x <= 0) & (x > -self.length_m) & (abs(y) < self.width_m) & (abs(rel) < ON_RUNWAY_HEADING_DEG)

    def aligned(self, x, y, h, rel):
        return self.on_final(x, y, h, rel) | self.on_runway(x, y, rel)


def _relative_track(tr: TrackArrays, alignment: Alignment, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    # heading from successive positions in the frame: where the source has no track, or where
    # its track is unknown (the cross-check found it contradicting the positions)
    dx, dy = np.gradient(-x, axis=-1), np.gradient(y, axis=-1)
    from_positions = np.degrees(np.arctan2(-dy, dx))
    if tr.track is None:
        return from_positions
    track = np.where(np.isnan(tr.track), alignment.heading_deg + from_positions, tr.track)
    return alignment.relative(track)


STACKED_ELEMENTS = 1 << 20  # runways × samples put in the frame at once (8 MB per array)


def aligned_masks(tr: TrackArrays, runways: list[Runway]) -> Iterator[tuple[Runway, np.ndarray, np.ndarray,
                                                                             np.ndarray, np.ndarray]]:
    """(runway, aligned, x, y, h) for each runway: which samples are aligned with it
    (:class:`Alignment`, the track from :func:`_relative_track`), and the track in its frame.
    The runways are put in the frame together (a few at a time for a long track): row by row
    the same numbers as one runway at a time (tested), in one pass of whole-array operations."""
    n = max(len(tr.t), 1)
    step = max(1, STACKED_ELEMENTS // n)
    for i in range(0, len(runways), step):
        group = runways[i:i + step]
        x, y = tr.positions.xy_many(group)
        h = np.asarray(tr.alt + 0.0, dtype=float) - np.array([r.elevation_m for r in group])[:, np.newaxis]
        alignment = Alignment.stacked(group)
        mask = alignment.aligned(x, y, h, _relative_track(tr, alignment, x, y))
        for k, rw in enumerate(group):
            tr.remember(rw, x[k], y[k])
            yield rw, mask[k], x[k], y[k], h[k]


def _could_align(tr: TrackArrays, runways: list[Runway]) -> list[Runway]:
    """Cheap pre-filter: the runways some sample tracks within the alignment tolerance of (an
    unknown track may: its heading then comes from the positions)."""
    if tr.track is None or np.isnan(tr.track).any() or not runways:
        return list(runways)
    headings = np.array([r.heading_deg for r in runways], dtype=float)[:, np.newaxis]
    close = (np.abs(frame.wrap_degrees(tr.track - headings)) < ALIGN_HEADING_DEG).any(axis=1)
    return [r for r, c in zip(runways, close) if c]


def climbed_away(height, lowest):
    """A go-around: the aircraft climbed well above the lowest point of its approach."""
    return height > lowest + GO_AROUND_CLIMB_M


def runs_of(mask: np.ndarray, t: np.ndarray, x: np.ndarray) -> list[tuple[int, int]]:
    """The aligned runs [first, last] of a track, closer than ``MERGE_GAP_S`` merged (and
    across holes in the data, see :func:`_runs`)."""
    return _runs(mask, t, MERGE_GAP_S, x)


def _runs(mask: np.ndarray, t: np.ndarray, merge_gap: float, x: np.ndarray) -> list[tuple[int, int]]:
    """Runs of aligned samples; aligned samples further apart than ``merge_gap`` start a new
    run, unless nothing was seen in between (no sample with a position: a hole in the data)
    and the aircraft was closer to the threshold after it than before: a gap in the data
    never splits an approach, while a circuit or a second landing, seen or not, does."""
    idx = np.flatnonzero(mask)
    if not len(idx):
        return []
    seen = np.cumsum(np.isfinite(x))  # samples with a known position, up to each row
    prev, cur = idx[:-1], idx[1:]  # each aligned sample and the aligned one before it
    hole = (seen[cur - 1] == seen[prev]) & (x[cur] < x[prev])
    split = np.flatnonzero((t[cur] - t[prev] > merge_gap) & ~hole)
    starts = [int(idx[0]), *idx[split + 1].tolist()]
    stops = [*idx[split].tolist(), int(idx[-1])]
    return list(zip(starts, stops))


def candidate_runways(trace: Trace | TrackArrays, db: RunwayDatabase) -> list[Runway]:
    tr = trace if isinstance(trace, TrackArrays) else TrackArrays.of(trace)
    alt = tr.alt
    order = np.argsort(np.where(np.isnan(alt), -np.inf, alt))  # lowest (and unknown) first
    picks = order[: max(1, len(order) // 3)]
    picks = picks[np.linspace(0, len(picks) - 1, min(len(picks), 12)).astype(int)]
    rows = sorted(set(picks.tolist()) | {len(alt) - 1})
    found: dict[str, Runway] = {}
    for rw in db.near_any(tr.lat[rows], tr.lon[rows], SEARCH_RADIUS_M):
        if not rw.closed and not math.isnan(rw.heading_deg) and "H" not in rw.ident.upper()[-1:]:
            found.setdefault(rw.name, rw)
    return list(found.values())


def find_approaches(trace: Trace, db: RunwayDatabase | None = None, runway: Runway | None = None,
                    arrays: TrackArrays | None = None) -> list[Segment]:
    """All approaches in ``trace`` (cleaned, geodetic), in time order (``arrays``: the trace's,
    when the caller holds them)."""
    if len(trace) < 2:
        raise NoApproachError("a single point cannot hold an approach", trace.source)
    tr = arrays if arrays is not None else TrackArrays.of(trace)
    runways = [runway] if runway is not None else candidate_runways(tr, db or RunwayDatabase.bundled())
    if not runways:
        raise NoApproachError("no runway within 30 km of the track's lowest points: the track approaches "
                              "no known runway (give --runway or --runway-threshold)", trace.source)
    t = tr.t
    candidates: list[Segment] = []  # aligned runs near a threshold, their profiles not yet told
    for rw, mask, x, y, h in aligned_masks(tr, runways if runway is not None else _could_align(tr, runways)):
        for a, b in _runs(mask, t, MERGE_GAP_S, x):
            near = (x[a:b + 1] < 8000) & (x[a:b + 1] > -500)
            if b - a < 2 or not near.any():
                continue
            if _airborne_before_threshold(tr, x, a, b) < 3:
                continue  # taxiing or ground handling along the runway, not an approach
            if np.nanmin(x[a:b + 1]) > 8000:  # still far out where the track ends: not yet on final
                continue
            score = int(((x[a:b + 1] > 0) & (x[a:b + 1] < 10_000)).sum())
            med_y = median(np.abs(y[a:b + 1][near]))  # finite: a position near the threshold
            candidates.append(Segment(rw, int(a), int(b), "", med_y, score))
    # overlapping runs (parallel runways, or a runway and its neighbour) keep the closest fit
    # among those that are approaches; a run's vertical profile (the costly part) is told only
    # for a run no closer approach has taken: the same choice as telling every run's first
    not_approaches: list[tuple[float, int, Runway, Profile]] = []
    chosen: list[Segment] = []
    order = sorted(range(len(candidates)), key=lambda k: (candidates[k].median_abs_y, -candidates[k].score))
    for k in order:
        s = candidates[k]
        if not all(s.stop < c.start or s.start > c.stop for c in chosen):
            continue
        x = tr.xy(s.runway)[0]
        s.profile = run_profile(t, x, tr.alt, tr.onground, s.start, s.stop)
        if not (s.profile.is_approach or s.profile.kind == PROFILE_UNKNOWN):
            not_approaches.append((s.median_abs_y, k, s.runway, s.profile))  # level, or climbing: no approach
            continue
        chosen.append(s)
    if not chosen:
        if not_approaches:  # said of the runway it flew closest to (the first found of equals)
            _, _, rw, profile = min(not_approaches, key=lambda n: n[:2])
            raise NoApproachError(f"the track approaches no runway: along {rw.name} it is in "
                                  f"{profile.describe()}", trace.source)
        where = f" near {', '.join(sorted({r.airport for r in runways}))}" if runways else ""
        raise NoApproachError(f"the track approaches no runway{where}: never aligned with an extended centreline "
                              "while descending towards the threshold", trace.source)
    chosen.sort(key=lambda s: s.start)
    for s in chosen:
        s.outcome = _outcome(trace, s, tr)
    return chosen


def run_profile(t: np.ndarray, x: np.ndarray, alt: np.ndarray, onground: np.ndarray, a: int, b: int) -> Profile:
    """The vertical profile of the aligned run [a, b] (:func:`specmon.glidepath.vertical_profile`):
    the offline detector calls it on each run, the live session on the run it established on."""
    part = slice(a, b + 1)
    return vertical_profile(t[part], x[part], alt[part], ~np.asarray(onground[part], bool))


def _airborne_before_threshold(tr: TrackArrays, x: np.ndarray, a: int, b: int) -> int:
    part = slice(a, b + 1)
    before = (x[part] > 0) & ~tr.onground[part] & ~(tr.groundspeed[part] < 3.0)  # walking pace: on the ground
    return int(before.sum())


def _outcome(trace: Trace, seg: Segment, tr: TrackArrays | None = None) -> str:
    tr = tr if tr is not None else TrackArrays.of(trace)
    x, _ = tr.xy(seg.runway)
    part = slice(seg.start, seg.stop + 1)
    alt, ground, gs = tr.alt, tr.onground, tr.groundspeed
    past = x[part] < 0
    on_ground = ground[part] & past
    landed = on_ground.sum() >= 2 or (past & (gs[part] < 40.0)).any()
    if not landed:  # the roll-out after the aligned run (a heading, not a track, on the ground)
        landed = _rolled_out(tr, seg, x, ground, gs)
    stale = trace.meta.get("stale_rows")  # quality.StaleRows
    if not landed and stale is not None and len(stale) and stale.onground is not None:
        t_end = tr.t[seg.stop]
        late = (stale.t > tr.t[seg.start]) & (stale.t <= t_end + STALE_AFTER_S)
        landed = int((stale.onground[late] > 0.5).sum()) >= 3 and seg.stop >= len(tr.t) - 1
    after = alt[seg.stop + 1:]
    seg_alt = alt[part]
    lowest = np.nanmin(seg_alt) if np.isfinite(seg_alt).any() else np.nan
    climbs = np.isfinite(lowest) and (
        (np.isfinite(after).any() and climbed_away(np.nanmax(after), lowest))
        or climbed_away(np.nanmax(seg_alt[np.nanargmin(seg_alt):]), lowest))
    if landed:
        return "touch-and-go" if climbs else "landed"
    if climbs:
        return "go-around"
    return "truncated"


ROLL_OUT_S = 120.0  # after an approach's last aligned sample, how long a roll-out is looked for
ROLL_OUT_MPS = 40.0  # slower than this on the runway (~78 kt): rolling out, not flying


def _rolled_out(tr: TrackArrays, seg: Segment, x: np.ndarray, ground: np.ndarray, gs: np.ndarray) -> bool:
    """Two samples on the runway, on the ground or slower than flight, within ``ROLL_OUT_S``
    after the approach: it landed, whatever the track column said there."""
    t = tr.t
    after = np.arange(len(t)) > seg.stop
    after &= t <= t[seg.stop] + ROLL_OUT_S
    if not after.any():
        return False
    rw = seg.runway
    _, y = tr.xy(rw)
    length = rw.length_m if rw.length_m > 0 else UNKNOWN_LENGTH_M
    on_runway = after & (x < 0) & (x > -length) & (np.abs(y) < max(rw.width_m, MIN_RUNWAY_WIDTH_M))
    return int((on_runway & (ground | (gs < ROLL_OUT_MPS))).sum()) >= 2


def estimate_datum(trace: Trace, seg: Segment, qnh_hpa: float | None = None,
                   arrays: TrackArrays | None = None) -> Datum:
    """The offset that turns the source altitude into altitude MSL, and how sure it is
    (``arrays``: the trace's, when the caller holds them)."""
    rw = seg.runway
    if trace.alt_datum in ("msl", "threshold"):
        return Datum("msl", 0.0, 0.0, f"source altitude is {trace.alt_datum.upper()} ({trace.format or 'trace'})")
    if qnh_hpa is not None:
        return qnh_datum(qnh_hpa)
    d = trace.data
    tr = arrays if arrays is not None else TrackArrays.of(trace)
    x, y = tr.xy(rw)
    alt = tr.alt
    width = max(rw.width_m if rw.width_m > 0 else 45.0, 30.0)
    length = rw.length_m if rw.length_m > 0 else 2000.0
    ground_flag = tr.onground
    idx = np.arange(len(alt))
    on_runway = (x < -100.0) & (x > -length) & (np.abs(y) < width) & np.isfinite(alt) \
        & (idx >= seg.start) & (idx <= seg.stop + DATUM_ROWS_AFTER)
    cand = on_runway & ground_flag
    if cand.sum() >= 3:
        lowest = np.nanmin(alt[cand])
        cand &= alt < lowest + 15.0  # a wrong on-ground flag at height is not the ground
    if cand.sum() >= 3:
        diffs = rw.elevation_at(x[cand]) - alt[cand]
        off = float(np.median(diffs))
        mad = 1.4826 * float(np.median(np.abs(diffs - off)))
        unc = math.sqrt(mad ** 2 + (25 * FT) ** 2 / 12 + GROUND_ALT_ERROR_M ** 2)  # spread, 25-ft steps, ground error
        return Datum("touchdown", off, unc, f"{int(cand.sum())} on-ground samples on the runway "
                     f"against its elevation ({rw.elevation_m:.1f} m)")
    # on-ground altitudes after the position froze (stale rows): on the runway, x unknown
    stale = trace.meta.get("stale_rows")  # quality.StaleRows
    if stale is not None and len(stale) and stale.onground is not None and stale.alt is not None:
        t_end = tr.t[seg.stop]
        st = ((stale.t >= tr.t[seg.start]) & (stale.t <= t_end + STALE_AFTER_S) & (stale.onground > 0.5)
              & ~np.isnan(stale.alt))
        if st.sum() >= 3:
            st_alt = stale.alt[st]
            st_alt = st_alt[st_alt < st_alt.min() + 15.0]
            elev = float(np.nanmean([rw.elevation_m, rw.elevation_at(-length)]))
            slope = abs(float(rw.elevation_at(-length)) - rw.elevation_m) / 2
            off = float(elev - np.median(st_alt))
            mad = 1.4826 * float(np.median(np.abs(st_alt - np.median(st_alt))))
            unc = math.sqrt(mad ** 2 + (25 * FT) ** 2 / 12 + GROUND_ALT_ERROR_M ** 2 + slope ** 2)
            return Datum("touchdown", off, unc, f"{len(st_alt)} on-ground altitudes reported after the position "
                         f"froze, against the runway's mean elevation ({elev:.1f} m)")
    # the transition to the ground: the last airborne fix and the first on-ground one
    ground_idx = np.flatnonzero(ground_flag & (idx >= seg.start) & (idx <= seg.stop + DATUM_ROWS_AFTER)
                                & (x < 200.0))
    if len(ground_idx):
        g = ground_idx[0]
        air = np.flatnonzero(np.isfinite(alt[:g]) & ~ground_flag[:g])
        if len(air) >= 2:
            a = air[-1]
            rate = _descent_rate(tr.t, alt, air[-4:])
            alt_hi = alt[a]
            alt_lo = alt[a] - max(rate, 0.0) * (tr.t[g] - tr.t[a])
            td = 0.5 * (alt_hi + alt_lo)
            unc = math.sqrt(((alt_hi - alt_lo) / 2) ** 2 + (25 * FT) ** 2 / 12 + GROUND_ALT_ERROR_M ** 2)
            return Datum("touchdown", float(rw.elevation_at(min(x[g], 0.0)) - td), unc,
                         f"touchdown between the fixes at lines {_line(d, a)} and {_line(d, g)}")
    return Datum("unresolved", 0.0, math.inf, "no altitude on the runway (on-ground samples) and no fix "
                 "either side of the touchdown, and no --qnh was given: height above the threshold is not known")


def _line(d, i: int) -> int:
    return int(d[S.LINE].iloc[i]) if S.LINE in d.columns else i + 1


def _descent_rate(t: np.ndarray, alt: np.ndarray, rows: np.ndarray) -> float:
    if len(rows) < 2:
        return 0.0
    slope = np.polyfit(t[rows] - t[rows[0]], alt[rows], 1)[0]
    return float(-slope)


def qnh_datum(qnh_hpa: float) -> Datum:
    """A given QNH: pressure altitude to altitude MSL, to the rounding of 25-ft steps."""
    return Datum("qnh", pressure_to_qnh_offset_m(qnh_hpa), QNH_UNCERTAINTY_M,
                 f"pressure altitude corrected to QNH {qnh_hpa:g} hPa")


def usable(datum: Datum) -> bool:
    return datum.resolved and datum.uncertainty_m <= DATUM_MAX_UNCERTAINTY_M


def window_too_short(gate_text: str, end_text: str, samples: int) -> str | None:
    """Why a window of ``samples`` samples is not judged, or None when it is long enough."""
    if samples >= MIN_WINDOW_SAMPLES:
        return None
    return (f"the final-approach window ({gate_text} to {end_text}) holds {samples} sample(s); "
            f"at least {MIN_WINDOW_SAMPLES} are needed")


def ground_altitude(x, runway: Runway, datum: Datum):
    """The source altitude of an on-ground sample that has none (Flightradar24 writes 0
    there): on the runway at ``x``, in the source's datum (``datum`` resolved)."""
    return runway.elevation_at(x) - datum.offset_m


def height_unknown(datum: Datum) -> str:
    """Why heights above the threshold cannot be judged with ``datum`` (not :func:`usable`)."""
    if not datum.resolved:
        return f"height above the threshold unknown: {datum.detail}"
    return f"datum uncertainty ±{datum.uncertainty_m:.0f} m is too large to judge heights"


@dataclass(frozen=True)
class WindowGate:
    """Where the final-approach window starts (the gate) and ends (ψ ≥ 0), as a rule on x and h.

    By default the gate is the height ``gate_height_m`` above the threshold and the end
    h ≤ h_f; ``from_x_m`` gates by distance instead (the paper's x < 800 m).  When heights
    above the threshold are not known (no usable datum) both go by distance: the gate and
    the end are where the nominal α path through the aim point (d past the threshold) is at
    the gate height and at h_f.  Every test takes arrays or floats."""

    gate_height_m: float
    h_f: float
    from_x_m: float | None = None
    from_x_source: str = "--from-x"  # who asked for the distance gate (shown in the report)
    heights_known: bool = True
    alpha_deg: float = 3.0
    aim_m: float = 1000 * FT

    @classmethod
    def of(cls, values: dict, gate_height_m: float, from_x_m: float | None = None,
           from_x_source: str = "--from-x", heights_known: bool = True) -> "WindowGate":
        """The gate of a specification's parameter values (h_f, alpha, d)."""
        return cls(gate_height_m, values.get("h_f", 15 * FT), from_x_m, from_x_source, heights_known,
                   values.get("alpha", 3.0), values.get("d", 1000 * FT))

    @property
    def _tan(self) -> float:
        return math.tan(math.radians(self.alpha_deg))

    @property
    def x_gate(self) -> float:
        """The gate by distance (heights unknown)."""
        return self.from_x_m if self.from_x_m is not None else self.gate_height_m / self._tan - self.aim_m

    @property
    def x_end(self) -> float:
        """The end by distance (heights unknown): where the nominal path is at h_f."""
        return self.h_f / self._tan - self.aim_m

    def inside(self, x, h):
        """Past the gate."""
        if not self.heights_known:
            return x <= self.x_gate
        if self.from_x_m is not None:
            return x <= self.from_x_m
        return h <= self.gate_height_m

    def at_end(self, x, h):
        """The window's end is reached here (h ≤ h_f; by distance when heights are unknown)."""
        return h <= self.h_f if self.heights_known else x <= self.x_end

    def psi(self, x):
        """ψ of the until when heights are unknown (the end by distance): +∞ at the end, −∞ before."""
        return np.where(x <= self.x_end, np.inf, -np.inf)

    @property
    def text(self) -> str:
        if not self.heights_known:
            return (f"x ≤ {self.x_gate:.0f} m (heights unknown: where the nominal {self.alpha_deg:g}° path "
                    f"is at the gate)")
        if self.from_x_m is not None:
            return f"x ≤ {self.from_x_m:g} m ({self.from_x_source})"
        return f"established on the centreline and below {self.gate_height_m / FT:.0f} ft above the threshold"

    @property
    def end_text(self) -> str:
        return "h ≤ h_f" if self.heights_known else f"x ≤ {self.x_end:.0f} m (where the nominal path is at h_f)"
