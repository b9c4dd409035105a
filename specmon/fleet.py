"""Many flights at once: the datum that one flight could not fix, from its neighbours.

A pressure-altitude offset is set by the QNH, which is the same for every aircraft near
an airport within an hour or two.  Flights whose own track fixes the datum (on-ground or
touchdown samples) lend it to flights at the same or a neighbouring airport and time whose
track ends before touchdown.
"""

from __future__ import annotations

import math

import numpy as np

from .approach import usable
from .result import FlightResult
from .runways import haversine_m
from .trace import Datum

NEIGHBOUR_RADIUS_M = 50_000.0
NEIGHBOUR_WINDOW_S = 3 * 3600.0


def needs_datum(result: FlightResult) -> bool:
    return any(not usable(a.datum) and a.datum.method == "unresolved" for a in result.approaches)


def datum_hint(result: FlightResult, resolved: list[FlightResult]) -> Datum | None:
    """The median offset of the flights near this one in space and time, or None."""
    mine = [a for a in result.approaches if a.datum.method == "unresolved"]
    if not mine:
        return None
    a0 = mine[0]
    t0 = a0.window.t_start
    offsets, uncs, names = [], [], []
    for other in resolved:
        if other is result:
            continue
        for b in other.approaches:
            if b.datum.method != "touchdown" or not usable(b.datum):
                continue
            near = haversine_m(a0.runway.lat, a0.runway.lon, b.runway.lat, b.runway.lon) <= NEIGHBOUR_RADIUS_M
            if near and abs(b.window.t_start - t0) <= NEIGHBOUR_WINDOW_S:
                offsets.append(b.datum.offset_m)
                uncs.append(b.datum.uncertainty_m)
                names.append(other.label)
    if len(offsets) < 2:
        return None
    off = float(np.median(offsets))
    spread = 1.4826 * float(np.median(np.abs(np.asarray(offsets) - off)))
    unc = math.sqrt(spread ** 2 + float(np.median(uncs)) ** 2)
    return Datum("fleet", off, unc, f"median offset of {len(offsets)} flights within 50 km and 3 h whose "
                 f"tracks fix the datum ({', '.join(sorted(set(names))[:5])}{' …' if len(set(names)) > 5 else ''})")
