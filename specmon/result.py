"""What a check produces: per approach the window, the datum and the verdicts; per flight
its approaches (or the error that stopped it).  Report writers read only these."""

from __future__ import annotations

from dataclasses import dataclass, field

from .verdict import UNKNOWN, VIOLATED, Verdict
from .runways import Runway
from .trace import Datum, Finding, Trace


@dataclass
class WindowInfo:
    gate: str  # how the window starts, in words: "established below 1000 ft" / "x < 800 m"
    end: str  # "h ≤ h_f" / "track ends" / "go-around"
    t_start: float
    t_end: float
    x_start: float
    x_end: float
    h_start: float
    h_end: float
    samples: int

    def to_dict(self) -> dict:
        return dict(self.__dict__)


@dataclass
class ApproachResult:
    index: int  # 1-based within the flight
    runway: Runway
    runway_source: str  # "detected (...)" / "--runway" / "--runway-threshold" / "trace file"
    outcome: str  # landed | go-around | truncated | unknown
    window: WindowInfo
    datum: Datum
    verdicts: list[Verdict]  # Φ first, then Φ1..Φ5, then user STL specifications
    trace: Trace  # the window, in the runway frame (plots)
    approach_trace: Trace  # the whole approach segment, in the runway frame (profile plots)
    parameters: dict[str, float]  # the parameter values used (SI)
    notes: list[str] = field(default_factory=list)  # e.g. "Φ1 judged on ground speed"
    quality: list[Finding] = field(default_factory=list)

    @property
    def phi(self) -> Verdict:
        return self.verdicts[0]

    @property
    def violated(self) -> bool:
        return any(v.status == VIOLATED for v in self.verdicts)

    @property
    def unknowns(self) -> list[Verdict]:
        return [v for v in self.verdicts if v.status == UNKNOWN]


@dataclass
class FlightResult:
    source: str
    label: str  # callsign / icao24 / file stem
    format: str = ""
    aircraft: dict = field(default_factory=dict)
    approaches: list[ApproachResult] = field(default_factory=list)
    error: str | None = None  # one line, when the flight could not be judged
    quality: list[Finding] = field(default_factory=list)
    spec_name: str = ""
    tool_version: str = ""

    @property
    def violated(self) -> bool:
        return any(a.violated for a in self.approaches)

    @property
    def judged(self) -> bool:
        return self.error is None and bool(self.approaches)
