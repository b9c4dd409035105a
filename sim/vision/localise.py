"""Rough localisation of the runway in the frame (paper §II.A, step 1).

The paper masks the image with a YOLO box; no pre-trained weights can be had here, so the
default stage predicts the box from the previous estimate: the reference's runway region,
carried into this frame by the previous frame's ground homography (the runway moves little
between frames at 30 Hz).  On a cold start (first frame, after a loss) it takes the
reference's own region with a wide margin, which holds while the aircraft is near the
approach path; when the estimator has a pose to start from (the instruments' pose at the
hand-over, the last good pose after a loss) it predicts the region from that pose instead,
with a margin for its attitude error, and never larger than the cold region.  Any object
with ``locate(...)`` can replace it (a detector trained on rendered frames, say).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from .frame import Frame
from .references import Reference

Roi = tuple[int, int, int, int]


class Localiser(Protocol):
    def locate(self, image: Frame, ref: Reference, h_ground_prev: np.ndarray | None,
               prior: tuple[np.ndarray, float] | None = None) -> Roi | None:
        """Region of the frame (x0, y0, x1, y1) that holds the runway, or None if it is not in view.

        ``h_ground_prev``: the last frame's ground homography (the warm start); without it,
        ``prior``: the ground homography of the pose expected and how many pixels it may be off."""


def _bbox(pts: np.ndarray, margin: float, size: tuple[int, int]) -> Roi | None:
    w, h = size
    x0, y0 = pts.min(axis=0) - margin
    x1, y1 = pts.max(axis=0) + margin
    x0, y0, x1, y1 = int(max(np.floor(x0), 0)), int(max(np.floor(y0), 0)), int(min(np.ceil(x1), w)), \
        int(min(np.ceil(y1), h))
    if x1 - x0 < 8 or y1 - y0 < 8:
        return None
    return x0, y0, x1, y1


def _at_most(roi: Roi, side: tuple[float, float]) -> Roi:
    """``roi`` cut about its centre to at most ``side`` = (width, height) pixels."""
    x0, y0, x1, y1 = roi
    cx, cy = (x0 + x1) / 2.0, (y0 + y1) / 2.0
    w, h = min(x1 - x0, int(side[0])), min(y1 - y0, int(side[1]))
    nx0, ny0 = max(x0, int(round(cx - w / 2.0))), max(y0, int(round(cy - h / 2.0)))
    return nx0, ny0, min(x1, nx0 + w), min(y1, ny0 + h)


@dataclass(frozen=True)
class PredictedLocaliser:
    margin_px: float = 12.0
    cold_margin_px: float = 60.0
    cold_grow: float = 0.5  # the cold region grows by this fraction of its size on each side

    def locate(self, image: Frame, ref: Reference, h_ground_prev: np.ndarray | None,
               prior: tuple[np.ndarray, float] | None = None) -> Roi | None:
        size = (image.shape[1], image.shape[0])
        if h_ground_prev is None:
            x0, y0, x1, y1 = ref.roi
            grow = self.cold_grow * max(x1 - x0, y1 - y0) + self.cold_margin_px
            poly = None if prior is None else project_clipped(prior[0], ref.region_w[:, :2])
            if poly is None:
                box = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], float)
                return _bbox(box, grow, size)
            # far out the cold region is four to ten times this one's area, and SIFT on it (at
            # the reference's enlargement of 3) cost 110-120 ms a frame against 10-30 ms
            roi = _bbox(poly, max(self.margin_px, ref.margin_px) + prior[1], size)
            # ... but never larger than the cold region: a pose refused as a jump (the track of
            # refused poses the estimator searches) can put the runway anywhere and at any size,
            # and SIFT at the far enlargement on what it predicted cost 0.4 s a frame for a
            # 329 x 216 px region, 1.4-2.3 s for the whole frame (bench_vision's fixed frames,
            # ideal and off-path sequences)
            return None if roi is None else _at_most(roi, (x1 - x0 + 2 * grow, y1 - y0 + 2 * grow))
        poly = project_clipped(h_ground_prev, ref.region_w[:, :2])
        if poly is None:  # the region is behind the camera: not in view
            return None
        return _bbox(poly, max(self.margin_px, ref.margin_px), size)


def project_clipped(h_ground: np.ndarray, quad_ne: np.ndarray, near: float = 1e-3) -> np.ndarray | None:
    """Image of a ground polygon through a ground homography, clipped to in front of the camera.

    For H = K [r1 r2 t] the third homogeneous coordinate of a ground point is its depth along
    the optical axis, so clipping at w > 0 is clipping at the camera's image plane."""
    hom = np.c_[quad_ne, np.ones(len(quad_ne))] @ h_ground.T  # h_ground oriented: register.orient
    out = []
    n = len(hom)
    for i in range(n):
        a, b = hom[i], hom[(i + 1) % n]
        if a[2] > near:
            out.append(a)
        if (a[2] > near) != (b[2] > near):
            s = (near - a[2]) / (b[2] - a[2])
            out.append(a + s * (b - a))
    if len(out) < 3:
        return None
    pts = np.array(out)
    return pts[:, :2] / pts[:, 2:3]
