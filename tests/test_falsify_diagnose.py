"""Root-cause diagnosis against planted faults whose cause is known by construction."""

import pytest

from sim.falsify.diagnose import diagnose, perception_excursions
from sim.falsify.evaluate import RunRequest, evaluate


def diagnosed(params):
    req = RunRequest(0, params, keep_trace="always")
    out = evaluate(req)
    assert out.record.falsified, params
    return diagnose(out.trace, out.record, req)


def test_a_biased_estimate_is_a_perception_fault():
    # the controllers see y 15 m off (the truth is fine): they steer away, Φ2 fails
    d = diagnosed({"bias.y": 15.0})
    assert d.cause == "perception"
    assert d.counterfactual["statuses"]["phi"] == "satisfied"
    (e,) = [e for e in d.excursions if e.state == "y"]
    assert e.worst_error == pytest.approx(15.0) and e.budget == 6.5
    assert 0 <= e.lead_s < 5 and e.t_start <= d.violation["t"]
    assert any("y: |error| up to 15" in line for line in d.evidence)


def test_a_wrong_gain_is_a_controller_fault():
    # the height loop's gain with the wrong sign, perfect perception: the truth run fails too
    d = diagnosed({"longitudinal.k_h_p": -0.3})
    assert d.cause == "controller"
    assert d.excursions == []
    assert d.counterfactual["statuses"]["phi"] == "violated"


def test_both_faults_together_are_both():
    d = diagnosed({"lateral.k_y_p": 3.0, "bias.y": 10.0})
    assert d.cause == "both"
    assert [e.state for e in d.excursions] == ["y"]


def test_errors_after_the_violation_are_not_evidence():
    out = evaluate(RunRequest(0, {"bias.h": 15.0}, keep_trace="always", early_stop=False))
    before = perception_excursions(out.trace, until_t=24.0)  # the bias starts at x < 800 m, t ≈ 24.05 s
    assert before == []
    assert [e.state for e in perception_excursions(out.trace)] == ["h"]
