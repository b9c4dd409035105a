"""Geodetic samples -> the runway threshold frame of the paper (see :mod:`specmon.signals`).

x, y come from the local east-north-up plane at the threshold (pymap3d, WGS-84);
h is the altitude above the threshold elevation (both in the same datum, MSL after the
datum correction), which is what "height above the threshold" means to a pilot; the
ENU up-component would add the earth's curvature drop (8 m at 10 km) to it.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import pymap3d

from .runways import Runway


def axis(runway: Runway) -> tuple[np.ndarray, np.ndarray]:
    """Unit vectors (east, north) of the landing direction and of 'left of it'."""
    return axis_of(runway.heading_deg)


def axis_of(heading_deg: float) -> tuple[np.ndarray, np.ndarray]:
    hdg = np.radians(heading_deg)
    forward = np.array([np.sin(hdg), np.cos(hdg)])
    left = np.array([-np.cos(hdg), np.sin(hdg)])
    return forward, left


@dataclass(frozen=True)
class Positions:
    """Positions as earth-centred coordinates (ECEF, WGS-84, m on the ellipsoid), converted
    once: a track is put in the frame of every runway near it (detection), then of its own
    (the datum, the window), and each frame is then a rotation of these.  Gives
    :func:`position`'s x and y bit for bit (they are computed by it): pymap3d's geodetic2enu
    is geodetic2ecef of both points and uvw2enu of the difference."""

    x: np.ndarray
    y: np.ndarray
    z: np.ndarray

    @classmethod
    def of(cls, lat, lon) -> "Positions":
        lat = np.asarray(lat, dtype=float)
        lon = np.asarray(lon, dtype=float)
        return cls(*pymap3d.geodetic2ecef(lat, lon, np.zeros_like(lat)))

    def rows(self, start: int, stop: int) -> "Positions":
        return Positions(self.x[start:stop], self.y[start:stop], self.z[start:stop])

    def xy(self, runway: Runway) -> tuple[np.ndarray, np.ndarray]:
        """x (m, positive before the threshold) and y (m, positive left) in ``runway``'s frame."""
        x0, y0, z0 = pymap3d.geodetic2ecef(runway.lat, runway.lon, 0.0)
        e, n, _ = pymap3d.uvw2enu(self.x - x0, self.y - y0, self.z - z0, runway.lat, runway.lon)
        forward, left = axis(runway)
        return np.asarray(-(e * forward[0] + n * forward[1])), np.asarray(e * left[0] + n * left[1])

    def xy_many(self, runways: list[Runway]) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`xy` for several runways at once: row k of each is ``xy(runways[k])`` bit for
        bit (tested).  Detection tries a track against every runway near it (thirty at a big
        airport): one pass of whole-array operations instead of thirty, each of which costs
        more in numpy's and pymap3d's call overhead than in arithmetic on a 600-sample
        track.  pymap3d's uvw2enu is written out for it (``cos(lon0) * u + sin(lon0) * v``
        ...), with each runway's constants computed as pymap3d computes them."""
        if not runways:
            return np.empty((0, len(self.x))), np.empty((0, len(self.x)))
        k = np.array([_frame_constants(r.lat, r.lon, r.heading_deg) for r in runways], dtype=float)
        x0, y0, z0, cos_lon, sin_lon, cos_lat, sin_lat, f0, f1, l0, l1 = (k[:, i:i + 1] for i in range(11))
        u, v, w = self.x - x0, self.y - y0, self.z - z0
        t = cos_lon * u + sin_lon * v
        east = -sin_lon * u + cos_lon * v
        north = -sin_lat * t + cos_lat * w
        return -(east * f0 + north * f1), east * l0 + north * l1


@lru_cache(maxsize=4096)
def _frame_constants(lat: float, lon: float, heading_deg: float) -> tuple[float, ...]:
    """A runway's constants for :meth:`Positions.xy_many`, as pymap3d computes them: its
    threshold in ECEF, the cosines and sines of its latitude and longitude, and its axes.
    Remembered: a fleet puts every flight near an airport in the frames of the same runways,
    and these cost 0.1 ms a flight (measured), more than the rotation of a track."""
    ref = pymap3d.geodetic2ecef(lat, lon, 0.0)
    lat0, lon0 = np.radians(lat), np.radians(lon)
    forward, left = axis_of(heading_deg)
    return (*(float(v) for v in ref), float(np.cos(lon0)), float(np.sin(lon0)), float(np.cos(lat0)),
            float(np.sin(lat0)), float(forward[0]), float(forward[1]), float(left[0]), float(left[1]))


def position(lat, lon, alt, runway: Runway) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """x (m, positive before the threshold), y (m, positive left), h (m above threshold)."""
    x, y = Positions.of(lat, lon).xy(runway)
    h = np.asarray(alt, dtype=float) - runway.elevation_m
    return x, y, h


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
    return wrap_degrees(track - runway.heading_deg)


def wrap_degrees(angle):
    """An angle difference wrapped to [-180, 180)."""
    return (angle + 180.0) % 360.0 - 180.0


def derivative(t, values) -> np.ndarray:
    """Central-difference rate of change, robust to repeated timestamps."""
    t = np.asarray(t, dtype=float)
    values = np.asarray(values, dtype=float)
    if len(t) < 2:
        return np.full_like(values, np.nan)
    return np.gradient(values, t + np.arange(len(t)) * 1e-9)
