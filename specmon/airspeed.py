"""What u stands for in Φ1: the airspeed basis, one rule for whole traces and single samples.

V_so, and with it Φ1's bound, is an airspeed.  In order of preference u is the body-frame
velocity along the aircraft's x axis where the attitude is known (the paper's u); else a
logged airspeed (MAVLink VFR_HUD, DataFlash ARSP, ULog airspeed, readsb IAS) where a sample
has one; else the ground speed along the approach plus the headwind component of a given
surface wind; else the ground speed along the approach alone.  The offline checker
(:mod:`specmon.checker`) applies it to a framed trace's columns, the live session to each
framed sample.
"""

from __future__ import annotations

import math

import numpy as np

from .runways import Runway


def wind_components(wind: tuple[float, float], runway: Runway) -> tuple[float, float]:
    """(headwind, crosswind) in m/s of ``wind`` = (from, deg true; speed, m/s) on ``runway``."""
    wdir, wspd = wind
    rel = math.radians(wdir - runway.heading_deg)
    return wspd * math.cos(rel), wspd * math.sin(rel)


def approach_u(u_ground, airspeed, wind: tuple[float, float] | None, runway: Runway):
    """u for Φ1 where the velocities are the runway-frame ground velocity (not body-frame):
    the logged ``airspeed`` where it is known (finite), else the along-approach ground speed
    ``u_ground`` plus the headwind of ``wind``.  Arrays or floats."""
    u = u_ground
    if wind is not None:
        u = u + wind_components(wind, runway)[0]  # air-relative speed along the approach
    if isinstance(u, float):  # one sample (live): numpy's call costs more than the rule
        return airspeed if math.isfinite(airspeed) else u
    return np.where(np.isfinite(airspeed), airspeed, u)
