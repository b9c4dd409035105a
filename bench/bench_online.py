"""Online monitor cost per sample: specmon against rtamt's and stlrom's online monitors.

    .venv/bin/python bench/bench_online.py
    .venv/bin/python bench/bench_online.py --lengths 1000,100000 --repeat 5
    .venv/bin/python bench/bench_online.py --baseline fff0a7d --rounds 5   # this tree against a commit's

* specmon: ``OnlineMonitor.update(sample)`` — per sample the margins of the five
  specifications, the robustness interval [lower, upper] of Φ and of each Φi, the verdicts
  and their changes — over traces of 10³ and 10⁵ samples (the cost must not grow), on
  complete data and with unknown values (NaN in 5 % of the samples and a gap every 500);
* rtamt: its discrete-time online monitor on the past-time formula equivalent to what the
  online until computes, once((h ≤ h_f) ∧ prev historically(Φ1 ∧ … ∧ Φ5)) — the running
  lower bound of Φ; rtamt cannot monitor the unbounded until itself; its output is checked
  equal to specmon's lower bound at every sample;
* stlrom: ``get_online_rob`` after each ``add_sample``; it re-evaluates its whole buffer, so
  its cost per sample grows with the trace (shown at a few lengths), and its interval for the
  until collapses to a point before the end of the approach, where specmon's stays open.

``--baseline COMMIT`` times specmon's rows with this tree and with COMMIT's ``specmon/`` (from
``git archive``), each in a fresh process, alternating round by round in the same run, so that
both see the same machine load; it prints the best of the rounds for each and their ratio.
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
from pathlib import Path

import numpy as np

import json
import os
import subprocess
import tempfile

ROOT = Path(__file__).resolve().parent.parent
# SPECMON_BENCH_TREE: a folder holding another commit's specmon/ (--baseline runs it so)
sys.path.insert(0, os.environ.get("SPECMON_BENCH_TREE") or str(ROOT))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_offline import FRAME, PAPER, VALUES, conj_text, stlrom_text, synthetic  # noqa: E402

from specmon import signals as S  # noqa: E402
from specmon.online import OnlineMonitor  # noqa: E402


def samples(n: int, unknown: bool = False, seed: int = 0) -> list[dict]:
    cols = synthetic(n, seed)
    rows = np.column_stack([np.arange(n, dtype=float)] + [cols[k] for k in FRAME]).tolist()
    names = (S.TIME,) + FRAME
    out = [dict(zip(names, r)) for r in rows]
    if unknown:
        rng = np.random.default_rng(seed + 1)
        for i in np.flatnonzero(rng.random(n) < 0.05):
            out[i][FRAME[int(rng.integers(0, len(FRAME)))]] = math.nan
    return out


def time_specmon(rows: list[dict], gaps_every: int = 0, chunk: int = 1000) -> tuple[float, object]:
    """µs per update.  The samples are handed over in chunks that were just copied, as a live
    source hands over a dict it has just built: what is timed is the monitor, not the memory
    latency of reading 10⁵ dicts built long before."""
    mon = OnlineMonitor(PAPER, VALUES)
    update = mon.update
    total = 0.0
    for a in range(0, len(rows), chunk):
        part = [dict(r) for r in rows[a:a + chunk]]  # fresh, in the cache (not timed)
        if gaps_every:
            t0 = time.perf_counter()
            for i, r in enumerate(part, a):
                update(r)
                if i % gaps_every == gaps_every - 1:
                    mon.mark_gap()
            total += time.perf_counter() - t0
        else:
            t0 = time.perf_counter()
            for r in part:
                update(r)
            total += time.perf_counter() - t0
    return total / len(rows) * 1e6, mon


def rtamt_online():
    import rtamt

    spec = rtamt.StlDiscreteTimeSpecification()
    for name in FRAME:
        spec.declare_var(name, "float")
    f = PAPER.formula
    conj = conj_text(lambda e: e.bind(VALUES).rtamt())
    spec.spec = f"once(({f.signal} <= {f.upper.bind(VALUES).rtamt()}) and (prev (historically ({conj}))))"
    spec.parse()
    return spec


def time_rtamt(rows: list[dict]) -> tuple[float, list[float]]:
    spec = rtamt_online()
    feeds = [(i, [(k, r[k]) for k in FRAME]) for i, r in enumerate(rows)]
    out = []
    t0 = time.perf_counter()
    for i, vals in feeds:
        out.append(spec.update(i, vals))
    return (time.perf_counter() - t0) / len(rows) * 1e6, out


def time_stlrom(rows: list[dict]) -> tuple[float, list]:
    import stlrom

    drv = stlrom.STLDriver()
    drv.set_interpol("PREVIOUS")
    drv.parse_string(stlrom_text(10.0 * len(rows)))
    data = [[r[S.TIME]] + [r[k] for k in FRAME] for r in rows]
    drv.add_sample(data[0])  # get_online_rob with a single sample crashes stlrom 0.3.0 (segfault)
    out = [[math.nan] * 3]
    t0 = time.perf_counter()
    for d in data[1:]:
        drv.add_sample(d)
        out.append(drv.get_online_rob("phi", 0.0))
    return (time.perf_counter() - t0) / (len(rows) - 1) * 1e6, out


def many(rows: list[dict], run, work: int):
    """A short trace is monitored again by fresh monitors until ``work`` samples are done, so
    that short and long traces are timed over the same amount of work (and of machine noise)."""
    times, mon = [], None
    for _ in range(max(1, work // len(rows))):
        us, mon = run(rows)
        times.append(us)
    return statistics.fmean(times), mon


def best(fn, repeat):
    runs = [fn() for _ in range(repeat)]
    times = [r[0] for r in runs]
    return min(times), runs[0][1], times


def spread(ts):
    return (max(ts) / min(ts) - 1) * 100 if len(ts) > 1 else float("nan")


def specmon_rows(lengths: list[int], repeat: int) -> dict[str, float]:
    """specmon's µs per sample, complete and with unknowns, at each length (best of ``repeat``)."""
    work, out = max(lengths), {}
    for n in lengths:
        rows = samples(n)
        out[f"complete {n}"] = best(lambda: many(rows, lambda r: time_specmon(r), work), repeat)[0]
        rows = samples(n, unknown=True)
        out[f"unknown {n}"] = best(lambda: many(rows, lambda r: time_specmon(r, gaps_every=500), work), repeat)[0]
    return out


def against_baseline(commit: str, lengths: list[int], rounds: int) -> int:
    """This tree against ``commit``'s specmon/, alternating fresh processes round by round."""
    with tempfile.TemporaryDirectory() as tmp:
        archive = subprocess.run(["git", "-C", str(ROOT), "archive", commit, "specmon"], capture_output=True, check=True)
        subprocess.run(["tar", "-x", "-C", tmp], input=archive.stdout, check=True)
        head = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"], capture_output=True,
                              text=True).stdout.strip()
        results: dict[str, list[dict]] = {"baseline": [], "this tree": []}
        for _ in range(rounds):
            for name, tree in (("baseline", tmp), ("this tree", "")):
                env = dict(os.environ, SPECMON_BENCH_TREE=tree)
                run = subprocess.run([sys.executable, __file__, "--specmon-only", "--lengths",
                                      ",".join(map(str, lengths))], env=env, capture_output=True, text=True, check=True)
                results[name].append(json.loads(run.stdout.strip().splitlines()[-1]))
    print(f"specmon OnlineMonitor.update, µs per sample: best of {rounds} rounds, each a fresh process, the two "
          f"trees alternating (baseline {commit}, this tree {head} with its working changes)")
    print(f"{'case':24} {'baseline':>10} {'this tree':>10} {'ratio':>7}")
    worst = 0.0
    for case in results["baseline"][0]:
        b = min(r[case] for r in results["baseline"])
        t = min(r[case] for r in results["this tree"])
        worst = max(worst, t / b)
        print(f"{case:24} {b:>10.2f} {t:>10.2f} {t / b:>7.2f}")
    print(f"largest ratio this tree / baseline: {worst:.2f} ({'no slowdown' if worst <= 1.05 else 'SLOWER'} "
          f"within 5 %)")
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--lengths", default="1000,100000")
    ap.add_argument("--rtamt-length", type=int, default=10000)
    ap.add_argument("--stlrom-lengths", default="250,1000,2000")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--baseline", metavar="COMMIT", help="time specmon against COMMIT's specmon/, alternating")
    ap.add_argument("--rounds", type=int, default=5, help="rounds of --baseline (default 5)")
    ap.add_argument("--specmon-only", action="store_true", help=argparse.SUPPRESS)  # one round of --baseline
    args = ap.parse_args(argv)
    lengths = [int(float(s)) for s in args.lengths.split(",")]
    if args.specmon_only:
        print(json.dumps(specmon_rows(lengths, 1)))
        return 0
    if args.baseline:
        return against_baseline(args.baseline, lengths, args.rounds)
    work = max(lengths)

    print(f"Online monitoring, µs per sample (best of {args.repeat}; spread = slowest/fastest - 1; a short "
          f"trace is run by fresh monitors until {work} samples are done, the same work as the longest)")
    print(f"{'monitor':58} {'samples':>8} {'µs/sample':>10} {'spread':>7}")
    sm = {}
    for n in lengths:
        rows = samples(n)
        us, mon, ts = best(lambda: many(rows, lambda r: time_specmon(r), work), args.repeat)
        sm[n] = us
        print(f"{'specmon, 5 specs + Φ, margins & intervals, complete data':58} {n:>8} {us:>10.2f} {spread(ts):>6.0f}%")
    n = max(lengths)
    if n >= 20_000:  # constant cost within one run: the first tenth of the samples against the last
        rows = samples(n)
        firsts, lasts = [], []
        for _ in range(args.repeat):
            mon = OnlineMonitor(PAPER, VALUES)
            update = mon.update
            spent = []
            for a in range(0, n, 1000):
                part = [dict(r) for r in rows[a:a + 1000]]
                t0 = time.perf_counter()
                for r in part:
                    update(r)
                spent.append(time.perf_counter() - t0)
            m = len(spent) // 10
            firsts.append(sum(spent[:m]) / (m * 1000) * 1e6)
            lasts.append(sum(spent[-m:]) / (m * 1000) * 1e6)
        print(f"{'  same run: first 10 % of the samples':58} {n // 10:>8} {min(firsts):>10.2f}")
        print(f"{'  same run: last 10 % of the samples':58} {n // 10:>8} {min(lasts):>10.2f}")
    for n in lengths:
        rows = samples(n, unknown=True)
        us, mon, ts = best(lambda: many(rows, lambda r: time_specmon(r, gaps_every=500), work), args.repeat)
        print(f"{'specmon, same, 5 % unknown values and a gap every 500':58} {n:>8} {us:>10.2f} {spread(ts):>6.0f}%")

    # why compiled Python: the same five margins with numpy, one sample at a time
    from specmon.monitor import spec_margins

    rows = samples(2000)
    t0 = time.perf_counter()
    for r in rows:
        cols = {k: np.array([r[k]]) for k in FRAME}
        for sp in PAPER.specs:
            spec_margins(sp, cols, VALUES)
    us_np = (time.perf_counter() - t0) / len(rows) * 1e6
    print(f"{'  (the five margins alone with numpy, one sample at a time)':58} {len(rows):>8} {us_np:>10.2f}")

    n_rt = args.rtamt_length
    rows = samples(n_rt)
    us_rt, rt_out, ts = best(lambda: time_rtamt(rows), 1)
    mon = OnlineMonitor(PAPER, VALUES)
    lowers = [mon.update(r).interval("phi")[0] for r in rows]
    same = all(a == b for a, b in zip(rt_out, lowers))
    print(f"{'rtamt online, once((h ≤ h_f) ∧ prev historically(Φ1..Φ5))':58} {n_rt:>8} {us_rt:>10.2f} {'':>7}  "
          f"output {'==' if same else '!='} specmon's lower bound of Φ at every sample")

    st_runs = {}
    for n in [int(s) for s in args.stlrom_lengths.split(",")]:
        rows = samples(n)
        us_st, st_out, ts = best(lambda: time_stlrom(rows), 1)
        st_runs[n] = (rows, st_out)
        print(f"{'stlrom get_online_rob after each sample (whole buffer)':58} {n:>8} {us_st:>10.2f}")

    n_small, n_big = min(sm), max(sm)
    print(f"\nspecmon: {sm[n_small]:.2f} µs/sample at {n_small} samples, {sm[n_big]:.2f} at {n_big} "
          f"(ratio {sm[n_big] / sm[n_small]:.2f}); target < 3 µs: {'met' if max(sm.values()) < 3 else 'NOT met'}; "
          f"{us_rt / sm[n_big]:.0f}× faster than rtamt online")

    # the interval before the end of the approach: specmon's stays open, stlrom's is a point
    n = max(st_runs)
    rows, st_out = st_runs[n]
    mon = OnlineMonitor(PAPER, VALUES)
    mid = n // 2
    for i, r in enumerate(rows):
        status = mon.update(r)
        if i == mid:
            lo, hi = status.interval("phi")
            break
    rob, st_lo, st_hi = st_out[mid]
    print(f"Φ's robustness interval after sample {mid} of {n} (h = {rows[mid][S.H]:.0f} m, the future unknown): "
          f"specmon [{lo:.3f}, {hi:.3f}] ({status.status('phi')}); stlrom [{st_lo:.3f}, {st_hi:.3f}] "
          f"(robustness {rob:.3f}: {'a point' if st_lo == st_hi else 'an interval'})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
