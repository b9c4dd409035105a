"""Approach statistics of a results table: unstable-approach rates that people read.

    Stats.of(approaches, flights) -> Stats
    stats.rates("runway")          # per runway | operator | aircraft_type | hour | day
    stats.first_failing()          # which specification fails first, in which height band
    stats.margins()                # normalised margins per specification (quantiles, histograms)
    stats.unknown_reasons()        # why approaches could not be decided

Definitions (the same in every table, plot and export):

- An approach is *unstable* when its worst verdict is violated (some specification failed;
  Φ, their conjunction, then fails too), *stable* when every verdict is satisfied, and
  *undecided* (unknown) otherwise: a missing V_so, a gap, a track that stops early, a datum
  that cannot be fixed.  Unknown is never counted as stable.
- The unstable rate is ``violated / (violated + satisfied)``: the rate among the approaches
  the data decide, with its **Wilson score interval** (95 % by default; small counts are the
  rule per operator or day, where the normal approximation fails and Clopper–Pearson is
  needlessly wide).  The interval is scipy's (``scipy.stats.binomtest(...).proportion_ci``).
- Beside every rate: the unknown rate ``unknown / approaches``, the bounds the rate would
  have if every undecided approach were stable or unstable (``violated / approaches`` and
  ``(violated + unknown) / approaches``), and the commonest reasons.
- First failing specification: among the unstable approaches, the specification (not Φ)
  whose first violation comes earliest; its height band is that violation's height above
  the threshold.
"""

from __future__ import annotations

import math
import re
from collections import Counter
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from ..report.common import display_id
from ..units import FT

DIMENSIONS = {"runway": "runway", "operator": "operator (ICAO prefix of the callsign)",
              "aircraft_type": "aircraft type", "hour": "hour of day (UTC)", "day": "day (UTC)"}
#: height bands of the first violation, feet above the threshold (upper bound exclusive)
HEIGHT_BANDS = ((1000, math.inf, "≥ 1000 ft"), (500, 1000, "500–1000 ft"), (300, 500, "300–500 ft"),
                (100, 300, "100–300 ft"), (50, 100, "50–100 ft"), (-math.inf, 50, "< 50 ft"))
UNKNOWN_HEIGHT = "height unknown"
CONFIDENCE = 0.95
METHOD = "Wilson score interval"


def wilson(k: int, n: int, confidence: float = CONFIDENCE) -> tuple[float, float]:
    """The Wilson score interval of ``k`` successes in ``n`` trials (NaN, NaN for n = 0)."""
    if n == 0:
        return math.nan, math.nan
    from scipy.stats import binomtest

    ci = binomtest(int(k), int(n)).proportion_ci(confidence_level=confidence, method="wilson")
    return float(ci.low), float(ci.high)


_NUMBER = re.compile(r"[-+]?\d+(?:[.,]\d+)?(?:e[-+]?\d+)?")


def reason_class(reason: str | None) -> str:
    """A reason without its numbers, so that like reasons count together: ``gap of # s in the
    data at x = # m``."""
    if not reason or (isinstance(reason, float) and math.isnan(reason)):
        return "no reason given"
    text = _NUMBER.sub("#", str(reason)).split(";")[0].strip()
    return text[:140]


@dataclass
class Stats:
    approaches: pd.DataFrame
    flights: pd.DataFrame | None = None
    confidence: float = CONFIDENCE
    spec_ids: list[str] = field(default_factory=list)

    @classmethod
    def of(cls, approaches: pd.DataFrame, flights: pd.DataFrame | None = None,
           confidence: float = CONFIDENCE) -> "Stats":
        ids = [c[: -len("_status")] for c in approaches.columns if c.endswith("_status") and c != "status"]
        a = approaches.copy()
        if "t_start" in a and len(a):
            stamps = pd.to_datetime(a["t_start"], unit="s", utc=True)
            a["hour"] = stamps.dt.strftime("%H")
            a["day"] = stamps.dt.strftime("%Y-%m-%d")
        else:
            a["hour"], a["day"] = pd.Series(dtype="string"), pd.Series(dtype="string")
        for col in ("runway", "operator", "aircraft_type"):
            if col not in a:
                a[col] = None
            a[col] = a[col].astype(object).where(a[col].notna(), "(none)").astype(str)
        a["unknown_reason"] = [_unknown_reason(r, ids) for r in a.to_dict("records")] if len(a) else []
        return cls(a, flights, confidence, ids)

    @property
    def conjuncts(self) -> list[str]:
        """The specifications other than Φ (their first violations and margins are compared)."""
        return [s for s in self.spec_ids if s != "phi"]

    # --- rates ------------------------------------------------------------------------------
    def overall(self) -> dict:
        return _rate_row(self.approaches, self.confidence)

    def rates(self, by: str) -> pd.DataFrame:
        """One row per value of ``by`` (runway, operator, aircraft_type, hour, day)."""
        if by not in DIMENSIONS:
            raise ValueError(f"rates by one of {', '.join(DIMENSIONS)}, not {by!r}")
        rows = [{by: key, **_rate_row(group, self.confidence)}
                for key, group in self.approaches.groupby(by, sort=True)]
        frame = pd.DataFrame(rows, columns=[by, *_RATE_COLUMNS])
        if by in ("runway", "operator", "aircraft_type"):
            frame = frame.sort_values(["approaches", by], ascending=[False, True], kind="stable")
        return frame.reset_index(drop=True)

    # --- where it fails ----------------------------------------------------------------------
    def first_failing(self) -> pd.DataFrame:
        """Per unstable approach: the first failing specification and the height band of its first
        violation; counted per (specification, band)."""
        rows = [_first_failure(r, self.conjuncts) for r in self.approaches.to_dict("records")
                if r.get("status") == "violated"]
        rows = [r for r in rows if r is not None]
        bands = [b for _, _, b in HEIGHT_BANDS] + [UNKNOWN_HEIGHT]
        if not rows:
            return pd.DataFrame(columns=["spec", *bands, "total"])
        frame = pd.DataFrame(rows, columns=["spec", "band", "h_ft"])
        table = pd.crosstab(frame["spec"], frame["band"]).reindex(columns=bands, fill_value=0)
        table["total"] = table.sum(axis=1)
        order = sorted(table.index, key=lambda s: self.conjuncts.index(s) if s in self.conjuncts else 99)
        return table.loc[order].reset_index()

    def first_violation_heights(self) -> pd.DataFrame:
        """(spec, h_ft) of every unstable approach's first violation, for plots."""
        rows = [_first_failure(r, self.conjuncts) for r in self.approaches.to_dict("records")
                if r.get("status") == "violated"]
        return pd.DataFrame([r for r in rows if r is not None], columns=["spec", "band", "h_ft"])

    def margins(self) -> pd.DataFrame:
        """Quantiles of each specification's normalised margin over the approaches that have one."""
        rows = []
        for sid in self.spec_ids:
            col = f"{sid}_normalised"
            if col not in self.approaches:
                continue
            v = pd.to_numeric(self.approaches[col], errors="coerce").to_numpy(dtype=float)
            v = v[np.isfinite(v)]
            q = np.quantile(v, [0.05, 0.25, 0.5, 0.75, 0.95]) if len(v) else [math.nan] * 5
            rows.append({"spec": display_id(sid), "approaches": int(len(v)), "below_zero": int((v < 0).sum()),
                         "p5": q[0], "p25": q[1], "median": q[2], "p75": q[3], "p95": q[4]})
        return pd.DataFrame(rows, columns=["spec", "approaches", "below_zero", "p5", "p25", "median", "p75", "p95"])

    def margin_values(self, spec_id: str) -> np.ndarray:
        col = f"{spec_id}_normalised"
        if col not in self.approaches:
            return np.array([])
        v = pd.to_numeric(self.approaches[col], errors="coerce").to_numpy(dtype=float)
        return v[np.isfinite(v)]

    def unknown_reasons(self, top: int = 12) -> pd.DataFrame:
        counts = Counter(r for r in self.approaches["unknown_reason"] if isinstance(r, str))
        n = len(self.approaches)
        rows = [{"reason": k, "approaches": v, "share": v / n if n else math.nan} for k, v in counts.most_common(top)]
        return pd.DataFrame(rows, columns=["reason", "approaches", "share"])

    def flights_summary(self) -> dict:
        """What the flights table says beyond the approaches: flights read, with no approach, with errors."""
        f = self.flights
        if f is None or not len(f):
            return {}
        no_approach = f["no_approach"].astype(bool) if "no_approach" in f else pd.Series(False, index=f.index)
        error = f["error"].notna() & ~no_approach if "error" in f else pd.Series(False, index=f.index)
        not_judged = int(pd.to_numeric(f.get("not_judged", 0)).sum())
        return {"flights": int(len(f)), "with_approaches": int((pd.to_numeric(f["approaches"]) > 0).sum()),
                "no_approach": int(no_approach.sum()), "errors": int(error.sum()),
                "approaches_not_judged": not_judged,
                "not_judged_reasons": dict(Counter(reason_class(_after_file(e)) for e in f.loc[error, "error"])
                                           .most_common(8))}

    # --- exports ------------------------------------------------------------------------------
    def to_dict(self) -> dict:
        from .report import to_dict

        return to_dict(self)

    def to_json(self, path=None) -> str:
        from .report import write_json

        return write_json(self, path)

    def to_csv(self, path=None) -> str:
        from .report import write_csv

        return write_csv(self, path)

    def to_html(self, path=None, title: str = "specmon approach statistics") -> str:
        from .report import write_html

        return write_html(self, path, title)

    def _repr_html_(self) -> str:
        from .report import render_html

        return render_html(self, fragment=True)

    def __repr__(self) -> str:
        o = self.overall()
        return (f"<specmon.Stats: {o['approaches']} approaches, unstable {_pct(o['unstable_rate'])} "
                f"[{_pct(o['ci_low'])}, {_pct(o['ci_high'])}] of {o['decided']} decided, "
                f"{_pct(o['unknown_rate'])} unknown>")


_RATE_COLUMNS = ["approaches", "violated", "satisfied", "unknown", "decided", "unstable_rate", "ci_low", "ci_high",
                 "if_unknown_stable", "if_unknown_unstable", "unknown_rate", "unknown_reasons"]


def _rate_row(group: pd.DataFrame, confidence: float) -> dict:
    status = group["status"].astype(str) if "status" in group else pd.Series(dtype=str)
    n = int(len(group))
    v, s = int((status == "violated").sum()), int((status == "satisfied").sum())
    u = n - v - s
    decided = v + s
    low, high = wilson(v, decided, confidence)
    reasons = Counter(r for r in group["unknown_reason"] if isinstance(r, str)) if "unknown_reason" in group \
        else Counter()
    return {"approaches": n, "violated": v, "satisfied": s, "unknown": u, "decided": decided,
            "unstable_rate": v / decided if decided else math.nan, "ci_low": low, "ci_high": high,
            "if_unknown_stable": v / n if n else math.nan, "if_unknown_unstable": (v + u) / n if n else math.nan,
            "unknown_rate": u / n if n else math.nan,
            "unknown_reasons": "; ".join(f"{k} ({c})" for k, c in reasons.most_common(3))}


def _unknown_reason(row: dict, ids: list[str]) -> str | None:
    """Why an undecided approach is undecided: the first unknown specification (Φ last) and its reason."""
    if row.get("status") != "unknown":
        return None
    order = [s for s in ids if s != "phi"] + [s for s in ids if s == "phi"]
    for sid in order:
        if row.get(f"{sid}_status") == "unknown":
            return f"{display_id(sid)}: {reason_class(row.get(f'{sid}_reason'))}"
    return "no reason given"


def _first_failure(row: dict, conjuncts: list[str]):
    best = None
    for k, sid in enumerate(conjuncts):
        if row.get(f"{sid}_status") != "violated":
            continue
        t = row.get(f"{sid}_first_t")
        t = t if t is not None and np.isfinite(t) else math.inf
        if best is None or (t, k) < best[0]:
            best = ((t, k), sid)
    if best is None:
        return None
    sid = best[1]
    h = row.get(f"{sid}_first_h")
    if h is None or not np.isfinite(h):
        return display_id(sid), UNKNOWN_HEIGHT, math.nan
    h_ft = float(h) / FT
    band = next(b for lo, hi, b in HEIGHT_BANDS if lo <= h_ft < hi)
    return display_id(sid), band, h_ft


def _after_file(error: str) -> str:
    """An error line without the file name it starts with (``FILE: problem``)."""
    text = str(error)
    m = re.match(r"^\S+?\.(?:parquet|pq|csv|gz|json|tlog|bin|log|ulg)(?::[^:]*?\d+)?:\s*", text)
    return text[m.end():] if m else text


def _pct(x) -> str:
    return "—" if x is None or not np.isfinite(x) else f"{100 * x:.1f} %"


__all__ = ["Stats", "wilson", "reason_class", "DIMENSIONS", "HEIGHT_BANDS", "METHOD"]
