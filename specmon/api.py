"""specmon from Python (notebooks): judge flights and datasets, and the statistics of their approaches.

    import specmon
    results = specmon.check("flights/", aircraft="A320")        # a file, a directory, a glob, a dataset
    results = specmon.check(flight.data)                           # a DataFrame with traffic's column names
    results.to_pandas()                                            # one row per approach
    specmon.stats(results)                                         # rates with intervals, plots

This is the top floor (like the command line, which runs the same functions): it wires the
readers of :mod:`specmon.adapters` to the checker, the fleet run and the statistics.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterable
from concurrent.futures import Future, ProcessPoolExecutor
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import pandas as pd

from . import __version__
from .checker import CheckOptions
from .errors import InputError
from .fleet import FlightCutter, FleetProgress, SentOnce, datum_hint, needs_datum, run_fleet
from .result import FlightResult
from .results_table import MemorySink, ResultsTable, RunInfo, approach_rows, flight_row, read_results
from .spec import Spec, load_spec

#: a single state-vector file larger than this is streamed as a dataset (bounded memory)
STREAM_BYTES = 64 << 20


def spec_ids(spec: Spec) -> list[str]:
    """The verdict ids of a specification file, in the order the verdicts come."""
    return ([spec.formula.id] if spec.formula is not None else []) + [s.id for s in spec.specs] + \
        [s.id for s in spec.stl]


def options(runway: str | None = None, aircraft: str | None = None, spec: str | Spec = "paper", *,
            vso: str | float | None = None, qnh: float | None = None, wind: str | None = None,
            from_x: float | None = None, gate_height: str | None = None, max_gap: float | None = None,
            set: dict[str, float] | None = None) -> CheckOptions:
    """CheckOptions from the same values the command line takes (``vso="48kt"``, ``wind="250/12"``)."""
    import argparse

    from .cli.common import options_from_args

    if isinstance(spec, Spec):
        spec_arg = spec.path or spec.name
    else:
        spec_arg = spec
    args = argparse.Namespace(spec=spec_arg, set=[f"{k}={v}" for k, v in (set or {}).items()],
                              vso=None if vso is None else (f"{vso}m/s" if isinstance(vso, (int, float)) else vso),
                              aircraft=aircraft, gate_height=gate_height, from_x=from_x, runway=runway,
                              runway_threshold=None, runway_file=None, qnh=qnh, wind=wind, max_gap=max_gap)
    return options_from_args(args)


# --- results --------------------------------------------------------------------------------
@dataclass
class Results:
    """What :func:`check` returns: one row per approach (``to_pandas()``), the flights cut from
    the input (``flights_table``), and for inputs held in memory the full results with their
    traces (``flights``, what the HTML report plots)."""

    approaches: pd.DataFrame
    flights_table: pd.DataFrame
    spec: Spec | None = None
    flights: list[FlightResult] | None = None
    findings: list[str] = field(default_factory=list)
    progress: FleetProgress | None = None
    path: str | None = None  # the results directory, when written

    def to_pandas(self) -> pd.DataFrame:
        return self.approaches.copy()

    def __len__(self) -> int:
        return len(self.approaches)

    def __iter__(self):
        return iter(self.flights if self.flights is not None else self.approaches.to_dict("records"))

    @property
    def violated(self) -> bool:
        return bool((self.approaches["status"] == "violated").any()) if len(self.approaches) else False

    def stats(self):
        return stats(self)

    def __repr__(self) -> str:
        counts = self.approaches["status"].value_counts().to_dict() if len(self.approaches) else {}
        return (f"<specmon.Results: {len(self.flights_table)} flights, {len(self.approaches)} approaches "
                f"({', '.join(f'{v} {k}' for k, v in counts.items()) or 'none judged'})>")

    def _repr_html_(self) -> str:
        if self.flights is not None and 0 < len(self.flights) <= 5:
            from .report.html import render_html

            return _body(render_html(self.flights, self.spec, title="specmon check"))
        return stats(self)._repr_html_()


def _body(page: str) -> str:
    """A page's style and body, for a notebook cell (no second <html> inside the notebook's)."""
    head_start, head_end = page.find("<style>"), page.find("</style>")
    body_start, body_end = page.find("<body>"), page.rfind("</body>")
    style = page[head_start:head_end + 8] if head_start >= 0 else ""
    return f"<div class=\"specmon\">{style}{page[body_start + 6:body_end]}</div>"


# --- check ------------------------------------------------------------------------------------
def check(source: Any, runway: str | None = None, aircraft: str | None = None, spec: str | Spec = "paper", *,
          results: str | Path | None = None, scheduler: str | None = None, jobs: int | None = None,
          opts: CheckOptions | None = None, **judging) -> Results:
    """Judge the approaches in ``source``.

    ``source``: a path (a flight file, a directory, a glob, a partitioned Parquet dataset), a
    pandas DataFrame of state vectors with ``traffic``'s column names (``timestamp``, ``icao24``,
    ``latitude``, ``longitude``, ``altitude`` …; ``flight.data``), a ``traffic`` Flight or
    Traffic, or an iterable of any of these.  ``runway`` (``"LFPG/26R"``), ``aircraft``
    (``"A320"``) and ``spec`` (``"paper"``, ``"fsf"`` or a file) as on the command line; other
    judging options as keywords (``vso``, ``qnh``, ``wind``, ``from_x``, ``gate_height``,
    ``max_gap``, ``set``).  ``results``: a directory to write the results table to (resumable);
    ``scheduler``: a Dask scheduler address; ``jobs``: local processes.
    """
    opts = opts or options(runway, aircraft, spec, **judging)
    items = _items(source)
    paths = [str(i) for i in items if isinstance(i, (str, Path))]
    frames = [i for i in items if not isinstance(i, (str, Path))]
    if paths and frames:
        raise InputError("give paths or DataFrames, not both at once")
    if frames:
        return _check_frames(frames, opts)
    if results is not None or scheduler is not None or _streamed(paths):
        return check_dataset(paths, opts, results=results, scheduler=scheduler, jobs=jobs)
    return _check_files(paths, opts, jobs)


def _items(source) -> list:
    if isinstance(source, (str, Path, pd.DataFrame)) or hasattr(source, "data") and isinstance(
            getattr(source, "data"), pd.DataFrame):
        return [source]
    if isinstance(source, Iterable):
        out = []
        for s in source:
            out.extend(_items(s))
        return out
    raise InputError(f"cannot judge a {type(source).__name__}: give a path, a DataFrame of state vectors "
                     "(traffic's column names) or a traffic Flight/Traffic")


def _streamed(paths: list[str]) -> bool:
    from .adapters._common import content_end
    from .adapters.dataset import is_dataset

    if is_dataset(paths):
        return True
    if len(paths) != 1 or not Path(paths[0]).is_file():
        return False
    with open(paths[0], "rb") as fh:  # the size of the data, not of the padding after it
        big = content_end(fh)[0] > STREAM_BYTES
    return big and _is_state_vectors(paths[0])


def _is_state_vectors(path: str) -> bool:
    from .adapters import detect_format

    try:
        return detect_format(path) == "opensky"
    except InputError:
        return False


def _check_files(paths: list[str], opts: CheckOptions, jobs: int | None) -> Results:
    from .cli.check import expand, judge_many, lend_datums

    files = expand(paths)
    flights = judge_many(files, opts, None, None, None, jobs or 0, lambda n: None)
    if len(files) > 1:
        flights = lend_datums(flights, files, opts, None, None, None)
    return _from_flights(flights, opts)


def _from_flights(flights: list[FlightResult], opts: CheckOptions) -> Results:
    sink = MemorySink(spec_ids(opts.spec))
    for k, r in enumerate(flights):
        flight_id = f"{r.label}-{k}"
        flight = {"flight_id": flight_id, "file": r.source, "icao24": r.aircraft.get("icao24"),
                  "callsign": r.aircraft.get("callsign"), "operator": None,
                  "aircraft_type": r.aircraft.get("type"), "t_first": math.nan, "t_last": math.nan,
                  "samples": 0, "approaches": len(r.approaches), "not_judged": 0 if r.judged else 1,
                  "no_approach": bool(r.error and "approaches no runway" in r.error),
                  "error": r.error, "notes": None}
        sink.add(approach_rows(r, flight_id), flight)
    approaches, table = sink.tables()
    return Results(approaches, table, opts.spec, flights)


def _check_frames(frames: list, opts: CheckOptions) -> Results:
    """State vectors held in memory: cut into flights by aircraft and gaps, judged here."""
    from .adapters.dataset import frame_batch
    from .checker import check_trace
    from .errors import NoApproachError

    flights: list[FlightResult] = []
    rows: list[tuple[str, Any, FlightResult, bool]] = []
    for k, item in enumerate(frames):
        frame = item.data if not isinstance(item, pd.DataFrame) else item
        name = f"<{type(item).__name__} {k + 1}>"
        batch, cutter = frame_batch(frame, name)
        cut = cutter.feed(batch) + cutter.finish()
        for f in cut:
            if isinstance(f, tuple):
                flight_id, trace, exc = f
                r = FlightResult(name, trace.label, trace.format, dict(trace.aircraft), error=exc.one_line())
                rows.append((flight_id, trace, r, False))
                continue
            try:
                r = check_trace(f, opts)
                no_approach = False
            except InputError as exc:
                r = FlightResult(name, f.label, f.format, dict(f.aircraft), error=exc.one_line())
                no_approach = isinstance(exc, NoApproachError)
            rows.append((f.meta["flight_id"], f, r, no_approach))
    resolved = [r for _, _, r, _ in rows if r.judged and not needs_datum(r)]
    sink = MemorySink(spec_ids(opts.spec))
    for flight_id, trace, r, no_approach in rows:
        hint = datum_hint(r, resolved) if r.judged and needs_datum(r) else None
        if hint is not None:
            r = check_trace(trace, replace(opts, datum_hint=hint))
        flights.append(r)
        sink.add(approach_rows(r, flight_id, trace), flight_row(flight_id, trace, r, no_approach))
    approaches, table = sink.tables()
    return Results(approaches, table, opts.spec, flights)


# --- datasets ---------------------------------------------------------------------------------
class _Inline:
    """An executor that runs each task at once, here (one process: no start-up, no pickling)."""

    def submit(self, fn, *args) -> Future:
        f: Future = Future()
        try:
            f.set_result(fn(*args))
        except BaseException as exc:  # handed to whoever reads the result, as a pool would
            f.set_exception(exc)
        return f

    def shutdown(self) -> None:
        pass


def _executor(scheduler: str | None, jobs: int | None, opts: CheckOptions):
    """(submit, shutdown) for local processes, a Dask cluster, or this process alone."""
    from .runways import RunwayDatabase

    if opts.db is RunwayDatabase.bundled():
        opts = replace(opts, db=None)  # workers load the bundled database themselves (5 MB less per task)
    if scheduler is not None:
        from distributed import Client

        try:
            client = scheduler if isinstance(scheduler, Client) else Client(scheduler, timeout="20s")
        except (OSError, TimeoutError) as exc:
            raise InputError(f"cannot reach the Dask scheduler: {exc}", "--scheduler", str(scheduler)) from None
        shared = client.scatter(opts, broadcast=True)

        def submit(fn, traces, hints):
            # the flights go to a worker as data of their own, the task names them: a task's
            # message is kept in the scheduler's and the client's logs of recent messages
            # (distributed.admin.low-level-log-length, 1000 each), with its flights in it when
            # they are its arguments: about 16,000 flights held on a LocalCluster (550 against
            # 335 MB for 2800 flights; 2.3 GB peak for 100,000)
            [flights] = client.scatter([traces], hash=False)
            return client.submit(fn, flights, shared, hints, pure=False)

        own = not isinstance(scheduler, Client)
        return submit, (client.close if own else (lambda: None)), _workers(client)
    workers = jobs or os.cpu_count() or 1
    if workers <= 1:
        pool = _Inline()
        return (lambda fn, traces, hints: pool.submit(fn, traces, opts, hints)), pool.shutdown, workers
    pool = _started_pool(workers)
    sent = SentOnce(opts)  # unpickled once per worker, its compiled specifications kept
    return (lambda fn, traces, hints: pool.submit(fn, traces, sent, hints)), pool.shutdown, workers


def _started_pool(workers: int) -> ProcessPoolExecutor:
    """Local worker processes, forked now, before any data is read: they share this process's
    libraries and runway table page for page, and not the reader's buffers.  Forked at the
    first task instead (ProcessPoolExecutor's way on Linux), each worker held a copy of what the
    parent had read by then: 2 million CSV lines with two workers took 489 MB (PSS), 417 MB forked
    early, the CSV read in 1 MB blocks both times (bench/bench_fleet.py, part 2)."""
    from . import checker, results_table  # noqa: F401  (imported once, shared by the workers)
    from .runways import RunwayDatabase

    RunwayDatabase.bundled()
    pool = ProcessPoolExecutor(max_workers=workers)
    pool.submit(int).result()  # a fork-started pool starts all its workers at the first task
    return pool


def _workers(client) -> int:
    try:
        return max(1, sum(client.nthreads().values()))
    except Exception:  # a scheduler that does not say: one task at a time is still correct
        return 1


def check_dataset(paths: list[str], opts: CheckOptions, results: str | Path | None = None,
                  scheduler=None, jobs: int | None = None, on_progress=None,
                  batch_flights: int = 16) -> Results:
    """Stream a dataset (see :mod:`specmon.adapters.dataset`), cut it into flights, judge them
    on local processes or a Dask cluster, and write the results table (or keep it in memory)."""
    from .adapters.dataset import Dataset, dataset_files, flight_check

    files = dataset_files(paths)
    ds = Dataset.open(files)
    cutter = FlightCutter(ds.files, meta={"convention": ds.convention}, check=flight_check(ds))
    ids = spec_ids(opts.spec)
    info = RunInfo(opts.spec.name, ids, _options_key(opts), list(paths), __version__)
    sink = ResultsTable(results, info) if results is not None else MemorySink(ids)
    done = sink.done()
    lenders = sink.lenders() if done else []
    submit, shutdown, workers = _executor(scheduler, jobs, opts)
    try:
        progress = run_fleet(ds.batches(), cutter, opts, submit, sink, done=done, lenders=lenders,
                             batch_flights=batch_flights, in_flight=2 * workers + 2, on_progress=on_progress)
    finally:
        sink.close()
        shutdown()
    if results is not None:
        approaches, table = read_results(results), read_results(results, "flights")
    else:
        approaches, table = sink.tables()
    return Results(approaches, table, opts.spec, None, list(ds.findings), progress,
                   str(results) if results is not None else None)


def _options_key(opts: CheckOptions) -> dict:
    """The judging options that decide a result (a resumed run must have the same)."""
    rw = opts.runway
    return {"vso_mps": opts.vso_mps, "aircraft": opts.aircraft.type if opts.aircraft else None,
            "runway": rw.name if rw is not None else None, "qnh_hpa": opts.qnh_hpa,
            "wind": list(opts.wind) if opts.wind else None, "from_x": opts.from_x,
            "gate_height_m": opts.gate_height_m, "max_gap_s": opts.max_gap_s,
            "overrides": dict(sorted(opts.overrides.items())), "spec_path": opts.spec.path}


# --- statistics --------------------------------------------------------------------------------
def stats(results, **kwargs):
    """Approach statistics of ``results`` (a :class:`Results`, its ``to_pandas()`` table, or a
    results directory): see :class:`specmon.fleet_stats.Stats`."""
    from .fleet_stats import Stats

    if isinstance(results, Results):
        return Stats.of(results.approaches, results.flights_table, **kwargs)
    if isinstance(results, pd.DataFrame):
        return Stats.of(results, None, **kwargs)
    if isinstance(results, (str, Path)):
        return Stats.of(read_results(results), read_results(results, "flights", quiet=True), **kwargs)
    raise InputError(f"cannot make statistics of a {type(results).__name__}: give specmon.check's results, "
                     "their to_pandas() table or a results directory")


__all__ = ["check", "stats", "Results", "options", "check_dataset"]
