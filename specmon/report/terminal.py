"""Terminal report: a table per flight, and a fleet table with one row per flight.

Text from input files (callsigns, file names, reasons) goes into ``rich.text.Text`` objects,
never into markup strings, so that a callsign like ``[bold]`` or ``<script>`` prints as
itself.  Without a terminal rich writes plain text (no colour codes).  The CLI's
``--quiet`` simply does not call these functions.
"""

from __future__ import annotations

from rich.console import Console, Group
from rich.table import Table
from rich.text import Text

from ..monitor import SATISFIED, UNKNOWN, VIOLATED
from ..result import ApproachResult, FlightResult
from . import common as C

STYLES = {SATISFIED: "green", VIOLATED: "bold red", UNKNOWN: "yellow", "error": "bold magenta"}


def _status_text(status: str) -> Text:
    return Text(status, style=STYLES.get(status, ""))


def approach_table(result: FlightResult, a: ApproachResult) -> Table:
    """The verdict table of one approach."""
    title = Text.assemble((f"{result.label}", "bold"), f" — approach {a.index}: ", a.runway.name, f", {a.outcome}")
    table = Table(title=title, title_justify="left", expand=False)
    for col, kw in (("spec", {}), ("name", {}), ("verdict", {}), ("robustness", {"justify": "right"}),
                    ("normalised", {"justify": "right"}), ("first violation", {}),
                    ("intervals", {"justify": "right"}), ("reason", {"overflow": "fold"})):
        table.add_column(col, **kw)
    for v in a.verdicts:
        table.add_row(Text(C.display_id(v.id), style="bold" if v.id == "phi" else ""), Text(v.name),
                      _status_text(v.status), Text(C.verdict_robustness_text(v, a.verdicts)), Text(C.num(v.normalised)),
                      Text(C.first_violation_text(v)), Text(str(len(v.intervals)) if v.intervals else ""),
                      Text(v.reason))
    return table


def approach_header(a: ApproachResult) -> Text:
    lines = [("runway", C.runway_text(a)), ("window", C.window_text(a)), ("datum", C.datum_text(a))]
    vb = getattr(a.trace, "velocity_basis", "")
    if vb:
        lines.append(("velocities", vb))
    text = Text()
    for key, value in lines:
        text.append(f"  {key}: ", style="dim")
        text.append(value)
        text.append("\n")
    for note in a.notes:
        text.append("  note: ", style="cyan")
        text.append(note)
        text.append("\n")
    for f in a.quality:
        text.append(f"  data {f.severity}: ", style="yellow" if f.severity != "info" else "dim")
        text.append(f"{f.kind}: {f.message}{_span(f)}")
        text.append("\n")
    text.rstrip()
    return text


def _span(f) -> str:
    if C.finite(f.t_start) and C.finite(f.t_end) and f.t_end != f.t_start:
        return f" ({C.time_text(f.t_start)} – {C.time_text(f.t_end)})"
    if C.finite(f.t_start):
        return f" ({C.time_text(f.t_start)})"
    return ""


def flight_renderable(result: FlightResult) -> Group:
    head = Text()
    head.append(result.label, style="bold")
    head.append("  ")
    head.append(result.source, style="dim")
    if result.format:
        head.append(f"  [{result.format}]", style="dim")
    ac = result.aircraft.get("type") if result.aircraft else None
    if ac:
        head.append(f"  aircraft {ac}")
    parts: list = [head]
    for f in result.quality:
        parts.append(Text.assemble(("  data ", "yellow"), f"{f.severity}: {f.kind}: {f.message}{_span(f)}"))
    if result.error is not None:
        parts.append(Text.assemble(("  error: ", STYLES["error"]), result.error))
    elif not result.approaches:
        parts.append(Text.assemble(("  error: ", STYLES["error"]), "no approach found"))
    for a in result.approaches:
        parts.append(approach_header(a))
        parts.append(approach_table(result, a))
    return Group(*parts)


def render_flight(result: FlightResult, console: Console | None = None) -> None:
    """Print one flight's header and one verdict table per approach."""
    console = console or Console()
    console.print(flight_renderable(result))


def fleet_table(results: list[FlightResult]) -> Table:
    symbols = C.SYMBOLS
    spec_ids: list[str] = []
    for r in results:
        for sid in C.flight_statuses(r):
            if sid not in spec_ids:
                spec_ids.append(sid)
    table = Table(title="fleet", title_justify="left")
    for col in ("file", "callsign", "runway", "outcome"):
        table.add_column(col, overflow="fold")
    for sid in spec_ids:
        table.add_column(C.display_id(sid), justify="center")
    table.add_column("worst (normalised)", justify="right")
    table.add_column("error", overflow="fold")
    for r in results:
        statuses = C.flight_statuses(r)
        runways = ", ".join(dict.fromkeys(a.runway.name for a in r.approaches))
        outcomes = ", ".join(a.outcome for a in r.approaches)
        cells = []
        for sid in spec_ids:
            st = statuses.get(sid)
            cells.append(Text(symbols[st.status], style=STYLES[st.status]) if st else Text("–", style="dim"))
        worst = C.worst_margin(r)
        worst_text = Text(f"{worst[1]:+.2f} {C.display_id(worst[0])}", style="red" if worst[1] < 0 else "") \
            if worst else Text("")
        error = r.error if r.error is not None else ("no approach found" if not r.approaches else "")
        table.add_row(Text(r.source), Text(r.label), Text(runways), Text(outcomes), *cells, worst_text,
                      Text(error, style=STYLES["error"]))
    return table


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
    console.print(fleet_table(results))
    console.print(fleet_summary(results))
