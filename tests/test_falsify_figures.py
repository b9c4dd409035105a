"""The satisfaction plots over the deviations at x0 and the acceptable region they give."""

import numpy as np
import pytest

from specmon.sim.falsify.evaluate import RunRecord
from specmon.sim.falsify.figures import acceptable_region, deviation_points, largest_empty_box, satisfaction_figure


def _record(i, dy, dh, y, h, ok):
    status = "satisfied" if ok else "violated"
    return RunRecord(index=i, params={"dy": dy, "dh": dh}, statuses={"phi": status, "phi2": status},
                     robustness={}, normalised={}, objective=0.1 if ok else -0.1, falsified=not ok,
                     stop_reason="h<=h_f", sim_s=40.0, wall_s=0.2,
                     deviation_at_x0={"y": y, "h": h, "x": 799.0, "t": 24.0})


def _grid(limit_y=(-4.0, 4.0), limit_h=(-8.0, 6.0), shrink=0.9):
    """A 9 x 9 grid whose deviations at x0 are ``shrink`` times the commanded ones; a run fails
    outside the limits (of its deviation at x0)."""
    out = []
    for i, (dy, dh) in enumerate((a, b) for a in np.linspace(-10, 10, 9) for b in np.linspace(-10, 10, 9)):
        y, h = shrink * dy, shrink * dh
        out.append(_record(i, dy, dh, y, h, limit_y[0] <= y <= limit_y[1] and limit_h[0] <= h <= limit_h[1]))
    return out


def test_the_region_is_read_on_the_deviations_at_x0_not_the_commanded_ones():
    records = _grid()
    region = acceptable_region(records)
    # commanded steps of 2.5 m, measured 0.9 of them: the satisfied extent is ±2.25 in y, -6.75..4.5 in h
    assert region["dy"] == pytest.approx((-2.25, 2.25)) and region["dh"] == pytest.approx((-6.75, 4.5))
    y, h, status, measured = deviation_points(records)
    assert measured and y.max() == pytest.approx(9.0)


def test_a_failure_inside_shrinks_the_region_around_the_origin():
    y = np.array([0.0, 1.0, -1.0, 0.0, 0.0, 3.0, -3.0, 2.0])
    h = np.array([0.0, 0.0, 0.0, 2.0, -2.0, 0.0, 0.0, 2.5])
    ok = np.array([True, True, True, True, True, True, True, False])
    # the failure at (2, 2.5) cuts either the right side or the top: the larger box wins
    assert largest_empty_box(y, h, ok) == (-3.0, 3.0, -2.0, 2.0)
    ok[0] = False  # the origin fails: no region
    assert largest_empty_box(y, h, ok) is None


def test_the_figures_are_drawn(tmp_path):
    records = _grid()
    one = satisfaction_figure(records, tmp_path / "fig12.png", specs=("phi",), paper_region={"dy": (-6, 7), "dh": (-9, 8)})
    six = satisfaction_figure(records, tmp_path / "fig13.png")
    assert one.stat().st_size > 10_000 and six.stat().st_size > one.stat().st_size
