"""Terminal report: the per-flight table and the fleet table, as plain text (no terminal)."""

import io
import re

from rich.console import Console

import report_fixtures as F

from specmon.report import render_fleet, render_flight


def plain(render, *args, width: int = 220) -> str:
    buf = io.StringIO()
    render(*args, Console(file=buf, width=width, force_terminal=False, color_system=None))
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
    assert re.search(r"data warning +gap: a 3 s gap in the data", gap)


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


def test_narrow_console_keeps_every_verdict_and_moves_reasons_below():
    flight = F.make_flight(vso=None, bump_h=40)
    text = plain(render_flight, flight, width=80)
    assert max(len(line.rstrip()) for line in text.splitlines()) <= 80
    for v in flight.approaches[0].verdicts:
        row = next(line for line in text.splitlines() if line.startswith(f"│ {F_display(v.id)} "))
        assert v.status in row
    assert "Φ1 unknown: V_so unknown (give --aircraft or --vso)" in text


def F_display(spec_id: str) -> str:
    return {"phi": "Φ"}.get(spec_id, "Φ" + spec_id[3:])


def test_narrow_fleet_table_fits_80_columns_and_lists_errors_after_it():
    flights = [F.make_flight("BAD1", source="some/long/folder/name/BAD1_20211007.csv", bump_h=40),
               F.make_flight("GOOD1"), F.failed_flight(error="flights/broken.csv:line 3: not a number")]
    text = plain(render_fleet, flights, width=80)
    lines = text.splitlines()
    assert max(len(line.rstrip()) for line in lines) <= 80
    header = next(line for line in lines if "callsign" in line)
    assert all(f" {s} " in header + " " for s in ("Φ", "Φ1", "Φ2", "Φ3", "Φ4", "Φ5"))
    bad = next(line for line in lines if "BAD1" in line)
    assert bad.lstrip().startswith("BAD1_20211007.csv") and bad.count("✗") == 3 and "-2.20 Φ3" in bad
    assert "broken.csv: flights/broken.csv:line 3: not a number" in text


def test_a_flight_that_could_not_be_judged_says_why():
    text = plain(render_flight, F.failed_flight(error="flights/broken.csv:line 3: not a number"))
    assert "error: flights/broken.csv:line 3: not a number" in text
    assert "approach" not in text
