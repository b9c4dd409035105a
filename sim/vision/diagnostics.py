"""Perception against truth: the paper's Table 3 and a perception monitor.

Every sim run records ``true_*`` and ``est_*`` columns (what the aircraft did, what the
controllers saw).  :func:`table3` gives the mean and standard deviation of
|estimate - truth| per state over the monitored window, as the paper's Table 3;
:func:`perception_monitor` checks, per state, the error against a tolerable bound (by
default the paper's Table 2: the noise each state tolerated with ground truth in the loop
before a specification failed) as a specification of its own, ``always |e| <= bound`` on
the window, with satisfied / violated / unknown, robustness, the first violation and the
violation intervals, so that a report can say when and by how much perception left its
budget.

Bounds relative to a state (x: 15 % of x, h: 16 % of h - h_td) use the true value.  The
paper's h_td = 253 m is the touchdown elevation at KARB (the threshold is at 253.3 m), so
h - h_td is read as the height above the threshold, ``true_h``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pandas as pd

STATES = ("x", "y", "h", "theta", "phi", "psi")

#: the paper's Table 3: mean and standard deviation of |estimate - truth|
PAPER_TABLE3 = {
    "vision": {"x": (4.4422, 6.2414), "y": (0.2768, 0.4245), "h": (0.6851, 1.0671),
               "theta": (0.0577, 0.0887), "phi": (0.0691, 0.0156), "psi": (0.0425, 0.0647)},
    "vision + h_baro": {"x": (4.4689, 6.2049), "y": (0.2533, 0.3796), "h": (0.0334, 0.0424),
                        "theta": (0.0711, 0.1062), "phi": (0.1035, 0.1526), "psi": (0.0380, 0.0556)},
}

UNITS = {"x": "m", "y": "m", "h": "m", "u": "m/s", "theta": "deg", "phi": "deg", "psi": "deg", "q": "deg/s"}


def _frame(data) -> pd.DataFrame:
    return data.data if hasattr(data, "data") and isinstance(data.data, pd.DataFrame) else data


def window(data, x_max: float = 800.0) -> pd.DataFrame:
    """The monitored part of a run: true x below ``x_max`` (the paper's x0)."""
    d = _frame(data)
    return d[d["true_x"] < x_max] if "true_x" in d else d.iloc[0:0]


def errors(data, states=STATES, x_max: float = 800.0) -> pd.DataFrame:
    """|estimate - truth| per state on the window (of several runs pooled, for a list)."""
    if isinstance(data, (list, tuple)):
        return pd.concat([errors(one, states, x_max) for one in data], ignore_index=True)
    d = window(data, x_max)
    return pd.DataFrame({s: (d["est_" + s] - d["true_" + s]).abs() for s in states
                         if "est_" + s in d and "true_" + s in d})


def errors_by_distance(data, edges=(-100.0, 20.0, 100.0, 200.0, 400.0, 600.0, 800.0), states=STATES
                       ) -> pd.DataFrame:
    """Mean |estimate - truth| per band of true distance to the threshold (for the plots
    of estimate against truth over distance), with the share of valid estimates."""
    d = window(data, max(edges))
    e = errors(d, states, max(edges))
    band = pd.cut(d["true_x"], list(edges))
    out = e.groupby(band, observed=True).mean()
    if "est_valid" in d:
        out["valid_%"] = 100.0 * d["est_valid"].astype(float).groupby(band, observed=True).mean()
    out["samples"] = e.groupby(band, observed=True).size()
    return out


def without_estimate(data, x_max: float = 800.0) -> list[dict]:
    """Every stretch of the window in which the controllers had no valid estimate (``est_valid``
    false: before the first good frame, after a lost frame or one without a pose): its start
    and end (time and true x) and its duration (to the next sample)."""
    d = window(data, x_max)
    if "est_valid" not in d or not len(d):
        return []
    t = d["time"].to_numpy(float)
    x = d["true_x"].to_numpy(float)
    bad = ~d["est_valid"].to_numpy(bool)
    step = float(np.median(np.diff(t))) if len(t) > 1 else 0.0
    out, start = [], None
    for i in range(len(t) + 1):
        if i < len(t) and bad[i]:
            if start is None:
                start = i
        elif start is not None:
            end = i - 1
            out.append({"t_start": float(t[start]), "t_end": float(t[end]), "x_start": float(x[start]),
                        "x_end": float(x[end]), "duration_s": float(t[end] - t[start] + step)})
            start = None
    return out


def table3(data, states=STATES, x_max: float = 800.0) -> pd.DataFrame:
    """Rows mean, std; one column per state (Table 3 of the paper)."""
    e = errors(data, states, x_max)
    return pd.DataFrame({"mean": e.mean(), "std": e.std(ddof=0)}).T


def table3_beside_paper(runs: dict, states=STATES, x_max: float = 800.0) -> pd.DataFrame:
    """Our tables with the paper's rows beside them.  ``runs`` maps a label (``"vision"``,
    ``"vision + h_baro"``) or a (label, source) pair (``("vision", "nominal instruments")``)
    to a trace or a list of traces (pooled)."""
    rows = []
    done = set()
    for key, data in runs.items():
        label, source = key if isinstance(key, tuple) else (key, "specmon")
        ours = table3(data, states, x_max)
        for stat in ("mean", "std"):
            if label in PAPER_TABLE3 and (label, stat) not in done:
                paper = PAPER_TABLE3[label]
                rows.append({"run": label, "source": "paper", "stat": stat}
                            | {s: paper[s][0 if stat == "mean" else 1] for s in states if s in paper})
                done.add((label, stat))
            rows.append({"run": label, "source": source, "stat": stat} | ours.loc[stat].to_dict())
    return pd.DataFrame(rows).set_index(["run", "stat", "source"])


@dataclass(frozen=True)
class PerceptionBound:
    """Tolerable error of one state: ``abs + rel * |true_<rel_to>|``."""

    state: str
    abs: float = 0.0
    rel: float = 0.0
    rel_to: str | None = None
    spec: str = ""  # the specification that failed first at this bound (Table 2)

    def limit(self, d: pd.DataFrame) -> np.ndarray:
        out = np.full(len(d), self.abs, float)
        if self.rel and self.rel_to:
            out = out + self.rel * np.abs(d["true_" + self.rel_to].to_numpy(float))
        return out

    def describe(self) -> str:
        parts = []
        if self.abs:
            parts.append(f"{self.abs:g} {UNITS.get(self.state, '')}".strip())
        if self.rel:
            parts.append(f"{100 * self.rel:g} % of {self.rel_to}")
        return f"|est_{self.state} - true_{self.state}| <= " + " + ".join(parts or ["0"])


#: the paper's Table 2 (tolerable noise with ground truth in the loop); q tolerated more than its range
TABLE2_BOUNDS = (
    PerceptionBound("u", abs=4.5, spec="phi1"),
    PerceptionBound("y", abs=6.5, spec="phi2"),
    PerceptionBound("phi", abs=2.0, spec="phi2"),
    PerceptionBound("psi", abs=2.5, spec="phi2"),
    PerceptionBound("x", rel=0.15, rel_to="x", spec="phi3"),
    PerceptionBound("h", rel=0.16, rel_to="h", spec="phi3"),
    PerceptionBound("theta", abs=6.0, spec="phi3"),
)


@dataclass(frozen=True)
class PerceptionVerdict:
    state: str
    formula: str
    status: str  # satisfied | violated | unknown
    robustness: float  # smallest margin bound - |error| (units of the state)
    normalised: float  # smallest margin over the bound
    worst_error: float
    first_violation: dict | None = None  # {"t", "x", "h", "error", "bound"}
    intervals: list = field(default_factory=list)  # [(t0, t1), ...]
    time_outside_s: float = 0.0
    samples: int = 0
    spec: str = ""
    reason: str = ""

    def to_dict(self) -> dict:
        return dict(self.__dict__)


def _intervals(t: np.ndarray, bad: np.ndarray) -> list[tuple[float, float]]:
    out, start = [], None
    for i, b in enumerate(bad):
        if b and start is None:
            start = i
        if not b and start is not None:
            out.append((float(t[start]), float(t[i - 1])))
            start = None
    if start is not None:
        out.append((float(t[start]), float(t[-1])))
    return out


def perception_monitor(data, bounds=TABLE2_BOUNDS, x_max: float = 800.0) -> list[PerceptionVerdict]:
    """One verdict per bound: ``always (|est - true| <= bound)`` on the window."""
    d = window(data, x_max)
    out = []
    for b in bounds:
        cols = ["est_" + b.state, "true_" + b.state] + (["true_" + b.rel_to] if b.rel_to else [])
        missing = [c for c in cols if c not in d]
        if missing or len(d) == 0:
            reason = f"no {', '.join(missing)} column" if missing else "no samples in the window"
            out.append(PerceptionVerdict(b.state, b.describe(), "unknown", float("nan"), float("nan"),
                                         float("nan"), samples=0, spec=b.spec, reason=reason))
            continue
        err = (d["est_" + b.state] - d["true_" + b.state]).abs().to_numpy(float)
        limit = b.limit(d)
        known = np.isfinite(err)
        if not known.any():
            out.append(PerceptionVerdict(b.state, b.describe(), "unknown", float("nan"), float("nan"),
                                         float("nan"), samples=0, spec=b.spec, reason="no finite estimate"))
            continue
        margin = np.where(known, limit - err, np.inf)
        bad = margin < 0
        t = d["time"].to_numpy(float) if "time" in d else np.arange(len(d), dtype=float)
        i_min = int(np.argmin(margin))
        first = None
        if bad.any():
            i = int(np.argmax(bad))
            first = {"t": float(t[i]), "x": float(d["true_x"].iloc[i]), "h": float(d["true_h"].iloc[i]),
                     "error": float(err[i]), "bound": float(limit[i])}
            status = "violated"
        else:
            # samples without an estimate cannot be judged: an unknown, never a pass
            status = "satisfied" if known.all() else "unknown"
        dt = np.diff(t, append=t[-1] + (t[-1] - t[-2] if len(t) > 1 else 0.0))
        with np.errstate(divide="ignore", invalid="ignore"):
            norm = np.where(limit > 0, margin / limit, -np.inf)
        out.append(PerceptionVerdict(
            b.state, b.describe(), status, float(margin[i_min]), float(np.min(norm[known])),
            float(np.nanmax(err)), first, _intervals(t, bad), float(dt[bad].sum()), int(known.sum()), b.spec,
            "" if status != "unknown" else "some samples have no estimate"))
    return out


def monitor_table(verdicts: list[PerceptionVerdict]) -> pd.DataFrame:
    return pd.DataFrame([{"state": v.state, "spec": v.spec, "bound": v.formula, "status": v.status,
                          "robustness": v.robustness, "normalised": v.normalised, "worst_error": v.worst_error,
                          "first_violation_t": None if v.first_violation is None else v.first_violation["t"],
                          "time_outside_s": v.time_outside_s} for v in verdicts]).set_index("state")
