"""Table 3 from whole vision-in-the-loop approaches, this tree against the code before the
speed work run in the same test (long: run with -m long).

The reference is this tree with the camera and vision estimator files of commit fff0a7d
(bench/bench_vision.py, ``--reference-mode vision``): the loop, the instruments and the
controllers are this tree's on both sides, so the comparison holds when they change.  Each
side runs in its own process, as bench_vision.py runs them."""

import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.long

BENCH = Path(__file__).resolve().parents[1] / "bench"
SEEDS = "0,1,2"


@pytest.fixture(scope="module")
def bench():
    sys.path.insert(0, str(BENCH))
    try:
        import bench_vision
    finally:
        sys.path.remove(str(BENCH))
    return bench_vision


def test_table3_within_10_percent_of_the_code_before_the_speed_work(bench, tmp_path):
    root = bench.export_reference(bench.REFERENCE, "vision", tmp_path / "ref")
    ref = bench.run_worker(root, "loop", SEEDS)
    new = bench.run_worker(None, "loop", SEEDS, cache=tmp_path / "cache")
    assert [r["seed"] for r in ref["runs"]] == [r["seed"] for r in new["runs"]]
    assert all(r["stop"] == "h<=h_f" for r in new["runs"])
    # every specification verdict as before on every seed
    assert [r["verdicts"] for r in new["runs"]] == [r["verdicts"] for r in ref["runs"]]
    worse = {}
    for label in ("vision", "vision + h_baro"):
        a, b = bench.table3_mean(ref, label), bench.table3_mean(new, label)
        for state in bench.STATES:
            # the means within 10 %; the standard deviations, which three runs pin down less
            # well, within 15 % (measured: all means 1-60 % lower but psi +9 % with the
            # barometer; one deviation higher, phi +11 % with the barometer)
            for stat, limit in (("mean", 1.10), ("std", 1.15)):
                if b.loc[stat, state] > limit * a.loc[stat, state]:
                    worse[(label, stat, state)] = (a.loc[stat, state], b.loc[stat, state])
    assert not worse, worse
