"""Build the bundled runway extract from the OurAirports tables (public domain).

    python -m specmon.data.build_runways ../shared/runways/runways.csv \
        ../shared/runways/airports_2022-10-11.csv.gz specmon/data/runways.csv.gz

One row per runway end that has coordinates: the end's own position, the opposite end's
position, elevation, true heading, displaced threshold, length, width, surface, and the
airport's name and elevation. Thresholds (displaced where declared) are derived at load
time by :mod:`specmon.runways`, so the extract keeps the source's numbers unchanged.
"""

from __future__ import annotations

import sys

import pandas as pd


def build(runways_csv: str, airports_csv: str, out: str) -> int:
    rw = pd.read_csv(runways_csv, dtype={"le_ident": str, "he_ident": str, "airport_ident": str})
    ap = pd.read_csv(airports_csv, usecols=["ident", "name", "elevation_ft", "iso_country", "type"])
    ends = []
    for near, far in (("le", "he"), ("he", "le")):
        part = pd.DataFrame({
            "airport": rw["airport_ident"],
            "ident": rw[f"{near}_ident"],
            "lat": rw[f"{near}_latitude_deg"],
            "lon": rw[f"{near}_longitude_deg"],
            "elevation_ft": rw[f"{near}_elevation_ft"],
            "heading_deg": rw[f"{near}_heading_degT"],
            "displaced_ft": rw[f"{near}_displaced_threshold_ft"],
            "far_lat": rw[f"{far}_latitude_deg"],
            "far_lon": rw[f"{far}_longitude_deg"],
            "far_elevation_ft": rw[f"{far}_elevation_ft"],
            "length_ft": rw["length_ft"],
            "width_ft": rw["width_ft"],
            "surface": rw["surface"],
            "closed": rw["closed"],
        })
        ends.append(part)
    table = pd.concat(ends, ignore_index=True)
    table = table.dropna(subset=["lat", "lon", "ident"])
    table = table.merge(ap.rename(columns={"ident": "airport", "name": "airport_name",
                                           "elevation_ft": "airport_elevation_ft"}),
                        on="airport", how="left")
    table = table.drop(columns=["type"])
    table.to_csv(out, index=False, float_format="%.7g", compression="gzip")
    return len(table)


if __name__ == "__main__":
    print(build(*sys.argv[1:4]), "runway ends written")
