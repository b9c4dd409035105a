"""``specmon check``: offline verdicts on flight files."""

from __future__ import annotations

import argparse
import os
import sys
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
from pathlib import Path

from .. import __version__
from ..errors import InputError
from ..result import FlightResult
from ..report.writer import write_reports
from .common import add_judging_options, add_report_options, check_output, options_from_args, report_files

HELP = "judge the final approaches in flight files (ADS-B CSV/JSON, MAVLink, DataFlash, ULog, trace files)"

DESCRIPTION = """\
Judge every final approach in one or more flight files against the specifications.

The file format is detected from the content (--format overrides). The runway is found
from the track: the runway whose extended centreline the aircraft followed, descending
towards its threshold on a glide path (a level pass or a climb along a runway's axis is no
approach); --runway overrides. Each approach in a file (go-arounds,
touch-and-goes, several landings) is judged on its own, over the window from the gate
(established below 1000 ft, or --from-x) to h ≤ h_f.

Pressure altitudes (ADS-B) are corrected to the field: with --qnh, else from the flight's
on-ground or touchdown samples, else (several files) from other flights nearby at the same
time; when the datum cannot be fixed, Φ5 and Φ are reported unknown with the reason.
A check that the data cannot decide (missing V_so, gaps, a track that stops early) is
unknown, never satisfied. A ground speed, track, vertical rate or altitude that its
neighbours and the positions (or the altitude, or the vertical rate) contradict is an
outlier: replaced from its neighbours and reported with its line, never the reason for a
verdict.

With several files or a directory, one summary row per flight (in parallel on the
available cores); a bad file is a row with its error. In a file with several aircraft
each is judged on its own, and one that cannot be judged is a row naming it. A readsb
trace file is cut into its flights by ground time.

Datasets: a directory of (partitioned) Parquet files, a glob of Parquet or CSV files, or a
state-vector file over 64 MB, in the OpenSky/traffic layout with many aircraft per file, is
read as one stream in bounded memory; flights are cut from it by aircraft and by a gap of
15 min or 10 min on the ground, not by file. --results DIR writes one row per approach as
it goes (Parquet, resumable: run the same command again to finish a stopped run);
`specmon stats DIR` makes the rates. --scheduler runs the same job on a Dask cluster.
"""

EPILOG = """\
examples:
  specmon check flights/AFR26TR_20211007.csv --aircraft A320
  specmon check flight.csv --runway LFPG/26R --qnh 1021 --wind 250/12
  specmon check log.tlog --runway-file strip.toml --spec my_uav_spec.toml
  specmon check ../data/ --json fleet.json --html fleet.html --junit fleet.xml --quiet
  specmon check 'history/day=*/*.parquet' --aircraft A320 --results results/
  specmon check history/ --results results/ --scheduler tcp://10.0.0.5:8786

exit status: 0 nothing violated (unknowns listed), 1 a specification violated in any flight,
2 bad input or usage (for several files: only if no file could be judged), 3 internal error
"""

FLIGHT_SUFFIXES = {".csv", ".json", ".gz", ".parquet", ".pq", ".tlog", ".bin", ".log", ".ulg", ".sbs"}


def add_parser(sub) -> argparse.ArgumentParser:
    p = sub.add_parser("check", help=HELP, description=DESCRIPTION, epilog=EPILOG,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("paths", nargs="*", metavar="FILE|DIR", help="flight files, or directories of them")
    src = p.add_argument_group("input")
    src.add_argument("--format", metavar="NAME", help="file format (default: detected); see --list-formats")
    src.add_argument("--list-formats", action="store_true", help="list the formats and exit")
    src.add_argument("--columns", metavar="MAP",
                     help="column mapping for a generic CSV: time=ts,lat=latitude,lon=longitude,alt=alt_ft:ft,"
                          "groundspeed=gs:kt,track=trk,vertical_rate=vs:fpm (or a TOML file)")
    src.add_argument("--sysid", type=int, help="MAVLink system id to judge (logs with several vehicles)")
    add_judging_options(p)
    out = p.add_argument_group("reports")
    add_report_options(out)
    out.add_argument("--quiet", "-q", action="store_true", help="print nothing; use the exit status")
    out.add_argument("--jobs", "-j", type=int, default=0, help="parallel processes for several files "
                     "(default: the available cores)")
    ds = p.add_argument_group("datasets (many aircraft per file, many files)")
    ds.add_argument("--results", metavar="DIR", help="write the results table to DIR as the run goes: one "
                    "Parquet row per approach (and per flight); a stopped run given the same DIR and options "
                    "again skips what is done. Implies reading the input as a dataset")
    ds.add_argument("--scheduler", metavar="ADDRESS", help="run on a Dask distributed cluster, e.g. "
                    "tcp://HOST:8786 (specmon installed on its workers); the results are those of a local run. Dask's "
                    "workers keep a profile of their last 1000 s of work, which grows them through a run's first "
                    "17 minutes: started with DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED=False they stay flat")
    ds.add_argument("--dataset", action="store_true", help="read the input as one dataset even when it is a "
                    "directory of CSV files (one stream; flights cut by aircraft and gaps, not by file)")
    return p


def expand(paths: list[str], reports: list[str | None] = ()) -> list[str]:
    """The flight files of ``paths``; a directory gives the files in it with a flight-file
    suffix, but never the ``reports`` this run writes nor a specmon report written earlier."""
    files: list[str] = []
    ours = {Path(r).resolve() for r in reports if r}
    for p in paths:
        path = Path(p)
        if path.is_dir():
            found = sorted(str(f) for f in path.rglob("*") if f.is_file() and f.suffix.lower() in FLIGHT_SUFFIXES
                           and not f.name.startswith(".") and f.resolve() not in ours and not _is_report(f))
            if not found:
                raise InputError("directory holds no flight files (" + ", ".join(sorted(FLIGHT_SUFFIXES)) + ")", p)
            files.extend(found)
        else:
            files.append(p)
    return files


def _is_report(path: Path) -> bool:
    """A specmon JSON report (``"schema": "specmon-report/…"`` near its start), not a flight."""
    if path.suffix.lower() != ".json":
        return False
    try:
        with path.open("rb") as fh:
            head = fh.read(512)
    except OSError:
        return False
    return b'"specmon-report/' in head


def _mapping(args):
    if not args.columns:
        return None
    from specmon.adapters.generic import parse_mapping

    return parse_mapping(args.columns)


def judge_file(path: str, opts, fmt: str | None, mapping, sysid: int | None = None) -> list[FlightResult]:
    """All aircraft in one file; an InputError becomes a result row with its message."""
    from specmon.adapters import read_tracks
    from ..checker import check_traces

    try:
        traces = read_tracks(path, format=fmt, mapping=mapping)
        if sysid is not None:
            chosen = [t for t in traces if t.aircraft.get("sysid") == sysid]
            if not chosen:
                present = sorted({str(t.aircraft.get("sysid")) for t in traces})
                raise InputError(f"no MAVLink system {sysid} in the log; present: {', '.join(present)}", path)
            traces = chosen
        return check_traces(traces, opts)  # each aircraft on its own: one bad one is a row
    except InputError as exc:
        return [FlightResult(path, Path(path).stem, error=exc.one_line(), tool_version=__version__)]


def judge_many(files, opts, fmt, mapping, sysid, jobs, progress) -> list[FlightResult]:
    results: list[list[FlightResult] | None] = [None] * len(files)
    workers = jobs or min(len(files), os.cpu_count() or 1)
    if workers <= 1 or len(files) < 4:
        for i, f in enumerate(files):
            results[i] = judge_file(f, opts, fmt, mapping, sysid)
            progress(1)
    else:
        chunk = max(1, len(files) // (workers * 8))
        with ProcessPoolExecutor(max_workers=workers) as pool:
            for i, res in enumerate(pool.map(judge_file, files, [opts] * len(files), [fmt] * len(files),
                                             [mapping] * len(files), [sysid] * len(files), chunksize=chunk)):
                results[i] = res
                progress(1)
    return [r for group in results for r in group]


def lend_datums(results: list[FlightResult], files: list[str], opts, fmt, mapping, sysid) -> list[FlightResult]:
    """Re-judge flights whose datum could not be fixed, with their neighbours' datum."""
    from ..checker import check_trace
    from ..fleet import datum_hint, needs_datum
    from specmon.adapters import read_tracks

    resolved = [r for r in results if r.judged and not needs_datum(r)]
    out = []
    for r in results:
        hint = datum_hint(r, resolved) if r.judged and needs_datum(r) else None
        if hint is None:
            out.append(r)
            continue
        traces = [t for t in read_tracks(r.source, format=fmt, mapping=mapping) if t.label == r.label
                  and t.aircraft.get("flight") == r.aircraft.get("flight")]  # a readsb day: flights by number
        out.append(check_trace(traces[0], replace(opts, datum_hint=hint)) if traces else r)
    return out


def run(args) -> int:
    if args.list_formats:
        from specmon.adapters import FORMATS

        for name, desc in FORMATS.items():
            print(f"{name:10s} {desc}")
        return 0
    if not args.paths:
        raise InputError("give one or more flight files or directories (see specmon check --help)", "specmon check")
    for option in ("json", "html", "junit"):
        check_output(getattr(args, option), f"--{option}")
    if args.jobs < 0:
        raise InputError(f"{args.jobs} processes: give 0 (the available cores) or more", "--jobs")
    if args.format is not None:
        from specmon.adapters import FORMATS

        if args.format not in FORMATS:
            raise InputError(f"unknown format {args.format!r}; known: {', '.join(FORMATS)}", "--format")
    opts = options_from_args(args)
    if args.results or args.scheduler or args.dataset or _is_dataset(args.paths):
        return run_dataset(args, opts)
    files = expand(args.paths, reports=[getattr(args, o) for o in ("json", "html", "junit")])
    mapping = _mapping(args)
    many = len(files) > 1
    bar = _progress(len(files), enabled=many and not args.quiet and sys.stderr.isatty())
    with bar as advance:
        results = judge_many(files, opts, args.format, mapping, args.sysid, args.jobs, advance)
    if many:
        results = lend_datums(results, files, opts, args.format, mapping, args.sysid)
    if not many and all(r.error for r in results):
        raise InputError(results[0].error)  # already one line naming the file
    write_reports(results, report_files(args), opts.spec)
    if not args.quiet:
        from rich.console import Console

        from ..report.terminal import render_fleet, render_flight

        console = Console()
        if many:
            render_fleet(results, console)
        else:
            for r in results:
                render_flight(r, console)
    if not any(r.judged for r in results):
        if many and not args.quiet:
            print("specmon: no file could be judged", file=sys.stderr)
        return 2
    return 1 if any(r.violated for r in results) else 0


class _progress:
    """A rich progress bar with time left, on stderr, only for interactive fleet runs."""

    def __init__(self, total: int, enabled: bool):
        self.total, self.enabled = total, enabled

    def __enter__(self):
        if not self.enabled:
            return lambda n: None
        from rich.progress import BarColumn, MofNCompleteColumn, Progress, TimeRemainingColumn
        from rich.console import Console

        self._p = Progress("checking", BarColumn(), MofNCompleteColumn(), TimeRemainingColumn(),
                           console=Console(stderr=True), transient=True)
        self._p.__enter__()
        task = self._p.add_task("check", total=self.total)
        return lambda n: self._p.advance(task, n)

    def __exit__(self, *exc):
        if self.enabled:
            self._p.__exit__(*exc)
        return False


# --- datasets ------------------------------------------------------------------------------------
def _is_dataset(paths: list[str]) -> bool:
    from ..api import _streamed

    return _streamed(paths)


def run_dataset(args, opts) -> int:
    """A dataset streamed (see specmon.adapters.dataset): the results table, and a summary."""
    from ..api import check_dataset

    for flag in ("json", "html", "junit"):
        if getattr(args, flag):
            raise InputError(f"--{flag} writes per-flight reports; a dataset run writes its results table "
                             "(--results DIR) and `specmon stats DIR --html/--json/--csv` reports on it",
                             "specmon check")
    if args.format not in (None, "opensky") or args.columns or args.sysid is not None:
        raise InputError("a dataset is read as OpenSky/traffic state vectors (Parquet or CSV); --format, "
                         "--columns and --sysid apply to single files", "specmon check")
    bar = _counter(enabled=not args.quiet and sys.stderr.isatty())
    with bar as update:
        res = check_dataset(args.paths, opts, results=args.results, scheduler=args.scheduler,
                            jobs=args.jobs or None, on_progress=update)
    p = res.progress
    if not args.quiet:
        from rich.console import Console

        from ..api import stats
        from .stats import print_summary

        console = Console()
        for finding in res.findings:
            console.print(f"warning: {finding}", style="yellow", markup=False)
        spent = p.seconds
        console.print(f"{p.flights} flights cut from the stream ({p.skipped} done before, skipped): "
                      f"{p.approaches} approaches judged, {p.no_approach} flights with no approach, {p.errors} not "
                      f"judged; datum lent to {p.lent}. Time: reading {spent['reading']:.1f} s, segmentation "
                      f"{spent['segmentation']:.1f} s, monitoring {spent['monitoring']:.1f} s (CPU, all workers)",
                      markup=False)
        if len(res.approaches):
            print_summary(stats(res), console)
        if res.path:
            console.print(f"results: {res.path} (`specmon stats {res.path} --html stats.html`)", markup=False)
    if not len(res.approaches):
        if not args.quiet:
            print("specmon: no approach could be judged", file=sys.stderr)
        return 2
    return 1 if res.violated else 0


class _counter:
    """Flights and approaches so far, on stderr, for interactive dataset runs."""

    def __init__(self, enabled: bool):
        self.enabled = enabled

    def __enter__(self):
        if not self.enabled:
            return None
        from rich.console import Console
        from rich.progress import Progress, SpinnerColumn, TextColumn, TimeElapsedColumn

        self._p = Progress(SpinnerColumn(), TextColumn("{task.description}"), TimeElapsedColumn(),
                           console=Console(stderr=True), transient=True)
        self._p.__enter__()
        task = self._p.add_task("reading", total=None)

        def update(progress) -> None:
            self._p.update(task, description=f"{progress.flights} flights, {progress.approaches} approaches "
                                             f"({progress.violated} unstable, {progress.unknown} unknown)")
        return update

    def __exit__(self, *exc):
        if self.enabled:
            self._p.__exit__(*exc)
        return False
