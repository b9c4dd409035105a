"""The statistics as JSON, CSV and one self-contained HTML page with plots.

The page: inline CSS, plots as inline PNG (matplotlib, Agg, no pyplot), and one small inline
script that makes the tables sortable by a click on a column header (and marks each table
``data-sortable="ready"`` once it has, which the browser test looks for).  Everything that
comes from the data (runway names, callsigns, reasons) goes through :func:`html.escape`.
"""

from __future__ import annotations

import html
import json
import math
from pathlib import Path

import numpy as np
import pandas as pd

from .. import __version__
from . import CONFIDENCE, DIMENSIONS, METHOD, Stats, display_id

UNSTABLE, STABLE, UNKNOWN_C = "#cf222e", "#1a7f37", "#9a6700"

CSS = """
body{font-family:system-ui,-apple-system,Segoe UI,Helvetica,Arial,sans-serif;margin:1.5em auto;max-width:1150px;
color:#1f2328;padding:0 1em}
h1{font-size:1.5em}h2{font-size:1.25em;border-bottom:1px solid #d0d7de;padding-bottom:.2em;margin-top:2em}
table{border-collapse:collapse;margin:.6em 0;font-size:.88em}
th,td{border:1px solid #d0d7de;padding:.25em .5em;text-align:left;vertical-align:top}
th{background:#f6f8fa}td.num{text-align:right;font-variant-numeric:tabular-nums}
table.sortable th{cursor:pointer}table.sortable th:after{content:" ⇅";color:#8c959f}
.unknown{color:#9a6700}.small{font-size:.85em;color:#57606a}
figure{margin:1em 0}figure img{max-width:100%}figcaption{font-size:.85em;color:#57606a}
"""

# Sorting by a click on a header: numbers as numbers (cells carry data-v), text as text.
SCRIPT = """
(function(){
  function key(td){var v=td.getAttribute('data-v');return v===null?td.textContent.trim():parseFloat(v);}
  document.querySelectorAll('table.sortable').forEach(function(table){
    var heads=table.querySelectorAll('thead th');
    heads.forEach(function(th,col){
      th.addEventListener('click',function(){
        var body=table.tBodies[0],rows=Array.prototype.slice.call(body.rows);
        var dir=th.getAttribute('data-dir')==='asc'?-1:1;
        rows.sort(function(a,b){var x=key(a.cells[col]),y=key(b.cells[col]);
          if(typeof x==='number'&&typeof y==='number'){if(isNaN(x))return 1;if(isNaN(y))return -1;return dir*(x-y);}
          return dir*String(x).localeCompare(String(y));});
        rows.forEach(function(r){body.appendChild(r);});
        heads.forEach(function(h){h.removeAttribute('data-dir');});
        th.setAttribute('data-dir',dir===1?'asc':'desc');
      });
    });
    table.setAttribute('data-sortable','ready');
  });
})();
"""


# --- plain data -------------------------------------------------------------------------------
def _clean(v):
    if isinstance(v, (float, np.floating)):
        return float(v) if math.isfinite(v) else None
    if isinstance(v, (np.integer,)):
        return int(v)
    if isinstance(v, dict):
        return {str(k): _clean(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_clean(x) for x in v]
    return v


def _records(frame: pd.DataFrame) -> list[dict]:
    return [_clean(r) for r in frame.to_dict("records")]


def to_dict(st: Stats) -> dict:
    return _clean({
        "format": "specmon-stats/1", "specmon": __version__,
        "interval": {"method": METHOD, "confidence": st.confidence},
        "definitions": {
            "unstable_rate": "violated / (violated + satisfied): among the approaches the data decide",
            "unknown_rate": "unknown / approaches: undecided approaches, never counted as stable",
            "if_unknown_stable": "violated / approaches", "if_unknown_unstable": "(violated + unknown) / approaches",
        },
        "overall": st.overall(), "flights": st.flights_summary(),
        "rates": {by: _records(st.rates(by)) for by in DIMENSIONS},
        "first_failing": _records(st.first_failing()),
        "margins": _records(st.margins()),
        "unknown_reasons": _records(st.unknown_reasons()),
    })


def write_json(st: Stats, path=None) -> str:
    text = json.dumps(to_dict(st), indent=1, ensure_ascii=False)
    if path is not None:
        Path(path).write_text(text + "\n", encoding="utf-8")
    return text


def write_csv(st: Stats, path=None) -> str:
    """One long table: a row per (dimension, group) with the rate, its interval and the unknowns."""
    parts = []
    o = st.overall()
    parts.append(pd.DataFrame([{"dimension": "all", "group": "all", **o}]))
    for by in DIMENSIONS:
        r = st.rates(by).rename(columns={by: "group"})
        r.insert(0, "dimension", by)
        parts.append(r)
    table = pd.concat(parts, ignore_index=True)
    text = table.to_csv(index=False, float_format="%.6g")
    if path is not None:
        Path(path).write_text(text, encoding="utf-8")
    return text


# --- the page -----------------------------------------------------------------------------------
def esc(v) -> str:
    return html.escape("" if v is None else str(v), quote=True)


def _pct(x) -> str:
    return "—" if x is None or not np.isfinite(x) else f"{100 * x:.1f} %"


def _num_cell(v, fmt=None) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return '<td class="num" data-v="NaN">—</td>'
    shown = _pct(v) if fmt == "pct" else (format(v, fmt) if fmt else str(v))
    return f'<td class="num" data-v="{float(v)!r}">{esc(shown)}</td>'


def _rate_table(frame: pd.DataFrame, by: str, table_id: str) -> str:
    head = (f"<tr><th>{esc(DIMENSIONS.get(by, by))}</th><th>approaches</th><th>unstable</th><th>stable</th>"
            "<th>unknown</th><th>unstable rate</th><th>95 % interval</th><th>unknown rate</th>"
            "<th>rate if unknowns were stable … unstable</th><th>commonest unknown reasons</th></tr>")
    rows = []
    for r in frame.to_dict("records"):
        rows.append(
            "<tr>" + f"<td>{esc(r[by])}</td>" + _num_cell(r["approaches"]) + _num_cell(r["violated"])
            + _num_cell(r["satisfied"]) + _num_cell(r["unknown"]) + _num_cell(r["unstable_rate"], "pct")
            + f'<td class="num" data-v="{r["ci_low"]!r}">[{_pct(r["ci_low"])}, {_pct(r["ci_high"])}]</td>'
            + _num_cell(r["unknown_rate"], "pct")
            + f'<td class="num" data-v="{r["if_unknown_stable"]!r}">{_pct(r["if_unknown_stable"])} … '
              f'{_pct(r["if_unknown_unstable"])}</td>'
            + f'<td class="unknown small">{esc(r["unknown_reasons"])}</td></tr>')
    return (f'<table class="sortable rates" id="{table_id}"><thead>{head}</thead><tbody>{"".join(rows)}'
            "</tbody></table>")


def _frame_table(frame: pd.DataFrame, table_id: str, pct_cols=(), fmt_cols: dict | None = None) -> str:
    fmt_cols = fmt_cols or {}
    head = "".join(f"<th>{esc(c)}</th>" for c in frame.columns)
    rows = []
    for r in frame.to_dict("records"):
        cells = []
        for c in frame.columns:
            v = r[c]
            if isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, bool):
                cells.append(_num_cell(v, "pct" if c in pct_cols else fmt_cols.get(c)))
            else:
                cells.append(f"<td>{esc(v)}</td>")
        rows.append("<tr>" + "".join(cells) + "</tr>")
    return (f'<table class="sortable" id="{table_id}"><thead><tr>{head}</tr></thead><tbody>{"".join(rows)}'
            "</tbody></table>")


def _figure_html(fig_id: str, png: str | None, caption: str) -> str:
    if png is None:
        return f'<p class="small" id="{fig_id}">({esc(caption)}: nothing to plot)</p>'
    return (f'<figure id="{fig_id}"><img alt="{esc(caption)}" src="data:image/png;base64,{png}">'
            f"<figcaption>{esc(caption)}</figcaption></figure>")


def render_html(st: Stats, title: str = "specmon approach statistics", fragment: bool = False) -> str:
    from . import plots

    o = st.overall()
    f = st.flights_summary()
    parts = [f"<h1>{esc(title)}</h1>",
             f"<p>specmon {esc(__version__)} · {o['approaches']} approaches"
             + (f" from {f['flights']} flights ({f['no_approach']} with no approach, {f['errors']} not judged)"
                if f else "") + "</p>",
             '<section id="summary"><h2>Summary</h2>',
             f"<p><b>Unstable rate {_pct(o['unstable_rate'])}</b> "
             f"(95 % {METHOD}: [{_pct(o['ci_low'])}, {_pct(o['ci_high'])}]) of the {o['decided']} approaches the "
             f"data decide: {o['violated']} unstable, {o['satisfied']} stable. "
             f"<span class=\"unknown\"><b>{o['unknown']} approaches ({_pct(o['unknown_rate'])}) are unknown</b>: "
             f"the data cannot decide them, and they are not counted as stable; the rate over all approaches lies "
             f"between {_pct(o['if_unknown_stable'])} (every unknown stable) and "
             f"{_pct(o['if_unknown_unstable'])} (every unknown unstable).</span></p>",
             "<p class=\"small\">An approach is unstable when a specification is violated, stable when every "
             "specification is satisfied, unknown otherwise. The Flight Safety Foundation puts unstable approaches "
             "at about 3.5–4 % of all approaches in airline operations (its own criteria, from flight data, "
             "not ADS-B).</p></section>"]
    parts.append('<section id="plots"><h2>Plots</h2>')
    parts.append(_figure_html("plot-runways", plots.runway_rates(st),
                              f"Unstable rate per runway with its {int(CONFIDENCE * 100)} % Wilson interval "
                              "(the unknown share beside it)"))
    parts.append(_figure_html("plot-heights", plots.first_violation_heights(st),
                              "Height above the threshold of the first violation, per first failing specification"))
    parts.append(_figure_html("plot-margins", plots.margin_histograms(st),
                              "Normalised margins per specification (negative: outside the bound)"))
    parts.append(_figure_html("plot-days", plots.time_series(st), "Unstable rate per day with its interval, "
                              "and the approaches judged per day"))
    parts.append("</section>")
    for by in DIMENSIONS:
        frame = st.rates(by)
        parts.append(f'<section id="rates-{by}"><h2>By {esc(DIMENSIONS[by])}</h2>'
                     + _rate_table(frame, by, f"table-{by}") + "</section>")
    ff = st.first_failing()
    parts.append('<section id="first-failing"><h2>First failing specification, by height band</h2>'
                 "<p class=\"small\">Unstable approaches, counted under the specification whose first violation "
                 "comes earliest, in the height band of that violation.</p>"
                 + _frame_table(ff, "table-first-failing") + "</section>")
    parts.append('<section id="margins"><h2>Normalised margins</h2>'
                 "<p class=\"small\">Each specification's worst margin in the window, divided by the bound's "
                 "width; quantiles over the approaches where it is known.</p>"
                 + _frame_table(st.margins(), "table-margins",
                                fmt_cols={c: "+.3f" for c in ("p5", "p25", "median", "p75", "p95")}) + "</section>")
    ur = st.unknown_reasons()
    parts.append('<section id="unknown-reasons"><h2>Why approaches are unknown</h2>'
                 + _frame_table(ur, "table-unknown-reasons", pct_cols=("share",)) + "</section>")
    if f and f.get("not_judged_reasons"):
        nj = pd.DataFrame([{"reason": k, "flights": v} for k, v in f["not_judged_reasons"].items()])
        parts.append('<section id="not-judged"><h2>Flights not judged</h2>'
                     + _frame_table(nj, "table-not-judged") + "</section>")
    body = "\n".join(parts) + f"\n<script>{SCRIPT}</script>"
    if fragment:
        return f'<div class="specmon-stats"><style>{CSS}</style>{body}</div>'
    return (f"<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<meta name=\"viewport\" content=\"width=device-width,initial-scale=1\"><title>{esc(title)}</title>"
            f"<style>{CSS}</style></head><body>\n{body}\n</body></html>\n")


def write_html(st: Stats, path=None, title: str = "specmon approach statistics") -> str:
    page = render_html(st, title)
    if path is not None:
        Path(path).write_text(page, encoding="utf-8")
    return page


__all__ = ["to_dict", "write_json", "write_csv", "render_html", "write_html", "display_id"]
