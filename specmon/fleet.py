"""Many flights at once: a stream of state vectors cut into flights, the datum that one flight
could not fix lent by its neighbours, and a fleet run that judges them all.

- :class:`FlightCutter` turns batches of state vectors of many aircraft (a dataset reader's
  blocks, in SI units) into one Trace per flight: by aircraft, and by a gap in its samples
  or a long stay on the ground, never by file.  Memory holds the aircraft still flying.
- Datum lending: a pressure-altitude offset is set by the QNH, which is the same for every
  aircraft near an airport within an hour or two.  Flights whose own track fixes the datum
  (on-ground or touchdown samples) lend it to flights at the same or a neighbouring airport
  and time whose track ends before touchdown.
- :func:`run_fleet` judges the flights on an executor (local processes or a Dask cluster),
  in order, lends datums once every neighbour in time has been judged, and hands each
  flight's rows to a sink (the results table of :mod:`specmon.results_table`).
"""

from __future__ import annotations

import math
import pickle
import time
from collections import deque
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field, replace
from functools import cached_property, lru_cache

import numpy as np
import pandas as pd

from . import signals as S
from .approach import usable
from .errors import InputError, NoApproachError
from .result import FlightResult
from .runways import haversine_m
from .trace import Datum, Trace, signal_table

NEIGHBOUR_RADIUS_M = 50_000.0
NEIGHBOUR_WINDOW_S = 3 * 3600.0

FLIGHT_GAP_S = 900.0  # no sample for 15 min: the next one starts another flight
GROUND_STAY_S = 600.0  # 10 min on the ground ends a flight (the landing roll and taxi-in stay with it)
MAX_OPEN_ROWS = 200_000  # an aircraft that never stops (parked, transmitting) is split on the ground


# --- datum lending -----------------------------------------------------------------------------
@dataclass(frozen=True)
class DatumSample:
    """One approach's datum, as a neighbour sees it."""

    label: str
    t_start: float  # the window's start
    lat: float  # the runway threshold
    lon: float
    method: str
    offset_m: float
    uncertainty_m: float

    @cached_property
    def lends(self) -> bool:  # asked of every datum in the store for each flight that wants one
        return self.method == "touchdown" and math.isfinite(self.uncertainty_m) and \
            usable(Datum(self.method, self.offset_m, self.uncertainty_m))


def datum_samples(result: FlightResult) -> list[DatumSample]:
    return [DatumSample(result.label, a.window.t_start, a.runway.lat, a.runway.lon, a.datum.method,
                        a.datum.offset_m, a.datum.uncertainty_m) for a in result.approaches]


def needs_datum(result: FlightResult) -> bool:
    return any(not usable(a.datum) and a.datum.method == "unresolved" for a in result.approaches)


def lend_datum(wanting: DatumSample, neighbours: Iterable[DatumSample]) -> Datum | None:
    """The median offset of the approaches near ``wanting`` in space and time that fix their own
    datum (at least two, of other flights), or None."""
    # the cheap tests first, the distance then for those left, in one call (a fleet's store
    # holds every datum of the last hours: hundreds per flight that wants one)
    t0 = wanting.t_start
    close = [b for b in neighbours
             if abs(b.t_start - t0) <= NEIGHBOUR_WINDOW_S and b.label != wanting.label and b.lends]
    if len(close) < 2:
        return None
    near = haversine_m(wanting.lat, wanting.lon, np.array([b.lat for b in close]),
                       np.array([b.lon for b in close])) <= NEIGHBOUR_RADIUS_M
    chosen = [b for b, n in zip(close, near.tolist()) if n]
    offsets = [b.offset_m for b in chosen]
    uncs = [b.uncertainty_m for b in chosen]
    names = [b.label for b in chosen]
    if len(offsets) < 2:
        return None
    off = float(np.median(offsets))
    spread = 1.4826 * float(np.median(np.abs(np.asarray(offsets) - off)))
    unc = math.sqrt(spread ** 2 + float(np.median(uncs)) ** 2)
    shown = sorted(set(names))
    return Datum("fleet", off, unc, f"median offset of {len(offsets)} flights within 50 km and 3 h whose "
                 f"tracks fix the datum ({', '.join(shown[:5])}{' …' if len(shown) > 5 else ''})")


def datum_hint(result: FlightResult, resolved: list[FlightResult]) -> Datum | None:
    """The datum lent to ``result`` by the flights of ``resolved`` near it, or None."""
    mine = [s for s in datum_samples(result) if s.method == "unresolved"]
    if not mine:
        return None
    others = (s for other in resolved if other is not result for s in datum_samples(other))
    return lend_datum(mine[0], others)


# --- cutting a stream of state vectors into flights ------------------------------------------------
@dataclass
class Batch:
    """State vectors of many aircraft in SI units: a dataset reader's block."""

    columns: dict[str, np.ndarray]  # S.TIME, S.LAT, ... and S.LINE, one value per row
    text: dict[str, np.ndarray]  # icao24, callsign, type: object arrays, one value per row
    file: int  # index into the reader's file list
    watermark: float  # no later batch holds a sample earlier than this (POSIX s)


@dataclass
class _Open:
    """An aircraft's samples since its last flight ended, as chunks (appended per batch)."""

    key: str
    chunks: list[dict[str, np.ndarray]] = field(default_factory=list)
    first_t: float = math.inf
    last_t: float = -math.inf
    rows: int = 0
    files: list[int] = field(default_factory=list)


class FlightCutter:
    """Batches of state vectors in, one Trace per flight out (see the module docstring).

    A flight ends at a gap of ``gap_s`` in its aircraft's samples or after ``ground_s`` on
    the ground; it is handed out once the stream's watermark says no sample of it can still
    come.  Flights on the ground throughout (taxiing, parked) or of one sample are counted,
    not handed out.  ``check`` (e.g. the reader's unit checks) may raise InputError for a
    flight: that flight is handed out as the error, with its id.
    """

    def __init__(self, files: list[str], fmt: str = "opensky", alt_datum: str = "pressure",
                 meta: dict | None = None, gap_s: float = FLIGHT_GAP_S, ground_s: float = GROUND_STAY_S,
                 check: Callable[[Trace, dict], None] | None = None):
        # state vectors are ADS-B: velocity apart from position, cross-checked (specmon.crosscheck)
        self.files, self.fmt, self.alt_datum, self.meta = files, fmt, alt_datum, {"adsb": True, **(meta or {})}
        self.gap_s, self.ground_s, self.check = gap_s, ground_s, check
        self._open: dict[str, _Open] = {}
        self._closed_end: dict[str, float] = {}
        self.watermark = -math.inf
        self.rows = 0
        self.dropped = {"on the ground throughout": 0, "a single sample": 0}

    @property
    def open_since(self) -> float:
        """The first time of the earliest flight not handed out yet (inf when none)."""
        return min((o.first_t for o in self._open.values()), default=math.inf)

    def feed(self, batch: Batch) -> list[Trace | tuple[str, InputError]]:
        """The flights this batch closes."""
        out: list = []
        t = batch.columns[S.TIME]
        self.rows += len(t)
        codes, uniques = _aircraft(batch.text.get("icao24"), len(t))
        order = np.lexsort((t, codes))
        bounds = np.flatnonzero(np.diff(codes[order])) + 1
        for idx in np.split(order, bounds):
            if not len(idx):
                continue
            key = uniques[codes[idx[0]]]
            ti = t[idx]
            ended = self._closed_end.get(key)
            if ended is not None and ti[0] <= ended + self.gap_s and key not in self._open:
                line = int(batch.columns[S.LINE][idx[0]])
                raise InputError(f"rows out of time order: aircraft {key} at {_iso(ti[0])} comes after its flight "
                                 f"ending {_iso(ended)} was read; a dataset is read in time order (sort each CSV "
                                 "file by time, or write Parquet)", self.files[batch.file], f"line {line}")
            o = self._open.get(key)
            if o is not None and ti[0] - o.last_t > self.gap_s:
                out.extend(self._close(o))
                o = None
            if o is None:
                o = self._open[key] = _Open(key)
            chunk = {name: col[idx] for name, col in batch.columns.items()}
            chunk.update({f"text:{name}": col[idx] for name, col in batch.text.items()})
            o.chunks.append(chunk)
            o.first_t = min(o.first_t, float(ti[0]))
            o.last_t = max(o.last_t, float(ti[-1]))
            o.rows += len(idx)
            if batch.file not in o.files:
                o.files.append(batch.file)
            if o.rows > MAX_OPEN_ROWS:
                out.extend(self._split_long(o))
        self.watermark = max(self.watermark, batch.watermark)
        for key in [k for k, o in self._open.items() if o.last_t + self.gap_s < self.watermark]:
            out.extend(self._close(self._open[key]))
        return out

    def finish(self) -> list[Trace | tuple[str, InputError]]:
        out = []
        for key in list(self._open):
            out.extend(self._close(self._open[key]))
        return out

    # --- closing --------------------------------------------------------------------------
    def _close(self, o: _Open) -> list:
        del self._open[o.key]
        self._closed_end[o.key] = max(self._closed_end.get(o.key, -math.inf), o.last_t)
        cols = _concat(o.chunks)
        pieces = flight_pieces(cols[S.TIME], _ground(cols), self.gap_s, self.ground_s)
        return [f for a, b in pieces if (f := self._flight(o, cols, a, b)) is not None]

    def _split_long(self, o: _Open) -> list:
        """Hand out all but the last piece of a long-open aircraft (split where it stayed on the ground)."""
        cols = _concat(o.chunks)
        pieces = flight_pieces(cols[S.TIME], _ground(cols), self.gap_s, self.ground_s)
        if len(pieces) < 2:
            o.chunks = [cols]
            return []
        out = [f for a, b in pieces[:-1] if (f := self._flight(o, cols, a, b)) is not None]
        a, b = pieces[-1]
        o.chunks = [{k: v[a:b] for k, v in cols.items()}]
        o.rows = b - a
        o.first_t = float(cols[S.TIME][a])
        return out

    def _flight(self, o: _Open, cols: dict[str, np.ndarray], a: int, b: int):
        n = b - a
        ground = _ground(cols)[a:b]
        if n < 2:
            self.dropped["a single sample"] += 1
            return None
        if ground.all():
            self.dropped["on the ground throughout"] += 1
            return None
        data = {k: v[a:b] for k, v in cols.items() if not k.startswith("text:")}
        if S.ONGROUND in data:
            g = data[S.ONGROUND]
            data[S.ONGROUND] = g.astype(bool) if not np.isnan(g).any() else \
                pd.array(np.where(np.isnan(g), None, g > 0.5), dtype="boolean")
        aircraft = {"icao24": o.key} if o.key else {}
        for name in ("callsign", "type"):
            value = _first_text(cols.get(f"text:{name}"), a, b)
            if value:
                aircraft[name] = value
        t0 = float(cols[S.TIME][a])
        flight_id = f"{o.key or 'unknown'}-{int(math.floor(t0))}"
        files = [self.files[i] for i in o.files]
        trace = Trace(signal_table(data), source=files[0], format=self.fmt, aircraft=aircraft,
                      alt_datum=self.alt_datum, meta=dict(self.meta, flight_id=flight_id, files=files))
        if self.check is not None:
            try:
                self.check(trace, data)  # on the arrays: the DataFrame's columns cost more to look up
            except InputError as exc:
                return flight_id, trace, exc
        return trace


def _aircraft(icao, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Each row's aircraft as (codes, keys) (``pd.factorize`` of the icao24 stripped and lower
    case, "" where none): the text made a key once per distinct value, not per row (a batch of
    65,536 rows holds a few hundred aircraft; 29 -> 11 ms a batch with the factorising,
    measured).  The keys come in the order of their first row, as factorising every row's key
    would give them."""
    if icao is None:
        return np.zeros(n, dtype=np.intp), np.array([""], dtype=object)
    raw_codes, raw = pd.factorize(np.asarray(icao, dtype=object), use_na_sentinel=False)
    text = pd.Series(np.asarray(raw, dtype=object), dtype=object)
    text = text.where(text.notna(), "").astype(str).str.strip().str.lower().to_numpy(dtype=object)
    key_codes, keys = pd.factorize(text, sort=False)  # " ABC" and "abc" are one aircraft
    return key_codes[raw_codes], np.asarray(keys, dtype=object)


def _concat(chunks: list[dict[str, np.ndarray]]) -> dict[str, np.ndarray]:
    if len(chunks) == 1:
        cols = chunks[0]
    else:
        cols = {k: np.concatenate([c[k] for c in chunks]) for k in chunks[0]}
    t = cols[S.TIME]
    if len(t) > 1 and (np.diff(t) < 0).any():  # blocks of one aircraft arrived out of order
        order = np.argsort(t, kind="stable")
        cols = {k: v[order] for k, v in cols.items()}
    if S.ONGROUND in cols and cols[S.ONGROUND].dtype != float:
        cols[S.ONGROUND] = pd.array(cols[S.ONGROUND], dtype="boolean").to_numpy(dtype=float, na_value=np.nan)
    return cols


def _ground(cols: dict[str, np.ndarray]) -> np.ndarray:
    g = cols.get(S.ONGROUND)
    return np.zeros(len(cols[S.TIME]), bool) if g is None else np.nan_to_num(g, nan=0.0) > 0.5


def flight_pieces(t: np.ndarray, ground: np.ndarray, gap_s: float = FLIGHT_GAP_S,
                  ground_s: float = GROUND_STAY_S) -> list[tuple[int, int]]:
    """[a, b) row ranges of the flights in one aircraft's time-ordered samples (the readsb
    reader cuts a trace file's day with it too)."""
    cuts = set((np.flatnonzero(np.diff(t) > gap_s) + 1).tolist())
    if ground.any():
        edges = np.diff(np.concatenate([[0], ground.astype(np.int8), [0]]))
        for s, e in zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)):
            if t[e - 1] - t[s] > ground_s:  # a long stay: the flight ends ground_s into it
                cuts.add(int(np.searchsorted(t[s:e], t[s] + ground_s, side="right")) + s)
    bounds = [0, *sorted(c for c in cuts if 0 < c < len(t)), len(t)]
    return [(a, b) for a, b in zip(bounds[:-1], bounds[1:]) if b > a]


def _first_text(col, a: int, b: int) -> str | None:
    if col is None:
        return None
    for v in col[a:b]:
        if isinstance(v, str) and v.strip():
            return v.strip()
    return None


def _iso(t: float) -> str:
    return pd.Timestamp(t, unit="s", tz="UTC").strftime("%Y-%m-%dT%H:%M:%SZ")


# --- a fleet run -------------------------------------------------------------------------------
class Sealed:
    """An object that crosses processes pickled once: a deferred flight's prepared track goes
    from a worker to the parent, which only holds it, and back to a worker.  Unpickled and
    pickled again in the parent it cost 0.5 ms a flight (measured, 1000 synthetic flights);
    sealed, the parent moves its bytes.  In one process it is never pickled at all."""

    def __init__(self, obj: object):
        self._obj: object | None = obj
        self._bytes: bytes | None = None

    def __getstate__(self) -> bytes:
        if self._bytes is None:
            self._bytes = pickle.dumps(self._obj, protocol=pickle.HIGHEST_PROTOCOL)
        return self._bytes

    def __setstate__(self, state: bytes) -> None:
        self._obj, self._bytes = None, state

    def open(self) -> object:
        if self._obj is None:
            self._obj = pickle.loads(self._bytes)
        return self._obj


class SentOnce:
    """An object every task of a run takes (the judging options), pickled once in the parent
    and unpickled once per worker process: each task's copy is the same bytes, and
    :func:`_unpickled` hands a worker the object it made of them the first time.  Unpickled
    afresh for every task (16 flights), the options lost what the specifications compile and
    keep for a set of parameter values (the margins' code, the folded bounds): 1.4 ms a task
    compiled again, 0.1-0.25 ms to unpickle (measured, 1000 synthetic flights)."""

    def __init__(self, obj: object):
        self._bytes = pickle.dumps(obj, protocol=pickle.HIGHEST_PROTOCOL)

    def __reduce__(self):
        return _unpickled, (self._bytes,)


@lru_cache(maxsize=4)
def _unpickled(data: bytes) -> object:
    """``pickle.loads(data)``, the same object for the same bytes (a run sends one set of options)."""
    return pickle.loads(data)


@dataclass
class Judged:
    """What a worker sends back for one flight: rows, not traces (they stay where they were cut),
    and, for a flight whose datum is unresolved, its prepared track (:class:`specmon.checker.Prepared`:
    cleaned and cut into approaches), so that judging it again with a lent datum skips that part."""

    flight_id: str
    flight: dict  # the flights table's row
    approaches: list[dict]  # the results table's rows
    datum: list[DatumSample]
    needs_datum: bool
    seconds: dict[str, float] = field(default_factory=dict)
    prepared: Sealed | None = None  # of a specmon.checker.Prepared, only when needs_datum
    deferred: bool = False  # not judged yet: no approach fixes its datum (judged once one is lent, or not)


def judge_flights(items: list, opts, hints: dict[str, Datum] | None = None) -> list[Judged]:
    """Judge a batch of flights (a worker's task: local process or Dask): traces, or the sealed
    prepared tracks of flights that wait for a datum (``hints``: the datum lent to each, by
    flight id, where one was).

    A flight none of whose approaches fixes its datum is not judged the first time: it comes
    back deferred, with its approaches' window starts (what lending looks at), and is judged
    once, with the datum its neighbours lend or without one."""
    from .checker import judge_prepared, prepare, unresolved_approaches
    from .results_table import approach_rows, flight_row

    out = []
    for item in items:
        stages: dict[str, float] = {}
        t0 = time.perf_counter()
        if isinstance(item, tuple):  # (flight id, trace, the reader's error)
            flight_id, trace, error = item
            result = FlightResult(trace.source, trace.label, trace.format, dict(trace.aircraft), error=error.one_line())
            out.append(Judged(flight_id, flight_row(flight_id, trace, result), [], [], False))
            continue
        prepared = item.open() if isinstance(item, Sealed) else None
        trace = prepared.trace if prepared is not None else item
        flight_id = trace.meta.get("flight_id", trace.label)
        no_approach = False
        hint = (hints or {}).get(flight_id)
        judging = replace(opts, datum_hint=hint) if hint is not None else opts
        first = prepared is None
        try:
            if first:
                prepared = prepare(trace, judging, stages=stages)
                waiting = unresolved_approaches(prepared, judging)
                if waiting:
                    stages["monitoring"] = time.perf_counter() - t0 - stages.get("segmentation", 0.0)
                    samples = [DatumSample(trace.label, a.t_start, a.runway.lat, a.runway.lon, a.datum.method,
                                           a.datum.offset_m, a.datum.uncertainty_m) for a in waiting]
                    out.append(Judged(flight_id, {}, [], samples, True, stages, Sealed(prepared), deferred=True))
                    continue
            result = judge_prepared(prepared, judging)
        except InputError as exc:
            no_approach = isinstance(exc, NoApproachError)
            result = FlightResult(trace.source, trace.label, trace.format, dict(trace.aircraft),
                                  error=exc.one_line())
        stages["monitoring"] = time.perf_counter() - t0 - stages.get("segmentation", 0.0)
        wants = result.judged and needs_datum(result)
        out.append(Judged(flight_id, flight_row(flight_id, trace, result, no_approach),
                          approach_rows(result, flight_id, trace), datum_samples(result), wants, stages,
                          Sealed(prepared) if wants and first else None))
    return out


@dataclass
class FleetProgress:
    flights: int = 0
    approaches: int = 0
    violated: int = 0
    unknown: int = 0
    satisfied: int = 0
    errors: int = 0
    no_approach: int = 0
    skipped: int = 0  # done in an earlier run (resumed)
    lent: int = 0  # flights judged again with a neighbour's datum
    seconds: dict[str, float] = field(default_factory=lambda: {"reading": 0.0, "segmentation": 0.0,
                                                                "monitoring": 0.0})


def run_fleet(batches: Iterator[Batch], cutter: FlightCutter, opts, submit: Callable, sink,
              done: set[str] | None = None, lenders: Iterable[DatumSample] = (),
              batch_flights: int = 64, in_flight: int = 8,
              on_progress: Callable[[FleetProgress], None] | None = None) -> FleetProgress:
    """Judge every flight that ``cutter`` cuts from ``batches`` (a dataset reader's), ``batch_flights``
    per task, at most ``in_flight`` tasks at once.

    ``submit(fn, traces, hints)`` runs ``fn(traces, opts, hints)`` and returns a future (``concurrent.futures`` or Dask's); results are taken
    in submission order, so a run's output does not depend on which worker is faster.  A flight
    whose datum cannot be fixed waits until every flight that may start within 3 h of it has
    been judged, then is judged with its neighbours' datum (as ``specmon check DIR`` does): again,
    or, where none of its approaches fixes its datum, for the first time (see :func:`judge_flights`).
    ``sink.write(judged)`` receives each flight's final rows; ``done`` holds flight ids already
    in the sink (a resumed run), which are not judged again.
    """

    done = done or set()
    progress = FleetProgress()
    store: deque[DatumSample] = deque(s for s in lenders if s.lends)
    pending: list[Judged] = []  # waiting for their neighbours' datum (each holds its prepared track)
    lending: list[tuple[Judged, Datum | None]] = []  # their datum found (or a deferred one's not): to be judged
    queue: deque = deque()  # (future, first times, None or the first pass's seconds per flight, flights lent a datum)
    batch: list = []

    def emit(j: Judged) -> None:
        sink.write(j)
        progress.flights += 1
        progress.approaches += len(j.approaches)
        for row in j.approaches:
            status = row.get("status")
            if status == "violated":
                progress.violated += 1
            elif status == "unknown":
                progress.unknown += 1
            elif status == "satisfied":
                progress.satisfied += 1
        if j.flight.get("no_approach"):
            progress.no_approach += 1
        elif j.flight.get("error"):
            progress.errors += 1
        for k, v in j.seconds.items():
            progress.seconds[k] = progress.seconds.get(k, 0.0) + v
        if on_progress is not None:
            on_progress(progress)

    def horizon() -> float:
        """Every flight starting before this has been judged."""
        waiting = (t for _, items, _, _ in queue for t in items)
        return min(cutter.open_since, min(waiting, default=math.inf), min((t for _, t in batch), default=math.inf))

    def settle(final: bool = False) -> None:
        """Lend datums to the waiting flights whose neighbours are all judged."""
        h = horizon()
        keep = []
        for j in pending:
            mine = [s for s in j.datum if s.method == "unresolved"]
            t0 = mine[0].t_start if mine else -math.inf
            if not final and t0 + NEIGHBOUR_WINDOW_S >= h:
                keep.append(j)
                continue
            hint = lend_datum(mine[0], store) if mine else None
            if hint is None and not j.deferred:
                j.prepared = None  # final as it is: its prepared track is not needed again
                emit(j)
            else:  # judged (again) with the neighbours' datum or, deferred, without; on the workers
                lending.append((j, hint))
        pending[:] = keep
        while lending:
            chunk, lending[:] = lending[:batch_flights], lending[batch_flights:]
            while len(queue) >= in_flight:
                collect(block=True)
            items = [math.inf] * len(chunk)  # lend to nobody: no wait for them
            hints = {j.flight_id: hint for j, hint in chunk if hint is not None}
            queue.append((submit(judge_flights, [j.prepared for j, _ in chunk], hints), items,
                          {j.flight_id: j.seconds for j, _ in chunk}, set(hints)))
        # datums older than any flight that may still borrow one are not needed again
        oldest = min([h, *(s.t_start for j in pending for s in j.datum)])
        while store and store[0].t_start < oldest - 2 * NEIGHBOUR_WINDOW_S:
            store.popleft()

    def collect(block: bool) -> None:
        while queue and (block or queue[0][0].done()):
            future, items, first, lent = queue.popleft()
            for j in future.result():
                if first is not None:  # judged again with a lent datum (or a deferred flight judged): final
                    progress.lent += j.flight_id in lent
                    before = first.get(j.flight_id, {})
                    j.seconds = {k: j.seconds.get(k, 0.0) + before.get(k, 0.0) for k in set(j.seconds) | set(before)}
                    emit(j)
                    continue
                store.extend(s for s in j.datum if s.lends)
                if j.needs_datum:
                    pending.append(j)
                else:
                    emit(j)
            if block:
                break

    def flush() -> None:
        nonlocal batch
        if not batch:
            return
        while len(queue) >= in_flight:
            collect(block=True)
        items, batch = batch, []
        queue.append((submit(judge_flights, [tr for tr, _ in items], None), [t for _, t in items], None, set()))

    def cut() -> Iterator[list]:
        """The cutter's flights per batch; the time spent reading and cutting, each counted."""
        t0 = time.perf_counter()
        for b in batches:
            t1 = time.perf_counter()
            flights = cutter.feed(b)
            t2 = time.perf_counter()
            progress.seconds["reading"] += t1 - t0
            progress.seconds["segmentation"] += t2 - t1
            yield flights
            t0 = time.perf_counter()
        yield cutter.finish()

    for flights in cut():
        for f in flights:
            trace = f[1] if isinstance(f, tuple) else f
            flight_id = trace.meta.get("flight_id", trace.label)
            if flight_id in done:
                progress.skipped += 1
                continue
            batch.append((f, float(trace.data[S.TIME].iloc[0])))
            if len(batch) >= batch_flights:
                flush()
        collect(block=False)
        settle()
    flush()
    while queue:
        collect(block=True)
    settle(final=True)
    while queue:
        collect(block=True)
    return progress
