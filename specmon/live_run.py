"""Running a live session: one loop over any source of samples, from samples to reports.

    source -> LiveSession (online verdicts, sample by sample) -> each event on the display and
    in the log -> at the end of each approach, the offline checker on what the source recorded
    -> the results, for the one report writer (:mod:`specmon.report.writer`)

The loop is the same for every source.  A source (:class:`SampleSource`; the MAVLink link and
the SBS-1 feed of :mod:`specmon.adapters`) says what arrived, what time it is on its own clock
(the vehicle's, the feed's), and what it recorded.  Each approach is reported once, from the
recording read back by the offline reader, so that `specmon check` of the recording gives the
same report; one aircraft whose recording cannot be read is reported from the samples the
session kept, and never ends the session.  SIGTERM and SIGHUP (systemd, docker, ``timeout``)
end it as Ctrl-C does (:func:`stopping_on_signals`): every open approach is closed and judged,
the recording flushed, the reports written.
"""

from __future__ import annotations

import contextlib
import logging
import math
import signal
import threading
import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Iterator, Protocol

from . import signals as S
from .checker import CheckOptions, check_trace
from .errors import InputError
from .live import Completed, Established, Event, LiveSession, VerdictChange
from .result import FlightResult
from .runways import RunwayDatabase
from .trace import Trace
from .verdict import VIOLATED

LOG = logging.getLogger("specmon.live")
# a library's logger: silent unless the application gives it a handler (specmon live --log FILE),
# never Python's last-resort handler on stderr (which would print each violation twice)
logging.getLogger("specmon").addHandler(logging.NullHandler())
AUTO_RUNWAY_EVERY_S = 30.0  # automatic runway detection: the runways near the vehicle, this often
AUTO_RUNWAY_RADIUS_M = 30_000.0
TICK_EVERY_S = 0.1  # staleness is checked this often on the source's clock (and whenever it is idle)


@dataclass
class Arrival:
    """One geodetic sample of one aircraft, as a source delivers it."""

    key: str  # "sysid 1", an icao24
    sample: dict
    aircraft: dict  # what is known of the aircraft (callsign, icao24, sysid, type)


class SampleSource(Protocol):
    """What the live loop needs of a source."""

    name: str  # what is read, for the screen and the log
    alt_datum: str  # the altitude datum of its samples: "msl" or "pressure"
    recording: Path | None  # where the raw stream is recorded (None: not recorded)
    judge_recording_at_end: bool  # nothing established: judge everything recorded at the end

    def arrivals(self, timeout: float) -> Iterator[Arrival | None]:
        """Samples as they arrive; None after ``timeout`` s of nothing."""

    def now(self) -> float:
        """The time now on the source's clock (the samples' time axis)."""

    def recorded_trace(self, key: str) -> Trace:
        """Everything recorded of ``key``, read back as `specmon check` reads the recording;
        InputError when it cannot be read."""

    def recorded_traces(self) -> list[Trace]:
        """Everything recorded, one Trace per aircraft."""

    def alert(self, text: str) -> None:
        """Tell the far end (MAVLink STATUSTEXT); a source that cannot does nothing."""

    def status(self) -> str:
        """Counters for the status line."""

    def summary(self) -> str:
        """The last line of the session: what the source received, lost and recorded."""

    def close(self) -> None:
        ...


@dataclass
class RunOptions:
    once: bool = False  # stop after the first judged approach
    duration_s: float | None = None  # stop after this long (wall time)
    alert: bool = False  # alert the far end of each violation
    out_dir: str | None = None  # one report per judged approach in this folder
    html_per_approach: bool = False
    auto_runways: bool = False  # no runway given: the runways near the vehicle are candidates


@contextlib.contextmanager
def stopping_on_signals(signums=("SIGINT", "SIGTERM", "SIGHUP")):
    """Inside, SIGINT, SIGTERM and SIGHUP raise KeyboardInterrupt, as Ctrl-C does (only the main
    thread can take signals; elsewhere this does nothing).  SIGINT too, because a process started
    in the background by a non-interactive shell (a script's ``specmon live … &``) inherits SIGINT
    ignored, and Python then installs no Ctrl-C handler: ``kill -INT`` would be lost."""
    previous = {}
    if threading.current_thread() is threading.main_thread():
        for name in signums:
            num = getattr(signal, name, None)
            if num is not None:
                previous[num] = signal.signal(num, _interrupt)
    try:
        yield
    finally:
        for num, handler in previous.items():
            signal.signal(num, handler)


def _interrupt(signum, frame):
    raise KeyboardInterrupt(signal.Signals(signum).name)


class LiveRun:
    """One live session over one source; :meth:`run` returns the judged results."""

    def __init__(self, source: SampleSource, session: LiveSession, check: CheckOptions, display,
                 options: RunOptions | None = None):
        self.source, self.session, self.check, self.display = source, session, check, display
        self.options = options or RunOptions()
        self.results: list[FlightResult] = []
        self.completed = 0
        self.stopped_by = ""
        self._reported: dict[str, set[float]] = {}  # per aircraft, the window starts reported
        self._labels: dict[str, str] = {}
        self._last_detect = -math.inf
        self._last_tick = -math.inf

    # --- the loop ---------------------------------------------------------------------------
    def run(self) -> list[FlightResult]:
        src, opts = self.source, self.options
        where = f", recording to {src.recording}" if src.recording else ", not recorded"
        self.display.event(f"reading {src.name}{where}")
        LOG.info("session started: %s%s", src.name, where)
        start = time.monotonic()
        with stopping_on_signals():
            try:
                for arrival in src.arrivals(timeout=0.2):
                    events: list[Event] = []
                    if arrival is not None:
                        events += self._add(arrival)
                    now = src.now()
                    if arrival is None or now - self._last_tick >= TICK_EVERY_S:
                        self._last_tick = now
                        events += self.session.tick(now)
                    self._handle(events)
                    self.display.status(self.session, src.status())
                    if (opts.once and self.completed) or (opts.duration_s and time.monotonic() - start > opts.duration_s):
                        break
            except KeyboardInterrupt as exc:
                self.stopped_by = str(exc) or "SIGINT"
                LOG.info("stopped by %s", self.stopped_by)
        # a second signal now interrupts the reports: the default handlers are back
        try:
            self._handle(self.session.close())
        finally:
            self.display.stop()
            src.close()
        if not self.completed and src.judge_recording_at_end:
            self._judge_recording()
        self.display.line(src.summary())
        LOG.info("session ended: %s", src.summary())
        return self.results

    def _add(self, arrival: Arrival) -> list[Event]:
        sample = arrival.sample
        if self.options.auto_runways and time.monotonic() - self._last_detect > AUTO_RUNWAY_EVERY_S:
            # no runway given: the runways near the vehicle, judged by the offline cone and gate
            self._last_detect = time.monotonic()
            near = [r for r in RunwayDatabase.bundled().near(sample[S.LAT], sample[S.LON], AUTO_RUNWAY_RADIUS_M)
                    if not r.closed and not math.isnan(r.heading_deg)]
            self.session.set_runways(near)
        return self.session.add(arrival.key, sample, arrival.aircraft)

    def _label(self, key: str) -> str:
        tr = self.session.tracks.get(key)
        if tr is not None:
            self._labels[key] = tr.label
        return self._labels.get(key, key)

    def _handle(self, events: list[Event]) -> None:
        for e in events:
            label = getattr(e, "label", None) or self._label(e.key)
            from .report.live_terminal import describe_event

            text = describe_event(e, label)
            if text:
                self.display.event(text, always=isinstance(e, VerdictChange))
                violated = isinstance(e, VerdictChange) and e.new == VIOLATED
                LOG.log(logging.WARNING if violated else logging.INFO, "%s", text)
            if isinstance(e, VerdictChange) and e.new == VIOLATED and self.options.alert:
                # STATUSTEXT is 50 ASCII characters: the spec id, not the Greek letter
                self.source.alert(f"specmon: {e.spec_id} {e.name} violated x={e.x:.0f} h={e.h:.0f}")
            if isinstance(e, Established) and e.heights:
                LOG.info("%s: %s", label, e.heights)
            if isinstance(e, Completed):
                self._judge(e)

    # --- the report of an approach ------------------------------------------------------------
    def _judge(self, done: Completed) -> None:
        """The offline checker on what was recorded of the aircraft; each approach once."""
        self.completed += 1
        kept = done.trace(f"{self.source.name} {done.label}", "live", self.source.alt_datum)
        if self.source.recording is None:  # --no-record: the samples the session kept
            trace = kept
        else:
            try:
                trace = self.source.recorded_trace(done.key)
            except InputError as exc:  # this aircraft's recording cannot be read: not the session's end
                self.display.line(f"{done.label}: the recording cannot be read back ({exc.one_line()}); judged on "
                                  "the samples the session kept")
                LOG.warning("%s: recording not readable: %s", done.label, exc.one_line())
                trace = kept
        if len(trace) < 3:
            self.display.line(f"{done.label}: too few samples recorded to judge ({len(trace)})")
            return
        opts = self.check
        if done.runway is not None:
            opts = replace(opts, runway=done.runway,
                           runway_source=opts.runway_source or f"established live on {done.runway.name}")
        try:
            result = check_trace(trace, opts)
        except InputError as exc:
            result = FlightResult(trace.source, done.label, trace.format, dict(done.aircraft), error=exc.one_line())
        reported = self._reported.setdefault(done.key, set())
        fresh = [a for a in result.approaches if a.window.t_start not in reported]
        if result.approaches and not fresh:
            return  # nothing new since the last report of this aircraft
        reported.update(a.window.t_start for a in fresh)
        result = replace(result, approaches=fresh)
        self.results.append(result)
        self.display.report(result)
        LOG.info("%s: %s", done.label, _summary(result))
        if self.options.out_dir:
            from .report.writer import write_approach_reports

            for path in write_approach_reports(result, self.options.out_dir, len(self.results), done.label,
                                               self.check.spec, self.options.html_per_approach):
                LOG.info("report written: %s", path)
        from .fleet import datum_samples

        self.session.lend(datum_samples(result))  # a touchdown datum helps the aircraft behind it

    def _judge_recording(self) -> None:
        """Nothing was established live (no runway near, or stopped early): the offline checker
        still reports on everything recorded, each aircraft on its own."""
        try:
            traces = self.source.recorded_traces()
        except InputError as exc:
            self.display.line(f"recording: {exc.one_line()}")
            return
        for trace in traces:
            try:
                result = check_trace(trace, self.check)
            except InputError as exc:
                result = FlightResult(trace.source, trace.label, trace.format, dict(trace.aircraft),
                                      error=exc.one_line())
            self.results.append(result)
            if result.error:
                self.display.line(f"recording: {result.error}")
            else:
                self.display.report(result)
            LOG.info("recording, %s: %s", trace.label, _summary(result))


def _summary(result: FlightResult) -> str:
    if result.error:
        return result.error
    return "; ".join(f"approach to {a.runway.name}: Φ {a.phi.status}" for a in result.approaches) or "no approach"
