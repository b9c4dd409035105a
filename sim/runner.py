"""One approach: scenario in, trace out, hooks watching every control step.

``run_approach(Scenario(), source=TruthSource(), hooks=[...]) -> RunResult`` is the
function the CLI and the falsifier call; it costs about 8 ms of set-up (model load and
trim) plus the flight (~0.2 s for the whole approach, bench/bench_sim.py).  The same
scenario and seed give the same trace bit for bit (tests/test_sim_runner.py).
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field
from typing import Callable, Sequence

import numpy as np
import pandas as pd

from specmon import signals as S
from specmon.runways import Runway, RunwayDatabase
from specmon.trace import Datum, Trace
from specmon.units import FT

from .airframe import Airframe, Configuration, Trim, Wind, thrust_curve
from .controllers import Autoland, Commands, LateralGains, LongitudinalGains, PathOffset
from .glideslope import Glidepath
from .hooks import Sample, stop_reason
from .seam import AircraftState, StateSource, TruthSource
from .vision.diagnostics import without_estimate

KARB_TCH_M = 20 * FT  # paper §II.B: threshold crossing height at KARB 06
#: how dy, dh deviate the approach: "glideslope", the paper's procedure (§IV.C: start on the
#: glideslope shifted by (dy, dh) at x_far and track it down to x0, then the original one);
#: "start", the start point alone is moved and the original glideslope is tracked from x_far
DEVIATIONS = ("glideslope", "start")
STATE_FIELDS = ("x", "y", "h", "u", "v", "w", "phi", "theta", "psi", "p", "q", "r")


@dataclass(frozen=True)
class Scenario:
    """The paper's scenario (§II.B, §IV.C), every number a field."""

    runway: str = "KARB/06"
    aircraft: str = "c310"  # JSBSim's light twin, the Baron 58's stand-in
    x_far: float = 2000.0  # m, start on the glideslope this far out
    dy: float = 0.0  # m, initial lateral deviation at x_far (positive left)
    dh: float = 0.0  # m, initial height deviation at x_far (positive high)
    dpsi: float = 0.0  # deg, initial heading off the runway's (positive nose right, as ψ)
    deviation: str = "glideslope"  # how dy, dh act: DEVIATIONS
    tch_m: float = KARB_TCH_M
    gamma_deg: float = 3.0
    speed_ms: float = 50.0  # the approach speed: u_des, and the trim speed
    x0: float = 800.0  # m, the monitored window (and disturbances) is x < x0
    # m, the run ends at h <= h_f: the specification file's 15 ft (Table 5 writes "5 m / 15 ft";
    # stopping at 5 m would end the trace before the spec's until is decided at 4.57 m)
    h_f: float = 15 * FT
    timeout_s: float = 150.0
    control_hz: float = 20.0  # control steps per second (JSBSim runs at 120 Hz)
    jsbsim_hz: float = 120.0
    wind: Wind = field(default_factory=Wind)
    config: Configuration = field(default_factory=Configuration)
    seed: int = 0
    lateral: LateralGains = field(default_factory=LateralGains)
    longitudinal: LongitudinalGains = field(default_factory=LongitudinalGains)

    def __post_init__(self):
        if self.deviation not in DEVIATIONS:
            raise ValueError(f"deviation must be one of {', '.join(DEVIATIONS)}, got {self.deviation!r}")
        if self.speed_ms != self.longitudinal.u_des:
            object.__setattr__(self, "longitudinal",
                               _replace(self.longitudinal, u_des=self.speed_ms))

    def to_dict(self) -> dict:
        return asdict(self)


def _replace(obj, **changes):
    from dataclasses import replace

    return replace(obj, **changes)


@dataclass
class RunResult:
    trace: Trace
    stop_reason: str  # h<=h_f | touchdown | timeout | diverged | hook:REASON
    samples: list[Sample]
    trim: Trim
    scenario: Scenario
    wall_s: float
    sim_s: float

    @property
    def speedup(self) -> float:
        return self.sim_s / self.wall_s if self.wall_s > 0 else math.inf


class Simulator:
    """Runs approaches one after another in one process (the falsifier's loop).

    Each run gets a freshly loaded JSBSim model: re-using one ``FGFDMExec`` through
    ``reset_to_initial_conditions`` was measured to leave state behind (lat differs by
    4e-9° at the first sample, 1e-2 m/s after 4 s of turbulence), which breaks "same seed,
    same trace, bit for bit"; a fresh load costs 8 ms against ~200 ms for the approach.
    What is shared between runs is what is pure: the runway database (cached) and, here,
    the resolved runways.
    """

    def __init__(self):
        self._runways: dict[str, Runway] = {}

    def airframe(self, aircraft: str, dt: float) -> Airframe:
        return Airframe(aircraft, dt=dt)

    def runway(self, name: str) -> Runway:
        if name not in self._runways:
            self._runways[name] = resolve_runway(name)
        return self._runways[name]

    def run(self, scenario: Scenario, source: StateSource | None = None,
            hooks: Sequence[Callable] = (), keep_samples: bool = True) -> RunResult:
        return run_approach(scenario, source=source, hooks=hooks, simulator=self,
                            runway=self.runway(scenario.runway), keep_samples=keep_samples)


def resolve_runway(name: str | Runway) -> Runway:
    return name if isinstance(name, Runway) else RunwayDatabase.bundled().get(name)


def run_approach(scenario: Scenario, source: StateSource | None = None,
                 hooks: Sequence[Callable] = (), simulator: Simulator | None = None,
                 runway: Runway | None = None, keep_samples: bool = True) -> RunResult:
    """Fly one approach; every control step goes to ``hooks`` (any may stop the run)."""
    wall0 = time.perf_counter()
    runway = runway or resolve_runway(scenario.runway)
    runway = _replace(runway, tch_m=scenario.tch_m, glidepath_deg=scenario.gamma_deg)
    source = source or TruthSource()
    sim = simulator or Simulator()
    ratio = scenario.jsbsim_hz / scenario.control_hz
    steps_per_control = int(round(ratio))
    if steps_per_control < 1 or abs(ratio - steps_per_control) > 1e-9:
        raise ValueError("control_hz must divide jsbsim_hz")
    air = sim.airframe(scenario.aircraft, 1.0 / scenario.jsbsim_hz)
    path = Glidepath(tch_m=scenario.tch_m, gamma_deg=scenario.gamma_deg)
    h0 = float(path.height(scenario.x_far)) + scenario.dh
    trim = air.start(runway, scenario.x_far, scenario.dy, h0, scenario.speed_ms,
                     -scenario.gamma_deg, scenario.config, scenario.wind, scenario.seed, scenario.dpsi)
    # the model's thrust at the approach speed, where the monitored window starts
    thrust = thrust_curve(scenario.aircraft, scenario.speed_ms,
                          runway.elevation_m + float(path.height(scenario.x0)), scenario.config)
    offset = (PathOffset(scenario.dy, scenario.dh, until_x=scenario.x0) if scenario.deviation == "glideslope"
              else PathOffset())
    autoland = Autoland.for_trim(path, trim, scenario.lateral, scenario.longitudinal, thrust=thrust,
                                 offset=offset)
    source.reset(runway, scenario.seed)
    for hook in hooks:
        if hasattr(hook, "start"):
            hook.start({"scenario": scenario, "runway": runway, "trim": trim})

    dt = steps_per_control / scenario.jsbsim_hz
    rows: list[list[float]] = []
    samples: list[Sample] = []
    reason = "timeout"
    index = 0
    while True:
        t = index / scenario.control_hz  # exact multiples: no drift from summing dt
        truth = air.state(runway, t)
        seen = source.observe(truth)
        cmd = autoland.step(seen, dt)
        sample = Sample(index=index, t=t, truth=truth, seen=seen, commands=cmd,
                        in_window=truth.x < scenario.x0)
        rows.append(_row(truth, seen, cmd))
        if keep_samples:
            samples.append(sample)
        stop = None
        for hook in hooks:
            stop = stop_reason(hook(sample), hook)
            if stop:
                break
        if stop:
            reason = stop
            break
        if truth.h <= scenario.h_f:
            reason = "h<=h_f"
            break
        if air.on_ground():
            reason = "touchdown"
            break
        if not all(math.isfinite(getattr(truth, k)) for k in STATE_FIELDS) or truth.h < -50.0:
            reason = "diverged"
            break
        if t >= scenario.timeout_s:
            break
        air.command(cmd.elevator_norm, cmd.aileron_norm, cmd.rudder_norm, cmd.throttle_norm)
        air.step(steps_per_control)
        index += 1
    sim_s = rows[-1][0] if rows else 0.0
    trace = build_trace(rows, scenario, runway, source, trim, reason, path)
    result = RunResult(trace=trace, stop_reason=reason, samples=samples, trim=trim,
                       scenario=scenario, wall_s=time.perf_counter() - wall0, sim_s=sim_s)
    for hook in hooks:
        if hasattr(hook, "finish"):
            hook.finish(result)
    return result


CMD_COLUMNS = ("cmd_rudder_deg", "cmd_aileron_deg", "cmd_elevator_deg", "cmd_thrust_n",
               "cmd_theta_c_deg", "cmd_h_c", "cmd_rudder_norm", "cmd_aileron_norm",
               "cmd_elevator_norm", "cmd_throttle_norm")
TRUE_COLUMNS = tuple(S.TRUE_PREFIX + k for k in STATE_FIELDS)
EST_COLUMNS = tuple(S.EST_PREFIX + k for k in STATE_FIELDS) + ("est_valid",)
BASE_COLUMNS = (S.TIME, S.LAT, S.LON, S.ALT, S.X, S.Y, S.H, S.U, S.V, S.W,
                S.PHI, S.THETA, S.PSI, S.P, S.Q, S.R, S.AIRSPEED, S.ONGROUND)
COLUMNS = BASE_COLUMNS + TRUE_COLUMNS + EST_COLUMNS + CMD_COLUMNS


def _row(truth: AircraftState, seen: AircraftState, cmd: Commands) -> list[float]:
    e = truth.extra
    base = [truth.t, truth.lat, truth.lon, truth.alt, truth.x, truth.y, truth.h, truth.u, truth.v,
            truth.w, truth.phi, truth.theta, e.get("psi_true", math.nan), truth.p, truth.q, truth.r,
            e.get("airspeed", math.nan), float(e.get("gear_wow", 0.0))]
    true = [getattr(truth, k) for k in STATE_FIELDS]
    est = [getattr(seen, k) for k in STATE_FIELDS] + [1.0 if seen.valid else 0.0]
    cmds = [cmd.rudder_deg, cmd.aileron_deg, cmd.elevator_deg, cmd.thrust_n, cmd.theta_c_deg,
            cmd.h_c, cmd.rudder_norm, cmd.aileron_norm, cmd.elevator_norm, cmd.throttle_norm]
    return base + true + est + cmds


def deviation_at(data: pd.DataFrame, path: Glidepath, x0: float) -> dict | None:
    """The actual deviation from the original glideslope at the first sample below ``x0``
    (what the paper's Figures 12-13 plot): y (m, + left), h above the glideslope (m)."""
    below = np.flatnonzero(data["true_x"].to_numpy() < x0)
    if not len(below):
        return None
    row = data.iloc[int(below[0])]
    return {"y": float(row["true_y"]), "h": float(row["true_h"] - path.height(float(row["true_x"]))),
            "x": float(row["true_x"]), "t": float(row["time"])}


def build_trace(rows: list[list[float]], scenario: Scenario, runway: Runway, source,
                trim: Trim, reason: str, path: Glidepath | None = None) -> Trace:
    data = pd.DataFrame(np.asarray(rows, dtype=float).reshape(-1, len(COLUMNS)), columns=list(COLUMNS))
    path = path or Glidepath(tch_m=scenario.tch_m, gamma_deg=scenario.gamma_deg)
    data[S.ONGROUND] = data[S.ONGROUND].astype(bool)
    data["est_valid"] = data["est_valid"].astype(bool)
    describe = getattr(source, "describe", None)
    meta = {
        "window_from_x": scenario.x0,
        "seed": scenario.seed,
        "scenario": scenario.to_dict(),
        "state_source": {"name": getattr(source, "name", type(source).__name__)}
        | (describe() if callable(describe) else {}),
        "stop_reason": reason,
        "outcome": "landed" if reason in ("h<=h_f", "touchdown") else "truncated",
        "trim": asdict(trim),
        "h_f": scenario.h_f,
        "deviation_at_x0": deviation_at(data, path, scenario.x0),
        "without_estimate": without_estimate(data, scenario.x0),
        "notes": ("psi is the true heading; true_psi and est_psi are relative to the runway "
                  "heading, positive nose right (specmon.sim.seam); u, v, w body axes"),
    }
    return Trace(
        data=data, source=f"specmon sim ({scenario.aircraft}, {runway.name})", format="jsbsim",
        aircraft={"type": scenario.aircraft, "callsign": "SIM", "stand_in_for": "Beechcraft Baron 58"},
        alt_datum="msl", runway=runway, datum=Datum("sim", 0.0, 0.0, "JSBSim altitude above sea level"),
        velocity_basis="body", airspeed_basis="body u (ground-relative body x velocity)",
        meta=meta,
    )


__all__ = ["Scenario", "RunResult", "Simulator", "run_approach", "build_trace", "COLUMNS",
           "resolve_runway"]
