"""Satisfaction over the initial deviations (the paper's Figures 12–13).

Each run is a point at the deviation it actually had at x0 (its record's
``deviation_at_x0``: y, and h above the glideslope, at the first sample below x0), as the
paper plots them ("irregular plots": the controllers' limits make the deviation at x0
differ from the commanded dy, dh): a green dot when the specification is satisfied, a red
cross when violated, grey when unknown.  A record without that measurement (an older
campaign) is drawn at its commanded (dy, dh).  The acceptable region is the largest
axis-aligned rectangle around the origin that holds no violated (or unknown) run, reported
as the extent of the satisfied runs inside it; it is drawn in black, the paper's dashed.
matplotlib with the Agg backend, no pyplot (no global figure state).
"""

from __future__ import annotations

from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from .evaluate import RunRecord

COLOURS = {"satisfied": "#2e9d4a", "violated": "#d23c3c", "unknown": "#9a9a9a"}
MARKERS = {"satisfied": "o", "violated": "x", "unknown": "s"}
SPECS = ("phi", "phi1", "phi2", "phi3", "phi4", "phi5")
LABELS = {"phi": "Φ", "phi1": "Φ1", "phi2": "Φ2", "phi3": "Φ3", "phi4": "Φ4", "phi5": "Φ5"}


def deviation_points(records: Sequence[RunRecord], px: str = "dy", py: str = "dh",
                     spec: str = "phi") -> tuple[np.ndarray, np.ndarray, np.ndarray, bool]:
    """(y, h, statuses, measured): each run at its deviation at x0 (``measured``) or, for
    records without one, at its parameters ``px``, ``py``."""
    measured = all(r.deviation_at_x0 for r in records)
    if measured:
        y = [r.deviation_at_x0["y"] for r in records]
        h = [r.deviation_at_x0["h"] for r in records]
    else:
        y = [float(r.params[px]) for r in records]
        h = [float(r.params[py]) for r in records]
    status = np.array([r.statuses.get(spec, "unknown") for r in records], dtype=object)
    return np.asarray(y, float), np.asarray(h, float), status, measured


def largest_empty_box(y: np.ndarray, h: np.ndarray, ok: np.ndarray) -> tuple[float, float, float, float] | None:
    """The extent (y0, y1, h0, h1) of the ``ok`` points inside the largest open rectangle
    around (0, 0) that holds no point that is not ``ok`` (its edges on those points)."""
    bad_y, bad_h = y[~ok], h[~ok]
    lefts = np.r_[-np.inf, bad_y[bad_y < 0]]
    rights = np.r_[np.inf, bad_y[bad_y > 0]]
    best, best_area = None, -1.0
    for a in lefts:
        for b in rights:
            inside = (bad_y > a) & (bad_y < b)
            hs = bad_h[inside]
            if np.any(hs == 0):
                continue
            c = hs[hs < 0].max(initial=-np.inf)
            d = hs[hs > 0].min(initial=np.inf)
            sel = ok & (y > a) & (y < b) & (h > c) & (h < d)
            if not sel.any():
                continue
            box = (float(y[sel].min()), float(y[sel].max()), float(h[sel].min()), float(h[sel].max()))
            area = (box[1] - box[0]) * (box[3] - box[2])
            if area > best_area and box[0] <= 0 <= box[1] and box[2] <= 0 <= box[3]:
                best, best_area = box, area
    return best


def acceptable_region(records: Sequence[RunRecord], px: str = "dy", py: str = "dh",
                      spec: str = "phi") -> dict[str, tuple[float, float]] | None:
    """The acceptable region (the module's docstring) over the deviations at x0, keyed by
    ``px``, ``py``; None when no rectangle around the origin holds only satisfied runs."""
    if not records:
        return None
    y, h, status, _ = deviation_points(records, px, py, spec)
    box = largest_empty_box(y, h, status == "satisfied")
    return None if box is None else {px: (box[0], box[1]), py: (box[2], box[3])}


def satisfaction_figure(records: Sequence[RunRecord], path: str | Path, px: str = "dy", py: str = "dh",
                        title: str = "", paper_region: Mapping[str, tuple[float, float]] | None = None,
                        specs: Sequence[str] = SPECS) -> Path:
    """One panel per specification in ``specs`` (Figure 13: Φ1..Φ5; Figure 12: Φ alone)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch, Rectangle

    cols = min(3, len(specs))
    rows = (len(specs) + cols - 1) // cols
    fig = Figure(figsize=(max(4.4 * cols, 6.4), 4.0 * rows + (1.2 if cols == 1 else 0.6)), dpi=90)
    FigureCanvasAgg(fig)
    region = acceptable_region(records, px, py)
    measured = True
    for k, spec in enumerate(specs):
        ax = fig.add_subplot(rows, cols, k + 1)
        y, h, status, measured = deviation_points(records, px, py, spec)
        for st in ("satisfied", "unknown", "violated"):
            sel = status == st
            if sel.any():
                ax.scatter(y[sel], h[sel], s=16 if st != "violated" else 22, c=COLOURS[st], marker=MARKERS[st],
                           linewidths=1.2)
        n_ok = int((status == "satisfied").sum())
        ax.set_title(f"{LABELS[spec]}: {n_ok}/{len(status)} satisfied", fontsize=10)
        ax.set_xlabel("y at x0 (m)" if measured else f"{px} (m)")
        ax.set_ylabel("h above the glideslope at x0 (m)" if measured else f"{py} (m)")
        ax.grid(alpha=0.3)
        if spec == "phi" and region:
            (a, b), (c, d) = region[px], region[py]
            ax.add_patch(Rectangle((a, c), b - a, d - c, fill=False, lw=2, color="black"))
        if spec == "phi" and paper_region and px in paper_region and py in paper_region:
            (a, b), (c, d) = paper_region[px], paper_region[py]
            ax.add_patch(Rectangle((a, c), b - a, d - c, fill=False, lw=1.6, ls="--", color="navy"))
    handles = [Line2D([], [], ls="", marker=MARKERS[s], color=c, label=s) for s, c in COLOURS.items()]
    handles += [Patch(fill=False, color="black", label="acceptable region (here)")]
    if paper_region:
        handles += [Patch(fill=False, ls="--", color="navy", label="the paper's region")]
    fig.legend(handles=handles, loc="lower center", ncol=len(handles) if cols > 1 else 3, fontsize=9)
    fig.suptitle(title or "satisfaction over the deviations at x0")
    fig.tight_layout(rect=(0, 0.06 if cols > 1 else 0.13, 1, 0.95))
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
    ax.set_xlabel(f"{px} (m, commanded)")
    ax.set_ylabel(f"{py} (m, commanded)")
    ax.set_title(title or f"robustness over {px}, {py} (min {lo:.3g}, max {hi:.3g})", fontsize=10)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path)
    return path
