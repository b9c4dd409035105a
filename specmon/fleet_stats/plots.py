"""The statistics' plots, as base64 PNG for the page (matplotlib, Agg, no pyplot).

Each function returns None when there is nothing to draw (no approach decided, no violation).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from ..report.html import _figure, _mpl, _png
from . import Stats, display_id

UNSTABLE, STABLE, UNKNOWN_C = "#cf222e", "#1a7f37", "#bf8700"
MAX_BARS = 25  # runways in the rate plot: the busiest


def runway_rates(st: Stats) -> str | None:
    r = st.rates("runway")
    r = r[r["approaches"] > 0].head(MAX_BARS)
    if r.empty:
        return None
    r = r.iloc[::-1]
    fig = _figure(9.0, 1.2 + 0.32 * len(r), cols=2, right=0.3)
    ax, axu = fig.subplots(1, 2, sharey=True, gridspec_kw={"width_ratios": [3, 1]})
    fig.subplots_adjust(left=0.2)  # room for the runway names
    y = np.arange(len(r))
    rate = r["unstable_rate"].to_numpy(float) * 100
    lo, hi = r["ci_low"].to_numpy(float) * 100, r["ci_high"].to_numpy(float) * 100
    ok = np.isfinite(rate)
    ax.errorbar(rate[ok], y[ok], xerr=[rate[ok] - lo[ok], hi[ok] - rate[ok]], fmt="o", color=UNSTABLE,
                ecolor="#57606a", capsize=3)
    ax.set_yticks(y, [_mpl(f"{a}  (n={n})") for a, n in zip(r["runway"], r["approaches"])])
    ax.set_xlabel("unstable rate among decided approaches (%)")
    ax.set_xlim(0, 100)
    ax.grid(axis="x", alpha=0.3)
    axu.barh(y, r["unknown_rate"].to_numpy(float) * 100, color=UNKNOWN_C)
    axu.set_xlabel("unknown (%)")
    axu.set_xlim(0, 100)
    return _png(fig)


def first_violation_heights(st: Stats) -> str | None:
    h = st.first_violation_heights()
    h = h[np.isfinite(h["h_ft"].to_numpy(float))] if len(h) else h
    if h.empty:
        return None
    fig = _figure(9.0, 3.4)
    ax = fig.subplots()
    top = max(1000.0, float(np.nanpercentile(h["h_ft"], 99)))
    bins = np.linspace(min(0.0, float(h["h_ft"].min())), top, 31)
    specs = [s for s in (display_id(s) for s in st.conjuncts) if s in set(h["spec"])]
    ax.hist([h.loc[h["spec"] == s, "h_ft"].clip(upper=top) for s in specs], bins=bins, stacked=True,
            label=[_mpl(s) for s in specs])
    ax.set_xlabel("height above the threshold at the first violation (ft)")
    ax.set_ylabel("unstable approaches")
    ax.invert_xaxis()  # from the gate down to the threshold, as the approach is flown
    ax.legend(title="first failing", fontsize=8)
    return _png(fig)


def margin_histograms(st: Stats) -> str | None:
    specs = [s for s in st.spec_ids if len(st.margin_values(s))]
    if not specs:
        return None
    cols = min(3, len(specs))
    rows = (len(specs) + cols - 1) // cols
    fig = _figure(9.0, 0.9 + 2.2 * rows, rows=rows, cols=cols)
    axes = np.atleast_1d(fig.subplots(rows, cols)).ravel()
    for ax, sid in zip(axes, specs):
        v = np.clip(st.margin_values(sid), -2.0, 1.0)
        ax.hist(v[v < 0], bins=np.linspace(-2, 0, 21), color=UNSTABLE)
        ax.hist(v[v >= 0], bins=np.linspace(0, 1, 11), color=STABLE)
        ax.axvline(0, color="#1f2328", lw=0.8)
        ax.set_title(_mpl(f"{display_id(sid)} (n={len(v)})"), fontsize=9)
        ax.set_xlabel("normalised margin (clipped to [−2, 1])", fontsize=8)
    for ax in axes[len(specs):]:
        ax.set_visible(False)
    return _png(fig)


def time_series(st: Stats) -> str | None:
    r = st.rates("day")
    if r.empty:
        return None
    days = pd.to_datetime(r["day"])
    fig = _figure(9.0, 4.2, rows=2)
    ax, axn = fig.subplots(2, 1, sharex=True)
    rate = r["unstable_rate"].to_numpy(float) * 100
    ax.fill_between(days, r["ci_low"].to_numpy(float) * 100, r["ci_high"].to_numpy(float) * 100,
                    color=UNSTABLE, alpha=0.2, step="mid", label="95 % Wilson interval")
    ax.plot(days, rate, "o-", color=UNSTABLE, ms=3, label="unstable rate (decided approaches)")
    ax.plot(days, r["unknown_rate"].to_numpy(float) * 100, "--", color=UNKNOWN_C, label="unknown share")
    ax.set_ylabel("%")
    ax.set_ylim(0, 100)
    ax.legend(fontsize=8, loc="upper left")
    axn.bar(days, r["approaches"], color="#57606a", width=0.8)
    axn.set_ylabel("approaches")
    fig.autofmt_xdate()
    return _png(fig)
