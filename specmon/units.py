"""Units: the one table of the units specmon reads, by dimension, and quantities written with
their unit ("48kt", "1000ft").

Every unit a user writes (an option, a specification file's ``unit = "kt"``, a column
mapping) goes through :data:`UNITS`: converted to the dimension's SI unit (m, m/s, s; angles
in degrees, as the specification files and the trace's signals hold them), or refused with
the reason (unknown, or of another dimension than the value needs).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

FT = 0.3048  # m per ft
KT = 1852.0 / 3600.0  # m/s per kt
FPM = FT / 60.0  # m/s per ft/min
NM = 1852.0  # m per NM

LENGTH, SPEED, ANGLE, TIME, RATIO = "length", "speed", "angle", "time", "ratio"
SI = {LENGTH: "m", SPEED: "m/s", ANGLE: "deg", TIME: "s", RATIO: ""}


@dataclass(frozen=True)
class Unit:
    dimension: str
    factor: float  # to the dimension's SI unit (SI above)


UNITS: dict[str, Unit] = {
    "m": Unit(LENGTH, 1.0), "ft": Unit(LENGTH, FT), "km": Unit(LENGTH, 1000.0), "nm": Unit(LENGTH, NM),
    "m/s": Unit(SPEED, 1.0), "mps": Unit(SPEED, 1.0), "kt": Unit(SPEED, KT), "kts": Unit(SPEED, KT),
    "kn": Unit(SPEED, KT), "knots": Unit(SPEED, KT), "km/h": Unit(SPEED, 1000.0 / 3600.0),
    "kmh": Unit(SPEED, 1000.0 / 3600.0), "mph": Unit(SPEED, 0.44704), "ft/s": Unit(SPEED, FT),
    "fpm": Unit(SPEED, FPM), "ft/min": Unit(SPEED, FPM), "m/min": Unit(SPEED, 1.0 / 60.0),
    "deg": Unit(ANGLE, 1.0), "°": Unit(ANGLE, 1.0), "rad": Unit(ANGLE, 180.0 / math.pi),
    "s": Unit(TIME, 1.0), "min": Unit(TIME, 60.0),
}


def units_of(dimension: str) -> list[str]:
    return [name for name, u in UNITS.items() if u.dimension == dimension]


def unit(name: str, dimension: str | None = None) -> Unit:
    """The unit ``name`` (any case), of ``dimension`` when given; ValueError saying why not."""
    u = UNITS.get(name.strip().lower())
    if u is None:
        known = units_of(dimension) if dimension else sorted(UNITS)
        raise ValueError(f"unknown unit {name!r}; known{f' {dimension} units' if dimension else ''}: "
                         f"{', '.join(known)}")
    if dimension is not None and u.dimension != dimension:
        raise ValueError(f"{name!r} is a unit of {u.dimension}, not of {dimension} "
                         f"({', '.join(units_of(dimension))})")
    return u


def parse_quantity(text: str, default_unit: str = "m/s", dimension: str | None = None) -> float:
    """``'48kt'`` -> 24.69 (m/s); a bare number takes ``default_unit``.  The value must be a
    finite number (``1e400`` is not); with ``dimension`` the unit must be one of it
    (``'48ft'`` is not a speed)."""
    match = re.fullmatch(r"\s*([-+]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][-+]?\d+)?)\s*([A-Za-z/°]*)\s*", text)
    if not match:
        raise ValueError(f"cannot read {text!r} as a number with a unit (e.g. 48kt, 25m/s)")
    value = float(match.group(1))
    u = unit(match.group(2) or default_unit, dimension)
    si = value * u.factor
    if not math.isfinite(si):
        raise ValueError(f"{text!r} is not a finite number")
    return si


def pressure_to_qnh_offset_m(qnh_hpa: float) -> float:
    """Height to add to a pressure altitude (1013.25 hPa datum) to get altitude on QNH.

    ISA barometric formula; about +8.3 m (27 ft) per hPa above standard near sea level.
    """
    return 44330.77 * (1.0 - (1013.25 / qnh_hpa) ** 0.190263)
