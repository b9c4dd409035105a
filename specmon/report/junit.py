"""JUnit XML for CI pipelines: one testsuite per flight, one testcase per approach ×
specification.  Violated → ``<failure>`` with the first violation and the margin; unknown →
``<skipped>`` with the reason; a file that could not be judged → one ``<error>`` testcase.

ElementTree escapes markup; characters that XML 1.0 cannot hold at all (control codes a
hostile or broken input file may carry in a callsign) are replaced, so the file always
parses.
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from pathlib import Path

from ..verdict import SATISFIED, UNKNOWN, VIOLATED
from ..result import FlightResult
from . import common as C

_XML_INVALID = re.compile("[^\u0009\u000a\u000d\u0020-\ud7ff\ue000-\ufffd\U00010000-\U0010ffff]")


def xml_text(value) -> str:
    return _XML_INVALID.sub("\ufffd", str(value))


def _case(suite: ET.Element, classname: str, name: str) -> ET.Element:
    return ET.SubElement(suite, "testcase", classname=xml_text(classname), name=xml_text(name), time="0")


def _suite(r: FlightResult) -> tuple[ET.Element, dict[str, int]]:
    counts = {"tests": 0, "failures": 0, "errors": 0, "skipped": 0}
    suite = ET.Element("testsuite", name=xml_text(f"{r.label} ({r.source})"))
    base = "specmon." + re.sub(r"[^A-Za-z0-9_]+", "_", r.label or "flight")
    error = r.error if r.error is not None else (None if r.approaches else "no approach found")
    if error is not None:
        case = _case(suite, base, "judge flight")
        el = ET.SubElement(case, "error", message=xml_text(error), type="InputError")
        el.text = xml_text(f"{r.source}: {error}")
        counts["tests"] += 1
        counts["errors"] += 1
    for a in r.approaches:
        cls = f"{base}.approach{a.index}"
        for v in a.verdicts:
            case = _case(suite, cls, f"{C.display_id(v.id)} {v.name} ({a.runway.name})")
            counts["tests"] += 1
            if v.status == VIOLATED:
                counts["failures"] += 1
                fv = C.first_violation_text(v)
                msg = f"{C.display_id(v.id)} violated: robustness {C.verdict_robustness_text(v, a.verdicts)}"
                if fv:
                    msg += f"; first at {fv}"
                el = ET.SubElement(case, "failure", message=xml_text(msg), type="violated")
                lines = [msg, f"formula: {v.formula}", f"runway: {C.runway_text(a)}", f"window: {C.window_text(a)}"]
                if v.first_violation:
                    lines.append(f"first violation margin: {C.num(v.first_violation.get('margin'))} {C.unit_of(v)}")
                for i in v.intervals:
                    lines.append(f"interval {C.time_text(i.t_start)} – {C.time_text(i.t_end)}, x {i.x_start:.0f} → "
                                 f"{i.x_end:.0f} m, worst {i.worst:+.2f} {C.unit_of(v)}")
                el.text = xml_text("\n".join(lines))
            elif v.status == UNKNOWN:
                counts["skipped"] += 1
                ET.SubElement(case, "skipped", message=xml_text(f"unknown: {v.reason or 'undecidable on this data'}"))
            elif v.status == SATISFIED:
                out = ET.SubElement(case, "system-out")
                out.text = xml_text(f"satisfied: robustness {C.verdict_robustness_text(v, a.verdicts)}")
    for k, n in counts.items():
        suite.set(k, str(n))
    return suite, counts


def junit_tree(results: FlightResult | list[FlightResult]) -> ET.ElementTree:
    if isinstance(results, FlightResult):
        results = [results]
    root = ET.Element("testsuites", name="specmon")
    totals = {"tests": 0, "failures": 0, "errors": 0, "skipped": 0}
    for r in results:
        suite, counts = _suite(r)
        root.append(suite)
        for k in totals:
            totals[k] += counts[k]
    for k, n in totals.items():
        root.set(k, str(n))
    return ET.ElementTree(root)


def write_junit(results: FlightResult | list[FlightResult], path: str | Path) -> None:
    tree = junit_tree(results)
    ET.indent(tree)
    tree.write(Path(path), encoding="utf-8", xml_declaration=True)
