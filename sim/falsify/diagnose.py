"""Root cause of a counterexample: perception, controller, or both — with the evidence.

Two pieces of evidence, the paper's future work (§V) made concrete:

1. **The perception monitor.**  A run's trace has what the controllers saw (``est_*``) beside
   the truth (``true_*``).  Each state's error |est − true| has a budget: by default the
   paper's Table 2, the noise each state tolerates alone with truth in the loop (y ±6.5 m,
   ψ ±2.5°, x ±15 %·x, ...; :data:`PAPER_BUDGETS`), or the bounds a Table 2 campaign found
   for this autoland.  An *excursion* is a stretch of samples where a state's error is over
   its budget (or the estimate is missing): when it started (t, x), how long it lasted, its
   worst error, and how long before the violation it began.  Only what happens before the
   violation can have caused it.
2. **The counterfactual run.**  The same parameters with ground truth in the loop and no
   perception disturbance (:meth:`RunRequest.counterfactual`).  If it still fails, the
   controller fails on this scenario without any perception error.

Verdict: counterfactual satisfied → **perception** (the perception errors alone made the
difference; with no excursion the errors were each within budget but together too much,
which the evidence says); counterfactual violated and no excursion before the violation →
**controller**; counterfactual violated and excursions → **both**; a counterfactual whose
verdict is unknown → **undetermined**.
"""

from __future__ import annotations

from collections import defaultdict
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Mapping

import numpy as np

from specmon import signals as S
from specmon.errors import InputError

from .evaluate import RunRecord, RunRequest, evaluate

#: the paper's Table 2: (bound, relative?) — relative to |x| for x, to the height for h
PAPER_BUDGETS: dict[str, tuple[float, bool]] = {
    "u": (4.5, False), "y": (6.5, False), "phi": (2.0, False), "psi": (2.5, False),
    "x": (0.15, True), "h": (0.16, True), "theta": (6.0, False),
}
UNITS = {"u": "m/s", "y": "m", "phi": "°", "psi": "°", "x": "m", "h": "m", "theta": "°", "q": "°/s"}
RELATIVE = {"x", "h"}  # budgets that are fractions of |x| and of the height, as Table 2 writes them


def load_budgets(text: str) -> tuple[dict[str, tuple[float, bool]], list[str]]:
    """Perception budgets for the diagnosis, and notes on how they were found.

    ``paper`` (Table 2 of the paper); ``STATE=BOUND,...`` (``x`` and ``h`` as fractions or
    ``20%``); or the directory (or ``runs.jsonl``) of a Table 2 campaign run here
    (``specmon falsify table2-truth``): each state's budget is the largest noise level whose
    runs all satisfied Φ, with every smaller level also passing.
    """
    text = text.strip()
    if text == "paper":
        return dict(PAPER_BUDGETS), ["perception budgets: the paper's Table 2"]
    path = Path(text)
    if path.is_dir() or path.suffix == ".jsonl" or "=" not in text:
        record = path / "runs.jsonl" if path.is_dir() else path
        if not record.is_file():
            raise InputError("expected 'paper', STATE=BOUND,... or a Table 2 campaign's directory",
                             text, "--budgets")
        return _budgets_from_record(record)
    budgets = {}
    for item in filter(None, (i.strip() for i in text.split(","))):
        state, _, bound = item.partition("=")
        state = state.strip()
        if state not in UNITS:
            raise InputError(f"unknown state {state!r}; known: {', '.join(UNITS)}", text, "--budgets")
        bound = bound.strip()
        try:
            value = float(bound[:-1]) / 100 if bound.endswith("%") else float(bound)
        except ValueError:
            raise InputError(f"{state}: {bound!r} is not a number", text, "--budgets") from None
        if not value > 0:
            raise InputError(f"{state}: the budget must be positive", text, "--budgets")
        budgets[state] = (value, state in RELATIVE)
    return budgets, ["perception budgets: " + _describe(budgets)]


def _describe(budgets: Mapping[str, tuple[float, bool]]) -> str:
    return ", ".join(f"{k} {v * 100:g} %" if rel else f"{k} {v:g} {UNITS[k]}" for k, (v, rel) in budgets.items())


def _budgets_from_record(record: Path) -> tuple[dict[str, tuple[float, bool]], list[str]]:
    from .record import read_record

    runs = read_record(record)
    levels: dict[str, dict[float, bool]] = defaultdict(dict)  # state -> level -> any run falsified
    for r in runs.values():
        for name, value in r.params.items():
            if name.startswith("noise.") and isinstance(value, (int, float)) and not r.error:
                state = name.split(".", 1)[1]
                levels[state][float(value)] = levels[state].get(float(value), False) or bool(r.falsified)
    if not levels:
        raise InputError("no noise.STATE runs in this record: not a Table 2 campaign", str(record))
    budgets, notes = {}, []
    for state in sorted(levels):
        tolerable = None
        for level in sorted(levels[state]):
            if levels[state][level]:
                break
            tolerable = level
        if tolerable is None:
            notes.append(f"{state}: fails at the smallest level tried ({min(levels[state]):g}); left out")
        elif state in UNITS:
            budgets[state] = (tolerable, state in RELATIVE)
    notes.insert(0, f"perception budgets from {record}: " + _describe(budgets))
    return budgets, notes


@dataclass
class Excursion:
    state: str
    t_start: float
    t_end: float
    x_start: float
    duration_s: float
    worst_error: float  # |est − true| at its worst (NaN: no estimate)
    budget: float  # at the worst sample
    lead_s: float | None  # how long before the violation it began

    def text(self) -> str:
        what = "no estimate (held)" if self.state == "estimate" else (
            f"|error| up to {self.worst_error:.3g} {UNITS.get(self.state, '')} (budget {self.budget:.3g})")
        lead = f", {self.lead_s:.1f} s before the violation" if self.lead_s is not None else ""
        return (f"{self.state}: {what} from t = {self.t_start:.2f} s (x = {self.x_start:.0f} m) for "
                f"{self.duration_s:.2f} s{lead}")


@dataclass
class Diagnosis:
    index: int
    cause: str  # perception | controller | both | undetermined
    violation: dict | None  # spec, t, x, h of the first violation
    excursions: list[Excursion]
    counterfactual: dict  # statuses, objective, stop reason of the truth-in-the-loop run
    evidence: list[str] = field(default_factory=list)
    within_budgets: bool = False
    # every stretch of the window without a valid estimate (the trace's, before and after the violation)
    without_estimate: list = field(default_factory=list)

    def to_dict(self) -> dict:
        return asdict(self)


def perception_excursions(trace, budgets: Mapping[str, tuple[float, bool]] | None = None,
                          until_t: float | None = None, merge_s: float = 0.5) -> list[Excursion]:
    """Stretches where a state's perception error left its budget (before ``until_t``).

    Samples without an estimate (``est_valid`` false: the runway out of view, a lost frame)
    make their own excursions, under the name ``estimate``; stretches less than ``merge_s``
    apart are one excursion (an estimate that flickers around its budget is one event).
    """
    budgets = PAPER_BUDGETS if budgets is None else budgets
    d = trace.data
    t = d[S.TIME].to_numpy(float)
    keep = np.ones(len(t), bool) if until_t is None else t <= until_t + 1e-9
    valid = d["est_valid"].to_numpy(bool) if "est_valid" in d else np.ones(len(t), bool)
    x = d["true_x"].to_numpy(float)
    out: list[Excursion] = _stretches("estimate", keep & ~valid, t, x, np.full(len(t), np.nan),
                                      np.zeros(len(t)), until_t, merge_s)
    for state, (bound, relative) in budgets.items():
        est, true = f"{S.EST_PREFIX}{state}", f"{S.TRUE_PREFIX}{state}"
        if est not in d or true not in d:
            continue
        err = np.abs(d[est].to_numpy(float) - d[true].to_numpy(float))
        budget = bound * np.abs(d[true].to_numpy(float)) if relative else np.full(len(t), bound)
        bad = keep & valid & (~np.isfinite(err) | (err > budget))
        out += _stretches(state, bad, t, x, err, budget, until_t, merge_s)
    return sorted(out, key=lambda e: (e.t_start, e.state))


def _stretches(state, bad, t, x, err, budget, until_t, merge_s: float = 0.0) -> list[Excursion]:
    out = []
    idx = np.flatnonzero(bad)
    if not len(idx):
        return out
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 0.0
    breaks = np.flatnonzero(t[idx[1:]] - t[idx[:-1]] > max(merge_s, 1.5 * dt))
    starts = np.r_[idx[0], idx[breaks + 1]]
    ends = np.r_[idx[breaks], idx[-1]]
    for a, b in zip(starts, ends):
        seg = err[a:b + 1] - budget[a:b + 1]
        if np.all(np.isnan(seg)):
            worst_i, worst = a, float("nan")
        else:
            worst_i = a + int(np.nanargmax(seg))
            worst = float(err[worst_i])
        out.append(Excursion(state, float(t[a]), float(t[b]), float(x[a]), float(t[b] - t[a] + dt), worst,
                             float(budget[worst_i]), None if until_t is None else float(until_t - t[a])))
    return out


def diagnose(trace, record: RunRecord, request: RunRequest, budgets=None,
             counterfactual: RunRecord | None = None) -> Diagnosis:
    """The cause of one counterexample; flies the counterfactual unless it is given."""
    v = record.first_violation
    t_v = v.get("t") if v else None
    excursions = perception_excursions(trace, budgets, until_t=t_v)
    if counterfactual is None:
        counterfactual = evaluate(request.counterfactual()).record
    cf_status = counterfactual.statuses.get(request.objective, "unknown")
    evidence = []
    if v:
        evidence.append(f"{request.objective} violated first at t = {v['t']:.2f} s, x = {v['x']:.0f} m, "
                        f"h = {v['h']:.1f} m (margin {v['margin']:.3g})")
    violated_specs = sorted(k for k, s in record.statuses.items() if s == "violated" and k != "phi")
    if violated_specs:
        evidence.append(f"violated: {', '.join(violated_specs)}")
    if excursions:
        evidence += [f"perception error over budget — {e.text()}" for e in excursions[:8]]
        if len(excursions) > 8:
            evidence.append(f"... and {len(excursions) - 8} more excursions")
    else:
        evidence.append("every perception error stayed within its budget before the violation")
    cf_specs = sorted(k for k, s in counterfactual.statuses.items() if s == "violated" and k != "phi")
    evidence.append(f"counterfactual (same parameters, ground truth in the loop): {request.objective} {cf_status}"
                    + (f" ({', '.join(cf_specs)} violated)" if cf_specs else "")
                    + f", objective {counterfactual.objective:.3g}, stop {counterfactual.stop_reason}")
    gaps = list(trace.meta.get("without_estimate") or [])
    if gaps:
        total = sum(g["duration_s"] for g in gaps)
        evidence.append(f"no estimate in the window: {len(gaps)} stretch(es), {total:.2f} s in all — "
                        + ", ".join(f"t {g['t_start']:.2f}–{g['t_end']:.2f} s (x {g['x_start']:.0f} → "
                                    f"{g['x_end']:.0f} m)" for g in gaps))
    monitor = perception_monitor_verdicts(trace)
    if monitor:
        bad = [f"{m['state']} (first at t = {m['first_violation']['t']:.2f} s, {m['time_outside_s']:.2f} s outside)"
               for m in monitor if m["status"] == "violated" and m.get("first_violation")]
        evidence.append("perception monitor over the whole window (specmon.sim.vision.diagnostics): "
                        + (f"outside its budget: {', '.join(bad)}" if bad else "every state within its budget"))
    within = False
    if cf_status == "satisfied":
        cause = "perception"
        within = not excursions
        if within:
            evidence.append("no single error left its budget: the errors together, not one alone, made the run fail")
    elif cf_status == "violated":
        cause = "both" if excursions else "controller"
    else:
        cause = "undetermined"
    return Diagnosis(record.index, cause, ({"spec": request.objective} | v) if v else None, excursions,
                     {"statuses": counterfactual.statuses, "objective": counterfactual.objective,
                      "stop_reason": counterfactual.stop_reason, "first_violation": counterfactual.first_violation},
                     evidence, within, gaps)


def perception_monitor_verdicts(trace) -> list[dict]:
    """The vision engineer's perception monitor (``always |est − true| ≤ budget`` on the window), when present."""
    try:
        from ..vision.diagnostics import perception_monitor
    except ImportError:
        return []
    return [v.to_dict() for v in perception_monitor(trace.data)]


def spread(diagnoses: list[Diagnosis]) -> dict[str, int]:
    """How the counterexamples divide among the causes (the paper's open question)."""
    out = {"perception": 0, "controller": 0, "both": 0, "undetermined": 0}
    for d in diagnoses:
        out[d.cause] = out.get(d.cause, 0) + 1
    return out
