"""The same seed gives the same vision-in-the-loop trace bit for bit, with the reference
stack built in the process or loaded from the disk cache."""

import pandas as pd

from specmon.sim.runner import Scenario, run_approach
from specmon.sim.vision.references import cached_stack
from specmon.sim.vision.source import VisionConfig, VisionStateSource

from vision_fixtures import SMALL


def _run(seed: int) -> pd.DataFrame:
    src = VisionStateSource(VisionConfig(stack=SMALL, engage_x_m=300.0))
    return run_approach(Scenario(x_far=260.0, x0=260.0, seed=seed), source=src).trace.data


def test_same_seed_same_trace_built_or_loaded(tmp_path, monkeypatch):
    monkeypatch.setenv("SPECMON_CACHE_DIR", str(tmp_path))
    cached_stack.cache_clear()
    try:
        built = _run(3)  # builds the stack and stores it
        assert any((tmp_path / "vision").glob("stack-*.npz"))
        cached_stack.cache_clear()
        loaded = _run(3)  # a new process would load it from the file
        again = _run(3)  # and the next run of this process takes it from memory
    finally:
        cached_stack.cache_clear()
    assert len(built) > 50 and built["est_valid"].mean() > 0.9
    pd.testing.assert_frame_equal(built, loaded, check_exact=True)
    pd.testing.assert_frame_equal(built, again, check_exact=True)


def test_same_seed_same_trace_whatever_opencvs_thread_count():
    """OpenCV splits its loops over threads (its default: one per core); the trace must not
    depend on how many, or the same seed would fly another approach on another machine."""
    import cv2

    before = cv2.getNumThreads()
    try:
        runs = []
        for threads in (1, 4):
            cv2.setNumThreads(threads)
            runs.append(_run(5))
    finally:
        cv2.setNumThreads(before)
    assert len(runs[0]) > 50 and runs[0]["est_valid"].mean() > 0.9
    pd.testing.assert_frame_equal(runs[0], runs[1], check_exact=True)
