"""The live session: samples of many aircraft in, verdicts as the approaches unfold out.

A source (a MAVLink link, an SBS-1 feed) calls :meth:`LiveSession.add` with one geodetic
sample of one aircraft (the columns of :mod:`specmon.signals`) and :meth:`LiveSession.tick`
with the time now; the session answers with :class:`Event` objects (an aircraft established
on a runway, a verdict that changed, a link gone stale, an approach completed) and never
prints.  Per aircraft it keeps:

* the samples received (a bounded history before the approach, then the whole approach),
  which become the :class:`~specmon.trace.Trace` the offline checker judges at the end;
* one online monitor per candidate runway (parallel runways: the closest fit wins, as
  offline), started when the aircraft establishes: the same gate as the offline window
  (aligned with a runway's extended centreline and past the gate), fed the same samples in
  the runway frame, cleaned as :func:`specmon.quality.clean` cleans them (repeated or
  earlier times, stale positions, and spikes -- one sample late, once the next one is known),
  with a gap marked where the offline window marks one, restarted where the offline window
  restarts (the aircraft climbed back out of the gate), and ending where it ends (h ≤ h_f;
  the last aligned sample; the lowest point of a go-around -- samples wait until that is
  known, which on a steady descent is at once); so its final answer is the offline
  checker's on the same samples.

What it shows before the end is what offline would judge: an aircraft's verdict changes are held
until the glide-path rule (:func:`specmon.approach.run_profile`) says the aligned run so far
descends (a level pass or a climb along a runway's axis is no approach offline), and the end
applies the rule to the whole run, withdrawing what was shown if the run proves no approach.
ADS-B samples (``LiveConfig.cross_check``) are cross-checked by the offline rule
(:func:`specmon.crosscheck.check_columns`) on the samples around them, four to seven samples
late, so one bad track or speed value decides no verdict live either.

Equal by construction: every rule is the offline one, called on the samples the session
holds -- the alignment cone, gate and end (:class:`specmon.approach.Alignment`,
:class:`specmon.approach.WindowGate`), the go-around climb, the datum, the airspeed basis
(:mod:`specmon.airspeed`), the data-quality limits and tests (:mod:`specmon.quality`) and
the reasons (:mod:`specmon.verdict`).  The tests feed every real flight of the repository to
both, sample by sample.

Time is the source's (the vehicle's clock for MAVLink, the receiver's for SBS): the session is
told the source's time now (``tick``).  Staleness: a link silent for ``stale_after_s`` shows
as stale, and silent for longer than the maximum gap as such; whether the silence is a gap in
the data is said by the next sample's own time, as offline (a stalled radio may still deliver
what it buffered), and an approach that ends in silence ends open, so a verdict is never
satisfied over data that did not arrive; silent for ``vanish_after_s``, the aircraft is closed
and its approach reported, so memory stays bounded however many aircraft pass.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field
from typing import Any, Callable, Iterable

import numpy as np
import pandas as pd

from . import approach, crosscheck, frame, quality
from . import signals as S
from .airspeed import approach_u
from .approach import Alignment, WindowGate, ground_altitude
from .glidepath import UNKNOWN as PROFILE_UNKNOWN
from .runways import Runway, haversine_m
from .spec import Spec
from .trace import Datum, Trace
from .units import FT
from .verdict import OPEN_END, SATISFIED, UNKNOWN, VIOLATED, Verdict, gap_in_data, gate_in_gap, unseen_start

GEODETIC = (S.TIME, S.LAT, S.LON, S.ALT, S.GROUNDSPEED, S.TRACK, S.VERTICAL_RATE, S.ONGROUND)
PARALLEL_GATE_S = 60.0  # after establishment: how long another runway's gate is looked for
RELEAD_EVERY = 8  # samples between re-choosing the closest runway (a median over the approach)
PSI = "__psi"  # the sample key of ψ when the window ends by distance (heights unknown)
NOT_AN_APPROACH = "not an approach"  # the run it established on is level or climbing: offline drops it
WITHDRAWN = "the verdicts shown are withdrawn"  # a descent seen live that the whole run does not confirm
# The cross-check of a sample (specmon.crosscheck.cross_check, the offline rule) needs the
# samples after it: its neighbours' prediction the next good one, its replacement value the
# fit of three good samples on each side; so a sample is judged four cleaned samples late
# (4 s of 1-Hz ADS-B).  One sample (the spike filter's delay) gives the same outlier flags
# on the 166 planted outliers of tests/test_crosscheck.py in 161 cases but the same
# replacement value in only 79; four give 163 and 161 (the rest differ by the window's
# noise limit).  The rule sees CROSS_CHECK_BEFORE samples before the sample (its running
# median offset spans 31, its noise limit wants many).
CROSS_CHECK_AHEAD = crosscheck.REPLACEMENT_NEIGHBOURS + 1
CROSS_CHECK_BEFORE = 90
# The rule costs ~3 ms a call on ~95 samples (numpy overheads; measured on this 2-core machine
# under load): it runs once per CROSS_CHECK_BATCH samples, each then judged with four to seven
# samples after it (4-7 s of 1-Hz ADS-B late); VLG8018 live: 0.97 ms per sample, 0.36 without
CROSS_CHECK_BATCH = 4
CROSS_CHECKED = tuple(rule.signal for rule in crosscheck.RULES)
PROFILE_EVERY_S = 1.0  # while verdicts are held for want of a descent: the glide-path rule this often
# The maximum gap (specmon.quality.max_gap, three median sampling periods) is taken on the
# periods between cleaned samples (repeated positions and spikes left out), as offline.  Offline
# the median is over the approach (from its first aligned sample to 60 samples after its last);
# live it is over the last GAP_PERIODS_SEEN periods up to the sample judged, as the rest is not
# yet seen: equal where the rate is steady over both, not where it changes during the approach.
GAP_PERIODS_SEEN = 64
MSL = Datum("msl", 0.0, 0.0, "source altitude is MSL")


@dataclass
class LiveConfig:
    spec: Spec
    values: dict[str, float]  # parameter values in SI (V_so included when known)
    unavailable: dict[str, str] = field(default_factory=dict)  # signal/parameter -> why unknown
    runway: Runway | None = None  # fixed runway (--runway / --runway-threshold)
    runways: list[Runway] = field(default_factory=list)  # candidates (--airport)
    datum: Datum = MSL  # how the source altitude becomes altitude MSL (offset, ± uncertainty)
    gate_height_m: float = 1000 * FT
    from_x_m: float | None = None  # the paper's window instead of the height gate
    wind: tuple[float, float] | None = None  # (from deg true, m/s): Φ1 on airspeed
    max_gap_s: float | None = None  # None: as offline, 3 sampling periods (specmon.quality.max_gap)
    stale_after_s: float = 2.0
    vanish_after_s: float = 60.0
    history_s: float = 180.0  # samples kept before establishment (for the offline report)
    after_s: float = 60.0  # samples kept after h ≤ h_f (touchdown, roll-out: the datum)
    max_samples: int = 20_000  # per aircraft; beyond, the approach is closed (memory bound)
    # ADS-B: velocity and position come in separate messages; each sample is cross-checked as
    # offline (specmon.crosscheck), CROSS_CHECK_AHEAD samples late
    cross_check: bool = False



@dataclass(frozen=True)
class Basis:
    """How an approach's heights are judged: the datum, the gate and end it allows (by
    height, or by distance when heights are unknown), and what is unavailable, as offline."""

    datum: Datum
    gate: WindowGate
    unavailable: dict

    @classmethod
    def of(cls, config: LiveConfig, datum: Datum) -> "Basis":
        known = approach.usable(datum)
        unavailable = dict(config.unavailable)
        if not known:
            unavailable.setdefault(S.H, approach.height_unknown(datum))
        gate = WindowGate.of(config.values, config.gate_height_m, config.from_x_m, heights_known=known)
        return cls(datum, gate, unavailable)

    @property
    def heights_known(self) -> bool:
        return self.gate.heights_known

    @property
    def h_uncertainty(self) -> float:
        """± m of h from the datum, widening h's margins as offline does."""
        return self.datum.uncertainty_m if self.heights_known else 0.0


# --- events --------------------------------------------------------------------------------
@dataclass
class Event:
    key: str
    t: float


@dataclass
class Established(Event):
    runway: Runway
    x: float
    h: float
    basis: "Basis | None" = None  # the datum its heights are judged on (None: as configured)

    @property
    def heights(self) -> str:
        """How this approach's heights are judged, for the screen."""
        b = self.basis
        if b is None or b.datum.method == "msl":
            return ""
        if not b.heights_known:
            return (f"heights unknown ({b.unavailable.get('h', b.datum.detail)}): Φ5 and Φ undecided, the window "
                    f"gated by distance ({b.gate.text})")
        return f"heights on the datum {b.datum.method} {b.datum.offset_m:+.1f} m ± {b.datum.uncertainty_m:.1f} m"


@dataclass
class VerdictChange(Event):
    spec_id: str
    name: str
    old: str
    new: str
    x: float
    h: float
    margin: float  # the specification's margin at the sample (m or m/s), negative when violated
    lower: float | None  # the robustness interval after the sample
    upper: float | None


@dataclass
class Stale(Event):
    silence_s: float
    gap_marked: bool  # silent for longer than the maximum gap


@dataclass
class Resumed(Event):
    silence_s: float


@dataclass
class Completed(Event):
    reason: str  # "h ≤ h_f then ground" / "vanished" / "go-around" / "closed" / "memory"
    label: str
    aircraft: dict
    runway: Runway | None
    verdicts: list[Verdict]  # the online monitor's final answer (empty if never established)
    samples: pd.DataFrame  # everything kept of this aircraft, geodetic
    counters: dict[str, int]
    window: "WindowSpan | None" = None  # the samples the lead runway's monitor judged
    not_judged: str = ""  # why the window was not judged (too few samples; then no verdicts)
    withdrawn: bool = False  # verdicts were shown (a descent so far) but the whole run is no approach

    def trace(self, source: str, fmt: str, alt_datum: str) -> Trace:
        return Trace(self.samples.reset_index(drop=True), source=source, format=fmt,
                     aircraft=dict(self.aircraft), alt_datum=alt_datum)


@dataclass
class DescentSeen(Event):
    """The glide-path rule (:func:`specmon.approach.run_profile`) on the aligned run so far
    says it descends: from here its verdicts are shown (before, they were held, as a level
    pass or a climb along the axis is no approach offline)."""

    runway: Runway
    profile: Any


@dataclass
class WindowRestarted(Event):
    """The aircraft climbed back out of the gate: as offline, the window starts again."""

    runway: Runway
    x: float
    h: float


@dataclass
class WindowSpan:
    """The samples a monitor judged: first and last time, how many (offline: WindowInfo)."""

    t_start: float = math.nan
    t_end: float = math.nan
    samples: int = 0

    def add(self, t: float) -> None:
        if not self.samples:
            self.t_start = t
        self.t_end = t
        self.samples += 1


# --- the monitor protocol -------------------------------------------------------------------
def default_monitor_factory(spec: Spec, values: dict, unavailable: dict, h_uncertainty: float = 0.0,
                            psi_key: str | None = None):
    from .online import OnlineMonitor  # the online monitor, equal to the offline one at the end

    return OnlineMonitor(spec, values, unavailable, h_uncertainty=h_uncertainty, psi_key=psi_key)


def verdict_states(status: Any) -> dict[str, tuple[str, float, float]]:
    """``{spec id: (status, lower, upper)}`` from an :class:`specmon.online.OnlineStatus`."""
    return {sid: (status.status(sid), status.bounds[2 * i], status.bounds[2 * i + 1])
            for i, sid in enumerate(status.ids)}


# --- per-aircraft state ----------------------------------------------------------------------
@dataclass
class Candidate:
    """One runway an established aircraft may be landing on, with its own monitor.

    Parallel runways (LFPG 09L/09R) both hold the aircraft in their cones at the gate; like
    the offline detector, the one the aircraft stays closest to (median |y| over the last
    5 km) wins, and until the end that can change, so each keeps a monitor.
    """

    runway: Runway
    monitor: Any
    alignment: Alignment
    basis: Basis
    states: dict = field(default_factory=dict)
    window: WindowSpan = field(default_factory=WindowSpan)
    early: list = field(default_factory=list)  # verdict changes held until the window may be judged
    # and until a descent is seen (AircraftTrack.descent_seen)
    near_abs_y: list = field(default_factory=list)
    last_abs_y: float = math.inf
    last_frame: tuple[float, float, float] = (math.nan, math.nan, math.nan)  # x, y, h
    min_h: float = math.inf
    done: bool = False  # h ≤ h_f reached: the window has ended
    last_aligned_t: float = -math.inf
    rows_after: int = 0  # after h ≤ h_f: samples since the last aligned one
    segment_end_t: float | None = None  # no aligned sample for MERGE_GAP_S: the approach is over
    # What the offline window will hold is known only later: it ends at the last sample
    # aligned with the runway (a track that stops or turns away) or, after a go-around, at
    # the lowest point.  A sample (or gap) waits here until both are behind it — a later
    # aligned sample, and a later new lowest point — and is then fed; on a steady descent
    # that is at once.  Entries: [item, after it an aligned sample, after it a new minimum].
    pending: list = field(default_factory=list)

    def score(self) -> float:
        return float(np.median(self.near_abs_y)) if self.near_abs_y else self.last_abs_y


@dataclass
class AircraftTrack:
    key: str
    aircraft: dict
    history: deque = field(default_factory=deque)  # samples before establishment
    approach: list = field(default_factory=list)  # samples from establishment on
    phase: str = "tracking"  # tracking | established | decided
    candidates: list = field(default_factory=list)
    lead: Candidate | None = None  # the runway the verdicts are shown for
    last_t: float = -math.inf  # last sample kept (any)
    last_fed_t: float | None = None  # last sample fed to the monitor
    prev_latlon: tuple[float, float] | None = None
    dts: deque = field(default_factory=lambda: deque(maxlen=GAP_PERIODS_SEEN))  # cleaned samples' periods
    stale: bool = False
    gap_marked: bool = False
    decided_t: float | None = None
    ground_count: int = 0
    # after an approach: its last aligned sample; another approach starts only after more than
    # MERGE_GAP_S without one (offline: aligned runs closer than that are one approach)
    aligned_until: float | None = None
    established_t: float = -math.inf
    first_t: float | None = None  # the first sample processed (the track's start)
    processed_t: float | None = None  # the last sample processed (cleaned)
    previous_t: float | None = None  # and the one before it: what the window's first sample follows
    # the glide-path rule on the aligned run so far says "descent": verdicts are shown from then
    # on (held before: offline a level pass or a climb along the axis is no approach)
    descent_seen: bool = False
    profile_t: float = -math.inf  # when the rule was last applied while verdicts were held
    relead_count: int = 0
    held: dict | None = None  # the latest sample, until the next says whether it is a spike
    before_held: dict | None = None
    # cleaned samples without a climb rate, until the next cleaned one gives it (offline: the
    # derivative of h), and the cleaned sample before them
    unrated: deque = field(default_factory=deque)
    # ADS-B: the cleaned samples around the ones still to be cross-checked (the last ``ahead``)
    checking: deque = field(default_factory=deque)
    ahead: int = 0
    last_clean: dict | None = None
    _gap_cache: tuple | None = None
    counters: dict = field(default_factory=lambda: {"samples": 0, "fed": 0, "duplicate": 0, "backwards": 0,
                                                    "stale_position": 0, "spike": 0, "gaps": 0,
                                                    "outlier": 0})

    @property
    def runway(self) -> Runway | None:
        return self.lead.runway if self.lead is not None else None

    @property
    def states(self) -> dict:
        return self.lead.states if self.lead is not None else {}

    @property
    def last_frame(self) -> tuple[float, float, float]:
        return self.lead.last_frame if self.lead is not None else (math.nan, math.nan, math.nan)

    @property
    def label(self) -> str:
        a = self.aircraft
        if a.get("callsign") or a.get("icao24"):
            return str(a.get("callsign") or a.get("icao24"))
        return f"sysid {a['sysid']}" if a.get("sysid") is not None else self.key

    def all_samples(self) -> pd.DataFrame:
        rows = list(self.history) + self.approach
        return pd.DataFrame(rows, columns=_columns(rows))

    def max_gap(self, config: LiveConfig) -> float:
        """The offline default (:func:`specmon.quality.max_gap`) on the periods seen so far
        (see ``GAP_PERIODS_SEEN``)."""
        if config.max_gap_s is not None:
            return config.max_gap_s
        n = len(self.dts)
        if self._gap_cache is None or n != self._gap_cache[0] and (n < 16 or self.counters["samples"] % 16 == 0):
            # a median per sample costs more than the monitor itself: refreshed every 16 samples
            self._gap_cache = (n, quality.max_gap(self.dts))
        return self._gap_cache[1]


def _columns(rows: list[dict]) -> list[str]:
    cols = list(GEODETIC)
    for r in rows[:1] + rows[-1:]:
        cols += [k for k in r if k not in cols]
    return cols


class LiveSession:
    """Every aircraft of one source; see the module docstring."""

    def __init__(self, config: LiveConfig,
                 monitor_factory: Callable[[Spec, dict, dict], Any] = default_monitor_factory):
        self.config = config
        self.monitor_factory = monitor_factory
        self.tracks: dict[str, AircraftTrack] = {}
        self.clock = -math.inf  # the latest sample time seen (feed time)
        self.counters = {"samples": 0, "established": 0, "completed": 0, "vanished": 0}
        self.basis = Basis.of(config, config.datum)  # lent datums may give a later approach a better one
        self._lenders: list = []  # DatumSample of judged approaches (specmon.fleet), for lend()
        self._alignments: dict[str, Alignment] = {}
        self._runways: list[Runway] = []
        self._use_runways([config.runway] if config.runway is not None else list(config.runways))
        self._centre = None
        if self._runways:
            self._centre = (float(np.mean([r.lat for r in self._runways])),
                            float(np.mean([r.lon for r in self._runways])))

    def _new_monitor(self, basis: Basis):
        cfg = self.config
        psi_key = None if basis.heights_known else PSI
        if basis.h_uncertainty or psi_key:
            return self.monitor_factory(cfg.spec, dict(cfg.values), dict(basis.unavailable), basis.h_uncertainty,
                                        psi_key)
        return self.monitor_factory(cfg.spec, dict(cfg.values), dict(basis.unavailable))

    def _candidate(self, rw: Runway, basis: Basis) -> Candidate:
        return Candidate(rw, self._new_monitor(basis), self._alignments[rw.name], basis)

    def lend(self, datums) -> None:
        """Datums that judged approaches fixed (:func:`specmon.fleet.datum_samples`): where the
        configured datum cannot give heights (pressure altitude, no QNH), an approach that
        starts later near them in space and time borrows theirs, as a fleet run does."""
        self._lenders.extend(datums)

    def _basis_at(self, key: str, sample: dict) -> Basis:
        """The basis of an approach starting with ``sample``: the configured datum when usable,
        else one lent by approaches judged near it (specmon.fleet.lend_datum), else none."""
        if self.basis.heights_known or not self._lenders:
            return self.basis
        from .fleet import DatumSample, lend_datum

        wanting = DatumSample(key, float(sample[S.TIME]), float(sample[S.LAT]), float(sample[S.LON]),
                              "unresolved", 0.0, math.inf)
        lent = lend_datum(wanting, self._lenders)
        return Basis.of(self.config, lent) if lent is not None else self.basis

    def _use_runways(self, runways: list[Runway]) -> None:
        self._runways = runways
        self._alignments = {rw.name: Alignment.of(rw) for rw in runways}

    def set_runways(self, runways: list[Runway]) -> None:
        """The candidate runways (automatic detection: those near the vehicle)."""
        if self.config.runway is not None:
            return
        self._use_runways(list(runways))
        self._centre = None  # near-by runways of several airports: no single centre to pre-filter on

    # --- feeding ------------------------------------------------------------------------
    def add(self, key: str, sample: dict, aircraft: dict | None = None) -> list[Event]:
        """One geodetic sample of aircraft ``key``; returns what it changed."""
        events: list[Event] = []
        tr = self.tracks.get(key)
        if tr is None:
            tr = self.tracks[key] = AircraftTrack(key, dict(aircraft or {}))
        elif aircraft:
            tr.aircraft.update({k: v for k, v in aircraft.items() if v})
        t = float(sample[S.TIME])
        self.counters["samples"] += 1
        tr.counters["samples"] += 1
        self.clock = max(self.clock, t)
        if tr.stale:
            tr.stale = False
            events.append(Resumed(key, t, t - tr.last_t))
        # the offline cleaning on the samples held: a repeated or earlier timestamp is dropped
        backwards, duplicate = quality.time_fault(t, tr.last_t)
        if backwards or duplicate:
            tr.counters["backwards" if backwards else "duplicate"] += 1
            return events
        tr.last_t = t
        lat, lon = _num(sample.get(S.LAT)), _num(sample.get(S.LON))
        previous, tr.prev_latlon = tr.prev_latlon, (lat, lon)
        stale_pos = previous is not None and bool(quality.repeated_while_moving(
            lat, lon, previous[0], previous[1], _num(sample.get(S.GROUNDSPEED))))
        if tr.phase == "tracking":
            tr.history.append(sample)
            while tr.history and t - tr.history[0][S.TIME] > self.config.history_s:
                tr.history.popleft()
        else:
            tr.approach.append(sample)
        events.extend(self._overdue(tr, t))
        if stale_pos:
            tr.counters["stale_position"] += 1
            return events
        if math.isnan(lat) or math.isnan(lon):
            return events
        # as the offline spike filter: a fix impossible from both neighbours is dropped, so a
        # sample is judged one sample late, once its successor is known
        held, tr.held = tr.held, sample
        if held is not None:
            if tr.before_held is not None and _spike(tr.before_held, held, sample):
                tr.counters["spike"] += 1
            else:
                events.extend(self._checked(tr, held))
        tr.before_held = held
        return events

    def _checked(self, tr: AircraftTrack, sample: dict | None) -> list[Event]:
        """ADS-B: the cleaned samples cross-checked by the offline rule
        (:func:`specmon.crosscheck.cross_check`) on the samples held around them, each once
        ``CROSS_CHECK_AHEAD`` samples have followed it (``sample`` None: the end of the data,
        where the rest are checked on what there is, as offline at a track's end).  An outlier
        goes on replaced from its neighbours, a stretch that disagrees with the positions
        unknown, so one bad value decides no verdict live either."""
        if not self.config.cross_check:
            return self._cleaned(tr, sample)
        if sample is not None:
            far = (tr.phase == "tracking" and self._centre is not None and self.config.runway is None and
                   float(haversine_m(float(sample[S.LAT]), float(sample[S.LON]), *self._centre))
                   > approach.MAX_APPROACH_X_M + 10_000)
            if far and not tr.ahead:  # far from every runway: it cannot establish (cost: 200 aircraft)
                tr.checking.clear()
                return self._cleaned(tr, sample)
            tr.checking.append(sample)
            tr.ahead += 1
        events: list[Event] = []
        if tr.ahead and (tr.ahead >= CROSS_CHECK_AHEAD + CROSS_CHECK_BATCH - 1 or sample is None):
            rows = list(tr.checking)
            ready = tr.ahead - CROSS_CHECK_AHEAD + 1 if sample is not None else tr.ahead
            k = len(rows) - tr.ahead
            tr.ahead -= ready
            for s in self._cross_checked(tr, rows, range(k, k + ready)):
                events.extend(self._cleaned(tr, s))
            while len(tr.checking) - tr.ahead > CROSS_CHECK_BEFORE:
                tr.checking.popleft()
        return events

    def _overdue(self, tr: AircraftTrack, now: float) -> list[Event]:
        """Samples waiting for their cross-check longer than its neighbours reach
        (``crosscheck.NEIGHBOUR_MAX_S``: offline, samples further away say nothing of them; a
        feed that goes on without new positions) go on, checked on what there is."""
        events: list[Event] = []
        if tr.held is not None and now - float(tr.held[S.TIME]) > crosscheck.NEIGHBOUR_MAX_S:
            # the same for the fix held for the spike filter (offline takes the next fix however
            # late; live it is not held for ever: they differ only for a spike followed by 15 s
            # without a position, e.g. OpenSky repeating the last one)
            events.extend(self._release(tr, end=False))
        if tr.ahead and now - float(tr.checking[-tr.ahead][S.TIME]) > crosscheck.NEIGHBOUR_MAX_S:
            events.extend(self._checked(tr, None))
        return events

    @staticmethod
    def _cross_checked(tr: AircraftTrack, rows: list[dict], ks: range) -> list[dict]:
        """Rows ``ks`` of ``rows`` with the values the cross-check gives them (the rule on the
        rows' arrays, :func:`specmon.crosscheck.check_columns`, as offline on the track's)."""
        if len(rows) < 4:
            return [rows[k] for k in ks]
        def column(name: str) -> np.ndarray:
            return np.array([_num(r.get(name)) for r in rows])

        present = [c for c in CROSS_CHECKED if any(c in r for r in (rows[0], rows[ks[0]], rows[-1]))]
        cols = {c: column(c) for c in present}
        airborne = np.array([not _truthy(r.get(S.ONGROUND)) for r in rows])
        changed, _ = crosscheck.check_columns(column(S.TIME), column(S.LAT), column(S.LON), airborne, cols,
                                              np.arange(len(rows)) + 1)
        if not changed:
            return [rows[k] for k in ks]
        out = []
        for k in ks:
            row = rows[k]
            for c in changed:
                v, was = float(cols[c][k]), _num(row.get(c))
                if not (v == was or (math.isnan(v) and math.isnan(was))):
                    row = dict(row) if row is rows[k] else row
                    row[c] = v
                    tr.counters["outlier"] += 1
            out.append(row)
        return out

    def _cleaned(self, tr: AircraftTrack, sample: dict | None) -> list[Event]:
        """The cleaned samples in order.  One without a climb rate (and without body-frame
        velocities) waits for the next cleaned sample: offline its w is the derivative of h,
        a central difference between its neighbours (:func:`specmon.frame.derivative`), one-
        sided at the end of the data (``sample`` None: the end)."""
        events: list[Event] = []
        if sample is not None:
            tr.unrated.append(sample)
        while tr.unrated:
            s = tr.unrated[0]
            if _needs_climb(s):
                if len(tr.unrated) < 2 and sample is not None:
                    break
                after = tr.unrated[1] if len(tr.unrated) > 1 else None
                s = dict(s, **{_NEIGHBOURS: (tr.last_clean, after)})
            tr.last_clean = tr.unrated.popleft()
            events.extend(self._process(tr, s))
        return events

    def _release(self, tr: AircraftTrack, end: bool = True) -> list[Event]:
        """The held sample goes on (the last of a track is never a spike, as offline), and the
        samples waiting for their climb rate with it (the end of the data).  The samples
        waiting for their cross-check go on only at an ``end``: a silence longer than the
        cross-check's neighbours reach (offline, samples across a shorter one are neighbours)."""
        held, tr.held = tr.held, None
        tr.before_held = held if held is not None else tr.before_held
        events = self._checked(tr, held) if held is not None else []
        if tr.ahead and end:
            events += self._checked(tr, None)
        return events + self._cleaned(tr, None)

    def _process(self, tr: AircraftTrack, sample: dict) -> list[Event]:
        events: list[Event] = []
        t = float(sample[S.TIME])
        if tr.first_t is None:
            tr.first_t = t
        tr.previous_t, tr.processed_t = tr.processed_t, t
        if tr.previous_t is not None:  # the periods of the cleaned samples, as offline's max gap
            tr.dts.append(t - tr.previous_t)
        if tr.phase == "tracking":
            if tr.aligned_until is not None:
                if self._aligned_any(sample):
                    tr.aligned_until = t
                elif t - tr.aligned_until > approach.MERGE_GAP_S:
                    tr.aligned_until = None  # it has left the last approach: ready for another
            if tr.aligned_until is None:
                est = self._establish(tr, sample)
                if est is not None:
                    events.append(est)
        if tr.phase == "established":
            events.extend(self._feed(tr, sample))
        elif tr.phase == "decided":
            done = self._after(tr, sample)
            if done is not None:
                events.append(done)
        if tr.phase != "tracking" and len(tr.approach) >= self.config.max_samples:
            events.append(self._complete(tr, "memory bound reached", open_end=True))
        return events

    def _frame(self, sample: dict, rw: Runway, basis: Basis) -> tuple[float, float, float]:
        datum = basis.datum
        alt = _num(sample.get(S.ALT))
        x, y, h = frame.position(sample[S.LAT], sample[S.LON], alt + datum.offset_m, rw)
        if math.isnan(alt) and datum.resolved and _truthy(sample.get(S.ONGROUND)):
            h = ground_altitude(x, rw, datum) + datum.offset_m - rw.elevation_m  # on the runway, as offline
        return float(x), float(y), float(h)

    def _aligned(self, sample: dict, rw: Runway, basis: Basis) -> tuple[bool, float, float, float]:
        """On final to ``rw`` before its threshold (the offline cone, heading and height)."""
        alignment = self._alignments[rw.name]
        if self._clearly_outside(sample, alignment):
            return False, math.nan, math.nan, math.nan
        x, y, h = self._frame(sample, rw, basis)
        rel = alignment.relative(_num(sample.get(S.TRACK)))
        return bool(x > 0.0 and alignment.on_final(x, y, h, rel)), x, y, h

    def _aligned_any(self, sample: dict) -> bool:
        """Aligned with any runway (:meth:`Alignment.aligned`, on the runway too)."""
        trk = _num(sample.get(S.TRACK))
        for rw in self._runways:
            alignment = self._alignments[rw.name]
            rel = alignment.relative(trk)
            if not (alignment.heading_along(rel) or abs(rel) < approach.ON_RUNWAY_HEADING_DEG):
                continue
            x, y, h = self._frame(sample, rw, self.basis)
            if alignment.aligned(x, y, h, rel):
                return True
        return False

    def _establish(self, tr: AircraftTrack, sample: dict) -> Established | None:
        if not self._runways or _truthy(sample.get(S.ONGROUND)):
            return None
        lat, lon = float(sample[S.LAT]), float(sample[S.LON])
        if self._centre is not None and self.config.runway is None:
            # cheap test first: 200 aircraft at 3 messages/s, most far from the airport
            if float(haversine_m(lat, lon, *self._centre)) > approach.MAX_APPROACH_X_M + 5000:
                return None
        basis = self._basis_at(tr.key, sample)
        found = self._gated(sample, exclude=set(), basis=basis)
        if not found:
            return None
        found.sort(key=lambda f: f[0])
        tr.candidates = [self._candidate(rw, basis) for _, rw, _, _ in found]
        tr.lead = tr.candidates[0]
        tr.phase = "established"
        tr.established_t = float(sample[S.TIME])
        tr.last_fed_t = None
        tr.gap_marked = False
        self.counters["established"] += 1
        _, rw, x, h = found[0]
        return Established(tr.key, float(sample[S.TIME]), rw, x, h, basis)

    @staticmethod
    def _clearly_outside(sample: dict, alignment: Alignment) -> bool:
        """A flat-earth first look (1 µs, where pymap3d takes 25): far outside the cone?

        Within 30 km the flat projection is off by well under 1 %; only samples more than 5 %
        + 100 m outside the cone are rejected here, the rest get the exact frame.
        """
        rw = alignment.runway
        lat, lon = float(sample[S.LAT]), float(sample[S.LON])
        north = (lat - rw.lat) * 111_195.0
        east = (lon - rw.lon) * 111_195.0 * math.cos(math.radians(rw.lat))
        hdg = math.radians(rw.heading_deg)
        x = -(east * math.sin(hdg) + north * math.cos(hdg))
        y = -east * math.cos(hdg) + north * math.sin(hdg)
        dist = math.hypot(x, y)
        slack = 0.05 * dist + 100.0
        if x < -slack or x > approach.MAX_APPROACH_X_M + slack:
            return True
        return abs(y) > alignment.cone(x) + slack

    def _gated(self, sample: dict, exclude, basis: Basis) -> list[tuple[float, Runway, float, float]]:
        """(|y|, runway, x, h) of each runway this sample is aligned with and past the gate of."""
        trk = _num(sample.get(S.TRACK))
        found = []
        for rw in self._runways:
            if rw.name in exclude:
                continue
            alignment = self._alignments[rw.name]
            if not alignment.heading_along(alignment.relative(trk)):
                continue  # the cheapest test first
            ok, x, y, h = self._aligned(sample, rw, basis)
            if ok and basis.gate.inside(x, h):
                found.append((abs(y), rw, x, h))
        return found

    def frame_sample(self, sample: dict, rw: Runway, basis: Basis | None = None) -> dict:
        """The runway-frame sample the monitor sees, as :meth:`Trace.in_frame` computes it,
        with u for Φ1 by the airspeed basis (:mod:`specmon.airspeed`)."""
        basis = basis or self.basis
        x, y, h = self._frame(sample, rw, basis)
        if S.BODY_U in sample:  # the paper's u, v, w: body frame, where the attitude is known
            u, v, w = _num(sample[S.BODY_U]), _num(sample.get(S.BODY_V)), _num(sample.get(S.BODY_W))
        else:
            gs, trk = _num(sample.get(S.GROUNDSPEED)), _num(sample.get(S.TRACK))
            climb = _num(sample.get(S.VERTICAL_RATE))
            if math.isnan(climb) and _NEIGHBOURS in sample:  # as Trace.in_frame: the derivative of h
                climb = self._climb(sample, h, rw, basis)
            u, v, w = (float(a) for a in frame.ground_velocity(gs, trk, climb, rw))
            u = float(approach_u(u, _num(sample.get(S.AIRSPEED)), self.config.wind, rw))
        out = {k: val for k, val in sample.items() if (k not in GEODETIC or k == S.TIME) and k != _NEIGHBOURS}
        out.update({S.TIME: float(sample[S.TIME]), S.X: x, S.Y: y, S.H: h, S.U: u, S.V: v, S.W: w})
        if not basis.heights_known:
            out[PSI] = float(basis.gate.psi(x))  # the window ends by distance, as offline
        return out

    def _climb(self, sample: dict, h: float, rw: Runway, basis: Basis) -> float:
        """dh/dt at ``sample`` from its cleaned neighbours, as :func:`specmon.frame.derivative`
        computes it on the offline trace (central inside, one-sided at an end)."""
        before, after = sample[_NEIGHBOURS]
        rows = [r for r in (before, after) if r is not None]
        if not rows:
            return math.nan
        t = [float(r[S.TIME]) for r in rows]
        hs = [self._frame(r, rw, basis)[2] for r in rows]
        at = 1 if before is not None else 0  # the sample's place among its neighbours
        t.insert(at, float(sample[S.TIME]))
        hs.insert(at, h)
        return float(frame.derivative(np.array(t), np.array(hs))[at])

    def _feed(self, tr: AircraftTrack, sample: dict) -> list[Event]:
        events: list[Event] = []
        t = float(sample[S.TIME])
        prev = tr.last_fed_t
        gap = prev is not None and t - prev > tr.max_gap(self.config)
        if gap:
            tr.counters["gaps"] += 1
        tr.gap_marked = False
        tr.last_fed_t = t
        tr.counters["fed"] += 1
        if len(tr.candidates) < len(self._runways) and t - tr.established_t < PARALLEL_GATE_S:
            # a parallel runway's gate may come a few samples later (its threshold is higher)
            basis = tr.lead.basis
            for _, rw, _, _ in self._gated(sample, exclude={c.runway.name for c in tr.candidates}, basis=basis):
                tr.candidates.append(self._candidate(rw, basis))
        trk = _num(sample.get(S.TRACK))
        for c in tr.candidates:
            fs = self.frame_sample(sample, c.runway, c.basis)
            prev_x = c.last_frame[0]
            self._track_y(c, fs)
            if c.done or c.segment_end_t is not None:
                continue
            if gap and (c.pending or c.window.samples):  # offline: only gaps within the window
                c.pending.append([gap_in_data(t - prev, prev_x), False, False])
            c.pending.append([fs, False, False, tr.previous_t])
            x, h = fs[S.X], fs[S.H]
            if c.alignment.aligned(x, fs[S.Y], h, c.alignment.relative(trk)):
                c.last_aligned_t = t
                for e in c.pending:
                    e[1] = True
            elif t - c.last_aligned_t > approach.MERGE_GAP_S:
                c.segment_end_t = c.last_aligned_t  # turned away or lost: the segment is over
            if h < c.min_h:
                c.min_h = h
                for e in c.pending:
                    e[2] = True
            ended = bool(c.basis.gate.at_end(x, h))
            if ended:  # the window's end, aligned or not (as offline)
                for e in c.pending:
                    e[1] = e[2] = True
            changes = self._commit(tr, c, lambda e: e[1] and e[2])
            if c is tr.lead:
                events.extend(changes)
            if ended:
                c.done = True
        events.extend(self._relead(tr, t))
        events.extend(self._confirm_descent(tr, t))
        lead = tr.lead
        h = lead.last_frame[2]
        if lead.done:
            tr.phase = "decided"
            tr.decided_t = t
        elif approach.climbed_away(h, lead.min_h) or h > approach.MAX_APPROACH_H_M:
            # climbing away well above the lowest point: a go-around, the window ends there
            events.append(self._complete(tr, "go-around", open_end=False))
        elif lead.segment_end_t is not None and self._gated(sample, exclude=set(),
                                                            basis=self._basis_at(tr.key, sample)):
            # left the approach without climbing away (so far), and now on another one: the
            # first is judged up to its last aligned sample, as a track that stops there.
            # Until then it may still climb away (offline: anywhere in the rest of the track)
            events.append(self._complete(tr, "left the approach", open_end=True, rearm=False))
            est = self._establish(tr, sample)
            if est is not None:
                events += [est] + self._feed(tr, sample)
        return events

    def _commit(self, tr: AircraftTrack, c: Candidate, ready) -> list[Event]:
        """Feed the leading pending entries that ``ready`` accepts, in order.

        A sample outside the gate before the window's end (the aircraft climbed back out)
        restarts the window after it, as offline: a new monitor, fed from the next sample."""
        events: list[Event] = []
        n = 0
        for e in c.pending:
            if not ready(e):
                break
            n += 1
            item = e[0]
            if isinstance(item, str):
                if c.window.samples:  # a gap before the window's first sample is not in it
                    c.monitor.mark_gap(item)
            elif not c.basis.gate.inside(item[S.X], item[S.H]):
                if c.window.samples:
                    c.monitor, c.window, c.states, c.early = self._new_monitor(c.basis), WindowSpan(), {}, []
                    if c is tr.lead:
                        events.append(WindowRestarted(tr.key, item[S.TIME], c.runway, item[S.X], item[S.H]))
            else:
                if not c.window.samples:
                    self._mark_start(tr, c, item, e[3])
                c.window.add(item[S.TIME])
                changes = self._changes(tr, c, c.monitor.update(item))
                c.early.extend(changes)
                events.extend(self._shown(tr, c))
        del c.pending[:n]
        return events

    def _mark_start(self, tr: AircraftTrack, c: Candidate, fs: dict, t_prev: float | None) -> None:
        """The window's first sample: what came before it is unseen when nothing was observed
        before it (the track starts inside the window) or the gate was passed in a gap longer
        than the maximum gap (offline: ``Window.open_start``, the same reasons)."""
        if t_prev is None:
            c.monitor.mark_unseen_start(unseen_start(fs[S.X], fs[S.H] if c.basis.heights_known else None))
        elif fs[S.TIME] - t_prev > tr.max_gap(self.config):
            c.monitor.mark_unseen_start(gate_in_gap(fs[S.TIME] - t_prev))

    @staticmethod
    def _shown(tr: AircraftTrack, c: Candidate) -> list[Event]:
        """The verdict changes held for ``c`` that may now be shown: its window is long enough
        to be judged (offline: ``window_too_short``) and a descent has been seen."""
        if c.window.samples < approach.MIN_WINDOW_SAMPLES or not tr.descent_seen:
            return []
        shown, c.early = c.early, []
        return shown

    def _confirm_descent(self, tr: AircraftTrack, t: float) -> list[Event]:
        """While verdicts are held: the glide-path rule on the aligned run so far, once per
        ``PROFILE_EVERY_S``; a descent releases them (the rule and the run are offline's:
        :meth:`_profile`; the end of the approach applies it again to the whole run)."""
        if tr.descent_seen or tr.lead is None or t - tr.profile_t < PROFILE_EVERY_S:
            return []
        tr.profile_t = t
        profile = self._profile(tr, tr.all_samples())
        if profile is None or not profile.is_approach:
            return []
        tr.descent_seen = True
        events: list[Event] = [DescentSeen(tr.key, t, tr.lead.runway, profile)]
        events.extend(self._shown(tr, tr.lead))
        for c in tr.candidates:
            if c is not tr.lead:
                self._shown(tr, c)  # dropped: should one lead later, _relead shows its decided states
        return events

    @staticmethod
    def _track_y(c: Candidate, fs: dict) -> None:
        x, y = fs[S.X], fs[S.Y]
        c.last_frame = (x, y, fs[S.H])
        c.last_abs_y = abs(y)
        if -500.0 < x < 5000.0:  # as the offline detector: the fit over the last 5 km
            c.near_abs_y.append(abs(y))

    def _relead(self, tr: AircraftTrack, t: float, force: bool = False) -> list[Event]:
        if len(tr.candidates) < 2:
            return []
        tr.relead_count += 1
        if not force and tr.relead_count % RELEAD_EVERY:
            return []
        best = min(tr.candidates, key=Candidate.score)
        if best is tr.lead or best.score() >= tr.lead.score():
            return []
        tr.lead = best
        x, _, h = best.last_frame
        events: list[Event] = [Established(tr.key, t, best.runway, x, h, best.basis)]
        if not tr.descent_seen or best.window.samples < approach.MIN_WINDOW_SAMPLES:
            return events  # its verdicts are still held
        best.early = []
        for sid, (st, lo, hi) in best.states.items():
            if st != UNKNOWN:  # what is already decided on the runway now judged
                events.append(VerdictChange(tr.key, t, sid, self._name(sid), UNKNOWN, st, x, h, math.nan, lo, hi))
        return events

    def _changes(self, tr: AircraftTrack, c: Candidate, status) -> list[Event]:
        """The verdicts this sample decided (final: the online interval only narrows)."""
        states = verdict_states(status)
        events = []
        for ch in status.changes:
            lo, hi = states.get(ch.id, (None, None, None))[1:]
            events.append(VerdictChange(tr.key, ch.t, ch.id, ch.name, UNKNOWN, ch.status, ch.x, ch.h, ch.margin,
                                        lo, hi))
        c.states = states
        return events

    def _name(self, sid: str) -> str:
        spec = self.config.spec
        if spec.formula is not None and spec.formula.id == sid:
            return spec.formula.name
        for s in spec.specs:
            if s.id == sid:
                return s.name
        return sid

    def _after(self, tr: AircraftTrack, sample: dict) -> Completed | None:
        """After h ≤ h_f: keep the touchdown and roll-out.  With the datum given (MSL, QNH) the
        approach is over once on the ground and slow; when the datum is to come from the
        touchdown, the offline checker looks past the approach's last aligned sample (on-ground
        samples DATUM_ROWS_AFTER rows on, stale altitudes STALE_AFTER_S on), and so does this,
        so that the report of the recording is the one `specmon check` gives."""
        t = float(sample[S.TIME])
        for c in tr.candidates:
            fs = self.frame_sample(sample, c.runway, c.basis)
            self._track_y(c, fs)
            if c.alignment.aligned(fs[S.X], fs[S.Y], fs[S.H], c.alignment.relative(_num(sample.get(S.TRACK)))):
                c.last_aligned_t, c.rows_after = t, 0
            else:
                c.rows_after += 1
        self._relead(tr, t)
        if _truthy(sample.get(S.ONGROUND)):
            tr.ground_count += 1
        slow = _num(sample.get(S.GROUNDSPEED)) < 15.0
        reason = "landed" if (tr.ground_count or slow) else "h ≤ h_f"
        if self.basis.heights_known:
            if tr.ground_count >= 10 or slow or t - tr.decided_t > self.config.after_s:
                return self._complete(tr, reason, open_end=False)
            return None
        lead = tr.lead
        looked = lead.rows_after > approach.DATUM_ROWS_AFTER and t - lead.last_aligned_t > approach.STALE_AFTER_S
        if looked or t - tr.decided_t > max(self.config.after_s, 5 * approach.STALE_AFTER_S):
            return self._complete(tr, reason, open_end=False)
        return None

    # --- time passing -----------------------------------------------------------------------
    def tick(self, now: float) -> list[Event]:
        """Staleness and vanishing at time ``now`` (same clock as the samples)."""
        events: list[Event] = []
        for key in list(self.tracks):
            tr = self.tracks[key]
            silence = now - tr.last_t
            if (tr.held is not None or tr.ahead) and silence > min(tr.max_gap(self.config),
                                                                   self.config.vanish_after_s):
                # a long silence follows it: judge it now
                events.extend(self._release(tr, end=silence > crosscheck.NEIGHBOUR_MAX_S))
            events.extend(self._overdue(tr, now))
            if tr.phase in ("established", "decided"):
                if silence > self.config.vanish_after_s:
                    events.append(self._complete(tr, "vanished", open_end=tr.phase == "established"))
                    self.counters["vanished"] += 1
                    self.tracks.pop(key, None)
                    continue
                if tr.phase == "established":
                    gap = silence > tr.max_gap(self.config)
                    if gap and not tr.gap_marked:
                        # silent past the maximum gap: said on screen at once; whether it is a gap
                        # in the data is for the next sample's own time to say (a stalled radio
                        # may deliver what it buffered), and an end without one is an open end
                        tr.gap_marked = True
                        events.append(Stale(key, now, silence, True))
                        tr.stale = True
                    elif silence > self.config.stale_after_s and not tr.stale:
                        tr.stale = True
                        events.append(Stale(key, now, silence, False))
            elif silence > self.config.vanish_after_s:
                self.tracks.pop(key, None)  # never established: nothing to report
                self.counters["vanished"] += 1
        return events

    def close(self) -> list[Event]:
        """The end of the session (Ctrl-C, end of feed): every open approach is reported."""
        events: list[Event] = []
        for key in list(self.tracks):
            tr = self.tracks[key]
            events.extend(self._release(tr))
            if tr.phase != "tracking":
                events.append(self._complete(tr, "closed", open_end=tr.phase == "established"))
        return events

    def _complete(self, tr: AircraftTrack, reason: str, open_end: bool, rearm: bool = True) -> Completed:
        """The end of an approach: its verdicts, and the track ready for another one (after
        ``rearm``: not before it has left this one)."""
        self._relead(tr, tr.last_t, force=True)  # the runway the whole approach fits best
        verdicts: list[Verdict] = []
        not_judged = ""
        for c in tr.candidates:
            if reason == "go-around":
                c.pending.clear()  # after the lowest point: not in the window
            else:
                # up to the last aligned sample (the offline segment's end); gaps before it count
                self._commit(tr, c, lambda e: e[1])
                c.pending.clear()
            v = c.monitor.finish(open_end and not c.done)
            if c is tr.lead:
                gate = c.basis.gate
                end = gate.end_text if c.done else approach.GO_AROUND_END if reason == "go-around" else OPEN_END
                not_judged = approach.window_too_short(gate.text, end, c.window.samples) or ""
                verdicts = [] if not_judged else v
        samples = tr.all_samples()
        profile = self._profile(tr, samples)
        if profile is not None and profile.kind == PROFILE_UNKNOWN:  # as offline: it may be a level pass
            not_judged, verdicts = f"it may be no approach: {profile.describe()}", []
        elif profile is not None and not profile.is_approach:
            # the offline rule on the run it established on: level or climbing along the axis
            not_judged, verdicts = f"{NOT_AN_APPROACH}: {profile.describe()}", []
        withdrawn = bool(tr.descent_seen and not_judged.startswith(("it may be", NOT_AN_APPROACH)))
        last_aligned = max((c.last_aligned_t for c in tr.candidates), default=tr.last_t)
        done = Completed(tr.key, tr.last_t, reason, tr.label, dict(tr.aircraft), tr.runway, verdicts,
                         samples, dict(tr.counters), tr.lead.window if tr.lead else None, not_judged, withdrawn)
        self.counters["completed"] += 1
        # start over: the aircraft may fly another approach; not before it has left this one
        tr.history = deque()
        tr.approach = []
        tr.phase, tr.candidates, tr.lead = "tracking", [], None
        tr.decided_t, tr.ground_count, tr.stale, tr.gap_marked = None, 0, False, False
        tr.descent_seen, tr.profile_t = False, -math.inf
        tr.aligned_until = last_aligned if rearm else None
        return done

    def _profile(self, tr: AircraftTrack, samples: pd.DataFrame):
        """The vertical profile of the aligned run the lead runway's window lies in, by the
        offline detector's rule (:func:`specmon.approach.run_profile`) on the samples kept."""
        lead = tr.lead
        if lead is None or not len(samples):
            return None
        cols = {k: pd.to_numeric(samples[k], errors="coerce").to_numpy(float) if k in samples
                else np.full(len(samples), np.nan) for k in (S.TIME, S.LAT, S.LON, S.ALT, S.TRACK, S.GROUNDSPEED)}
        # the samples the offline detector sees: repeated stale positions are left out, as clean() does
        keep = ~quality.stale_positions(cols[S.LAT], cols[S.LON], cols[S.GROUNDSPEED])
        samples = samples[keep]
        cols = {k: v[keep] for k, v in cols.items()}
        onground = (samples[S.ONGROUND].map(_truthy).to_numpy(bool) if S.ONGROUND in samples
                    else np.zeros(len(samples), bool))
        alt = cols[S.ALT] + lead.basis.datum.offset_m
        x, y, h = frame.position(cols[S.LAT], cols[S.LON], alt, lead.runway)
        aligned = lead.alignment.aligned(x, y, h, lead.alignment.relative(cols[S.TRACK]))
        t = cols[S.TIME]
        runs = approach.runs_of(aligned & np.isfinite(x), t, x)
        if not runs:
            return None
        start = lead.window.t_start if math.isfinite(lead.window.t_start) else t[-1]
        a, b = next(((a, b) for a, b in runs if t[a] <= start <= t[b]), runs[-1])
        return approach.run_profile(t, x, alt, onground, a, b)

    # --- reading ------------------------------------------------------------------------------
    def in_progress(self) -> list[AircraftTrack]:
        return [tr for tr in self.tracks.values() if tr.phase != "tracking"]


_NEIGHBOURS = "__neighbours"  # a sample's cleaned neighbours, for its climb rate (not a signal)


def _needs_climb(sample: dict) -> bool:
    return S.BODY_U not in sample and math.isnan(_num(sample.get(S.VERTICAL_RATE)))


def _spike(before: dict, sample: dict, after: dict) -> bool:
    """As :func:`specmon.quality.spikes`: the links to both neighbours are impossible steps."""
    return _impossible(before, sample) and _impossible(sample, after)


def _impossible(a: dict, b: dict) -> bool:
    """:func:`specmon.quality.impossible_step` from ``a`` to ``b`` (later: times are in order)."""
    dist = haversine_m(_num(a.get(S.LAT)), _num(a.get(S.LON)), _num(b.get(S.LAT)), _num(b.get(S.LON)))
    dt = float(b[S.TIME]) - float(a[S.TIME])
    return bool(quality.impossible_step(dt, dist, _num(b.get(S.ALT)) - _num(a.get(S.ALT))))


def _num(v) -> float:
    if v is None:
        return math.nan
    try:
        return float(v)
    except (TypeError, ValueError):
        return math.nan


def _isnan(v) -> bool:
    return isinstance(v, float) and math.isnan(v)


def _truthy(v) -> bool:
    if v is None or _isnan(v):
        return False
    return bool(v)


def summarise(states: dict) -> str:
    """``phi? phi1✓ phi2✗ …`` for a status line."""
    mark = {SATISFIED: "✓", VIOLATED: "✗", UNKNOWN: "?"}
    return " ".join(f"{sid}{mark.get(st[0], '?')}" for sid, st in states.items())


def events_of(kind: type, events: Iterable[Event]) -> list:
    return [e for e in events if isinstance(e, kind)]
