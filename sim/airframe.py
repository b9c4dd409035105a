"""The aircraft: a JSBSim model, its initial conditions, trim, commands and state.

JSBSim has no Beechcraft Baron 58 (the paper's aircraft); its light piston twin ``c310``
(Cessna 310) is the stand-in, and the aircraft stays a parameter.  The model data come from
the ``jsbsim`` Python package itself, so ``pip install`` is all a user needs.

One :class:`Airframe` owns one ``FGFDMExec``; :meth:`Airframe.start` re-initialises it
(initial conditions, engines, configuration, trim) so that many runs in one process reuse
the loaded model (what the falsifier does).  ``jsbsim`` is imported here only, lazily.
"""

from __future__ import annotations

import contextlib
import functools
import math
import os
from dataclasses import dataclass
from pathlib import Path

from specmon.errors import InputError
from specmon.runways import Runway
from specmon.units import FT

from .seam import AircraftState

FPS = FT  # m/s per ft/s
LBF = 4.4482216152605  # N per lbf


@contextlib.contextmanager
def quiet_stdio():
    """Silence JSBSim's C++ console output (it writes to the process's fd 1 and 2).

    ``debug_lvl = 0`` stops the banner and the loading chatter, but the trim routine
    still prints its complaints (``Sorry, udot doesn't appear to be trimmable``) on
    ``std::cout``; Python cannot catch those, so the file descriptors are pointed at
    /dev/null for the duration of the call.
    """
    saved = []
    try:
        null = os.open(os.devnull, os.O_WRONLY)
    except OSError:  # pragma: no cover - no /dev/null: keep the noise rather than fail
        yield
        return
    try:
        for fd in (1, 2):
            try:
                saved.append((fd, os.dup(fd)))
                os.dup2(null, fd)
            except OSError:
                pass
        yield
    finally:
        for fd, copy in saved:
            os.dup2(copy, fd)
            os.close(copy)
        os.close(null)


def jsbsim_root() -> Path:
    import jsbsim

    return Path(jsbsim.get_default_root_dir())


def available_aircraft() -> list[str]:
    root = jsbsim_root() / "aircraft"
    return sorted(p.name for p in root.iterdir() if (p / f"{p.name}.xml").is_file())


@dataclass(frozen=True)
class Configuration:
    """Landing configuration for the approach (what the pilot sets before the glideslope)."""

    flaps_norm: float = 1.0 / 3.0  # c310: 15° of 45°, the approach setting
    gear_down: bool = True


@dataclass(frozen=True)
class Trim:
    """The trimmed point: the zero of each control law, in JSBSim's normalised units."""

    throttle: float  # 0..1, every engine
    elevator: float  # fcs/elevator-cmd-norm; JSBSim also moves the pitch trim
    aileron: float
    rudder: float
    pitch_trim: float
    theta_deg: float
    alpha_deg: float
    thrust_n: float  # total thrust at the trim point


@dataclass(frozen=True)
class Wind:
    """Steady wind (from ``direction_deg`` true, at ``speed_ms``) and JSBSim turbulence."""

    direction_deg: float = 0.0
    speed_ms: float = 0.0
    turbulence: str = "none"  # none | light | moderate | severe (JSBSim's MIL-F-8785C model)

    @property
    def calm(self) -> bool:
        return self.speed_ms == 0.0 and self.turbulence == "none"


#: JSBSim's Milspec turbulence severities (atmosphere/turbulence/milspec/severity)
TURBULENCE = {"none": 0, "light": 3, "moderate": 4, "severe": 6}


class TrimError(RuntimeError):
    """JSBSim could not trim the aircraft at the requested condition."""


class Airframe:
    """A JSBSim aircraft flown by normalised commands; state read in the runway frame."""

    def __init__(self, aircraft: str = "c310", dt: float = 1.0 / 120.0):
        import jsbsim

        jsbsim.FGJSBBase().debug_lvl = 0  # before the first FGFDMExec: no startup banner
        if aircraft not in available_aircraft():
            known = ", ".join(available_aircraft())
            raise InputError(f"unknown aircraft {aircraft!r}; JSBSim ships: {known}", "--aircraft")
        self.aircraft = aircraft
        with quiet_stdio():
            fdm = jsbsim.FGFDMExec(None)
            fdm.set_debug_level(0)
            ok = fdm.load_model(aircraft)
        if not ok:
            raise InputError(f"JSBSim could not load aircraft {aircraft!r}", "--aircraft")
        # some models declare an <output> file (ball: BallOut.csv), opened in the cwd at run_ic
        index = 0
        while fdm.set_output_filename(index, os.devnull):
            index += 1
        fdm.set_dt(dt)
        self.fdm = fdm
        self.dt = dt
        self.engines = _count_engines(fdm)
        self._trim_exc = jsbsim.TrimFailureError

    # --- starting a run --------------------------------------------------------------------
    def start(self, runway: Runway, x: float, y: float, h: float, speed_ms: float,
              gamma_deg: float, config: Configuration, wind: Wind, seed: int, dpsi_deg: float = 0.0) -> Trim:
        """Place the aircraft at (x, y, h) of ``runway``'s frame, heading down the runway
        axis (``dpsi_deg`` off it, positive nose right), descending at ``gamma_deg`` at
        ``speed_ms``, and trim it there (JSBSim's full trim, ``simulation/do_simple_trim = 1``)."""
        # some models print while their systems start (the 737's UDP input socket, ...)
        with quiet_stdio():
            return self._start(runway, x, y, h, speed_ms, gamma_deg, config, wind, seed, dpsi_deg)

    def _start(self, runway, x, y, h, speed_ms, gamma_deg, config, wind, seed, dpsi_deg=0.0) -> Trim:
        from .glideslope import to_geodetic

        fdm = self.fdm
        fdm.reset_to_initial_conditions(0)
        fdm["simulation/randomseed"] = seed  # turbulence draws; same seed, same run
        lat, lon = (float(v) for v in to_geodetic(runway, x, y))
        fdm["ic/terrain-elevation-ft"] = runway.elevation_m / FT
        fdm["ic/lat-geod-deg"] = lat
        fdm["ic/long-gc-deg"] = lon
        fdm["ic/h-sl-ft"] = (runway.elevation_m + h) / FT
        fdm["ic/psi-true-deg"] = (runway.heading_deg + dpsi_deg) % 360.0
        fdm["ic/vt-fps"] = speed_ms / FPS
        fdm["ic/gamma-deg"] = gamma_deg
        self._set_wind(Wind())
        fdm.run_ic()
        fdm["propulsion/set-running"] = -1  # every engine running
        if fdm.get_property_manager().hasNode("propulsion/magneto_cmd"):
            fdm["propulsion/magneto_cmd"] = 3
        for i in range(self.engines):
            fdm[f"fcs/mixture-cmd-norm[{i}]"] = 1.0
            fdm[f"fcs/throttle-cmd-norm[{i}]"] = 0.5  # trim needs thrust to move udot
        fdm["gear/gear-cmd-norm"] = 1.0 if config.gear_down else 0.0
        fdm["fcs/flap-cmd-norm"] = config.flaps_norm
        # Flaps and gear are kinematic; JSBSim's trim puts them at their commanded
        # positions at once, so no settling run is needed before the trim.
        try:
            fdm["simulation/do_simple_trim"] = 1
        except self._trim_exc:
            raise TrimError(
                f"JSBSim could not trim {self.aircraft} at {speed_ms:.1f} m/s on a "
                f"{-gamma_deg:.1f}° descent (flaps {config.flaps_norm:.2f}, gear "
                f"{'down' if config.gear_down else 'up'}); try another --aircraft or speed") from None
        # JSBSim's trim re-initialises the atmosphere from the initial conditions, whose wind
        # properties (ic/vw-*) do not hold a set value in 1.2/1.3; so the aircraft is trimmed
        # in still air and the wind (steady and turbulent) starts blowing at t = 0.  The
        # transient is over long before the monitored window (x < x0, ~24 s later).
        self._set_wind(wind)
        return Trim(
            throttle=fdm["fcs/throttle-cmd-norm[0]"], elevator=fdm["fcs/elevator-cmd-norm"],
            aileron=fdm["fcs/aileron-cmd-norm"], rudder=fdm["fcs/rudder-cmd-norm"],
            pitch_trim=fdm["fcs/pitch-trim-cmd-norm"], theta_deg=fdm["attitude/theta-deg"],
            alpha_deg=fdm["aero/alpha-deg"],
            thrust_n=sum(fdm[f"propulsion/engine[{i}]/thrust-lbs"] for i in range(self.engines)) * LBF,
        )

    def _set_wind(self, wind: Wind) -> None:
        fdm = self.fdm
        # JSBSim's wind vector points where the air goes; a wind "from 240" blows to 060
        to = math.radians(wind.direction_deg + 180.0)
        north, east = wind.speed_ms * math.cos(to) / FPS, wind.speed_ms * math.sin(to) / FPS
        fdm["atmosphere/wind-north-fps"] = north
        fdm["atmosphere/wind-east-fps"] = east
        fdm["atmosphere/wind-down-fps"] = 0.0
        severity = TURBULENCE[wind.turbulence]
        fdm["atmosphere/turb-type"] = 3 if severity else 0  # 3: Milspec (Tustin)
        if severity:
            fdm["atmosphere/turbulence/milspec/windspeed_at_20ft_AGL-fps"] = max(wind.speed_ms, 1.0) / FPS
            fdm["atmosphere/turbulence/milspec/severity"] = severity

    # --- flying ----------------------------------------------------------------------------
    def command(self, elevator: float, aileron: float, rudder: float, throttle: float) -> None:
        """Normalised commands: elevator, aileron, rudder in [-1, 1], throttle in [0, 1]."""
        fdm = self.fdm
        fdm["fcs/elevator-cmd-norm"] = elevator
        fdm["fcs/aileron-cmd-norm"] = aileron
        fdm["fcs/rudder-cmd-norm"] = rudder
        for i in range(self.engines):
            fdm[f"fcs/throttle-cmd-norm[{i}]"] = throttle

    def step(self, n: int) -> None:
        run = self.fdm.run
        for _ in range(n):
            run()

    @property
    def time(self) -> float:
        return self.fdm.get_sim_time()

    def on_ground(self) -> bool:
        return bool(self.fdm["gear/wow"])

    def state(self, runway: Runway, t: float) -> AircraftState:
        """Ground truth at this instant; psi relative to the runway heading (nose right +)."""
        from specmon import frame

        fdm = self.fdm
        lat, lon = fdm["position/lat-geod-deg"], fdm["position/long-gc-deg"]
        alt = fdm["position/h-sl-meters"]
        x, y, h = frame.position(lat, lon, alt, runway)
        psi_true = fdm["attitude/psi-deg"]
        rad = 180.0 / math.pi
        return AircraftState(
            t=t, x=float(x), y=float(y), h=float(h),
            u=fdm["velocities/u-fps"] * FPS, v=fdm["velocities/v-fps"] * FPS,
            w=fdm["velocities/w-fps"] * FPS,
            phi=fdm["attitude/phi-deg"], theta=fdm["attitude/theta-deg"],
            psi=(psi_true - runway.heading_deg + 180.0) % 360.0 - 180.0,
            p=fdm["velocities/p-rad_sec"] * rad, q=fdm["velocities/q-rad_sec"] * rad,
            r=fdm["velocities/r-rad_sec"] * rad,
            lat=lat, lon=lon, alt=alt,
            extra={"psi_true": psi_true, "airspeed": fdm["velocities/vt-fps"] * FPS,
                   "gear_wow": fdm["gear/wow"]},
        )


@dataclass(frozen=True)
class ThrustCurve:
    """Total thrust (N) against the throttle (0..1) of a JSBSim model at one flight condition."""

    throttle: tuple[float, ...]
    thrust_n: tuple[float, ...]
    speed_ms: float
    altitude_m: float
    aircraft: str

    def thrust(self, throttle: float) -> float:
        import numpy as np

        return float(np.interp(throttle, self.throttle, self.thrust_n))

    def throttle_for(self, thrust_n: float) -> float:
        """The throttle that gives ``thrust_n``; the ends of the curve clip (no extrapolation)."""
        import numpy as np

        return float(np.interp(thrust_n, self.thrust_n, self.throttle))


#: integrators of JSBSim's FGPropagate; 0 (eNone) holds the state where it is
_INTEGRATORS = ("simulation/integrator/rate/rotational", "simulation/integrator/rate/translational",
                "simulation/integrator/position/rotational", "simulation/integrator/position/translational")


@functools.lru_cache(maxsize=16)
def thrust_curve(aircraft: str, speed_ms: float, altitude_m: float, config: "Configuration" = None,
                 points: int = 21, settle_s: float = 10.0) -> ThrustCurve:
    """Measure the model's total thrust against the throttle at ``speed_ms`` and ``altitude_m``
    (MSL), the aircraft held at that flight condition while the engines settle.

    Why: a piston engine's throttle sets power, not thrust, and the thrust at a throttle
    depends on the airspeed (the propeller).  The paper's laws command newtons (k_t = 5000 N,
    k_uP = 70 N per m/s); mapping them linearly onto 0..1 of throttle makes a commanded
    newton worth 0.67 real newtons near the c310's trim.  So each throttle setting is flown
    with JSBSim's integrators switched off (``simulation/integrator/*`` = 0: velocity,
    attitude and position held, everything else -- engines, propellers, forces -- running)
    for ``settle_s`` (the c310 settles within 3 s above 10 % throttle, within 10 s at idle), and the
    total thrust is read.  A fresh model is used, so no run's state is touched; the result
    is cached per process (~0.5 s each).  Measured for the c310 at 50 m/s, 300 m MSL: -502 N
    at idle (windmilling), 2248 N at the trim throttle 0.693, 4271 N at full throttle
    (tests/test_sim_airframe.py holds it).
    """
    config = config or Configuration()
    air = Airframe(aircraft, dt=1.0 / 120.0)
    fdm = air.fdm
    with quiet_stdio():
        fdm.reset_to_initial_conditions(0)
        fdm["ic/h-sl-ft"] = altitude_m / FT
        fdm["ic/vt-fps"] = speed_ms / FPS
        fdm["ic/gamma-deg"] = 0.0
        fdm["ic/psi-true-deg"] = 0.0
        fdm.run_ic()
        fdm["propulsion/set-running"] = -1
        if fdm.get_property_manager().hasNode("propulsion/magneto_cmd"):
            fdm["propulsion/magneto_cmd"] = 3
        for i in range(air.engines):
            fdm[f"fcs/mixture-cmd-norm[{i}]"] = 1.0
        fdm["gear/gear-cmd-norm"] = 1.0 if config.gear_down else 0.0
        fdm["fcs/flap-cmd-norm"] = config.flaps_norm
        for name in _INTEGRATORS:
            fdm[name] = 0
        throttles, thrusts = [], []
        steps = int(round(settle_s / air.dt))
        for k in range(points):
            throttle = k / (points - 1)
            for i in range(air.engines):
                fdm[f"fcs/throttle-cmd-norm[{i}]"] = throttle
            air.step(steps)
            throttles.append(throttle)
            thrusts.append(sum(fdm[f"propulsion/engine[{i}]/thrust-lbs"] for i in range(air.engines)) * LBF)
    if any(b <= a for a, b in zip(thrusts, thrusts[1:])):
        raise TrimError(f"the thrust of {aircraft} does not grow with the throttle at {speed_ms:.1f} m/s: "
                        f"{[round(t) for t in thrusts]}")
    return ThrustCurve(tuple(throttles), tuple(thrusts), speed_ms, altitude_m, aircraft)


def _count_engines(fdm) -> int:
    n = 0
    pm = fdm.get_property_manager()
    while pm.hasNode(f"propulsion/engine[{n}]/set-running"):
        n += 1
    return max(n, 1)


__all__ = ["Airframe", "Configuration", "ThrustCurve", "Trim", "TrimError", "Wind", "TURBULENCE",
           "available_aircraft", "quiet_stdio", "thrust_curve"]
