"""Terminal report: the per-flight table and the fleet table, as plain text (no terminal)."""

import io
import sys
from pathlib import Path

from rich.console import Console

sys.path.insert(0, str(Path(__file__).parent))
import report_fixtures as F  # noqa: E402

from specmon.report import render_fleet, render_flight  # noqa: E402


def plain(render, *args) -> str:
    buf = io.StringIO()
    render(*args, Console(file=buf, width=220, force_terminal=False, color_system=None))
    return buf.getvalue()


def test_flight_table_has_each_verdict_robustness_and_first_violation():
    fl = F.make_flight(bump_h=40)
    a = fl.approaches[0]
    text = plain(render_flight, fl)
    assert "\x1b[" not in text  # no colour codes without a terminal
    phi5 = next(v for v in a.verdicts if v.id == "phi5")
    assert phi5.status == "violated"
    row = next(line for line in text.splitlines() if "Φ5" in line and "vertical position" in line)
    assert "violated" in row
    assert f"{phi5.robustness:+.2f} m" in row and f"{phi5.robustness / 0.3048:+.0f} ft" in row
    assert f"x {phi5.first_violation['x']:.0f} m" in row
    assert f"{phi5.normalised:+.2f}" in row
    # Φ's robustness is its worst conjunct's (Φ3 here): the row says which
    phi_row = next(line for line in text.splitlines() if "final approach" in line)
    assert "(Φ3)" in phi_row and "violated" in phi_row
    for expected in ("KARB/06", "detected", "x < 800 m", "touchdown: -12.0 m ± 6.0 m", "Φ1 judged on ground speed"):
        assert expected in text


def test_unknown_verdicts_give_their_reason_and_interval():
    text = plain(render_flight, F.make_flight(vso=None))
    row = next(line for line in text.splitlines() if "longitudinal speed" in line)
    assert "unknown" in row and "V_so unknown" in row
    gap = plain(render_flight, F.make_flight(gap=True))
    row = next(line for line in gap.splitlines() if "lateral deviation" in line)
    assert "unknown" in row and "gap in the data" in row and "[" in row  # a robustness interval
    assert "data warning: gap" in gap


def test_text_from_input_files_is_not_rich_markup():
    fl = F.make_flight(label="[bold red]EVIL[/]<script>")
    text = plain(render_flight, fl)
    assert "[bold red]EVIL[/]<script>" in text
    assert "[bold red]EVIL[/]<script>" in plain(render_fleet, [fl])


def test_fleet_table_one_row_per_flight_with_errors():
    flights = [F.make_flight("BAD1", bump_h=40), F.make_flight("GOOD1"), F.make_flight("NOVSO", vso=None),
               F.failed_flight(error="broken.csv:line 3: not a number")]
    text = plain(render_fleet, flights)
    lines = text.splitlines()
    rows = {name: next(line for line in lines if name in line) for name in ("BAD1", "GOOD1", "NOVSO", "broken")}
    assert rows["BAD1"].count("✗") == 3  # Φ, Φ3, Φ5
    assert rows["GOOD1"].count("✓") == 6 and "✗" not in rows["GOOD1"]
    assert rows["NOVSO"].count("?") == 2  # Φ and Φ1
    assert "broken.csv:line 3: not a number" in rows["broken"]
    assert "-2.20 Φ3" in rows["BAD1"]  # worst normalised margin and where
    assert "4 flights: 1 violated, 1 unknown, 1 satisfied, 1 not judged" in text


def test_quiet_console_prints_nothing():
    buf = io.StringIO()
    console = Console(file=buf, quiet=True)
    render_flight(F.make_flight(), console)
    render_fleet([F.make_flight()], console)
    assert buf.getvalue() == ""
