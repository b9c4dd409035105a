"""Options shared by the commands that judge approaches (check, live, sim)."""

from __future__ import annotations

import argparse
import math
import os
import re
from pathlib import Path

from ..aircraft import profile
from ..checker import DEFAULT_GATE_M, CheckOptions
from ..errors import InputError
from ..runways import RunwayDatabase, runway_from_file, runway_from_threshold
from ..spec import load_spec
from ..units import FT, KT, LENGTH, SI, SPEED, TIME, parse_quantity


def add_judging_options(p: argparse.ArgumentParser, runway: bool = True) -> None:
    g = p.add_argument_group("specification")
    g.add_argument("--spec", default="paper", metavar="NAME|FILE",
                   help="specification file: 'paper' (Shoouri et al., Table 5; default), 'fsf' (Flight Safety "
                        "Foundation stabilized-approach criteria, in STL), or the path of your own edited copy")
    g.add_argument("--aircraft", metavar="TYPE", help="aircraft profile for V_so (e.g. C172, BE58, A320; see "
                   "specmon specs --aircraft)")
    g.add_argument("--vso", metavar="SPEED", help="stall speed in landing configuration, e.g. 48kt or 24.7m/s "
                   "(overrides --aircraft); without V_so, Φ1 is unknown")
    g.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="override a specification parameter (SI units), e.g. --set beta=3")
    if runway:
        r = p.add_argument_group("runway (default: detected from the track)")
        r.add_argument("--runway", metavar="AIRPORT/IDENT", help="judge against this runway, e.g. LFPG/26R")
        r.add_argument("--runway-threshold", metavar="LAT,LON,HDG,ELEV[,LEN,WIDTH,TCH]",
                       help="a runway no database has: threshold position (deg), true heading (deg), elevation (m "
                            "MSL), optionally length, width and threshold crossing height (m)")
        r.add_argument("--runway-file", metavar="FILE", help="a small TOML runway file (see flights/f3a_strip.toml)")
    w = p.add_argument_group("window and data")
    w.add_argument("--from-x", type=float, metavar="METRES",
                   help="start the window at x ≤ METRES from the threshold (the paper: --from-x 800); default: "
                        "established on the centreline below --gate-height")
    w.add_argument("--gate-height", metavar="HEIGHT",
                   help="gate height above the threshold for the default window (default: the specification "
                        "file's [window] gate_height, else 1000ft)")
    w.add_argument("--qnh", type=float, metavar="HPA", help="QNH to correct pressure altitudes (default: estimated "
                   "from the on-ground or touchdown samples)")
    w.add_argument("--wind", metavar="DIR/SPEED|METAR",
                   help="surface wind to turn ground speed into airspeed for Φ1: 250/12 (deg true, kt) or a METAR "
                        "string ('LFPG 071430Z 25012KT ...'); default: Φ1 judged on ground speed")
    w.add_argument("--max-gap", metavar="SECONDS",
                   help="a gap in the data longer than this makes the specifications it could hide unknown; a "
                        "sample with an empty or NaN value counts as no sample (default: three median sampling "
                        "periods of the data: 3 s for 1-Hz ADS-B, 0.12 s for a 25-Hz log)")


_METAR_WIND = re.compile(r"\b(\d{3}|VRB)(\d{2,3})(?:G\d{2,3})?(KT|MPS)\b")
_DIRECTION = re.compile(r"\s*[-+]?\d+(?:\.\d+)?\s*")
WIND_FORMS = "DIR/SPEED (deg true the wind blows from; kt unless a unit is given: 250/12, 240/10kt, 90/5m/s) " \
             "or a METAR with its wind group (25012KT)"
MAX_WIND_MPS = 100.0  # beyond any surface wind an approach is flown in (~200 kt)
QNH_RANGE_HPA = (850.0, 1100.0)  # sea-level pressures on record lie within 870 … 1085 hPa
VSO_RANGE_MPS = (1.0, 150.0)  # a foam model's ~5 m/s to beyond any airliner's ~70 m/s
MAX_FROM_X_M = 25_000.0  # as far out as approaches are looked for (specmon.approach)
MAX_GATE_M = 1500.0  # above the threshold: as high as approaches are looked for (specmon.approach)


def parse_wind(text: str) -> tuple[float, float]:
    """The one wind grammar of the command line (check, live and sim): ``DIR/SPEED`` with
    an optional speed unit (kt by default) or a METAR's wind group -> (from, deg true; m/s),
    the direction within 0 … 360°, the speed within 0 … 100 m/s."""
    direction, sep, speed_text = text.partition("/")
    if sep and _DIRECTION.fullmatch(direction):
        d = float(direction)
        try:
            s = parse_quantity(speed_text, default_unit="kt", dimension=SPEED)
        except ValueError as exc:
            raise InputError(f"{exc} (e.g. 250/12 in kt, or 250/6m/s)", "--wind") from None
    else:
        m = _METAR_WIND.search(text)
        if not m:
            raise InputError(f"expected {WIND_FORMS}; got {text!r}", "--wind")
        if m.group(1) == "VRB":
            raise InputError(f"variable wind (VRB) has no direction to correct ground speed with: {text!r}", "--wind")
        d = float(m.group(1))  # METAR directions are true for the wind group
        s = float(m.group(2)) * (KT if m.group(3) == "KT" else 1.0)
    if not 0.0 <= d <= 360.0:
        raise InputError(f"wind direction {d:g}° is not within 0 … 360° ({text!r})", "--wind")
    if not 0.0 <= s <= MAX_WIND_MPS:
        raise InputError(f"wind speed {s / KT:.0f} kt is not within 0 … {MAX_WIND_MPS / KT:.0f} kt ({text!r})",
                         "--wind")
    return d % 360.0, s


def add_report_options(group) -> None:
    """--json, --html, --junit: the report files, the same for check, live and sim."""
    group.add_argument("--json", metavar="FILE", help="write the JSON report (schema specmon-report/1)")
    group.add_argument("--html", metavar="FILE", help="write a self-contained HTML report with plots")
    group.add_argument("--junit", metavar="FILE", help="write JUnit XML (one test case per approach and spec)")


def report_files(args: argparse.Namespace):
    """The report files of ``args`` (:func:`add_report_options`), for specmon.report.writer."""
    from ..report.writer import ReportFiles

    return ReportFiles(json=_path(args.json), html=_path(args.html), junit=_path(args.junit))


def _path(value) -> str | None:
    return None if value is None else str(value)


def parse_sets(items: list[str]) -> dict[str, float]:
    out = {}
    for item in items:
        name, sep, value = item.partition("=")
        try:
            if not sep:
                raise ValueError
            number = float(value)
        except ValueError:
            raise InputError(f"expected NAME=NUMBER, got {item!r}", "--set") from None
        if not math.isfinite(number):
            raise InputError(f"{name.strip()} = {value.strip()} is not a finite number", "--set")
        out[name.strip()] = number
    return out


def quantity(text: str, option: str, default_unit: str, dimension: str, low: float, high: float,
             low_open: bool = True) -> float:
    """An option's value with its unit (``48kt``): of ``dimension``, finite, within (low, high]
    (or [low, high] when not ``low_open``), in SI; an InputError naming the option otherwise."""
    try:
        value = parse_quantity(text, default_unit=default_unit, dimension=dimension)
    except ValueError as exc:
        raise InputError(str(exc) if repr(text) in str(exc) else f"{text!r}: {exc}", option) from None
    return within(value, option, low, high, low_open, text, SI[dimension])


def within(value: float, option: str, low: float, high: float, low_open: bool = True, text: str | None = None,
           unit: str = "") -> float:
    inside = (low < value if low_open else low <= value) and value <= high
    if not inside:  # also NaN
        bounds = f"{'more than' if low_open else 'at least'} {low:g} and at most {high:g} {unit}".strip()
        raise InputError(f"{text if text is not None else value!r} is out of range: {bounds}", option)
    return value


def check_output(path: str | None, option: str) -> None:
    """A report path that can be written: its folder exists, it is not a folder itself
    (checked before any flight is read; what still fails when writing is an InputError too)."""
    if path is None:
        return
    if not path.strip():
        raise InputError("empty path", option)
    target = Path(path)
    if target.is_dir():
        raise InputError(f"{path} is a directory; give a file name", option)
    folder = target.parent if str(target.parent) else Path(".")
    if not folder.is_dir():
        raise InputError(f"no such directory {str(folder)!r} for {path}", option)
    if not os.access(folder, os.W_OK) and not target.exists():
        raise InputError(f"cannot write into {str(folder)!r} (permission denied)", option)


def options_from_args(args: argparse.Namespace) -> CheckOptions:
    """The judging options, each checked by dimension and range before any flight is read."""
    spec = load_spec(args.spec)
    overrides = parse_sets(args.set)
    unknown = sorted(set(overrides) - set(spec.parameters))
    if unknown:
        raise InputError(f"specification {spec.name} has no parameter {', '.join(unknown)}; it has "
                         f"{', '.join(spec.parameters)}", "--set")
    vso = None
    if args.vso:
        vso = quantity(args.vso, "--vso", "kt", SPEED, *VSO_RANGE_MPS)
    if "V_so" in overrides:
        if vso is not None:
            raise InputError("V_so is given twice: --vso and --set V_so=…; give one", "--set")
        within(overrides["V_so"], "--set V_so", *VSO_RANGE_MPS, unit="m/s")
    aircraft = profile(args.aircraft) if args.aircraft else None
    gate = spec.window.get("gate_height", DEFAULT_GATE_M)
    if args.gate_height:
        gate = quantity(args.gate_height, "--gate-height", "ft", LENGTH, 0.0, MAX_GATE_M)
    h_f = spec.values(overrides).get("h_f")
    if h_f is not None and gate <= h_f:
        raise InputError(f"the gate ({gate:.1f} m) is not above h_f ({h_f:g} m), where the window ends: it "
                         "would hold nothing", "--gate-height")
    from_x = args.from_x if args.from_x is not None else spec.window.get("from_x")
    if args.from_x is not None:
        within(args.from_x, "--from-x", 0.0, MAX_FROM_X_M, unit="m (distance to the threshold, before it)")
    qnh = None
    if args.qnh is not None:
        hint = " (in hPa: 29.92 inHg is 1013 hPa)" if 25 <= args.qnh <= 32 else ""
        qnh = within(args.qnh, "--qnh", *QNH_RANGE_HPA, low_open=False, unit=f"hPa{hint}")
    max_gap = None
    if args.max_gap is not None:
        max_gap = quantity(args.max_gap, "--max-gap", "s", TIME, 0.0, 3600.0)
    db = RunwayDatabase.bundled()
    runway, runway_source = None, ""
    if getattr(args, "runway", None) is not None:
        if not args.runway.strip():
            raise InputError("empty runway: give AIRPORT/IDENT, e.g. LFPG/26R", "--runway")
        runway, runway_source = db.get(args.runway.strip()), f"--runway {args.runway.strip()}"
    if getattr(args, "runway_threshold", None) is not None:
        runway, runway_source = runway_from_threshold(args.runway_threshold), "--runway-threshold"
    if getattr(args, "runway_file", None) is not None:
        runway = runway_from_file(args.runway_file)
        runway_source = f"--runway-file {args.runway_file}"
    return CheckOptions(spec=spec, vso_mps=vso, aircraft=aircraft, runway=runway, runway_source=runway_source,
                        qnh_hpa=qnh, wind=parse_wind(args.wind) if args.wind else None, from_x=from_x,
                        gate_height_m=gate, max_gap_s=max_gap, overrides=overrides, db=db)


__all__ = ["add_judging_options", "check_output", "options_from_args", "parse_wind", "FT"]
