"""Every real flight's report, written to a folder, so that a speed change can be shown to change
no verdict, margin or message: run it before and after, then ``diff -r BEFORE AFTER``.

    .venv/bin/python bench/report_snapshot.py /tmp/before      # on the old commit
    .venv/bin/python bench/report_snapshot.py /tmp/after       # on the new one
    diff -r /tmp/before /tmp/after && echo identical

What it writes, each through ``specmon check`` in this process (``specmon.cli.main``):
the JSON report (``--json``: every verdict, margin, window, datum, finding and the per-sample
signals) and the terminal output (stdout and stderr, exit status) of

- every file of ``../shared/flights`` (OpenSky, Flightradar24, the F3A tlog and DataFlash log
  with and without their strip and specification, the PX4 ULogs), the repository's
  ``flights/``, the readsb fixture (plain and gzip) and the test ULog fixture, with the
  default options, with ``--aircraft A320`` and with ``--qnh 1013.25``;
- the OpenSky folder as a fleet (``specmon check DIR``: datums lent between flights);
- the OpenSky folder read as one dataset (``--dataset --results``) and a synthetic Parquet
  dataset of 300 flights (bench/fleet_data.py), their results tables written as CSV with
  every float in full (``repr``), the ``file`` column made relative.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import os
import re
import shutil
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SHARED = ROOT.parent / "shared" / "flights"
WORK = Path(tempfile.gettempdir()) / "specmon_snapshot_work"  # one fixed name: it shows in the outputs
F3A = ["--runway-file", str(ROOT / "flights" / "f3a_strip.toml"), "--spec", str(ROOT / "flights" / "f3a_spec.toml")]


def flight_files() -> list[Path]:
    files = sorted((SHARED / "opensky").glob("*.csv")) + sorted((SHARED / "fr24").glob("*.csv"))
    files += sorted((SHARED / "mavlink").glob("*.tlog")) + sorted((SHARED / "mavlink").glob("*.bin"))
    files += sorted((SHARED / "ulog").glob("*.ulg"))
    files += sorted((ROOT / "flights").glob("*.csv"))
    fixtures = ROOT / "tests" / "fixtures"
    files += [fixtures / "trace_full_3950cd.json", fixtures / "trace_full_3950cd.json.gz",
              fixtures / "logs" / "f3a_final.ulg"]
    return files


def run_cli(argv: list[str]) -> str:
    from specmon.cli import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main(argv)
    return _rel(f"$ specmon {' '.join(argv)}\nexit {rc}\n--- stdout\n{out.getvalue()}--- stderr\n{err.getvalue()}")


def _rel(text: str) -> str:
    for path, name in ((WORK, "WORK"), (SHARED, "SHARED"), (SHARED.resolve(), "SHARED"), (ROOT, "REPO")):
        text = text.replace(str(path), name)
    return re.sub(r"Time: reading[\s\S]*?\(CPU, all workers\)", "Time: (not compared)", text,
                  flags=re.S)  # the seconds a dataset run spent (the line may be wrapped)


def table_csv(df) -> str:
    df = df.copy()
    if "file" in df.columns:
        df["file"] = df["file"].map(lambda p: Path(str(p)).name)
    lines = [",".join(map(str, df.columns))]
    for row in df.itertuples(index=False):
        lines.append(_rel(",".join(repr(v) for v in row)))
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("out", help="folder to write (emptied first)")
    ap.add_argument("--synthetic", type=int, default=300, help="flights of the synthetic Parquet dataset (0: none)")
    args = ap.parse_args(argv)
    os.environ["COLUMNS"] = "160"  # the terminal tables' width, whatever the terminal
    out = Path(args.out)
    shutil.rmtree(out, ignore_errors=True)
    out.mkdir(parents=True)
    tmp = WORK
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir()
    try:
        for path in flight_files():
            name = f"{path.parent.name}_{path.name}"
            variants = {"default": [], "a320": ["--aircraft", "A320"], "qnh": ["--qnh", "1013.25"]}
            if "f3a" in path.name:
                variants["f3a"] = F3A
            for tag, extra in variants.items():
                report = tmp / "r.json"
                report.unlink(missing_ok=True)
                text = run_cli(["check", str(path), "--json", str(report), *extra])
                (out / f"{name}.{tag}.txt").write_text(text)
                if report.exists():
                    (out / f"{name}.{tag}.json").write_text(_rel(report.read_text()))
        report = tmp / "fleet.json"
        text = run_cli(["check", str(SHARED / "opensky"), "--aircraft", "A320", "--jobs", "1", "--json", str(report)])
        (out / "opensky_fleet.txt").write_text(text)
        (out / "opensky_fleet.json").write_text(_rel(report.read_text()))

        from specmon.results_table import read_results

        datasets = {"opensky_dataset": [str(SHARED / "opensky"), "--dataset"]}
        if args.synthetic:
            sys.path.insert(0, str(ROOT / "bench"))
            from fleet_data import write_parquet_dataset

            write_parquet_dataset(tmp / "synthetic", args.synthetic, per_day=100, row_group=20_000)
            datasets["synthetic_dataset"] = [str(tmp / "synthetic")]
        for name, source in datasets.items():
            res = tmp / f"res_{name}"
            text = run_cli(["check", *source, "--aircraft", "A320", "--jobs", "1", "--results", str(res)])
            (out / f"{name}.txt").write_text(text)
            (out / f"{name}.approaches.csv").write_text(table_csv(read_results(res)))
            (out / f"{name}.flights.csv").write_text(table_csv(read_results(res, "flights")))
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    print(f"{len(list(out.iterdir()))} files in {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
