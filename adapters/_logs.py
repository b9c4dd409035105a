"""What the three flight-log readers (tlog, DataFlash, ULog) share: pure helpers.

Attitude conversions, body-frame velocity, resampling onto the position clock, the check
that finds the stretches of a file no decoded message covers, the pre-scan that keeps
gigabytes of garbage from pymavlink (:func:`log_extent`), and the final assembly of a
:class:`specmon.trace.Trace` with its quality findings.
"""

from __future__ import annotations

import contextlib
import io
import os
import sys
import tempfile
from dataclasses import dataclass
from typing import Iterator

import numpy as np
import pandas as pd

from specmon import signals as S
from specmon.errors import InputError
from specmon.trace import Finding, Trace

from ._common import BLOCK, content_end, marker_counts

VELOCITY_NOTE_BODY = ("u, v, w are body-frame velocities (paper §II.B; x forward, y right, z down): the "
                      "NED ground velocity {source} rotated by the logged attitude (φ, θ, ψ)")
VELOCITY_NOTE_GROUND = ("no attitude in the log: u, v, w will be the runway-frame ground velocity "
                        "from ground speed, track and vertical rate")


@contextlib.contextmanager
def quiet(fd_level: bool = False) -> Iterator[None]:
    """Keep pymavlink's and pyulog's prints ('bad header ...', 'File corruption ...') off the
    terminal: library code must not print.  pymavlink's compiled DataFlash indexer writes to
    file descriptors 1 and 2 directly, so ``fd_level`` also points those at /dev/null for the
    duration (restored afterwards; only the DataFlash reader asks for it, since it silences
    every thread of the process meanwhile)."""
    sink = io.StringIO()
    saved: list[tuple[int, int]] = []
    try:
        if fd_level:
            sys.stdout.flush()
            sys.stderr.flush()
            devnull = os.open(os.devnull, os.O_WRONLY)
            try:
                for fd in (1, 2):
                    try:
                        saved.append((fd, os.dup(fd)))
                        os.dup2(devnull, fd)
                    except OSError:
                        continue
            finally:
                os.close(devnull)
        with contextlib.redirect_stdout(sink), contextlib.redirect_stderr(sink):
            yield
    finally:
        for fd, copy in saved:
            os.dup2(copy, fd)
            os.close(copy)


def file_size(source: str) -> int:
    """The size of a log that exists and is not empty; an InputError otherwise (the readers
    are also called directly, not only through ``adapters.read_tracks``, which checks first)."""
    if not os.path.isfile(source):
        raise InputError("no such file", source)
    size = os.path.getsize(source)
    if size == 0:
        raise InputError("empty file", source)
    return size


def euler_from_quaternion(q0, q1, q2, q3) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Hamilton quaternion (w, x, y, z; body to NED, as PX4 logs it) -> roll, pitch, yaw deg."""
    q0, q1, q2, q3 = (np.asarray(a, dtype=float) for a in (q0, q1, q2, q3))
    phi = np.arctan2(2.0 * (q0 * q1 + q2 * q3), 1.0 - 2.0 * (q1 * q1 + q2 * q2))
    theta = np.arcsin(np.clip(2.0 * (q0 * q2 - q3 * q1), -1.0, 1.0))
    psi = np.arctan2(2.0 * (q0 * q3 + q1 * q2), 1.0 - 2.0 * (q2 * q2 + q3 * q3))
    return np.degrees(phi), np.degrees(theta), np.degrees(psi) % 360.0


def quaternion_from_euler(phi_deg, theta_deg, psi_deg) -> tuple[np.ndarray, ...]:
    """The inverse of :func:`euler_from_quaternion` (ZYX order), for writing fixtures."""
    hr, hp, hy = (np.radians(np.asarray(a, dtype=float)) / 2.0 for a in (phi_deg, theta_deg, psi_deg))
    cr, sr, cp, sp, cy, sy = np.cos(hr), np.sin(hr), np.cos(hp), np.sin(hp), np.cos(hy), np.sin(hy)
    return (cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy)


def body_velocity(phi_deg, theta_deg, psi_deg, vn, ve, vd) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """NED velocity -> body axes (x forward, y right, z down): v_body = R(φ,θ,ψ)ᵀ · v_NED."""
    ph, th, ps = (np.radians(np.asarray(a, dtype=float)) for a in (phi_deg, theta_deg, psi_deg))
    vn, ve, vd = (np.asarray(a, dtype=float) for a in (vn, ve, vd))
    cph, sph, cth, sth, cps, sps = np.cos(ph), np.sin(ph), np.cos(th), np.sin(th), np.cos(ps), np.sin(ps)
    u = cth * cps * vn + cth * sps * ve - sth * vd
    v = (sph * sth * cps - cph * sps) * vn + (sph * sth * sps + cph * cps) * ve + sph * cth * vd
    w = (cph * sth * cps + sph * sps) * vn + (cph * sth * sps - sph * cps) * ve + cph * cth * vd
    return u, v, w


def _finite_in_time_order(t_src, values) -> tuple[np.ndarray, np.ndarray]:
    t_src = np.asarray(t_src, dtype=float)
    values = np.asarray(values, dtype=float)
    ok = np.isfinite(t_src) & np.isfinite(values)
    t_src, values = t_src[ok], values[ok]
    order = np.argsort(t_src, kind="stable")
    return t_src[order], values[order]


def onto(t_base: np.ndarray, t_src: np.ndarray, values: np.ndarray, max_gap: float,
         angle: bool = False) -> np.ndarray:
    """Linear interpolation of a slower (or faster) stream onto the position clock.

    Samples farther than ``max_gap`` from every source sample are NaN: a gap in a stream
    must stay a gap, not become a straight line.  ``angle`` interpolates on the circle.
    """
    t_src, values = _finite_in_time_order(t_src, values)
    out = np.full(len(t_base), np.nan)
    if len(t_src) == 0 or len(t_base) == 0:
        return out
    if angle:
        values = np.degrees(np.unwrap(np.radians(values)))
    out = np.interp(t_base, t_src, values)
    idx = np.clip(np.searchsorted(t_src, t_base), 1, max(len(t_src) - 1, 1))
    nearest = np.minimum(np.abs(t_base - t_src[idx - 1]), np.abs(t_src[np.minimum(idx, len(t_src) - 1)] - t_base))
    out[nearest > max_gap] = np.nan
    return out % 360.0 if angle else out


def hold(t_base: np.ndarray, t_src: np.ndarray, values: np.ndarray, max_age: float) -> np.ndarray:
    """The latest source value at or before each base time, NaN when older than ``max_age``:
    what a live link has in hand when a position arrives (so a log read this way and the
    same stream monitored live see the same numbers)."""
    t_src, values = _finite_in_time_order(t_src, values)
    out = np.full(len(t_base), np.nan)
    if len(t_src) == 0 or len(t_base) == 0:
        return out
    idx = np.searchsorted(t_src, t_base, side="right") - 1
    have = idx >= 0
    age = np.where(have, t_base - t_src[np.maximum(idx, 0)], np.inf)
    fresh = have & (age <= max_age)
    out[fresh] = values[idx[fresh]]
    return out


@dataclass(frozen=True)
class Stretch:
    """A byte range of a file that no decoded message covers."""

    start: int
    end: int  # exclusive

    @property
    def size(self) -> int:
        return self.end - self.start


def uncovered(starts, lengths, file_size: int, min_size: int = 1) -> list[Stretch]:
    """Byte stretches between the decoded messages (``starts``/``lengths`` from the reader's index)."""
    starts = np.asarray(starts, dtype=np.int64)
    lengths = np.asarray(lengths, dtype=np.int64)
    if len(starts) == 0:
        return [Stretch(0, file_size)] if file_size >= min_size else []
    order = np.argsort(starts, kind="stable")
    starts, ends = starts[order], starts[order] + lengths[order]
    reach = np.maximum.accumulate(ends)  # overlapping records (a corrupt length) count once
    gap_start = np.concatenate(([0], reach))
    gap_end = np.concatenate((starts, [file_size]))
    keep = gap_end - gap_start >= min_size
    return [Stretch(int(a), int(b)) for a, b in zip(gap_start[keep], gap_end[keep])]


def overrun(starts, lengths, file_size: int) -> int | None:
    """Start of the first record that runs past the end of the file (a truncated log)."""
    starts = np.asarray(starts, dtype=np.int64)
    over = np.flatnonzero(starts + np.asarray(lengths, dtype=np.int64) > file_size)
    return int(starts[over].min()) if len(over) else None


def split_tail(stretches: list[Stretch], file_size: int, max_record: int) -> tuple[list[Stretch], int | None]:
    """An undecoded stretch at the very end, shorter than one record, is a record cut off by
    truncation (the readers' indexers do not even look at it), not corruption."""
    if stretches and stretches[-1].end >= file_size and stretches[-1].size < max_record:
        return stretches[:-1], stretches[-1].start
    return stretches, None


def regions(stretches: list[Stretch], join_within: int = 512) -> list[list[Stretch]]:
    """Stretches a few hundred bytes apart are one damaged region (random bytes can look
    like short valid records between them)."""
    out: list[list[Stretch]] = []
    for s in stretches:
        if out and s.start - out[-1][-1].end <= join_within:
            out[-1].append(s)
        else:
            out.append([s])
    return out


def stretch_findings(stretches: list[Stretch], time_before, time_after, what: str) -> list[Finding]:
    """One Finding per damaged region, with the times of the good messages around it."""
    out = []
    for group in regions(stretches):
        start, end = group[0].start, group[-1].end
        skipped = sum(s.size for s in group)
        text = (f"corrupted bytes {start}-{end - 1}: {skipped} bytes that are not {what}s skipped"
                + (f" in {len(group)} stretches" if len(group) > 1 else ""))
        out.append(Finding("corrupt", text, time_before(start), time_after(end), "warning"))
    return out


def truncation_finding(cut: int, file_size: int, what: str, t_last: float | None) -> Finding:
    return Finding("truncated", f"the file ends inside a {what} ({file_size - cut} of its bytes "
                                f"present, from byte {cut}): a truncated log; read up to there",
                   t_last, None, "warning")


def clean_positions(d: pd.DataFrame) -> tuple[pd.DataFrame, list[Finding]]:
    """Drop samples no aircraft can have: lat/lon out of range or 0,0, time going backwards.

    Corrupted bytes that still pass a checksum-free format (DataFlash) come out as such rows.
    """
    findings = []
    lat, lon = d[S.LAT].to_numpy(dtype=float), d[S.LON].to_numpy(dtype=float)
    bad = ~(np.isfinite(lat) & np.isfinite(lon) & (np.abs(lat) <= 90) & (np.abs(lon) <= 180)
            & ~((lat == 0) & (lon == 0)))
    t = d[S.TIME].to_numpy(dtype=float)
    bad |= ~np.isfinite(t)
    # a time far outside its neighbours' (a decoded garbage timestamp)
    if len(t) > 2:
        med = pd.Series(t).rolling(9, center=True, min_periods=1).median().to_numpy()
        bad |= np.abs(t - med) > 3600.0
    if bad.any():
        findings.append(Finding("invalid", f"{int(bad.sum())} samples with impossible position or time "
                                           f"dropped", None, None, "warning"))
        d = d[~bad]
    t = d[S.TIME].to_numpy(dtype=float)
    back = np.zeros(len(t), dtype=bool)
    if len(t) > 1:
        back[1:] = t[1:] < np.maximum.accumulate(t)[:-1]
    if back.any():
        findings.append(Finding("backwards", f"{int(back.sum())} samples with time going backwards dropped",
                                float(t[back][0]), float(t[back][-1]), "warning"))
        d = d[~back]
    findings.extend(altitude_steps(d))
    return d.reset_index(drop=True), findings


def altitude_steps(d: pd.DataFrame, min_step_m: float = 3.0) -> list[Finding]:
    """Steps in the altitude that the vertical rate does not explain: an estimator reset
    (ArduPilot's EKF before its origin is set logs altitudes near 0, then jumps to MSL)."""
    if len(d) < 3 or S.VERTICAL_RATE not in d:
        return []
    t, alt = d[S.TIME].to_numpy(dtype=float), d[S.ALT].to_numpy(dtype=float)
    rate = d[S.VERTICAL_RATE].to_numpy(dtype=float)
    dt, dalt = np.diff(t), np.diff(alt)
    explained = np.abs(np.nan_to_num(rate[1:]) * dt) + 1.0
    steps = np.flatnonzero((np.abs(dalt) > min_step_m) & (np.abs(dalt) > 3 * explained) & (dt < 2.0))
    return [Finding("datum", f"altitude steps {dalt[i]:+.1f} m between two samples {dt[i]:.2f} s apart at "
                             f"line {int(d[S.LINE].iloc[i + 1]) if S.LINE in d else i + 1}, which the vertical "
                             "rate does not explain (an estimator reset: the altitudes before it are not MSL)",
                    float(t[i]), float(t[i + 1]), "warning") for i in steps[:5]]


def add_body_velocity(d: pd.DataFrame, vn, ve, vd, source: str) -> str:
    """Body-frame u, v, w where attitude and NED velocity are both known; returns the note."""
    have_att = all(c in d for c in (S.PHI, S.THETA, S.PSI)) and d[[S.PHI, S.THETA, S.PSI]].notna().any().all()
    if not have_att or vn is None:
        return VELOCITY_NOTE_GROUND
    d[S.BODY_U], d[S.BODY_V], d[S.BODY_W] = body_velocity(d[S.PHI], d[S.THETA], d[S.PSI], vn, ve, vd)
    return VELOCITY_NOTE_BODY.format(source=source)


def ground_from_ned(vn, ve, vd) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Ground speed, track (deg true), vertical rate (positive climbing)."""
    vn, ve, vd = (np.asarray(a, dtype=float) for a in (vn, ve, vd))
    return np.hypot(vn, ve), np.degrees(np.arctan2(ve, vn)) % 360.0, -vd


def make_trace(d: pd.DataFrame, source: str, fmt: str, aircraft: dict, meta: dict,
               quality: list[Finding]) -> Trace:
    """The Trace: columns in a stable order, body velocity basis recorded where present."""
    front = [c for c in (S.TIME, S.LAT, S.LON, S.ALT, S.ALT_GEOMETRIC, S.GROUNDSPEED, S.TRACK,
                         S.VERTICAL_RATE, S.AIRSPEED, *S.ATTITUDE, S.BODY_U, S.BODY_V, S.BODY_W, S.LINE)
             if c in d]
    d = d[front + [c for c in d.columns if c not in front]].reset_index(drop=True)
    trace = Trace(data=d, source=str(source), format=fmt, aircraft=aircraft, alt_datum="msl",
                  quality=list(quality), meta=dict(meta))
    return trace


# --- garbage in a binary log: what the library is not given ----------------------------------

# A 64 KiB block of a log holds hundreds of record starts (a DataFlash message header, a tlog
# record's receive time), random bytes about none, padding none.  Blocks with fewer are not
# log data: pymavlink's indexers, resynchronising byte by byte, spend up to a second per MB of
# them (and index phantom records in random bytes), so they are kept from it (measured on the
# F3A logs, bench/bench_garbage.py).
MIN_MARKERS_PER_BLOCK = 16
GIVE_UP_BYTES = 64 << 20  # a damaged middle this large, and most of the file: not read at all


@dataclass(frozen=True)
class Extent:
    """The byte ranges of a log file that its reader is given (``kept``, in file order), the
    rest being blocks without log records; ``padded``: all after the last range is padding."""

    kept: tuple[tuple[int, int], ...]
    size: int
    padded: bool = False

    @property
    def end(self) -> int:
        return self.kept[-1][1]

    @property
    def whole(self) -> bool:
        return self.kept == ((0, self.size),)

    def original(self, offsets) -> np.ndarray:
        """Offsets in the copy of the ``kept`` ranges back to offsets in the file."""
        offsets = np.asarray(offsets, dtype=np.int64)
        if len(self.kept) == 1:
            return offsets + self.kept[0][0]
        copy_starts = np.cumsum([0] + [b - a for a, b in self.kept[:-1]])
        k = np.searchsorted(copy_starts, offsets, side="right") - 1
        return offsets - copy_starts[k] + np.array([a for a, _ in self.kept], dtype=np.int64)[k]

    def copy(self, source: str, folder: str | None = None, suffix: str = "") -> str:
        """A temporary file holding the ``kept`` byte ranges of ``source``, one after the other
        (the caller removes it)."""
        fd, tmp = tempfile.mkstemp(suffix=suffix, dir=folder)
        with os.fdopen(fd, "wb") as out, open(source, "rb") as fh:
            for a, b in self.kept:
                fh.seek(a)
                while a < b:
                    chunk = fh.read(min(b - a, 1 << 24))
                    if not chunk:
                        break
                    out.write(chunk)
                    a += len(chunk)
        return tmp


def log_extent(source: str, size: int, markers: bytes | tuple[bytes, ...], records: str, log: str,
               beyond: str, content: int | None = None) -> Extent:
    """The byte ranges of ``source`` to read: runs of two or more blocks with fewer than
    MIN_MARKERS_PER_BLOCK record starts (``markers``) left out, less one block of slack on
    each side (a record may run into them); padding at the end is found from the end and not
    scanned.  An InputError when the file before its last log data is mostly garbage.
    ``records``/``log``/``beyond`` name what is missing in the messages ("DataFlash messages",
    "a DataFlash log", "its header"); ``content``: where the padding at the end begins, when the
    caller has found it already (a backwards read of 2 GB of it takes seconds)."""
    with open(source, "rb") as fh:
        if content is None:
            content = content_end(fh)[0]
        counts = marker_counts(fh, markers, end=content)
    log_like = counts >= MIN_MARKERS_PER_BLOCK
    if not log_like.any():
        if size <= 2 * BLOCK:  # too short to tell: the reader decides
            return Extent(((0, size),), size)
        raise InputError(f"no {records} in {size} bytes beyond {beyond}", source)
    last = int(np.flatnonzero(log_like)[-1])
    garbage = int((~log_like[:last + 1]).sum()) * BLOCK
    if garbage > GIVE_UP_BYTES and garbage > (last + 1) * BLOCK / 2:
        raise InputError(f"mostly not {log}: {garbage >> 20} of the first {(last + 1) * BLOCK >> 20} "
                         f"MiB hold no {records} (random data or padding); not read", source)
    keep = log_like.copy()
    keep[1:] |= log_like[:-1]  # the blocks next to log data: a record may run into them
    keep[:-1] |= log_like[1:]
    keep[0] = True
    edges = np.flatnonzero(np.diff(np.concatenate([[0], keep.astype(np.int8), [0]])))
    kept = tuple((int(a) * BLOCK, min(size, int(b) * BLOCK)) for a, b in zip(edges[::2], edges[1::2]))
    return Extent(kept, size, padded=content <= kept[-1][1] < size)


def garbage_finding(start: int, size: int, padded: bool, t_last: float | None, records: str) -> Finding:
    """The end of a file that was not read: padding, or blocks without ``records``."""
    what = "padding (0x00 or 0xFF)" if padded else f"no {records} (random data or padding)"
    return Finding("padding" if padded else "corrupt",
                   f"bytes {start}-{size - 1} at the end ({size - start} bytes) hold {what}: not read",
                   t_last, None, "warning")
