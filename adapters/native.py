"""The native ``specmon-trace/1`` CSV written by :meth:`specmon.trace.Trace.to_csv`.

First line ``# specmon-trace/1 {json metadata}``, then the trace's table with floats written
to 17 significant digits, so that reading restores every value bit for bit (pandas 3's
default float parser is round-trip exact; the tests hold it to that), the column dtypes
as written, and the metadata as the objects they were: ``runway`` a
:class:`~specmon.runways.Runway`, ``datum`` a :class:`~specmon.trace.Datum`, ``quality``
:class:`~specmon.trace.Finding` objects.

``source`` is the native file (the path as given) and ``format`` is ``native``; where the
trace came from is kept in ``meta["origin"]`` (``{"source", "format"}``).  The ``line``
column keeps the line numbers of that original source.
"""

from __future__ import annotations

import io
import json
from dataclasses import fields

import numpy as np
import pandas as pd

from specmon import signals as S
from specmon.errors import InputError
from specmon.runways import Runway
from specmon.trace import TRACE_FORMAT, Datum, Finding, Trace

from ._common import boolean, decode_text, read_bytes

DESCRIPTION = "specmon's own trace CSV (first line '# specmon-trace/1 {json}'), as written by Trace.to_csv"
PREFIX = "# specmon-trace/"
TELLTALE = f"first line '# {TRACE_FORMAT} {{json}}'"
BOOLEAN_COLUMNS = (S.ONGROUND,)
# pandas 3 parses floats round-trip exact by default (and deprecates the option); pandas 2 needs it
_EXACT_FLOATS = {"float_precision": "round_trip"} if int(pd.__version__.split(".")[0]) < 3 else {}


def sniff(head) -> bool:
    return head.text is not None and head.text.lstrip("\ufeff").startswith(PREFIX)


def read(path: str) -> Trace:
    found: list[Finding] = []
    text = decode_text(read_bytes(path, found), path)
    first, _, body = text.partition("\n")
    meta = _metadata(first, path)
    if not body.strip():
        raise InputError("no samples: the trace file has no table", source=path, where="line 2")
    try:
        data = pd.read_csv(io.StringIO(body), **_EXACT_FLOATS)
    except pd.errors.ParserError as exc:
        raise InputError(f"not a well-formed trace table: {' '.join(str(exc).split())}", source=path) from None
    if S.TIME not in data:
        raise InputError(f"missing column {S.TIME!r} (found: {', '.join(data.columns[:20])})", source=path,
                         where="line 2")
    lines = np.arange(len(data), dtype=np.int64) + 3
    for name in BOOLEAN_COLUMNS:
        if name in data and not pd.api.types.is_bool_dtype(data[name].dtype):
            data[name] = boolean(data[name], lines, name, path)
    data = _restore_dtypes(data, meta.get("dtypes") or {}, path)
    origin = {"source": meta.get("source", ""), "format": meta.get("source_format", "")}
    extra = dict(meta.get("meta") or {})
    extra.setdefault("origin", origin)
    return Trace(
        data, source=path, format="native", aircraft=dict(meta.get("aircraft") or {}),
        alt_datum=meta.get("alt_datum", "pressure"),
        runway=_from_dict(Runway, meta.get("runway"), path, "runway"),
        datum=_from_dict(Datum, meta.get("datum"), path, "datum"),
        velocity_basis=meta.get("velocity_basis", "ground"),
        airspeed_basis=meta.get("airspeed_basis", "ground speed"),
        quality=found + [_from_dict(Finding, f, path, "quality") for f in meta.get("quality") or []],
        meta=extra,
    )


def _restore_dtypes(data: pd.DataFrame, dtypes: dict, path: str) -> pd.DataFrame:
    """The column types as written (a float column of whole numbers reads back as int64
    otherwise); without the record (older files) the signals are floats."""
    for name in data.columns:
        wanted = dtypes.get(name) or ("float64" if name not in (S.LINE, S.ONGROUND) and
                                      pd.api.types.is_integer_dtype(data[name].dtype) else None)
        if not wanted or str(data[name].dtype) == wanted:
            continue
        try:
            data[name] = data[name].astype(wanted)
        except (TypeError, ValueError) as exc:
            raise InputError(f"column {name!r} does not hold {wanted} values: {exc}", source=path,
                             where=f"column {name!r}") from None
    return data


def _metadata(first: str, path: str) -> dict:
    first = first.lstrip("\ufeff").rstrip("\r")
    if not first.startswith(PREFIX):
        raise InputError(f"not a specmon trace: the first line should start with '# {TRACE_FORMAT}'",
                         source=path, where="line 1")
    version, _, payload = first[2:].partition(" ")
    if version != TRACE_FORMAT:
        raise InputError(f"unsupported trace version {version!r} (this specmon reads {TRACE_FORMAT})",
                         source=path, where="line 1")
    try:
        meta = json.loads(payload)
    except json.JSONDecodeError as exc:
        raise InputError(f"the metadata is not valid JSON ({exc.msg}, column {exc.colno + len(version) + 3})",
                         source=path, where="line 1") from None
    if not isinstance(meta, dict):
        raise InputError("the metadata is not a JSON object", source=path, where="line 1")
    return meta


def _from_dict(cls, value, path: str, key: str):
    """A dataclass from its ``to_dict()``: derived keys (``name``, ``resolved``) are dropped."""
    if value is None:
        return None
    if not isinstance(value, dict):
        raise InputError(f"metadata {key!r} is not an object", source=path, where="line 1")
    names = {f.name for f in fields(cls)}
    try:
        return cls(**{k: v for k, v in value.items() if k in names})
    except TypeError as exc:
        raise InputError(f"metadata {key!r} is incomplete: {exc}", source=path, where="line 1") from None
