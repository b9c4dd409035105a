"""Whole campaigns (long: run with -m long): the paper's grid, a Table 2 sweep, vision in the loop."""

import pytest

from specmon.sim.falsify import load_campaign, run_campaign
from specmon.sim.falsify.diagnose import diagnose
from specmon.sim.falsify.evaluate import RunRequest, evaluate
from specmon.sim.falsify.execute import LocalExecutor
from specmon.sim.falsify.figures import acceptable_region, satisfaction_figure

pytestmark = pytest.mark.long


@pytest.mark.timeout(1800)  # 441 runs: 269 s on 2 loaded workers, more when the machine is busier
def test_the_441_run_truth_grid(tmp_path):
    c = load_campaign("grid-truth")
    ex = LocalExecutor()
    try:
        result = run_campaign(c, tmp_path, ex)
    finally:
        ex.close()
    assert len(result.records) == 441 and result.stop in ("budget", "method finished")
    assert all(r.stop_reason == "h<=h_f" for r in result.records)  # early_stop = false: every Φi decided
    centre = next(r for r in result.records if r.params["dy"] == 0.0 and r.params["dh"] == 0.0)
    assert centre.statuses["phi"] == "satisfied"
    # the paper's procedure: the deviation at x0 is the commanded one (the shifted glideslope is tracked)
    assert all(abs(r.deviation_at_x0["y"] - r.params["dy"]) < 0.5 for r in result.records)
    region = acceptable_region(result.records)
    assert region["dy"][0] <= 0 <= region["dy"][1] and region["dh"][0] <= 0 <= region["dh"][1]
    # measured (docs/falsify.md): Φ2 bounds y to about ±4 m at x0; h holds over the whole grid
    assert -5.0 < region["dy"][0] < -3.0 and 3.0 < region["dy"][1] < 5.0 and region["dh"][1] - region["dh"][0] > 19
    assert satisfaction_figure(result.records, tmp_path / "s.png", paper_region=c.paper_region).stat().st_size > 10_000


def test_table2_sweep_on_y_finds_a_tolerable_bound(tmp_path):
    from specmon.sim.falsify import campaign_from_dict

    c = campaign_from_dict({"kind": "sweep", "budget": 200, "fixed": {"noise_mode": "piecewise", "noise_hold": 1.0},
                            "sweep": {"samples": 5, "levels": {"noise.y": [0.5, 1, 2, 4, 8, 16]}}})
    result = run_campaign(c, tmp_path)
    (row,) = result.sweep
    assert row["failing"] is not None and row["tolerable"] is not None and row["tolerable"] < row["failing"]
    assert row["failed_specs"]


def test_vision_in_the_loop_counterexample_is_diagnosed():
    pytest.importorskip("specmon.sim.vision.source")
    # glare of 160 grey levels: frames after a gap move y at once and Φ2 fails (vision-camera
    # sweep, docs/falsify.md); the truth run is fine.  (A 2° yaw misalignment failed before
    # the attitude was fused with the gyros; it no longer does.)
    req = RunRequest(0, {"camera.glare": 160.0}, source="vision", keep_trace="always", early_stop=True)
    out = evaluate(req)
    if not out.record.falsified:
        pytest.fail(f"expected the glare to falsify Φ: {out.record.statuses}")
    d = diagnose(out.trace, out.record, req)
    assert d.cause in ("perception", "both")
    assert d.counterfactual["statuses"]["phi"] == "satisfied"
