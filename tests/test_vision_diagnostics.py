"""Table 3 and the perception monitor on traces with known errors."""

import numpy as np
import pandas as pd
import pytest

from specmon.sim.vision.diagnostics import (PAPER_TABLE3, TABLE2_BOUNDS, PerceptionBound, errors_by_distance,
                                    perception_monitor, table3, table3_beside_paper)


def _trace(n=101):
    t = np.linspace(0, 10, n)
    x = 900 - 80 * t
    d = {"time": t}
    for s in ("x", "y", "h", "theta", "phi", "psi", "u"):
        d["true_" + s] = np.zeros(n)
        d["est_" + s] = np.zeros(n)
    d["true_x"] = x
    d["est_x"] = x + 2.0
    d["true_h"] = 4.57 + 0.0524 * x
    d["est_h"] = d["true_h"] + 0.5 * np.sin(t)
    return pd.DataFrame(d)


def test_table3_is_mean_and_std_of_absolute_errors_on_the_window():
    d = _trace()
    w = d[d.true_x < 800]
    t3 = table3(d)
    assert t3.loc["mean", "x"] == pytest.approx(2.0) and t3.loc["std", "x"] == pytest.approx(0.0)
    e = np.abs(0.5 * np.sin(w.time.to_numpy()))
    assert t3.loc["mean", "h"] == pytest.approx(e.mean()) and t3.loc["std", "h"] == pytest.approx(e.std())
    both = table3_beside_paper({"vision": d})
    assert both.loc[("vision", "mean", "paper"), "x"] == PAPER_TABLE3["vision"]["x"][0]
    # several sources beside one paper row, runs pooled
    rows = table3_beside_paper({("vision", "nominal"): [d, d], ("vision", "ideal"): d})
    assert list(rows.xs("mean", level="stat").index) == [("vision", "paper"), ("vision", "nominal"),
                                                         ("vision", "ideal")]
    assert rows.loc[("vision", "mean", "nominal"), "h"] == pytest.approx(t3.loc["mean", "h"])


def test_monitor_says_when_and_how_far():
    d = _trace()
    d.loc[(d.time >= 3) & (d.time <= 4), "est_y"] = 8.0  # 1.5 m beyond the 6.5 m bound
    v = {x.state: x for x in perception_monitor(d)}
    assert v["y"].status == "violated"
    assert v["y"].first_violation["t"] == pytest.approx(3.0)
    assert v["y"].intervals == [(pytest.approx(3.0), pytest.approx(4.0))]
    assert v["y"].robustness == pytest.approx(-1.5)
    assert v["psi"].status == "satisfied" and v["psi"].robustness == pytest.approx(2.5)
    assert v["x"].status == "satisfied"  # 2 m against 15 % of x (x < 800 m)
    d2 = d.copy()
    d2["est_x"] = d2.true_x * 1.2
    assert {x.state: x.status for x in perception_monitor(d2)}["x"] == "violated"


def test_unknown_not_satisfied_without_estimates():
    d = _trace().drop(columns=["est_theta"])
    v = {x.state: x for x in perception_monitor(d)}
    assert v["theta"].status == "unknown" and "est_theta" in v["theta"].reason
    d = _trace()
    d.loc[5:, "est_phi"] = np.nan
    assert {x.state: x.status for x in perception_monitor(d)}["phi"] == "unknown"
    only = perception_monitor(_trace(), bounds=[PerceptionBound("y", abs=0.1)])
    assert len(only) == 1 and only[0].status == "satisfied"
    assert len(TABLE2_BOUNDS) == 7


def test_errors_by_distance():
    d = _trace()
    d["est_y"] = np.where(d.true_x < 400, 1.0, 3.0)
    by = errors_by_distance(d, edges=(0.0, 400.0, 800.0))
    assert by["y"].tolist() == [1.0, 3.0] and by["x"].tolist() == [2.0, 2.0]
    assert by["samples"].sum() == ((d.true_x > 0) & (d.true_x <= 800)).sum()
