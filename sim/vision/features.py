"""SIFT features inside a region of interest.

OpenCV's SIFT doubles the image before building its pyramid; on a 640x480 frame that
costs ~90 ms on one core, three times the frame budget.  Detecting on the region of
interest (the rough runway localisation) scaled so that its longer side is at most
``max_side`` pixels keeps the cost to a few milliseconds, and the sub-pixel keypoints,
averaged by the homography fit over many matches, still place the landmarks to a
fraction of a pixel (measured in tests/test_vision_register.py).  The region is read from
the frame at that scale (:mod:`.frame`: a rendered view draws only it).

SIFT remains the largest cost of a registered frame (3-4 ms).  Less resolution was tried
and measured on the fixed frames of bench/bench_vision.py: a longest side of 240 px made
no difference (few regions are larger); enlarging small regions less (``min_side`` 100-120,
``max_scale`` 2-2.5) or two layers per octave lost frames near the threshold (a pose in
49-51 % of the frames below 50 m against 60 %) and far out.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .frame import Frame, as_frame


@dataclass(frozen=True)
class FeatureConfig:
    nfeatures: int = 400
    contrast_threshold: float = 0.02  # below OpenCV's 0.04: the runway paint on asphalt is low contrast far out
    edge_threshold: float = 10.0
    sigma: float = 1.6
    max_side: int = 400  # longer side of the region after scaling, pixels
    min_side: int = 160  # regions smaller than this are enlarged (far runway: a few dozen pixels)
    max_scale: float = 3.0


_SIFT: dict = {}


def _sift(cfg: FeatureConfig):
    import cv2

    # a cache of detector objects, not of results: creating one costs ~1 ms
    if cfg not in _SIFT:
        _SIFT[cfg] = cv2.SIFT_create(nfeatures=cfg.nfeatures, contrastThreshold=cfg.contrast_threshold,
                                     edgeThreshold=cfg.edge_threshold, sigma=cfg.sigma)
    return _SIFT[cfg]


def detection_scale(roi: tuple[int, int, int, int], cfg: FeatureConfig = FeatureConfig()) -> float:
    """Resampling factor for a region: small regions are enlarged, large ones reduced.

    A reference keeps its factor and frames matched against it are resampled by the same
    one, so that both are detected at the same scale of the runway."""
    side = max(roi[2] - roi[0], roi[3] - roi[1], 1)
    if side > cfg.max_side:
        return cfg.max_side / side
    if side < cfg.min_side:
        return min(cfg.min_side / side, cfg.max_scale)
    return 1.0


def detect(image: np.ndarray | Frame, roi: tuple[int, int, int, int], cfg: FeatureConfig = FeatureConfig(),
           scale: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Keypoint pixels (n, 2, full-image coordinates) and descriptors (n, 128) inside ``roi``
    of an image or a frame (:mod:`.frame`)."""
    x0, y0, x1, y1 = roi
    if x1 - x0 < 8 or y1 - y0 < 8:
        return np.zeros((0, 2), np.float32), np.zeros((0, 128), np.float32)
    if scale is None:
        scale = detection_scale(roi, cfg)
    crop = as_frame(image).region(roi, scale)
    kps, desc = _sift(cfg).detectAndCompute(crop, None)
    if desc is None or not kps:
        return np.zeros((0, 2), np.float32), np.zeros((0, 128), np.float32)
    pts = np.array([k.pt for k in kps], np.float32)
    # resize maps pixel centres as (p + 0.5) * s - 0.5
    pts = (pts + 0.5) / scale - 0.5 + np.array([x0, y0], np.float32)
    return pts, desc.astype(np.float32)
