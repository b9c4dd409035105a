"""The five specifications on a simulated run (offline, :func:`specmon.monitor.evaluate`).

The window is the paper's: x < x0 (``trace.meta["window_from_x"]``) until the run's end.
A run that ended at h <= h_f or at touchdown is closed (the until is decided); a timeout or
a hook's early stop leaves the end open, so what the rest would have done is unknown.
"""

from __future__ import annotations

import numpy as np

from specmon import signals as S
from specmon.monitor import Verdict, Window, evaluate
from specmon.spec import Spec, load_spec
from specmon.trace import Trace
from specmon.units import KT

#: V_so of the paper's aircraft, the Beechcraft Baron 58 (POH: 73 KCAS, landing
#: configuration); the c310 flies the Baron's approach (u_des = 50 m/s ≈ 1.3·V_so) so the
#: Baron's bound is kept.  ``--vso`` overrides it.
BARON58_VSO_MS = 73.0 * KT

CLOSED_ENDS = ("h<=h_f", "touchdown")


def window(trace: Trace, stop_reason: str | None = None) -> Window:
    x0 = float(trace.meta.get("window_from_x", 800.0))
    reason = stop_reason or trace.meta.get("stop_reason", "")
    inside = trace[S.X] < x0
    first = int(np.argmax(inside)) if inside.any() else len(trace)
    win = trace.rows(first, len(trace))
    return Window(trace=win, unknown_after=np.zeros(len(win), dtype=bool),
                  open_end=reason not in CLOSED_ENDS,
                  gap_reasons=[] if reason in CLOSED_ENDS else [f"the run stopped early ({reason})"])


def judge(trace: Trace, spec: Spec | str = "paper", vso_ms: float = BARON58_VSO_MS,
          overrides: dict | None = None, stop_reason: str | None = None) -> list[Verdict]:
    spec = load_spec(spec) if isinstance(spec, str) else spec
    values = spec.values({"V_so": vso_ms} | dict(overrides or {}))
    return evaluate(window(trace, stop_reason), spec, values)


def approach_result(trace: Trace, verdicts: list[Verdict], parameters: dict, stop_reason: str,
                    notes: list[str] | None = None):
    """The run as the :class:`specmon.result.ApproachResult` that report writers read."""
    from specmon.result import ApproachResult, WindowInfo

    win = window(trace, stop_reason).trace
    t, x, h = win.t, win[S.X], win[S.H]
    empty = len(win) == 0
    info = WindowInfo(
        gate=f"x < {trace.meta.get('window_from_x', 800.0):g} m", end=_END.get(stop_reason, stop_reason),
        t_start=float("nan") if empty else float(t[0]), t_end=float("nan") if empty else float(t[-1]),
        x_start=float("nan") if empty else float(x[0]), x_end=float("nan") if empty else float(x[-1]),
        h_start=float("nan") if empty else float(h[0]), h_end=float("nan") if empty else float(h[-1]),
        samples=len(win))
    outcome = "landed" if stop_reason in CLOSED_ENDS else "truncated"
    return ApproachResult(index=1, runway=trace.runway, runway_source="scenario", outcome=outcome,
                          window=info, datum=trace.datum, verdicts=verdicts, trace=win,
                          approach_trace=trace, parameters=parameters, notes=list(notes or []))


def flight_result(trace: Trace, verdicts: list[Verdict], parameters: dict, stop_reason: str,
                  spec_name: str = "paper", notes: list[str] | None = None):
    from specmon.result import FlightResult

    return FlightResult(source=trace.source, label=trace.label, format=trace.format,
                        aircraft=trace.aircraft,
                        approaches=[approach_result(trace, verdicts, parameters, stop_reason, notes)],
                        spec_name=spec_name)


def worst_margins(verdicts: list[Verdict]) -> dict[str, float]:
    """The smallest margin of each Φi over the judged samples (what 'robustness of each
    specification' means to a reader: the until's robustness is also capped by how far
    below h_f the last sample lies)."""
    out = {}
    for v in verdicts:
        if v.margin is not None and len(v.margin):
            out[v.id] = float(np.nanmin(v.margin))
    return out


_END = {"h<=h_f": "h ≤ h_f", "touchdown": "touchdown", "timeout": "timeout"}
