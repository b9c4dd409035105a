"""Fuzzing as a hostile but realistic user would: the repository's real flight files of every
format, damaged by seeded mutators, through ``specmon check`` (in process); broken
specification files; bad options.  Asserted on every example:

* never exit 3 (an internal error), never a traceback;
* exit 2 is one line on stderr naming the file (or the option);
* nothing else on stderr (no warnings), no ``np.float64(…)``, no raw control characters;
* removing or blanking data never yields *satisfied* for a specification whose window the
  original data observed and the mutated data do not (a hole longer than the gap rule
  allows, where the original had samples).

The default suite runs a few hundred examples in well under a minute; ``pytest -m long``
runs ten times as many seeds.
"""

from __future__ import annotations

import gzip
import io
import re
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from datapaths import FR24, MAVLINK, OPENSKY, REPO
from specmon import signals as S
from specmon.adapters import read_tracks
from specmon.aircraft import profile
from specmon.checker import CheckOptions, check_trace
from specmon.cli import main
from specmon.errors import InputError
from specmon.quality import clean
from specmon.runways import runway_from_file
from specmon.spec import load_spec

FIXTURES = Path(__file__).parent / "fixtures"
F3A = ["--runway-file", str(REPO / "flights" / "f3a_strip.toml"), "--spec", str(REPO / "flights" / "f3a_spec.toml")]
GENERIC_COLUMNS = ("time=timestamp,lat=latitude,lon=longitude,alt=altitude:ft,groundspeed=groundspeed:kt,"
                   "track=track,vertical_rate=vertical_rate:fpm,onground=onground,callsign=callsign,icao24=icao24")
DEFAULT_SEEDS = range(8)
LONG_SEEDS = range(12, 72)


# --- the corpus: real files, one per format ----------------------------------------------------
@dataclass
class Sample:
    name: str
    data: bytes
    suffix: str
    args: list[str]
    text: bool


def _tlog_tail() -> bytes:
    """The last 30 % of the real tlog (the approach and landing), from a record boundary: a
    tlog has no header, any record may start one; short enough to read many times."""
    from specmon.adapters import mavlink_log

    data = (MAVLINK / "f3a_landing.tlog").read_bytes()
    start = next(i for i in range(int(len(data) * 0.7), len(data)) if mavlink_log.sniff(data[i:i + 600]))
    return data[start:]


def _text_log() -> bytes:
    from test_adapters_dataflash import bin_to_text

    return ("\n".join(bin_to_text(MAVLINK / "f3a_landing.bin")) + "\n").encode()


def _native(folder: Path) -> bytes:
    """A trace file as ``specmon sim --out`` writes it (the nominal approach, in JSBSim)."""
    from specmon.sim.runner import Scenario, run_approach

    path = folder / "run.csv"
    run_approach(Scenario(), keep_samples=False).trace.to_csv(path)
    return path.read_bytes()


def _parquet() -> bytes:
    buf = io.BytesIO()
    frame = pd.read_csv(OPENSKY / "VLG8018_20211007.csv", dtype={"icao24": str, "callsign": str})
    frame["timestamp"] = pd.to_datetime(frame["timestamp"], utc=True)
    frame.to_parquet(buf, index=False)
    return buf.getvalue()


@pytest.fixture(scope="module")
def corpus(tmp_path_factory) -> dict[str, Sample]:
    vlg = (OPENSKY / "VLG8018_20211007.csv").read_bytes()
    readsb = (FIXTURES / "trace_full_3950cd.json").read_bytes()
    return {s.name: s for s in [
        Sample("opensky", vlg, ".csv", ["--aircraft", "A320"], True),
        Sample("parquet", _parquet(), ".parquet", ["--aircraft", "A320"], False),
        Sample("fr24", FR24.read_bytes(), ".csv", ["--aircraft", "A359"], True),
        Sample("readsb", readsb, ".json", ["--aircraft", "A320"], True),
        Sample("readsb.gz", gzip.compress(readsb), ".json.gz", ["--aircraft", "A320"], False),
        Sample("generic", vlg, ".csv", ["--aircraft", "A320", "--columns", GENERIC_COLUMNS], True),
        Sample("native", _native(tmp_path_factory.mktemp("sim")), ".csv", ["--vso", "35m/s"], True),
        Sample("tlog", _tlog_tail(), ".tlog", F3A, False),
        Sample("bin", (MAVLINK / "f3a_landing.bin").read_bytes(), ".bin", F3A, False),
        Sample("log", _text_log(), ".log", F3A, True),
        Sample("ulg", (FIXTURES / "logs" / "f3a_final.ulg").read_bytes(), ".ulg", F3A, False),
    ]}


# --- mutators: bytes in, bytes out ---------------------------------------------------------------
def _span(rng, n: int, most: int) -> tuple[int, int]:
    a = int(rng.integers(0, max(1, n)))
    return a, min(n, a + int(rng.integers(1, max(2, most))))


def truncate(data, rng):
    return data[:int(rng.integers(0, len(data)))]


def flip_bytes(data, rng):
    out = bytearray(data)
    for _ in range(int(rng.integers(1, 40))):
        out[int(rng.integers(0, len(out)))] = int(rng.integers(0, 256))
    return bytes(out)


def insert_garbage(data, rng):
    at = int(rng.integers(0, len(data)))
    return data[:at] + rng.bytes(int(rng.integers(1, 8192))) + data[at:]


def delete_chunk(data, rng):
    a, b = _span(rng, len(data), len(data) // 4)
    return data[:a] + data[b:]


def duplicate_chunk(data, rng):
    a, b = _span(rng, len(data), 20000)
    return data[:b] + data[a:b] + data[b:]


def append_garbage(data, rng):
    kind = int(rng.integers(0, 3))
    size = int(rng.integers(1, 300_000))
    return data + (rng.bytes(size) if kind == 0 else (b"\x00" if kind == 1 else b"\xff") * size)


BYTE_MUTATORS = [truncate, flip_bytes, insert_garbage, delete_chunk, duplicate_chunk, append_garbage]


def _lines(data: bytes) -> list[bytes]:
    return data.split(b"\n")


def cr_line_ends(data, rng):
    return data.replace(b"\n", b"\r" if rng.random() < 0.5 else b"\r\n")


def bom_and_blank_lines(data, rng):
    lines = _lines(data)
    for _ in range(int(rng.integers(1, 5))):
        lines.insert(int(rng.integers(1, len(lines))), b"")
    return b"\xef\xbb\xbf" + b"\n".join(lines)


def delete_lines(data, rng):
    lines = _lines(data)
    keep = rng.random(len(lines)) > rng.uniform(0.01, 0.6)
    keep[0] = True
    return b"\n".join(ln for ln, k in zip(lines, keep) if k)


def swap_lines(data, rng):
    lines = _lines(data)
    for _ in range(int(rng.integers(1, 20))):
        i, j = rng.integers(1, len(lines), 2)
        lines[i], lines[j] = lines[j], lines[i]
    return b"\n".join(lines)


CELL_VALUES = [b"", b"NaN", b"nan", b"inf", b"-inf", b"1e400", b"-0", b"abc", b"\x1b]0;x\x07", b"1,5", b"NULL",
               b"99999999999999999999", b"  ", b"\xff\xfe", b'"', b"\x00"]


def replace_cells(data, rng):
    lines = _lines(data)
    value = CELL_VALUES[int(rng.integers(0, len(CELL_VALUES)))]
    column = int(rng.integers(0, 12))
    a, b = _span(rng, len(lines), 200)
    for i in range(max(1, a), b):
        cells = lines[i].split(b",")
        if column < len(cells):
            cells[column] = value
            lines[i] = b",".join(cells)
    return b"\n".join(lines)


def long_line(data, rng):
    lines = _lines(data)
    lines.insert(int(rng.integers(1, len(lines))), b"x" * int(rng.integers(10_000, 2_000_000)))
    return b"\n".join(lines)


def deep_nesting(data, rng):
    depth = int(rng.integers(1000, 100_000))
    if data.lstrip().startswith(b"{"):
        return data.replace(b'"trace"', b'"deep": ' + b"[" * depth + b"]" * depth + b', "trace"', 1)
    return b"[" * depth + data + b"]" * depth


TEXT_MUTATORS = [cr_line_ends, bom_and_blank_lines, delete_lines, swap_lines, replace_cells, replace_cells,
                 long_line, deep_nesting]


def mutate(sample: Sample, seed: int) -> bytes:
    rng = np.random.default_rng(seed)
    mutators = BYTE_MUTATORS + (TEXT_MUTATORS if sample.text else [])
    data = sample.data
    for _ in range(int(rng.integers(1, 4))):
        if len(data) > 2 and data.count(b"\n") > 2:  # the line mutators need lines to work on
            data = mutators[int(rng.integers(0, len(mutators)))](data, rng)
        elif data:
            data = BYTE_MUTATORS[int(rng.integers(0, len(BYTE_MUTATORS)))](data, rng)
    return data


# --- running specmon as a user does --------------------------------------------------------------
CONTROL = re.compile("[\x00-\x08\x0b-\x1f\x7f]")
# what libraries print on their own (antlr's version check, root-logger warnings, pymavlink's
# resynchronisation, LAPACK's argument checks)
LIBRARY_NOISE = ("ANTLR", "WARNING:", "bad header", " ** On entry", "File corruption")


def run(capfd, *args) -> tuple[int, str, str]:
    rc = main([str(a) for a in args])
    out, err = capfd.readouterr()
    return rc, out, err


def assert_well_behaved(rc: int, out: str, err: str, names: str) -> None:
    """The contract of every run, whatever the input."""
    assert rc in (0, 1, 2), f"exit {rc}: {err[-500:]}"
    assert "Traceback" not in out + err and "internal error" not in err, err[-500:]
    assert "np.float" not in out + err
    assert not CONTROL.search(out + err.replace("\n", "")), repr((out + err)[:300])
    noise = [ln for ln in out.splitlines() if ln.startswith(LIBRARY_NOISE)]
    assert not noise, f"a library printed: {noise[:3]}"
    lines = err.strip().splitlines()
    if rc == 2:
        assert len(lines) == 1 and lines[0].startswith("specmon: "), err
        assert names in lines[0], f"the error does not name {names}: {lines[0]}"
    else:
        assert not lines, f"stderr of a run that judged: {err[:300]}"


FORMATS = ["opensky", "parquet", "fr24", "readsb", "readsb.gz", "generic", "native", "tlog", "bin", "log", "ulg"]
SLOW = ("tlog", "bin", "log")  # about a second per read: fewer of them in the default suite
FILE_CASES = [(f, seed) for f in FORMATS for seed in (range(3) if f in SLOW else DEFAULT_SEEDS)]


@pytest.mark.parametrize("fmt, seed", FILE_CASES)
def test_damaged_flight_files(corpus, tmp_path, capfd, fmt, seed):
    _damaged(corpus, tmp_path, capfd, fmt, seed)


@pytest.mark.long
@pytest.mark.parametrize("seed", LONG_SEEDS)
@pytest.mark.parametrize("fmt", FORMATS)
def test_damaged_flight_files_long(corpus, tmp_path, capfd, fmt, seed):
    _damaged(corpus, tmp_path, capfd, fmt, seed)


def _damaged(corpus, tmp_path, capfd, fmt, seed):
    sample = corpus[fmt]
    path = tmp_path / f"damaged_{seed}{sample.suffix}"
    path.write_bytes(mutate(sample, 1000 * seed + zlib.crc32(fmt.encode()) % 1000))
    forced = ["--format", fmt.split(".")[0]] if seed % 3 == 0 and fmt not in ("generic", "parquet") else []
    if fmt == "parquet" and seed % 3 == 0:
        forced = ["--format", "opensky"]
    rc, out, err = run(capfd, "check", path, *sample.args, *forced)
    assert_well_behaved(rc, out, err, str(path))


# --- holes never make a window satisfied ---------------------------------------------------------
@dataclass
class Judged:
    trace: object
    opts: CheckOptions
    result: object


def _f3a_opts():
    return CheckOptions(spec=load_spec(REPO / "flights" / "f3a_spec.toml"),
                        runway=runway_from_file(REPO / "flights" / "f3a_strip.toml"), gate_height_m=30.0)


@pytest.fixture(scope="module")
def judged(corpus, tmp_path_factory) -> dict[str, Judged]:
    a320 = CheckOptions(spec=load_spec("paper"), aircraft=profile("A320"))
    folder = tmp_path_factory.mktemp("originals")
    out = {}
    for name, opts in [("opensky", a320), ("fr24", CheckOptions(spec=load_spec("paper"), aircraft=profile("A359"))),
                       ("readsb", a320), ("native", CheckOptions(spec=load_spec("paper"), vso_mps=35.0)),
                       ("tlog", _f3a_opts()), ("bin", _f3a_opts()), ("ulg", _f3a_opts())]:
        sample = corpus[name]
        path = folder / f"{name}{sample.suffix}"
        path.write_bytes(sample.data)
        [trace] = read_tracks(path)
        out[name] = Judged(trace, opts, check_trace(trace, opts))
    for f in ("EJU186H", "AFR26TR", "DAH1000", "VLG8030"):
        [trace] = read_tracks(OPENSKY / f"{f}_20211007.csv")
        out[f] = Judged(trace, a320, check_trace(trace, a320))
    return out


def _window_columns(trace) -> tuple[str, ...]:
    return (S.X, S.H) if trace.in_runway_frame else (S.LAT, S.LON, S.ALT)


def _observed_times(trace) -> np.ndarray:
    """Times of the samples a window can rest on: the window's signals all known (an on-ground
    sample without an altitude, Flightradar24's marker, is placed on the runway)."""
    d = clean(trace).data
    ok = d[list(_window_columns(trace))].notna().all(axis=1).to_numpy()
    if S.ONGROUND in d.columns and not trace.in_runway_frame:
        ground = d[S.ONGROUND].to_numpy(dtype=float, na_value=0.0) > 0.5
        ok = ok | (ground & d[S.LAT].notna().to_numpy() & d[S.LON].notna().to_numpy())
    return d[S.TIME].to_numpy(dtype=float)[ok]


def observed(times: np.ndarray, t0: float, t1: float, max_gap: float) -> bool:
    """Samples from before ``t0`` to after ``t1`` with no interval longer than ``max_gap``."""
    before, after = times[times <= t0], times[times >= t1]
    if not len(before) or not len(after):
        return False
    inner = times[(times > before[-1]) & (times < after[0])]
    seq = np.concatenate([[before[-1]], inner, [after[0]]])
    return bool(np.all(np.diff(seq) <= max_gap))


def tool_max_gap(trace, approach) -> float:
    """The gap rule as the checker applies it to an approach: three median periods of the
    cleaned samples from the approach's first to 60 past its window's end (the aftermath it
    frames), or of the approach up to the window's end, whichever is longer (a little slack)."""
    t = clean(trace).t
    i0 = int(np.searchsorted(t, approach.approach_trace.t[0]))
    i1 = int(np.searchsorted(t, approach.window.t_end))
    periods = [np.median(np.diff(t[i0:i1 + 61])), np.median(np.diff(approach.approach_trace.t))]
    return 3.0 * float(max(periods)) * 1.01


def hole(trace, rng, t0: float, t1: float):
    """Rows removed or blanked: a block around the window (its start, middle or end), rows
    at random, or both; blanking hits the window's signals, or every numeric one."""
    d = trace.data.copy()
    t = d[S.TIME].to_numpy(dtype=float)
    block = np.zeros(len(d), bool)
    centre = rng.uniform(t0 - 10.0, t1 + 3.0)
    width = rng.uniform(0.5, 0.6 * max(t1 - t0, 4.0))
    block |= np.abs(t - centre) < width / 2
    if rng.random() < 0.4:
        block |= rng.random(len(d)) < rng.uniform(0.02, 0.5)
    how = int(rng.integers(0, 3))
    if how == 0:
        d = d[~block]
    else:
        numeric = [c for c in d.columns if c not in (S.TIME, S.LINE) and d[c].dtype.kind == "f"]
        cols = list(_window_columns(trace)) if how == 1 else numeric
        d.loc[block, [c for c in cols if c in d.columns]] = np.nan
    return trace.with_data(d)


def _holes(judged, name, seed):
    base = judged[name]
    rng = np.random.default_rng(seed)
    approaches = [a for a in base.result.approaches]
    a = approaches[int(rng.integers(0, len(approaches)))]
    mutated = hole(base.trace, rng, a.window.t_start, a.window.t_end)
    try:
        result = check_trace(mutated, base.opts)
    except InputError:
        return  # not judged at all: nothing claimed
    times = _observed_times(mutated)
    for b in result.approaches:
        if b.runway.name != a.runway.name or b.window.t_end < a.window.t_start or b.window.t_start > a.window.t_end:
            continue
        if observed(times, a.window.t_start, a.window.t_end, tool_max_gap(mutated, b)):
            continue
        satisfied = [v.id for v in b.verdicts if v.status == "satisfied"]
        assert not satisfied, (f"{name} seed {seed}: {satisfied} satisfied on data that do not show the window "
                               f"{a.window.t_start:.1f}–{a.window.t_end:.1f} (mutated window "
                               f"{b.window.t_start:.1f}–{b.window.t_end:.1f})")


HOLE_TRACES = ["opensky", "fr24", "readsb", "native", "tlog", "bin", "ulg", "EJU186H", "AFR26TR", "DAH1000", "VLG8030"]


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("name", HOLE_TRACES)
def test_holes_never_make_a_window_satisfied(judged, name, seed):
    _holes(judged, name, seed)


@pytest.mark.long
@pytest.mark.parametrize("seed", range(6, 106))
@pytest.mark.parametrize("name", HOLE_TRACES)
def test_holes_never_make_a_window_satisfied_long(judged, name, seed):
    _holes(judged, name, seed)


def test_the_oracle_sees_what_the_tool_sees(judged):
    """The originals: every window they judge without a gap is observed by the oracle."""
    for name, j in judged.items():
        for a in j.result.approaches:
            if any("gap" in v.reason or "starts inside" in v.reason for v in a.verdicts):
                continue
            assert observed(_observed_times(j.trace), a.window.t_start, a.window.t_end,
                            tool_max_gap(j.trace, a)), name


# --- broken specification files --------------------------------------------------------------------
SPEC_EDITS = [
    ("value = 1.543", ["value = nan", "value = inf", 'value = "x"', "value = true", "value = []", "vaule = 1.5",
                       "value = 1e400"]),
    ('unit = "m/s"', ['unit = "furlongs/fortnight"', 'unit = "rad"', 'unit = "kt"', "unit = 5", 'unit = ""']),
    ('lower = "-delta_v"', ['lower = "-delta_v/0"', 'lower = "delta_v**100000"', "lower = \"'s'\"", 'lower = "1j"',
                            'lower = "tand()"', 'lower = "-vv"', 'lower = "__import__(1)"', 'lower = "x.y"',
                            'lower = "(" * 5000', 'lower = "' + "(" * 3000 + "1" + ")" * 3000 + '"',
                            "lower = []", 'lower = "x if x else 1"', 'lower = "sqrt(-delta_v)"']),
    ('signal = "v"', ['signal = "vv"', "signal = 5", 'signal = ""', 'signal = "x y"']),
    ('until = { signal = "h", upper = "h_f" }', ['until = { signal = "h" }', "until = 5",
                                                 'until = { signal = "h", upper = "nope" }']),
    ('all = ["phi1", "phi2", "phi3", "phi4", "phi5"]', ['all = "phi1"', 'all = ["phi9"]', "all = [1]"]),
    ('id = "phi1"', ['id = 1', 'id = ""', 'id = "phi2"']),
    ("[parameters]", ["parameters = 5\n[x]", "[parameters.u_c]"]),
    ("[formula]", ["formula = 5\n[y]"]),
]
STL_EDITS = ["{max_sink}", "{no_such_param}", "{max sink}", "ww", "always[0:1e9]", "always[0:-1]", "<=<", "}{"]


def spec_variants() -> list[tuple[str, str]]:
    from importlib import resources

    paper = resources.files("specmon.specs").joinpath("paper.toml").read_text()
    fsf = resources.files("specmon.specs").joinpath("fsf.toml").read_text()
    out = []
    for old, news in SPEC_EDITS:
        for new in news:
            out.append((f"{old} -> {new}"[:60], paper.replace(old, new, 1)))
    for new in STL_EDITS:
        out.append((f"stl {new}", fsf.replace("(w <= {max_sink})", f"(w <= {new})", 1)))
    rng = np.random.default_rng(7)
    lines = paper.splitlines()
    for i in range(20):  # lines deleted or cut at random
        keep = [ln if rng.random() > 0.1 else ln[:int(rng.integers(0, max(1, len(ln))))] for ln in lines]
        out.append((f"cut lines {i}", "\n".join(keep)))
    out.append(("not utf-8", paper.replace("lateral speed", "lateral \udcff speed")))
    out.append(("deep toml", 'format = "specmon-spec/1"\nx = ' + "[" * 50000 + "]" * 50000))
    out.append(("empty", ""))
    return out


@pytest.mark.parametrize("name, text", spec_variants(), ids=[n for n, _ in spec_variants()])
def test_broken_specification_files(tmp_path, capfd, name, text):
    path = tmp_path / "spec.toml"
    path.write_bytes(text.encode("utf-8", "surrogateescape"))
    rc, out, err = run(capfd, "check", OPENSKY / "VLG8018_20211007.csv", "--aircraft", "A320", "--spec", path,
                       "--quiet")
    assert_well_behaved(rc, out, err, str(path))


# --- bad options --------------------------------------------------------------------------------
BAD_OPTIONS = [
    ["--qnh", "0"], ["--qnh", "-5"], ["--qnh", "5000"], ["--qnh", "nan"], ["--qnh", "29.92"],
    ["--wind", "250/12xyz"], ["--wind", "250/12ft"], ["--wind", "999/12"], ["--wind", "250/-3"], ["--wind", "/"],
    ["--wind", "VRB03KT"], ["--wind", "250/1e400"], ["--wind", "250/900kt"],
    ["--vso", "48ft"], ["--vso", "0"], ["--vso", "1e400kt"], ["--vso", "-5"], ["--vso", "nan"], ["--vso", "kt"],
    ["--gate-height", "10kt"], ["--gate-height", "0"], ["--gate-height", "1ft"], ["--gate-height", "99999ft"],
    ["--max-gap", "0"], ["--max-gap", "nan"], ["--max-gap", "-1"], ["--max-gap", "inf"], ["--max-gap", "3kt"],
    ["--from-x", "0"], ["--from-x", "-1"], ["--from-x", "nan"], ["--from-x", "inf"], ["--from-x", "1e9"],
    ["--runway", ""], ["--runway", "  "], ["--runway", "LFPO"], ["--runway", "LFPO/99"],
    ["--runway-threshold", "48.72,2.36,62,nan"], ["--runway-threshold", "48.72,2.36,400,80"],
    ["--runway-threshold", "91,2,62,80"], ["--runway-threshold", "a,b,c,d"], ["--runway-threshold", "1,2"],
    ["--set", "V_so"], ["--set", "V_so=nan"], ["--set", "beta=inf"], ["--set", "nosuch=1"], ["--set", "V_so=0"],
    ["--vso", "48kt", "--set", "V_so=25"], ["--aircraft", "ZZZ9"], ["--spec", "nope"], ["--spec", "/dev/null"],
    ["--format", "nope"], ["--jobs", "-1"], ["--columns", "time=ts"], ["--columns", "lat=a:parsec"],
    ["--json", "/nonexistent/dir/x.json"], ["--html", "/tmp"], ["--junit", "/dev/full"], ["--json", ""],
]


@pytest.mark.parametrize("options", BAD_OPTIONS, ids=[" ".join(o) or "empty" for o in BAD_OPTIONS])
def test_bad_options_are_one_line_exit_2(capfd, options):
    rc, out, err = run(capfd, "check", OPENSKY / "VLG8018_20211007.csv", "--aircraft", "A320", *options)
    assert rc == 2, (options, rc, err)
    name = options[0] if options[0] != "--junit" else "/dev/full"
    assert_well_behaved(rc, out, err, name if options[0] not in ("--spec",) else options[1])


def test_a_spec_fifo_does_not_block(tmp_path, capfd):
    import os

    fifo = tmp_path / "spec.toml"
    os.mkfifo(fifo)
    rc, out, err = run(capfd, "check", OPENSKY / "VLG8018_20211007.csv", "--spec", fifo)
    assert rc == 2 and "not a regular file" in err
