"""Datasets: many aircraft per file, flights cut from the stream, the results table, Dask.

The flights are the repository's real OpenSky landings, copied to other days and hours under
their own icao24 (bench/fleet_data.py), so every verdict can be compared with the same flight
judged alone from its own file.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from specmon import api
from specmon import signals as S
from specmon.errors import InputError
from specmon.fleet import Batch, FlightCutter, GROUND_STAY_S
from specmon.results_table import read_results

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "bench"))
from fleet_data import real_flights, synthetic_day  # noqa: E402

COMPARED = ["status", "phi_status", "phi1_status", "phi2_status", "phi3_status", "phi4_status", "phi5_status",
            "phi_robustness", "phi1_normalised", "phi5_first_h", "runway", "datum_method", "datum_offset_m",
            "outcome", "t_start", "samples"]


@pytest.fixture(scope="module")
def flights() -> pd.DataFrame:
    """40 copies of the real landings on two days, as one time-ordered table."""
    rng = np.random.default_rng(3)
    tables = real_flights()
    return pd.concat([synthetic_day(tables, 0, 20, 0, rng), synthetic_day(tables, 1, 20, 20, rng)],
                     ignore_index=True)


@pytest.fixture(scope="module")
def dataset(flights, tmp_path_factory) -> Path:
    """Partitioned Parquet, three files a day cut at arbitrary rows and small row groups, so
    that flights straddle row groups and files."""
    root = tmp_path_factory.mktemp("ds")
    day = flights["timestamp"].dt.strftime("%Y-%m-%d")
    for d, part in flights.groupby(day):
        folder = root / f"day={d}"
        folder.mkdir()
        for k, chunk in enumerate(np.array_split(np.arange(len(part)), 3)):
            pq.write_table(pa.Table.from_pandas(part.iloc[chunk], preserve_index=False),
                           folder / f"part-{k}.parquet", row_group_size=1500)
    (root / "_SUCCESS").write_text("")  # what Spark leaves beside the data: not read
    return root


@pytest.fixture(scope="module")
def opts():
    return api.options(aircraft="A320")


@pytest.fixture(scope="module")
def local(dataset, opts, tmp_path_factory):
    out = tmp_path_factory.mktemp("res") / "results"
    return api.check_dataset([str(dataset)], opts, results=out, jobs=1)


def _by_flight(table: pd.DataFrame) -> pd.DataFrame:
    return table.set_index(["icao24", "approach"]).sort_index()[COMPARED]


def test_flights_are_cut_by_aircraft_not_by_file(local, flights):
    table = local.flights_table
    assert len(table) == flights["icao24"].nunique() == 40
    # every flight straddles files or row groups somewhere; each comes out whole
    samples = flights.groupby("icao24").size()
    assert (table.set_index("icao24")["samples"].sort_index() == samples.sort_index()).all()


def test_a_flight_across_files_names_every_file(local, dataset):
    """The dataset's days are cut into three files at arbitrary rows: a flight whose rows lie
    in two of them names both, in the flights table and in its approaches' rows."""
    holding: dict[str, set[str]] = {}
    for f in sorted(dataset.rglob("*.parquet")):
        for icao in set(pq.read_table(f, columns=["icao24"]).column("icao24").to_pylist()):
            holding.setdefault(icao, set()).add(str(f))
    named = {row.icao24: set(row.file.split(" + ")) for row in local.flights_table.itertuples()}
    assert named == holding
    assert sum(len(v) > 1 for v in holding.values()) >= 2  # flights that span files are there
    for row in local.approaches.itertuples():
        assert set(row.file.split(" + ")) == holding[row.icao24]


def test_verdicts_equal_each_flight_judged_from_its_own_file(local, flights, opts, tmp_path):
    """The dataset run and `specmon check DIR` on one file per flight give the same rows."""
    folder = tmp_path / "files"
    folder.mkdir()
    for icao, f in flights.groupby("icao24"):
        f = f.copy()
        f["timestamp"] = f["timestamp"].dt.strftime("%Y-%m-%dT%H:%M:%SZ")
        f.to_csv(folder / f"{icao}.csv", index=False)
    classic = api.check(str(folder), opts=opts, jobs=1)
    assert classic.flights is not None and len(classic.flights) == 40
    a, b = _by_flight(local.approaches), _by_flight(classic.approaches)
    assert len(a) == len(b) >= 40
    pd.testing.assert_frame_equal(a, b, check_dtype=False)
    # what the rows say is real: Φ1 violated on ground speed for most, some datums lent
    assert (local.approaches["status"] == "violated").sum() > 20
    assert (local.approaches["datum_method"] == "fleet").sum() > 0


def test_results_columns_as_the_issue_lists(local):
    t = local.approaches
    for col in ("file", "icao24", "callsign", "operator", "aircraft_type", "runway", "t_start", "t_end", "outcome",
                "phi1_status", "phi1_robustness", "phi1_normalised", "phi1_first_t", "phi1_first_x", "phi1_first_h",
                "datum_method", "datum_uncertainty_m"):
        assert col in t.columns, col
    assert set(t["operator"].dropna()) >= {"AFR", "VLG", "EJU"}
    assert t.loc[t["callsign"].str.startswith("FHMAC"), "operator"].isna().all()  # a registration
    assert (t["aircraft_type"] == "A320").all()  # --aircraft given: the type judged with
    # the table on disk reads back with pandas alone
    assert len(pd.read_parquet(Path(local.path) / "approaches")) == len(t)


def test_csv_dataset_gives_the_parquet_results(local, flights, opts, tmp_path):
    for d, part in flights.groupby(flights["timestamp"].dt.strftime("%Y-%m-%d")):
        part = part.copy()
        part["timestamp"] = part["timestamp"].dt.strftime("%Y-%m-%dT%H:%M:%SZ")
        part.to_csv(tmp_path / f"states_{d}.csv", index=False)
    res = api.check_dataset([str(tmp_path / "states_*.csv")], opts, jobs=1)
    pd.testing.assert_frame_equal(_by_flight(res.approaches), _by_flight(local.approaches), check_dtype=False)


class _Stop(Exception):
    pass


class _StoppingTable:
    """The results table of a run that is stopped (an exception) after some flights."""

    def __init__(self, table, after: int):
        self.table, self.after, self.n = table, after, 0

    def __getattr__(self, name):
        return getattr(self.table, name)

    def write(self, judged):
        self.n += 1
        if self.n > self.after:
            raise _Stop()
        self.table.write(judged)


def test_a_stopped_run_resumes_where_it_stopped(dataset, opts, local, tmp_path, monkeypatch):
    from specmon import results_table

    out = tmp_path / "results"
    real = results_table.ResultsTable

    def stopping(path, info, part_rows=results_table.PART_ROWS):
        return _StoppingTable(real(path, info, part_rows=4), after=23)

    monkeypatch.setattr(api, "ResultsTable", stopping)
    with pytest.raises(_Stop):
        api.check_dataset([str(dataset)], opts, results=out, jobs=1)
    monkeypatch.undo()
    done = len(read_results(out, "flights"))
    assert 0 < done < 40  # parts of four approaches each were written before the stop
    res = api.check_dataset([str(dataset)], opts, results=out, jobs=1)
    assert res.progress.skipped == done
    assert len(res.flights_table) == 40
    pd.testing.assert_frame_equal(_by_flight(res.approaches), _by_flight(local.approaches), check_dtype=False)


def test_resume_refuses_other_options(dataset, local):
    with pytest.raises(InputError, match="another run"):
        api.check_dataset([str(dataset)], api.options(aircraft="B738"), results=local.path, jobs=1)


def test_an_approaches_part_without_its_flights_part_is_dropped(local, tmp_path):
    import shutil

    from specmon.results_table import ResultsTable, RunInfo, run_info

    copy = tmp_path / "r"
    shutil.copytree(local.path, copy)
    parts = sorted((copy / "flights").glob("part-*.parquet"))
    parts[-1].unlink()  # the run stopped after writing the approaches, before the flights
    info = run_info(copy)
    ResultsTable(copy, RunInfo(info["spec"], info["spec_ids"], info["options"], info["sources"], info["version"]))
    assert not (copy / "approaches" / parts[-1].name).exists()


def _traces_alive() -> int:
    import gc

    from specmon.trace import Trace

    gc.collect()
    return sum(isinstance(o, Trace) for o in gc.get_objects())


def _flights_held(dask_worker) -> int:
    """Flights alive in a Dask worker's process, and data it keeps (run there by ``client.run``)."""
    return _traces_alive() + len(dask_worker.data)


def test_dask_local_cluster_gives_the_local_results(dataset, opts, local):
    distributed = pytest.importorskip("distributed")  # a dependency: installed with specmon
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                                  silence_logs=40) as cluster, distributed.Client(cluster) as client:
        res = api.check_dataset([str(dataset)], opts, scheduler=client, batch_flights=8)
        # the scheduler (in this process) and the client keep their recent messages: the
        # flights must not be in them, or a long run holds thousands (2.3 GB at 100,000)
        assert _traces_alive() == 0
        # nor in the workers once the run is over: each task's flights were scattered to it, and
        # released with the task (the release reaches the workers a moment later)
        deadline = time.monotonic() + 10
        while (held := client.run(_flights_held)) and any(held.values()) and time.monotonic() < deadline:
            time.sleep(0.2)
        assert not any(held.values()), held
    pd.testing.assert_frame_equal(res.approaches.drop(columns=["file"]), local.approaches.drop(columns=["file"]),
                                  check_dtype=False)


def test_cli_dataset_run_and_stats(dataset, tmp_path, capsys):
    from specmon.cli import main

    out = tmp_path / "res"
    rc = main(["check", str(dataset / "day=*" / "*.parquet"), "--aircraft", "A320", "--results", str(out),
               "--jobs", "1"])
    text = capsys.readouterr().out
    assert rc == 1  # violated approaches
    assert "40 flights cut from the stream" in text and "unstable rate" in text
    assert main(["check", str(dataset), "--results", str(out), "--json", "x.json"]) == 2
    assert "results table" in capsys.readouterr().err


# --- the cutter ---------------------------------------------------------------------------------
def _batch(t, icao, ground=None, watermark=np.inf) -> Batch:
    t = np.asarray(t, float)
    n = len(t)
    cols = {S.TIME: t, S.LAT: np.full(n, 49.0), S.LON: np.linspace(2.0, 2.1, n), S.ALT: np.full(n, 300.0),
            S.LINE: np.arange(1, n + 1)}
    if ground is not None:
        cols[S.ONGROUND] = np.asarray(ground, bool)
    return Batch(cols, {"icao24": np.asarray(icao, object), "callsign": np.full(n, "AFR1 ", object)}, 0, watermark)


def test_results_kept_in_memory_in_chunks_equal_the_results_table(dataset, opts, local, monkeypatch):
    """Without --results the rows are held as typed frames of a few rows each: put together,
    they are the results table written to disk, column for column and dtype for dtype."""
    from specmon import results_table

    monkeypatch.setattr(results_table.MemorySink.__init__, "__defaults__", (7,))  # chunks of 7 rows
    held = api.check_dataset([str(dataset)], opts, jobs=1)
    assert len(held.approaches) > 7 and len(held.flights_table) > 7
    pd.testing.assert_frame_equal(held.approaches, local.approaches)
    pd.testing.assert_frame_equal(held.flights_table, local.flights_table)


def test_cutter_splits_at_gaps_and_long_ground_stays():
    t = np.concatenate([np.arange(0, 100), np.arange(2000, 2100), np.arange(2100, 2100 + GROUND_STAY_S + 300),
                        np.arange(2100 + GROUND_STAY_S + 300, 2100 + GROUND_STAY_S + 400)])
    ground = np.concatenate([np.zeros(200, bool), np.ones(int(GROUND_STAY_S) + 300, bool), np.zeros(100, bool)])
    cut = FlightCutter(["f"])
    flights = cut.feed(_batch(t, ["abc"] * len(t), ground)) + cut.finish()
    # the gap, then the landing with 10 min on the ground, a pure-ground piece dropped... the
    # rest taxis out and takes off again
    starts = [f.data[S.TIME].iloc[0] for f in flights]
    assert starts[:2] == [0, 2000]
    assert flights[1].data[S.TIME].iloc[-1] == 2100 + GROUND_STAY_S
    assert all(f.aircraft == {"icao24": "abc", "callsign": "AFR1"} for f in flights)
    assert flights[0].meta["flight_id"] == "abc-0"


def test_cutter_keeps_open_flights_until_the_watermark_passes():
    cut = FlightCutter(["f"])
    assert cut.feed(_batch([0, 1, 2], ["a", "b", "a"], watermark=10)) == []
    out = cut.feed(_batch([5000, 5001], ["c", "c"], watermark=5000))
    assert sorted(f.aircraft["icao24"] for f in out) == ["a"]  # b has one sample: dropped, counted
    assert cut.dropped["a single sample"] == 1


def test_cutter_refuses_rows_out_of_time_order():
    cut = FlightCutter(["states.csv"])
    cut.feed(_batch([0, 1, 2], ["a"] * 3, watermark=5000))
    with pytest.raises(InputError, match=r"states.csv:line 1: rows out of time order"):
        cut.feed(_batch([3, 4], ["a", "a"], watermark=5000))


def test_a_csv_followed_by_nul_bytes_is_read_as_far_as_it_is_text(flights, opts, tmp_path):
    path = tmp_path / "states.csv"
    part = flights[flights["icao24"].isin(sorted(flights["icao24"].unique())[:3])].copy()
    part["timestamp"] = part["timestamp"].dt.strftime("%Y-%m-%dT%H:%M:%SZ")
    part.to_csv(path, index=False)
    with open(path, "ab") as fh:
        fh.write(b"\x00" * (8 << 20))
    res = api.check_dataset([str(path)], opts, jobs=1)
    assert len(res.flights_table) == 3
    size = path.stat().st_size
    assert any(f"{8 << 20} bytes of 0x00 padding at the end (bytes {size - (8 << 20)}-{size - 1})" in f
               and "not read" in f for f in res.findings)


@pytest.mark.parametrize("where", ["middle", "end"])
def test_binary_data_in_a_streamed_csv_is_an_error_naming_its_byte_and_line(flights, opts, tmp_path, where):
    """Garbage that is not padding (a NUL among random bytes) is not taken for the end of the
    data: what follows it would be dropped without a word.  The per-file reader says the same."""
    path = tmp_path / "states.csv"
    part = flights[flights["icao24"].isin(sorted(flights["icao24"].unique())[:3])].copy()
    part["timestamp"] = part["timestamp"].dt.strftime("%Y-%m-%dT%H:%M:%SZ")
    text = part.to_csv(index=False).encode()
    lines = text.split(b"\n")
    cut = len(lines) // 2 if where == "middle" else len(lines) - 1
    head = b"\n".join(lines[:cut]) + b"\n"
    garbage = bytes(np.random.default_rng(3).integers(1, 256, 4096, dtype=np.uint8)) + b"\x00" + b"\x07" * 100
    path.write_bytes(head + garbage + (b"\n" + b"\n".join(lines[cut:]) if where == "middle" else b""))
    with pytest.raises(InputError) as err:
        api.check_dataset([str(path)], opts, jobs=1)
    line = head.count(b"\n") + 1 + garbage[:4096].count(b"\n")
    assert err.value.one_line() == f"{path}:line {line}: binary data (a NUL byte) at byte {len(head) + 4096}"


def test_a_flight_without_its_own_datum_is_judged_once_at_the_windows_it_reports(opts):
    """A fleet flight none of whose approaches fixes its datum waits for its neighbours before
    it is judged (once); what the lending looks at, its approaches' window starts and datums,
    is found without judging them and equals what judging them gives, for every real OpenSky
    landing and for the same tracks given a runway, an aircraft or a QNH."""
    from dataclasses import replace

    from specmon.adapters import read_tracks
    from specmon.checker import judge_prepared, prepare, unresolved_approaches

    waiting = 0
    for path in sorted((ROOT.parent / "shared" / "flights" / "opensky").glob("*.csv")):
        for trace in read_tracks(path):
            trace = trace.with_(meta=dict(trace.meta, adsb=True))
            for o in (opts, replace(opts, qnh_hpa=1013.25), replace(opts, from_x=2000.0)):
                try:
                    prepared = prepare(trace, o)
                except InputError:
                    continue
                found = unresolved_approaches(prepared, o)
                try:
                    judged = judge_prepared(prepared, o).approaches
                except InputError:
                    assert found is None, path.name
                    continue
                if found is None:  # some approach fixes its datum (or none is judged): judged at once
                    assert any(a.datum.resolved for a in judged), path.name
                    continue
                waiting += 1
                assert [(a.runway.name, a.datum, a.t_start) for a in found] == \
                    [(a.runway.name, a.datum, a.window.t_start) for a in judged], path.name
    assert waiting >= 10  # most real tracks end before touchdown: their datum is lent


def test_a_deferred_flight_crosses_processes_sealed(opts):
    """A deferred flight's prepared track goes from a worker to the parent and back pickled
    once: the parent holds its bytes (never the track), and the worker that opens them judges
    it as the first worker would have."""
    import pickle

    from specmon.adapters import read_tracks
    from specmon.fleet import judge_flights

    deferred = []
    for path in sorted((ROOT.parent / "shared" / "flights" / "opensky").glob("*.csv")):
        for trace in read_tracks(path):
            j = judge_flights([trace.with_(meta=dict(trace.meta, adsb=True))], opts)[0]
            if j.deferred:
                deferred.append(j)
    assert len(deferred) >= 5
    for j in deferred:
        in_parent = pickle.loads(pickle.dumps(j))  # worker -> parent
        assert in_parent.prepared._obj is None and isinstance(in_parent.prepared._bytes, bytes)
        in_worker = pickle.loads(pickle.dumps(in_parent.prepared))  # parent -> worker
        assert in_worker._bytes == in_parent.prepared._bytes
        [again] = judge_flights([in_worker], opts)
        [here] = judge_flights([j.prepared], opts)  # never pickled: one process
        assert pd.DataFrame(again.approaches).equals(pd.DataFrame(here.approaches))  # NaN where NaN
        assert pd.Series(again.flight).equals(pd.Series(here.flight))
        assert again.approaches and not again.deferred


@pytest.mark.parametrize("block", [5, 64, 16 << 20])
@pytest.mark.parametrize("gz", [False, True], ids=["plain", "gzip"])
def test_csv_rows_keep_their_lines_across_blank_lines(tmp_path, block, gz):
    """pyarrow skips blank lines; every data row still knows its own line of the file, also
    where a blank line straddles the reader's blocks, in a gzip file, and with CRLF endings."""
    import gzip

    from specmon.adapters.dataset import CsvLines

    rng = np.random.default_rng(5)
    text, truth = [b"time,icao24,lat"], []
    for i in range(300):
        for _ in range(int(rng.integers(0, 3)) if rng.random() < 0.2 else 0):
            text.append(b"" if rng.random() < 0.5 else b"\r")
        text.append(b"%d,abc,1.0" % i)
        truth.append(len(text))  # 1-based line of this row
    data = b"\n".join(text) + b"\n\n"
    path = tmp_path / ("s.csv.gz" if gz else "s.csv")
    path.write_bytes(gzip.compress(data) if gz else data)
    numbering = CsvLines(str(path), None if gz else len(data), block=block)
    got = np.concatenate([numbering.of_rows(first, 37) for first in range(0, 300, 37)])[:300]
    assert got.tolist() == truth


def test_a_bad_value_after_blank_lines_names_its_own_line(flights, opts, tmp_path):
    path = tmp_path / "states.csv"
    part = flights[flights["icao24"].isin(sorted(flights["icao24"].unique())[:3])].copy()
    part["timestamp"] = part["timestamp"].dt.strftime("%Y-%m-%dT%H:%M:%SZ")
    lines = part.to_csv(index=False).splitlines()
    bad = len(lines) * 2 // 3
    cells = lines[bad].split(",")
    column = list(part.columns).index("altitude")
    cells[column] = "12O0"
    lines[bad] = ",".join(cells)
    lines[10:10] = ["", ""]  # two blank lines before it (pyarrow skips them)
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(InputError) as err:
        api.check_dataset([str(path)], opts, jobs=1)
    assert f"{path}:line {bad + 3}:" in err.value.one_line() and "12O0" in err.value.one_line()
