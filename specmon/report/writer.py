"""The one report writer of `specmon check`, `live` and `sim`: the files a run asked for.

A run names its report files once (:class:`ReportFiles`: JSON, HTML, JUnit XML) and hands the
results it judged to :func:`write_reports`; a live session also writes each approach's own
report into a folder as it is judged (:func:`write_approach_reports`).  The formats themselves
are :mod:`specmon.report.json_report`, :mod:`specmon.report.html` and
:mod:`specmon.report.junit`.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

from ..errors import InputError
from ..result import FlightResult
from ..spec import Spec


@dataclass(frozen=True)
class ReportFiles:
    """The report files of one run (None: not asked for)."""

    json: str | None = None
    html: str | None = None
    junit: str | None = None

    def __bool__(self) -> bool:
        return bool(self.json or self.html or self.junit)


def write_reports(results: Sequence[FlightResult], files: ReportFiles, spec: Spec) -> list[str]:
    """Every report file asked for, of all ``results``; the paths written.  A file that cannot
    be written (a full disk, a folder that went away) is an InputError naming it and its option."""
    written = []
    for option, path in (("--json", files.json), ("--html", files.html), ("--junit", files.junit)):
        if not path:
            continue
        try:
            if option == "--json":
                from .json_report import write_json

                write_json(list(results), path, spec)
            elif option == "--html":
                from .html import write_html

                write_html(list(results), path, spec)
            else:
                from .junit import write_junit

                write_junit(list(results), path)
        except OSError as exc:  # the user's to fix, not a bug
            raise InputError(f"cannot write the report: {exc.strerror or exc}", path, option) from None
        written.append(path)
    return written


def write_approach_reports(result: FlightResult, folder: str | Path, index: int, label: str, spec: Spec,
                           html: bool = False) -> list[str]:
    """One judged approach's JSON (and HTML) report in ``folder``, named by its order and label."""
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    stem = f"{index:04d}-{safe_name(label)}"
    return write_reports([result], ReportFiles(json=str(out / f"{stem}.json"),
                                               html=str(out / f"{stem}.html") if html else None), spec)


def safe_name(text: str) -> str:
    """A file-name part from a label (callsign, sysid): letters, digits, '-' and '_'."""
    return re.sub(r"[^A-Za-z0-9_-]", "_", text)[:40] or "aircraft"
