"""The paper's lateral and longitudinal PI laws (eqs. 1–2, Appendix Tables 6–7).

The laws work in the paper's units: surface deflections in degrees, thrust in newtons,
positions in metres, angles in degrees.  :class:`CommandMap` then turns those into
JSBSim's normalised commands.  The sums Σ of the paper are read as time integrals
(Σ e·dt), so that the gains do not depend on the control rate.

Sign conventions (found by flying the laws; see tests/test_sim_controllers.py):

* Longitudinal: the paper's elevator command ``u_e`` is positive *trailing edge up*
  (nose up, as X-Plane's yoke), which is what makes ``u_e = −k_θP(θ − θ_c) − k_qP q``
  stable; its travel −15°…30° is longer upwards, as an elevator's is.  JSBSim's
  ``fcs/elevator-cmd-norm`` is positive nose *down*, so the map flips the sign.
* Lateral: with ``y`` positive left (the paper's frame and :mod:`specmon.signals`), the
  rudder law ``u_r = −k_ψP ψ − k_yP y − …`` is stable when ``ψ`` is positive nose
  *left* (a right-handed rotation about the frame's up axis) and ``u_r`` positive yaws
  the nose left (the aerodynamic convention, trailing edge left, which is also JSBSim's
  ``fcs/rudder-cmd-norm``).  The seam's ψ is positive nose right, so the law uses −ψ.
* ``u_a`` is positive rolling right (right wing down, φ > 0), as is JSBSim's aileron.

What was changed for the c310 (and why):

* Thrust: the paper's newtons are the model's real newtons.  A piston engine's throttle sets
  power, and the thrust it gives depends on the airspeed, so the c310's thrust is measured
  against its throttle at the approach speed (:func:`specmon.sim.airframe.thrust_curve`) and
  :class:`CommandMap` inverts that curve: a command of N newtons is the throttle at which the
  model gives N newtons.  So k_uP = 70 N per m/s and k_uI = 2 N per m/s·s mean what the
  Appendix says.  (A linear 0..10000 N -> 0..1 map made a commanded newton worth 0.67 real
  newtons near trim, and called the c310's 2233 N of trim thrust 6930 N.)  The model's full
  throttle gives 4271 N at 50 m/s, below the paper's 10000 N limit: commands above it
  saturate at full throttle.
* ``k_t``: the paper's 5000 N is the Baron's thrust at its trim point; the c310 (a
  different airframe, flaps 15°, gear down) is trimmed by JSBSim, so ``k_t`` is the c310's
  real thrust at its trim throttle (2248 N at 50 m/s).  Without that the speed loop
  (70 N per m/s) would have to find the difference through a slow integrator and the
  approach would start off speed.
* The trim's surface positions are the zero of each law: JSBSim puts the elevator trim in
  ``fcs/pitch-trim-cmd-norm`` and leaves aileron and rudder offsets for the propeller
  torque; the laws command deflections about them (the paper's laws have no feed-forward
  for the surfaces either).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

from .airframe import ThrustCurve, Trim
from .glideslope import Glidepath
from .seam import AircraftState


def clip(value: float, low: float, high: float) -> float:
    return low if value < low else high if value > high else value


@dataclass(frozen=True)
class LateralGains:
    """Appendix Table 6: deg/deg, deg/m; integral gains per second."""

    k_psi_p: float = 1.0
    k_y_p: float = 0.5
    k_phi_p: float = 1.0
    k_psi_i: float = 0.1
    k_y_i: float = 0.01
    k_phi_i: float = 0.1
    rudder_limit_deg: float = 27.0
    aileron_limit_deg: float = 20.0


@dataclass(frozen=True)
class LongitudinalGains:
    """Appendix Table 7."""

    u_des: float = 50.0  # m/s
    k_t: float = 5000.0  # N, thrust at the trim point (replaced by the c310's trim)
    k_u_p: float = 70.0  # N/(m/s)
    k_u_i: float = 2.0  # N/(m/s·s)
    k_theta_p: float = 8.0  # deg/deg
    k_q_p: float = 0.05  # deg/(deg/s)
    k_h_p: float = 0.3  # deg/m
    k_h_i: float = 0.01  # deg/(m·s)
    thrust_min_n: float = 0.0
    thrust_max_n: float = 10000.0
    elevator_min_deg: float = -15.0  # trailing edge down
    elevator_max_deg: float = 30.0  # trailing edge up


@dataclass(frozen=True)
class Commands:
    """One control step's output: the paper's units (saturated) and JSBSim's."""

    rudder_deg: float
    aileron_deg: float
    elevator_deg: float
    thrust_n: float
    theta_c_deg: float
    h_c: float
    rudder_norm: float = 0.0
    aileron_norm: float = 0.0
    elevator_norm: float = 0.0
    throttle_norm: float = 0.0
    saturated: tuple[str, ...] = ()

    def as_dict(self, prefix: str = "cmd_") -> dict[str, float]:
        return {prefix + k: getattr(self, k) for k in (
            "rudder_deg", "aileron_deg", "elevator_deg", "thrust_n", "theta_c_deg", "h_c",
            "rudder_norm", "aileron_norm", "elevator_norm", "throttle_norm")}


#: the laws' own range mapped linearly onto the throttle, for tests of the laws without a model
LINEAR_THRUST = ThrustCurve((0.0, 1.0), (0.0, 10000.0), speed_ms=float("nan"), altitude_m=float("nan"),
                            aircraft="linear 0..10000 N")


@dataclass(frozen=True)
class CommandMap:
    """Degrees and newtons -> JSBSim's normalised commands, through the model's own limits.

    Each surface's full travel in the paper (its saturation limits: rudder ±27°, aileron
    ±20°, elevator −15°…+30°) is mapped onto the full travel of the JSBSim model's
    normalised command (−1…+1), which the model's flight-control system turns into its
    own surface angles (c310: rudder ±27°, ailerons −18°…+14°, all-moving tail −14°…+4°).
    So a command at the paper's limit is a command at the model's limit, and a fraction of
    travel stays a fraction of travel.  Thrust goes through the model's measured thrust
    curve (the module's docstring): N newtons commanded is the throttle that gives N
    newtons; the default curve, for tests of the laws without a model, is linear 0…10000 N.
    The trim point's normalised positions are added: the laws command deflections about the
    trim.
    """

    rudder_limit_deg: float = 27.0
    aileron_limit_deg: float = 20.0
    elevator_down_deg: float = 15.0
    elevator_up_deg: float = 30.0
    thrust: ThrustCurve = LINEAR_THRUST
    trim_rudder: float = 0.0
    trim_aileron: float = 0.0
    trim_elevator: float = 0.0

    def rudder(self, deg: float) -> float:  # + nose left, as JSBSim
        return clip(self.trim_rudder + deg / self.rudder_limit_deg, -1.0, 1.0)

    def aileron(self, deg: float) -> float:  # + roll right, as JSBSim
        return clip(self.trim_aileron + deg / self.aileron_limit_deg, -1.0, 1.0)

    def elevator(self, deg: float) -> float:  # paper + nose up; JSBSim + nose down
        travel = self.elevator_up_deg if deg >= 0 else self.elevator_down_deg
        return clip(self.trim_elevator - deg / travel, -1.0, 1.0)

    def throttle(self, newtons: float) -> float:
        return clip(self.thrust.throttle_for(newtons), 0.0, 1.0)

    def thrust_of_throttle(self, throttle: float) -> float:
        return self.thrust.thrust(throttle)


@dataclass(frozen=True)
class PathOffset:
    """The paper's initial-deviation procedure (§IV.C): while the controllers' own x is at or
    beyond ``until_x`` they track the glideslope shifted by ``dy`` (m, + left) and ``dh`` (m,
    + up); closer in, the original one.  The default (no shift) is the plain approach."""

    dy: float = 0.0
    dh: float = 0.0
    until_x: float = 0.0

    def at(self, x: float) -> tuple[float, float]:
        """(y reference, height offset) at the controllers' x."""
        return (self.dy, self.dh) if x >= self.until_x else (0.0, 0.0)


@dataclass
class Integrators:
    psi: float = 0.0
    y: float = 0.0
    phi: float = 0.0
    u: float = 0.0
    h: float = 0.0


@dataclass
class Autoland:
    """Both laws and the command map; ``step`` is one control step."""

    path: Glidepath
    lateral: LateralGains = field(default_factory=LateralGains)
    longitudinal: LongitudinalGains = field(default_factory=LongitudinalGains)
    cmap: CommandMap = field(default_factory=CommandMap)
    offset: "PathOffset" = field(default_factory=lambda: PathOffset())
    sums: Integrators = field(default_factory=Integrators)

    @classmethod
    def for_trim(cls, path: Glidepath, trim: Trim, lateral: LateralGains | None = None,
                 longitudinal: LongitudinalGains | None = None, use_trim_thrust: bool = True,
                 thrust: ThrustCurve = LINEAR_THRUST, offset: "PathOffset | None" = None) -> "Autoland":
        """The laws about ``trim``, thrust through ``thrust`` (the model's measured curve)."""
        lat = lateral or LateralGains()
        lon = longitudinal or LongitudinalGains()
        cmap = CommandMap(rudder_limit_deg=lat.rudder_limit_deg, aileron_limit_deg=lat.aileron_limit_deg,
                          elevator_down_deg=-lon.elevator_min_deg, elevator_up_deg=lon.elevator_max_deg,
                          thrust=thrust, trim_rudder=trim.rudder,
                          trim_aileron=trim.aileron, trim_elevator=trim.elevator)
        if use_trim_thrust:
            lon = replace(lon, k_t=cmap.thrust_of_throttle(trim.throttle))
        return cls(path=path, lateral=lat, longitudinal=lon, cmap=cmap, offset=offset or PathOffset())

    def step(self, s: AircraftState, dt: float) -> Commands:
        lat, lon, sums = self.lateral, self.longitudinal, self.sums
        saturated = []
        y_ref, dh = self.offset.at(s.x)
        # --- lateral (eq. 1); psi_left is the paper's ψ, positive nose left (module doc)
        psi_left = -s.psi
        e_y = s.y - y_ref
        sums.psi += psi_left * dt
        sums.y += e_y * dt
        sums.phi += s.phi * dt
        u_r = -lat.k_psi_p * psi_left - lat.k_y_p * e_y - lat.k_psi_i * sums.psi - lat.k_y_i * sums.y
        u_a = -lat.k_phi_p * s.phi - lat.k_phi_i * sums.phi
        u_r_sat = clip(u_r, -lat.rudder_limit_deg, lat.rudder_limit_deg)
        u_a_sat = clip(u_a, -lat.aileron_limit_deg, lat.aileron_limit_deg)
        # --- longitudinal (eq. 2)
        h_c = float(self.path.height(s.x)) + dh
        e_h = s.h - h_c
        sums.h += e_h * dt
        theta_c = -lon.k_h_p * e_h - lon.k_h_i * sums.h
        u_e = -lon.k_theta_p * (s.theta - theta_c) - lon.k_q_p * s.q
        e_u = s.u - lon.u_des
        sums.u += e_u * dt
        u_t = -lon.k_u_p * e_u - lon.k_u_i * sums.u + lon.k_t
        u_e_sat = clip(u_e, lon.elevator_min_deg, lon.elevator_max_deg)
        u_t_sat = clip(u_t, lon.thrust_min_n, lon.thrust_max_n)
        for name, raw, sat in (("rudder", u_r, u_r_sat), ("aileron", u_a, u_a_sat),
                               ("elevator", u_e, u_e_sat), ("thrust", u_t, u_t_sat)):
            if raw != sat:
                saturated.append(name)
        m = self.cmap
        return Commands(
            rudder_deg=u_r_sat, aileron_deg=u_a_sat, elevator_deg=u_e_sat, thrust_n=u_t_sat,
            theta_c_deg=theta_c, h_c=h_c,
            rudder_norm=m.rudder(u_r_sat), aileron_norm=m.aileron(u_a_sat),
            elevator_norm=m.elevator(u_e_sat), throttle_norm=m.throttle(u_t_sat),
            saturated=tuple(saturated),
        )


__all__ = ["Autoland", "Commands", "CommandMap", "LINEAR_THRUST", "LateralGains", "LongitudinalGains",
           "PathOffset", "clip"]
