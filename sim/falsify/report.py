"""The HTML report of a campaign: summary, plots, each counterexample with its diagnosis.

It is :func:`specmon.report.html.write_html` (the counterexamples judged as ``specmon check``
judges a trace, with their plots) plus campaign sections (``extra_sections``): the summary
table, the sweep table, the satisfaction plots, the causes' spread, and per
counterexample its parameters, the diagnosis with its evidence and the replay command.
"""

from __future__ import annotations

import base64
import html
import json
import shlex
from pathlib import Path
from typing import Sequence

from .campaign import CampaignResult
from .diagnose import Diagnosis, spread


def _table(rows: Sequence[Sequence], head: Sequence[str]) -> str:
    out = ["<table><tr>" + "".join(f"<th>{html.escape(str(h))}</th>" for h in head) + "</tr>"]
    for r in rows:
        out.append("<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in r) + "</tr>")
    return "".join(out) + "</table>"


def _fmt(v) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    if isinstance(v, list):
        return "[" + ", ".join(_fmt(x) for x in v[:6]) + (", ..." if len(v) > 6 else "") + "]"
    return str(v)


def summary_rows(result: CampaignResult) -> list[tuple[str, str]]:
    c = result.campaign
    falsified = [r for r in result.records if r.falsified]
    specs = {}
    for r in result.records:
        for k, s in r.statuses.items():
            if s == "violated":
                specs[k] = specs.get(k, 0) + 1
    rows = [("campaign", f"{c.name} ({c.origin})"), ("kind / method", f"{c.kind} / {c.method}"),
            ("source in the loop", c.source), ("objective", c.objective),
            ("parameters", ", ".join(f"{p.name} {_fmt(p.to_dict().get('range', p.to_dict().get('values')))}"
                                     for p in c.space.parameters) or "—"),
            ("fixed", ", ".join(f"{k} = {_fmt(v)}" for k, v in c.fixed.items()) or "—"),
            ("runs", f"{len(result.records)} of a budget of {c.budget} ({result.flown} flown now, "
                     f"{result.reused} from the record)"),
            ("falsifying runs", f"{len(falsified)}" + (f"; first at run {result.first_falsifying}"
                                                       if falsified else "")),
            ("violations per specification", ", ".join(f"{k}: {n}" for k, n in sorted(specs.items())) or "none"),
            ("stopped", result.stop), ("wall time", f"{result.wall_s:.1f} s on {result.executor}")]
    if result.records:
        best = min(result.records, key=lambda r: r.objective)
        rows.append(("lowest objective", f"{best.objective:.4g} at run {best.index + 1}: "
                                         + ", ".join(f"{k} = {_fmt(v)}" for k, v in best.params.items()
                                                     if not k.startswith("levels."))))
    return rows


def sweep_table(result: CampaignResult, paper: dict | None = None) -> str:
    rows = []
    corners = any("random" in row for row in result.sweep)
    level = lambda v, none="—": _fmt(v) if v is not None else none  # noqa: E731
    for row in result.sweep:
        ref = (paper or {}).get(row["parameter"], ("", ""))
        rnd = row.get("random") or {}
        extra = (level(rnd.get("tolerable")), level(rnd.get("failing"), "none failed")) if corners else ()
        rows.append((row["parameter"], level(row["tolerable"]), level(row["failing"], "none failed"),
                     ", ".join(row["failed_specs"]) or "—", *extra, ref[0], ref[1], row["runs"],
                     f"{row['wall_s']:.0f} s",
                     " ".join(f"{_fmt(k)}: {v * 100:.0f} %" for k, v in (row.get("valid_share") or {}).items())))
    head = ("parameter", "tolerable (here)", "first failing", "fails")
    head += ("random only: tolerable", "random only: first failing") if corners else ()
    return _table(rows, head + ("paper", "paper fails", "runs", "wall", "frames with a pose, per level (vision)"))


def diagnosis_html(d: Diagnosis, cex: Path | None, base: Path) -> str:
    parts = [f"<p><b>cause: {html.escape(d.cause)}</b>"
             + (" (every error within its budget)" if d.within_budgets else "") + "</p><ul>"]
    parts += [f"<li>{html.escape(e)}</li>" for e in d.evidence]
    parts.append("</ul>")
    if cex is not None:
        rel = cex.relative_to(base) if cex.is_relative_to(base) else cex
        parts.append(f"<p>trace: <a href=\"{html.escape(str(rel))}\">{html.escape(str(rel))}</a>; replay: "
                     f"<code>specmon sim --replay {html.escape(shlex.quote(str(cex)))}</code></p>")
    return "".join(parts)


def _judged(cex: Path, spec):
    """The counterexample's trace file judged as ``specmon check`` judges it (its plots)."""
    from specmon.adapters.native import read

    from ..judge import check

    from specmon.errors import InputError

    try:
        flight = check(read(str(cex)), spec)
    except InputError:  # e.g. stopped early a sample into the window: too short for the offline check
        return None
    return None if flight.error else flight


def write_campaign_html(result: CampaignResult, path: str | Path, figures: Sequence[Path] = (),
                        diagnoses: dict[int, Diagnosis] | None = None, paper_sweep: dict | None = None,
                        region: dict | None = None, limit: int = 10) -> Path:
    from specmon.report.html import write_html
    from specmon.spec import load_spec

    path = Path(path)
    base = path.parent
    spec = load_spec(result.campaign.spec)
    sections = [("Campaign", _table(summary_rows(result), ("", "")))]
    if result.sweep:
        sections.append(("Tolerable levels, one parameter at a time", sweep_table(result, paper_sweep)))
    if region is not None:
        paper = result.campaign.paper_region
        rows = [(k, f"[{a:.1f}, {b:.1f}]", f"[{paper[k][0]:g}, {paper[k][1]:g}]" if k in paper else "—")
                for k, (a, b) in region.items()]
        sections.append(("Acceptable region (deviations at x0, m)",
                         _table(rows, ("deviation", "here", "the paper's"))))
    for fig in figures:
        data = base64.b64encode(Path(fig).read_bytes()).decode()
        sections.append((Path(fig).stem, f'<img alt="{html.escape(Path(fig).stem)}" '
                                         f'src="data:image/png;base64,{data}" style="max-width:100%">'))
    diagnoses = diagnoses or {}
    if diagnoses:
        s = spread(list(diagnoses.values()))
        sections.append(("Causes of the counterexamples",
                         _table([(k, n) for k, n in s.items()], ("cause", "counterexamples"))))
    flights = []
    records = {r.index: r for r in result.records}
    for index, cex in sorted(result.counterexamples.items())[:limit]:
        r = records[index]
        params = ", ".join(f"{k} = {_fmt(v)}" for k, v in r.params.items())
        dev = r.deviation_at_x0
        at_x0 = (f"; deviation at x0: y {dev['y']:+.2f} m, h {dev['h']:+.2f} m" if dev else "")
        body = (f"<p>run {index + 1}: {html.escape(params)}{html.escape(at_x0)}</p><p>stop: "
                f"{html.escape(r.stop_reason)}; statuses: {html.escape(json.dumps(r.statuses))}</p>")
        if index in diagnoses:
            body += diagnosis_html(diagnoses[index], cex, base)
        else:
            rel = cex.relative_to(base) if cex.is_relative_to(base) else cex
            body += (f"<p>trace: <a href=\"{html.escape(str(rel))}\">{html.escape(str(rel))}</a>; replay: "
                     f"<code>specmon sim --replay {html.escape(shlex.quote(str(cex)))}</code></p>")
        sections.append((f"Counterexample {index + 1}", body))
        judged = _judged(cex, spec) if len(flights) < limit else None
        if judged is not None:
            flights.append(judged)
    write_html(flights, path, spec, extra_sections=sections, title=f"specmon falsify: {result.campaign.name}")
    return path
