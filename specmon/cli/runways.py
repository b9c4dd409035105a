"""``specmon runways``: an airport's runways from the bundled database."""

from __future__ import annotations

import argparse
import json
import sys

from ..errors import InputError
from ..runways import RunwayDatabase

HELP = "list an airport's runways (thresholds, displaced thresholds, elevations, true headings)"


def add_parser(sub) -> argparse.ArgumentParser:
    p = sub.add_parser("runways", help=HELP, description=HELP + ", from the bundled OurAirports extract "
                       "(public domain, 2022-10-11). Thresholds are displaced where the database declares it.",
                       epilog="examples:\n  specmon runways KARB\n  specmon runways LFPG --json",
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("airport", metavar="ICAO", help="airport identifier, e.g. KARB, LFPG, RJTT")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    return p


def run(args) -> int:
    runways = RunwayDatabase.bundled().airport(args.airport)
    if not runways:
        raise InputError(f"airport {args.airport!r} is not in the runway database", "specmon runways")
    if args.json:
        print(json.dumps([r.to_dict() for r in runways], indent=2, default=str))
        return 0
    first = runways[0]
    title = f"{first.airport} {first.airport_name}"
    header = ("runway", "heading °T", "threshold lat", "threshold lon", "elev m (ft)", "displaced m",
              "length m", "width m", "surface", "")
    rows = [(r.ident, f"{r.heading_deg:.1f}", f"{r.lat:.6f}", f"{r.lon:.6f}",
             f"{r.elevation_m:.1f} ({r.elevation_m / 0.3048:.0f})",
             f"{r.displaced_m:.0f}" if r.displaced_m else "", f"{r.length_m:.0f}", f"{r.width_m:.0f}",
             r.surface, "closed" if r.closed else "") for r in runways]
    left = {"runway", "surface", ""}
    if not sys.stdout.isatty():  # a pipe or a file: plain columns, every number whole, no box
        print(title)
        print(_plain(header, rows, left))
        return 0
    from rich.console import Console
    from rich.table import Table

    table = Table(title=title, title_justify="left")
    for col in header:
        table.add_column(col, justify="left" if col in left else "right", no_wrap=True)
    for row in rows:
        table.add_row(*row)
    Console().print(table)
    return 0


def _plain(header: tuple[str, ...], rows: list[tuple[str, ...]], left: set[str]) -> str:
    """Columns padded to their widest cell, two spaces apart, trailing blanks trimmed."""
    widths = [max(len(str(c)) for c in col) for col in zip(header, *rows)]

    def line(cells) -> str:
        return "  ".join(str(c).ljust(w) if h in left else str(c).rjust(w)
                         for c, w, h in zip(cells, widths, header)).rstrip()

    return "\n".join([line(header), *(line(r) for r in rows)])
