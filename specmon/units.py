"""Unit conversions, and parsing of quantities written with their unit ("48kt", "1000ft")."""

from __future__ import annotations

import re

FT = 0.3048  # m per ft
KT = 1852.0 / 3600.0  # m/s per kt
FPM = FT / 60.0  # m/s per ft/min
NM = 1852.0  # m per NM

_TO_SI = {
    "m": 1.0, "ft": FT, "km": 1000.0, "nm": NM,
    "m/s": 1.0, "mps": 1.0, "kt": KT, "kts": KT, "kn": KT, "knots": KT, "km/h": 1000.0 / 3600.0,
    "fpm": FPM, "ft/min": FPM,
    "deg": 1.0, "°": 1.0,
}


def parse_quantity(text: str, default_unit: str = "m/s") -> float:
    """``'48kt'`` -> 24.69 (m/s); a bare number takes ``default_unit``."""
    match = re.fullmatch(r"\s*([-+]?\d+(?:\.\d*)?(?:[eE][-+]?\d+)?)\s*([A-Za-z/°]*)\s*", text)
    if not match:
        raise ValueError(f"cannot read {text!r} as a number with a unit (e.g. 48kt, 25m/s)")
    value, unit = float(match.group(1)), (match.group(2) or default_unit).lower()
    if unit not in _TO_SI:
        raise ValueError(f"unknown unit {unit!r} in {text!r}; known: {', '.join(sorted(_TO_SI))}")
    return value * _TO_SI[unit]


def pressure_to_qnh_offset_m(qnh_hpa: float) -> float:
    """Height to add to a pressure altitude (1013.25 hPa datum) to get altitude on QNH.

    ISA barometric formula; about +8.3 m (27 ft) per hPa above standard near sea level.
    """
    return 44330.77 * (1.0 - (1013.25 / qnh_hpa) ** 0.190263)
