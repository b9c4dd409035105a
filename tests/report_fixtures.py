"""Synthetic approach results for the report writers' tests.

Built with the real monitor (``specmon.monitor.evaluate``) on a synthetic final approach
in the runway frame, so the verdicts, margins and envelopes the writers read are the ones
the pipeline produces.  The real-flight tests use ``specmon.checker`` on the OpenSky files.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from specmon import signals as S
from specmon.monitor import Window, evaluate
from specmon.result import ApproachResult, FlightResult, WindowInfo
from specmon.runways import RunwayDatabase
from specmon.spec import load_spec
from specmon.trace import Datum, Finding, Trace

VSO = 38.5  # m/s


def approach_frame(n: int = 200, bump_h: float = 0.0, attitude: bool = False, truth: bool = False,
                   t0: float = 1633617996.0) -> pd.DataFrame:
    """A 3° approach from x = 3000 m to past the threshold at 1 Hz-ish sampling.

    ``bump_h`` adds a hump of that many metres to h around x = 500 m (a Φ5 violation when
    large enough); the lateral track drifts gently and stays inside the Φ4 cone.
    """
    rng = np.random.default_rng(7)
    x = np.linspace(3000.0, -300.0, n)
    speed = 1.3 * VSO + 1.0
    t = t0 + (3000.0 - x) / speed
    h = np.maximum((x + 304.8) * np.tan(np.radians(3.0)), 0.0) + bump_h * np.exp(-((x - 500.0) / 120.0) ** 2)
    y = 8.0 * np.sin(x / 700.0) + rng.normal(0, 0.02, n)
    d = {S.TIME: t, S.X: x, S.Y: y, S.H: h,
         S.U: np.full(n, speed) + rng.normal(0, 0.4, n),
         S.V: np.gradient(y, t), S.W: -np.gradient(h, t)}
    if attitude:
        d[S.PHI] = rng.normal(0, 2, n)
        d[S.THETA] = -2.5 + rng.normal(0, 0.5, n)
        d[S.PSI] = 59.0 + rng.normal(0, 1, n)
        d[S.P], d[S.Q], d[S.R] = (rng.normal(0, 1, n) for _ in range(3))
    if truth:
        for c in (S.X, S.Y, S.H):
            d[S.TRUE_PREFIX + c] = d[c]
            d[S.EST_PREFIX + c] = d[c] + rng.normal(0, 0.02 * (1 + np.abs(x) / 100.0), n)
    return pd.DataFrame(d)


def make_approach(index: int = 1, bump_h: float = 0.0, vso: float | None = VSO, attitude: bool = False,
                  truth: bool = False, datum_resolved: bool = True, gap: bool = False) -> ApproachResult:
    spec = load_spec("paper")
    runway = RunwayDatabase.bundled().get("KARB/06")
    datum = (Datum("touchdown", -12.0, 6.0, "on-ground samples against the threshold elevation")
             if datum_resolved else Datum("unresolved", 0.0, float("nan"), "no on-ground samples"))
    frame = approach_frame(bump_h=bump_h, attitude=attitude, truth=truth)
    if gap:  # the receiver lost the aircraft between x = 450 m and 300 m
        frame = frame[(frame[S.X] >= 450.0) | (frame[S.X] <= 300.0)]
    full = Trace(frame.reset_index(drop=True), source="synthetic.csv", format="synthetic", runway=runway,
                 datum=datum)
    values = spec.values({"V_so": vso} if vso is not None else {})
    x = full[S.X]
    h = full[S.H]
    end = int(np.flatnonzero(h <= values["h_f"])[0])
    start = int(np.flatnonzero(x < 800.0)[0])
    win = full.rows(start, end + 1)
    unknown_after = np.zeros(len(win), dtype=bool)
    reasons = []
    if gap:
        unknown_after[int(np.flatnonzero(win[S.X] >= 450.0)[-1])] = True
        reasons.append("a 3 s gap in the data")
    unavailable = {}
    if vso is None:
        unavailable["V_so"] = "V_so unknown (give --aircraft or --vso)"
    if not datum_resolved:
        unavailable[S.H] = "altitude datum unresolved"
    verdicts = evaluate(Window(win, unknown_after, False, reasons), spec, values, unavailable)
    tw = win.t
    info = WindowInfo("x < 800 m", "h ≤ h_f", float(tw[0]), float(tw[-1]), float(win[S.X][0]),
                      float(win[S.X][-1]), float(win[S.H][0]), float(win[S.H][-1]), len(win))
    notes = ["Φ1 judged on ground speed"]
    i = int(np.flatnonzero(win[S.X] >= 450.0)[-1]) if gap else 0
    quality = [Finding("gap", "a 3 s gap in the data", float(tw[i]), float(tw[i + 1]))] if gap else []
    return ApproachResult(index, runway, "detected (aligned with the centreline, descending)", "landed", info,
                          datum, verdicts, win, full, values, notes, quality)


def make_flight(label: str = "TEST123", approaches: int = 1, source: str = "flights/test.csv", **kw) -> FlightResult:
    return FlightResult(source, label, "opensky-csv", {"callsign": label, "icao24": "abc123"},
                        [make_approach(i + 1, **kw) for i in range(approaches)],
                        spec_name="paper", tool_version="0.1.0")


def failed_flight(source: str = "flights/broken.csv", error: str = "flights/broken.csv:line 3: not a number") -> FlightResult:
    return FlightResult(source, "broken", error=error, spec_name="paper", tool_version="0.1.0")
