"""The campaign record: one JSON line per run, after a header line with the campaign.

``runs.jsonl`` is appended to (and flushed) as each run finishes, so that an interrupted
campaign keeps every finished run; :func:`read_record` reads it back for a resume (a last
line cut short by the interruption is dropped) and checks that it belongs to the same
campaign declaration.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Iterable, Mapping

from specmon.errors import InputError

from .evaluate import RunRecord

RECORD_FORMAT = "specmon-campaign/1"


class RecordWriter:
    """Writes the header and ``keep`` (the runs of a resumed record), then appends each new run.

    The file is rewritten rather than appended to on a resume, so that a last line cut short by
    the interruption does not swallow the next record.
    """

    def __init__(self, path: Path, campaign: Mapping, keep: Iterable[RunRecord] = ()):
        self.path = path
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(path.name + ".tmp")
        self._fh = tmp.open("w", encoding="utf-8")
        self._write({"format": RECORD_FORMAT, "campaign": dict(campaign)})
        for record in keep:
            self.add(record)
        self._fh.close()
        tmp.replace(path)
        self._fh = path.open("a", encoding="utf-8")

    def _write(self, obj: Mapping) -> None:
        self._fh.write(json.dumps(obj, sort_keys=True) + "\n")
        self._fh.flush()

    def add(self, record: RunRecord) -> None:
        self._write({"run": record.to_dict()})

    def close(self) -> None:
        self._fh.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def read_record(path: Path, campaign: Mapping | None = None) -> dict[int, RunRecord]:
    """The finished runs by index; with ``campaign``, an InputError if the record is another's."""
    if not path.exists():
        return {}
    lines = path.read_text(encoding="utf-8").splitlines()
    if not lines:
        return {}
    try:
        head = json.loads(lines[0])
    except json.JSONDecodeError:
        raise InputError("not a campaign record (bad header line)", str(path), "line 1") from None
    if head.get("format") != RECORD_FORMAT:
        raise InputError(f"not a campaign record (format {head.get('format')!r})", str(path), "line 1")
    if campaign is not None and _comparable(head.get("campaign", {})) != _comparable(campaign):
        raise InputError("this record belongs to a different campaign declaration; use another --out "
                         "directory, or --restart to overwrite it", str(path), "line 1")
    runs: dict[int, RunRecord] = {}
    for n, line in enumerate(lines[1:], start=2):
        try:
            obj = json.loads(line)
        except json.JSONDecodeError:
            if n == len(lines):  # cut short by the interruption: that run is redone
                break
            raise InputError("damaged record line", str(path), f"line {n}") from None
        run = RunRecord.from_dict(obj["run"])
        runs[run.index] = run
    return runs


def read_campaign_header(path: Path) -> dict:
    with path.open(encoding="utf-8") as fh:
        return json.loads(fh.readline()).get("campaign", {})


def _comparable(c: Mapping) -> str:
    return json.dumps(c, sort_keys=True, default=str)
