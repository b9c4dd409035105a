"""Fleet datasets synthesised from the repository's real OpenSky landings (for bench_fleet.py and the tests).

Each synthetic flight is one of the 20 real landings at Paris on 2021-10-07, copied with its
time moved to another day and hour and its track moved sideways by a few metres (so that it
stays on its runway's centreline), under its own icao24 and a callsign that keeps the real
airline's ICAO prefix.  The copies are written as OpenSky/``traffic`` state vectors, sorted
by time, many aircraft per file, partitioned by day (``day=YYYY-MM-DD/part-N.parquet``), or
as one CSV.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parent.parent
OPENSKY = ROOT.parent / "shared" / "flights" / "opensky"
DAY0 = pd.Timestamp("2022-01-01", tz="UTC")


def real_flights() -> list[pd.DataFrame]:
    tables = []
    for p in sorted(OPENSKY.glob("*.csv")):
        df = pd.read_csv(p, dtype={"icao24": str, "callsign": str})
        df["timestamp"] = pd.to_datetime(df["timestamp"], utc=True)
        tables.append(df)
    return tables


def synthetic_day(tables: list[pd.DataFrame], day: int, flights: int, first: int, rng) -> pd.DataFrame:
    """``flights`` copies (numbered from ``first``) landing on day ``day`` after DAY0, sorted by time."""
    parts = []
    for k in range(first, first + flights):
        src = tables[k % len(tables)]
        t0 = src["timestamp"].iloc[0]
        # the real day's hour ± 8 h, on day ``day``: rates by hour of day get something to show
        start = DAY0 + pd.Timedelta(days=day) + pd.Timedelta(hours=t0.hour) + pd.Timedelta(
            seconds=int(rng.integers(-8 * 3600, 8 * 3600)))
        df = src.copy()
        df["timestamp"] = start + (src["timestamp"] - t0)
        east, north = rng.uniform(-15, 15, 2)  # metres: each track stays on its runway's centreline
        lat = float(df["latitude"].mean())
        df["latitude"] = df["latitude"] + north / 111_320.0
        df["longitude"] = df["longitude"] + east / (111_320.0 * math.cos(math.radians(lat)))
        df["icao24"] = f"{k + 0x100000:06x}"
        real = str(src["callsign"].iloc[0]).strip()
        # an airline's callsign keeps its ICAO prefix (the operator); a registration stays as it is
        df["callsign"] = f"{real[:3]}{k % 10000:04d}" if real[:3].isalpha() and real[3:4].isdigit() else real
        parts.append(df)
    out = pd.concat(parts, ignore_index=True)
    return out.sort_values("timestamp", kind="stable").reset_index(drop=True)


def write_parquet_dataset(out: Path, flights: int, per_day: int = 1000, row_group: int = 131_072,
                          seed: int = 7) -> tuple[int, int]:
    """``flights`` synthetic flights, ``per_day`` a day, one file per day; (files, rows)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    rng = np.random.default_rng(seed)
    tables = real_flights()
    rows = files = 0
    for day, first in enumerate(range(0, flights, per_day)):
        df = synthetic_day(tables, day, min(per_day, flights - first), first, rng)
        folder = out / f"day={(DAY0 + pd.Timedelta(days=day)).strftime('%Y-%m-%d')}"
        folder.mkdir(parents=True, exist_ok=True)
        pq.write_table(pa.Table.from_pandas(df, preserve_index=False), folder / "part-0.parquet",
                       row_group_size=row_group)
        rows += len(df)
        files += 1
    return files, rows


def write_csv(out: Path, flights: int, per_day: int = 1000, seed: int = 7) -> int:
    """The same flights as one time-ordered CSV (the traffic columns and units); rows written."""
    rng = np.random.default_rng(seed)
    tables = real_flights()
    rows = 0
    with open(out, "w", newline="") as fh:
        for day, first in enumerate(range(0, flights, per_day)):
            df = synthetic_day(tables, day, min(per_day, flights - first), first, rng)
            df["timestamp"] = df["timestamp"].dt.strftime("%Y-%m-%dT%H:%M:%SZ")
            df.to_csv(fh, index=False, header=(day == 0))
            rows += len(df)
    return rows
