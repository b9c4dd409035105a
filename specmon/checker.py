"""The offline pipeline: a track in, per approach a window, a datum and verdicts out.

    clean -> find approaches -> per approach: datum -> runway frame -> airspeed basis
          -> window (gate .. h ≤ h_f) -> evaluate the specification file -> ApproachResult

No I/O here beyond what callers pass in; the CLI reads files and writes reports.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace

import numpy as np

from . import __version__
from . import signals as S
from .aircraft import AircraftProfile, lookup
from .airspeed import approach_u, wind_components
from .approach import (GO_AROUND_END, Segment, TrackArrays, WindowGate, estimate_datum, find_approaches,
                       ground_altitude, height_unknown, usable, window_too_short)
from .crosscheck import cross_check
from .errors import InputError, NoApproachError
from .glidepath import UNKNOWN as PROFILE_UNKNOWN
from .monitor import Window, evaluate
from .quality import clean, default_max_gap, gaps, ground_only
from .result import ApproachResult, FlightResult, WindowInfo
from .runways import Runway, RunwayDatabase
from .spec import Spec
from .stl import evaluate_stl
from .trace import Datum, Finding, Trace, with_columns
from .units import FT, KT
from .verdict import OPEN_END, VSO_UNKNOWN, gap_in_data, gate_in_gap, unseen_start

DEFAULT_GATE_M = 1000 * FT


@dataclass
class CheckOptions:
    spec: Spec
    vso_mps: float | None = None
    aircraft: AircraftProfile | None = None
    runway: Runway | None = None  # override: judge every approach against this runway
    runway_source: str = ""
    qnh_hpa: float | None = None
    wind: tuple[float, float] | None = None  # (from, deg true; speed, m/s)
    from_x: float | None = None  # the paper's window: x < from_x (m)
    gate_height_m: float = DEFAULT_GATE_M
    max_gap_s: float | None = None
    overrides: dict[str, float] = field(default_factory=dict)  # --set NAME=VALUE
    db: RunwayDatabase | None = None
    datum_hint: Datum | None = None  # e.g. from other flights at the same airport and time


def check_traces(traces: list[Trace], opts: CheckOptions) -> list[FlightResult]:
    """Each aircraft of a file judged on its own: one that cannot be judged (a unit its
    speeds contradict, a ground-only track, no approach) is a result with its reason, the
    others are judged."""
    results = []
    for trace in traces:
        try:
            results.append(check_trace(trace, opts))
        except InputError as exc:
            results.append(FlightResult(trace.source, trace.label, trace.format, dict(trace.aircraft),
                                        error=exc.one_line(), spec_name=opts.spec.name,
                                        tool_version=__version__))
    return results


@dataclass
class Prepared:
    """A track cleaned and cut into its approaches: what a datum lent later by other flights
    does not change, so that a flight judged again with one (a fleet run) skips this part."""

    trace: Trace  # as given
    cleaned: Trace
    segments: list[Segment]
    runway_source: str
    arrays: TrackArrays | None = None  # the cleaned track's columns (None for a trace in the runway frame)


def check_trace(trace: Trace, opts: CheckOptions, stages: dict[str, float] | None = None) -> FlightResult:
    """Judge every approach in one aircraft's track; bad input raises InputError.

    ``stages``, when given, gets the seconds spent cleaning and finding the approaches added
    to its ``"segmentation"`` (a fleet run reports where its time goes)."""
    return judge_prepared(prepare(trace, opts, stages), opts)


def prepare(trace: Trace, opts: CheckOptions, stages: dict[str, float] | None = None) -> Prepared:
    """The track cleaned, cross-checked and cut into approaches (``opts.datum_hint`` plays no
    part here); bad input raises InputError."""
    t0 = time.perf_counter()
    if trace.meta.get("error"):  # the reader found this aircraft's data unusable (and said why)
        raise InputError(str(trace.meta["error"]))
    if len(trace) == 0:
        raise InputError("no samples", trace.source)
    untimed = ~np.isfinite(trace.t)
    if untimed.any():  # the readers refuse these; a trace built another way is held to it too
        i = int(np.flatnonzero(untimed)[0])
        line = int(trace.data[S.LINE].iloc[i]) if S.LINE in trace.data.columns else i + 1
        raise InputError("a sample without a time: every sample needs one", trace.source, f"line {line}")
    if ground_only(trace):
        raise NoApproachError(f"ground-only track: all {len(trace)} samples are on the ground (taxiing or "
                              "parked), so there is no approach to judge", trace.source)
    cleaned = clean(trace)
    if trace.meta.get("adsb"):  # velocity reported apart from the position: each can contradict the other
        cleaned = cross_check(cleaned)
    arrays = None
    if trace.in_runway_frame and trace.runway is not None and opts.runway is None:
        segments = [Segment(trace.runway, 0, len(cleaned) - 1, cleaned.meta.get("outcome", "landed"), 0.0, 0)]
        runway_source = f"trace file ({trace.runway.source})"
    else:
        try:
            if len(cleaned) >= 2:
                arrays = TrackArrays.of(cleaned)
            segments = find_approaches(cleaned, opts.db, opts.runway, arrays)
        except NoApproachError as exc:  # never silently: a track column the positions contradict is said
            doubts = [f.message for f in cleaned.quality if f.kind == "disagreement"]
            if not doubts:
                raise
            raise NoApproachError(f"{exc.problem}; the data may hide one: {doubts[0]}"
                                  + (f" (and {len(doubts) - 1} more such stretches)" if len(doubts) > 1 else ""),
                                  exc.source, exc.where) from None
        runway_source = opts.runway_source or ("detected from the track" if opts.runway is None else "given")
    if stages is not None:
        stages["segmentation"] = stages.get("segmentation", 0.0) + time.perf_counter() - t0
    return Prepared(trace, cleaned, segments, runway_source, arrays)


def judge_prepared(prepared: Prepared, opts: CheckOptions) -> FlightResult:
    """Every approach of a prepared track judged (datum, frame, window, specifications)."""
    trace, cleaned, segments = prepared.trace, prepared.cleaned, prepared.segments
    result = FlightResult(trace.source, trace.label, trace.format, dict(trace.aircraft),
                          spec_name=opts.spec.name, tool_version=__version__)
    result.quality = list(cleaned.quality)
    skipped = []
    for k, seg in enumerate(segments):
        # an approach's aftermath (up to 60 samples past it) never reaches into the next one:
        # no two approaches are judged on the same samples
        last = segments[k + 1].start - 1 if k + 1 < len(segments) else len(cleaned) - 1
        try:
            result.approaches.append(_judge_approach(cleaned, seg, len(result.approaches) + 1,
                                                     prepared.runway_source, opts, last, prepared.arrays))
        except InputError as exc:  # one approach that cannot be judged does not hide the others
            if str(exc.source or "").startswith(opts.spec.path):
                raise  # the specification file's problem (with these data), not this approach's
            skipped.append((seg, exc))
            result.quality.append(Finding("approach", f"approach to {seg.runway.name} not judged: {exc.problem}",
                                          float(cleaned.t[seg.start]), float(cleaned.t[seg.stop]), "warning"))
    if not result.approaches:
        seg, exc = skipped[0]
        raise InputError(f"approach to {seg.runway.name} not judged: {exc.problem}", exc.source)
    return result


@dataclass(frozen=True)
class Unresolved:
    """An approach whose track does not fix its datum, as a neighbour lending it one sees it
    before it is judged: its datum and the start of its window (heights unknown)."""

    runway: Runway
    datum: Datum
    t_start: float


def unresolved_approaches(prepared: Prepared, opts: CheckOptions) -> list[Unresolved] | None:
    """When no approach of a prepared track fixes its datum (and none is lent): the approaches
    :func:`judge_prepared` would judge, each with its datum and its window's start, found
    without judging them; else None (nor when none would be judged).

    A fleet run lends such a flight a datum from its neighbours and then judges it once; the
    window's start is what the lending looks at.  With heights unknown the window lies where
    the distance alone puts it (:func:`_locate_window`), so these starts are those of the
    approaches judged (a test holds them equal)."""
    cleaned, arrays = prepared.cleaned, prepared.arrays
    if arrays is None or opts.datum_hint is not None or cleaned.in_runway_frame:
        return None
    values = opts.spec.values(opts.overrides)
    gate = WindowGate.of(values, opts.gate_height_m, opts.from_x, "--from-x", heights_known=False)
    segments, t = prepared.segments, arrays.t  # cleaned.t, held
    found = []
    for k, seg in enumerate(segments):
        if seg.profile is not None and seg.profile.kind == PROFILE_UNKNOWN:
            continue  # not judged (see _judge_approach)
        try:
            datum = estimate_datum(cleaned, seg, opts.qnh_hpa, arrays)
        except InputError:
            return None  # judged as it is, that approach's problem said there
        if datum.resolved:
            return None
        last = segments[k + 1].start - 1 if k + 1 < len(segments) else len(cleaned) - 1
        stop = min(last, seg.stop + 60)
        x, _ = arrays.positions.rows(seg.start, stop + 1).xy(seg.runway)
        try:
            g = _locate_window(x, np.zeros(len(x)), min(seg.stop - seg.start + 1, len(x)), gate, seg,
                               cleaned.source)[0]
        except InputError:
            continue  # not judged
        found.append(Unresolved(seg.runway, datum, float(t[seg.start + g])))
    return found or None


def _vso(trace: Trace, opts: CheckOptions) -> tuple[float | None, str]:
    if opts.vso_mps is not None:
        return opts.vso_mps, "V_so from --vso"
    if "V_so" in opts.overrides:  # given on the command line: wins over a profile, as --vso does
        return opts.overrides["V_so"], "V_so from --set"
    if opts.aircraft is not None:
        return opts.aircraft.vso_mps, f"V_so of {opts.aircraft.type}: {opts.aircraft.source}"
    prof = lookup(str(trace.aircraft.get("type") or "")) if trace.aircraft.get("type") else None
    if prof is not None:
        return prof.vso_mps, f"V_so of {prof.type} (type from the data): {prof.source}"
    return None, ""


def _judge_approach(cleaned: Trace, seg: Segment, index: int, runway_source: str, opts: CheckOptions,
                    last: int, arrays: TrackArrays | None = None) -> ApproachResult:
    """One approach judged; ``arrays``: the cleaned track's (:class:`TrackArrays`), when held."""
    rw = seg.runway
    if seg.profile is not None and seg.profile.kind == PROFILE_UNKNOWN:
        # aligned, but whether it descends to the runway cannot be told: it may be a level pass
        raise InputError(f"it may be no approach: {seg.profile.describe()}", cleaned.source)
    notes: list[str] = []
    framed_to_the_end = True
    if cleaned.in_runway_frame and cleaned.runway is not None and opts.runway is None:
        datum = cleaned.datum or Datum("msl", 0.0, 0.0, "trace file in the runway frame")
        framed = _airspeed_basis(cleaned, rw, opts, notes)
        signals = None
    else:
        datum = estimate_datum(cleaned, seg, opts.qnh_hpa, arrays)
        if not usable(datum) and opts.datum_hint is not None:
            datum = opts.datum_hint
        stop = min(last, seg.stop + 60)
        framed_to_the_end = stop == len(cleaned) - 1
        part = cleaned.rows(seg.start, stop + 1)
        positions = arrays.positions.rows(seg.start, stop + 1) if arrays is not None else None
        held = (arrays.alt[seg.start:stop + 1], arrays.onground[seg.start:stop + 1]) if arrays is not None else None
        part = _ground_altitudes(part, rw, datum, positions, held)
        framed, signals = _in_frame(part, rw, datum if datum.resolved else Datum("unresolved", 0.0, math.inf),
                                    positions, opts, notes, pressure_unresolved=cleaned.alt_datum == "pressure"
                                    and not usable(datum),
                                    t=arrays.t[seg.start:stop + 1] if arrays is not None else None)

    values = opts.spec.values(opts.overrides)
    unavailable: dict[str, str] = {}
    vso, vso_note = _vso(cleaned, opts)
    if vso is not None:
        values["V_so"] = vso
        notes.append(vso_note)
    elif "V_so" in opts.spec.parameters:
        unavailable["V_so"] = VSO_UNKNOWN
    if not usable(datum):
        unavailable[S.H] = height_unknown(datum)

    window, info, approach_trace = _window(framed, seg, values, opts, heights_known=usable(datum),
                                           last_of_track=framed_to_the_end,
                                           t_before=_last_observed_before(cleaned, seg.start, arrays),
                                           signals=signals)
    if not datum.resolved:  # raw pressure altitudes are no heights above the threshold: not reported as such
        info = replace(info, h_start=math.nan, h_end=math.nan)
    verdicts = evaluate(window, opts.spec, values, unavailable)
    if opts.spec.stl:
        stl_gaps = gaps(approach_trace.t, opts.max_gap_s or default_max_gap(approach_trace.t))
    for stl in opts.spec.stl:  # STL criteria gate themselves (e.g. "below 1000 ft"): the whole approach
        verdicts.append(evaluate_stl(stl, approach_trace, values, opts.spec.path, unavailable, stl_gaps,
                                     window.h_uncertainty))
    return ApproachResult(index, rw, runway_source, seg.outcome, info, datum, verdicts, window.trace,
                          approach_trace, values, notes, list(window.trace.quality[len(cleaned.quality):]))


def _in_frame(part: Trace, rw: Runway, datum: Datum, positions, opts: CheckOptions, notes: list[str],
              pressure_unresolved: bool, t: np.ndarray | None = None
              ) -> tuple[Trace, tuple[np.ndarray, np.ndarray, np.ndarray, dict[str, np.ndarray]]]:
    """``part.in_frame(rw, datum)`` with u on :func:`_airspeed_basis`'s rule, the frame built
    once; and the window's arrays (t, x, h, and the framed signals by name). ``t``: ``part.t``
    where the caller holds it (the first look at a fresh DataFrame's column costs tens of µs)."""
    columns, basis = part.frame_signals(rw, datum, positions)
    if pressure_unresolved:
        notes.append("altitude datum unresolved: the window's heights are raw pressure altitudes (approximate)")
    airspeed_basis = part.airspeed_basis
    if basis == "body":
        notes.append("u, v, w are body-frame velocities from the attitude (the paper's definition)")
    else:
        columns[S.U], airspeed_basis = _airspeed(part.data, np.asarray(columns[S.U], dtype=float), rw, opts, notes)
    framed = replace(part, data=with_columns(part.data, columns), runway=rw, datum=datum or part.datum,
                     velocity_basis=basis, airspeed_basis=airspeed_basis)
    return framed, (part.t if t is None else t, columns[S.X], columns[S.H], columns)


def _ground_altitudes(part: Trace, rw: Runway, datum: Datum, positions=None,
                      held: tuple[np.ndarray, np.ndarray] | None = None) -> Trace:
    """On-ground samples without an altitude (Flightradar24 writes 0 there) sit on the runway
    (:func:`specmon.approach.ground_altitude`); ``held``: part's altitudes and on-ground flags
    (:class:`TrackArrays`'), to tell the usual case (no such sample) without the frame."""
    if not datum.resolved or (held is not None and not (np.isnan(held[0]) & held[1]).any()):
        return part
    d = part.data
    if S.ONGROUND not in d.columns:
        return part
    column = d[S.ALT]
    plain = column.dtype == np.float64  # numpy's tests then (µs), not pandas' (a setitem costs a ms)
    alt = column.to_numpy() if plain else None
    hole = (np.isnan(alt) if plain else column.isna().to_numpy()) & (d[S.ONGROUND].to_numpy(dtype=float) > 0.5)
    if not hole.any():
        return part
    from .frame import position

    x = positions.xy(rw)[0] if positions is not None else position(d[S.LAT], d[S.LON], np.zeros(len(d)), rw)[0]
    d = d.copy()
    if plain:
        alt = alt.copy()
        alt[hole] = ground_altitude(x[hole], rw, datum)
        d[S.ALT] = alt
    else:
        d.loc[hole, S.ALT] = ground_altitude(x[hole], rw, datum)
    return part.with_(data=d)


def _airspeed_basis(framed: Trace, rw: Runway, opts: CheckOptions, notes: list[str]) -> Trace:
    """u for Φ1 by :mod:`specmon.airspeed`'s rule (as the live session applies it to each
    sample), with the report's notes on what u stands for."""
    if framed.velocity_basis == "body":
        notes.append("u, v, w are body-frame velocities from the attitude (the paper's definition)")
        return framed
    d = framed.data.copy()
    d[S.U], basis = _airspeed(d, d[S.U].to_numpy(dtype=float), rw, opts, notes)
    return framed.with_(data=d, airspeed_basis=basis)


def _airspeed(d, u: np.ndarray, rw: Runway, opts: CheckOptions, notes: list[str]) -> tuple[np.ndarray, str]:
    """u on the rule of :func:`_airspeed_basis` from the frame's ``u``, and what it stands for."""
    basis = "ground speed"
    if opts.wind is not None:
        wdir, wspd = opts.wind
        headwind, crosswind = wind_components(opts.wind, rw)
        basis = "ground speed + wind"
        notes.append(f"Φ1 judged on airspeed: ground speed plus the {headwind:+.1f} m/s headwind component of "
                     f"the wind {wdir:03.0f}°/{wspd / KT:.0f} kt (crosswind {crosswind:+.1f} m/s)")
    airspeed = d[S.AIRSPEED].to_numpy(dtype=float) if S.AIRSPEED in d.columns else np.full(len(d), np.nan)
    measured = np.isfinite(airspeed)
    u = approach_u(u, airspeed, opts.wind, rw)
    if measured.any():
        notes.append("Φ1 judged on the logged airspeed" if measured.all() else
                     f"Φ1 judged on the logged airspeed where a sample has one ({int(measured.sum())} of "
                     f"{len(d)}), elsewhere on {basis}")
        basis = "airspeed"
    elif opts.wind is None:
        notes.append("Φ1 judged on ground speed (no --wind given): u is the along-approach ground speed")
    return u, basis


def _short_of_the_gate(x: np.ndarray, h: np.ndarray, heights_known: bool) -> str:
    """Where a track that never reaches the gate stops: its lowest height when heights are
    known, else (the gate is a distance then) how close it comes to the threshold."""
    if heights_known and np.isfinite(h).any():
        return f"it stays above {np.nanmin(h):.0f} m above the threshold"
    if np.isfinite(x).any():
        return f"it comes no closer than x = {np.nanmin(x):.0f} m"
    return "it has no position on the approach"


def window_gate(framed: Trace, values: dict, opts: CheckOptions, heights_known: bool = True) -> WindowGate:
    """The window's gate and end for these options (the live session builds the same one)."""
    from_x, source = opts.from_x, "--from-x"
    if from_x is None and heights_known and framed.meta.get("window_from_x") is not None:
        from_x, source = float(framed.meta["window_from_x"]), "from the trace file"
    return WindowGate.of(values, opts.gate_height_m, from_x, source, heights_known)


def _gaps(t: np.ndarray, x: np.ndarray, known: np.ndarray, max_gap: float) -> tuple[np.ndarray, list[str]]:
    """Per window sample, whether a gap longer than ``max_gap`` follows it, and the reasons:
    the interval between observed samples, so that samples with missing values are a gap as
    much as deleted ones are."""
    rows = np.flatnonzero(known)
    gap_after = np.zeros(len(t), bool)
    reasons = []
    for j in np.flatnonzero(gaps(t[rows], max_gap)):
        a, b = rows[j], rows[j + 1]
        gap_after[a] = True
        reasons.append(gap_in_data(t[b] - t[a], x[a], b - a - 1))
    return gap_after, reasons


def _last_observed_before(trace: Trace, row: int, arrays: TrackArrays | None = None) -> float | None:
    """The time of the last sample before ``row`` with a position and an altitude, or None
    (``arrays``: the trace's, when held)."""
    if row <= 0:
        return None
    if arrays is not None and not trace.in_runway_frame:
        seen = np.flatnonzero(~(np.isnan(arrays.lat[:row]) | np.isnan(arrays.lon[:row]) | np.isnan(arrays.alt[:row])))
        return float(arrays.t[seen[-1]]) if len(seen) else None
    d = trace.data
    cols = [c for c in ((S.X, S.H) if trace.in_runway_frame else (S.LAT, S.LON, S.ALT)) if c in d.columns]
    if not cols:
        return None
    seen = np.flatnonzero(d[cols].iloc[:row].notna().all(axis=1).to_numpy())
    return float(trace.t[seen[-1]]) if len(seen) else None


def _locate_window(x: np.ndarray, h: np.ndarray, n_seg: int, gate: WindowGate, seg: Segment,
                   source) -> tuple[int, int, str, np.ndarray, np.ndarray, np.ndarray, np.ndarray | None]:
    """Where the window lies on an approach's samples (x, h in the runway frame; its first
    ``n_seg`` rows the approach, the rest its aftermath): (first row, last row, the end's text,
    the rows past the first where the end is reached, h as the window reads it, which samples
    are observed, ψ over the window when heights are unknown, else None).  With heights unknown
    only x decides it (the gate and the end are distances).  Raises InputError when the track
    never passes the gate or the window is too short."""
    inside = gate.inside(x, h)
    psi_all = None
    if not gate.heights_known:
        # heights unknown: the window ends by distance (ψ from the gate), and h is not looked at
        psi_all = gate.psi(x)
        h = np.where(gate.at_end(x, h), -np.inf, np.inf)
    # a sample without a position or a height is no sample: it neither enters nor leaves the
    # gate, it is a gap (below); only observed samples move the window's start
    known = np.isfinite(x) & ~np.isnan(h)
    outside = known & ~inside
    gate_rows = np.flatnonzero(inside[:n_seg])
    if not len(gate_rows):
        raise InputError(f"approach to {seg.runway.name}: the track never passes the gate ({gate.text}); "
                         f"{_short_of_the_gate(x[:n_seg], h[:n_seg], gate.heights_known)}", source)
    g = int(gate_rows[0])
    reached = np.flatnonzero(gate.at_end(x[g:], h[g:]))
    if len(reached):
        end = g + int(reached[0])
        end_text = gate.end_text
    elif seg.outcome == "go-around":
        end = g + int(np.nanargmin(h[g:n_seg]))
        end_text = GO_AROUND_END
    else:
        end = n_seg - 1
        end_text = OPEN_END
    # the window starts where the aircraft last entered the gate before the end: an aircraft
    # that climbs back out (a model's aerobatics, a circuit) restarts its final approach
    if g < end and outside[g:end].any():
        g += int(np.flatnonzero(outside[g:end])[-1]) + 1
        g += int(np.argmax(known[g:end + 1]))  # the first observed sample after it
    too_short = window_too_short(gate.text, end_text, max(end + 1 - g, 0))
    if too_short:
        raise InputError(too_short, source)
    return g, end, end_text, reached, h, known, psi_all[g:end + 1] if psi_all is not None else None


def _window(framed: Trace, seg: Segment, values: dict, opts: CheckOptions,
            heights_known: bool = True, last_of_track: bool = False,
            t_before: float | None = None, signals: tuple | None = None) -> tuple[Window, WindowInfo, Trace]:
    """The window judged; ``last_of_track``: ``framed`` ends where the track does; ``t_before``:
    the time of the last observed sample before ``framed`` begins (None: none was); ``signals``:
    framed's t, x, h and framed signals by name (:func:`_in_frame`'s), when held."""
    d = framed.data
    t_all, x, h, held = signals if signals is not None else (framed.t, d[S.X].to_numpy(float),
                                                             d[S.H].to_numpy(float), None)
    x_all, h_all = x, h
    n_seg = min(seg.stop - seg.start + 1, len(d))  # rows of the approach; the rest is its aftermath
    gate = window_gate(framed, values, opts, heights_known)
    gate_text = gate.text
    g, end, end_text, reached, h, known, psi = _locate_window(x, h, n_seg, gate, seg, framed.source)
    open_end = end_text == OPEN_END
    win = framed.rows(g, end + 1)
    wt = t_all[g:end + 1]
    max_gap = opts.max_gap_s or default_max_gap(t_all)
    gap_after, reasons = _gaps(wt, x_all[g:end + 1], known[g:end + 1], max_gap)
    quality = list(framed.quality)
    for r in reasons:
        quality.append(Finding("gap", r, float(wt[0]), None, "warning"))
    h_unc = framed.datum.uncertainty_m if (heights_known and framed.datum is not None) else 0.0
    # the window's edges the data do not show: its start, when nothing was observed before its
    # first sample (the track starts inside it) or the gate was passed in a gap (what came
    # before is unseen); and an end at the data's last sample within the datum's uncertainty
    # of h_f, with no touchdown after (h ≤ h_f itself is then not certain)
    seen_before = np.flatnonzero(known[:g])
    t_prev = float(t_all[seen_before[-1]]) if len(seen_before) else t_before
    open_start = t_prev is None or wt[0] - t_prev > max_gap
    if open_start:
        edge = (unseen_start(float(x[g]), float(h[g]) if heights_known else None) if t_prev is None
                else gate_in_gap(wt[0] - t_prev))
        reasons.insert(0, edge)  # before the gaps, in time order (as the live session says them)
        quality.append(Finding("start", edge, float(wt[0]), None, "warning"))
    end_uncertain = (heights_known and len(reached) > 0 and h_unc > 0 and last_of_track
                     and end == len(d) - 1 and not h[end] + h_unc <= gate.h_f)
    if end_uncertain:
        edge = (f"the data end at h = {h[end]:.1f} m ± {h_unc:.1f} m (the datum's uncertainty), with no "
                f"touchdown after: h ≤ h_f is not certain")
        reasons.append(edge)
        end_text = f"{end_text}, not certain within the datum's uncertainty (the data end there)"
    win = win.with_(quality=quality)
    wx, wh = x_all[g:end + 1], h_all[g:end + 1]
    info = WindowInfo(gate_text, end_text, float(wt[0]), float(wt[-1]), float(wx[0]), float(wx[-1]),
                      float(wh[0]), float(wh[-1]), len(win))
    approach_trace = framed.rows(0, end + 1)
    held = {k: v[g:end + 1] for k, v in held.items() if isinstance(v, np.ndarray) and v.dtype == np.float64} \
        if held is not None else None  # body-frame velocities stay pandas arrays: read from the frame
    return (Window(win, gap_after, open_end, reasons, psi, h_unc, open_start, end_uncertain, held), info,
            approach_trace)
