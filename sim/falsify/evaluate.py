"""One campaign run: named parameter values in, a record (and the trace if it falsifies) out.

:func:`evaluate` is a pure top-level function of a :class:`RunRequest` (plain data: it
pickles to a process pool or a Dask worker), and the same request always gives the same
record and the same trace bit for bit (a fresh JSBSim model per run, seeded noise), which
is what makes a campaign's results identical locally and on Dask, resumable, and each
counterexample replayable (:func:`replay`).

The objective the methods minimise is the robustness of the chosen specification from the
online monitor (the hook that stops the run once the verdict is decided violated).  For Φ
the until's robustness is capped by h_f − h at the last sample (a few centimetres on every
landing run), which would leave an optimiser a flat landscape; the objective is therefore
the worst *normalised* margin of Φ1..Φ5 over the window (negative exactly when one of them
is violated there, which is what violates Φ on a run that reaches h_f), and the margin of
Φi alone for a chosen Φi.  Normalised margins (the margin over the bound's width) make
knots, metres and degrees comparable.  Whether a run falsifies is the monitor's verdict,
never the sign of the objective alone.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any, Mapping

from specmon.errors import InputError

from .space import CAMERA_PARAMS, RELATIVE_NOISE, SCENARIO_PARAMS

PERCEPTION_KEYS = ("noise.", "levels.", "bias.", "camera.", "noise_mode", "noise_hold", "instruments", "gyro.",
                   "baro.", "gnss.")


@dataclass(frozen=True)
class RunRequest:
    """Everything one run depends on; ``index`` is its place in the campaign's order."""

    index: int
    params: Mapping[str, Any]  # searched and fixed values together
    source: str = "truth"  # truth | vision
    spec: str = "paper"
    objective: str = "phi"
    early_stop: bool = True
    keep_trace: str = "falsified"  # falsified | always | never
    campaign: str = ""

    def to_dict(self) -> dict:
        return {k: (dict(v) if isinstance(v, Mapping) else v) for k, v in asdict(self).items()}

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> "RunRequest":
        return cls(**{k: d[k] for k in ("index", "params", "source", "spec", "objective", "early_stop",
                                        "keep_trace", "campaign") if k in d})

    def counterfactual(self) -> "RunRequest":
        """The same scenario with ground truth in the loop: no perception, no disturbance."""
        params = {k: v for k, v in self.params.items() if not k.startswith(PERCEPTION_KEYS)}
        return replace(self, params=params, source="truth", keep_trace="always")


@dataclass
class RunRecord:
    index: int
    params: dict
    statuses: dict  # spec id -> satisfied | violated | unknown (the monitor's, at the run's end)
    robustness: dict  # spec id -> robustness (None when unknown on no data)
    normalised: dict  # spec id -> worst normalised margin
    objective: float  # what the methods minimise (see the module's docstring)
    falsified: bool  # the objective's specification violated
    stop_reason: str
    sim_s: float
    wall_s: float
    first_violation: dict | None = None  # of the objective's specification: t, x, h, margin
    decided: list = field(default_factory=list)  # online decisions: id, status, t, x
    error: str = ""
    # with vision in the loop: camera frames taken, dropped, and processed without a pose, the
    # time without an estimate in the window, the instruments' grade and this run's errors
    perception: dict = field(default_factory=dict)
    # the actual deviation from the glideslope at the first sample below x0 (y, h, x, t)
    deviation_at_x0: dict | None = None

    def to_dict(self) -> dict:
        return _jsonable(asdict(self))

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> "RunRecord":
        return cls(**{k: d.get(k) for k in cls.__dataclass_fields__ if k in d})

    def same_result(self, other: "RunRecord") -> bool:
        """Equal in everything but the wall time (what "identical results" means)."""
        a, b = self.to_dict(), other.to_dict()
        a.pop("wall_s"), b.pop("wall_s")
        return a == b


@dataclass
class Outcome:
    record: RunRecord
    trace: Any = None  # specmon.trace.Trace when kept


def _jsonable(v):
    if isinstance(v, float):
        return v if math.isfinite(v) else None
    if isinstance(v, dict):
        return {str(k): _jsonable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_jsonable(x) for x in v]
    if hasattr(v, "item") and callable(v.item):
        return _jsonable(v.item())
    return v


# ------------------------------------------------------------------------------------------
# building the run


def build_scenario(params: Mapping[str, Any], h_f: float):
    from ..airframe import Wind
    from ..controllers import LateralGains, LongitudinalGains
    from ..runner import Scenario

    kw = {k: params[k] for k in SCENARIO_PARAMS if k in params and k not in ("seed", "deviation")}
    if "deviation" in params:
        kw["deviation"] = str(params["deviation"])
    if "seed" in params:
        kw["seed"] = int(params["seed"])
    wind = Wind(direction_deg=float(params.get("wind.direction_deg", 0.0)),
                speed_ms=float(params.get("wind.speed_ms", 0.0)),
                turbulence=str(params.get("wind.turbulence", "none")))
    lat = {k.split(".", 1)[1]: float(v) for k, v in params.items() if k.startswith("lateral.")}
    lon = {k.split(".", 1)[1]: float(v) for k, v in params.items() if k.startswith("longitudinal.")}
    return Scenario(wind=wind, h_f=h_f, lateral=LateralGains(**lat), longitudinal=LongitudinalGains(**lon),
                    **kw)


def build_source(source: str, params: Mapping[str, Any], x0: float = 800.0):
    """What the controllers see: truth, truth + noise, vision (+ camera disturbances), + bias."""
    from ..noise import Bound, NoisySource
    from ..seam import TruthSource
    from .faults import BiasedSource

    bounds = {k.split(".", 1)[1]: Bound(float(v), k.split(".", 1)[1] in RELATIVE_NOISE)
              for k, v in params.items() if k.startswith("noise.")}
    levels = {k.split(".", 1)[1]: list(v) for k, v in params.items() if k.startswith("levels.")}
    if source == "vision":
        inner = vision_source({k.split(".", 1)[1]: v for k, v in params.items() if k.startswith("camera.")},
                              instruments_of(params))
    elif bounds:
        inner = NoisySource(bounds, mode=str(params.get("noise_mode", "piecewise")),
                            hold_s=float(params.get("noise_hold", 1.0)), x0=x0, levels=levels or None)
    else:
        inner = TruthSource()
    bias = {k.split(".", 1)[1]: float(v) for k, v in params.items() if k.startswith("bias.")}
    return BiasedSource(bias, inner, x0=x0) if bias else inner


def instruments_of(params: Mapping[str, Any]):
    """The instruments of a vision run: the grade (``instruments``: nominal by default) with the
    errors a campaign chose (``gyro.*``, ``baro.bias_m``, ``gnss.error_x/y``) instead of drawn ones."""
    from ..instruments import Instruments

    ins = Instruments.of(str(params.get("instruments", "nominal")))
    changes: dict[str, dict] = {}
    if any(f"gyro.bias_{a}" in params for a in "pqr"):
        changes["gyro"] = {"bias_dps": tuple(float(params.get(f"gyro.bias_{a}", 0.0)) for a in "pqr")}
    if "gyro.noise" in params:
        changes.setdefault("gyro", {})["noise_density_dps_rthz"] = float(params["gyro.noise"])
    if "baro.bias_m" in params:
        changes["baro"] = {"bias_m": float(params["baro.bias_m"])}
    if "gnss.error_x" in params or "gnss.error_y" in params:
        changes["gnss"] = {"position_error_m": (float(params.get("gnss.error_x", 0.0)),
                                                float(params.get("gnss.error_y", 0.0)))}
    return ins.with_(**changes) if changes else ins


def vision_source(camera: Mapping[str, Any], instruments=None):
    """The vision estimator in the loop (sim/vision), with the camera disturbances and its
    instruments (nominal unless told)."""
    try:
        from ..vision.source import VisionStateSource
    except ImportError as exc:
        raise InputError(f"the vision estimator is not available ({exc})", "source") from None
    overrides = {} if instruments is None else {"instruments": instruments}
    if not camera:
        return VisionStateSource(**overrides)
    from ..camera import Disturbances

    kw = {k: float(v) for k, v in camera.items() if not k.startswith("misalignment_")}
    mis = tuple(float(camera.get(f"misalignment_{a}", 0.0)) for a in ("roll", "pitch", "yaw"))
    if any(mis):
        kw["misalignment_deg"] = mis
    unknown = set(kw) - set(CAMERA_PARAMS) - {"misalignment_deg"}
    if unknown:
        raise InputError(f"unknown camera disturbance(s) {', '.join(sorted(unknown))}", "camera")
    return VisionStateSource(disturbances=Disturbances(**kw), **overrides)


def spec_values(spec_name: str):
    from specmon.spec import load_spec

    from ..judge import vso_of

    spec = load_spec(spec_name)
    return spec, spec.values({"V_so": vso_of("c310")})


# ------------------------------------------------------------------------------------------
# one run


def evaluate(request: RunRequest) -> Outcome:
    """Fly the run, monitor it online (early stop on the objective), and record it."""
    from specmon.online import OnlineMonitor

    from ..hooks import MonitorHook
    from ..runner import run_approach

    wall0 = time.perf_counter()
    spec, values = spec_values(request.spec)
    scenario = build_scenario(request.params, h_f=values.get("h_f", 15 * 0.3048))
    source = build_source(request.source, request.params, x0=scenario.x0)
    hook = MonitorHook(OnlineMonitor(spec, values), stop_on_violation=request.early_stop,
                       spec_id=request.objective)
    result = run_approach(scenario, source=source, hooks=[hook], keep_samples=False)
    verdicts = hook.verdicts or []
    statuses = {v.id: v.status for v in verdicts}
    robustness = {v.id: v.robustness for v in verdicts}
    normalised = {v.id: v.normalised for v in verdicts}
    objective = objective_value(request.objective, verdicts)
    target = next((v for v in verdicts if v.id == request.objective), None)
    falsified = target is not None and target.status == "violated"
    record = RunRecord(
        index=request.index, params=dict(request.params), statuses=statuses, robustness=robustness,
        normalised=normalised, objective=objective, falsified=falsified, stop_reason=result.stop_reason,
        sim_s=result.sim_s, wall_s=time.perf_counter() - wall0,
        first_violation=(target.first_violation if target is not None else None),
        decided=[{"id": c.id, "status": c.status, "t": c.t, "x": c.x} for c in hook.decided],
        perception=_frame_counts(source, result.trace), deviation_at_x0=result.trace.meta.get("deviation_at_x0"))
    record = RunRecord.from_dict(_jsonable(asdict(record)))  # what the record file will hold
    keep = request.keep_trace == "always" or (request.keep_trace == "falsified" and falsified)
    trace = None
    if keep:
        trace = result.trace
        # keep_trace is how the run was asked for, not what it is: left out, so a replay
        # (which always keeps its trace) writes the same file byte for byte
        trace.meta["falsify"] = {k: v for k, v in request.to_dict().items() if k != "keep_trace"}
    return Outcome(record, trace)


def _frame_counts(source, trace) -> dict:
    """How much of the run the camera gave a pose: a loop that survives a disturbance on its
    instruments alone (no valid frame) is not the camera's success, and the record says so."""
    inner = getattr(source, "inner", source)
    if not hasattr(inner, "frames"):
        return {}
    taken = inner.frames + inner.dropped
    valid = inner.frames - inner.invalid
    gaps = trace.meta.get("without_estimate") or []
    d = inner.describe()
    return {"frames": taken, "dropped": inner.dropped, "without_pose": inner.invalid,
            "valid_share": valid / taken if taken else None, "camera_rate_hz": d.get("camera_rate_hz"),
            "without_estimate_s": sum(g["duration_s"] for g in gaps), "without_estimate_stretches": len(gaps),
            "instruments": inner.config.instruments.grade, "instrument_errors": d.get("instrument_errors")}


def objective_value(objective: str, verdicts) -> float:
    by_id = {v.id: v for v in verdicts}
    ids = [i for i in by_id if i != "phi"] if objective == "phi" else [objective]
    values = []
    for i in ids:
        v = by_id.get(i)
        if v is None:
            continue
        value = v.normalised if v.normalised is not None else v.robustness
        if value is not None and math.isfinite(value):
            values.append(float(value))
    # nothing judged (the run never reached the window): no information, the worst rank for a
    # minimiser is the best one for the system, so it ranks as satisfied far from the boundary
    return min(values) if values else 1e3


# ------------------------------------------------------------------------------------------
# counterexample files and their replay

TRACE_HEADER = "# specmon-trace/1 "


def save_counterexample(outcome: Outcome, directory: Path) -> Path:
    directory.mkdir(parents=True, exist_ok=True)
    path = directory / f"cex-{outcome.record.index:05d}.csv"
    outcome.trace.to_csv(path)
    path.with_suffix(".json").write_text(json.dumps(outcome.record.to_dict(), indent=1), encoding="utf-8")
    return path


def request_of_file(path: str | Path) -> RunRequest:
    path = Path(path)
    try:
        with path.open(encoding="utf-8") as fh:
            first = fh.readline()
    except OSError as exc:
        raise InputError(f"cannot read: {exc.strerror}", str(path)) from None
    if not first.startswith(TRACE_HEADER):
        raise InputError("not a specmon trace file (first line '# specmon-trace/1 {...}')", str(path), "line 1")
    try:
        meta = json.loads(first[len(TRACE_HEADER):])
    except json.JSONDecodeError as exc:
        raise InputError(f"damaged metadata: {exc.msg}", str(path), "line 1") from None
    run = (meta.get("meta") or {}).get("falsify")
    if not isinstance(run, dict):
        raise InputError("this trace was not written by a campaign (no 'falsify' run in its metadata): "
                         "nothing to replay", str(path), "line 1")
    return RunRequest.from_dict(run)


@dataclass
class Replay:
    path: Path
    identical: bool
    first_difference: int | None  # byte offset of the first difference
    outcome: Outcome


def replay(path: str | Path, out: str | Path | None = None) -> Replay:
    """Fly a counterexample's run again and compare its trace file with the saved one, byte for byte."""
    import tempfile

    path = Path(path)
    request = replace(request_of_file(path), keep_trace="always")
    outcome = evaluate(request)
    with tempfile.TemporaryDirectory() as tmp:
        new = Path(out) if out else Path(tmp) / "replay.csv"
        outcome.trace.to_csv(new)
        a, b = path.read_bytes(), new.read_bytes()
    diff = next((i for i, (x, y) in enumerate(zip(a, b)) if x != y), None)
    if diff is None and len(a) != len(b):
        diff = min(len(a), len(b))
    return Replay(path, diff is None, diff, outcome)
