"""Aircraft profiles: V_so and its source, by ICAO type designator or alias."""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources

from ..errors import InputError
from ..units import KT


@dataclass(frozen=True)
class AircraftProfile:
    type: str
    name: str
    vso_mps: float
    source: str


@lru_cache(maxsize=1)
def profiles() -> dict[str, AircraftProfile]:
    doc = tomllib.loads(resources.files("specmon.aircraft").joinpath("profiles.toml").read_text())
    out: dict[str, AircraftProfile] = {}
    for key, entry in doc.items():
        prof = AircraftProfile(key, entry["name"], float(entry["vso_kt"]) * KT, entry["source"])
        for alias in [key, *entry.get("aliases", [])]:
            out[alias.upper()] = prof
    return out


def profile(name: str) -> AircraftProfile:
    try:
        return profiles()[name.upper()]
    except KeyError:
        known = ", ".join(sorted({p.type for p in profiles().values()}))
        raise InputError(f"unknown aircraft {name!r}; known: {known} (or give --vso SPEED)", "--aircraft") from None


def lookup(type_designator: str | None) -> AircraftProfile | None:
    return profiles().get(type_designator.upper()) if type_designator else None
