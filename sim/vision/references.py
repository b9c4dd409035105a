"""The stack of reference images on the ideal approach path, with their landmark pixels.

The paper registers each frame against reference images rendered (in X-Plane) on the ideal
approach path with the landmark pixels annotated by hand.  Here they are rendered by the
same camera model, and their landmarks are annotated exactly by projection.  The stack is a
deterministic function of the runway, the camera, the scene seed and the spacing: built on
demand, kept on disk for the next process (:mod:`.stackstore`) and in memory for the next run.

Spacing: a reference every ``ratio`` of the distance to the landmarks in use, at least
``min_step_m`` apart, so that adjacent references differ in scale by a few per cent (SIFT
matches across that comfortably) and an aircraft at 50 m/s filmed at 30 frames per second
advances by less than the two references the best-index search looks ahead.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property, lru_cache

import numpy as np

from ..camera import Camera, Pose, RunwayScene
from ..camera import markings as mk
from ..camera.scene import resample, visible_polygon
from .align import Template
from .features import FeatureConfig, detect, detection_scale

#: below this distance to the threshold the runway corners leave the image (paper §II.A)
SWITCH_X_M = 20.0


@dataclass(frozen=True)
class StackConfig:
    x_max_m: float = 850.0  # a little beyond the 800 m where the estimator engages
    x_min_m: float = -60.0  # past the threshold, towards the touchdown point
    ratio: float = 0.05
    min_step_m: float = 1.5
    theta_deg: float = 0.0  # pitch of the reference views
    switch_x_m: float = SWITCH_X_M
    features: FeatureConfig = field(default_factory=FeatureConfig)
    # around the feature region's image: (pixels, fraction of its size up to 100 px), for the
    # features and for the intensity template
    feature_margin: tuple[float, float] = (6.0, 0.25)
    template_margin: tuple[float, float] = (6.0, 0.25)
    # the intensity template: the region resampled so that its longer side is about this
    template_side: int = 150
    template_max_scale: float = 2.0


@dataclass(frozen=True)
class Reference:
    index: int
    pose: Pose
    landmark_set: str  # "corners" or "aiming"
    landmarks_px: np.ndarray  # (k, 2) exact pixels of the landmarks
    ground_h: np.ndarray  # ground (N, E, 1) -> pixel homography of the reference view
    roi: tuple[int, int, int, int]  # x0, y0, x1, y1 of the region whose features are kept
    points: np.ndarray  # (n, 2) float32 keypoint pixels
    descriptors: np.ndarray  # (n, 128) float32 SIFT descriptors
    region_w: np.ndarray  # (4, 3) the world quadrilateral the features come from
    margin_px: float  # around its image in ``roi``
    scale: float  # resampling of the region before SIFT; frames matched to it use the same
    template: Template  # the image inside ``template_roi`` at ``template_scale``: for the intensity refinement
    template_scale: float
    template_roi: tuple[int, int, int, int]

    @cached_property
    def ground_h_inv(self) -> np.ndarray:
        """pixel -> ground (N, E, 1): every registration with a warm start composes it"""
        return np.linalg.inv(self.ground_h)


@dataclass(frozen=True)
class ReferenceStack:
    refs: tuple[Reference, ...]
    landmarks_w: dict  # landmark set -> (k, 3) world points
    config: StackConfig

    def __len__(self) -> int:
        return len(self.refs)

    def __getitem__(self, i: int) -> Reference:
        return self.refs[i]

    @cached_property
    def xs(self) -> np.ndarray:
        return np.array([r.pose.x for r in self.refs])

    def nearest(self, x: float) -> int:
        return int(np.argmin(np.abs(self.xs - x)))


def glidepath_pose(runway, x: float, theta_deg: float = 0.0) -> Pose:
    """The ideal approach path: on the centreline, at TCH + x·tan(glidepath), wings level."""
    h = runway.tch_m + x * math.tan(math.radians(runway.glidepath_deg))
    return Pose(x=x, y=0.0, h=max(h, 1.0), phi=0.0, theta=theta_deg, psi=0.0)


def reference_xs(config: StackConfig, aiming_start_m: float) -> list[float]:
    xs, x = [], config.x_max_m
    while x >= config.x_min_m:
        xs.append(x)
        dist = x if x >= config.switch_x_m else x + aiming_start_m
        x -= max(config.ratio * dist, config.min_step_m)
    return xs


def landmark_set_at(x: float, config: StackConfig) -> str:
    return "corners" if x >= config.switch_x_m else "aiming"


def _roi(poly: np.ndarray | None, size: tuple[int, int], margin: float) -> tuple[int, int, int, int]:
    w, h = size
    if poly is None:
        return 0, 0, 0, 0
    x0, y0 = np.floor(poly.min(axis=0) - margin)
    x1, y1 = np.ceil(poly.max(axis=0) + margin)
    return int(max(x0, 0)), int(max(y0, 0)), int(min(x1, w)), int(min(y1, h))


def feature_region_w(geom: mk.RunwayGeometry, which: str) -> np.ndarray:
    """The world quadrilateral whose features are used with each landmark set."""
    if which == "corners":
        return mk.corners(geom)
    ap_start, ap_len, ap_w, ap_gap = mk.aiming_point(geom.length_m)
    half = geom.width_m / 2
    return np.array([[ap_start - 120, -half, 0], [ap_start - 120, half, 0],
                     [ap_start + ap_len + 80, half, 0], [ap_start + ap_len + 80, -half, 0]])


def template_scale(roi: tuple[int, int, int, int], config: StackConfig) -> float:
    side = max(roi[2] - roi[0], roi[3] - roi[1], 1)
    scale = min(config.template_side / side, config.template_max_scale)
    return 1.0 if abs(scale - 1.0) < 0.05 else scale


def build_stack(runway, camera: Camera, scene: RunwayScene, config: StackConfig = StackConfig()) -> ReferenceStack:
    geom = scene.geometry
    ap_start = mk.aiming_point(geom.length_m)[0]
    refs = []
    for i, x in enumerate(reference_xs(config, ap_start)):
        pose = glidepath_pose(runway, x, config.theta_deg)
        which = landmark_set_at(x, config)
        view = scene.view(camera, pose)
        px, _ = camera.project(pose, mk.landmarks(geom, which))
        region = feature_region_w(geom, which)
        poly = visible_polygon(camera, pose, region)
        side = 0.0 if poly is None else float(np.ptp(poly, axis=0).max())
        margin = config.feature_margin[0] + config.feature_margin[1] * min(side, 100.0)
        roi = _roi(poly, camera.size, margin=margin)
        scale = detection_scale(roi, config.features)
        pts, desc = detect(view, roi, config.features, scale)
        # the grass round a far runway adds texture to align on (its SIFT matches are mostly wrong)
        t_roi = _roi(poly, camera.size, config.template_margin[0] + config.template_margin[1] * min(side, 100.0))
        t_scale = template_scale(t_roi, config)
        # resampled in floating point: grey levels rounded after an enlargement are steps
        template = Template.of(resample(view.region(t_roi).astype(np.float32), t_scale))
        refs.append(Reference(i, pose, which, px, camera.ground_homography(pose), roi, pts, desc, region, margin, scale,
                              template, t_scale, t_roi))
    lms = {w: mk.landmarks(geom, w) for w in mk.LANDMARK_SETS}
    return ReferenceStack(tuple(refs), lms, config)


@lru_cache(maxsize=4)
def cached_stack(runway, camera: Camera, scene_seed: int, config: StackConfig = StackConfig()) -> ReferenceStack:
    """The stack for these inputs: built once on a machine and kept on disk
    (:mod:`.stackstore`, shared by a campaign's workers), then once per process in memory."""
    from .stackstore import stored_stack

    scene = cached_scene(runway, scene_seed)
    return stored_stack(runway, camera, scene_seed, config, lambda: build_stack(runway, camera, scene, config), scene)


@lru_cache(maxsize=4)
def cached_scene(runway, seed: int) -> RunwayScene:
    return RunwayScene.of(runway, seed)
