"""``specmon stats``: unstable-approach rates, first failing specifications and margins of a results table."""

from __future__ import annotations

import argparse

HELP = "approach statistics of a results table: unstable rates with intervals, per runway, operator, type, hour, day"

DESCRIPTION = """\
Statistics of the results table that `specmon check DATASET --results DIR` writes (one row
per approach): the unstable-approach rate per runway, operator (the ICAO prefix of the
callsign), aircraft type, hour of day and day, each with its 95 % Wilson score interval; the
unknown rate and its commonest reasons beside every rate (an approach the data cannot decide
is unknown, never stable); which specification fails first and at what height; and the
distribution of each specification's normalised margin.

An approach is unstable when any specification is violated, stable when all are satisfied.
The unstable rate is violated / (violated + satisfied); the page also gives the bounds the
rate over all approaches would have if every unknown were stable or unstable.
"""

EPILOG = """\
examples:
  specmon check 'history/day=*/*.parquet' --aircraft A320 --results results/
  specmon stats results/                          # the summary and the rates per runway
  specmon stats results/ --html stats.html --json stats.json --csv rates.csv
  specmon stats results/ --by operator

exit status: 0 done, 2 bad input (not a results directory)
"""


def add_parser(sub) -> argparse.ArgumentParser:
    p = sub.add_parser("stats", help=HELP, description=DESCRIPTION, epilog=EPILOG,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("results", metavar="RESULTS", help="a results directory (or one Parquet file of approach rows)")
    p.add_argument("--html", metavar="FILE", help="write a self-contained HTML page with tables and plots")
    p.add_argument("--json", metavar="FILE", help="write every table as JSON (specmon-stats/1)")
    p.add_argument("--csv", metavar="FILE", help="write the rates (every dimension, one row per group) as CSV")
    p.add_argument("--by", default="runway", choices=["runway", "operator", "aircraft_type", "hour", "day"],
                   help="the rates printed on the terminal (default: runway)")
    p.add_argument("--quiet", "-q", action="store_true", help="print nothing")
    return p


def run(args) -> int:
    from ..api import stats

    st = stats(args.results)
    if args.html:
        st.to_html(args.html)
    if args.json:
        st.to_json(args.json)
    if args.csv:
        st.to_csv(args.csv)
    if not args.quiet:
        from rich.console import Console

        print_summary(st, Console(), args.by)
    return 0


def print_summary(st, console, by: str = "runway", limit: int = 25) -> None:
    """The overall rate and one dimension's rates, on the terminal."""
    from rich.table import Table

    from ..fleet_stats import DIMENSIONS, METHOD

    o = st.overall()
    pct = lambda x: "—" if x != x else f"{100 * x:.1f} %"  # noqa: E731  (NaN is not equal to itself)
    console.print(f"{o['approaches']} approaches: {o['violated']} unstable, {o['satisfied']} stable, "
                  f"{o['unknown']} unknown ({pct(o['unknown_rate'])}, not counted as stable)")
    console.print(f"unstable rate {pct(o['unstable_rate'])} of {o['decided']} decided "
                  f"(95 % {METHOD} [{pct(o['ci_low'])}, {pct(o['ci_high'])}]); over all approaches between "
                  f"{pct(o['if_unknown_stable'])} and {pct(o['if_unknown_unstable'])}")
    rates = st.rates(by)
    table = Table(title=f"by {DIMENSIONS[by]}", title_justify="left")
    for col in (by, "n", "unstable", "rate", "95 % interval", "unknown", "commonest unknown reason"):
        table.add_column(col, justify="left" if col in (by, "commonest unknown reason") else "right")
    for r in rates.head(limit).to_dict("records"):
        table.add_row(str(r[by]), str(r["approaches"]), str(r["violated"]), pct(r["unstable_rate"]),
                      _interval(r["ci_low"], r["ci_high"]), pct(r["unknown_rate"]),
                      (r["unknown_reasons"] or "").split("; ")[0])
    console.print(table)
    if len(rates) > limit:
        console.print(f"… {len(rates) - limit} more; all of them in --html/--json/--csv")


def _interval(low: float, high: float) -> str:
    if low != low or high != high:  # NaN: no approach decided
        return "—"
    return f"{100 * low:.1f}–{100 * high:.1f} %"
