"""The aircraft's instruments in the vision loop, each with an error model from a named source.

With vision in the loop nothing reaches the controllers from the simulator's truth except
through these instruments or a camera frame.  Each instrument reads the true state and
returns what its datasheet or standard says it would: the models below, the numbers in
their fields, the source in their ``source``.  :meth:`Instruments.ideal` is the exact set
(no error, no delay), an option for comparison, labelled ``ideal`` wherever it is used.

============  ===============================================  =====================================
instrument    error model (nominal)                            source
============  ===============================================  =====================================
rate gyros    turn-on bias N(0, 0.2 °/s) per axis, constant    Xsens MTi 10-series datasheet
(p, q, r)     in a run; white noise 0.03 °/s/√Hz                (MTi-30 AHRS): bias repeatability
                                                               0.2 °/s, noise density 0.03 °/s/√Hz,
                                                               in-run bias stability 18 °/h
AHRS          roll, pitch 0.5° (1σ), heading 1.0° (1σ), each   Xsens MTi User Manual MT0605P §4.3,
(φ, θ, ψ)     a Gauss-Markov error with a 60 s correlation     MTi-30 AHRS: roll/pitch 0.5° RMS
before x0     time                                             dynamic, yaw 1.0° RMS
GNSS          horizontal position 2.0 m CEP (1.70 m 1σ per     Xsens MTi User Manual MT0605P §4.4,
(x, y)        axis), Gauss-Markov, 60 s (read at the control   GPS receiver with SBAS: 2.0 m CEP,
              rate: the fix carried by its velocity)           4 Hz navigation solution
u             speed along the body x axis from the GNSS        same, velocity 0.1 m/s 1σ
              velocity: white 0.1 m/s at 4 Hz, held between
barometer     delay 0.3 s; white noise 0.10 m; a constant      noise: MS5611-01BA03 datasheet,
(h)           bias per run: scale error N(0, 3.05 m) plus the  0.012 mbar RMS at OSR 4096 (8.5 m
              altimeter setting's rounding U(±1.45 m)           per hPa near the field); bias:
                                                               14 CFR Part 43 Appendix E, Table I,
                                                               scale error ±20 ft from −1000 to
                                                               1000 ft (read as 2σ); setting: a
                                                               US altimeter setting in 0.01 inHg
                                                               (0.34 hPa) steps
============  ===============================================  =====================================

What is not from a source, and said so: the correlation times of the AHRS and GNSS errors
(both slow against the 40 s of a run, so each is close to a constant offset per run) and
the barometer's 0.3 s delay (the paper compensates "the delay of the barometer" without a
figure; the static line and the sensor's filter are of that order).  The in-run gyro bias
drift (18 °/h = 0.005 °/s) is left out: it is 40 times smaller than the turn-on bias, which
the attitude filter learns.  The GNSS position serves the approach segment (x > x0, where
the paper flies on "GPS and other aircraft instrument data") and the hand-over prior; after
the hand-over only its velocity (u) is used, as the paper takes u from the instruments.

Every draw comes from the generator handed to :class:`InstrumentSet`, so the same seed
gives the same errors; each instrument has its own stream, so changing one model leaves
the others' errors as they were.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import asdict, dataclass, field, replace

import numpy as np

from .seam import AircraftState

#: metres of height per hPa near KARB (253 m): RT/(g p) at 15 °C
M_PER_HPA = 8.5
#: CEP (50 % of a circular normal) = 1.1774 sigma per axis
CEP_PER_SIGMA = math.sqrt(2.0 * math.log(2.0))


@dataclass(frozen=True)
class GyroModel:
    """Rate gyros p, q, r (deg/s)."""

    bias_repeatability_dps: float = 0.2  # 1σ per axis of the turn-on bias
    noise_density_dps_rthz: float = 0.03
    # a chosen bias (a campaign's gyro.bias_*) instead of a draw
    bias_dps: tuple[float, float, float] | None = None
    source: str = ("Xsens MTi 10-series datasheet (MTi-30 AHRS): bias repeatability 0.2 °/s, noise density "
                   "0.03 °/s/√Hz (in-run bias stability 18 °/h, left out)")


@dataclass(frozen=True)
class AhrsModel:
    """The attitude (φ, θ, ψ) of an AHRS: what the controllers fly on before the hand-over."""

    roll_pitch_std_deg: float = 0.5
    yaw_std_deg: float = 1.0
    correlation_s: float = 60.0  # assumption (see the module's docstring)
    source: str = ("Xsens MTi User Manual MT0605P §4.3, MTi-30 AHRS: roll/pitch 0.5° RMS dynamic, "
                   "yaw 1.0° RMS")

    @property
    def std_deg(self) -> np.ndarray:
        return np.array([self.roll_pitch_std_deg, self.roll_pitch_std_deg, self.yaw_std_deg])


@dataclass(frozen=True)
class GnssModel:
    """Horizontal position (x, y in the runway frame) and the speed along the body axis (u)."""

    horizontal_cep_m: float = 2.0
    velocity_std_ms: float = 0.1
    rate_hz: float = 4.0
    correlation_s: float = 60.0  # of the position error; assumption (see the module's docstring)
    # a chosen position error (x, y) instead of a draw
    position_error_m: tuple[float, float] | None = None
    source: str = ("Xsens MTi User Manual MT0605P §4.4, GPS receiver with SBAS: 2.0 m CEP horizontal, "
                   "velocity 0.1 m/s 1σ, 4 Hz")

    @property
    def position_std_m(self) -> float:
        return self.horizontal_cep_m / CEP_PER_SIGMA


@dataclass(frozen=True)
class BaroModel:
    """Barometric height above the threshold (m), with the altimeter set to the reported setting."""

    delay_s: float = 0.3  # assumption (see the module's docstring)
    noise_std_m: float = 0.012 * M_PER_HPA  # 0.10 m
    scale_error_std_m: float = 20 * 0.3048 / 2  # ±20 ft as 2σ: 3.05 m
    setting_step_hpa: float = 0.01 * 33.8639  # 0.01 inHg: 0.34 hPa, rounding ±1.45 m
    # a chosen bias (m, + reads high) instead of a draw: e.g. a setting 1 hPa too high reads 8.5 m high
    bias_m: float | None = None
    source: str = ("noise: MS5611-01BA03 datasheet, 0.012 mbar RMS at OSR 4096; bias: 14 CFR Part 43 "
                   "Appendix E Table I, scale error ±20 ft at -1000..1000 ft (as 2σ), plus the altimeter "
                   "setting's 0.01 inHg rounding")

    @property
    def bias_std_m(self) -> float:
        """The standard deviation of the bias the model draws: what a filter may assume (also when
        a campaign chose the bias: the aircraft does not know it was chosen)."""
        rounding = self.setting_step_hpa * M_PER_HPA / 2.0
        return math.sqrt(self.scale_error_std_m**2 + rounding**2 / 3.0)


@dataclass(frozen=True)
class Instruments:
    """The instrument set of the vision loop: ``nominal`` (the models above) or ``ideal``."""

    grade: str = "nominal"
    gyro: GyroModel = field(default_factory=GyroModel)
    ahrs: AhrsModel = field(default_factory=AhrsModel)
    gnss: GnssModel = field(default_factory=GnssModel)
    baro: BaroModel = field(default_factory=BaroModel)

    @classmethod
    def ideal(cls) -> "Instruments":
        """Exact instruments (no error, no delay): an option for comparison, never a default."""
        return cls(grade="ideal",
                   gyro=GyroModel(0.0, 0.0, source="ideal: the true rates"),
                   ahrs=AhrsModel(0.0, 0.0, source="ideal: the true attitude"),
                   gnss=GnssModel(0.0, 0.0, source="ideal: the true position and speed"),
                   baro=BaroModel(delay_s=0.0, noise_std_m=0.0, scale_error_std_m=0.0, setting_step_hpa=0.0,
                                  source="ideal: the true height, no delay"))

    @classmethod
    def of(cls, grade: str) -> "Instruments":
        if grade == "nominal":
            return cls()
        if grade == "ideal":
            return cls.ideal()
        raise ValueError(f"instrument grade must be nominal or ideal, got {grade!r}")

    @property
    def is_ideal(self) -> bool:
        return self.grade == "ideal"

    def with_(self, **changes) -> "Instruments":
        """A copy with some models' fields changed: ``with_(baro={"bias_m": 8.5})``."""
        models = {k: replace(getattr(self, k), **v) if isinstance(v, dict) else v for k, v in changes.items()}
        return replace(self, **models)

    def describe(self) -> dict:
        return {"grade": self.grade} | {k: asdict(getattr(self, k)) for k in ("gyro", "ahrs", "gnss", "baro")}


@dataclass(frozen=True)
class Readings:
    """What the instruments say at one control step."""

    t: float
    pqr_dps: np.ndarray  # rate gyros
    u: float  # m/s, speed along the body x axis (GNSS velocity)
    baro_t: float  # the time the barometer's reading belongs to (delayed)
    baro_h: float  # m above the threshold, as the altimeter reads it
    ahrs_deg: np.ndarray  # phi, theta, psi
    gnss_xy: tuple[float, float]  # m, runway frame


class _GaussMarkov:
    """First-order Gauss-Markov error: stationary, ``std``, correlation time ``tau_s``; with
    ``fixed`` a chosen constant error instead."""

    def __init__(self, std, tau_s: float, rng: np.random.Generator, fixed=None):
        self.std = np.asarray(std, float)
        self.tau = tau_s
        self.rng = rng
        self.fixed = fixed is not None
        self.value = np.asarray(fixed, float) if self.fixed else self.std * rng.standard_normal(self.std.shape)
        self.t: float | None = None

    def at(self, t: float) -> np.ndarray:
        if self.t is not None and t > self.t and not self.fixed:
            a = math.exp(-(t - self.t) / self.tau)
            self.value = a * self.value + self.std * math.sqrt(1.0 - a * a) * self.rng.standard_normal(self.std.shape)
        if self.t is None or t > self.t:
            self.t = t
        return self.value


class InstrumentSet:
    """The instruments of one run: call :meth:`read` with the true state at every control step."""

    def __init__(self, spec: Instruments, rng: np.random.Generator):
        self.spec = spec
        # one stream per instrument, in a fixed order
        g_rng, a_rng, n_rng, b_rng = (np.random.default_rng(s) for s in rng.integers(0, 2**32, 4))
        g = spec.gyro
        self.gyro_bias = (np.asarray(g.bias_dps, float) if g.bias_dps is not None
                          else g.bias_repeatability_dps * g_rng.standard_normal(3))
        self._gyro_rng = g_rng
        self.ahrs_error = _GaussMarkov(spec.ahrs.std_deg, spec.ahrs.correlation_s, a_rng)
        n = spec.gnss
        self.gnss_error = _GaussMarkov(np.full(2, n.position_std_m), n.correlation_s, n_rng, n.position_error_m)
        self._gnss_rng = n_rng
        self._gnss_t: float | None = None
        self._u_error = 0.0
        b = spec.baro
        if b.bias_m is not None:
            self.baro_bias = float(b.bias_m)
        else:
            rounding = b.setting_step_hpa * M_PER_HPA / 2.0
            self.baro_bias = float(b.scale_error_std_m * b_rng.standard_normal() + rounding * b_rng.uniform(-1, 1))
        self._baro_rng = b_rng
        self._baro_history: deque = deque()

    def errors(self) -> dict:
        """The errors of this run: the constant ones, and the slowly varying ones (AHRS, GNSS) as
        they are now (the vision source records them at the hand-over)."""
        return {"gyro_bias_dps": [float(v) for v in self.gyro_bias], "baro_bias_m": self.baro_bias,
                "ahrs_error_deg": [float(v) for v in self.ahrs_error.value],
                "gnss_error_m": [float(v) for v in self.gnss_error.value]}

    def read(self, truth: AircraftState, dt: float) -> Readings:
        """The readings at ``truth.t``; ``dt`` is the time since the previous reading (the gyro
        reading is the mean rate over it, so its noise is the density over sqrt(dt))."""
        s, t = self.spec, truth.t
        g = s.gyro
        pqr = np.array([truth.p, truth.q, truth.r], float) + self.gyro_bias
        if g.noise_density_dps_rthz > 0 and dt > 0:
            pqr = pqr + g.noise_density_dps_rthz / math.sqrt(dt) * self._gyro_rng.standard_normal(3)
        ahrs = np.array([truth.phi, truth.theta, truth.psi], float) + self.ahrs_error.at(t)
        n = s.gnss
        e = self.gnss_error.at(t)
        gnss_xy = (truth.x + float(e[0]), truth.y + float(e[1]))
        if self._gnss_t is None or t >= self._gnss_t + 1.0 / n.rate_hz - 1e-9:
            # a new velocity solution, held until the next one
            self._gnss_t = t
            self._u_error = n.velocity_std_ms * float(self._gnss_rng.standard_normal()) if n.velocity_std_ms else 0.0
        baro_t, baro_h = self._barometer(t, truth.h)
        return Readings(t, pqr, truth.u + self._u_error, baro_t, baro_h, ahrs, gnss_xy)

    def _barometer(self, t: float, h_true: float) -> tuple[float, float]:
        b = self.spec.baro
        self._baro_history.append((t, h_true))
        while len(self._baro_history) > 1 and self._baro_history[1][0] <= t - b.delay_s + 1e-12:
            self._baro_history.popleft()
        t0, h0 = self._baro_history[0]
        noise = b.noise_std_m * float(self._baro_rng.standard_normal()) if b.noise_std_m else 0.0
        return t0, h0 + self.baro_bias + noise


__all__ = ["AhrsModel", "BaroModel", "GnssModel", "GyroModel", "InstrumentSet", "Instruments", "Readings",
           "M_PER_HPA"]
