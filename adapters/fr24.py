"""The Flightradar24 CSV export: ``Timestamp,UTC,Callsign,Position,Altitude,Speed,Direction``.

``Timestamp`` POSIX s, ``UTC`` the same as ISO 8601, ``Position`` ``"lat,lon"`` (quoted),
``Altitude`` ft (pressure altitude on 1013.25 hPa), ``Speed`` kt ground speed,
``Direction`` deg true track.  No vertical rate, no GNSS altitude, no aircraft address.
One export is one flight.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from specmon import signals as S
from specmon.errors import InputError
from specmon.trace import Trace
from specmon.units import FT, KT

from ._common import (check_altitude_range, check_speed_units, finish, first_text, numeric,
                      posix_time, read_csv_file, require_columns, require_samples)

DESCRIPTION = "Flightradar24 CSV export (Altitude ft, Speed kt ground speed, Direction deg track)"
HEADER = ["Timestamp", "UTC", "Callsign", "Position", "Altitude", "Speed", "Direction"]
TELLTALE = "header " + ",".join(HEADER)


def sniff(head) -> bool:
    if head.text is None:
        return False
    fields = [f.strip().strip('"') for f in head.first_line.split(",")]
    return {"Timestamp", "Position", "Altitude", "Speed", "Direction"} <= set(fields) or fields[:7] == HEADER


def read(path: str) -> Trace:
    table = read_csv_file(path)
    frame, lines = table.frame, table.lines
    time_col = "Timestamp" if "Timestamp" in frame else "UTC"
    require_columns(table, [time_col, "Position", "Altitude"], path, "a Flightradar24 export")
    require_samples(len(frame), path, f"line {table.header_line + 1}")
    lat, lon = _position(frame["Position"], lines, path)
    altitude_ft = numeric(frame["Altitude"], lines, "column 'Altitude'", path, "ft")
    # FR24 writes Altitude 0 for an aircraft on the ground: 0 is a ground marker, not a
    # measured pressure altitude (a real airborne 0 ft would be indistinguishable, and FR24
    # does not tell them apart either), so those samples are on ground with altitude unknown.
    onground = altitude_ft == 0.0
    alt = np.where(onground, np.nan, altitude_ft * FT)
    t = posix_time(frame[time_col], lines, time_col, path)
    if time_col == "Timestamp" and "UTC" in frame and np.isnan(t).any():  # the same instant, written twice
        t = np.where(np.isnan(t), posix_time(frame["UTC"], lines, "UTC", path), t)
    columns = {S.TIME: t, S.LAT: lat, S.LON: lon, S.ALT: alt}
    if "Speed" in frame:
        columns[S.GROUNDSPEED] = numeric(frame["Speed"], lines, "column 'Speed'", path, "kt") * KT
    if "Direction" in frame:
        columns[S.TRACK] = numeric(frame["Direction"], lines, "column 'Direction'", path, "deg")
    columns[S.ONGROUND] = onground
    columns[S.LINE] = lines
    callsign = first_text(frame["Callsign"]) if "Callsign" in frame else None
    trace = Trace(pd.DataFrame(columns), source=path, format="fr24",
                  aircraft={"callsign": callsign} if callsign else {}, alt_datum="pressure",
                  meta={"ground_marker": "Altitude 0 read as on ground (alt NaN)", "adsb": True})
    check_speed_units(trace.data, "Speed", "kt", path)
    check_altitude_range(alt, "Altitude", "ft", path)
    return finish(trace, path, table.findings)


def _position(values: pd.Series, lines: np.ndarray, path: str) -> tuple[np.ndarray, np.ndarray]:
    """``"lat,lon"`` to two float arrays; a malformed position names its line."""
    parts = values.astype("string").str.split(",", n=1, expand=True)
    if parts.shape[1] < 2:
        parts[1] = pd.NA
    lat = pd.to_numeric(parts[0].str.strip(), errors="coerce")
    lon = pd.to_numeric(parts[1].str.strip(), errors="coerce")
    bad = (lat.isna() | lon.isna()) & values.notna()
    if bad.any():
        i = int(np.flatnonzero(bad.to_numpy())[0])
        raise InputError(f"not a position: {values.iloc[i]!r} in column 'Position' (expected \"lat,lon\")",
                         source=path, where=f"line {lines[i]}")
    lat, lon = lat.to_numpy(float, na_value=np.nan), lon.to_numpy(float, na_value=np.nan)
    out = (np.abs(lat) > 90) | (np.abs(lon) > 180)
    if out.any():
        i = int(np.flatnonzero(out)[0])
        raise InputError(f"position out of range: {values.iloc[i]!r} in column 'Position'",
                         source=path, where=f"line {lines[i]}")
    return lat, lon
