"""Geodetic samples -> the runway threshold frame of the paper (see :mod:`specmon.signals`).

x, y come from the local east-north-up plane at the threshold (pymap3d, WGS-84);
h is the altitude above the threshold elevation (both in the same datum, MSL after the
datum correction), which is what "height above the threshold" means to a pilot; the
ENU up-component would add the earth's curvature drop (8 m at 10 km) to it.
"""

from __future__ import annotations

import numpy as np
import pymap3d

from .runways import Runway


def axis(runway: Runway) -> tuple[np.ndarray, np.ndarray]:
    """Unit vectors (east, north) of the landing direction and of 'left of it'."""
    hdg = np.radians(runway.heading_deg)
    forward = np.array([np.sin(hdg), np.cos(hdg)])
    left = np.array([-np.cos(hdg), np.sin(hdg)])
    return forward, left


def position(lat, lon, alt, runway: Runway) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """x (m, positive before the threshold), y (m, positive left), h (m above threshold)."""
    lat = np.asarray(lat, dtype=float)
    lon = np.asarray(lon, dtype=float)
    e, n, _ = pymap3d.geodetic2enu(lat, lon, np.zeros_like(lat), runway.lat, runway.lon, 0.0)
    forward, left = axis(runway)
    x = -(e * forward[0] + n * forward[1])
    y = e * left[0] + n * left[1]
    h = np.asarray(alt, dtype=float) - runway.elevation_m
    return np.asarray(x), np.asarray(y), h


def ground_velocity(groundspeed, track_deg, vertical_rate, runway: Runway):
    """u (towards the runway), v (dy/dt, positive drifting left), w (positive descending)."""
    rel = np.radians(np.asarray(track_deg, dtype=float) - runway.heading_deg)
    gs = np.asarray(groundspeed, dtype=float)
    u = gs * np.cos(rel)
    v = -gs * np.sin(rel)  # track to the right of the runway heading drifts right (y falls)
    w = -np.asarray(vertical_rate, dtype=float)
    return u, v, w


def relative_heading(track_deg, runway: Runway):
    """Heading or track relative to the runway, wrapped to [-180, 180); arrays or a float (the
    live session asks for one sample at a time, where numpy's call overhead is most of the cost)."""
    track = track_deg if isinstance(track_deg, float) else np.asarray(track_deg, dtype=float)
    return (track - runway.heading_deg + 180.0) % 360.0 - 180.0


def derivative(t, values) -> np.ndarray:
    """Central-difference rate of change, robust to repeated timestamps."""
    t = np.asarray(t, dtype=float)
    values = np.asarray(values, dtype=float)
    if len(t) < 2:
        return np.full_like(values, np.nan)
    return np.gradient(values, t + np.arange(len(t)) * 1e-9)
