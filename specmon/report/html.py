"""A self-contained HTML report: one page, inline CSS, plots as inline base64 PNG.

Per approach: the header (runway and where it came from, window, datum, notes, data
quality), the verdict table, and the plots a pilot or engineer expects —

* each specification's bounded signal against its envelope over the distance to the
  threshold (the paper's figures: x decreasing to the right, towards the threshold;
  envelope shaded; violating samples and intervals in red), and Φ's normalised margin;
* the vertical profile (h vs x) against the 3° glidepath and the Φ5 cone, and the
  horizontal profile (y vs x) against the centreline and the Φ4 cone, over the whole
  approach segment with the judged window drawn bold;
* attitude and rates when the trace has them, estimate-vs-truth when it has
  ``true_*``/``est_*`` pairs (simulator runs);
* ``extra_sections``: (title, html) pairs a caller adds (perception diagnostics of a sim
  run or a campaign).  Their html is the caller's, inserted as is; their titles are escaped.

All text that comes from input files (callsigns, file names, reasons, notes) goes through
:func:`html.escape`.  matplotlib is imported here only, inside the drawing functions, with
the Agg backend and no pyplot (no global figure state).
"""

from __future__ import annotations

import base64
import html
import io
import math
import re
import textwrap
from pathlib import Path
from typing import Sequence

import numpy as np

from .. import __version__
from .. import signals as S
from ..verdict import SATISFIED, UNKNOWN, VIOLATED, Verdict
from ..result import ApproachResult, FlightResult
from ..spec import Spec
from ..units import FT
from . import common as C

COLOURS = {SATISFIED: "#1a7f37", VIOLATED: "#cf222e", UNKNOWN: "#9a6700", "error": "#8250df"}
_UNITS = {S.X: "m", S.Y: "m", S.H: "m", S.U: "m/s", S.V: "m/s", S.W: "m/s"}
DEFAULT_PLOT_LIMIT = 10  # flights with plots in one page; beyond, tables only (page size: ~80 KB each)

CSS = """
body{font-family:system-ui,-apple-system,Segoe UI,Helvetica,Arial,sans-serif;margin:1.5em auto;max-width:1100px;
color:#1f2328;padding:0 1em}
h1{font-size:1.5em}h2{font-size:1.25em;border-bottom:1px solid #d0d7de;padding-bottom:.2em;margin-top:2em}
h3{font-size:1.08em;margin-top:1.5em}
table{border-collapse:collapse;margin:.6em 0;font-size:.9em}
th,td{border:1px solid #d0d7de;padding:.25em .55em;text-align:left;vertical-align:top}
th{background:#f6f8fa}td.num{text-align:right;font-variant-numeric:tabular-nums}
.satisfied{color:#1a7f37;font-weight:600}.violated{color:#cf222e;font-weight:600}
.unknown{color:#9a6700;font-weight:600}.error{color:#8250df;font-weight:600}
dl.meta{display:grid;grid-template-columns:max-content auto;gap:.15em 1em;margin:.5em 0;font-size:.92em}
dl.meta dt{color:#57606a}dl.meta dd{margin:0}
figure{margin:1em 0}figure img{max-width:100%;height:auto;border:1px solid #eaeef2}
figcaption{font-size:.85em;color:#57606a}
ul.quality li{color:#9a6700}.note{color:#0969da}
footer{margin-top:3em;font-size:.8em;color:#57606a}
"""


def esc(value) -> str:
    return html.escape("" if value is None else str(value), quote=True)


# --------------------------------------------------------------------------------- page
def write_html(results: FlightResult | Sequence[FlightResult], path: str | Path, spec: Spec | None = None,
               extra_sections: Sequence[tuple[str, str]] | None = None, title: str = "specmon report",
               plot_limit: int = DEFAULT_PLOT_LIMIT) -> None:
    """Write one self-contained page for ``results`` (one flight or a fleet)."""
    Path(path).write_text(render_html(results, spec, extra_sections, title, plot_limit), encoding="utf-8")


def render_html(results: FlightResult | Sequence[FlightResult], spec: Spec | None = None,
                extra_sections: Sequence[tuple[str, str]] | None = None, title: str = "specmon report",
                plot_limit: int = DEFAULT_PLOT_LIMIT) -> str:
    if isinstance(results, FlightResult):
        results = [results]
    results = list(results)
    version = next((r.tool_version for r in results if r.tool_version), "") or __version__
    spec_name = spec.name if spec is not None else next((r.spec_name for r in results if r.spec_name), "")
    parts = [f"<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
             f"<meta name=\"viewport\" content=\"width=device-width,initial-scale=1\">"
             f"<title>{esc(title)}</title><style>{CSS}</style></head><body>",
             f"<h1>{esc(title)}</h1>",
             f"<p>specmon {esc(version)} · specification <b>{esc(spec_name)}</b>"
             f"{' — ' + esc(spec.title) if spec is not None and spec.title else ''} · {len(results)} "
             f"flight{'s' if len(results) != 1 else ''}</p>"]
    if len(results) > 1:
        parts.append(fleet_html(results))
    for i, r in enumerate(results):
        parts.append(flight_html(r, i, plots=i < plot_limit))
    if len(results) > plot_limit:
        parts.append(f"<p>Plots are drawn for the first {plot_limit} flights only, to keep the page small; "
                     f"write a page per flight for the others.</p>")
    for sec_title, sec_html in extra_sections or ():
        parts.append(f"<section class=\"extra\"><h2>{esc(sec_title)}</h2>\n{sec_html}\n</section>")
    parts.append("<footer>x is the horizontal distance to the runway threshold (positive on approach), "
                 "y the lateral deviation (positive left of the centreline looking in the landing direction), "
                 "h the height above the threshold; u, v, w the velocities along the approach, lateral and "
                 "descending. Robustness is the signed margin to the bound (positive inside); normalised by the "
                 "bound's width.</footer></body></html>\n")
    return "\n".join(parts)


def _status_cell(status: str) -> str:
    return f"<td class=\"{esc(status)}\">{esc(status)}</td>"


def fleet_html(results: list[FlightResult]) -> str:
    spec_ids: list[str] = []
    for r in results:
        for sid in C.flight_statuses(r):
            if sid not in spec_ids:
                spec_ids.append(sid)
    head = "".join(f"<th>{esc(c)}</th>" for c in ("file", "callsign", "runway", "outcome",
                                                  *(C.display_id(s) for s in spec_ids), "worst (normalised)", "error"))
    rows = []
    for i, r in enumerate(results):
        st = C.flight_statuses(r)
        cells = []
        for sid in spec_ids:
            s = st.get(sid)
            cells.append(f"<td class=\"{esc(s.status)}\" title=\"{esc(s.status)}\">{C.SYMBOLS[s.status]}</td>"
                         if s else "<td>–</td>")
        worst = C.worst_margin(r)
        worst_cell = f"{worst[1]:+.2f} {esc(C.display_id(worst[0]))}" if worst else ""
        error = r.error if r.error is not None else ("no approach found" if not r.approaches else "")
        rows.append(f"<tr><td><a href=\"#flight-{i + 1}\">{esc(r.source)}</a></td><td>{esc(r.label)}</td>"
                    f"<td>{esc(', '.join(dict.fromkeys(a.runway.name for a in r.approaches)))}</td>"
                    f"<td>{esc(', '.join(a.outcome for a in r.approaches))}</td>{''.join(cells)}"
                    f"<td class=\"num\">{worst_cell}</td><td class=\"error\">{esc(error)}</td></tr>")
    return f"<h2>Fleet</h2><table><thead><tr>{head}</tr></thead><tbody>{''.join(rows)}</tbody></table>"


def flight_html(r: FlightResult, i: int, plots: bool = True) -> str:
    ac = r.aircraft or {}
    ac_text = ", ".join(f"{k} {v}" for k, v in ac.items() if v not in (None, ""))
    parts = [f"<section id=\"flight-{i + 1}\"><h2>{esc(r.label)} <small>{esc(r.source)}</small></h2>",
             f"<dl class=\"meta\"><dt>format</dt><dd>{esc(r.format or '—')}</dd>"
             f"<dt>aircraft</dt><dd>{esc(ac_text or '—')}</dd></dl>"]
    if r.quality:
        parts.append(_quality_html(r.quality))
    error = r.error if r.error is not None else (None if r.approaches else "no approach found")
    if error is not None:
        parts.append(f"<p class=\"error\">not judged: {esc(error)}</p>")
    for a in r.approaches:
        parts.append(approach_html(r, a, plots))
    parts.append("</section>")
    return "\n".join(parts)


def _quality_html(findings) -> str:
    items = []
    for f in findings:
        span = ""
        if C.finite(f.t_start):
            span = f" ({esc(C.time_text(f.t_start))}" + (f" – {esc(C.time_text(f.t_end))}" if C.finite(f.t_end)
                                                          and f.t_end != f.t_start else "") + ")"
        items.append(f"<li>{esc(f.severity)}: {esc(f.kind)}: {esc(f.message)}{span}</li>")
    return f"<p>Data quality:</p><ul class=\"quality\">{''.join(items)}</ul>"


def verdict_table(a: ApproachResult) -> str:
    head = "".join(f"<th>{c}</th>" for c in ("spec", "name", "formula", "verdict", "robustness", "normalised",
                                             "first violation", "intervals", "reason"))
    rows = []
    for v in a.verdicts:
        rows.append(f"<tr><td><b>{esc(C.display_id(v.id))}</b></td><td>{esc(v.name)}</td><td>{esc(v.formula)}</td>"
                    f"{_status_cell(v.status)}<td class=\"num\">{esc(C.verdict_robustness_text(v, a.verdicts))}</td>"
                    f"<td class=\"num\">{esc(C.num(v.normalised))}</td><td>{esc(C.first_violation_text(v))}</td>"
                    f"<td class=\"num\">{len(v.intervals) or ''}</td><td>{esc(v.reason)}</td></tr>")
    return f"<table class=\"verdicts\"><thead><tr>{head}</tr></thead><tbody>{''.join(rows)}</tbody></table>"


def approach_html(r: FlightResult, a: ApproachResult, plots: bool = True) -> str:
    phi = next((v for v in a.verdicts if v.id == "phi"), None)
    # the heading says Φ's verdict, or the worst one when the specification file has no Φ
    head_label, head_status = ("Φ", phi.status) if phi is not None else ("overall", C.approach_status(a))
    meta = [("runway", C.runway_text(a)), ("outcome", a.outcome), ("window", C.window_text(a)),
            ("datum", C.datum_text(a)), ("velocities", getattr(a.trace, "velocity_basis", "") or "—")]
    dl = "".join(f"<dt>{k}</dt><dd>{esc(v)}</dd>" for k, v in meta)
    dl += "".join(f"<dt>note</dt><dd class=\"note\">{esc(n)}</dd>" for n in a.notes)
    parts = [f"<h3>Approach {a.index}: {esc(a.runway.name)} — "
             f"<span class=\"{esc(head_status)}\">{esc(head_label)} {esc(head_status)}</span></h3>",
             f"<dl class=\"meta\">{dl}</dl>"]
    if a.quality:
        parts.append(_quality_html(a.quality))
    parts.append(verdict_table(a))
    if plots:
        for caption, png in approach_figures(a):
            if png is None:
                parts.append(f"<p class=\"error\">{esc(caption)}</p>")
                continue
            parts.append(f"<figure><img alt=\"{esc(caption)}\" src=\"data:image/png;base64,{png}\">"
                         f"<figcaption>{esc(caption)}</figcaption></figure>")
    return "\n".join(parts)


# -------------------------------------------------------------------------------- plots
def approach_figures(a: ApproachResult) -> list[tuple[str, str | None]]:
    """(caption, base64 PNG) of each plot of an approach.  A plot that cannot be drawn
    (data no writer foresaw) comes back as (the reason, None): the page says so where the
    plot would be, and the rest of the report is still written."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    alpha = a.parameters.get("alpha")
    path = f"the {alpha:g}° glidepath" if C.finite(alpha) else "the glidepath"
    differing, same = split_truth_pairs(a.trace)
    truth_caption = "Estimate against truth over the distance to the threshold, and the estimation error."
    if same:
        truth_caption += f" The estimate equals the truth for {', '.join(same)}."
    plots = [
        ("Each specification's signal against its envelope (shaded) over the distance to the threshold; "
         "violating samples in red, hatched: gaps in the data.", lambda: spec_figure(a)),
        (f"Vertical profile against {path} and the Φ5 cone; horizontal profile against the centreline and the "
         "Φ4 cone. Bold: the judged window; hatched: gaps in the data.", lambda: profile_figure(a)),
        ("Attitude and angular rates over the distance to the threshold.", lambda: attitude_figure(a)),
        (truth_caption, lambda: truth_figure(a, differing) if differing else None),
    ]
    out: list[tuple[str, str | None]] = []
    with matplotlib.rc_context(_RC):
        for caption, draw in plots:
            try:
                fig = draw()
                if fig is not None:
                    out.append((caption, _png(fig)))
            except (ValueError, TypeError, IndexError, KeyError) as exc:
                out.append((f"{caption.split(';')[0].split('.')[0]}: not drawn ({type(exc).__name__}: {exc})", None))
    return out


_RC = {"font.size": 8.5, "axes.titlesize": 9, "axes.labelsize": 8.5, "legend.fontsize": 7.5,
       "axes.grid": True, "grid.alpha": 0.3, "lines.linewidth": 1.1, "figure.dpi": 90,
       "path.simplify": True, "agg.path.chunksize": 10000}


def _figure(width: float, height: float, rows: int = 1, cols: int = 1, right: float = 0.2):
    """A figure with fixed margins (inches).  Not the constrained layout engine: it doubles
    the drawing time, and the page must stay under about a second per approach."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height))
    FigureCanvasAgg(fig)
    left, top, bottom, gap_h, gap_w = 0.7, 0.3, 0.45, 0.75, 0.75
    axis_h = (height - top - bottom - (rows - 1) * gap_h) / rows
    axis_w = (width - left - right - (cols - 1) * gap_w) / cols
    fig.subplots_adjust(left=left / width, right=1 - right / width, bottom=bottom / height, top=1 - top / height,
                        hspace=gap_h / axis_h if rows > 1 else 0.2, wspace=gap_w / axis_w if cols > 1 else 0.2)
    return fig


def _png(fig) -> str:
    """PNG, quantised to a small palette: plots are flat colours, and this keeps the page a
    third of the size of a full-colour PNG."""
    from PIL import Image

    fig.canvas.draw()
    rgba = np.asarray(fig.canvas.buffer_rgba())
    img = Image.fromarray(rgba[..., :3]).quantize(colors=96, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE)
    buf = io.BytesIO()
    img.save(buf, format="png", optimize=True)
    return base64.b64encode(buf.getvalue()).decode("ascii")


def _mpl(text: str) -> str:
    """Text for matplotlib: a '$' would start mathtext."""
    return str(text).replace("$", r"\$")


def _x_axis(ax, x: np.ndarray) -> None:
    """The paper's orientation: x decreasing to the right, the threshold on the right."""
    finite = x[np.isfinite(x)]
    if len(finite):
        lo, hi = float(finite.min()), float(finite.max())
        pad = 0.02 * (hi - lo or 1.0)
        ax.set_xlim(hi + pad, lo - pad)
    ax.set_xlabel("distance to threshold x (m)")


def _clip_envelope(lo: np.ndarray, hi: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Replace ±inf bounds by values just past the signal's range, so they can be shaded."""
    vals = np.concatenate([s[np.isfinite(s)], lo[np.isfinite(lo)], hi[np.isfinite(hi)]])
    span = float(vals.max() - vals.min()) if len(vals) else 1.0
    top = (float(vals.max()) if len(vals) else 1.0) + span
    bottom = (float(vals.min()) if len(vals) else 0.0) - span
    return np.where(np.isfinite(lo), lo, bottom), np.where(np.isfinite(hi), hi, top)


def gap_indices(trace, factor: float = 4.0) -> np.ndarray:
    """Indices i where the step from sample i to i+1 is a gap: over ``factor`` times the
    median time step."""
    if len(trace) < 3:
        return np.array([], dtype=int)
    dt = np.diff(trace.t)
    med = float(np.median(dt))
    return np.flatnonzero(dt > factor * med) if med > 0 else np.array([], dtype=int)


def gap_spans(trace) -> list[tuple[float, float]]:
    """(x before, x after) of each gap in the samples; drawn grey: what happened there is
    unknown."""
    if not trace.has(S.X):
        return []
    x = trace[S.X]
    return [(float(x[i]), float(x[i + 1])) for i in gap_indices(trace)]


def _broken(trace, *arrays: np.ndarray) -> list[np.ndarray]:
    """The arrays with a NaN after each gap, so that lines are not drawn across it."""
    idx = gap_indices(trace) + 1
    return [np.insert(np.asarray(a, dtype=float), idx, np.nan) if len(idx) else a for a in arrays]


def _shade_gaps(ax, spans) -> None:
    for i, (a, b) in enumerate(spans):
        ax.axvspan(min(a, b), max(a, b), facecolor="none", edgecolor="#8c959f", hatch="///", lw=0,
                   label="gap in the data" if i == 0 else None)


def _mark_violations(ax, x, y, margin, v: Verdict | None) -> None:
    if margin is not None:
        bad = np.asarray(margin) < 0
        if bad.any():
            ax.scatter(x[bad], y[bad], s=9, color=COLOURS[VIOLATED], zorder=5, label="violation")
    if v is not None:  # each violation interval as a red band along the bottom of the panel
        for i in v.intervals:
            if C.finite(i.x_start) and C.finite(i.x_end):
                lo, hi = min(i.x_start, i.x_end), max(i.x_start, i.x_end)
                if hi - lo < 1e-9:  # one sample: give it a visible width
                    span = abs(float(np.nanmax(x) - np.nanmin(x))) or 1.0
                    lo, hi = lo - 0.002 * span, hi + 0.002 * span
                ax.axvspan(lo, hi, ymin=0.0, ymax=0.045, color=COLOURS[VIOLATED], alpha=0.85, lw=0)


def spec_figure(a: ApproachResult):
    """One panel per bound specification (Φ1..Φ5 and any other with an envelope), and Φ's
    normalised margin."""
    tr = a.trace
    if len(tr) == 0 or not tr.has(S.X):
        return None
    x = tr[S.X]
    # bound specifications have an envelope; Φ1..Φ5 get a panel even without one (it says
    # why they are unknown); STL specifications have neither and stay in the table
    panels = [v for v in a.verdicts if v.id != "phi" and (v.envelope is not None or re.fullmatch(r"phi\d+", v.id))]
    phi = next((v for v in a.verdicts if v.id == "phi"), None)
    count = len(panels) + (phi is not None)
    if count == 0:
        return None
    cols = 2
    rows = math.ceil(count / cols)
    fig = _figure(10.0, 2.35 * rows + 0.3, rows, cols)
    axes = fig.subplots(rows, cols, squeeze=False).ravel()
    gaps = gap_spans(tr)
    for ax, v in zip(axes, panels):
        _spec_panel(ax, v, tr, x)
        _shade_gaps(ax, gaps)
    if phi is not None:
        ax = axes[len(panels)]
        m = phi.normalised_margin
        ax.set_title(_mpl(f"Φ {phi.name}: normalised margin of Φ1 ∧ … ∧ Φ5 — {phi.status}"),
                     color=COLOURS.get(phi.status, "black"), loc="left", y=1.0, pad=3)
        if m is not None and len(m) == len(x) and np.isfinite(m).any():
            ax.plot(*_broken(tr, x, m), color="#24292f")
            ax.axhline(0.0, color=COLOURS[VIOLATED], lw=0.8, ls="--")
            ax.fill_between(x, 0, np.where(np.isfinite(m), np.maximum(m, 0), 0), color="#2da44e", alpha=0.12, lw=0)
            _mark_violations(ax, x, m, m, phi)
        else:
            _panel_note(ax, f"{phi.status}: {phi.reason or 'no margin'}")
        ax.set_ylabel("normalised margin")
        _shade_gaps(ax, gaps)
        _x_axis(ax, x)
    for ax in axes[count:]:
        ax.set_visible(False)
    return fig


def _panel_note(ax, text: str) -> None:
    """A message in place of a plot (why there is nothing to draw), wrapped to the panel."""
    ax.text(0.5, 0.5, _mpl(textwrap.fill(text, 55)), transform=ax.transAxes, ha="center", va="center",
            fontsize=8, color="#57606a", bbox={"facecolor": "white", "edgecolor": "none", "alpha": 0.9})
    ax.set_yticks([])


def _spec_panel(ax, v: Verdict, tr, x: np.ndarray) -> None:
    ax.set_title(_mpl(f"{C.display_id(v.id)} {v.name} — {v.status}"), color=COLOURS.get(v.status, "black"),
                 loc="left", y=1.0, pad=3)
    _x_axis(ax, x)
    if v.envelope is None or not v.signal or not tr.has(v.signal):
        _panel_note(ax, f"{v.status}: {v.reason or 'no envelope'}")
        return
    s = tr[v.signal]
    if any(np.ndim(e) and len(e) != len(s) for e in v.envelope):
        _panel_note(ax, f"{v.status}: the envelope has {len(v.envelope[0])} samples, the trace {len(s)}")
        return
    lo, hi = (np.broadcast_to(np.asarray(e, dtype=float), s.shape) for e in v.envelope)
    lo_c, hi_c = _clip_envelope(lo, hi, s)
    ax.fill_between(x, lo_c, hi_c, color="#2da44e", alpha=0.14, lw=0, label="envelope")
    for b in (lo, hi):
        if np.isfinite(b).any():
            ax.plot(x, np.where(np.isfinite(b), b, np.nan), color="#2da44e", lw=0.9)
    ax.plot(*_broken(tr, x, s), color="#0550ae", label=v.signal)
    _mark_violations(ax, x, s, v.margin if v.margin is not None and len(v.margin) == len(s) else None, v)
    finite = np.concatenate([s[np.isfinite(s)], lo[np.isfinite(lo)], hi[np.isfinite(hi)]])
    if len(finite):
        lo_v, hi_v = float(finite.min()), float(finite.max())
        pad = 0.08 * (hi_v - lo_v or 1.0)
        ax.set_ylim(lo_v - pad, hi_v + pad)
    ax.set_ylabel(f"{v.signal} ({_UNITS.get(v.signal, '')})" if v.signal in _UNITS else v.signal)


def _param(a: ApproachResult, *names: str) -> list[float] | None:
    vals = [a.parameters.get(n) for n in names]
    return [float(v) for v in vals] if all(C.finite(v) for v in vals) else None


def _verdict(a: ApproachResult, sid: str) -> Verdict | None:
    return next((v for v in a.verdicts if v.id == sid), None)


def profile_figure(a: ApproachResult):
    full = a.approach_trace if a.approach_trace is not None and len(a.approach_trace) else a.trace
    if full is None or len(full) == 0 or not full.has(S.X, S.H):
        return None
    fig = _figure(10.0, 6.2, 2, 1, right=0.6)
    ax_v, ax_h = fig.subplots(2, 1)
    xf, hf = full[S.X], full[S.H]
    xw = a.trace[S.X] if len(a.trace) else np.array([])
    xs = np.linspace(np.nanmax(xf), min(np.nanmin(xf), 0.0), 400)
    tand = lambda deg: math.tan(math.radians(deg))  # noqa: E731

    # vertical: glidepath through the aim point d past the threshold (paper's Φ5 geometry)
    vals = _param(a, "alpha", "d", "t", "alpha_h")
    if vals is not None:
        alpha, d, t, alpha_h = vals
        lower = np.maximum((xs + d - t) * tand(alpha - alpha_h), 0.0)
        upper = np.maximum((xs + d + t) * tand(alpha + alpha_h), 0.0)
        ax_v.fill_between(xs, lower, upper, color="#2da44e", alpha=0.13, lw=0, label="Φ5 cone")
        ax_v.plot(xs, np.maximum((xs + d) * tand(alpha), 0.0), color="#2da44e", ls="--",
                  label=f"{alpha:g}° glidepath (aim point {d:.0f} m)")
    else:
        gp, tch = a.runway.glidepath_deg, a.runway.tch_m
        ax_v.plot(xs, np.maximum(tch + xs * tand(gp), 0.0), color="#2da44e", ls="--", label=f"{gp:g}° glidepath")
    ax_v.plot(*_broken(full, xf, hf), color="#8c959f", lw=0.9, label="approach")
    if len(xw):
        ax_v.plot(*_broken(a.trace, xw, a.trace[S.H]), color="#0550ae", lw=1.8, label="judged window")
        p5 = _verdict(a, "phi5")
        if p5 is not None and p5.margin is not None and len(p5.margin) == len(xw):
            _mark_violations(ax_v, xw, a.trace[S.H], p5.margin, p5)
        ax_v.axvline(xw[0], color="#57606a", lw=0.7, ls=":")
    gaps = gap_spans(full)
    _shade_gaps(ax_v, gaps)
    _shade_gaps(ax_h, gaps)
    ax_v.axvline(0.0, color="black", lw=0.7)
    ax_v.set_ylim(min(0.0, float(np.nanmin(hf))) - 5, float(np.nanmax(hf)) * 1.1 + 5)
    ax_v.set_ylabel("height above threshold h (m)")
    unresolved = a.datum is not None and not a.datum.resolved
    ax_v.set_title(f"vertical profile — {_mpl(a.runway.name)}"
                   + (" (altitude datum unresolved: heights approximate)" if unresolved else ""),
                   loc="left", y=1.0, pad=3, color="#9a6700" if unresolved else "black")
    sec = ax_v.secondary_yaxis("right", functions=(lambda m: m / FT, lambda f: f * FT))
    sec.set_ylabel("ft")
    ax_v.legend(loc="upper right", ncols=2)
    _x_axis(ax_v, np.append(xf, 0.0))

    # horizontal: centreline and the Φ4 cone
    ax_h.axhline(0.0, color="black", lw=0.7, label="centreline")
    yf = full[S.Y] if full.has(S.Y) else None
    ylim = 10.0
    cone = _param(a, "d_r", "beta")
    if cone is not None:
        d_r, beta = cone
        half = (xs + d_r) * tand(beta)
        ax_h.fill_between(xs, -half, half, color="#2da44e", alpha=0.13, lw=0,
                          label=f"Φ4 cone (±{d_r * tand(beta):.0f} m at the threshold)")
        ax_h.plot(xs, half, color="#2da44e", lw=0.8)
        ax_h.plot(xs, -half, color="#2da44e", lw=0.8)
    if yf is not None:
        ax_h.plot(*_broken(full, xf, yf), color="#8c959f", lw=0.9, label="approach")
        # scaled to the track near the window, not to the cone (hundreds of metres wide far
        # out) nor to the intercept, so that the deviations that are judged stay visible
        near = xf <= 2.0 * (float(xw[0]) if len(xw) else np.inf)
        ylim = max(ylim, 1.5 * float(np.nanmax(np.abs(yf[near]), initial=0.0)))
    if len(xw) and a.trace.has(S.Y):
        ax_h.plot(*_broken(a.trace, xw, a.trace[S.Y]), color="#0550ae", lw=1.8, label="judged window")
        p4 = _verdict(a, "phi4")
        if p4 is not None and p4.margin is not None and len(p4.margin) == len(xw):
            _mark_violations(ax_h, xw, a.trace[S.Y], p4.margin, p4)
        ax_h.axvline(xw[0], color="#57606a", lw=0.7, ls=":")
    ax_h.set_ylim(-ylim, ylim)
    ax_h.set_ylabel("lateral deviation y (m, + left)")
    ax_h.set_title("horizontal profile", loc="left", y=1.0, pad=3)
    ax_h.legend(loc="best", ncols=2)
    _x_axis(ax_h, np.append(xf, 0.0))
    return fig


def attitude_figure(a: ApproachResult):
    tr = a.trace
    angles = [c for c in (S.PHI, S.THETA, S.PSI) if tr.has(c)]
    rates = [c for c in (S.P, S.Q, S.R) if tr.has(c)]
    if not (angles or rates) or not tr.has(S.X):
        return None
    x = tr[S.X]
    n = (1 if angles else 0) + (1 if rates else 0)
    fig = _figure(10.0, 2.5 * n + 0.3, n)
    axes = list(fig.subplots(n, 1, squeeze=False).ravel())
    if angles:
        ax = axes.pop(0)
        for c in angles:
            vals = tr[c]
            label = {S.PHI: "φ roll", S.THETA: "θ pitch", S.PSI: "ψ − runway heading"}[c]
            if c == S.PSI:  # heading relative to the runway, wrapped, so it shares the axis
                vals = (vals - a.runway.heading_deg + 180.0) % 360.0 - 180.0
            ax.plot(*_broken(tr, x, vals), label=label)
        ax.set_ylabel("deg")
        ax.set_title("attitude", loc="left", y=1.0, pad=3)
        ax.legend(loc="upper right", ncols=3)
        _x_axis(ax, x)
    if rates:
        ax = axes.pop(0)
        for c in rates:
            ax.plot(*_broken(tr, x, tr[c]), label=c)
        ax.set_ylabel("deg/s")
        ax.set_title("angular rates", loc="left", y=1.0, pad=3)
        ax.legend(loc="upper right", ncols=3)
        _x_axis(ax, x)
    return fig


def truth_pairs(trace) -> list[str]:
    """Signals with both ``true_<name>`` and ``est_<name>`` columns."""
    cols = set(trace.data.columns)
    return [c[len(S.TRUE_PREFIX):] for c in trace.data.columns
            if c.startswith(S.TRUE_PREFIX) and S.EST_PREFIX + c[len(S.TRUE_PREFIX):] in cols]


def split_truth_pairs(trace) -> tuple[list[str], list[str]]:
    """(signals whose estimate differs from the truth, signals where it is the truth): only
    the first are worth a plot (a run with noise on y alone has a dozen identical pairs)."""
    differing, same = [], []
    for name in truth_pairs(trace):
        truth, est = trace[S.TRUE_PREFIX + name], trace[S.EST_PREFIX + name]
        (same if np.array_equal(truth, est, equal_nan=True) else differing).append(name)
    return differing, same


def truth_figure(a: ApproachResult, names: list[str] | None = None):
    tr = a.trace
    pairs = truth_pairs(tr) if names is None else names
    if not pairs or not tr.has(S.X):
        return None
    x = tr[S.X]
    fig = _figure(10.0, 2.2 * len(pairs) + 0.3, len(pairs), 2)
    axes = fig.subplots(len(pairs), 2, squeeze=False)
    for (ax_v, ax_e), name in zip(axes, pairs):
        truth, est = tr[S.TRUE_PREFIX + name], tr[S.EST_PREFIX + name]
        unit = _UNITS.get(name, "deg" if name in S.ATTITUDE[:3] else "")
        ax_v.plot(*_broken(tr, x, truth), color="#24292f", label="truth")
        ax_v.plot(*_broken(tr, x, est), color="#bc4c00", lw=0.9, label="estimate")
        ax_v.set_ylabel(f"{_mpl(name)} ({unit})" if unit else _mpl(name))
        ax_v.legend(loc="upper right", ncols=2)
        err = est - truth
        ax_e.plot(*_broken(tr, x, err), color="#bc4c00", lw=0.9)
        ax_e.axhline(0.0, color="black", lw=0.6)
        finite = err[np.isfinite(err)]
        stats = f"mean |e| {np.mean(np.abs(finite)):.3g}, sd {np.std(finite):.3g}" if len(finite) else "no data"
        ax_e.set_title(_mpl(f"{name} error: {stats}"), loc="left", y=1.0, pad=3)
        ax_e.set_ylabel(f"estimate − truth ({unit})" if unit else "estimate − truth")
        _x_axis(ax_v, x)
        _x_axis(ax_e, x)
    return fig
