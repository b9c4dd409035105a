"""``specmon live``: verdicts while the approach is flown, from a MAVLink link or an SBS-1 feed.

Argument parsing, then one call: :class:`specmon.live_run.LiveRun` over the source
(:class:`specmon.adapters.live_mavlink.MavlinkSource` or :class:`specmon.adapters.sbs.SbsSource`),
and the reports by the one report writer.
"""

from __future__ import annotations

import argparse
import logging
import math
import os
import time
from pathlib import Path

from ..errors import InputError
from ..verdict import VSO_UNKNOWN
from .common import add_judging_options, add_report_options, options_from_args, report_files

HELP = "monitor approaches live: a MAVLink link (udp:, tcp:, serial:) or an SBS-1 ADS-B feed (sbs://)"

DESCRIPTION = """\
Monitor final approaches as they are flown.

MAVLink (udp:HOST:PORT listens, tcp:HOST:PORT connects, serial:DEVICE[:BAUD], or any
pymavlink connection string; bound to 127.0.0.1 unless you write another address): one
monitor per vehicle, started when it is established on the runway (--runway, or detected
among the runways near its position). Samples are on the vehicle's own clock
(time_boot_ms), so SITL with a speed-up or a tlog played back fast is judged as flown. Every
valid packet is recorded to a .tlog as it arrives (flushed every second); over UDP each
datagram is parsed on its own, so junk costs only itself.

SBS-1 (sbs://HOST:PORT, the BaseStation feed dump1090 and readsb serve on port 30003):
every aircraft approaching --airport at once, one monitor per aircraft, a table of the
approaches in progress. Without --qnh, heights above the threshold come from a datum the
aircraft that already landed fixed (at least two, as `specmon check` lends datums in a
fleet); until then Φ5 and Φ stay undecided and the window is gated by distance, and the
established line says so.

Each verdict is printed when it is decided (which specification, when, x and h, by how
much), once the aircraft is seen descending on a glide path: until then they are held (a
level pass or a climb along the runway's axis is no approach, as offline), and an end that
finds no approach after all says the verdicts shown are withdrawn. SBS-1 samples are
cross-checked as `specmon check` cross-checks ADS-B (a track or speed value that its
neighbours and the positions contradict is replaced, never a verdict): each is judged four
to seven samples late. A silence longer than the maximum gap is shown at once; it makes the verdicts
unknown where the samples' own times show a gap, never satisfied. At the end of each
approach the offline checker's report of the recording is printed (`specmon check` of the
recording gives the same); --json/--html/--junit write them all at the end, --out-dir one
per approach. Ctrl-C (SIGINT), SIGTERM and SIGHUP end the session the same way: open approaches
judged, the recording flushed, the reports written.
"""

EPILOG = """\
examples:
  specmon live udp:127.0.0.1:14550 --runway-file strip.toml --vso 8m/s --alert
  specmon live tcp:127.0.0.1:5760 --runway KARB/06 --aircraft BE58 --html approach.html
  specmon live sbs://127.0.0.1:30003 --airport LFPG --qnh 1028 --vso 110kt --out-dir reports/
  specmon live sbs://127.0.0.1:30003 --airport LFPG --aircraft A320 --log live.log --record-dir /var/lib/specmon

recordings: --record FILE, else a new file in --record-dir (default: $SPECMON_RECORDINGS, else
$XDG_DATA_HOME/specmon/recordings, else ~/.local/share/specmon/recordings); `specmon check` reads
both .tlog and .sbs recordings.

exit status: 0 nothing violated, 1 a specification violated, 2 bad input or usage
"""


def add_parser(sub) -> argparse.ArgumentParser:
    p = sub.add_parser("live", help=HELP, description=DESCRIPTION, epilog=EPILOG,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("source", metavar="CONNECTION", help="udp:HOST:PORT, tcp:HOST:PORT, serial:DEV[:BAUD], "
                   "udpout:, tcpin:, … (MAVLink) or sbs://HOST[:PORT] (SBS-1 BaseStation)")
    add_judging_options(p)
    g = p.add_argument_group("live")
    g.add_argument("--airport", metavar="ICAO", help="monitor every aircraft approaching this airport's runways")
    g.add_argument("--record", metavar="FILE", help="record the raw stream to FILE (appended to if it exists)")
    g.add_argument("--record-dir", metavar="DIR", help="folder of the recordings named specmon-live-DATE-TIME.tlog "
                   "(or .sbs) when --record is not given (default: see below)")
    g.add_argument("--no-record", action="store_true", help="do not record the stream (the reports are then made "
                   "from the samples the session kept)")
    g.add_argument("--alert", action="store_true", help="send a MAVLink STATUSTEXT to the ground station when a "
                   "specification is violated")
    g.add_argument("--dialect", default="ardupilotmega", help="MAVLink dialect (default ardupilotmega)")
    g.add_argument("--sysid", type=int, help="only this MAVLink system")
    g.add_argument("--stale-after", type=float, default=2.0, metavar="S",
                   help="show a link as stale after S seconds of silence (default 2)")
    g.add_argument("--vanish-after", type=float, default=60.0, metavar="S",
                   help="close the monitor of an aircraft not heard for S seconds (default 60)")
    g.add_argument("--duration", type=float, metavar="S", help="stop after S seconds (scripts, tests)")
    g.add_argument("--once", action="store_true", help="stop after the first judged approach")
    g.add_argument("--plain", action="store_true", help="plain status lines even on a terminal")
    g.add_argument("--log", metavar="FILE", help="also log what the session does (connection, establishments, "
                   "verdicts, gaps, reports, recording) to FILE, with times")
    out = p.add_argument_group("reports")
    add_report_options(out)
    out.add_argument("--out-dir", metavar="DIR", help="one JSON (and with --html, HTML) report per judged "
                     "approach in DIR, as it is judged")
    out.add_argument("--quiet", "-q", action="store_true", help="print only verdict changes and errors")
    return p


# --- configuration --------------------------------------------------------------------------
def live_config(args, opts, alt_datum: str):
    """LiveConfig from the command line, with V_so and the datum as the offline check has them."""
    from ..approach import qnh_datum
    from ..live import MSL, LiveConfig
    from ..runways import RunwayDatabase
    from ..trace import Datum

    spec = opts.spec
    values = spec.values(opts.overrides)
    unavailable: dict[str, str] = {}
    vso = opts.vso_mps if opts.vso_mps is not None else opts.overrides.get(  # --set V_so wins over a profile
        "V_so", opts.aircraft.vso_mps if opts.aircraft else None)
    if vso is not None:
        values["V_so"] = vso
    elif "V_so" in spec.parameters and "V_so" not in values:
        unavailable["V_so"] = VSO_UNKNOWN
    datum = MSL
    if alt_datum == "pressure":
        datum = qnh_datum(opts.qnh_hpa) if opts.qnh_hpa is not None else Datum(
            "unresolved", 0.0, math.inf, "ADS-B altitude is pressure altitude, no --qnh was given and no "
            "landed aircraft has lent a datum yet")
    runways = []
    if opts.runway is None and args.airport:
        runways = [r for r in RunwayDatabase.bundled().airport(args.airport)
                   if not r.closed and not math.isnan(r.heading_deg)]
        if not runways:
            raise InputError(f"airport {args.airport!r} is not in the runway database", "--airport")
    return LiveConfig(spec=spec, values=values, unavailable=unavailable, runway=opts.runway, runways=runways,
                      datum=datum, gate_height_m=opts.gate_height_m, from_x_m=opts.from_x, wind=opts.wind,
                      max_gap_s=opts.max_gap_s, stale_after_s=args.stale_after, vanish_after_s=args.vanish_after,
                      cross_check=alt_datum == "pressure")  # ADS-B (SBS): cross-checked as offline


def recordings_dir(given: str | None = None) -> Path:
    """Where recordings go without --record: their own folder, not the current directory."""
    if given:
        return Path(given)
    if os.environ.get("SPECMON_RECORDINGS"):
        return Path(os.environ["SPECMON_RECORDINGS"])
    base = os.environ.get("XDG_DATA_HOME") or os.path.join(os.path.expanduser("~"), ".local", "share")
    return Path(base) / "specmon" / "recordings"


def record_path(args, suffix: str) -> str | None:
    if args.no_record:
        return None
    if args.record:
        return args.record
    folder = recordings_dir(args.record_dir)
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"cannot make the recordings folder: {exc.strerror or exc}", str(folder)) from None
    return str(folder / time.strftime(f"specmon-live-%Y%m%d-%H%M%S{suffix}", time.gmtime()))


def log_to(path: str | None) -> logging.Handler | None:
    """The session's log (logger ``specmon``) to ``path``, with times; None without --log."""
    if not path:
        return None
    try:
        handler = logging.FileHandler(path, encoding="utf-8")
    except OSError as exc:
        raise InputError(f"cannot write the log: {exc.strerror or exc}", "--log", path) from None
    handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(name)s: %(message)s"))
    log = logging.getLogger("specmon")
    log.addHandler(handler)
    log.setLevel(logging.INFO)
    return handler


# --- the command ----------------------------------------------------------------------------
def run(args) -> int:
    from ..live import LiveSession
    from ..live_run import LiveRun, RunOptions
    from ..report.live_terminal import LiveDisplay
    from ..report.writer import ReportFiles, write_reports

    opts = options_from_args(args)
    sbs = args.source.startswith("sbs:")
    if sbs and opts.runway is None and not args.airport:
        raise InputError("an SBS feed needs --airport ICAO (or --runway AIRPORT/IDENT)", args.source)
    if sbs and args.alert:
        raise InputError("--alert sends MAVLink STATUSTEXT: it needs a MAVLink link, not an SBS feed", "--alert")
    cfg = live_config(args, opts, alt_datum="pressure" if sbs else "msl")
    record = record_path(args, ".sbs" if sbs else ".tlog")
    handler = log_to(args.log)
    try:
        if sbs:
            from specmon.adapters.sbs import SbsSource

            source = SbsSource(args.source, record=record, forget_after_s=max(args.vanish_after * 2, 120.0))
        else:
            from specmon.adapters.live_mavlink import MavlinkSource

            source = MavlinkSource(args.source, record=record, dialect=args.dialect, sysid=args.sysid)
        options = RunOptions(once=args.once, duration_s=args.duration, alert=args.alert, out_dir=args.out_dir,
                             html_per_approach=bool(args.html and args.out_dir),
                             auto_runways=not sbs and cfg.runway is None and not cfg.runways)
        results = LiveRun(source, LiveSession(cfg), opts, LiveDisplay(args.quiet, args.plain), options).run()
        files = report_files(args)
        if args.out_dir:  # --html went into the folder, one page per approach
            files = ReportFiles(json=files.json, junit=files.junit)
        if results:
            write_reports(results, files, opts.spec)
    finally:
        if handler is not None:
            logging.getLogger("specmon").removeHandler(handler)
            handler.close()
    return 1 if any(r.violated for r in results) else 0
