"""Table 3 from whole vision-in-the-loop approaches, this tree against the code before the
speed work run in the same test (long: run with -m long).

The reference is this tree with the camera and vision estimator files of commit fff0a7d
(bench/bench_vision.py, ``--reference-mode vision``): the loop, the instruments and the
controllers are this tree's on both sides, so the comparison holds when they change.  Each
side runs in its own process, as bench_vision.py runs them (the two at once: about 15
minutes of CPU in all).

Twenty seeds, the same on both sides.  Table 3's roll comes mostly from the first 200 m after
the hand-over, where the attitude filter starts from the AHRS's error (the seed draws it) and
the first far frames correct it: one seed's mean |phi error| is 0.025-0.11 deg on the reference
alone, and the ratio of the two sides per seed has a standard deviation of 0.35 (0.31 with
the barometer), so the mean of n seeds is known to about 35 % / sqrt(n): 20 % on three
seeds (the test's first form: +19 % on seeds 0-2 with the final estimator, -13 % on seeds
3-9), 11 % on ten, 8 % on twenty.  On ten the standard deviation of h was +17 %: two seeds'
false registrations just after the hand-over, which main's estimator makes on other seeds
(on the fixed frames the same ones: x 54 m off at 752 m; the reference: none); seeds 10-19
alone moved the means by -16 to +22 %."""

import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

pytestmark = pytest.mark.long

BENCH = Path(__file__).resolve().parents[1] / "bench"
SEEDS = ",".join(str(s) for s in range(20))


@pytest.fixture(scope="module")
def bench():
    sys.path.insert(0, str(BENCH))
    try:
        import bench_vision
    finally:
        sys.path.remove(str(BENCH))
    return bench_vision


@pytest.mark.timeout(2400)  # 80 runs: 13 min at load 3-8 on two cores
def test_table3_within_10_percent_of_the_code_before_the_speed_work(bench, tmp_path):
    root = bench.export_reference(bench.REFERENCE, "vision", tmp_path / "ref")
    with ThreadPoolExecutor(2) as pool:  # each side a process of its own
        ref_run = pool.submit(bench.run_worker, root, "loop", SEEDS)
        new_run = pool.submit(bench.run_worker, None, "loop", SEEDS, cache=tmp_path / "cache")
        ref, new = ref_run.result(), new_run.result()
    assert [r["seed"] for r in ref["runs"]] == [r["seed"] for r in new["runs"]]
    assert all(r["stop"] == "h<=h_f" for r in new["runs"])
    # every specification verdict as before on every seed
    assert [r["verdicts"] for r in new["runs"]] == [r["verdicts"] for r in ref["runs"]]
    worse = {}
    for label in ("vision", "vision + h_baro"):
        a, b = bench.table3_mean(ref, label), bench.table3_mean(new, label)
        for state in bench.STATES:
            # the means within 10 %; the standard deviations, which outliers move more, within
            # 15 % (measured, seeds 0-19, before the speed work's third round fc71e4b was
            # merged: means -10 to +9 %, phi -10 % and -5 %; deviations -12 to +14 %; with
            # it, the deviations of x (+21 %), h and theta with the barometer (+16 %) fail)
            for stat, limit in (("mean", 1.10), ("std", 1.15)):
                if b.loc[stat, state] > limit * a.loc[stat, state]:
                    worse[(label, stat, state)] = (a.loc[stat, state], b.loc[stat, state])
    assert not worse, worse
