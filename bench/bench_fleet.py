"""Fleets at scale: a partitioned Parquet dataset of synthetic approaches, judged end to end.

    .venv/bin/python bench/bench_fleet.py                       # 100,000 approaches, baseline, Dask, CSV
    .venv/bin/python bench/bench_fleet.py --approaches 5000 --baseline 1000 --csv-lines 0
    .venv/bin/python bench/bench_fleet.py --csv-lines 0 --tmp /var/tmp/fleet   # keep the 1.2 GB dataset

Part 1: ``--approaches`` approaches synthesised from the repository's 20 real OpenSky landings
(bench/fleet_data.py: each copied to another day and hour under its own icao24, 1000 flights a
day, one Parquet file a day, row groups of 131,072 rows, many aircraft per file), judged by
``specmon check DATASET --results DIR --jobs 2`` in a child process: wall time, approaches per
second per core, peak memory of the whole process tree (the parent and its workers, sampled
every 0.2 s), and the share of the workers' and the reader's time in reading, segmentation
(cutting the stream into flights, cleaning, finding the approaches) and monitoring (datum,
frame, window, the specifications).  Baseline in the same run: today's per-file path,
``specmon check DIR`` on ``--baseline`` of the same flights written one CSV file each.  Then
the same dataset on a 2-worker Dask LocalCluster (``--scheduler``): its results table must
equal the local one row for row.

Part 2 (issue 14, bounded resources): ``--csv-lines`` lines of state vectors as one CSV file;
peak memory of ``specmon check FILE --quiet`` (streamed: a state-vector file over 64 MB is read
as a dataset, block by block) against the baseline of reading the same file with the per-file
reader (``specmon.adapters.read_tracks``, what ``specmon check`` did before); and the same CSV
followed by 2 GB of NUL bytes.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "bench"))
from fleet_data import real_flights, synthetic_day, write_csv, write_parquet_dataset  # noqa: E402

PY = sys.executable
TARGET_APPROACHES = 100_000
JUDGED_SHARE = 19 / 20  # of the 20 real landings one (WZZ1305) ends 4.5 km out: no window to judge


@dataclass
class Measured:
    wall: float  # s
    peak: float  # MB, the process tree's resident memory summed, sampled every 0.2 s
    cpu: float  # s, user + system of the process tree (every process waited for)
    load: tuple[float, float]  # the 1-min load average at the start and the end
    cp: subprocess.CompletedProcess
    # MB, the process tree's proportional set size summed: forked workers share the parent's
    # pages, which the summed RSS counts once per process; PSS counts each page once in all
    peak_pss: float = 0.0
    # (s since the start, MB): the summed RSS sampled every 0.2 s, to tell growth from a peak
    rss: list[tuple[float, float]] = field(default_factory=list)

    @property
    def loads(self) -> str:
        return f"load {self.load[0]:.1f} → {self.load[1]:.1f}"

    def course(self, points: int = 5) -> str:
        """The summed RSS at ``points`` moments evenly through the run, each the peak of the tenth
        of the run before it: whether memory grows with the run or stays flat."""
        if not self.rss:
            return "no samples"
        end = self.rss[-1][0]
        marks = [end * (k + 1) / points for k in range(points)]
        out = []
        for m in marks:
            inside = [mb for t, mb in self.rss if m - end / 10 <= t <= m] or [self.rss[-1][1]]
            out.append(f"{100 * m / end:.0f} %: {max(inside):.0f}")
        return "; ".join(out) + " MB"


def run_measured(cmd: list[str], cwd=None, env: dict | None = None) -> Measured:
    """Wall and CPU seconds, peak memory of the process tree, and the load around it: the
    machine is shared, so that the CPU time (which the load barely changes) is the figure to
    extrapolate from, the wall time the one seen at that load."""
    import psutil

    load0 = os.getloadavg()[0]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=cwd,
                            env=None if env is None else {**os.environ, **env})
    peak_pss = [0.0]
    course: list[tuple[float, float]] = []

    def sample():
        p = psutil.Process(proc.pid)
        while proc.poll() is None:
            try:
                tree = [p, *p.children(recursive=True)]
                course.append((time.perf_counter() - t0, sum(q.memory_info().rss for q in tree) / 2**20))
                peak_pss[0] = max(peak_pss[0], sum(q.memory_full_info().pss for q in tree) / 2**20)
            except psutil.Error:
                pass
            time.sleep(0.2)

    th = threading.Thread(target=sample, daemon=True)
    th.start()
    out, err = proc.communicate()
    th.join()
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return Measured(wall, max((mb for _, mb in course), default=0.0), cpu, (load0, os.getloadavg()[0]),
                    subprocess.CompletedProcess(cmd, proc.returncode, out, err), peak_pss[0], course)


FLEET_JOB = """
import json, sys, time
from specmon import api
opts = api.options(aircraft="A320")
t0 = time.perf_counter()
scheduler = None
if sys.argv[3] == "dask":
    from distributed import Client, LocalCluster
    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None, silence_logs=40)
    scheduler = Client(cluster)
    t0 = time.perf_counter()
res = api.check_dataset([sys.argv[1]], opts, results=sys.argv[2], scheduler=scheduler, jobs=2)
p = res.progress
print(json.dumps({"seconds": time.perf_counter() - t0, "flights": p.flights, "approaches": p.approaches,
                  "stages": p.seconds, "lent": p.lent}))
"""


# what each process of a run loads before its first flight (the workers are forked from the parent
# after it: they share its imports and load the runway table themselves)
START_UP = ("from specmon import api; import specmon.adapters.dataset, specmon.checker, specmon.fleet, "
            "specmon.results_table; from specmon.runways import RunwayDatabase; RunwayDatabase.bundled()")


def part1(n_approaches: int, baseline: int, dask: bool, tmp: Path, dask_profiler: bool = False) -> None:
    import pandas as pd

    flights = int(round(n_approaches / JUDGED_SHARE / 1.05))  # FHMAC flies three circuits: 21 approaches per 20
    t0 = time.perf_counter()
    ds = tmp / f"ds-{flights}"
    made = ds / "_SYNTHESISED"  # written last: a dataset of this size from an earlier run with --tmp
    if made.exists():
        files, rows = map(int, made.read_text().split())
        how = "kept from an earlier run (--tmp)"
    else:
        shutil.rmtree(ds, ignore_errors=True)
        files, rows = write_parquet_dataset(ds, flights)
        made.write_text(f"{files} {rows}")
        how = f"synthesised in {time.perf_counter() - t0:.0f} s"
    for old in ("res", "res-dask", "files"):  # results of an earlier run would be resumed, not judged
        shutil.rmtree(tmp / old, ignore_errors=True)
    size = sum(f.stat().st_size for f in ds.rglob("*.parquet")) / 1e6
    print(f"Part 1: {flights} flights ({rows:,} state vectors, {files} Parquet files, {size:.0f} MB) {how}")
    m = run_measured([PY, "-c", FLEET_JOB, str(ds), str(tmp / "res"), "local"])
    if m.cp.returncode:
        print(m.cp.stderr[-3000:])
        raise SystemExit("the dataset run failed")
    job = json.loads(m.cp.stdout.strip().splitlines()[-1])
    n = job["approaches"]
    stages = job["stages"]
    total = sum(stages.values())
    per_approach = m.cpu / n
    print(f"  specmon check DATASET --results --jobs 2: {n} approaches from {job['flights']} flights "
          f"in {m.wall:.0f} s wall ({job['seconds']:.0f} s in the job; {m.loads}); {n / m.wall:.1f} approaches/s, "
          f"{n / m.wall / 2:.1f} per core; CPU {m.cpu:.0f} s, {1000 * per_approach:.1f} ms per approach "
          f"({1 / per_approach:.0f} approaches per CPU-second); peak memory {m.peak:.0f} MB (all processes); "
          f"judged once after a neighbour lent the datum: {job['lent']}")
    print(f"  memory through the run (all processes): {m.course()}")
    print("  time (reader and workers, wall inside each): " + ", ".join(f"{k} {v:.0f} s ({100 * v / total:.0f} %)"
                                                                     for k, v in stages.items()))
    start = run_measured([PY, "-c", START_UP]).cpu
    marginal = max(m.cpu - start, 0.0) / n
    projected = marginal * TARGET_APPROACHES / 2 + start
    print(f"  start-up (imports and the runway table, one process): {start:.1f} s CPU; without it "
          f"{1000 * marginal:.1f} ms per approach")
    print(f"  100,000 approaches at this CPU time per approach on two idle cores: {projected / 60:.1f} min "
          f"(target 10 min: {'met' if projected < 600 else 'NOT met'}); at this run's wall rate: "
          f"{TARGET_APPROACHES / (n / m.wall) / 60:.1f} min; peak under 1 GB {'met' if m.peak < 1024 else 'NOT met'}")
    if baseline:
        folder = tmp / "files"
        folder.mkdir()
        import numpy as np

        rng = np.random.default_rng(7)
        df = synthetic_day(real_flights(), 0, baseline, 0, rng)
        df["timestamp"] = df["timestamp"].dt.strftime("%Y-%m-%dT%H:%M:%SZ")
        for icao, f in df.groupby("icao24"):
            f.to_csv(folder / f"{icao}.csv", index=False)
        b = run_measured([PY, "-m", "specmon", "check", str(folder), "--aircraft", "A320", "--quiet", "--jobs", "2"])
        n_b = baseline * JUDGED_SHARE * 1.05
        print(f"  baseline, specmon check DIR (one CSV per flight, {baseline} flights, --jobs 2): {b.wall:.0f} s "
              f"({b.loads}), about {n_b / b.wall / 2:.1f} approaches/s per core, CPU {1000 * b.cpu / n_b:.1f} ms per "
              f"approach; peak {b.peak:.0f} MB; the dataset path: {(b.cpu / n_b) / per_approach:.2f}x its "
              f"approaches per CPU-second")
    if dask:
        # distributed's workers sample their own stacks every 10 ms and keep the last 1000 one-second
        # profiles (distributed.worker.profile, for the dashboard): a worker grows by that history
        # for the first 17 minutes of any run (131 -> 240 MB a worker over 10,000 approaches in
        # 400 s, against 131 -> 175 MB without it).  That is the cluster's setting, not specmon's:
        # off here unless --dask-profiler, so that the figure is specmon's memory
        profiler = {} if dask_profiler else {"DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED": "False"}
        d = run_measured([PY, "-c", FLEET_JOB, str(ds), str(tmp / "res-dask"), "dask"], env=profiler)
        if d.cp.returncode:
            print(d.cp.stderr[-3000:])
            raise SystemExit("the Dask run failed")
        job_d = json.loads(d.cp.stdout.strip().splitlines()[-1])
        from specmon.results_table import read_results

        a = read_results(tmp / "res").drop(columns=["file"])
        b = read_results(tmp / "res-dask").drop(columns=["file"])
        same = a.equals(b)
        print(f"  Dask LocalCluster, 2 workers: {job_d['approaches']} approaches in {d.wall:.0f} s wall "
              f"({job_d['seconds']:.0f} s after the cluster started; {d.loads}), CPU {d.cpu:.0f} s, peak "
              f"{d.peak:.0f} MB (client and workers); results table "
              f"{'identical to' if same else 'DIFFERENT from'} the local run ({len(a)} rows)")
        print(f"  memory through the Dask run (workers' profiler {'on' if dask_profiler else 'off'}): {d.course()}")
    del pd


def part2(lines: int, nul_gb: float, tmp: Path, judge: bool = True) -> None:
    path = tmp / "states.csv"
    t0 = time.perf_counter()
    written = 0
    per_day = 1000
    flights = int(lines / 640) + 1
    written = write_csv(path, flights, per_day=per_day)
    size = path.stat().st_size / 1e6
    print(f"\nPart 2: one CSV of {written:,} lines ({size:.0f} MB, {flights} aircraft) written in "
          f"{time.perf_counter() - t0:.0f} s")
    read_only = ("import sys, resource; from specmon.adapters import read_tracks; t = read_tracks(sys.argv[1]); "
                 "print(len(t))")
    m = run_measured([PY, "-c", read_only, str(path)])
    print(f"  baseline, the per-file reader (read_tracks, reading only): {m.wall:.0f} s ({m.loads}), CPU "
          f"{m.cpu:.0f} s, peak {m.peak:.0f} MB"
          + ("" if m.cp.returncode == 0 else f" (failed: {m.cp.stderr.strip().splitlines()[-1][:200]})"))
    stream = ("import sys; from specmon.adapters.dataset import Dataset; from specmon.fleet import FlightCutter\n"
              "ds = Dataset.open([sys.argv[1]]); cut = FlightCutter(ds.files); n = 0\n"
              "for b in ds.batches(): n += len(cut.feed(b))\n"
              "print(n + len(cut.finish()))")
    m = run_measured([PY, "-c", stream, str(path)])
    print(f"  streamed (dataset reader and flight cutter, reading only): {m.wall:.0f} s ({m.loads}), CPU "
          f"{m.cpu:.0f} s, peak {m.peak:.0f} MB, {m.cp.stdout.strip()} flights")
    if judge:
        for jobs in ("1", "2"):
            m = run_measured([PY, "-m", "specmon", "check", str(path), "--aircraft", "A320", "--quiet", "--jobs", jobs])
            print(f"  specmon check FILE --quiet --jobs {jobs} (streamed, every flight judged): {m.wall:.0f} s "
                  f"({m.loads}), CPU {m.cpu:.0f} s, peak {m.peak:.0f} MB RSS summed over the processes, "
                  f"{m.peak_pss:.0f} MB PSS, exit {m.cp.returncode}; target under 500 MB: "
                  f"{'met' if m.peak_pss < 500 else 'NOT met'} (PSS: the memory the processes take; the "
                  f"summed RSS counts the pages forked workers share with the parent once per process)")
    if nul_gb > 0:
        small = tmp / "small.csv"
        write_csv(small, 20)
        with open(small, "ab") as fh:
            zeros = b"\x00" * (64 << 20)
            for _ in range(int(nul_gb * 16)):
                fh.write(zeros)
        m = run_measured([PY, "-m", "specmon", "check", str(small), "--aircraft", "A320", "--jobs", "1"])
        warn = [line for line in m.cp.stdout.splitlines() if "padding" in line]
        print(f"  a valid CSV (20 flights) followed by {nul_gb:g} GB of NUL bytes: {m.wall:.1f} s ({m.loads}), "
              f"peak {m.peak:.0f} MB, exit {m.cp.returncode}; {warn[0].strip() if warn else 'no warning printed'}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--approaches", type=int, default=100_000)
    ap.add_argument("--baseline", type=int, default=2000, help="flights for the per-file baseline (0: skip)")
    ap.add_argument("--no-dask", action="store_true")
    ap.add_argument("--dask-profiler", action="store_true", help="leave the Dask workers' statistical profiler on "
                    "(distributed's default; it holds up to 1000 s of profiles in each worker)")
    ap.add_argument("--csv-lines", type=int, default=2_000_000, help="lines of the CSV of part 2 (0: skip)")
    ap.add_argument("--nul-gb", type=float, default=2.0)
    ap.add_argument("--csv-read-only", action="store_true", help="part 2 without judging the 2 million lines")
    ap.add_argument("--tmp", default=None, help="scratch directory, kept; a dataset of the same size synthesised "
                    "there by an earlier run is used again (default: a temporary one, removed)")
    args = ap.parse_args(argv)
    tmp = Path(args.tmp or tempfile.mkdtemp(prefix="bench_fleet_"))
    tmp.mkdir(parents=True, exist_ok=True)
    try:
        print(f"machine: {os.cpu_count()} cores; load average {os.getloadavg()[0]:.1f} at the start")
        if args.approaches:
            part1(args.approaches, args.baseline, not args.no_dask, tmp, args.dask_profiler)
        if args.csv_lines:
            part2(args.csv_lines, args.nul_gb, tmp, judge=not args.csv_read_only)
        print(f"load average {os.getloadavg()[0]:.1f} at the end")
    finally:
        if args.tmp is None:
            shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
