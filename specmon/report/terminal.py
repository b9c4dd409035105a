"""Terminal report: a table per flight, and a fleet table with one row per flight.

Text from input files (callsigns, file names, reasons) goes into ``rich.text.Text`` objects,
never into markup strings, so that a callsign like ``[bold]`` or ``<script>`` prints as
itself, and through :func:`specmon.errors.printable` (:func:`_text`), so that its control
characters print as escapes instead of driving the terminal (ANSI sequences retitle or
clear it).  Without a terminal rich writes plain text (no colour codes).  The CLI's
``--quiet`` simply does not call these functions.
"""

from __future__ import annotations

from pathlib import Path

from rich import box
from rich.console import Console, Group
from rich.table import Table
from rich.text import Text

from ..errors import printable
from ..verdict import SATISFIED, UNKNOWN, VIOLATED
from ..result import ApproachResult, FlightResult
from . import common as C

STYLES = {SATISFIED: "green", VIOLATED: "bold red", UNKNOWN: "yellow", "error": "bold magenta"}


def _text(value, style: str = "") -> Text:
    """Text that may hold what a file wrote, control characters escaped."""
    return Text(printable(str(value)), style=style)


def _status_text(status: str) -> Text:
    return Text(status, style=STYLES.get(status, ""))


WIDE = 150  # console columns from which the table holds names and reasons too
MEDIUM = 110


def approach_table(result: FlightResult, a: ApproachResult, width: int = WIDE) -> Table:
    """The verdict table of one approach, laid out for a console ``width`` columns wide:
    narrower consoles lose the names, the aviation units and the reason column (the
    reasons then follow the table, see :func:`reasons_text`)."""
    title = Text.assemble((printable(result.label), "bold"), f" — approach {a.index}: ", printable(a.runway.name),
                          f", {a.outcome}")
    table = Table(title=title, title_justify="left", expand=False)
    wide, medium = width >= WIDE, width >= MEDIUM
    cols = [("spec", {})]
    if medium:
        cols.append(("name", {}))
    cols += [("verdict", {}), ("robustness", {"justify": "right"}), ("normalised" if medium else "norm.",
             {"justify": "right"}), ("first violation", {"overflow": "fold"}),
             ("intervals" if medium else "n", {"justify": "right"})]
    if wide:
        cols.append(("reason", {"overflow": "fold"}))
    for col, kw in cols:
        table.add_column(col, **kw)
    for v in a.verdicts:
        row = [Text(C.display_id(v.id), style="bold" if v.id == "phi" else "")]
        if medium:
            row.append(_text(v.name))
        row += [_status_text(v.status), Text(C.verdict_robustness_text(v, a.verdicts, medium)),
                Text(C.num(v.normalised)), Text(C.first_violation_text(v)),
                Text(str(len(v.intervals)) if v.intervals else "")]
        if wide:
            row.append(_text(v.reason))
        table.add_row(*row)
    return table


def reasons_text(a: ApproachResult) -> Text:
    """The reasons, one line per specification that has one (narrow consoles)."""
    text = Text()
    for v in a.verdicts:
        if v.reason:
            text.append(f"  {C.display_id(v.id)} {v.status}: ", style=STYLES.get(v.status, ""))
            text.append(printable(v.reason))
            text.append("\n")
    text.rstrip()
    return text


def approach_header(a: ApproachResult) -> Table:
    """Key/value lines above the table; long values wrap under their value column."""
    grid = Table.grid(padding=(0, 1))
    grid.add_column(style="dim", no_wrap=True)
    grid.add_column(overflow="fold")
    grid.add_row("  runway", _text(C.runway_text(a)))
    grid.add_row("  window", _text(C.window_text(a)))
    grid.add_row("  datum", _text(C.datum_text(a)))
    vb = getattr(a.trace, "velocity_basis", "")
    if vb:
        grid.add_row("  velocities", _text(vb))
    for note in a.notes:
        grid.add_row(Text("  note", style="cyan"), _text(note))
    for label, text in finding_rows(a.quality):
        grid.add_row(label, text)
    return grid


REPEATS_SHOWN = 3  # findings of one kind beyond this many are one line with their count


def finding_rows(findings) -> list[tuple[Text, Text]]:
    """(label, text) per finding; a kind found more than ``REPEATS_SHOWN`` times (a damaged log
    has thousands of corrupt stretches) is one line: the count, the first and the last."""
    by_kind: dict[str, list] = {}
    for f in findings:
        by_kind.setdefault(f.kind, []).append(f)
    rows = []
    for kind, group in by_kind.items():
        shown = group if len(group) <= REPEATS_SHOWN else [group[0]]
        for f in shown:
            label = Text(f"  data {f.severity}", style="yellow" if f.severity != "info" else "dim")
            if len(shown) < len(group):
                last = group[-1]
                text = f"{kind} ×{len(group)}: first {f.message}{_span(f)}; last {last.message}{_span(last)}"
            else:
                text = f"{kind}: {f.message}{_span(f)}"
            rows.append((label, _text(text)))
    return rows


def _span(f) -> str:
    if C.finite(f.t_start) and C.finite(f.t_end) and f.t_end != f.t_start:
        return f" ({C.time_text(f.t_start)} – {C.time_text(f.t_end)})"
    if C.finite(f.t_start):
        return f" ({C.time_text(f.t_start)})"
    return ""


def flight_renderable(result: FlightResult, width: int = WIDE) -> Group:
    head = Text()
    head.append(printable(result.label), style="bold")
    head.append("  ")
    head.append(printable(result.source), style="dim")
    if result.format:
        head.append(printable(f"  [{result.format}]"), style="dim")
    ac = result.aircraft.get("type") if result.aircraft else None
    if ac:
        head.append(printable(f"  aircraft {ac}"))
    parts: list = [head]
    if result.quality:
        grid = Table.grid(padding=(0, 1))
        grid.add_column(no_wrap=True)
        grid.add_column(overflow="fold")
        for label, text in finding_rows(result.quality):
            grid.add_row(label, text)
        parts.append(grid)
    if result.error is not None:
        parts.append(Text.assemble(("  error: ", STYLES["error"]), printable(result.error)))
    elif not result.approaches:
        parts.append(Text.assemble(("  error: ", STYLES["error"]), "no approach found"))
    for a in result.approaches:
        parts.append(approach_header(a))
        parts.append(approach_table(result, a, width))
        if width < WIDE and any(v.reason for v in a.verdicts):
            parts.append(reasons_text(a))
    return Group(*parts)


def render_flight(result: FlightResult, console: Console | None = None) -> None:
    """Print one flight's header and one verdict table per approach."""
    console = console or Console()
    console.print(flight_renderable(result, console.width))


def _flight_error(r: FlightResult) -> str:
    return r.error if r.error is not None else ("no approach found" if not r.approaches else "")


def fleet_table(results: list[FlightResult], width: int = WIDE) -> Table:
    """One row per flight.  Below ``WIDE`` columns: file names without their folder, a
    lighter box, and the errors listed after the table (:func:`fleet_errors`)."""
    wide = width >= WIDE
    symbols = C.SYMBOLS
    spec_ids: list[str] = []
    for r in results:
        for sid in C.flight_statuses(r):
            if sid not in spec_ids:
                spec_ids.append(sid)
    # narrow: one blank between columns (SIMPLE_HEAD's divider, no padding), so that 80
    # columns hold file, callsign, runway, outcome, the six symbols and the worst margin
    table = Table(title="fleet", title_justify="left", box=box.HEAVY_HEAD if wide else box.SIMPLE_HEAD,
                  pad_edge=wide, padding=(0, 1) if wide else (0, 0))
    table.add_column("file", overflow="fold" if wide else "ellipsis", no_wrap=not wide,
                     max_width=None if wide else 20)
    for col, min_width, max_width in (("callsign", 7, 9), ("runway", 8, 9), ("outcome", 6, 9)):
        table.add_column(col, no_wrap=True, overflow="ellipsis", min_width=None if wide else min_width,
                         max_width=None if wide else max_width)
    for sid in spec_ids:
        table.add_column(C.display_id(sid), justify="center", no_wrap=True, min_width=len(C.display_id(sid)))
    table.add_column("worst (normalised)" if wide else "worst", justify="right", no_wrap=True)
    if wide:
        table.add_column("error", overflow="fold")
    for r in results:
        statuses = C.flight_statuses(r)
        runways = ", ".join(dict.fromkeys(a.runway.name for a in r.approaches))
        outcomes = ", ".join(a.outcome for a in r.approaches)
        if not wide and len(r.approaches) > 1:  # "3: go-around, …" fits; the list does not
            outcomes = f"{len(r.approaches)}: {outcomes}"
        cells = []
        for sid in spec_ids:
            st = statuses.get(sid)
            cells.append(Text(symbols[st.status], style=STYLES[st.status]) if st else Text("–", style="dim"))
        worst = C.worst_margin(r)
        worst_text = Text(f"{worst[1]:+.2f} {C.display_id(worst[0])}", style="red" if worst[1] < 0 else "") \
            if worst else Text("")
        file_text = _text(r.source if wide else Path(r.source).name or r.source)
        row = [file_text, _text(r.label), _text(runways), Text(outcomes), *cells, worst_text]
        if wide:
            row.append(_text(_flight_error(r), style=STYLES["error"]))
        elif _flight_error(r):
            row[3] = Text("error", style=STYLES["error"])
        table.add_row(*row)
    return table


def fleet_errors(results: list[FlightResult]) -> Text:
    """``file: error`` per flight not judged (narrow consoles)."""
    text = Text()
    for r in results:
        err = _flight_error(r)
        if err:
            text.append(printable(Path(r.source).name or r.source), style="bold")
            text.append(": ")
            text.append(printable(err), style=STYLES["error"])
            text.append("\n")
    text.rstrip()
    return text


def fleet_summary(results: list[FlightResult]) -> Text:
    counts = {k: 0 for k in ("satisfied", "violated", "unknown", "error")}
    for r in results:
        counts[C.flight_status(r)] += 1
    text = Text(f"{len(results)} flights: ")
    text.append(f"{counts['violated']} violated", style=STYLES[VIOLATED] if counts["violated"] else "")
    text.append(f", {counts['unknown']} unknown, {counts['satisfied']} satisfied, ")
    text.append(f"{counts['error']} not judged", style=STYLES["error"] if counts["error"] else "")
    return text


def render_fleet(results: list[FlightResult], console: Console | None = None) -> None:
    """Print one summary row per flight, then the counts."""
    console = console or Console()
    console.print(fleet_table(results, console.width))
    if console.width < WIDE and any(_flight_error(r) for r in results):
        console.print(fleet_errors(results), soft_wrap=True)  # one line per error, as grep wants it
    console.print(fleet_summary(results))
