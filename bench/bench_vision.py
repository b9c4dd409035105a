"""Vision benchmark, before and after in the same run: the estimator's frames per second and
accuracy on fixed frames, whole vision-in-the-loop approaches (speed, Table 3, determinism),
the reference stack's cost, the 21 x 21 vision grid, and the error table under disturbances.

    python bench/bench_vision.py                    # reference vs this tree: frames, loop, stack
    python bench/bench_vision.py --repeat 3         # the loop part three times, interleaved
    python bench/bench_vision.py --grid             # + the 21 x 21 vision grid, timed (this tree)
    python bench/bench_vision.py --only frames
    python bench/bench_vision.py --only disturbances --out out/vision
    python bench/bench_vision.py --only loop --seeds 0,1,...,19 --reference-runs ref.json
                                                    # Table 3's 40 runs; the reference's kept in ref.json

The reference is commit ``fff0a7d`` (``--reference REV``), the code before the speed work
(issue 16).  Two ways to run it (``--reference-mode``):

* ``vision`` (default): this tree with the camera and vision estimator files (the list in
  ``REFERENCE_FILES``) as they were at the reference: the same loop, instruments and
  controllers on both sides, so that only the camera and the estimator differ;
* ``whole``: the whole reference commit, loop and all ("today's code" literally).

Until the loop itself changes after the reference, the two are the same code.  Each side
runs in its own fresh process (as a campaign's worker does), the reference from an exported
copy of the tree (``git archive``) put first on ``PYTHONPATH``; the two sides alternate, so
a change of the machine's load falls on both.  Speed is measured on one core
(``cv2.setNumThreads(1)``), CPU time beside wall time, with the load average.

Frames: the fixed pose sequences of :func:`specmon.sim.vision.synthetic.fixed_frames` from
800 m to -30 m at 20 frames per second (the ideal path; perturbed about it and further off
it, ``--phases`` draws of the perturbations' phases each), made by this tree and given to
both sides; rendered, and given to the estimator in order with the true distance as its
prediction and no barometer, the pose compared with the truth: the estimator alone,
independent of the loop.  The figures are pooled over the sequences; the reference's
standard error over its sequences says how much of a difference is the sequences' luck.  Loop: ``run_approach(Scenario(seed=s))`` with
``VisionStateSource(use_baro=...)`` for the seeds given, Table 3 per run and its mean.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if "SPECMON_BENCH_REFERENCE" not in os.environ:  # a reference worker imports its copy, not this tree
    sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

REFERENCE = "fff0a7d"
#: the files of the speed work: the renderer and the estimator (issue 16)
REFERENCE_FILES = ("sim/camera/__init__.py", "sim/camera/geometry.py", "sim/camera/markings.py",
                   "sim/camera/scene.py", "sim/vision/register.py", "sim/vision/features.py",
                   "sim/vision/references.py", "sim/vision/estimator.py", "sim/vision/localise.py",
                   "sim/vision/tracker.py", "sim/vision/pose.py", "sim/vision/synthetic.py")
STATES = ("x", "y", "h", "phi", "theta", "psi")

# ---- the worker: runs inside one code tree, prints JSON -----------------------------------
def _runway():
    from dataclasses import replace

    from specmon.sim.runner import Scenario, resolve_runway

    sc = Scenario()
    return replace(resolve_runway(sc.runway), tch_m=sc.tch_m, glidepath_deg=sc.gamma_deg)  # as run_approach


def work_frames(frames_file: str) -> dict:
    """The estimator alone on the fixed frame sets (poses from ``frames_file``): CPU time,
    and the error of every frame (NaN where it gave no pose)."""
    import cv2

    from specmon.sim.camera import Camera, Pose
    from specmon.sim.vision.estimator import VisionEstimator
    from specmon.sim.vision.references import cached_scene, cached_stack

    cv2.setNumThreads(1)
    runway, cam = _runway(), Camera()
    t0 = time.perf_counter()
    stack = cached_stack(runway, cam, 0)
    stack_s = time.perf_counter() - t0
    scene = cached_scene(runway, 0)
    out = {"stack_s": stack_s, "references": len(stack), "seqs": {}}
    with np.load(frames_file) as f:
        sets = {k[:-2]: (f[k[:-2] + "/t"], f[k[:-2] + "/p"]) for k in f.files if k.endswith("/t")}

    def errors(results, seq):
        return [list(np.abs(np.subtract(e.pose.as_tuple(), p.as_tuple()))) if e.valid else [float("nan")] * 6
                for e, (_, p) in zip(results, seq)]

    for name, (ts, ps) in sets.items():
        seq = [(float(t), Pose(*(float(v) for v in p))) for t, p in zip(ts, ps)]
        c0 = time.process_time()
        frames = [scene.render(cam, p) for _, p in seq]
        render_s = time.process_time() - c0
        est = VisionEstimator(stack, cam)
        est.reset(prior=seq[0][1])  # as at the hand-over in the loop: the first frames gated against it
        c0 = time.process_time()
        results = [est.process(img, t, None, x_hint=p.x) for (t, p), img in zip(seq, frames)]
        row = {"frames": len(seq), "estimate_s": time.process_time() - c0, "render_full_s": render_s,
               "errors": errors(results, seq)}
        del frames
        if hasattr(scene, "view"):  # this tree: frames rendered where the estimator reads them, as in the loop
            est.reset(prior=seq[0][1])
            c0 = time.process_time()
            results = [est.process(scene.view(cam, p), t, None, x_hint=p.x) for t, p in seq]
            row["render_and_estimate_s"] = time.process_time() - c0
            # a view's pixels differ from the whole frame's by up to a grey level, so its
            # estimates may too; the accuracy printed is the timed pass's (whole frames, as the
            # reference's), this one's beside it
            row["errors_views"] = errors(results, seq)
        out["seqs"][name] = row
    return out


def trace_digest(trace) -> str:
    d = trace.data
    return hashlib.sha256(pd.util.hash_pandas_object(d, index=True).to_numpy().tobytes()
                          + ",".join(d.columns).encode()).hexdigest()[:16]


def work_loop(seeds: list[int]) -> dict:
    """Whole approaches, x_far to h <= h_f, vision in the loop, one process, one core."""
    import cv2

    from specmon.sim.judge import judge
    from specmon.sim.runner import Scenario, run_approach
    from specmon.sim.vision.diagnostics import table3
    from specmon.sim.vision.source import VisionStateSource

    cv2.setNumThreads(1)
    src = VisionStateSource()
    t0 = time.perf_counter()
    src.reset(_runway(), 0)  # the reference stack, outside the runs' timing
    first_stack_s = time.perf_counter() - t0
    out = {"first_stack_s": first_stack_s, "runs": []}
    for baro in (False, True):
        for seed in seeds:
            src = VisionStateSource(use_baro=baro)
            c0, w0 = time.process_time(), time.perf_counter()
            res = run_approach(Scenario(seed=seed), source=src)
            cpu, wall = time.process_time() - c0, time.perf_counter() - w0
            t3 = table3(res.trace)
            out["runs"].append({"label": "vision + h_baro" if baro else "vision", "seed": seed, "wall_s": wall,
                                "cpu_s": cpu, "sim_s": res.sim_s, "frames": src.frames,
                                "with_pose": src.frames - src.invalid, "stop": res.stop_reason,
                                "verdicts": {v.id: v.status for v in judge(res.trace)},
                                "table3": {k: t3[k].tolist() for k in t3.columns}, "digest": trace_digest(res.trace)})
    return out


def worker(task: str, args: list[str]) -> None:
    if task == "frames":
        result = work_frames(args[0])
    elif task == "loop":
        result = work_loop([int(s) for s in args[0].split(",")])
    else:
        raise SystemExit(f"unknown worker task {task!r}")
    result["load"] = os.getloadavg()[0]
    print("RESULT " + json.dumps(result))


# ---- the orchestrator ----------------------------------------------------------------------
def export_reference(rev: str, mode: str, dest: Path) -> Path:
    """A package root holding the reference code as ``specmon`` (with ``specmon.sim`` and
    ``specmon.adapters`` inside it, as the installed layout maps them)."""
    tree = dest / "tree"
    tree.mkdir(parents=True)
    if mode == "whole":
        archive = subprocess.run(["git", "-C", str(ROOT), "archive", rev, "specmon", "sim", "adapters"],
                                 check=True, capture_output=True).stdout
        subprocess.run(["tar", "-x", "-C", str(tree)], input=archive, check=True)
    else:
        archive = subprocess.run(["git", "-C", str(ROOT), "ls-files", "-co", "--exclude-standard", "specmon", "sim",
                                  "adapters"], check=True, capture_output=True, text=True).stdout.split()
        for rel in archive:
            if (ROOT / rel).is_file():
                (tree / rel).parent.mkdir(parents=True, exist_ok=True)
                (tree / rel).write_bytes((ROOT / rel).read_bytes())
        for rel in REFERENCE_FILES:
            old = subprocess.run(["git", "-C", str(ROOT), "show", f"{rev}:{rel}"], check=True,
                                 capture_output=True).stdout
            (tree / rel).write_bytes(old)
        # the reference's scene renders whole frames: the loop asks it for one (not a view)
        src = tree / "sim/vision/source.py"
        text = src.read_text()
        if "self.scene.view(" not in text:
            raise SystemExit("bench_vision: sim/vision/source.py no longer calls self.scene.view(...); "
                             "update export_reference")
        src.write_text(text.replace("self.scene.view(", "self.scene.render("))
    root = dest / "root"
    root.mkdir()
    (tree / "specmon").rename(root / "specmon")
    (tree / "sim").rename(root / "specmon" / "sim")
    (tree / "adapters").rename(root / "specmon" / "adapters")
    return root


def tree_digest(root: Path) -> str:
    """Of every Python file of an exported tree: saved reference runs hold while it is the same."""
    h = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        h.update(str(path.relative_to(root)).encode() + b"\0" + path.read_bytes())
    return h.hexdigest()[:16]


def saved_reference(path: Path, key: dict) -> dict | None:
    """The reference's loop runs saved in ``path`` by an earlier invocation, if they were run
    from the same code on the same seeds (None otherwise: they are run again and saved)."""
    if not path.exists():
        return None
    saved = json.loads(path.read_text())
    if saved.get("key") != key:
        print(f"{path}: saved reference runs are of other code or seeds ({saved.get('key')}); running them again")
        return None
    print(f"the reference's loop runs read from {path} (run {saved['when']}, load {saved['runs']['load']:.1f}): "
          "its times are of then, not of this run")
    return saved["runs"]


def save_reference(path: Path, key: dict, runs: dict) -> None:
    path.write_text(json.dumps({"key": key, "when": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()), "runs": runs}))


def run_worker(root: Path | None, task: str, *args: str, cache: Path | None = None) -> dict:
    env = dict(os.environ)
    if cache is not None:  # the disk cache of reference stacks this side's worker uses
        env["SPECMON_CACHE_DIR"] = str(cache)
    if root is not None:
        env["PYTHONPATH"] = str(root)
        env["SPECMON_BENCH_REFERENCE"] = "1"
    cwd = str(root or ROOT)
    proc = subprocess.run([sys.executable, str(Path(__file__).resolve()), "--worker", task, *args],
                          capture_output=True, text=True, env=env, cwd=cwd)
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("RESULT ")]
    if proc.returncode != 0 or not lines:
        raise SystemExit(f"worker {task} ({'reference' if root else 'this tree'}) failed:\n{proc.stderr[-3000:]}")
    out = json.loads(lines[-1][len("RESULT "):])
    if root is not None:  # the reference really ran from its copy
        check = subprocess.run([sys.executable, "-c", "import specmon.sim.vision.estimator as m; print(m.__file__)"],
                               capture_output=True, text=True, env=env, cwd=cwd).stdout.strip()
        assert check.startswith(str(root)), check
    return out


def _change(a: float, b: float) -> str:
    return f"{a:.4f} -> {b:.4f} ({100 * (b / a - 1):+.0f} %)" if a > 0 else f"{a:.4f} -> {b:.4f}"


BANDS = ((600.0, 801.0), (400.0, 600.0), (200.0, 400.0), (50.0, 200.0), (-31.0, 50.0))


def frame_stats(run: dict, prefix: str = "") -> dict:
    """Pooled over the sequences whose name starts with ``prefix``: valid share, mean and std
    of |error| per state, and the relative standard error of the mean from the spread of the
    sequences' own means (how far the figure would move on other sequences like these)."""
    seqs = [np.array(v["errors"], float) for k, v in run["seqs"].items() if k.startswith(prefix)]
    pooled = np.concatenate(seqs)
    mean = np.nanmean(pooled, axis=0)
    per = np.array([np.nanmean(e, axis=0) for e in seqs])
    rel_se = per.std(axis=0, ddof=1) / np.sqrt(len(seqs)) / mean if len(seqs) > 1 else np.full(6, np.nan)
    return {"valid": float(np.isfinite(pooled[:, 0]).mean()), "mean": mean, "std": np.nanstd(pooled, axis=0),
            "rel_se": rel_se, "n": len(pooled)}


def valid_by_band(run: dict) -> list[float]:
    out = []
    for lo, hi in BANDS:
        ok = [np.isfinite(np.array(v["errors"], float)[(x >= lo) & (x < hi), 0])
              for v in run["seqs"].values() for x in [800.0 - 2.5 * np.arange(v["frames"])]]
        out.append(float(np.concatenate(ok).mean()))
    return out


def _change(a: float, b: float) -> str:
    return f"{a:.4f} -> {b:.4f} ({100 * (b / a - 1):+.0f} %)" if a > 0 else f"{a:.4f} -> {b:.4f}"


def print_frames(ref: dict, new: dict) -> None:
    n = sum(v["frames"] for v in ref["seqs"].values())
    cpu = lambda run, key: sum(v[key] for v in run["seqs"].values())  # noqa: E731
    print(f"\nestimator alone, 640x480, one core: {len(ref['seqs'])} sequences, {n} frames "
          f"(load {ref['load']:.1f} / {new['load']:.1f})")
    print(f"  reference: {n / cpu(ref, 'estimate_s'):.1f} frames/s of CPU time; this tree "
          f"{n / cpu(new, 'estimate_s'):.1f} frames/s ({cpu(ref, 'estimate_s') / cpu(new, 'estimate_s'):.1f}x)")
    print(f"  rendering a whole frame: {cpu(ref, 'render_full_s') / n * 1e3:.1f} ms -> "
          f"{cpu(new, 'render_full_s') / n * 1e3:.1f} ms; this tree, rendering only what the estimator reads, "
          f"render + estimate {cpu(new, 'render_and_estimate_s') / n * 1e3:.1f} ms a frame")
    print(f"  reference stack: {ref['references']} references, {ref['stack_s']:.1f} s (reference, built) / "
          f"{new['stack_s']:.1f} s (this tree, from an empty disk cache)")
    print("\nper-frame accuracy on the fixed frames: |estimate - truth| (m, deg), reference -> this tree; "
          "rel. SE: the standard error of the reference's mean over its sequences")
    rows = []
    for name in ("ideal", "perturbed", "off-path", ""):
        a, b = frame_stats(ref, name), frame_stats(new, name)
        label = name or "all"
        rows.append({"set": label, "stat": "valid %", **{s: "" for s in STATES},
                     "x": f"{100 * a['valid']:.1f} -> {100 * b['valid']:.1f}"})
        for stat in ("mean", "std"):
            rows.append({"set": label, "stat": stat, **{s: _change(a[stat][i], b[stat][i]) for i, s in enumerate(STATES)}})
        if np.isfinite(a["rel_se"]).all():
            rows.append({"set": label, "stat": "rel. SE", **{s: f"{100 * a['rel_se'][i]:.0f} %" for i, s in enumerate(STATES)}})
    print(pd.DataFrame(rows).set_index(["set", "stat"]).to_string())
    va, vb = valid_by_band(ref), valid_by_band(new)
    print("  frames with a pose by distance: " + ", ".join(
        f"[{lo:.0f}, {hi:.0f}) m {100 * a:.0f} -> {100 * b:.0f} %" for (lo, hi), a, b in zip(BANDS, va, vb)))
    whole = np.concatenate([np.array(v["errors"], float) for v in new["seqs"].values()])
    views = np.concatenate([np.array(v["errors_views"], float) for v in new["seqs"].values()])
    differ = int((~np.isclose(whole, views, rtol=0, atol=1e-9, equal_nan=True)).any(axis=1).sum())
    print(f"  this tree on views (as in the loop) instead of whole frames: {differ} of {len(whole)} frames give "
          f"another estimate; pooled mean |error| " + ", ".join(
              f"{s} {a:.4f} -> {b:.4f}" for s, a, b in zip(STATES, np.nanmean(whole, axis=0), np.nanmean(views, axis=0)))
          + f"; with a pose {100 * np.isfinite(whole[:, 0]).mean():.1f} -> {100 * np.isfinite(views[:, 0]).mean():.1f} %")


def table3_mean(loop: dict, label: str) -> pd.DataFrame:
    runs = [r for r in loop["runs"] if r["label"] == label]
    frames = [pd.DataFrame(r["table3"], index=["mean", "std"]) for r in runs]
    return sum(frames) / len(frames)


def print_loop(refs: list[dict], news: list[dict]) -> None:
    print("\nvision in the loop, x_far = 2000 m to h <= h_f (one process per side, one core)")
    rows = []
    for rep, (a, b) in enumerate(zip(refs, news)):
        for ra, rb in zip(a["runs"], b["runs"]):
            rows.append({"rep": rep, "run": ra["label"], "seed": ra["seed"], "sim s": ra["sim_s"],
                         "ref wall s": ra["wall_s"], "new wall s": rb["wall_s"], "x faster (wall)": ra["wall_s"] / rb["wall_s"],
                         "x faster (CPU)": ra["cpu_s"] / rb["cpu_s"], "new x real time": rb["sim_s"] / rb["wall_s"],
                         "frames ref/new": f"{ra['frames']}/{rb['frames']}",
                         "verdicts ref/new": f"{_short(ra['verdicts'])}/{_short(rb['verdicts'])}"})
    df = pd.DataFrame(rows)
    loads = ", ".join(f"{r['load']:.1f}" for r in refs + news)
    print(df.set_index(["rep", "run", "seed"]).round(2).to_string())
    cpu_ref = sum(r["cpu_s"] for a in refs for r in a["runs"])
    cpu_new = sum(r["cpu_s"] for b in news for r in b["runs"])
    print(f"  all {len(df)} runs: {cpu_ref:.1f} s of CPU (reference), {cpu_new:.1f} s (this tree): "
          f"{cpu_ref / cpu_new:.2f}x less")
    print(f"  median: {df['x faster (wall)'].median():.1f}x faster (wall), {df['x faster (CPU)'].median():.1f}x (CPU); "
          f"this tree {df['new x real time'].median():.1f}x real time; loads "
          f"{loads}")
    print(f"  reference stack in a fresh process: reference {refs[0]['first_stack_s']:.2f} s (built); this tree "
          f"{news[0]['first_stack_s']:.2f} s (built, empty cache), "
          + ", ".join(f"{n['first_stack_s']:.2f} s" for n in news[1:]) + " (from the disk cache)")
    same = all(ra["digest"] == rb["digest"] for a, b in zip(news, news[1:]) for ra, rb in zip(a["runs"], b["runs"]))
    print(f"  determinism: {'the same' if same else 'DIFFERENT'} traces (sha256 of the trace table) in every "
          f"repeat of this tree" + ("" if len(news) > 1 else " (one repeat: use --repeat 2 or more to check)"))
    print("\nTable 3 (mean over the seeds of mean and std of |estimate - truth|, x < 800 m): reference -> this tree")
    rows = []
    for label in ("vision", "vision + h_baro"):
        a, b = table3_mean(refs[0], label), table3_mean(news[0], label)
        for stat in ("mean", "std"):
            rows.append({"run": label, "stat": stat, **{s: _change(a.loc[stat, s], b.loc[stat, s])
                                                           for s in STATES}})
    print(pd.DataFrame(rows).set_index(["run", "stat"]).to_string())


def _short(verdicts: dict) -> str:
    return "".join("✓" if v == "satisfied" else "✗" if v == "violated" else "?" for v in verdicts.values())


def bench_grid(out: Path | None) -> None:
    import shutil

    dest = out or Path(tempfile.mkdtemp(prefix="specmon-grid-"))
    if dest.exists():
        shutil.rmtree(dest)
    import threading

    loads, done = [], threading.Event()

    def sample() -> None:  # the machine's load while the grid runs (it is shared)
        while not done.wait(10.0):
            loads.append(os.getloadavg()[0])

    sampler = threading.Thread(target=sample, daemon=True)
    sampler.start()
    t0 = time.perf_counter()
    proc = subprocess.run([str(Path(sys.executable).with_name("specmon")), "falsify", "grid-vision", "--out", str(dest)],
                          capture_output=True, text=True, cwd=str(ROOT))
    wall = time.perf_counter() - t0
    done.set()
    if proc.returncode not in (0, 1):
        raise SystemExit(f"grid failed: {proc.stderr[-3000:]}")
    load = f"load average {min(loads):.1f}-{max(loads):.1f}, mean {np.mean(loads):.1f}" if loads else ""
    print(f"\n21 x 21 vision grid (specmon falsify grid-vision, {os.cpu_count()} cores): {wall / 60:.1f} min wall "
          f"({load}); last lines:")
    print("\n".join(proc.stdout.strip().splitlines()[-6:]))


def disturbance_sweep(runway, levels) -> pd.DataFrame:
    import cv2

    from specmon.sim.camera import Disturbances
    from specmon.sim.vision.diagnostics import errors, perception_monitor
    from specmon.sim.vision.source import VisionStateSource
    from specmon.sim.vision.synthetic import fly

    cv2.setNumThreads(1)
    rows = []
    for label, kw in levels:
        src = VisionStateSource(disturbances=Disturbances(**kw), use_baro=True)
        d = fly(src, runway, rate_hz=20.0)
        e = errors(d)
        w = d[d.true_x < 800]
        mon = {v.state: v.status for v in perception_monitor(d)}
        bad = [s for s, st in mon.items() if st != "satisfied" and s != "x"]
        rows.append({"disturbance": label, "valid_%": 100 * w.valid.mean(),
                     **{f"{s}_mean": e[s].mean() for s in e}, "x_max": e["x"].max(),
                     "phi_max": e["phi"].max(), "outside_table2": ",".join(bad) or "-"})
    return pd.DataFrame(rows).set_index("disturbance")


LEVELS = [
    ("clean", {}),
    ("noise 5", {"noise_std": 5.0}), ("noise 10", {"noise_std": 10.0}), ("noise 20", {"noise_std": 20.0}),
    ("blur 1 px", {"blur_px": 1.0}), ("blur 2 px", {"blur_px": 2.0}), ("blur 4 px", {"blur_px": 4.0}),
    ("fog 3 km", {"visibility_m": 3000.0}), ("fog 1.5 km", {"visibility_m": 1500.0}),
    ("fog 800 m", {"visibility_m": 800.0}),
    ("dark -60", {"brightness": -60.0}), ("contrast 0.4", {"contrast": 0.4}),
    ("glare 80", {"glare": 80.0}), ("glare 150", {"glare": 150.0, "glare_xy": (0.5, 0.4)}),
    ("mount pitch 0.5°", {"misalignment_deg": (0.0, 0.5, 0.0)}),
    ("mount roll 1°", {"misalignment_deg": (1.0, 0.0, 0.0)}),
    ("latency 0.1 s", {"latency_s": 0.1}), ("latency 0.3 s", {"latency_s": 0.3}),
    ("drop 30 %", {"drop_prob": 0.3}), ("drop 70 %", {"drop_prob": 0.7}),
]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--only", choices=["frames", "loop", "grid", "disturbances"], default=None)
    ap.add_argument("--repeat", type=int, default=1, help="loop runs per side, interleaved (default 1)")
    ap.add_argument("--seeds", default="0,1,2", help="scenario seeds of the loop runs (default 0,1,2)")
    ap.add_argument("--phases", type=int, default=4, help="sequences per perturbed frame set (default 4)")
    ap.add_argument("--save-frames", type=Path, default=None, help="write the per-frame errors here (.npz)")
    ap.add_argument("--reference", default=REFERENCE, help=f"the commit before the speed work (default {REFERENCE})")
    ap.add_argument("--reference-mode", choices=["vision", "whole"], default="vision")
    ap.add_argument("--reference-runs", type=Path, default=None,
                    help="keep the reference's loop runs in this file (JSON) and read them from it next time, "
                         "while the exported reference tree and the seeds are the same: a candidate's "
                         "Table 3 on seeds 0-19 then costs this tree's runs only")
    ap.add_argument("--grid", action="store_true", help="also time the 21 x 21 vision grid (441 runs on all cores: 35 minutes on two, bench/README.md)")
    ap.add_argument("--disturbances", action="store_true")
    ap.add_argument("--out", type=Path, default=None, help="write the disturbance table here (CSV)")
    ap.add_argument("--worker", nargs="+", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.worker:
        worker(args.worker[0], args.worker[1:])
        return 0
    pd.set_option("display.width", 250)
    print(f"reference {args.reference} ({args.reference_mode}) against this tree "
          f"({subprocess.run(['git', '-C', str(ROOT), 'rev-parse', '--short', 'HEAD'], capture_output=True, text=True).stdout.strip()}"
          f"{'+' if subprocess.run(['git', '-C', str(ROOT), 'status', '--porcelain', 'sim'], capture_output=True, text=True).stdout.strip() else ''}); "
          f"{os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f}")
    with tempfile.TemporaryDirectory(prefix="specmon-ref-") as tmp:
        if args.only in (None, "frames", "loop"):
            ref_root = export_reference(args.reference, args.reference_mode, Path(tmp))
        if args.only in (None, "frames"):
            from specmon.sim.vision.synthetic import fixed_frames

            frames_file = Path(tmp) / "frames.npz"  # the same poses for both sides, from this tree
            sets = fixed_frames(_runway(), args.phases)
            np.savez(frames_file, **{f"{k}/t": np.array([t for t, _ in v]) for k, v in sets.items()},
                     **{f"{k}/p": np.array([p.as_tuple() for _, p in v]) for k, v in sets.items()})
            ref = run_worker(ref_root, "frames", str(frames_file))
            new = run_worker(None, "frames", str(frames_file), cache=Path(tmp) / "frames-cache")
            print_frames(ref, new)
            if args.save_frames:  # the per-frame errors (tests/test_vision_accuracy.py keeps the reference's)
                np.savez_compressed(args.save_frames, reference=np.array(args.reference),
                                    **{f"{side}/{k}": np.array(v["errors"], np.float32)
                                       for side, run in (("ref", ref), ("new", new)) for k, v in run["seqs"].items()})
        if args.only in (None, "loop"):
            refs, news = [], []
            cache = Path(tmp) / "cache"  # empty: the first worker of this tree builds the stack and stores it
            saved = None
            if args.reference_runs is not None:
                key = {"reference": args.reference, "mode": args.reference_mode, "seeds": args.seeds,
                       "tree": tree_digest(ref_root)}
                saved = saved_reference(args.reference_runs, key)
            for rep in range(max(1, args.repeat)):
                refs.append(saved or run_worker(ref_root, "loop", args.seeds, cache=cache))
                news.append(run_worker(None, "loop", args.seeds, cache=cache))
            if args.reference_runs is not None and saved is None:
                save_reference(args.reference_runs, key, refs[0])
            print_loop(refs, news)
    if args.grid or args.only == "grid":
        bench_grid(None)
    if args.disturbances or args.only == "disturbances":
        from specmon.runways import RunwayDatabase

        sweep = disturbance_sweep(RunwayDatabase.bundled().get("KARB/06"), LEVELS)
        print("\nerrors under disturbances (synthetic perturbed glidepath 850 m to -30 m, 20 Hz, barometer on):")
        print(sweep.round(3).to_string())
        if args.out:
            args.out.mkdir(parents=True, exist_ok=True)
            sweep.to_csv(args.out / "disturbances.csv")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
