"""What every report writer shares: display names, units, number formatting, summaries.

Pure functions of the result objects (:mod:`specmon.result`); no I/O here.
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass

import numpy as np

from .. import signals as S
from ..verdict import SATISFIED, UNKNOWN, VIOLATED, Verdict
from ..result import ApproachResult, FlightResult
from ..units import FPM, FT, KT

# Worst first: a flight's status for a specification is the worst over its approaches.
STATUS_RANK = {VIOLATED: 0, UNKNOWN: 1, SATISFIED: 2}
SYMBOLS = {SATISFIED: "✓", VIOLATED: "✗", UNKNOWN: "?"}

_POSITION = {S.X, S.Y, S.H}
_VELOCITY = {S.U, S.V, S.W}


def display_id(spec_id: str) -> str:
    """``phi`` → Φ, ``phi3`` → Φ3; a user's specification keeps its own id."""
    if spec_id == "phi":
        return "Φ"
    if spec_id.startswith("phi") and spec_id[3:].isdigit():
        return "Φ" + spec_id[3:]
    return spec_id


def unit_of(verdict: Verdict) -> str:
    """The SI unit of a verdict's robustness: that of its bounded signal.

    Φ mixes metres and m/s (it is the minimum over Φ1..Φ5), so it has no unit; its
    normalised robustness is the comparable figure.
    """
    if verdict.signal in _POSITION:
        return "m"
    if verdict.signal in _VELOCITY:
        return "m/s"
    return ""


def aviation(value: float | None, verdict: Verdict) -> str:
    """The robustness in the units a pilot reads: ft for positions, kt for speeds, fpm for w."""
    if not finite(value):
        return ""
    if verdict.signal in _POSITION:
        return f"{value / FT:+.0f} ft"
    if verdict.signal == S.W:
        return f"{value / FPM:+.0f} fpm"
    if verdict.signal in _VELOCITY:
        return f"{value / KT:+.1f} kt"
    return ""


def finite(value) -> bool:
    return value is not None and isinstance(value, (int, float, np.floating, np.integer)) and math.isfinite(value)


def num(value, fmt: str = "+.2f", missing: str = "—") -> str:
    """A number for people: two decimals, or two significant digits below 0.1 (a margin of
    0.004 m/s must not read as +0.00)."""
    if not finite(value):
        return missing
    value = float(value)
    if fmt == "+.2f" and value != 0 and abs(value) < 0.095:
        return format(value, "+.2g")
    return format(value, fmt)


def robustness_text(v: Verdict, with_aviation: bool = True) -> str:
    """``+0.84 m/s (+1.6 kt)`` when exact; the interval ``[−26.00, +2.60] m/s`` when data are
    missing (unknown samples count as −∞ / +∞, so the exact value lies in between)."""
    unit = unit_of(v)
    if v.lower is not None and v.upper is not None and v.lower != v.upper:
        return f"[{num(v.lower, missing='−∞')}, {num(v.upper, missing='+∞')}] {unit}".rstrip()
    if not finite(v.robustness):
        return "—"
    text = f"{num(v.robustness)} {unit}".rstrip()
    av = aviation(v.robustness, v) if with_aviation else ""
    return f"{text} ({av})" if av else text


def phi_robustness_text(phi: Verdict, conjuncts: list[Verdict]) -> str:
    """Φ's robustness is that of its worst conjunct: say which, in that conjunct's unit."""
    text = robustness_text(phi, False)
    if finite(phi.robustness) and phi.lower == phi.upper:
        for v in conjuncts:
            if finite(v.robustness) and v.robustness == phi.robustness:
                unit = unit_of(v)
                return f"{num(phi.robustness)} {unit} ({display_id(v.id)})".replace("  ", " ")
    return text


def verdict_robustness_text(v: Verdict, all_verdicts: list[Verdict], with_aviation: bool = True) -> str:
    if v.id == "phi":
        return phi_robustness_text(v, [u for u in all_verdicts if u.id != "phi"])
    return robustness_text(v, with_aviation)


def approach_status(a: ApproachResult) -> str:
    """The worst verdict of an approach (violated before unknown before satisfied)."""
    statuses = [v.status for v in a.verdicts]
    return min(statuses, key=STATUS_RANK.__getitem__) if statuses else UNKNOWN


def time_text(t) -> str:
    """Absolute times (POSIX seconds) as UTC clock time; relative ones in seconds."""
    if not finite(t):
        return "—"
    if t > 1e8:
        return _time.strftime("%H:%M:%S", _time.gmtime(t)) + f".{int((t % 1) * 10)}Z"
    return f"{t:.1f} s"


def first_violation_text(v: Verdict) -> str:
    fv = v.first_violation
    if not fv:
        return ""
    parts = [time_text(fv.get("t"))]
    if finite(fv.get("x")):
        parts.append(f"x {fv['x']:.0f} m")
    if finite(fv.get("h")):
        parts.append(f"h {fv['h']:.0f} m")
    return ", ".join(parts)


def datum_text(a: ApproachResult) -> str:
    d = a.datum
    if d is None:
        return "none"
    if not d.resolved:
        return f"unresolved{': ' + d.detail if d.detail else ''}"
    unc = f" ± {d.uncertainty_m:.1f} m" if finite(d.uncertainty_m) else ""
    detail = f" ({d.detail})" if d.detail else ""
    return f"{d.method}: {d.offset_m:+.1f} m{unc} ({d.offset_m / FT:+.0f} ft){detail}"


def window_text(a: ApproachResult) -> str:
    w = a.window
    heights = (f"h {w.h_start:.0f} → {w.h_end:.0f} m" if finite(w.h_start) and finite(w.h_end)
               else "h unknown (datum unresolved)")
    return (f"{w.gate} → {w.end}: x {w.x_start:.0f} → {w.x_end:.0f} m, {heights}, "
            f"{w.samples} samples, {max(w.t_end - w.t_start, 0.0):.0f} s")


def runway_text(a: ApproachResult) -> str:
    return f"{a.runway.name} — {a.runway_source}" if a.runway_source else a.runway.name


@dataclass(frozen=True)
class SpecStatus:
    """A flight's status for one specification, worst over its approaches."""

    id: str
    status: str
    normalised: float | None


def flight_statuses(result: FlightResult) -> dict[str, SpecStatus]:
    """Per specification id (in the order first seen) the worst status over the approaches."""
    out: dict[str, SpecStatus] = {}
    for a in result.approaches:
        for v in a.verdicts:
            norm = v.normalised if finite(v.normalised) else None
            prev = out.get(v.id)
            if prev is None:
                out[v.id] = SpecStatus(v.id, v.status, norm)
                continue
            status = min(prev.status, v.status, key=STATUS_RANK.__getitem__)
            worst = min((n for n in (prev.normalised, norm) if n is not None), default=None)
            out[v.id] = SpecStatus(v.id, status, worst)
    return out


def worst_margin(result: FlightResult) -> tuple[str, float] | None:
    """(spec id, normalised margin) of the specification that came closest to (or went
    furthest past) its bound, over every approach; Φ itself is left out, it is the same
    number as its worst conjunct."""
    best: tuple[str, float] | None = None
    for a in result.approaches:
        for v in a.verdicts:
            if v.id == "phi":
                continue
            if finite(v.normalised) and (best is None or v.normalised < best[1]):
                best = (v.id, float(v.normalised))
    return best


def flight_status(result: FlightResult) -> str:
    """error | violated | unknown | satisfied — of Φ over all approaches (any violated spec
    makes Φ violated, since Φ is their conjunction)."""
    if result.error is not None or not result.approaches:
        return "error"
    statuses = [v.status for a in result.approaches for v in a.verdicts]
    return min(statuses, key=STATUS_RANK.__getitem__) if statuses else UNKNOWN
