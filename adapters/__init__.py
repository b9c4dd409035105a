"""Sources of samples: flight files in, :class:`~specmon.trace.Trace` objects out.

    read_tracks(path, format=None, mapping=None) -> list[Trace]
    detect_format(path) -> str
    FORMATS                        # {name: one-line description}, what --format accepts

One small module per format (pyModeS style: pure functions from file to Trace):
``opensky`` (OpenSky / traffic state vectors, CSV and Parquet), ``fr24`` (Flightradar24 CSV
export), ``readsb`` (readsb / tar1090 trace JSON, plain or gzip), ``generic`` (any CSV with a
column mapping), ``native`` (the ``specmon-trace/1`` CSV of ``Trace.to_csv``).

Adding a format: one line, in this file, below the built-in ones::

    register("tlog", sniff=mavlink.sniff, read=mavlink.read,
             description="MAVLink telemetry log (.tlog)", telltale="MAVLink v1/v2 frames")

- ``sniff(head: Head) -> bool`` (or ``sniff(path, raw: bytes) -> bool``, given ``head.raw``)
  says from the first bytes whether the file is this format.
  ``head.raw`` is the first 64 KiB as stored, ``head.data`` the same after gunzip (gzip is
  recognised by content), ``head.text`` its UTF-8 text or ``None`` when binary,
  ``head.first_line`` the first non-blank line, ``head.suffix`` the lower-case suffix
  (content first; the suffix only breaks ties).  Sniffers are tried in registration order,
  the first True wins; keep them cheap (no full parse).
- ``read(path: str) -> Trace | list[Trace]`` (or ``read(path, mapping)`` with
  ``needs_mapping=True``) returns one Trace per aircraft, in file order, with SI columns
  named in :mod:`specmon.signals`, ``line`` the 1-based source line or record index of each
  sample, ``source`` the path as given and ``format`` the format name.  Bad input raises
  :class:`~specmon.errors.InputError` naming the file and the line or column.
- ``description`` is the one line ``--format`` help shows; ``telltale`` what detection looks
  for, quoted when detection fails.

The registry is built once when this package is imported (it holds functions, not
per-run state).
"""

from __future__ import annotations

import gzip
import inspect
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from specmon.errors import InputError
from specmon.trace import Trace

from . import dataflash, fr24, generic, mavlink_log, native, opensky, readsb, sbs, ulog
from ._common import GZIP_MAGIC

HEAD_BYTES = 65536


@dataclass(frozen=True)
class Head:
    """The first bytes of a file, for sniffing."""

    path: str
    raw: bytes
    data: bytes
    text: str | None
    suffix: str

    @property
    def first_line(self) -> str:
        text, start = self.text or "", 0
        while start < len(text):  # not splitlines(): sniffers call this on 64 KiB heads
            ends = [e for e in (text.find("\n", start), text.find("\r", start)) if e >= 0]
            end = min(ends) if ends else len(text)  # CR alone ends a line too (classic Mac OS)
            line = text[start:end].strip()
            if line:
                return line
            start = end + 1
        return ""


@dataclass(frozen=True)
class Format:
    name: str
    sniff: Callable[[Head], bool]
    read: Callable[..., Trace | list[Trace]]
    description: str
    telltale: str = ""
    needs_mapping: bool = False


_REGISTRY: dict[str, Format] = {}
FORMATS: dict[str, str] = {}


def register(name: str, sniff: Callable[[Head], bool], read: Callable[..., Trace | list[Trace]],
             description: str, telltale: str = "", needs_mapping: bool = False) -> None:
    """Add a format (see the module docstring); a later registration of a name replaces it."""
    if _positional_arity(sniff) >= 2:  # the (path, raw bytes) form
        sniff = _bytes_sniffer(sniff)
    _REGISTRY[name] = Format(name, sniff, read, description, telltale, needs_mapping)
    FORMATS[name] = description


def _positional_arity(fn: Callable) -> int:
    try:
        params = inspect.signature(fn).parameters.values()
    except (TypeError, ValueError):
        return 1
    return sum(p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD) and p.default is p.empty for p in params)


def _bytes_sniffer(fn: Callable[[str, bytes], bool]) -> Callable[[Head], bool]:
    def sniff(head: Head) -> bool:
        return fn(head.path, head.raw)
    return sniff


# Order matters: the most specific telltales first.
register("native", native.sniff, native.read, native.DESCRIPTION, native.TELLTALE)
register("readsb", readsb.sniff, readsb.read, readsb.DESCRIPTION, readsb.TELLTALE)
register("fr24", fr24.sniff, fr24.read, fr24.DESCRIPTION, fr24.TELLTALE)
register("opensky", opensky.sniff, opensky.read, opensky.DESCRIPTION, opensky.TELLTALE)
register("generic", generic.sniff, generic.read, generic.DESCRIPTION, generic.TELLTALE,
         needs_mapping=True)
register("tlog", mavlink_log.sniff, mavlink_log.read, "MAVLink telemetry log (.tlog, QGroundControl/MAVProxy)", "8-byte µs timestamps before MAVLink v1/v2 frames (0xFE/0xFD)")
register("bin", dataflash.sniff_bin, dataflash.read_bin, "ArduPilot DataFlash binary log (.bin)", "0xA3 0x95 header and an FMT record")
register("log", dataflash.sniff_log, dataflash.read_log, "ArduPilot DataFlash text log (.log)", "a first line 'FMT, 128, 89, FMT, ...'")
register("ulg", ulog.sniff, ulog.read, "PX4 ULog (.ulg)", "'ULog' magic header")
register("sbs", sbs.sniff, sbs.read, sbs.DESCRIPTION, sbs.TELLTALE)


# --- detection ---------------------------------------------------------------------------------
def _check_file(path: str) -> Path:
    p = Path(path)
    if p.is_dir():
        raise InputError("is a directory, not a flight file (give the files in it, or let "
                         "`specmon check DIR/` read them all)", source=path)
    if not p.exists():
        raise InputError("no such file", source=path)
    try:
        size = p.stat().st_size
    except OSError as exc:
        raise InputError(f"cannot read the file: {exc.strerror or exc}", source=path) from None
    if size == 0:
        raise InputError("empty file (0 bytes)", source=path)
    return p


def read_head(path: str) -> Head:
    p = _check_file(path)
    try:
        with p.open("rb") as fh:
            raw = fh.read(HEAD_BYTES)
    except OSError as exc:
        raise InputError(f"cannot read the file: {exc.strerror or exc}", source=path) from None
    data = raw
    if raw.startswith(GZIP_MAGIC):
        try:
            data = zlib.decompressobj(wbits=31).decompress(raw, HEAD_BYTES)
        except zlib.error:
            data = b""
    # NUL bytes mean binary; text in another encoding is still text for sniffing (the reader
    # then says which line is not UTF-8)
    text = None if b"\x00" in data else data.decode("utf-8-sig", errors="replace")
    if text and text.count("\ufffd") > max(8, len(text) // 100):  # mostly undecodable: binary
        text = None
    suffixes = [s.lower() for s in p.suffixes]
    suffix = suffixes[-2] if suffixes[-1:] == [".gz"] and len(suffixes) > 1 else (suffixes or [""])[-1]
    return Head(str(path), raw, data, text, suffix)


def expected_formats() -> str:
    return "; ".join(f"{f.name} ({f.telltale or f.description})" for f in _REGISTRY.values())


def detect_format(path: str | Path) -> str:
    """The name of the format of ``path``, from its content; InputError saying what was
    expected when no format recognises it."""
    path = str(path)
    head = read_head(path)
    for fmt in _REGISTRY.values():
        if not fmt.needs_mapping and fmt.sniff(head):
            return fmt.name
    if head.text is None:
        what = "binary file"
    elif not head.text.strip():
        what = "file holds only blank space"
    else:
        what = f"first line {head.first_line[:80]!r}"
    raise InputError(f"not a recognised flight file ({what}); expected one of: "
                     f"{expected_formats()}; or give --format/--columns", source=path)


# --- reading -----------------------------------------------------------------------------------
def read_tracks(path: str | Path, format: str | None = None, mapping: dict | None = None) -> list[Trace]:
    """One Trace per aircraft in the file, in file order.

    ``format`` overrides detection; ``mapping`` (from :func:`specmon.adapters.generic.parse_mapping`)
    selects the generic CSV reader when no format is given.
    """
    path = str(path)
    _check_file(path)
    if format is None:
        format = "generic" if mapping else detect_format(path)
    if format not in _REGISTRY:
        raise InputError(f"unknown format {format!r}; known: {', '.join(_REGISTRY)}", source=path)
    fmt = _REGISTRY[format]
    if fmt.needs_mapping and not mapping:
        raise InputError(f"the {format} format needs a column mapping (--columns "
                         "time=COL,lat=COL,lon=COL,alt=COL:ft,...)", source=path)
    if mapping and not fmt.needs_mapping:
        raise InputError(f"a column mapping applies to the generic CSV format, not to {format}",
                         source=path)
    try:
        result = fmt.read(path, mapping) if fmt.needs_mapping else fmt.read(path)
    except InputError:
        raise
    except (ValueError, KeyError, IndexError, TypeError, EOFError, OSError,
            UnicodeDecodeError, gzip.BadGzipFile, zlib.error) as exc:
        # A reader's own checks raise InputError; anything else the file provoked in a library
        # (pandas, pyarrow, json) still becomes one line, never a traceback.
        raise InputError(f"cannot read as {format}: {type(exc).__name__}: {exc}", source=path) from exc
    traces = [result] if isinstance(result, Trace) else list(result)
    if not traces:
        raise InputError(f"no aircraft track in the file (read as {format})", source=path)
    return traces

