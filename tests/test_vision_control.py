"""The control experiment of issue 11: the camera must matter.

The same approach twice, with the altimeter set 1 hPa too high (it reads 8.5 m high, so the
approach segment is flown 8-9 m below the glideslope, and no instrument says so): with the
camera, and with the camera blind (every frame dropped).  With the camera the estimator
sees the height, the barometer's bias is learnt from the frames and the loop climbs back to
the glideslope; blind, the instruments alone carry the aircraft to the threshold 8.5 m low,
and Φ5 fails.  (docs/falsify.md, "The camera must matter".)
"""

import pytest

from specmon.sim.falsify.evaluate import RunRequest, evaluate

QNH_1HPA_HIGH = {"baro.bias_m": 8.5}


@pytest.fixture(scope="module")
def runs():
    blind = evaluate(RunRequest(0, QNH_1HPA_HIGH | {"camera.drop_prob": 1.0}, source="vision", early_stop=False,
                                keep_trace="always"))
    seen = evaluate(RunRequest(0, dict(QNH_1HPA_HIGH), source="vision", early_stop=False, keep_trace="always"))
    return blind, seen


def test_blind_the_loop_fails_where_with_the_camera_it_does_not(runs):
    blind, seen = runs
    assert blind.record.statuses["phi"] == "violated" and blind.record.statuses["phi5"] == "violated"
    assert seen.record.statuses["phi"] == "satisfied", seen.record.statuses
    # the same deviation at x0 in both: the difference is what the camera saw after it
    assert blind.record.deviation_at_x0["h"] == pytest.approx(seen.record.deviation_at_x0["h"], abs=0.01)
    assert blind.record.deviation_at_x0["h"] < -7.0


def test_the_blind_run_says_it_had_no_estimate(runs):
    blind, seen = runs
    p = blind.record.perception
    assert p["frames"] == p["dropped"] > 300 and p["valid_share"] == 0.0
    gaps = blind.trace.meta["without_estimate"]
    window = blind.trace.data[blind.trace.data.true_x < 800.0]
    assert sum(g["duration_s"] for g in gaps) > 0.95 * (window.time.iloc[-1] - window.time.iloc[0])
    assert not window.est_valid.iloc[10:].any()
    # with the camera: the barometer's bias learnt from the frames' heights
    src = seen.trace.meta["state_source"]
    assert src["baro_bias_estimate_m"] == pytest.approx(8.5, abs=0.5)
    assert seen.record.perception["valid_share"] > 0.7
