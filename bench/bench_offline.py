"""Offline monitor speed: specmon against rtamt and stlrom on the same traces, and a fleet batch.

    .venv/bin/python bench/bench_offline.py                 # 10^4, 10^5, 10^6 samples + 1000 flights
    .venv/bin/python bench/bench_offline.py --sizes 10000 --fleet 0

Part 1, per trace length: samples per second of

* specmon: ``monitor.evaluate`` on a Window — the verdicts of Φ and of the five Φi, each with
  its robustness interval, worst normalised margin and first violation; and "(all read)" the
  same with every verdict's per-sample margins, normalised margins, envelopes and violation
  intervals read too (what the HTML report does; they are computed when first read);
* rtamt: its discrete-time offline monitor on Φ = (Φ1 ∧ … ∧ Φ5) U (h ≤ h_f), the same folded
  expressions as text (``BoundExpression.rtamt()``); parsing not timed;
* stlrom (Breach's C++ monitor): samples added from Python, then Φ's robustness at t = 0,
  piecewise-constant ("PREVIOUS") interpolation, ``until_[0, T]`` with T past the trace's end
  (stlrom has no unbounded until); parsing not timed;

and checks that the three give the same robustness of Φ: rtamt's equals specmon's exactly;
stlrom's equals specmon's ``until_robustness`` under stlrom's conventions (its signal ends at
the last sample's time, so the last sample drops out, and its until is non-strict:
max_k min(ψ_k, φ_k, min_{j<k} φ_j)).

Part 2: a batch of flights synthesised from the real OpenSky files (each copied with its time
shifted by whole hours and its track shifted sideways by a few metres), written as files and
judged by the whole pipeline (``specmon check DIR``: read, clean, detect the runway, fix the
datum, window, monitor, fleet datum lending), on all cores.
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from specmon import signals as S  # noqa: E402
from specmon.monitor import Window, evaluate, spec_margins, until_robustness  # noqa: E402
from specmon.spec import load_spec  # noqa: E402
from specmon.trace import Trace  # noqa: E402

PAPER = load_spec("paper")
VALUES = PAPER.values({"V_so": 39.5})  # about a C172's 77 kt approach speed / 1.3 scaled up; any value serves
FRAME = (S.X, S.Y, S.H, S.U, S.V, S.W)
OPENSKY = ROOT.parent / "shared" / "flights" / "opensky"


def synthetic(n: int, seed: int = 0) -> dict[str, np.ndarray]:
    """An approach-like trace: on the 3° path with random-walk deviations, h ≤ h_f at the end only."""
    rng = np.random.default_rng(seed)
    walk = lambda s: np.cumsum(rng.normal(0, s, n)) / math.sqrt(n) * 30  # noqa: E731
    x = np.linspace(30_000.0, -350.0, n)
    h = np.maximum((x + 304.8) * math.tan(math.radians(3.0)), 2.0) + walk(1.0) * 3
    h[-3:] = 1.0  # reach h ≤ h_f only at the very end: the until must look at every sample
    return {S.X: x, S.Y: walk(1.0) * 5, S.H: h, S.U: 1.3 * 39.5 + 1.0 + walk(1.0), S.V: walk(0.1) * 0.1,
            S.W: 2.7 + walk(0.1) * 0.3}


def window_of(cols: dict[str, np.ndarray]) -> Window:
    n = len(cols[S.X])
    df = pd.DataFrame({S.TIME: np.arange(n, dtype=float), **cols})
    return Window(Trace(df), np.zeros(n, bool), False)


def batches(fn, repeat: int, min_s: float) -> tuple[float, object, list[float]]:
    """Seconds per call: ``repeat`` batches, each of as many calls as fill ``min_s`` seconds
    (at least one), the mean call of each batch; the best batch is reported.  Every engine is
    thus timed over about the same wall time, i.e. under the same load of a shared machine,
    instead of a fast one catching a quiet millisecond that a slow one cannot."""
    means, out = [], None
    for _ in range(repeat):
        calls, t0 = 0, time.perf_counter()
        while True:
            out = fn()
            calls += 1
            elapsed = time.perf_counter() - t0
            if elapsed >= min_s:
                break
        means.append(elapsed / calls)
    return min(means), out, means


# --- specmon --------------------------------------------------------------------------------
def run_specmon(window: Window):
    verdicts = evaluate(window, PAPER, VALUES)
    return verdicts[0].robustness


def run_specmon_all_read(window: Window):
    """The verdicts, then everything a report reads of them."""
    verdicts = evaluate(window, PAPER, VALUES)
    for v in verdicts:
        v.margin, v.normalised_margin, v.envelope, list(v.intervals)
    return verdicts[0].robustness


# --- rtamt ----------------------------------------------------------------------------------
def conj_text(expr, sig=lambda s: s) -> str:
    parts = []
    for sp in PAPER.specs:
        for b in sp.bounds:
            if b.lower is not None:
                parts.append(f"({sig(b.signal)} >= {expr(b.lower)})")
            if b.upper is not None:
                parts.append(f"({sig(b.signal)} <= {expr(b.upper)})")
    return " and ".join(parts)


def rtamt_monitor():
    import rtamt

    mon = rtamt.StlDiscreteTimeOfflineSpecification()
    for name in FRAME:
        mon.declare_var(name, "float")
    f = PAPER.formula
    mon.spec = f"({conj_text(lambda e: e.bind(VALUES).rtamt())}) until ({f.signal} <= {f.upper.bind(VALUES).rtamt()})"
    mon.parse()
    return mon


def run_rtamt(mon, cols: dict[str, np.ndarray]):
    n = len(cols[S.X])
    dataset = {"time": list(range(n)), **{k: cols[k].tolist() for k in FRAME}}
    return mon.evaluate(dataset)[0][1]


# --- stlrom ---------------------------------------------------------------------------------
def stlrom_text(horizon: float) -> str:
    import re

    def expr(e):  # stlrom writes a signal's value as x[t]
        return re.sub(r"\b([xyhuvw])\b", r"\1[t]", e.bind(VALUES).rtamt())

    f = PAPER.formula
    return "\n".join([
        "signal x, y, h, u, v, w",
        f"conj := {conj_text(expr, lambda s: s + '[t]')}",
        f"reach := h[t] <= {f.upper.bind(VALUES).rtamt()}",
        f"phi := conj until_[0, {horizon:.0f}] reach",
    ]) + "\n"


def run_stlrom(cols: dict[str, np.ndarray]):
    import stlrom

    n = len(cols[S.X])
    drv = stlrom.STLDriver()
    drv.set_interpol("PREVIOUS")  # piecewise-constant signals: the discrete-time semantics
    if not drv.parse_string(stlrom_text(10.0 * n)):
        raise RuntimeError("stlrom did not parse the formula")
    rows = np.column_stack([np.arange(n, dtype=float)] + [cols[k] for k in FRAME]).tolist()
    t0 = time.perf_counter()
    add = drv.add_sample
    for r in rows:
        add(r)
    t1 = time.perf_counter()
    rob = drv.get_monitor("phi").eval_rob(0.0)
    t2 = time.perf_counter()
    return rob, t1 - t0, t2 - t1


def stlrom_convention(cols: dict[str, np.ndarray]) -> float:
    """specmon's margins under stlrom's conventions: last sample dropped, non-strict until."""
    conj = np.full(len(cols[S.X]), np.inf)
    for sp in PAPER.specs:
        conj = np.minimum(conj, spec_margins(sp, cols, VALUES)[0])
    psi = VALUES["h_f"] - cols[S.H]
    return until_robustness(conj[:-1], np.minimum(psi, conj)[:-1])


def part1(sizes: list[int], repeat: int, min_s: float) -> None:
    import rtamt  # noqa: F401  (import time not counted)
    import stlrom  # noqa: F401

    rt_mon = rtamt_monitor()
    print(f"Part 1: offline robustness of Φ on the same synthetic traces (best of {repeat} batches of "
          f"≥ {min_s:g} s each; spread = slowest/fastest batch - 1)")
    hdr = (f"{'samples':>9} | {'specmon':>12} {'spread':>6} {'(all read)':>12} | {'rtamt':>10} {'spread':>6} | "
           f"{'stlrom':>10} {'(eval)':>10} | {'×rtamt':>7} {'×stlrom':>8} | robustness identical")
    print(hdr)
    print("-" * len(hdr))
    for n in sizes:
        cols = synthetic(n)
        win = window_of(cols)
        t_sm, r_sm, ts_sm = batches(lambda: run_specmon(win), repeat, min_s)
        t_all, r_all, _ = batches(lambda: run_specmon_all_read(win), repeat, min_s)
        rt_repeat = repeat if n <= 100_000 else 1  # one rtamt run on 10⁶ samples takes most of a minute
        t_rt, r_rt, ts_rt = batches(lambda: run_rtamt(rt_mon, cols), rt_repeat, min_s)
        st = []
        t_st, r_st, ts_st = batches(lambda: st.append(run_stlrom(cols)) or st[-1][0], rt_repeat, min_s)
        # stlrom timed as adding the samples + evaluating (not its parser), mean over all its runs
        t_st_eval = statistics.fmean(b for _, _, b in st)
        t_st = statistics.fmean(a + b for _, a, b in st)
        same_rt = r_sm == r_rt == r_all
        same_st = r_st == stlrom_convention(cols)
        spread = lambda ts: (max(ts) / min(ts) - 1) * 100 if len(ts) > 1 else float("nan")  # noqa: E731
        print(f"{n:>9} | {n / t_sm:>10,.0f}/s {spread(ts_sm):>5.0f}% {n / t_all:>10,.0f}/s | "
              f"{n / t_rt:>8,.0f}/s {spread(ts_rt):>5.0f}% | "
              f"{n / t_st:>8,.0f}/s {n / t_st_eval:>8,.0f}/s | {t_rt / t_sm:>6.0f}× {t_st / t_sm:>7.0f}× | "
              f"rtamt {'==' if same_rt else '!='} specmon ({r_sm:.6g}); "
              f"stlrom {'==' if same_st else '!='} specmon's margins under its conventions ({r_st:.6g})")
    print("specmon: the six verdicts (robustness interval, worst normalised margin, first violation); "
          "(all read): and their per-sample margins,\nnormalised margins, envelopes and violation intervals "
          "read too; rtamt/stlrom: Φ's robustness only. The ratios are against specmon's first column.\n"
          "stlrom (total) includes adding the samples from Python; (eval) is its C++ evaluation alone.")


# --- part 2: a fleet batch ------------------------------------------------------------------
def synthesise_fleet(out: Path, count: int, seed: int = 1) -> list[Path]:
    """``count`` OpenSky files from the real ones: time shifted by whole hours, track by metres."""
    rng = np.random.default_rng(seed)
    sources = sorted(OPENSKY.glob("*.csv"))
    tables = [pd.read_csv(p) for p in sources]
    paths = []
    for k in range(count):
        i = k % len(sources)
        df = tables[i].copy()
        t = pd.to_datetime(df["timestamp"], utc=True) + pd.Timedelta(hours=int(rng.integers(1, 24 * 365)))
        df["timestamp"] = t.dt.strftime("%Y-%m-%dT%H:%M:%SZ")
        east, north = rng.uniform(-15, 15, 2)  # metres: keeps each track on its runway's centreline
        df["latitude"] = df["latitude"] + north / 111_320.0
        df["longitude"] = df["longitude"] + east / (111_320.0 * math.cos(math.radians(float(df["latitude"].mean()))))
        df["icao24"] = f"{k:06x}"
        df["callsign"] = f"{str(df['callsign'].iloc[0]).strip()[:4]}{k:04d}"
        p = out / f"{sources[i].stem}_{k:04d}.csv"
        df.to_csv(p, index=False)
        paths.append(p)
    return paths


def part2(count: int, jobs: int | None) -> None:
    from specmon.cli import main

    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        synthesise_fleet(Path(tmp), count)
        t_syn = time.perf_counter() - t0
        args = ["check", tmp, "--aircraft", "A320", "--quiet", "--json", str(Path(tmp) / "fleet.json")]
        if jobs:
            args += ["--jobs", str(jobs)]
        t0 = time.perf_counter()
        rc = main(args)
        t_run = time.perf_counter() - t0
        import json

        doc = json.loads((Path(tmp) / "fleet.json").read_text())
    flights = doc.get("flights", doc if isinstance(doc, list) else [])
    judged = sum(1 for f in flights if not f.get("error"))
    print(f"\nPart 2: {count} flights synthesised from the {len(list(OPENSKY.glob('*.csv')))} real OpenSky files "
          f"({t_syn:.1f} s to write), judged by `specmon check DIR` on {jobs or os.cpu_count()} cores: "
          f"{t_run:.1f} s ({count / t_run:.1f} flights/s, {t_run / count * 1000:.0f} ms each); "
          f"{judged} judged, {len(flights) - judged} with an error row (the real file that ends 4.5 km out); "
          f"exit code {rc}; target < 60 s: {'met' if t_run < 60 else 'NOT met'}")


def main_(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sizes", default="10000,100000,1000000", help="trace lengths, comma-separated")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--min-time", type=float, default=1.0, help="seconds per timing batch")
    ap.add_argument("--fleet", type=int, default=1000, help="flights in the batch (0: skip)")
    ap.add_argument("--jobs", type=int, default=None)
    args = ap.parse_args(argv)
    sizes = [int(float(s)) for s in args.sizes.split(",") if s]
    if sizes:
        part1(sizes, args.repeat, args.min_time)
    if args.fleet:
        part2(args.fleet, args.jobs)
    return 0


if __name__ == "__main__":
    sys.exit(main_())
