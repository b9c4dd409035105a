"""Vision benchmark and figures: estimator frames per second, vision-in-the-loop speed,
Table 3 beside the paper, and the error table under image disturbances.

    python bench/bench_vision.py                 # fps + loop speed + Table 3 (a few minutes)
    python bench/bench_vision.py --disturbances  # + the disturbance sweep (synthetic approach)
    python bench/bench_vision.py --only fps
    python bench/bench_vision.py --only disturbances --out out/vision

Speed is measured on one core (``cv2.setNumThreads(1)``).  The peer for the estimator is the
same registration without the rough localisation (SIFT on the whole 640x480 frame, matched
against the same three references): what the paper's step 1 exists to avoid.  The peer for
the loop is the same approach with ground truth in the loop.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402


def _frames(runway, camera, scene, step=2.5):
    from specmon.sim.vision.synthetic import glidepath_states
    from specmon.sim.camera import Pose

    states = list(glidepath_states(runway, x0=800.0, x1=-30.0, rate_hz=50.0 / step))
    return states, [scene.render(camera, Pose.from_state(s)) for s in states]


def bench_fps(runway) -> dict:
    import cv2

    from specmon.sim.camera import Camera, Pose
    from specmon.sim.vision.estimator import VisionEstimator
    from specmon.sim.vision.features import FeatureConfig, _sift
    from specmon.sim.vision.references import cached_scene, cached_stack
    from specmon.sim.vision.register import match

    cv2.setNumThreads(1)
    cam = Camera()
    t0 = time.perf_counter()
    stack = cached_stack(runway, cam, 0)
    build_s = time.perf_counter() - t0
    scene = cached_scene(runway, 0)
    t0 = time.perf_counter()
    states, frames = _frames(runway, cam, scene)
    render_ms = (time.perf_counter() - t0) / len(frames) * 1e3
    est = VisionEstimator(stack, cam)
    est.reset(x_hint=states[0].x)
    t0, c0 = time.perf_counter(), time.process_time()
    valid = 0
    for s, img in zip(states, frames):
        valid += est.process(img, s.t, s.h, x_hint=s.x).valid
    est_s, est_cpu = time.perf_counter() - t0, time.process_time() - c0
    # peer: no rough localisation, SIFT on the whole frame against three references
    sift = _sift(FeatureConfig())
    sub = list(range(0, len(frames), 5))
    t0 = time.perf_counter()
    for i in sub:
        kps, desc = sift.detectAndCompute(frames[i], None)
        best = max(0, stack.nearest(states[i].x) - 1)
        for j in range(best, min(best + 3, len(stack))):
            match(desc.astype(np.float32), stack[j].descriptors, 0.8)
    peer_s = (time.perf_counter() - t0) / len(sub)
    return {"frames": len(frames), "valid": valid, "estimator_fps": len(frames) / est_s,
            "estimator_cpu_fps": len(frames) / est_cpu,
            "estimator_ms": est_s / len(frames) * 1e3, "render_ms": render_ms,
            "peer_full_frame_sift_fps": 1.0 / peer_s, "stack_build_s": build_s, "references": len(stack)}


def run_loop(use_baro: bool, truth: bool = False):
    import cv2

    from specmon.sim.runner import Scenario, run_approach
    from specmon.sim.seam import TruthSource
    from specmon.sim.vision.source import VisionStateSource

    cv2.setNumThreads(1)
    src = TruthSource() if truth else VisionStateSource(use_baro=use_baro)
    if not truth:
        from specmon.runways import RunwayDatabase
        src.reset(RunwayDatabase.bundled().get("KARB/06"), 0)  # build the reference stack outside the timing
    t0, c0 = time.perf_counter(), time.process_time()
    res = run_approach(Scenario(), source=src)
    res.cpu_s = time.process_time() - c0
    return res, time.perf_counter() - t0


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
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", choices=["fps", "loop", "table3", "disturbances"], default=None)
    ap.add_argument("--disturbances", action="store_true")
    ap.add_argument("--out", type=Path, default=None, help="write the tables here (CSV)")
    args = ap.parse_args(argv)
    from specmon.runways import RunwayDatabase
    from specmon.sim.vision.diagnostics import monitor_table, perception_monitor, table3_beside_paper

    runway = RunwayDatabase.bundled().get("KARB/06")
    pd.set_option("display.width", 200)
    if args.only in (None, "fps"):
        r = bench_fps(runway)
        import os

        print(f"estimator, 640x480, one core: {r['estimator_fps']:.1f} frames/s wall, {r['estimator_cpu_fps']:.1f} "
              f"frames/s of CPU time ({r['estimator_ms']:.1f} ms a frame, {r['valid']}/{r['frames']} valid, "
              f"800 m to -30 m; load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores)")
        print(f"  peer, SIFT on the whole frame + matching (no rough localisation): "
              f"{r['peer_full_frame_sift_fps']:.1f} frames/s")
        print(f"  rendering: {r['render_ms']:.1f} ms a frame; reference stack: {r['references']} references "
              f"built in {r['stack_build_s']:.1f} s")
    runs = {}
    if args.only in (None, "loop", "table3"):
        truth, wall_t = run_loop(False, truth=True)
        print(f"truth in the loop: {truth.sim_s:.1f} s simulated in {wall_t:.1f} s wall "
              f"({truth.sim_s / wall_t:.1f} simulated s per wall s)")
        for label, baro in (("vision", False), ("vision + h_baro", True)):
            res, wall = run_loop(baro)
            runs[label] = res.trace
            from specmon.sim.judge import judge

            verdicts = " ".join(f"{v.id}:{v.status}" for v in judge(res.trace))
            print(f"{label} in the loop: {res.sim_s:.1f} s simulated in {wall:.1f} s wall, {res.cpu_s:.1f} s CPU "
                  f"({res.sim_s / wall:.2f} simulated s per wall s, {res.sim_s / res.cpu_s:.2f} per CPU s), "
                  f"stop {res.stop_reason}; {verdicts}")
    if runs and args.only in (None, "table3"):
        t3 = table3_beside_paper(runs)
        print("\nTable 3: mean and std of |estimate - truth|, x < 800 m (nominal JSBSim approach, KARB 06)")
        print(t3.round(3).to_string())
        for label, tr in runs.items():
            print(f"\nperception monitor ({label}), Table 2 bounds:")
            print(monitor_table(perception_monitor(tr)).round(3).to_string())
        if args.out:
            args.out.mkdir(parents=True, exist_ok=True)
            t3.to_csv(args.out / "table3.csv")
            for label, tr in runs.items():
                tr.to_csv(args.out / f"trace_{label.replace(' + ', '_').replace(' ', '_')}.csv")
    if args.disturbances or args.only == "disturbances":
        sweep = disturbance_sweep(runway, LEVELS)
        print("\nerrors under disturbances (synthetic perturbed glidepath 850 m to -30 m, 20 Hz, barometer on):")
        print(sweep.round(3).to_string())
        if args.out:
            args.out.mkdir(parents=True, exist_ok=True)
            sweep.to_csv(args.out / "disturbances.csv")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
