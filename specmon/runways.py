"""Runways: the bundled OurAirports extract, and runways given by the user.

A :class:`Runway` is one landing direction: its threshold (displaced where the database
declares a displaced threshold), elevation, true heading of the landing direction, length
and width.  ``Runway.name`` is ``AIRPORT/IDENT`` (``LFPG/26R``), the form ``--runway``
takes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from functools import lru_cache
from importlib import resources
from pathlib import Path

import numpy as np
import pandas as pd

from .errors import InputError
from .files import load_toml
from .units import FT

EARTH_RADIUS_M = 6371008.8
DEFAULT_TCH_M = 50 * FT  # ILS reference datum height when the runway has no published TCH


@dataclass(frozen=True)
class Runway:
    airport: str
    ident: str
    lat: float  # threshold (displaced where declared), deg
    lon: float
    elevation_m: float  # threshold elevation, m MSL
    heading_deg: float  # true heading of the landing direction
    length_m: float = float("nan")  # landing distance available from the threshold
    width_m: float = float("nan")
    displaced_m: float = 0.0
    tch_m: float = DEFAULT_TCH_M  # threshold crossing height of the glidepath
    glidepath_deg: float = 3.0
    surface: str = ""
    airport_name: str = ""
    source: str = "OurAirports (bundled extract, 2022-10-11)"
    closed: bool = False
    end_elevation_m: float = float("nan")  # elevation at the far end (runway slope), m MSL

    def elevation_at(self, x):
        """Runway surface elevation at frame coordinate ``x`` (negative past the threshold)."""
        if not (self.length_m > 0) or self.end_elevation_m != self.end_elevation_m:
            return self.elevation_m + 0.0 * x
        frac = min_max(-x / self.length_m)
        return self.elevation_m + (self.end_elevation_m - self.elevation_m) * frac

    @property
    def name(self) -> str:
        return f"{self.airport}/{self.ident}"

    def describe(self) -> str:
        disp = f", displaced threshold {self.displaced_m:.0f} m" if self.displaced_m > 0 else ""
        return (f"{self.name} heading {self.heading_deg:.1f}°T, threshold {self.lat:.6f},"
                f"{self.lon:.6f} elev {self.elevation_m:.1f} m{disp} ({self.source})")

    def to_dict(self) -> dict:
        return {k: getattr(self, k) for k in self.__dataclass_fields__} | {"name": self.name}


def min_max(v):
    return np.clip(v, 0.0, 1.0)


def destination(lat: float, lon: float, bearing_deg: float, distance_m: float) -> tuple[float, float]:
    """Point at ``distance_m`` along the WGS-84 geodesic from (lat, lon) at ``bearing_deg``."""
    from pymap3d.vincenty import vreckon

    if distance_m == 0:
        return lat, lon
    if distance_m < 0:
        bearing_deg, distance_m = bearing_deg + 180.0, -distance_m
    lat2, lon2 = vreckon(lat, lon, distance_m, bearing_deg % 360.0)
    return float(lat2), (float(lon2) + 540.0) % 360.0 - 180.0


def bearing(lat1, lon1, lat2, lon2):
    """Initial great-circle bearing, deg true (vectorised)."""
    p1, p2 = np.radians(lat1), np.radians(lat2)
    dl = np.radians(np.asarray(lon2) - np.asarray(lon1))
    yv = np.sin(dl) * np.cos(p2)
    xv = np.cos(p1) * np.sin(p2) - np.sin(p1) * np.cos(p2) * np.cos(dl)
    return (np.degrees(np.arctan2(yv, xv)) + 360.0) % 360.0


def haversine_m(lat1, lon1, lat2, lon2):
    """Great-circle distance in metres: the one distance of the project.  Arrays, or floats
    (then with :mod:`math`: numpy costs ~10 µs a call on single values, and the live session
    measures one step at a time)."""
    xp = math if all(isinstance(v, float) for v in (lat1, lon1, lat2, lon2)) else np
    p1, p2 = xp.radians(lat1), xp.radians(lat2)
    dp = p2 - p1
    dl = xp.radians(lon2 - lon1) if xp is math else np.radians(np.asarray(lon2) - np.asarray(lon1))
    a = xp.sin(dp / 2) ** 2 + xp.cos(p1) * xp.cos(p2) * xp.sin(dl / 2) ** 2
    a = min(max(a, 0.0), 1.0) if xp is math else np.clip(a, 0.0, 1.0)  # rounding can push a past 1
    return 2 * EARTH_RADIUS_M * (math.asin(math.sqrt(a)) if xp is math else np.arcsin(np.sqrt(a)))


class RunwayDatabase:
    """The bundled extract (one row per runway end), searchable by airport and position."""

    def __init__(self, table: pd.DataFrame, source: str = "OurAirports (bundled extract, 2022-10-11)"):
        self.table = table.reset_index(drop=True)
        self.source = source
        self._runways: dict[int, Runway] = {}
        self._latlon: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None

    @classmethod
    @lru_cache(maxsize=1)
    def bundled(cls) -> "RunwayDatabase":
        with resources.files("specmon.data").joinpath("runways.csv.gz").open("rb") as fh:
            table = pd.read_csv(fh, compression="gzip", dtype={"airport": str, "ident": str})
        return cls(table)

    def _runway(self, i: int) -> Runway:
        if i not in self._runways:
            self._runways[i] = _row_to_runway(self.table.iloc[i], self.source)
        return self._runways[i]

    def airport(self, icao: str) -> list[Runway]:
        rows = np.flatnonzero(self.table["airport"].str.upper().to_numpy() == icao.upper())
        return [self._runway(i) for i in rows]

    def get(self, name: str) -> Runway:
        """``'LFPG/26R'`` -> Runway; an InputError listing the known idents otherwise."""
        if "/" not in name:
            raise InputError(f"runway {name!r} must be written AIRPORT/IDENT, e.g. LFPG/26R", "--runway")
        icao, ident = name.upper().split("/", 1)
        runways = self.airport(icao)
        if not runways:
            raise InputError(f"airport {icao!r} is not in the runway database", "--runway")
        for rw in runways:
            if rw.ident.upper() == ident:
                return rw
        known = ", ".join(sorted(r.ident for r in runways))
        raise InputError(f"airport {icao} has no runway {ident!r}; it has {known}", "--runway")

    def _by_latitude(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(row numbers sorted by latitude, their latitudes, longitudes): the index the position
        searches use, built once (a fleet run asks for every flight)."""
        if self._latlon is None:
            lat, lon = self.table["lat"].to_numpy(dtype=float), self.table["lon"].to_numpy(dtype=float)
            order = np.argsort(lat, kind="stable")
            self._latlon = (order, lat[order], lon[order])
        return self._latlon

    def _band(self, lat_low: float, lat_high: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(rows, lat, lon) of the runway ends with lat_low < lat < lat_high, in table order."""
        order, lat, lon = self._by_latitude()
        a, b = np.searchsorted(lat, lat_low, side="right"), np.searchsorted(lat, lat_high, side="left")
        keep = np.argsort(order[a:b], kind="stable")
        return order[a:b][keep], lat[a:b][keep], lon[a:b][keep]

    def near(self, lat: float, lon: float, radius_m: float) -> list[Runway]:
        lat_tol = radius_m / 111_000.0
        lon_tol = lat_tol / max(math.cos(math.radians(lat)), 0.05)
        rows, t_lat, t_lon = self._band(lat - 2 * lat_tol, lat + 2 * lat_tol)  # wider than the box: it decides
        box = (np.abs(t_lat - lat) < lat_tol) & (np.abs(((t_lon - lon + 180) % 360) - 180) < lon_tol)
        out = [self._runway(i) for i in rows[box]]
        return [r for r in out if haversine_m(lat, lon, r.lat, r.lon) <= radius_m]

    def near_any(self, lats, lons, radius_m: float) -> list[Runway]:
        """Runway ends within ``radius_m`` of any of the points (the latitude band from a sorted
        index, then the box, then distances)."""
        lats, lons = np.asarray(lats, float), np.asarray(lons, float)
        ok = np.isfinite(lats) & np.isfinite(lons)
        lats, lons = lats[ok], lons[ok]
        if not len(lats):
            return []
        lat_tol = radius_m / 111_000.0
        lon_tol = lat_tol / max(math.cos(math.radians(float(np.max(np.abs(lats))))), 0.05)
        rows, t_lat, t_lon = self._band(lats.min() - lat_tol, lats.max() + lat_tol)
        box = ((t_lat > lats.min() - lat_tol) & (t_lat < lats.max() + lat_tol)
               & (t_lon > lons.min() - lon_tol) & (t_lon < lons.max() + lon_tol))
        idx = rows[box]
        if not len(idx):
            return []
        t_lat, t_lon = t_lat[box], t_lon[box]
        dist = haversine_m(t_lat[:, None], t_lon[:, None], lats[None, :], lons[None, :]).min(axis=1)
        return [self._runway(i) for i in idx[dist <= radius_m]]


def _f(value, default=float("nan")) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        return default
    return default if math.isnan(v) else v


def _row_to_runway(row: pd.Series, source: str) -> Runway:
    lat, lon = float(row["lat"]), float(row["lon"])
    far_lat, far_lon = _f(row.get("far_lat")), _f(row.get("far_lon"))
    if not math.isnan(far_lat) and not math.isnan(far_lon) and haversine_m(lat, lon, far_lat, far_lon) > 50:
        heading = float(bearing(lat, lon, far_lat, far_lon))  # exact axis from the two ends
    else:
        heading = _f(row.get("heading_deg"))
        if math.isnan(heading):
            digits = "".join(ch for ch in str(row["ident"]) if ch.isdigit())
            heading = float(digits) * 10.0 if digits else float("nan")  # magnetic: a last resort
    displaced = _f(row.get("displaced_ft"), 0.0) * FT
    elev_end = _f(row.get("elevation_ft"), _f(row.get("airport_elevation_ft"), 0.0)) * FT
    elev_far = _f(row.get("far_elevation_ft"), elev_end / FT) * FT
    length = _f(row.get("length_ft")) * FT
    if displaced > 0 and not math.isnan(heading):
        lat, lon = destination(lat, lon, heading, displaced)
    if displaced > 0 and length > 0:
        elev = elev_end + (elev_far - elev_end) * min(displaced / length, 1.0)
    else:
        elev = elev_end
    return Runway(
        airport=str(row["airport"]), ident=str(row["ident"]), lat=lat, lon=lon,
        elevation_m=elev, heading_deg=heading,
        length_m=length - displaced if length > 0 else float("nan"),
        width_m=_f(row.get("width_ft")) * FT, displaced_m=displaced,
        surface=str(row.get("surface", "") or ""),
        airport_name=str(row.get("airport_name", "") or ""),
        source=source, closed=bool(_f(row.get("closed"), 0.0)), end_elevation_m=elev_far,
    )


# what a runway the user gives may hold: (low, high) for numbers, in the Runway's units
_USER_RANGES = {"lat": (-90.0, 90.0), "lon": (-180.0, 180.0), "heading_deg": (0.0, 360.0),
                "elevation_m": (-500.0, 9000.0), "end_elevation_m": (-500.0, 9000.0),
                "length_m": (1.0, 20_000.0), "width_m": (1.0, 500.0), "displaced_m": (0.0, 5000.0),
                "tch_m": (0.0, 100.0), "glidepath_deg": (0.5, 15.0)}
_USER_TEXT = ("airport", "ident", "surface", "airport_name")


def _user_runway(values: dict, source: str, where: str | None = None) -> Runway:
    """A Runway from the user's values, each checked: a number where one is needed, finite and
    in its range (a NaN elevation would leave every height unknown without a word)."""
    out: dict = {}
    for key, value in values.items():
        if key in _USER_RANGES:
            low, high = _USER_RANGES[key]
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise InputError(f"{key} must be a number, not {value!r}", source, where)
            if not (low <= value <= high):  # False for NaN too
                raise InputError(f"{key} = {value!r} is outside {low:g} … {high:g}", source, where)
            out[key] = float(value)
        elif key in _USER_TEXT:
            if not isinstance(value, str) or not value.strip():
                raise InputError(f"{key} must be a non-empty string, not {value!r}", source, where)
            out[key] = value.strip()
        elif key == "closed":
            if not isinstance(value, bool):
                raise InputError(f"closed must be true or false, not {value!r}", source, where)
            out[key] = value
        else:
            known = ", ".join([*_USER_RANGES, *_USER_TEXT, "closed"])
            raise InputError(f"unknown key {key!r}; known: {known}", source, where)
    out.setdefault("airport", "USER")
    out.setdefault("ident", f"{round(out['heading_deg'] / 10) % 36 or 36:02d}")
    return Runway(**out)


def runway_from_threshold(text: str, source: str = "--runway-threshold") -> Runway:
    """``LAT,LON,HEADING,ELEVATION[,LENGTH,WIDTH,TCH]`` (deg, deg, deg true, m, m, m, m)."""
    parts = [p.strip() for p in text.split(",")]
    if len(parts) < 4 or len(parts) > 7:
        raise InputError("expected LAT,LON,HEADING,ELEVATION[,LENGTH,WIDTH,TCH] "
                         "(deg, deg, deg true, m MSL, m, m, m)", source, repr(text))
    try:
        nums = [float(p) for p in parts]
    except ValueError as exc:
        raise InputError(f"not a number: {exc}", source, repr(text)) from None
    keys = ("lat", "lon", "heading_deg", "elevation_m", "length_m", "width_m", "tch_m")
    runway = _user_runway(dict(zip(keys, nums)), source, repr(text))
    return replace(runway, source=f"user ({source})")


def runway_from_file(path: str | Path) -> Runway:
    """A small TOML runway file::

        airport = "STRIP"; ident = "23"; lat = ...; lon = ...; heading_deg = 235.0
        elevation_m = 120.0   # optional: length_m, width_m, tch_m, glidepath_deg
    """
    data = load_toml(path, "runway file")
    need = ("lat", "lon", "heading_deg", "elevation_m")
    missing = [k for k in need if k not in data]
    if missing:
        raise InputError(f"runway file lacks {', '.join(missing)}", str(path))
    runway = _user_runway(data, str(path))
    return replace(runway, source=f"runway file {Path(path).name}")


def with_tch(runway: Runway, tch_m: float) -> Runway:
    return replace(runway, tch_m=tch_m)
