"""The glidepath and its waypoints, from the runway geometry and the threshold crossing height.

The paper's longitudinal law tracks ``h_c = h_threshold + x·tan γ`` with ``h_threshold``
the glidepath's height over the threshold (KARB: 253.3 m field + 20 ft TCH = 259.5 m MSL,
the paper's 259.51 m).  Heights here are above the threshold, as in the runway frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from specmon.frame import axis
from specmon.runways import Runway


@dataclass(frozen=True)
class Glidepath:
    tch_m: float  # glidepath height over the threshold
    gamma_deg: float = 3.0

    @classmethod
    def of(cls, runway: Runway, tch_m: float | None = None, gamma_deg: float | None = None) -> "Glidepath":
        return cls(tch_m=runway.tch_m if tch_m is None else tch_m,
                   gamma_deg=runway.glidepath_deg if gamma_deg is None else gamma_deg)

    @property
    def slope(self) -> float:
        return math.tan(math.radians(self.gamma_deg))

    def height(self, x):
        """Commanded height above the threshold at distance ``x`` (m) before it."""
        return self.tch_m + np.asarray(x, dtype=float) * self.slope if np.ndim(x) else self.tch_m + x * self.slope

    @property
    def touchdown_x(self) -> float:
        """Where the path meets the runway (negative: past the threshold; KARB: −116 m ≈ 380 ft)."""
        return -self.tch_m / self.slope


@dataclass(frozen=True)
class Waypoints:
    """Points along the path: runway frame (x, y, h) and geodetic (lat, lon, alt MSL)."""

    x: np.ndarray
    y: np.ndarray
    h: np.ndarray
    lat: np.ndarray
    lon: np.ndarray
    alt: np.ndarray


def waypoints(runway: Runway, path: Glidepath, x_start: float, spacing_m: float = 50.0,
              x_end: float = 0.0) -> Waypoints:
    """Waypoints every ``spacing_m`` from ``x_start`` (the aircraft) down to ``x_end``
    (the threshold by default) on the centreline and the glidepath."""
    if spacing_m <= 0 or x_start <= x_end:
        raise ValueError("waypoints need x_start > x_end and a positive spacing")
    n = int(math.ceil((x_start - x_end) / spacing_m))
    x = np.linspace(x_start, x_end, n + 1)
    h = path.height(x)
    lat, lon = to_geodetic(runway, x, np.zeros_like(x))
    return Waypoints(x=x, y=np.zeros_like(x), h=h, lat=lat, lon=lon, alt=runway.elevation_m + h)


def to_geodetic(runway: Runway, x, y):
    """Runway frame (x back from the threshold, y left) -> latitude, longitude.

    The exact inverse of :func:`specmon.frame.position` (the same WGS-84 local tangent
    plane at the threshold), so that an aircraft placed at (x, y) reads back as (x, y);
    a spherical great-circle step would put it 3 m off the centreline at 2 km.
    """
    import pymap3d

    forward, left = axis(runway)
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    east = -x * forward[0] + y * left[0]
    north = -x * forward[1] + y * left[1]
    lat, lon, _ = pymap3d.enu2geodetic(east, north, np.zeros_like(east), runway.lat, runway.lon, 0.0)
    return np.asarray(lat), np.asarray(lon)
