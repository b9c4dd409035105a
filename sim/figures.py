"""The paper's landing-path figures: the path in the vertical and horizontal planes against
the glidepath (and the Φ5 / Φ4 envelopes), with what the controllers saw when it differs
from the truth.  matplotlib with the Agg backend (no display needed)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from specmon import signals as S
from specmon.trace import Trace

from .glideslope import Glidepath, waypoints


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def landing_path_figures(trace: Trace | list[Trace], out_dir: str | Path, stem: str = "landing",
                         spec_values: dict | None = None, labels: list[str] | None = None) -> list[Path]:
    """Write ``{stem}-vertical.png`` and ``{stem}-horizontal.png``; return their paths.

    Several traces (the same scenario from different initial deviations, as the paper's
    figures) are drawn over each other; the first one sets the runway and the window.
    """
    plt = _pyplot()
    traces = list(trace) if isinstance(trace, (list, tuple)) else [trace]
    trace = traces[0]
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    v = dict(alpha=3.0, alpha_h=0.7, d=304.8, t=304.8, beta=2.0, d_r=3048.0) | dict(spec_values or {})
    sc = trace.meta.get("scenario", {})
    path = Glidepath(tch_m=float(sc.get("tch_m", trace.runway.tch_m if trace.runway else 6.096)),
                     gamma_deg=float(sc.get("gamma_deg", 3.0)))
    x0 = float(trace.meta.get("window_from_x", 800.0))
    x_all = np.concatenate([t[S.X] for t in traces])
    xs = np.linspace(max(x_all.max(), x0), min(x_all.min(), 0.0), 200)
    tan = lambda deg: np.tan(np.radians(deg))  # noqa: E731
    label = f"{trace.aircraft.get('type', 'sim')} · {trace.runway.name if trace.runway else ''}"
    est = len(traces) == 1 and trace.has("est_x", "est_h") and not (np.array_equal(trace["est_x"], trace["true_x"])
                                                and np.array_equal(trace["est_h"], trace["true_h"])
                                                and np.array_equal(trace["est_y"], trace["true_y"]))
    files = []

    fig, ax = plt.subplots(figsize=(8, 4.2))
    ax.plot(xs, path.height(xs), "k--", lw=1, label=f"glidepath {path.gamma_deg:g}°, TCH {path.tch_m:.1f} m")
    if trace.runway is not None and xs[0] > 0:
        wp = waypoints(trace.runway, path, float(xs[0]), spacing_m=100.0)
        ax.plot(wp.x, wp.h, "k.", ms=3, label="glideslope waypoints (every 100 m)")
    ax.fill_between(xs, (xs + v["d"] - v["t"]) * tan(v["alpha"] - v["alpha_h"]),
                    (xs + v["d"] + v["t"]) * tan(v["alpha"] + v["alpha_h"]), color="tab:green", alpha=0.12,
                    label="Φ5 envelope")
    _paths(ax, traces, S.H, labels)
    if est:
        ax.plot(trace["est_x"], trace["est_h"], ".", color="tab:orange", ms=2, label="seen by the controllers")
    ax.axvline(x0, color="grey", lw=0.8, ls=":")
    ax.text(x0, ax.get_ylim()[1], f" x0 = {x0:g} m", va="top", fontsize=8, color="grey")
    files.append(_finish(plt, fig, ax, "h, height above the threshold (m)",
                         f"Landing path, vertical plane ({label})", "lower left", out / f"{stem}-vertical.png"))

    fig, ax = plt.subplots(figsize=(8, 4.2))
    ax.axhline(0.0, color="k", ls="--", lw=1, label="centreline")
    cone = (xs + v["d_r"]) * tan(v["beta"])
    ax.fill_between(xs, -cone, cone, color="tab:green", alpha=0.12, label="Φ4 envelope")
    _paths(ax, traces, S.Y, labels)
    if est:
        ax.plot(trace["est_x"], trace["est_y"], ".", color="tab:orange", ms=2, label="seen by the controllers")
    span = max(max(float(np.nanmax(np.abs(t[S.Y]))) for t in traces) * 1.5, 5.0)
    ax.set_ylim(-span, span)
    ax.axvline(x0, color="grey", lw=0.8, ls=":")
    files.append(_finish(plt, fig, ax, "y, lateral deviation (m, + left)",
                         f"Landing path, horizontal plane ({label})", "upper right", out / f"{stem}-horizontal.png"))
    return files


def _finish(plt, fig, ax, ylabel: str, title: str, legend_loc: str, path: Path) -> Path:
    """The axes both landing-path figures share, then the file."""
    ax.set_xlabel("x, distance before the threshold (m)")
    ax.set_ylabel(ylabel)
    ax.invert_xaxis()
    ax.set_title(title)
    ax.legend(fontsize=8, loc=legend_loc)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def _paths(ax, traces: list[Trace], signal: str, labels: list[str] | None) -> None:
    if len(traces) == 1:
        ax.plot(traces[0][S.X], traces[0][signal], color="tab:blue", lw=1.5, label="aircraft (truth)")
        return
    for i, tr in enumerate(traces):
        label = labels[i] if labels else ("aircraft (truth)" if i == 0 else None)
        ax.plot(tr[S.X], tr[signal], lw=1.0, alpha=0.8, label=label)
