"""A live session on the terminal: one line per event, a status line (or table) per aircraft.

:class:`LiveDisplay` is what :class:`specmon.live_run.LiveRun` writes to; on a terminal the
status is a rich table redrawn four times a second, otherwise (a pipe, a log, ``--plain``) a
plain line every two seconds.  :func:`describe_event` words each session event once, for the
screen and for the log alike.
"""

from __future__ import annotations

import math
import time

from ..live import (WITHDRAWN, Completed, DescentSeen, Established, LiveSession, Resumed, Stale, VerdictChange,
                    WindowRestarted, summarise)
from ..verdict import SATISFIED, VIOLATED
from .common import display_id


def describe_event(e, label: str) -> str | None:
    """One line for a session event (None: nothing worth a line)."""
    stamp = time.strftime("%H:%M:%S", time.gmtime(e.t)) if e.t > 1e8 else f"t={e.t:.1f}s"
    if isinstance(e, VerdictChange):
        by = "" if e.margin is None or not math.isfinite(e.margin) else f", margin {e.margin:+.2f}"
        return (f"{stamp} {label}: {display_id(e.spec_id)} {e.name} {e.new.upper()} at x={e.x:.0f} m, "
                f"h={e.h:.1f} m{by} (robustness in [{_n(e.lower)}, {_n(e.upper)}])")
    if isinstance(e, Established):
        heights = f"; {e.heights}" if e.heights else ""
        return f"{stamp} {label}: established on {e.runway.name} at x={e.x:.0f} m, h={e.h:.0f} m{heights}"
    if isinstance(e, DescentSeen):
        return f"{stamp} {label}: descending to {e.runway.name} ({e.profile.describe()}): verdicts from here"
    if isinstance(e, WindowRestarted):
        return (f"{stamp} {label}: back out of the gate at x={e.x:.0f} m, h={e.h:.0f} m: the window on "
                f"{e.runway.name} starts again (as offline)")
    if isinstance(e, Stale):
        what = ("longer than the maximum gap: undecided verdicts stay unknown unless the samples arrive"
                if e.gap_marked else "stale")
        return f"{stamp} {label}: no data for {e.silence_s:.1f} s: {what}"
    if isinstance(e, Resumed):
        return f"{stamp} {label}: data again after {e.silence_s:.1f} s"
    if isinstance(e, Completed):
        rw = e.runway.name if e.runway else "?"
        extra = f"; not judged: {e.not_judged}" if e.not_judged else ""
        extra += f"; {WITHDRAWN}" if e.withdrawn else ""
        return f"{stamp} {label}: approach to {rw} ended ({e.reason}){extra}"
    return None


HELD = "held: no descent seen yet"  # the status of an aligned run whose verdicts are not yet shown


def _n(v) -> str:
    return "—" if v is None or not math.isfinite(v) else f"{v:+.2f}"


def status_text(session: LiveSession, source_status: str = "") -> str:
    parts = []
    for tr in session.in_progress():
        x, _, h = tr.last_frame
        stale = " STALE" if tr.stale else ""
        verdicts = summarise(tr.states) if tr.descent_seen else HELD
        parts.append(f"{tr.label} {tr.runway.name if tr.runway else '?'} x={x:.0f} h={h:.0f} "
                     f"{verdicts}{stale}")
    text = "; ".join(parts) if parts else f"waiting: {len(session.tracks)} aircraft heard, none established"
    return f"{time.strftime('%H:%M:%S')} {text}" + (f" | {source_status}" if source_status else "")


def status_table(session: LiveSession, source_status: str = ""):
    from rich.table import Table

    table = Table(title="approaches in progress", expand=False, min_width=72)
    for col in ("aircraft", "runway", "x m", "h m", "verdicts", "link"):
        table.add_column(col)
    style = {SATISFIED: "green", VIOLATED: "bold red"}
    for tr in session.in_progress():
        x, _, h = tr.last_frame
        marks = (" ".join(f"[{style.get(st[0], 'yellow')}]{display_id(sid)}[/]" for sid, st in tr.states.items())
                 if tr.descent_seen else HELD)
        table.add_row(tr.label, tr.runway.name if tr.runway else "?", f"{x:.0f}", f"{h:.0f}", marks,
                      "[red]stale[/]" if tr.stale else "ok")
    table.caption = (f"{len(session.tracks)} aircraft heard · {session.counters['completed']} approaches done"
                     + (f" · {source_status}" if source_status else ""))
    return table


class LiveDisplay:
    """Event lines and a status (rich Live on a terminal, plain lines otherwise)."""

    def __init__(self, quiet: bool = False, plain: bool = False, console=None):
        from rich.console import Console

        self.console = console or Console(highlight=False)
        self.quiet = quiet
        self.live = None
        self._last_plain = 0.0
        if not quiet and not plain and self.console.is_terminal:
            from rich.live import Live

            self.live = Live(console=self.console, refresh_per_second=4, transient=True)
            self.live.start()

    def line(self, text: str) -> None:
        self.console.print(text, markup=False, soft_wrap=True)

    def event(self, text: str, always: bool = False) -> None:
        """An event's line: verdict changes always, the rest unless quiet."""
        if always or not self.quiet:
            self.line(text)

    def status(self, session: LiveSession, source_status: str = "") -> None:
        if self.quiet:
            return
        if self.live is not None:
            self.live.update(status_table(session, source_status))
        elif time.monotonic() - self._last_plain >= 2.0:
            self._last_plain = time.monotonic()
            self.line(status_text(session, source_status))

    def report(self, result) -> None:
        """The offline checker's report of a judged approach (the `specmon check` table)."""
        if not self.quiet:
            from .terminal import render_flight

            render_flight(result, self.console)

    def stop(self) -> None:
        if self.live is not None:
            self.live.stop()
            self.live = None
