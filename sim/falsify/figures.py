"""Satisfaction-distribution plots of a two-parameter campaign (the paper's Figures 12–13).

One panel per specification (Φ, Φ1..Φ5): each run is a cell at its (dy, dh), green when the
specification is satisfied, red when violated, grey when unknown (e.g. a Φi left undecided
by an early stop).  The acceptable region — the largest rectangle of grid cells around
(0, 0) in which every run satisfies Φ — is drawn in black, the paper's region dashed.
matplotlib with the Agg backend, no pyplot (no global figure state).
"""

from __future__ import annotations

from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from .evaluate import RunRecord

COLOURS = {"satisfied": "#2e9d4a", "violated": "#d23c3c", "unknown": "#b8b8b8"}
SPECS = ("phi", "phi1", "phi2", "phi3", "phi4", "phi5")
LABELS = {"phi": "Φ", "phi1": "Φ1", "phi2": "Φ2", "phi3": "Φ3", "phi4": "Φ4", "phi5": "Φ5"}


def grid_of(records: Sequence[RunRecord], px: str, py: str, spec: str = "phi"):
    """(xs, ys, status[iy, ix]) over the distinct values of two parameters."""
    xs = sorted({r.params[px] for r in records})
    ys = sorted({r.params[py] for r in records})
    status = np.full((len(ys), len(xs)), "", dtype=object)
    for r in records:
        status[ys.index(r.params[py]), xs.index(r.params[px])] = r.statuses.get(spec, "unknown")
    return xs, ys, status


def acceptable_region(records: Sequence[RunRecord], px: str = "dy", py: str = "dh",
                      spec: str = "phi") -> dict[str, tuple[float, float]] | None:
    """The largest rectangle of grid cells containing the cell nearest (0, 0) where every run satisfies."""
    xs, ys, status = grid_of(records, px, py, spec)
    ok = (status == "satisfied").astype(int)
    cx = int(np.argmin(np.abs(np.asarray(xs, float))))
    cy = int(np.argmin(np.abs(np.asarray(ys, float))))
    if not ok[cy, cx]:
        return None
    sums = np.zeros((len(ys) + 1, len(xs) + 1), int)
    sums[1:, 1:] = ok.cumsum(0).cumsum(1)
    best, best_area = None, -1
    for y0 in range(cy + 1):
        for y1 in range(cy, len(ys)):
            for x0 in range(cx + 1):
                for x1 in range(cx, len(xs)):
                    n = (y1 - y0 + 1) * (x1 - x0 + 1)
                    if n <= best_area:
                        continue
                    s = sums[y1 + 1, x1 + 1] - sums[y0, x1 + 1] - sums[y1 + 1, x0] + sums[y0, x0]
                    if s == n:
                        best, best_area = (x0, x1, y0, y1), n
    x0, x1, y0, y1 = best
    return {px: (float(xs[x0]), float(xs[x1])), py: (float(ys[y0]), float(ys[y1]))}


def satisfaction_figure(records: Sequence[RunRecord], path: str | Path, px: str = "dy", py: str = "dh",
                        title: str = "", paper_region: Mapping[str, tuple[float, float]] | None = None) -> Path:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.patches import Patch, Rectangle

    fig = Figure(figsize=(13, 8.4), dpi=90)
    FigureCanvasAgg(fig)
    region = acceptable_region(records, px, py)
    for k, spec in enumerate(SPECS):
        ax = fig.add_subplot(2, 3, k + 1)
        xs, ys, status = grid_of(records, px, py, spec)
        dx = (xs[1] - xs[0]) if len(xs) > 1 else 1.0
        dyy = (ys[1] - ys[0]) if len(ys) > 1 else 1.0
        for iy, yv in enumerate(ys):
            for ix, xv in enumerate(xs):
                ax.add_patch(Rectangle((xv - dx / 2, yv - dyy / 2), dx, dyy,
                                       color=COLOURS.get(status[iy, ix], "white"), lw=0))
        n_ok = int((status == "satisfied").sum())
        ax.set_title(f"{LABELS[spec]}: {n_ok}/{status.size} satisfied", fontsize=10)
        ax.set_xlim(xs[0] - dx / 2, xs[-1] + dx / 2)
        ax.set_ylim(ys[0] - dyy / 2, ys[-1] + dyy / 2)
        ax.set_xlabel(f"{px} (m)")
        ax.set_ylabel(f"{py} (m)")
        if spec == "phi" and region:
            (a, b), (c, d) = region[px], region[py]
            ax.add_patch(Rectangle((a - dx / 2, c - dyy / 2), b - a + dx, d - c + dyy, fill=False, lw=2,
                                   color="black"))
        if spec == "phi" and paper_region and px in paper_region and py in paper_region:
            (a, b), (c, d) = paper_region[px], paper_region[py]
            ax.add_patch(Rectangle((a, c), b - a, d - c, fill=False, lw=1.6, ls="--", color="navy"))
    handles = [Patch(color=c, label=s) for s, c in COLOURS.items()]
    handles += [Patch(fill=False, color="black", label="acceptable region (here)")]
    if paper_region:
        handles += [Patch(fill=False, ls="--", color="navy", label="the paper's region")]
    fig.legend(handles=handles, loc="lower center", ncol=len(handles), fontsize=9)
    fig.suptitle(title or "satisfaction over the initial deviations")
    fig.tight_layout(rect=(0, 0.05, 1, 0.96))
    path = Path(path)
    fig.savefig(path)
    return path


def robustness_figure(records: Sequence[RunRecord], path: str | Path, px: str = "dy", py: str = "dh",
                      title: str = "") -> Path:
    """The objective (worst normalised margin) over the grid: how far each run is from failing."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.colors import TwoSlopeNorm
    from matplotlib.figure import Figure

    xs = sorted({r.params[px] for r in records})
    ys = sorted({r.params[py] for r in records})
    z = np.full((len(ys), len(xs)), np.nan)
    for r in records:
        z[ys.index(r.params[py]), xs.index(r.params[px])] = r.objective
    fig = Figure(figsize=(6.4, 5.2), dpi=90)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    lo, hi = float(np.nanmin(z)), float(np.nanmax(z))
    norm = TwoSlopeNorm(vcenter=0.0, vmin=min(lo, -1e-3), vmax=max(hi, 1e-3))
    dx = (xs[1] - xs[0]) / 2 if len(xs) > 1 else 0.5
    dyy = (ys[1] - ys[0]) / 2 if len(ys) > 1 else 0.5
    im = ax.imshow(z, origin="lower", cmap="RdYlGn", norm=norm, aspect="auto",
                   extent=(xs[0] - dx, xs[-1] + dx, ys[0] - dyy, ys[-1] + dyy))
    fig.colorbar(im, ax=ax, label="worst normalised margin of Φ1..Φ5 (< 0: violated)")
    ax.set_xlabel(f"{px} (m)")
    ax.set_ylabel(f"{py} (m)")
    ax.set_title(title or f"robustness over {px}, {py} (min {lo:.3g}, max {hi:.3g})", fontsize=10)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path)
    return path
