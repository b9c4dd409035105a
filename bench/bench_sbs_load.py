"""Load on the live SBS-1 monitor: 200 aircraft at once, sustained for minutes of feed time.

The feed is built from the real OpenSky flights of ../shared/flights/opensky/: each flight is
replayed many times with a time shift (so that about --aircraft of them are in the air at
once) and a small position shift (a few tens of metres, so no two are identical), as SBS-1
text lines (MSG,4 velocity, MSG,3 position, MSG,1/MSG,6 identity now and then).  Every line
goes through the whole live path: parse_line -> SampleAssembler -> LiveSession (per-aircraft
state, establishment on LFPG's runways, one online monitor per aircraft and candidate
runway, staleness, vanishing) -- and, for each completed approach, the offline checker's
report, timed separately (the CLI runs it when an approach ends).

Printed: per-message processing time (mean, p50, p99, max) for the monitor path, the same
with the per-approach reports amortised, the RSS and the live state sizes over the run
(bounded: monitors of finished or vanished aircraft are closed), and the count of messages
dropped by the monitor itself (lines in minus lines processed).

    .venv/bin/python bench/bench_sbs_load.py                 # 200 aircraft, 15 min of feed
    .venv/bin/python bench/bench_sbs_load.py --minutes 5     # quicker
"""

from __future__ import annotations

import argparse
import glob
import os
import random
import resource
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from specmon.adapters.sbs import SampleAssembler, format_msg, parse_line, state_vector_messages  # noqa: E402
from specmon.checker import CheckOptions, check_trace  # noqa: E402
from specmon.errors import InputError  # noqa: E402
from specmon.live import Completed, Established, LiveConfig, LiveSession  # noqa: E402
from specmon.runways import RunwayDatabase  # noqa: E402
from specmon.spec import load_spec  # noqa: E402
from specmon.approach import qnh_datum  # noqa: E402

FLIGHTS = ROOT.parent / "shared" / "flights" / "opensky"
QNH = 1028.0
VSO = 60.0


def load_flights() -> list[pd.DataFrame]:
    out = []
    for path in sorted(glob.glob(str(FLIGHTS / "*.csv"))):
        d = pd.read_csv(path, dtype={"icao24": str, "callsign": str})
        stamps = pd.to_datetime(d["timestamp"], utc=True)
        d["t"] = (stamps - pd.Timestamp(0, tz="UTC")).dt.total_seconds()
        # the last 10 minutes of each track (FHMAC's ~hour-long local flight would otherwise
        # make the mean length, and so the number in the air at once, meaningless)
        d = d[d["t"] >= d["t"].iloc[-1] - 600.0].reset_index(drop=True)
        d["t"] -= d["t"].iloc[0]
        out.append(d)
    return out


def build_feed(flights, n_aircraft: int, minutes: float, seed: int = 1) -> list[str]:
    """SBS lines of enough shifted copies that about ``n_aircraft`` fly at any time."""
    rnd = random.Random(seed)
    mean_len = float(np.mean([d["t"].iloc[-1] for d in flights]))
    span = minutes * 60.0
    # every copy starts inside the feed (none cut mid-approach at its start); about n_aircraft
    # fly at once once the first ones have had time to land (after one mean flight length)
    copies = int(n_aircraft * span / mean_len)
    t0 = 1_700_000_000.0
    msgs = []
    for k in range(copies):
        d = flights[k % len(flights)]
        start = rnd.uniform(0.0, span)
        dlat, dlon = rnd.uniform(-3e-4, 3e-4), rnd.uniform(-3e-4, 3e-4)
        icao = f"{k + 0x100000:06x}"
        call = f"{str(d['callsign'].iloc[0])[:4]}{k % 10000:04d}"
        for i, row in enumerate(d.itertuples(index=False)):
            t = t0 + start + row.t
            if not (t0 <= t <= t0 + span):
                continue

            def val(v):
                return None if pd.isna(v) else float(v)

            for m in state_vector_messages(
                    t, icao, callsign=call, lat=None if pd.isna(row.latitude) else row.latitude + dlat,
                    lon=None if pd.isna(row.longitude) else row.longitude + dlon, altitude_ft=val(row.altitude),
                    groundspeed_kt=val(row.groundspeed), track_deg=val(row.track),
                    vertical_rate_fpm=val(row.vertical_rate), onground=bool(row.onground),
                    squawk=None if pd.isna(row.squawk) else f"{int(row.squawk):04d}", identify=i % 10 == 0):
                msgs.append((t, m))
    msgs.sort(key=lambda tm: tm[0])
    return [format_msg(m) for _, m in msgs]


def rss_mb() -> float:
    with open("/proc/self/statm") as fh:
        return int(fh.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--aircraft", type=int, default=200)
    ap.add_argument("--minutes", type=float, default=15.0)
    ap.add_argument("--no-reports", action="store_true", help="skip the offline report per completed approach")
    ap.add_argument("--no-cross-check", action="store_true", help="without the ADS-B cross-check (specmon.crosscheck)")
    ap.add_argument("--tracemalloc", action="store_true", help="also trace Python allocations (slower: use for "
                    "the memory figure, not the timing)")
    args = ap.parse_args()

    flights = load_flights()
    t_build = time.perf_counter()
    lines = build_feed(flights, args.aircraft, args.minutes)
    t_build = time.perf_counter() - t_build

    spec = load_spec("paper")
    values = spec.values()
    values["V_so"] = VSO
    cfg = LiveConfig(spec=spec, values=values, runways=RunwayDatabase.bundled().airport("LFPG"),
                     datum=qnh_datum(QNH), vanish_after_s=60.0,
                     cross_check=not args.no_cross_check)  # as `specmon live sbs://` runs it
    session = LiveSession(cfg)
    asm = SampleAssembler(forget_after_s=120.0)
    opts = CheckOptions(spec=spec, vso_mps=VSO, qnh_hpa=QNH)

    if args.tracemalloc:
        import gc
        import tracemalloc

        tracemalloc.start()
    traced = []
    per_msg = np.empty(len(lines), dtype=np.int64)
    cpu0 = time.thread_time()
    report_ns = 0
    n_reports = report_errors = 0
    processed = malformed = 0
    established = 0
    concurrent = []  # (feed time, aircraft heard recently, monitors in progress, rss)
    rss0 = rss_mb()
    rss_peak = rss0
    window_heard: dict[str, float] = {}
    clock = time.perf_counter_ns
    for i, line in enumerate(lines):
        a = clock()
        try:
            msg = parse_line(line)
        except ValueError:
            malformed += 1
            msg = None
        events = []
        if msg is not None:
            got = asm.add(msg)
            if got is not None:
                events = session.add(*got)
        if i % 200 == 0:  # as the CLI: staleness and forgetting every 200 messages
            events += session.tick(session.clock)
            asm.forget(session.clock)
        b = clock()
        per_msg[i] = b - a
        processed += 1
        for e in events:
            if isinstance(e, Established):
                established += 1
            elif isinstance(e, Completed) and not args.no_reports:
                c = clock()
                trace = e.trace("bench", "sbs", "pressure")
                try:
                    check_trace(trace, replace(opts, runway=e.runway) if e.runway else opts)
                    n_reports += 1
                except InputError as exc:
                    report_errors += 1
                    if os.environ.get("BENCH_VERBOSE"):
                        print(f"  {e.label} {e.reason}: {exc} samples={len(e.samples)} {e.counters} t={e.samples['time'].min() - 1.7e9:.0f}..{e.samples['time'].max() - 1.7e9:.0f} n_v={len(e.verdicts)}", file=sys.stderr)
                report_ns += clock() - c
        if msg is not None:
            window_heard[msg.icao24] = msg.time
        if args.tracemalloc and i in (len(lines) // 4, len(lines) // 2, 3 * len(lines) // 4, len(lines) - 1):
            gc.collect()
            traced.append(tracemalloc.get_traced_memory()[0] / 2**20)
        if i % 20000 == 0:
            now = session.clock
            heard = sum(1 for t in window_heard.values() if now - t <= 30.0)
            window_heard = {k: t for k, t in window_heard.items() if now - t <= 30.0}
            r = rss_mb()
            rss_peak = max(rss_peak, r)
            held = sum(len(t.history) + len(t.approach) for t in session.tracks.values())
            concurrent.append((now, heard, len(session.in_progress()), len(session.tracks), r, held))
    cpu = time.thread_time() - cpu0
    closing = session.close()
    us = per_msg / 1e3
    steady = [c for c in concurrent if c[0] - concurrent[0][0] > 600.0] or concurrent[len(concurrent) // 2:]
    print(f"feed: {len(lines)} SBS lines, {args.minutes:g} min of feed time, built in {t_build:.1f} s "
          f"from {len(flights)} real OpenSky flights")
    print(f"aircraft in the feed at once (heard in the last 30 s): mean {np.mean([c[1] for c in steady]):.0f}, "
          f"max {max(c[1] for c in concurrent)}")
    print(f"monitors in progress at once: mean {np.mean([c[2] for c in steady]):.1f}, "
          f"max {max(c[2] for c in concurrent)}; approaches established {established}, "
          f"completed {session.counters['completed'] - len(closing)} (+{len(closing)} closed at the end)")
    print(f"per message, monitor path (parse + assemble + session): mean {us.mean():.1f} µs, "
          f"p50 {np.percentile(us, 50):.1f} µs, p99 {np.percentile(us, 99):.1f} µs, max {us.max() / 1e3:.1f} ms")
    print(f"CPU time of this thread over the whole loop (not disturbed by other processes on the machine): "
          f"{cpu:.1f} s = {cpu / len(lines) * 1e6:.1f} µs per message, reports included")
    print("(steady state: after the first 10 min of feed time, once about as many land as start)")
    if not args.no_reports:
        total = (per_msg.sum() + report_ns) / len(lines) / 1e3
        print(f"offline report per completed approach: {n_reports} reports (+{report_errors} not judgeable), "
              f"{report_ns / max(n_reports + report_errors, 1) / 1e6:.1f} ms each; per message with reports "
              f"amortised: mean {total:.1f} µs")
    print(f"messages in {len(lines)}, processed {processed}, malformed {malformed}, dropped by the monitor "
          f"{len(lines) - processed}")
    print(f"RSS: {rss0:.0f} MB before the feed, peak {rss_peak:.0f} MB, first quarter "
          f"{concurrent[len(concurrent) // 4][4]:.0f} MB, last {concurrent[-1][4]:.0f} MB; tracked aircraft "
          f"at the end {len(session.tracks)} (assembler {len(asm.aircraft)})")
    if traced:
        print("Python memory traced (tracemalloc) at 1/4, 1/2, 3/4 and the end of the feed: "
              + ", ".join(f"{m:.1f} MB" for m in traced))
    print(f"samples held by the session (all aircraft): first quarter {concurrent[len(concurrent) // 4][5]}, "
          f"max {max(c[5] for c in concurrent)}, last {concurrent[-1][5]}")
    print(f"target: mean < 1000 µs per message -> {'met' if us.mean() < 1000 else 'NOT met'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
