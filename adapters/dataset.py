"""State-vector datasets: many aircraft per file, many files, read as one stream.

    dataset_files(paths) -> list[str]          # directories (partitioned), globs and files
    is_dataset(paths) -> bool                  # a glob, or a directory holding Parquet
    Dataset.open(files) -> Dataset             # the files' schema checked, pieces ordered by time
    Dataset.batches() -> Iterator[Batch]       # SI columns, piece by piece, with a watermark

OpenSky's history and ``traffic`` write months of state vectors as Parquet, partitioned by
time (``day=2021-10-07/part-0.parquet``), each file holding many aircraft and hours; the
OpenSky state-vector dumps are hourly CSV of the same shape.  Such a dataset is read here
as one stream, in bounded memory, without loading a file whole:

- Parquet: one *piece* per row group, read in batches of at most ``BATCH_ROWS`` rows
  (pyarrow); the pieces are taken in the order of their first time, from the row groups'
  statistics (read from the footer, or from the time column alone where a writer left them
  out), so that the *watermark* — no later batch holds a sample earlier than it — is exact.
- CSV (plain or gzip): one piece per file, streamed in blocks of ``CSV_BLOCK_BYTES`` by
  pyarrow's CSV reader; files in the order of their first time.  Rows are assumed in time
  order within a file (as OpenSky and ``traffic`` write them); the watermark after a block
  is its earliest time, and a row that comes too late for its flight is an error
  (:class:`specmon.fleet.FlightCutter` checks), never a silently split flight.

Cutting the stream into flights (by aircraft, gaps and time on the ground) is the core's
:class:`specmon.fleet.FlightCutter`; this module only reads.
"""

from __future__ import annotations

import glob
import gzip
import math
import re
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from specmon import signals as S
from specmon.errors import InputError
from specmon.fleet import Batch, FlightCutter

from ._common import GZIP_MAGIC, Column, check_units, content_end, padding_finding, si_columns
from .opensky import CONVENTIONS, PARQUET_MAGIC, TEXT, convention

DATASET_SUFFIXES = (".parquet", ".pq", ".csv", ".csv.gz")
BATCH_ROWS = 65_536  # rows per batch: a few MB of columns whatever the file's size
# bytes per CSV block, pyarrow's default: its streaming reader's memory peaks at about 37 blocks
# (measured: 148 MB with 4 MB blocks, 37 MB with 1 MB ones, on the 2 million line bench file)
CSV_BLOCK_BYTES = 1 << 20
_GLOB = re.compile(r"[*?\[]")


@dataclass(frozen=True)
class Piece:
    """A part of a file read at once: a Parquet row group, or a whole CSV file (streamed)."""

    file: int  # index into Dataset.files
    row_group: int | None
    t_min: float
    rows: int
    end: int | None = None  # a plain CSV's data end: the padding after it is not read (None: gzip)


@dataclass
class Dataset:
    files: list[str]
    kind: str  # parquet | csv
    convention: str  # traffic | history (see specmon.adapters.opensky)
    columns: list[str]
    pieces: list[Piece] = field(default_factory=list)
    findings: list[str] = field(default_factory=list)  # damaged files, read as far as they are valid

    @property
    def rows(self) -> int:
        return sum(p.rows for p in self.pieces)

    @classmethod
    def open(cls, files: list[str]) -> "Dataset":
        if not files:
            raise InputError("no Parquet or CSV files in the dataset")
        kinds = {f: _kind(f) for f in files}
        kind = kinds[files[0]]
        other = [f for f in files if kinds[f] != kind]
        if other:
            raise InputError(f"a dataset is all Parquet or all CSV; this one mixes {kind} with "
                             f"{kinds[other[0]]}", other[0])
        schemas = {f: _parquet_names(f) if kind == "parquet" else _csv_names(f) for f in files}
        conv = convention(schemas[files[0]])
        for f in files:
            if convention(schemas[f]) is None or convention(schemas[f]) != conv:
                found = ", ".join(schemas[f][:12])
                raise InputError("not OpenSky/traffic state vectors (columns timestamp, latitude, longitude, "
                                 f"altitude; or time, lat, lon, baroaltitude); found: {found}", f,
                                 "schema" if kind == "parquet" else "line 1")
        ds = cls(list(files), kind, conv, list(schemas[files[0]]))
        ds.pieces = sorted(_parquet_pieces(ds) if kind == "parquet" else _csv_pieces(ds),
                           key=lambda p: (p.t_min, p.file, p.row_group or 0))
        return ds

    # --- the stream ----------------------------------------------------------------------
    @property
    def time_column(self) -> str:
        return CONVENTIONS[self.convention][0]

    @property
    def signals(self) -> dict[str, Column]:
        return CONVENTIONS[self.convention][1]

    def _wanted(self, names: list[str]) -> list[str]:
        want = {self.time_column, *(c.name for c in self.signals.values()), *TEXT.values(), "typecode"}
        return [n for n in names if n in want]

    def batches(self) -> Iterator[Batch]:
        """The samples in SI units, piece by piece (see the module docstring for the order)."""
        following = [p.t_min for p in self.pieces[1:]] + [math.inf]
        for piece, next_start in zip(self.pieces, following):
            reader = self._parquet_batches if self.kind == "parquet" else self._csv_batches
            for frame, lines, last in reader(piece):
                if len(frame):
                    yield self._batch(frame, lines, piece, next_start, last)

    def _batch(self, frame: pd.DataFrame, lines: np.ndarray, piece: Piece, next_start: float, last: bool) -> Batch:
        path = self.files[piece.file]
        cols = si_columns(frame, lines, path, self.time_column, self.signals)
        text = {}
        for key in ("icao24", "callsign"):
            name = TEXT[key]
            text[key] = frame[name].to_numpy(dtype=object) if name in frame else np.full(len(frame), None, object)
        if "typecode" in frame:
            text["type"] = frame["typecode"].to_numpy(dtype=object)
        # no later batch holds a sample before the watermark: after a piece's last batch, the
        # next piece's first time; within a Parquet row group, its own first time (from the
        # statistics); within a CSV file, this block's first time (rows in time order)
        if last:
            watermark = next_start
        elif self.kind == "parquet":
            watermark = piece.t_min
        else:
            t = cols[S.TIME]
            watermark = min(next_start, float(np.nanmin(t)) if np.isfinite(t).any() else -math.inf)
        return Batch(cols, text, piece.file, watermark)

    def _parquet_batches(self, piece: Piece):
        import pyarrow.parquet as pq

        path = self.files[piece.file]
        try:
            pf = pq.ParquetFile(path)
            offset = sum(pf.metadata.row_group(i).num_rows for i in range(piece.row_group))
            columns = self._wanted(pf.schema_arrow.names)
            batches = list(pf.iter_batches(batch_size=BATCH_ROWS, row_groups=[piece.row_group], columns=columns))
        except (OSError, ValueError) as exc:  # pyarrow's ArrowInvalid is a ValueError
            raise InputError(f"unreadable Parquet file (truncated or damaged?): {exc}", path) from None
        # batches of one row group at a time: a row group's columns are read whole anyway
        for i, b in enumerate(batches):
            frame = b.to_pandas()
            lines = np.arange(offset + 1, offset + len(frame) + 1, dtype=np.int64)
            offset += len(frame)
            yield frame, lines, i == len(batches) - 1

    def _csv_batches(self, piece: Piece):
        path = self.files[piece.file]
        numbering = CsvLines(path, piece.end)
        row = 0  # data rows read so far
        line = 2  # the first data row's line, for an error before any row is read
        reader = _open_csv(path, self.columns, self._wanted(self.columns), piece.end, ds=self)
        pending = None
        while True:
            try:
                b = reader.read_next_batch()
            except StopIteration:
                break
            except (OSError, ValueError) as exc:
                _raise_damage(path, exc, piece.end, self)
                raise InputError(f"not a well-formed CSV table: {exc}", path, f"after line {line - 1}") from None
            frame = b.to_pandas()
            if pending is not None:
                yield pending + (False,)
            lines = numbering.of_rows(row, len(frame))
            pending = (frame, lines)
            row += len(frame)
            line = int(lines[-1]) + 1 if len(lines) else line
        if pending is not None:
            yield pending + (True,)


# --- which files -------------------------------------------------------------------------------
def is_dataset(paths: list[str]) -> bool:
    """A glob, or a directory that holds Parquet files: read as one stream of state vectors."""
    for p in paths:
        if _GLOB.search(p) and not Path(p).exists():
            return True
        if Path(p).is_dir() and any(_is_data_file(f) and f.suffix.lower() in (".parquet", ".pq")
                                    for f in Path(p).rglob("*")):
            return True
    return False


def dataset_files(paths: list[str]) -> list[str]:
    """Every Parquet or CSV file under the directories and matching the globs, sorted."""
    out: list[str] = []
    for p in paths:
        if _GLOB.search(p) and not Path(p).exists():
            found = sorted(f for f in glob.glob(p, recursive=True) if _is_data_file(Path(f)))
            if not found:
                raise InputError("no file matches the pattern", p)
            out.extend(found)
        elif Path(p).is_dir():
            found = sorted(str(f) for f in Path(p).rglob("*") if _is_data_file(f))
            if not found:
                raise InputError("directory holds no Parquet or CSV files", p)
            out.extend(found)
        elif Path(p).exists():
            out.append(p)
        else:
            raise InputError("no such file or directory", p)
    return out


def _is_data_file(f: Path) -> bool:
    # _SUCCESS, _common_metadata, .crc: what Spark, Dask and Hadoop leave beside the data
    name = f.name.lower()
    return (f.is_file() and not name.startswith((".", "_")) and name.endswith(DATASET_SUFFIXES)
            and not any(part.startswith((".", "_")) for part in f.parent.parts[-1:]))


def _kind(path: str) -> str:
    try:
        with open(path, "rb") as fh:
            head = fh.read(4)
    except OSError as exc:
        raise InputError(f"cannot read the file: {exc.strerror or exc}", path) from None
    if not head:
        raise InputError("empty file (0 bytes)", path)
    return "parquet" if head == PARQUET_MAGIC else "csv"


# --- Parquet -----------------------------------------------------------------------------------
def _parquet_names(path: str) -> list[str]:
    import pyarrow.parquet as pq

    try:
        return pq.read_schema(path).names
    except (OSError, ValueError) as exc:
        raise InputError(f"unreadable Parquet file (truncated or damaged?): {exc}", path) from None


def _parquet_pieces(ds: Dataset) -> list[Piece]:
    import pyarrow.parquet as pq

    pieces = []
    for i, path in enumerate(ds.files):
        try:
            pf = pq.ParquetFile(path)
            meta = pf.metadata
            col = pf.schema_arrow.get_field_index(ds.time_column)
            for rg in range(meta.num_row_groups):
                rows = meta.row_group(rg).num_rows
                if rows == 0:
                    continue
                stats = meta.row_group(rg).column(col).statistics
                t_min = _stat_seconds(stats.min) if stats is not None and stats.has_min_max else None
                if t_min is None:  # no statistics: the time column of this row group alone
                    t = pf.read_row_group(rg, columns=[ds.time_column]).column(0).to_pandas()
                    t_min = float(np.nanmin(si_columns(pd.DataFrame({ds.time_column: t}), np.arange(1, len(t) + 1),
                                                       path, ds.time_column, {})[S.TIME]))
                pieces.append(Piece(i, rg, t_min, rows))
        except (OSError, ValueError) as exc:
            raise InputError(f"unreadable Parquet file (truncated or damaged?): {exc}", path) from None
    return pieces


def _stat_seconds(value) -> float | None:
    """A row group's minimum time as POSIX seconds (datetime, number or ISO text)."""
    if value is None:
        return None
    if isinstance(value, (int, float, np.integer, np.floating)):
        v = float(value)
        return v / 1e6 if v > 1e14 else v / 1e3 if v > 1e11 else v
    try:
        ts = pd.Timestamp(value)
    except (ValueError, TypeError):
        return None
    ts = ts.tz_localize("UTC") if ts.tzinfo is None else ts
    return ts.value / 1e9


# --- CSV ---------------------------------------------------------------------------------------
def _csv_names(path: str) -> list[str]:
    opener = gzip.open if _is_gzip(path) else open
    try:
        with opener(path, "rt", encoding="utf-8-sig", errors="replace", newline="") as fh:
            header = fh.readline(65536)
    except (OSError, EOFError) as exc:
        raise InputError(f"cannot read the file: {exc}", path) from None
    sep = max((",", ";", "\t"), key=header.count)
    return [f.strip().strip('"') for f in header.rstrip("\r\n").split(sep)]


def _is_gzip(path: str) -> bool:
    with open(path, "rb") as fh:
        return fh.read(2) == GZIP_MAGIC


def _open_csv(path: str, names: list[str], wanted: list[str], end: int | None, typed: bool = True,
              ds: Dataset | None = None):
    """pyarrow's streaming reader on the file's first ``end`` bytes (:func:`_data_end`; None
    for gzip, read whole).  It reads the first block at once: a bad value there is located
    with ``ds``'s columns, as in any later block."""
    import pyarrow as pa
    import pyarrow.csv as pcsv

    with open(path, "rb") as fh:
        first = fh.readline(65536)
    header = first.decode("utf-8-sig", errors="replace")
    sep = max((",", ";", "\t"), key=header.count)
    text = {n for n in (*TEXT.values(), "typecode", "squawk")}
    conv = dict(CONVENTIONS)
    time_column = next(tc for tc, _ in conv.values() if tc in names)
    types = {}
    for n in names:
        if n in text:
            types[n] = pa.string()
        elif not typed:
            types[n] = pa.string()
        elif n == time_column and n == "timestamp":
            types[n] = pa.timestamp("ns", tz="UTC")
        elif n == "onground":
            types[n] = pa.bool_()
        else:
            types[n] = pa.float64()
    stream = pa.input_stream(path, compression="gzip") if end is None else pa.OSFile(path).get_stream(0, end)
    try:
        return pcsv.open_csv(
            stream, read_options=pcsv.ReadOptions(block_size=CSV_BLOCK_BYTES, column_names=names, skip_rows=1),
            parse_options=pcsv.ParseOptions(delimiter=sep),
            convert_options=pcsv.ConvertOptions(column_types=types, include_columns=wanted,
                                                true_values=["True", "true", "TRUE", "1", "t"],
                                                false_values=["False", "false", "FALSE", "0", "f"],
                                                strings_can_be_null=True))
    except (OSError, ValueError) as exc:
        _raise_damage(path, exc, end, ds)
        raise InputError(f"not a well-formed CSV table: {exc}", path) from None


def _data_end(path: str, findings: list[str]) -> int | None:
    """Where a plain CSV's data end: the padding that may follow them (a file preallocated,
    or cut by a crash) is found by a scan backwards, as the per-file reader finds it, never
    parsed, and named in ``findings``.  None for gzip."""
    if _is_gzip(path):
        return None
    with open(path, "rb") as fh:
        end, size, pad = content_end(fh)
    if end == 0 and size > 0:
        raise InputError(f"holds only padding ({size} bytes of 0x{pad:02x}), no data", path)
    if end < size:
        findings.append(f"{path}: {padding_finding(end, size, pad).message}")
    return end


def _csv_pieces(ds: Dataset) -> list[Piece]:
    pieces = []
    for i, path in enumerate(ds.files):
        end = _data_end(path, ds.findings)
        reader = _open_csv(path, _csv_names(path), [ds.time_column], end, ds=ds)
        try:
            b = reader.read_next_batch()
        except StopIteration:
            raise InputError("no samples: the file has a header but no data rows", path, "line 2") from None
        except (OSError, ValueError) as exc:
            _raise_damage(path, exc, end, ds)
            raise InputError(f"not a well-formed CSV table: {exc}", path) from None
        t = si_columns(b.to_pandas(), np.arange(2, b.num_rows + 2), path, ds.time_column, {})[S.TIME]
        pieces.append(Piece(i, None, float(np.nanmin(t)) if np.isfinite(t).any() else -math.inf, -1, end))
    return pieces


def _raise_damage(path: str, exc: Exception, end: int | None, ds: Dataset | None) -> None:
    """Why pyarrow stopped, where it can be told: binary data (a NUL byte before ``end``, where
    the padding that may end the file begins: what follows such a byte is not dropped in
    silence), or a value that is not a number or a time (from the slower converters that know
    the line).  Each an InputError naming the line."""
    nul = _first_nul(path, end)
    if nul is not None:
        raise InputError(f"binary data (a NUL byte) at byte {nul[0]}", path, f"line {nul[1]}")
    if "conversion error" in str(exc) and ds is not None:
        _locate_bad_value(path, end, ds)


def _first_nul(path: str, end: int | None, chunk: int = 16 << 20) -> tuple[int, int] | None:
    """(byte offset, line) of the first NUL byte before ``end``, if any (None for gzip: the
    NUL would be in the decompressed text, which pyarrow reports itself)."""
    if end is None:
        return None
    with open(path, "rb") as fh:
        pos, lines = 0, 1
        while pos < end:
            data = fh.read(min(chunk, end - pos))
            if not data:
                return None
            k = data.find(b"\x00")
            if k >= 0:
                return pos + k, lines + data.count(b"\n", 0, k)
            pos += len(data)
            lines += data.count(b"\n")
    return None


def _locate_bad_value(path: str, end: int | None, ds: Dataset) -> None:
    """Read the file again as text to name the line and column of the value pyarrow refused."""
    reader = _open_csv(path, ds.columns, ds._wanted(ds.columns), end, typed=False)
    numbering, row = CsvLines(path, end), 0
    for b in reader:
        frame = b.to_pandas()
        si_columns(frame, numbering.of_rows(row, len(frame)), path, ds.time_column, ds.signals)  # raises
        row += len(frame)


class CsvLines:
    """The file's line of each data row pyarrow returns.  pyarrow skips blank lines without a
    trace, so the n-th row is line n + 2 (after the header) only in a file without them; they
    are found by one pass over the bytes with numpy (0.3 s of CPU for a 230 MB file, reading
    included; Python's substring search for two newlines alone took 0.38 s)."""

    def __init__(self, path: str, end: int | None, block: int = 16 << 20):
        after: list[np.ndarray] = []  # per blank line, the data rows before it
        lines_before = 0  # complete lines before the current block, the header included
        blanks = 0
        carry = b""  # an incomplete line from the block before
        with (gzip.open(path, "rb") if end is None else open(path, "rb")) as fh:
            pos = 0
            while end is None or pos < end:
                data = fh.read(block if end is None else min(block, end - pos))
                if not data:
                    break
                pos += len(data)
                data = np.frombuffer(carry + data, np.uint8)
                ends = np.flatnonzero(data == 10)
                carry = data[ends[-1] + 1:].tobytes() if len(ends) else data.tobytes()
                if not len(ends):
                    continue
                starts = np.concatenate(([0], ends[:-1] + 1))
                length = ends - starts
                empty = (length == 0) | ((length == 1) & (data[starts] == 13))
                empty[0] &= lines_before > 0  # the header is never a skipped blank line
                index = lines_before + np.flatnonzero(empty)  # 0-based line index; 0 the header
                if len(index):
                    after.append(index - 1 - blanks - np.arange(len(index)))
                    blanks += len(index)
                lines_before += len(ends)
        self._after = np.concatenate(after) if after else np.empty(0, np.int64)

    def of_rows(self, first: int, n: int) -> np.ndarray:
        """The lines of data rows ``first`` .. ``first + n - 1`` (0-based, as pyarrow counts them)."""
        rows = np.arange(first, first + n, dtype=np.int64)
        if len(self._after):
            rows = rows + np.searchsorted(self._after, rows, side="right")
        return rows + 2


# --- flights: the reader's checks, and frames held in memory -----------------------------------
def flight_check(ds: Dataset):
    """The unit checks of the file readers, for one flight cut from ``ds`` (an InputError names
    the file; the flight is reported with it, the others are judged)."""
    signals = ds.signals

    def check(trace, columns=None) -> None:
        check_units(trace.data if columns is None else columns, signals, trace.source)
    return check


def frame_batch(frame: pd.DataFrame, name: str = "<DataFrame>") -> tuple[Batch, FlightCutter]:
    """A DataFrame of state vectors (``traffic``'s column names, as ``Flight.data`` and
    ``Traffic.data`` hold them, or the OpenSky history's) as one batch, and the cutter that
    cuts it into flights."""
    frame = frame.reset_index(drop=not isinstance(frame.index, pd.MultiIndex))
    conv = convention(frame.columns)
    if conv is None:
        found = ", ".join(map(str, frame.columns[:12]))
        raise InputError("not state vectors: a DataFrame with traffic's columns timestamp, latitude, longitude, "
                         f"altitude (or OpenSky's time, lat, lon, baroaltitude) is needed; found: {found}", name)
    time_column, signals = CONVENTIONS[conv]
    lines = np.arange(1, len(frame) + 1, dtype=np.int64)  # a DataFrame has no lines: the row number
    cols = si_columns(frame, lines, name, time_column, signals)
    text = {key: frame[TEXT[key]].to_numpy(dtype=object) for key in ("icao24", "callsign") if TEXT[key] in frame}
    if "typecode" in frame:
        text["type"] = frame["typecode"].to_numpy(dtype=object)
    ds = Dataset([name], "frame", conv, list(map(str, frame.columns)))
    cutter = FlightCutter([name], meta={"convention": conv}, check=flight_check(ds))
    return Batch(cols, text, 0, math.inf), cutter
