"""A falsification campaign declared as data: the parameters searched, their ranges, the rest held.

A campaign file is TOML (examples in ``sim/falsify/campaigns/``)::

    name = "grid-truth"
    source = "truth"            # truth | vision: what the controllers see
    method = "grid"             # see specmon.sim.falsify.methods.METHODS
    budget = 441                # at most this many simulations
    objective = "phi"           # phi, or one of phi1..phi5
    stop_at_first = false       # stop at the first falsifying run
    early_stop = true           # stop each run once its objective is decided violated
    seed = 0                    # the method's random seed

    [parameters]                # searched: a range (and grid steps) or a list of values
    dy = { range = [-10, 10], steps = 21 }
    dh = [-10, 10]

    [fixed]                     # held for every run
    "noise.y" = 2.0

Parameter names (:data:`KNOWN`): the scenario's initial deviations and conditions (``dy``,
``dh``, ``dpsi`` (heading, °), ``x_far``, ``speed_ms``, ``gamma_deg``, ``seed``), the wind (``wind.direction_deg``,
``wind.speed_ms``, ``wind.turbulence``), the controllers' gains (``lateral.k_y_p``, ...: a
planted controller fault), bounded noise per state with truth in the loop (``noise.STATE``:
absolute in the state's unit, except ``noise.x`` and ``noise.h``, fractions of x and of the
height above touchdown as in the paper's Table 2), the noise kind (``noise_mode``
piecewise | sampled, ``noise_hold`` s), the noise sequence itself (``levels.STATE``, ``count``
control points in [−1, 1], what an optimiser chooses), a constant bias on what the
controllers see (``bias.STATE``: a planted perception fault) and, with vision in the loop,
the camera disturbances (``camera.FIELD`` of :class:`specmon.sim.camera.Disturbances`) and the
instruments (:mod:`specmon.sim.instruments`): ``instruments`` (nominal, the default, or
ideal), a chosen gyro bias instead of the drawn one (``gyro.bias_p`` / ``bias_q`` /
``bias_r``, deg/s) or noise density (``gyro.noise``, deg/s/√Hz), a chosen barometer bias
(``baro.bias_m``, m, + reads high) and a chosen GNSS error at the hand-over
(``gnss.error_x``, ``gnss.error_y``, m).  ``deviation`` says how dy, dh act: ``glideslope``
(the paper's §IV.C procedure, the default) or ``start`` (the start point alone).

Every searched parameter maps one or more coordinates of the unit cube [0, 1]^d, which is
what the methods work in; :meth:`SearchSpace.values` maps a point back to named values.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from specmon.errors import InputError

from ..controllers import LateralGains, LongitudinalGains
from ..seam import CONTROL_STATES

SCENARIO_PARAMS = ("dy", "dh", "dpsi", "deviation", "x_far", "speed_ms", "gamma_deg", "seed", "timeout_s")
WIND_PARAMS = ("wind.direction_deg", "wind.speed_ms", "wind.turbulence")
TURBULENCE = ("none", "light", "moderate", "severe")
NOISE_MODES = ("piecewise", "sampled")
#: the scalar fields of specmon.sim.camera.Disturbances, plus the mount misalignment by axis
CAMERA_PARAMS = ("brightness", "contrast", "blur_px", "noise_std", "visibility_m", "glare",
                 "glare_radius", "latency_s", "drop_prob", "misalignment_roll", "misalignment_pitch",
                 "misalignment_yaw")
#: the instruments of the vision loop (specmon.sim.instruments): chosen errors instead of drawn ones
GYRO_PARAMS = ("bias_p", "bias_q", "bias_r", "noise")
INSTRUMENT_PARAMS = ("instruments",) + tuple(f"gyro.{g}" for g in GYRO_PARAMS) + (
    "baro.bias_m", "gnss.error_x", "gnss.error_y")
GRADES = ("nominal", "ideal")
DEVIATIONS = ("glideslope", "start")
#: noise bounds read as fractions, as the paper's Table 2 writes them (15 %·x, 16 %·(h − h_td))
RELATIVE_NOISE = ("x", "h")
CHOICES = {"wind.turbulence": TURBULENCE, "noise_mode": NOISE_MODES, "instruments": GRADES,
           "deviation": DEVIATIONS}
INTEGER = {"seed"}


def known_parameters() -> tuple[str, ...]:
    gains = tuple(f"lateral.{f.name}" for f in fields(LateralGains)) + tuple(
        f"longitudinal.{f.name}" for f in fields(LongitudinalGains) if f.name != "u_des")
    per_state = tuple(f"{kind}.{s}" for kind in ("noise", "levels", "bias") for s in CONTROL_STATES)
    return (SCENARIO_PARAMS + WIND_PARAMS + gains + per_state + ("noise_mode", "noise_hold")
            + tuple(f"camera.{c}" for c in CAMERA_PARAMS) + INSTRUMENT_PARAMS)


KNOWN = known_parameters()


@dataclass(frozen=True)
class Parameter:
    """One searched parameter: a range [low, high] (``steps`` for grids) or a list of values.

    ``count`` > 1 makes a vector (a noise sequence's control points), one coordinate each.
    """

    name: str
    low: float | None = None
    high: float | None = None
    steps: int | None = None
    values: tuple | None = None
    count: int = 1

    @property
    def dims(self) -> int:
        return self.count

    def grid(self, default_steps: int) -> list:
        if self.values is not None:
            return list(self.values)
        n = self.steps or default_steps
        if n == 1 or self.low == self.high:
            return [self._cast(self.low)]
        return [self._cast(v) for v in np.linspace(self.low, self.high, n)]

    def corners(self) -> list:
        if self.values is not None:
            return [self.values[0], self.values[-1]] if len(self.values) > 1 else [self.values[0]]
        return [self._cast(self.low), self._cast(self.high)] if self.low != self.high else [self._cast(self.low)]

    def from_unit(self, u: float):
        u = min(max(float(u), 0.0), 1.0)
        if self.values is not None:
            return self.values[min(int(u * len(self.values)), len(self.values) - 1)]
        return self._cast(self.low + u * (self.high - self.low))

    def to_unit(self, value) -> float:
        if self.values is not None:
            return (list(self.values).index(value) + 0.5) / len(self.values)
        return 0.0 if self.high == self.low else (float(value) - self.low) / (self.high - self.low)

    def _cast(self, v):
        return int(round(v)) if self.name in INTEGER else float(v)

    def to_dict(self) -> dict:
        out: dict[str, Any] = {"name": self.name}
        if self.values is not None:
            out["values"] = list(self.values)
        else:
            out["range"] = [self.low, self.high]
        if self.steps:
            out["steps"] = self.steps
        if self.count != 1:
            out["count"] = self.count
        return out


@dataclass(frozen=True)
class SearchSpace:
    parameters: tuple[Parameter, ...]

    @property
    def dims(self) -> int:
        return sum(p.dims for p in self.parameters)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.parameters)

    def values(self, u: Sequence[float]) -> dict[str, Any]:
        """A point of the unit cube -> {name: value} (vectors as lists)."""
        u = list(u)
        if len(u) != self.dims:
            raise ValueError(f"point has {len(u)} coordinates, the space {self.dims}")
        out: dict[str, Any] = {}
        i = 0
        for p in self.parameters:
            if p.count == 1:
                out[p.name] = p.from_unit(u[i])
            else:
                out[p.name] = [p.from_unit(x) for x in u[i:i + p.count]]
            i += p.count
        return out

    def unit(self, values: Mapping[str, Any]) -> list[float]:
        out: list[float] = []
        for p in self.parameters:
            v = values[p.name]
            out += [p.to_unit(x) for x in v] if p.count > 1 else [p.to_unit(v)]
        return out


@dataclass(frozen=True)
class Campaign:
    """A whole campaign declaration (what a campaign file holds)."""

    name: str
    space: SearchSpace
    fixed: Mapping[str, Any] = field(default_factory=dict)
    kind: str = "search"  # search | sweep
    source: str = "truth"  # truth | vision
    method: str = "uniform"
    budget: int = 100
    objective: str = "phi"
    stop_at_first: bool = False
    early_stop: bool = True
    seed: int = 0
    spec: str = "paper"
    description: str = ""
    grid_steps: int = 5  # default steps for a grid over a range without its own
    sweep_samples: int = 5  # kind = sweep: runs (seeds) per level
    # kind = sweep over noise.STATE: also fly the two corners (the constant sequences +bound and
    # -bound) at each level, before the seeds
    sweep_corners: bool = False
    sweep_levels: Mapping[str, tuple] = field(default_factory=dict)  # kind = sweep
    paper_region: Mapping[str, tuple[float, float]] = field(default_factory=dict)  # for plots
    origin: str = "options"  # the file it came from

    def to_dict(self) -> dict:
        return {
            "name": self.name, "kind": self.kind, "source": self.source, "method": self.method,
            "budget": self.budget, "objective": self.objective, "stop_at_first": self.stop_at_first,
            "early_stop": self.early_stop, "seed": self.seed, "spec": self.spec,
            "grid_steps": self.grid_steps, "parameters": [p.to_dict() for p in self.space.parameters],
            "fixed": dict(self.fixed), "sweep_samples": self.sweep_samples,
            "sweep_levels": {k: list(v) for k, v in self.sweep_levels.items()},
        } | ({"sweep_corners": True} if self.sweep_corners else {})


OBJECTIVES = ("phi", "phi1", "phi2", "phi3", "phi4", "phi5")
SOURCES = ("truth", "vision")
KINDS = ("search", "sweep")
TOP_KEYS = {"name", "description", "kind", "source", "method", "budget", "objective", "stop_at_first",
            "early_stop", "seed", "spec", "grid_steps", "parameters", "fixed", "sweep", "paper_region"}


def check_name(name: str, where: str, origin: str) -> None:
    if name not in KNOWN:
        near = [k for k in KNOWN if k.split(".")[-1] == name.split(".")[-1] or k.startswith(name.split(".")[0] + ".")]
        hint = f"; did you mean {', '.join(near[:6])}?" if near else ""
        raise InputError(f"unknown parameter {name!r}{hint} (known: dy, dh, dpsi, deviation, x_far, speed_ms, "
                         "gamma_deg, seed, wind.*, lateral.*, longitudinal.*, noise.STATE, levels.STATE, bias.STATE, "
                         "noise_mode, noise_hold, camera.*, instruments, gyro.*, baro.bias_m, gnss.*)", origin, where)


def parse_parameter(name: str, spec: Any, origin: str, where: str) -> Parameter:
    """``[low, high]``, ``{range = [low, high], steps = n}``, ``{values = [...]}``, ``count``."""
    check_name(name, where, origin)
    steps, count, values, low, high = None, 1, None, None, None
    if isinstance(spec, list):
        spec = {"range": spec}
    if not isinstance(spec, dict):
        raise InputError(f"expected a range [low, high] or a table {{range = [low, high], steps = n}} or "
                         f"{{values = [...]}}, got {spec!r}", origin, where)
    extra = set(spec) - {"range", "steps", "values", "count"}
    if extra:
        raise InputError(f"unknown key(s) {', '.join(sorted(extra))}; a parameter has range, steps, values, count",
                         origin, where)
    if "values" in spec:
        values = spec["values"]
        if not isinstance(values, list) or not values:
            raise InputError("empty list of values: nothing to search", origin, where)
        if name in CHOICES:
            bad = [v for v in values if v not in CHOICES[name]]
            if bad:
                raise InputError(f"{bad[0]!r} is not one of {', '.join(CHOICES[name])}", origin, where)
        elif not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in values):
            raise InputError(f"values must be finite numbers, got {values!r}", origin, where)
        values = tuple(values)
    elif "range" in spec:
        if name in CHOICES:
            raise InputError(f"{name} takes values from {', '.join(CHOICES[name])}: use values = [...]",
                             origin, where)
        r = spec["range"]
        if (not isinstance(r, list) or len(r) != 2
                or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in r)):
            raise InputError(f"range must be [low, high] (two numbers), got {r!r}", origin, where)
        low, high = float(r[0]), float(r[1])
        if not (math.isfinite(low) and math.isfinite(high)):
            raise InputError(f"range bounds must be finite, got {r!r}", origin, where)
        if low > high:
            raise InputError(f"empty range [{r[0]}, {r[1]}]: low is above high", origin, where)
    else:
        raise InputError("a parameter needs a range = [low, high] or values = [...]", origin, where)
    if "steps" in spec:
        steps = spec["steps"]
        if not isinstance(steps, int) or isinstance(steps, bool) or steps < 1:
            raise InputError(f"steps must be an integer >= 1, got {steps!r}", origin, where)
    if "count" in spec:
        count = spec["count"]
        if not isinstance(count, int) or isinstance(count, bool) or count < 1:
            raise InputError(f"count must be an integer >= 1, got {count!r}", origin, where)
        if count > 1 and not name.startswith("levels."):
            raise InputError("count (a vector of control points) is for levels.STATE only", origin, where)
    if name.startswith("levels.") and values is None and (low < -1 or high > 1):
        raise InputError(f"noise levels are fractions of the bound, within [-1, 1]; got [{low:g}, {high:g}]",
                         origin, where)
    return Parameter(name, low, high, steps, values, count)


def check_fixed(name: str, value: Any, origin: str, where: str) -> Any:
    check_name(name, where, origin)
    if name in CHOICES:
        if value not in CHOICES[name]:
            raise InputError(f"{value!r} is not one of {', '.join(CHOICES[name])}", origin, where)
        return value
    if name.startswith("levels."):
        if not isinstance(value, list) or not all(isinstance(v, (int, float)) for v in value):
            raise InputError("a noise sequence is a list of numbers in [-1, 1]", origin, where)
        return [float(v) for v in value]
    if not isinstance(value, (int, float)) or isinstance(value, bool) or not math.isfinite(value):
        raise InputError(f"expected a finite number, got {value!r}", origin, where)
    return int(value) if name in INTEGER else float(value)


def campaign_from_dict(doc: Mapping[str, Any], origin: str = "options") -> Campaign:
    from .methods import METHODS

    unknown = sorted(set(doc) - TOP_KEYS)
    if unknown:
        raise InputError(f"unknown key(s) {', '.join(unknown)}; a campaign has {', '.join(sorted(TOP_KEYS))}", origin)
    kind = doc.get("kind", "search")
    if kind not in KINDS:
        raise InputError(f"kind must be one of {', '.join(KINDS)}, got {kind!r}", origin, "kind")
    params_doc = doc.get("parameters", {}) or {}
    if not isinstance(params_doc, dict):
        raise InputError("[parameters] must be a table", origin, "parameters")
    params = tuple(parse_parameter(k, v, origin, f"parameters.{k}") for k, v in params_doc.items())
    fixed_doc = doc.get("fixed", {}) or {}
    fixed = {k: check_fixed(k, v, origin, f"fixed.{k}") for k, v in fixed_doc.items()}
    both = sorted(set(fixed) & {p.name for p in params})
    if both:
        raise InputError(f"{', '.join(both)} both searched and fixed", origin, "fixed")
    levels: dict[str, tuple] = {}
    samples = 5
    corners = False
    if kind == "sweep":
        sweep = doc.get("sweep") or {}
        unknown_sweep = sorted(set(sweep) - {"samples", "levels", "corners"})
        if unknown_sweep:
            raise InputError(f"unknown key(s) {', '.join(unknown_sweep)}; [sweep] has samples, levels, corners",
                             origin, "sweep")
        samples = sweep.get("samples", 5)
        corners = sweep.get("corners", False)
        if not isinstance(corners, bool):
            raise InputError("corners must be true or false", origin, "sweep.corners")
        if not isinstance(samples, int) or samples < 1:
            raise InputError(f"samples must be an integer >= 1, got {samples!r}", origin, "sweep.samples")
        for k, v in (sweep.get("levels") or {}).items():
            check_name(k, f"sweep.levels.{k}", origin)
            if not isinstance(v, list) or not v:
                raise InputError("empty list of levels: nothing to sweep", origin, f"sweep.levels.{k}")
            levels[k] = tuple(check_fixed(k, x, origin, f"sweep.levels.{k}") for x in v)
        if not levels:
            raise InputError("a sweep needs [sweep.levels] with at least one parameter", origin, "sweep.levels")
    elif not params:
        raise InputError("no parameters to search: add a [parameters] table (e.g. dy = [-10, 10])", origin,
                         "parameters")
    method = doc.get("method", "grid" if kind == "search" else "sweep")
    if kind == "search" and method not in METHODS:
        raise InputError(f"unknown method {method!r}; known: {', '.join(METHODS)}", origin, "method")
    budget = doc.get("budget", 100)
    if not isinstance(budget, int) or isinstance(budget, bool) or budget < 1:
        raise InputError(f"budget must be an integer >= 1 (simulations), got {budget!r}", origin, "budget")
    objective = doc.get("objective", "phi")
    if objective not in OBJECTIVES:
        raise InputError(f"objective must be one of {', '.join(OBJECTIVES)}, got {objective!r}", origin, "objective")
    source = doc.get("source", "truth")
    if source not in SOURCES:
        raise InputError(f"source must be one of {', '.join(SOURCES)}, got {source!r}", origin, "source")
    names = {p.name for p in params} | set(fixed) | set(levels)
    cams = sorted(n for n in names if n.startswith(("camera.", "gyro.", "baro.", "gnss.")) or n == "instruments")
    if cams and source != "vision":
        raise InputError(f"{cams[0]} is part of the vision loop: it needs source = \"vision\"", origin, cams[0])
    if source == "vision" and any(n.startswith(("noise.", "levels.")) for n in names):
        raise InputError("noise perturbs the truth; with source = \"vision\" disturb the camera instead",
                         origin, "source")
    for n in names:
        if n.startswith("levels.") and f"noise.{n.split('.', 1)[1]}" not in names:
            raise InputError(f"{n} shapes the noise on {n.split('.', 1)[1]}: it needs a bound noise.{n.split('.', 1)[1]}",
                             origin, n)
    region = {}
    for k, v in (doc.get("paper_region") or {}).items():
        if not (isinstance(v, list) and len(v) == 2):
            raise InputError("a region is [low, high]", origin, f"paper_region.{k}")
        region[k] = (float(v[0]), float(v[1]))
    for key in ("stop_at_first", "early_stop"):
        if not isinstance(doc.get(key, False), bool):
            raise InputError(f"{key} must be true or false", origin, key)
    return Campaign(
        name=str(doc.get("name", Path(origin).stem if origin != "options" else "campaign")),
        space=SearchSpace(params), fixed=fixed, kind=kind, source=source, method=method, budget=budget,
        objective=objective, stop_at_first=doc.get("stop_at_first", False), early_stop=doc.get("early_stop", True),
        seed=int(doc.get("seed", 0)), spec=str(doc.get("spec", "paper")), description=str(doc.get("description", "")),
        grid_steps=int(doc.get("grid_steps", 5)), sweep_samples=samples, sweep_levels=levels, sweep_corners=corners,
        paper_region=region, origin=origin)


BUNDLED_DIR = Path(__file__).with_name("campaigns")


def bundled_campaigns() -> dict[str, Path]:
    return {p.stem: p for p in sorted(BUNDLED_DIR.glob("*.toml"))}


def campaign_doc(name_or_path: str | Path) -> tuple[dict, str]:
    """The TOML table of a bundled campaign (by name: ``grid-truth``) or a campaign file, and its path."""
    text = str(name_or_path)
    bundled = bundled_campaigns()
    path = bundled[text] if text in bundled else Path(text)
    if not path.is_file():
        raise InputError(f"no such campaign file (bundled campaigns: {', '.join(bundled)})", text)
    try:
        return tomllib.loads(path.read_text(encoding="utf-8")), str(path)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"not a valid TOML campaign file: {exc}", str(path)) from None


def load_campaign(name_or_path: str | Path) -> Campaign:
    """A bundled campaign by name (``grid-truth``) or a campaign file."""
    doc, origin = campaign_doc(name_or_path)
    return campaign_from_dict(doc, origin)
