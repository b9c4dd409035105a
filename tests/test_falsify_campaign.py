"""Campaigns on the simulator: budget, early stop, stop at the first falsification, the record, resume."""

import json

import pytest

from specmon.sim.falsify import campaign_from_dict, run_campaign
from specmon.sim.falsify.evaluate import RunRequest, evaluate
from specmon.sim.falsify.record import read_record

# ±40 m off the glideslope down to x0 (the paper's procedure): every corner falsifies
CORNERS = {"parameters": {"dy": [-40, 40], "dh": [-40, 40]}, "method": "corners", "budget": 4}


def test_early_stop_ends_the_run_at_the_decided_violation():
    wide = {"dy": 20.0, "dh": 0.0}  # 20 m left at x0: the lateral correction breaks Φ2
    stopped = evaluate(RunRequest(0, wide, early_stop=True)).record
    full = evaluate(RunRequest(0, wide, early_stop=False)).record
    assert stopped.falsified and full.falsified
    assert stopped.stop_reason == "hook:violated" and full.stop_reason == "h<=h_f"
    assert stopped.sim_s < full.sim_s - 10
    assert stopped.first_violation == full.first_violation  # the online verdict is the offline one
    assert full.statuses["phi2"] == "violated" and full.statuses["phi5"] == "satisfied"
    assert stopped.statuses["phi2"] == "violated" and stopped.statuses["phi5"] == "unknown"  # cut short
    assert full.deviation_at_x0["y"] == pytest.approx(20.0, abs=0.5)


def test_budget_holds_and_every_run_is_recorded(tmp_path):
    c = campaign_from_dict({"parameters": {"dy": [-5, 5], "dh": [-5, 5]}, "method": "uniform", "budget": 3})
    result = run_campaign(c, tmp_path)
    assert [r.index for r in result.records] == [0, 1, 2] and result.stop in ("budget", "method finished")
    lines = (tmp_path / "runs.jsonl").read_text().splitlines()
    assert json.loads(lines[0])["format"] == "specmon-campaign/1" and len(lines) == 4
    run = json.loads(lines[1])["run"]
    assert set(run) >= {"params", "robustness", "statuses", "stop_reason", "wall_s", "objective"}
    assert run["statuses"]["phi"] == "satisfied" and run["robustness"]["phi"] > 0


def test_stop_at_the_first_falsifying_run_saves_it(tmp_path):
    c = campaign_from_dict(CORNERS | {"stop_at_first": True})
    result = run_campaign(c, tmp_path, chunk=1)
    # corners in order (-40,-40), (-40,40), ...: the first one falsifies
    assert result.stop == "falsified" and len(result.records) == 1 and result.first_falsifying == 1
    cex = result.counterexamples[0]
    assert cex.exists() and cex.with_suffix(".json").exists()
    meta = json.loads(cex.read_text().splitlines()[0].split(" ", 2)[2])
    assert meta["meta"]["falsify"]["params"] == {"dy": -40.0, "dh": -40.0}


def test_resume_skips_finished_runs_and_gives_the_same_record(tmp_path):
    c = campaign_from_dict(CORNERS)
    reference = run_campaign(c, tmp_path / "ref")

    class Interrupt(Exception):
        pass

    def stop_after_two(p):
        if p.flown == 2:
            raise Interrupt

    with pytest.raises(Interrupt):
        run_campaign(c, tmp_path / "cut", chunk=1, progress=stop_after_two)
    assert len(read_record(tmp_path / "cut" / "runs.jsonl")) == 2
    # the interruption left half a line behind: that run is redone, not trusted
    with (tmp_path / "cut" / "runs.jsonl").open("a") as fh:
        fh.write('{"run": {"index": 2, "par')
    resumed = run_campaign(c, tmp_path / "cut")
    assert resumed.reused == 2 and resumed.flown == 2
    assert all(a.same_result(b) for a, b in zip(reference.records, resumed.records))
    assert sorted(resumed.counterexamples) == sorted(reference.counterexamples)
    again = run_campaign(c, tmp_path / "cut")
    assert again.flown == 0 and again.reused == 4


def test_a_record_of_another_campaign_is_refused(tmp_path):
    run_campaign(campaign_from_dict(CORNERS | {"budget": 1}), tmp_path)
    from specmon.errors import InputError

    with pytest.raises(InputError, match="different campaign"):
        run_campaign(campaign_from_dict(CORNERS | {"budget": 2}), tmp_path)


def test_a_vision_sweep_records_how_many_frames_gave_a_pose(tmp_path):
    # σ 50 grey levels of sensor noise: SIFT finds no runway, every frame is without a pose;
    # the record says so, rather than leaving a satisfied run to pass for the camera's success
    c = campaign_from_dict({"name": "cam", "kind": "sweep", "source": "vision",
                            "fixed": {"x_far": 850.0, "timeout_s": 3.0},
                            "sweep": {"samples": 1, "levels": {"camera.noise_std": [0.0, 50.0]}}})
    result = run_campaign(c, tmp_path)
    clean, noisy = (r.perception for r in result.records)
    assert clean["frames"] > 20 and clean["valid_share"] > 0.5  # a few lost just after vision takes over
    assert noisy["frames"] == noisy["without_pose"] and noisy["valid_share"] == 0.0
    (row,) = result.sweep
    assert row["valid_share"] == {0.0: clean["valid_share"], 50.0: 0.0}


def test_a_table2_sweep_with_corners_reports_both(tmp_path):
    """Breach tries the corners first: a constant +10 m/s on u breaks Φ1, five random
    piecewise-constant sequences of the same bound average out."""
    c = campaign_from_dict({"kind": "sweep", "budget": 50, "fixed": {"noise_mode": "piecewise", "noise_hold": 1.0},
                            "sweep": {"samples": 2, "corners": True, "levels": {"noise.u": [2.0, 10.0]}}})
    result = run_campaign(c, tmp_path)
    (row,) = result.sweep
    assert row["tolerable"] == 2.0 and row["failing"] == 10.0 and row["failed_specs"] == ["phi1"]
    assert row["random"] == {"tolerable": 10.0, "failing": None, "failed_specs": []}
    corner = [r for r in result.records if r.params.get("levels.u") == [1.0] and r.params["noise.u"] == 10.0]
    assert len(corner) == 1 and corner[0].falsified
    assert len(result.records) == 8  # per level: the two corners, then the two seeds
