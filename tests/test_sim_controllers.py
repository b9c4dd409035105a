"""The paper's PI laws: sign conventions, saturation, the command map, closed-loop sense."""

import pytest

pytest.importorskip("jsbsim")

from specmon.sim.airframe import Trim  # noqa: E402
from specmon.sim.controllers import Autoland, CommandMap, LongitudinalGains  # noqa: E402
from specmon.sim.glideslope import Glidepath  # noqa: E402
from specmon.sim.runner import KARB_TCH_M, Scenario, run_approach  # noqa: E402
from specmon.sim.seam import AircraftState  # noqa: E402

TRIM = Trim(throttle=0.7, elevator=0.0, aileron=0.05, rudder=-0.01, pitch_trim=-0.09,
            theta_deg=0.0, alpha_deg=3.0, thrust_n=2200.0)
PATH = Glidepath(KARB_TCH_M, 3.0)


def state(**kw) -> AircraftState:
    base = dict(t=0.0, x=1000.0, y=0.0, h=float(PATH.height(1000.0)), u=50.0, v=0.0, w=2.6,
                phi=0.0, theta=0.0, psi=0.0)
    return AircraftState(**(base | kw))


def law() -> Autoland:
    return Autoland.for_trim(PATH, TRIM)


def test_on_the_path_at_trim_nothing_moves():
    c = law().step(state(), 0.05)
    assert c.rudder_deg == 0.0 and c.aileron_deg == 0.0 and c.elevator_deg == 0.0
    assert c.thrust_n == pytest.approx(7000.0)  # k_t = the thrust at the trim throttle (here: a linear map)
    assert c.throttle_norm == pytest.approx(TRIM.throttle)
    assert c.rudder_norm == TRIM.rudder and c.aileron_norm == TRIM.aileron


def test_left_of_the_centreline_yaws_right():
    c = law().step(state(y=4.0), 0.05)
    assert c.rudder_deg == pytest.approx(-2.0, abs=0.01)  # −k_yP·y
    assert c.rudder_norm < TRIM.rudder  # JSBSim rudder + yaws left, so this yaws right


def test_nose_right_is_yawed_back_left():
    c = law().step(state(psi=3.0), 0.05)
    assert c.rudder_deg == pytest.approx(3.0 + 0.1 * 3.0 * 0.05)  # P + one step of I
    assert c.rudder_norm > TRIM.rudder


def test_right_wing_down_rolls_left():
    c = law().step(state(phi=5.0), 0.05)
    assert c.aileron_deg < 0 and c.aileron_norm < TRIM.aileron


def test_high_pitches_down_and_slow_adds_thrust():
    c = law().step(state(h=float(PATH.height(1000.0)) + 10.0), 0.05)
    assert c.theta_c_deg == pytest.approx(-3.0, abs=0.01)  # −k_hP·(h − h_c)
    assert c.elevator_deg < 0  # nose down in the paper's convention
    assert c.elevator_norm > TRIM.elevator  # JSBSim elevator + is nose down
    c = law().step(state(u=45.0), 0.05)
    assert c.thrust_n == pytest.approx(7000.0 + 350.0, abs=1.0)


def test_saturation_as_the_paper_states():
    c = law().step(state(y=200.0, phi=-90.0, theta=-30.0, u=0.0), 0.05)
    assert c.rudder_deg == -27.0 and c.aileron_deg == 20.0
    assert c.elevator_deg == 30.0 and c.thrust_n == 10000.0
    assert set(c.saturated) == {"rudder", "aileron", "elevator", "thrust"}
    assert c.rudder_norm == -1.0 and c.elevator_norm == -1.0 and c.throttle_norm == 1.0
    c = law().step(state(y=-200.0, theta=30.0, u=200.0), 0.05)
    assert c.rudder_deg == 27.0 and c.elevator_deg == -15.0 and c.thrust_n == 0.0


def test_command_map_full_travel_to_full_travel():
    m = CommandMap()
    assert m.elevator(30.0) == -1.0 and m.elevator(-15.0) == 1.0 and m.elevator(-7.5) == 0.5
    assert m.aileron(10.0) == 0.5 and m.rudder(-27.0) == -1.0
    assert m.throttle(2500.0) == 0.25 and m.throttle(-5.0) == 0.0


def test_integrators_accumulate_with_time():
    a = law()
    for _ in range(20):
        c = a.step(state(y=1.0), 0.05)
    # one second at y = 1 m: the integral term adds k_yI·1 m·1 s
    assert c.rudder_deg == pytest.approx(-0.5 - 0.01 * 1.0, abs=1e-9)


def test_gains_are_the_appendix_ones():
    g = LongitudinalGains()
    assert (g.u_des, g.k_u_p, g.k_u_i, g.k_theta_p, g.k_q_p, g.k_h_p, g.k_h_i) == (50, 70, 2, 8, 0.05, 0.3, 0.01)


def test_closed_loop_lateral_offset_is_corrected():
    r = run_approach(Scenario(dy=10.0, timeout_s=12.0, deviation="start"))
    y = r.trace["y"]
    assert y[0] == pytest.approx(10.0, abs=0.05)
    assert abs(y[-1]) < 4.0  # well on the way back to the centreline after 12 s
    assert (r.trace["true_psi"][:60] > 0).any()  # it turned right (nose right) towards it


def test_closed_loop_high_aircraft_descends_to_the_glidepath():
    r = run_approach(Scenario(dh=10.0, timeout_s=12.0, deviation="start"))
    err = r.trace["h"] - r.trace["cmd_h_c"]
    assert err[0] == pytest.approx(10.0, abs=0.05)
    assert abs(err[-1]) < 4.0
    t, h = r.trace["time"], r.trace["h"]
    sink = -(h[1:] - h[:-1]) / (t[1:] - t[:-1])
    assert sink.max() > 3.5  # it descended faster than the path's 2.6 m/s


def test_the_paper_s_deviation_procedure_tracks_the_shifted_glideslope_down_to_x0():
    """§IV.C: between x_far and x0 the controllers track the glideslope shifted by (dy, dh),
    closer in the original one; the deviation measured at x0 is in the trace's metadata."""
    path = Glidepath(KARB_TCH_M, 3.0)
    r = run_approach(Scenario(dy=6.0, dh=-8.0))
    d = r.trace.data
    dev = r.trace.meta["deviation_at_x0"]
    assert dev["x"] < 800.0 and dev["y"] == pytest.approx(6.0, abs=0.5) and dev["h"] == pytest.approx(-8.0, abs=0.6)
    at_x0 = d[d.true_x < 800.0].iloc[0]
    assert dev["y"] == at_x0.true_y and dev["h"] == pytest.approx(at_x0.true_h - path.height(at_x0.true_x))
    near = d[d.true_x < 150.0]
    assert (near.true_y.abs() < 2.0).all() and ((near.true_h - path.height(near.true_x)).abs() < 2.5).all()
    # the start point alone: the deviation is gone long before x0
    start = run_approach(Scenario(dy=6.0, dh=-8.0, deviation="start")).trace.meta["deviation_at_x0"]
    assert abs(start["y"]) < 1.5 and abs(start["h"]) < 1.5


def test_a_commanded_newton_is_a_newton_of_the_model():
    """The thrust map inverts the c310's thrust curve measured at the approach speed."""
    from specmon.sim.airframe import thrust_curve
    from specmon.sim.controllers import CommandMap

    curve = thrust_curve("c310", 50.0, 300.0)
    m = CommandMap(thrust=curve)
    trim_thrust = m.thrust_of_throttle(0.6929)  # JSBSim's trim throttle at 50 m/s, flaps 15°, gear down
    for delta in (-500.0, 100.0, 1000.0):
        assert curve.thrust(m.throttle(trim_thrust + delta)) == pytest.approx(trim_thrust + delta, abs=1.0)
    assert m.throttle(0.0) > 0.0  # zero thrust is above idle (a windmilling propeller drags)
    assert m.throttle(10000.0) == 1.0  # beyond the model's full throttle: saturated
