"""``specmon live``: verdicts while the approach is flown, from a MAVLink link or an SBS-1 feed."""

from __future__ import annotations

import argparse
import math
import time
from dataclasses import replace
from pathlib import Path

from .. import signals as S
from ..errors import InputError
from ..verdict import VSO_UNKNOWN
from .common import add_judging_options, options_from_args

HELP = "monitor approaches live: a MAVLink link (udp:, tcp:, serial:) or an SBS-1 ADS-B feed (sbs://)"

DESCRIPTION = """\
Monitor final approaches as they are flown.

MAVLink (udp:HOST:PORT listens, tcp:HOST:PORT connects, serial:DEVICE[:BAUD], or any
pymavlink connection string; bound to 127.0.0.1 unless you write another address): one
monitor per vehicle, started when it is established on the runway (--runway, or detected
among the runways near its position). The raw stream is recorded to a .tlog as it arrives
(flushed every second); `specmon check` of that file gives the same verdicts.

SBS-1 (sbs://HOST:PORT, the BaseStation feed dump1090 and readsb serve on port 30003):
every aircraft approaching --airport at once, one monitor per aircraft, a table of the
approaches in progress and a report per completed approach (--out-dir).

Each verdict is printed when it is decided (which specification, when, x and h, by how
much). A link silent longer than the maximum gap makes the undecided verdicts unknown,
never satisfied. At the end of each approach (and on Ctrl-C) the offline checker's full
report of the recorded samples is printed; --json/--html/--junit write it.
"""

EPILOG = """\
examples:
  specmon live udp:127.0.0.1:14550 --runway-file strip.toml --vso 8m/s --alert
  specmon live tcp:127.0.0.1:5760 --runway KARB/06 --aircraft BE58 --html approach.html
  specmon live sbs://127.0.0.1:30003 --airport LFPG --qnh 1028 --vso 110kt --out-dir reports/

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
    g.add_argument("--record", metavar="FILE", help="record the raw stream here (default: "
                   "specmon-live-YYYYmmdd-HHMMSS.tlog, or .sbs for a feed)")
    g.add_argument("--no-record", action="store_true", help="do not record the stream")
    g.add_argument("--alert", action="store_true", help="send a MAVLink STATUSTEXT to the ground station when a "
                   "specification is violated")
    g.add_argument("--dialect", default="ardupilotmega", help="MAVLink dialect (default ardupilotmega)")
    g.add_argument("--sysid", type=int, help="only this MAVLink system")
    g.add_argument("--stale-after", type=float, default=2.0, metavar="S",
                   help="show a link as stale after S seconds of silence (default 2)")
    g.add_argument("--vanish-after", type=float, default=60.0, metavar="S",
                   help="close the monitor of an aircraft not heard for S seconds (default 60)")
    g.add_argument("--duration", type=float, metavar="S", help="stop after S seconds (scripts, tests)")
    g.add_argument("--once", action="store_true", help="stop after the first completed approach")
    g.add_argument("--plain", action="store_true", help="plain status lines even on a terminal")
    out = p.add_argument_group("reports")
    out.add_argument("--json", metavar="FILE", help="write the JSON report of the approaches judged")
    out.add_argument("--html", metavar="FILE", help="write the HTML report")
    out.add_argument("--junit", metavar="FILE", help="write JUnit XML")
    out.add_argument("--out-dir", metavar="DIR", help="one JSON (and with --html, HTML) report per completed "
                     "approach in DIR")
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
            "unresolved", 0.0, math.inf, "ADS-B altitude is pressure altitude and no --qnh was given (the report "
            "at the end estimates the datum from the touchdown)")
    runways = []
    if opts.runway is None and args.airport:
        runways = [r for r in RunwayDatabase.bundled().airport(args.airport)
                   if not r.closed and not math.isnan(r.heading_deg)]
        if not runways:
            raise InputError(f"airport {args.airport!r} is not in the runway database", "--airport")
    return LiveConfig(spec=spec, values=values, unavailable=unavailable, runway=opts.runway, runways=runways,
                      datum=datum, gate_height_m=opts.gate_height_m, from_x_m=opts.from_x, wind=opts.wind,
                      max_gap_s=opts.max_gap_s, stale_after_s=args.stale_after, vanish_after_s=args.vanish_after)


def default_record_path(suffix: str) -> str:
    return time.strftime(f"specmon-live-%Y%m%d-%H%M%S{suffix}", time.gmtime())


# --- output ---------------------------------------------------------------------------------
class Output:
    """Verdict changes as lines; a status line (rich Live on a terminal, plain lines otherwise)."""

    def __init__(self, quiet: bool, plain: bool):
        from rich.console import Console

        self.console = Console(highlight=False)
        self.quiet = quiet
        self.live = None
        self._last_plain = 0.0
        if not quiet and not plain and self.console.is_terminal:
            from rich.live import Live

            self.live = Live(console=self.console, refresh_per_second=4, transient=True)
            self.live.start()

    def line(self, text: str) -> None:
        self.console.print(text, markup=False, soft_wrap=True)

    def status(self, renderable_or_text, plain_text: str) -> None:
        if self.quiet:
            return
        if self.live is not None:
            self.live.update(renderable_or_text)
        elif time.monotonic() - self._last_plain >= 2.0:
            self._last_plain = time.monotonic()
            self.line(plain_text)

    def stop(self) -> None:
        if self.live is not None:
            self.live.stop()
            self.live = None


def describe_event(e, label: str) -> str | None:
    from ..live import Completed, Established, Resumed, Stale, VerdictChange
    from ..report.common import display_id

    stamp = time.strftime("%H:%M:%S", time.gmtime(e.t)) if e.t > 1e8 else f"t={e.t:.1f}s"
    if isinstance(e, VerdictChange):
        by = "" if e.margin is None or not math.isfinite(e.margin) else f", margin {e.margin:+.2f}"
        return (f"{stamp} {label}: {display_id(e.spec_id)} {e.name} {e.new.upper()} at x={e.x:.0f} m, "
                f"h={e.h:.1f} m{by} (robustness in [{_n(e.lower)}, {_n(e.upper)}])")
    if isinstance(e, Established):
        return f"{stamp} {label}: established on {e.runway.name} at x={e.x:.0f} m, h={e.h:.0f} m"
    if isinstance(e, Stale):
        what = "undecided verdicts now unknown (gap)" if e.gap_marked else "stale"
        return f"{stamp} {label}: no data for {e.silence_s:.1f} s: {what}"
    if isinstance(e, Resumed):
        return f"{stamp} {label}: data again after {e.silence_s:.1f} s"
    if isinstance(e, Completed):
        rw = e.runway.name if e.runway else "?"
        return f"{stamp} {label}: approach to {rw} ended ({e.reason})"
    return None


def _n(v) -> str:
    return "—" if v is None or not math.isfinite(v) else f"{v:+.2f}"


def status_text(session) -> str:
    from ..live import summarise

    parts = []
    for tr in session.in_progress():
        x, _, h = tr.last_frame
        stale = " STALE" if tr.stale else ""
        parts.append(f"{tr.label} {tr.runway.name if tr.runway else '?'} x={x:.0f} h={h:.0f} "
                     f"{summarise(tr.states)}{stale}")
    return "; ".join(parts) if parts else f"waiting: {len(session.tracks)} aircraft heard, none established"


def status_table(session):
    from rich.table import Table

    from ..live import SATISFIED, VIOLATED
    from ..report.common import display_id

    table = Table(title="approaches in progress", expand=False, min_width=72)
    for col in ("aircraft", "runway", "x m", "h m", "verdicts", "link"):
        table.add_column(col)
    style = {SATISFIED: "green", VIOLATED: "bold red"}
    for tr in session.in_progress():
        x, _, h = tr.last_frame
        marks = " ".join(f"[{style.get(st[0], 'yellow')}]{display_id(sid)}[/]" for sid, st in tr.states.items())
        table.add_row(tr.label, tr.runway.name if tr.runway else "?", f"{x:.0f}", f"{h:.0f}", marks,
                      "[red]stale[/]" if tr.stale else "ok")
    table.caption = f"{len(session.tracks)} aircraft heard · {session.counters['completed']} approaches done"
    return table


# --- the report at the end of an approach ---------------------------------------------------
def judge_completed(done, trace, opts, args, results: list, output: Output, index: int) -> None:
    """The offline checker on the recorded samples of one approach; report and keep it."""
    from ..check import check_trace
    from ..report.terminal import render_flight
    from ..result import FlightResult

    if len(trace) < 3:
        output.line(f"{done.label}: too few samples recorded to judge ({len(trace)})")
        return
    o = replace(opts, runway=done.runway, runway_source=opts.runway_source or
                f"established live on {done.runway.name}") if done.runway is not None else opts
    try:
        result = check_trace(trace, o)
    except InputError as exc:
        result = FlightResult(trace.source, done.label, trace.format, dict(done.aircraft), error=exc.one_line())
    results.append(result)
    if not args.quiet:
        render_flight(result, output.console)
    if args.out_dir:
        from ..report.json_report import write_json

        out = Path(args.out_dir)
        out.mkdir(parents=True, exist_ok=True)
        stem = f"{index:04d}-{_safe(done.label)}"
        write_json(result, out / f"{stem}.json", opts.spec)
        if args.html:
            from ..report.html import write_html

            write_html(result, out / f"{stem}.html", opts.spec)


def judge_recording(record: str, args, opts, results: list, output: Output) -> None:
    from specmon.adapters import mavlink_log

    from ..check import check_trace
    from ..report.terminal import render_flight
    from ..result import FlightResult

    try:
        traces = mavlink_log.read(record, dialect=args.dialect)
    except InputError as exc:
        output.line(f"recording: {exc.one_line()}")
        return
    for trace in traces:
        if args.sysid is not None and trace.aircraft.get("sysid") != args.sysid:
            continue
        try:
            result = check_trace(trace, opts)
        except InputError as exc:
            result = FlightResult(record, trace.label, "tlog", dict(trace.aircraft), error=exc.one_line())
        results.append(result)
        if result.error:
            output.line(f"recording: {result.error}")
        elif not args.quiet:
            render_flight(result, output.console)


def _safe(text: str) -> str:
    return "".join(c if c.isalnum() or c in "-_" else "_" for c in text)[:40] or "aircraft"


def write_reports(results: list, args, spec) -> None:
    if not results:
        return
    if args.json:
        from ..report.json_report import write_json

        write_json(results, args.json, spec)
    if args.html and not args.out_dir:
        from ..report.html import write_html

        write_html(results, args.html, spec)
    if args.junit:
        from ..report.junit import write_junit

        write_junit(results, args.junit)


# --- the two sources ------------------------------------------------------------------------
def run(args) -> int:
    opts = options_from_args(args)
    if args.source.startswith("sbs:"):
        return run_sbs(args, opts)
    return run_mavlink(args, opts)


def _handle(events, session, output: Output, labels, on_violation, on_completed) -> None:
    from ..live import Completed, VerdictChange

    for e in events:
        text = describe_event(e, getattr(e, "label", None) or labels(e.key))
        if text and (not output.quiet or isinstance(e, VerdictChange)):
            output.line(text)
        if isinstance(e, VerdictChange) and e.new == "violated":
            on_violation(e)
        if isinstance(e, Completed):
            on_completed(e)


def run_mavlink(args, opts) -> int:
    from specmon.adapters.live_mavlink import MavlinkLink
    from specmon.adapters import mavlink_log

    from ..live import LiveSession
    from ..runways import RunwayDatabase
    from ..trace import Trace

    cfg = live_config(args, opts, alt_datum="msl")
    record = None if args.no_record else (args.record or default_record_path(".tlog"))
    link = MavlinkLink(args.source, record=record, dialect=args.dialect)
    session = LiveSession(cfg)
    output = Output(args.quiet, args.plain)
    results: list = []
    auto = cfg.runway is None and not cfg.runways
    last_detect = -math.inf
    completed = 0

    def on_violation(e):
        if args.alert:
            # STATUSTEXT is 50 ASCII characters: the spec id, not the Greek letter
            link.send_statustext(f"specmon: {e.spec_id} {e.name} violated x={e.x:.0f} h={e.h:.0f}")

    def on_completed(e):
        nonlocal completed
        completed += 1
        if record:
            link.recorder.flush()
            traces = [t for t in mavlink_log.read(record, dialect=args.dialect)
                      if str(t.aircraft.get("sysid")) == e.key.split()[-1]]
            trace = traces[0] if traces else e.trace(record, "tlog", "msl")
        else:
            trace = Trace(e.samples, source=args.source, format="mavlink live", aircraft=e.aircraft, alt_datum="msl")
        judge_completed(e, trace, opts, args, results, output, completed)

    start = time.monotonic()
    if not args.quiet:
        where = f", recording to {record}" if record else ""
        output.line(f"listening on {link.device}{where}")
    try:
        for item in link.samples(timeout=0.2):
            now = time.time()
            events = []
            if isinstance(item, tuple):
                sid, sample = item
                if args.sysid is not None and sid != args.sysid:
                    continue
                if auto and now - last_detect > 30.0:
                    # automatic detection: the runways near the vehicle, judged by the offline cone and gate
                    last_detect = now
                    near = [r for r in RunwayDatabase.bundled().near(sample[S.LAT], sample[S.LON], 30_000.0)
                            if not r.closed and not math.isnan(r.heading_deg)]
                    session.set_runways(near)
                info = {"sysid": sid, **link.systems[sid].heartbeat}
                events = session.add(f"sysid {sid}", sample, info)
            events += session.tick(now)
            _handle(events, session, output, lambda k: k, on_violation, on_completed)
            output.status(status_table(session), f"{time.strftime('%H:%M:%S')} {status_text(session)} | "
                          f"{link.stats.packets} packets, {link.stats.bad_data} malformed, {link.stats.lost} lost")
            if (args.once and completed) or (args.duration and time.monotonic() - start > args.duration):
                break
    except KeyboardInterrupt:
        pass
    finally:
        try:
            _handle(session.close(), session, output, lambda k: k, on_violation, on_completed)
        finally:
            output.stop()
            link.close()
    if not completed and record and link.stats.positions:
        # nothing was established live (no runway near, or stopped early): the offline checker
        # still reports on everything the link said
        judge_recording(record, args, opts, results, output)
    st = link.stats
    output.line(f"link: {st.packets} packets ({st.positions} positions), {st.bad_data} malformed skipped, "
                f"{st.lost} lost, {st.duplicates} duplicated, {st.reordered} reordered, {st.restarts} sender restarts"
                + (f"; recorded to {record}" if record else ""))
    write_reports(results, args, opts.spec)
    return 1 if any(r.violated for r in results) else 0


def run_sbs(args, opts) -> int:
    from specmon.adapters.sbs import SampleAssembler, SbsError, SbsFeed, parse_line

    from ..live import LiveSession

    if opts.runway is None and not args.airport:
        raise InputError("an SBS feed needs --airport ICAO (or --runway AIRPORT/IDENT)", args.source)
    if args.alert:
        raise InputError("--alert sends MAVLink STATUSTEXT: it needs a MAVLink link, not an SBS feed", "--alert")
    cfg = live_config(args, opts, alt_datum="pressure")
    feed = SbsFeed(args.source)
    assembler = SampleAssembler(forget_after_s=max(args.vanish_after * 2, 120.0))
    session = LiveSession(cfg)
    output = Output(args.quiet, args.plain)
    record = None if args.no_record else (args.record or default_record_path(".sbs"))
    rec = open(record, "a", encoding="ascii", errors="replace") if record else None
    results: list = []
    completed = 0
    last_flush = time.monotonic()
    last_line_wall = time.monotonic()

    def label(key):
        ac = assembler.aircraft.get(key)
        return (ac.callsign or key) if ac else key

    def on_completed(e):
        nonlocal completed
        completed += 1
        trace = e.trace(f"{args.source} {e.label}", "sbs", "pressure")
        judge_completed(e, trace, opts, args, results, output, completed)

    start = time.monotonic()
    if not args.quiet:
        output.line(f"reading {args.source}" + (f", recording to {record}" if record else ""))
    try:
        for item in feed.lines(timeout=0.5):
            events = []
            if item is not None:
                _, line = item
                last_line_wall = time.monotonic()
                if rec is not None:
                    rec.write(line + "\n")
                try:
                    msg = parse_line(line)
                except SbsError:
                    feed.stats.malformed += 1
                    msg = None
                if msg is not None:
                    feed.stats.messages += 1
                    got = assembler.add(msg, time.time())
                    if got is not None:
                        events = session.add(*got)
                elif line.strip():
                    feed.stats.other += 1
                if session.counters["samples"] % 200 == 0:
                    events += session.tick(session.clock)
                    assembler.forget(session.clock)
            else:
                # the feed is silent: its clock goes on with the wall clock
                events = session.tick(session.clock + (time.monotonic() - last_line_wall))
            _handle(events, session, output, label, lambda e: None, on_completed)
            if rec is not None and time.monotonic() - last_flush >= 1.0:
                rec.flush()
                last_flush = time.monotonic()
            output.status(status_table(session), f"{status_text(session)} | {feed.stats.messages} messages, "
                          f"{feed.stats.malformed} malformed")
            if (args.once and completed) or (args.duration and time.monotonic() - start > args.duration):
                break
    except KeyboardInterrupt:
        pass
    finally:
        try:
            _handle(session.close(), session, output, label, lambda e: None, on_completed)
        finally:
            output.stop()
            feed.close()
            if rec is not None:
                rec.close()
    st = feed.stats
    output.line(f"feed: {st.lines} lines, {st.messages} messages, {st.malformed} malformed skipped, "
                f"{st.reconnects} reconnects; {session.counters['established']} approaches established, "
                f"{completed} judged")
    write_reports(results, args, opts.spec)
    return 1 if any(r.violated for r in results) else 0
