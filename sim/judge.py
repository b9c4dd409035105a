"""The specifications on a simulated run, through the same pipeline as ``specmon check``.

A run's trace is already in the runway frame with its runway and its window
(``meta["window_from_x"]``: x < x0, the paper's), so :func:`specmon.checker.check_trace`
judges it as one approach from x0 to h ≤ h_f; ``specmon check run.csv`` reading the trace
file back goes through the same function and gives the same verdicts.  A run that stopped
before h ≤ h_f (timeout, a hook's early stop) leaves the end open: unknown, not satisfied.
"""

from __future__ import annotations

import numpy as np

from specmon.aircraft import lookup
from specmon.verdict import Verdict
from specmon.spec import Spec, load_spec
from specmon.trace import Trace


#: JSBSim model names -> the aircraft profile (ICAO type) whose V_so applies
JSBSIM_TYPES = {"c310": "C310", "c172p": "C172", "c172r": "C172", "c172x": "C172", "pa28": "PA28",
                "737": "B738", "A320": "A320"}


def vso_of(aircraft: str) -> float:
    """V_so from the aircraft profiles (c310: the Baron 58's, see specmon/aircraft); a model
    without a profile is an InputError asking for ``--vso``."""
    prof = lookup(JSBSIM_TYPES.get(aircraft, aircraft))
    if prof is None:
        from specmon.errors import InputError

        raise InputError(f"no aircraft profile (V_so) for JSBSim model {aircraft!r}; give --vso SPEED",
                         "--aircraft")
    return prof.vso_mps


def check(trace: Trace, spec: Spec | str = "paper", vso_ms: float | None = None,
          overrides: dict | None = None):
    """The run judged as ``specmon check`` judges a trace file: a FlightResult."""
    from specmon.checker import CheckOptions, check_trace

    spec = load_spec(spec) if isinstance(spec, str) else spec
    if vso_ms is not None:
        return check_trace(trace, CheckOptions(spec=spec, vso_mps=vso_ms, overrides=dict(overrides or {})))
    model = str(trace.aircraft.get("type", "c310"))
    vso_of(model)  # a clear error for a model without a profile
    profile = lookup(JSBSIM_TYPES.get(model, model))  # the report then names the profile and its source
    return check_trace(trace, CheckOptions(spec=spec, aircraft=profile, overrides=dict(overrides or {})))


def judge(trace: Trace, spec: Spec | str = "paper", vso_ms: float | None = None,
          overrides: dict | None = None) -> list[Verdict]:
    """Φ, then Φ1..Φ5, for the run."""
    result = check(trace, spec, vso_ms, overrides)
    if result.error:
        raise RuntimeError(result.error)
    return result.approaches[0].verdicts


def worst_margins(verdicts: list[Verdict], h=None, h_f: float | None = None) -> dict[str, float]:
    """The smallest margin of each specification over its judged samples.

    That is what "the robustness of each specification" tells a reader; the until's
    robustness (``Verdict.robustness``) is in addition capped by how far below h_f the
    last sample lies (ρ = max_k min(h_f − h_k, min_{j<k} margin_j)).  With ``h`` and
    ``h_f`` the samples from the first one at h ≤ h_f on are left out, as the until does.
    """
    out = {}
    for v in verdicts:
        if v.margin is None or not len(v.margin):
            continue
        m = np.asarray(v.margin, dtype=float)
        if h is not None and h_f is not None:
            done = np.flatnonzero(np.asarray(h)[: len(m)] <= h_f)
            if len(done):
                m = m[: int(done[0])]
        if len(m):
            out[v.id] = float(np.nanmin(m))
    return out
