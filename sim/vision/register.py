"""Registration of a frame against the reference stack: SIFT matches, robust homography,
best-index search (paper §II.A, step 2).

The paper fits the homography by ADMM/BCD warm-started from the previous frame.  Here the
warm start is the previous frame's ground-to-image homography: composed with a reference's
own ground homography it predicts where each reference keypoint lands in this frame, matches
that disagree with the prediction by more than ``guide_px`` are dropped, and the homography
is re-fitted by iterated least squares (OpenCV's Levenberg-Marquardt fit on the inliers).
Without a usable warm start (first frame, after a loss) it falls back to RANSAC.

The feature homography places the landmarks to about a pixel; the paper's orientation
errors (0.05°, half a pixel here) need better, so the homography is then refined on the
image intensities themselves (the ECC criterion over a homography, :mod:`.align`), started
from the feature homography: direct registration of the reference's runway region onto
the frame, to about a tenth of a pixel.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..camera.scene import resample
from .align import align
from .frame import Frame, as_frame
from .references import Reference, ReferenceStack


@dataclass(frozen=True)
class RegisterConfig:
    ratio: float = 0.8  # Lowe's ratio test
    guide_px: float = 12.0  # warm-start gate on predicted match positions
    inlier_px: float = 2.0
    ransac_px: float = 3.0
    min_inliers: int = 10
    lookahead: int = 2  # the previous best reference and the two after it
    refine: bool = True  # intensity (ECC) refinement of the chosen homography
    ecc_iterations: int = 30
    ecc_eps_px: float = 0.05  # stop when an update moves the template by less (template pixels)
    ecc_min_correlation: float = 0.6
    # track by intensities alone when the features fail (beyond the paper); off: on the
    # synthetic approach it did not recover blurred frames (no warm start survives the
    # cold start) and let through bad alignments on clean ones (x error up to 62 m)
    ecc_fallback: bool = False
    ecc_fallback_min_correlation: float = 0.8


@dataclass(frozen=True)
class Registration:
    ref_index: int
    h_frame_ref: np.ndarray  # reference pixel -> frame pixel
    h_frame_ground: np.ndarray  # ground (N, E, 1) -> frame pixel
    inliers: int
    matches: int
    rms_px: float
    correlation: float = float("nan")  # of the template with the frame, after the intensity alignment


def match(desc_frame: np.ndarray | Frame, desc_ref: np.ndarray, ratio: float) -> np.ndarray:
    """(m, 2) index pairs (frame, reference) passing the ratio test."""
    import cv2

    if len(desc_frame) < 2 or len(desc_ref) < 2:
        return np.zeros((0, 2), int)
    knn = cv2.BFMatcher(cv2.NORM_L2).knnMatch(desc_frame, desc_ref, k=2)
    pairs = [(m[0].queryIdx, m[0].trainIdx) for m in knn if len(m) == 2 and m[0].distance < ratio * m[1].distance]
    return np.array(pairs, int).reshape(-1, 2)


def orient(h: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """Scale ``h`` to unit norm with the sign that gives the points ``pts`` positive depth.

    A homography is defined up to scale, sign included; normalising by h[2,2] flips it
    whenever the origin it maps lies behind the camera (the threshold, once passed), and
    the sign is what says whether a ground point is in front of the camera."""
    h = h / np.linalg.norm(h)
    w = pts @ h[2, :2] + h[2, 2]
    # the median's sign, without sorting (np.median was a tenth of a registration's cost)
    return -h if 2 * np.count_nonzero(w < 0) > len(w) else h


def _transfer(h: np.ndarray, pts: np.ndarray) -> np.ndarray:
    p = pts @ h[:, :2].T + h[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):  # points on the vanishing line go to infinity
        return p[:, :2] / p[:, 2:3]


def _misfit(h: np.ndarray, src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    """Transfer error |h(src) - dst| per point, pixels."""
    d = _transfer(h, src) - dst
    return np.sqrt(d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1])


def fit_homography(src: np.ndarray, dst: np.ndarray, h0: np.ndarray | None, cfg: RegisterConfig
                   ) -> tuple[np.ndarray | None, np.ndarray]:
    """Homography src -> dst and its inlier mask; warm-started from ``h0`` when given.

    OpenCV's least-squares fit runs its Levenberg-Marquardt steps on the raw pixels; on the
    far runway's matches (a few dozen within 40 px, 300 px from the origin) it converges
    slowly, 0.3-0.8 ms a call.  Fitted on the points shifted to their centroids (the same
    problem) it was 1.7x faster and converged further, but it was not kept: on Table 3's
    seeds 0-39 four runs went from satisfied to a Phi2 violation and none the other way,
    where a 0.2 % change of the ECC's stopping threshold moved 32 of seeds 0-19's 40 traces
    and changed no verdict.  Why is not known."""
    import cv2

    if len(src) < 4:
        return None, np.zeros(len(src), bool)
    h = None
    if h0 is not None:
        keep = _misfit(h0, src, dst) < cfg.guide_px
        if keep.sum() >= cfg.min_inliers:
            h, fitted = h0, None
            gate = cfg.guide_px
            for _ in range(3):  # iterated least squares with a shrinking gate
                if keep.sum() < 4:
                    break
                if fitted is None or not np.array_equal(keep, fitted):  # the same points give the same fit
                    h_new = cv2.findHomography(src[keep], dst[keep], 0)[0]
                    if h_new is None:
                        break
                    h, fitted = h_new, keep
                gate = max(cfg.inlier_px, gate / 2.5)
                keep = _misfit(h, src, dst) < gate
    if h is None:
        h, mask = cv2.findHomography(src, dst, cv2.RANSAC, cfg.ransac_px, maxIters=2000, confidence=0.999)
        if h is None:
            return None, np.zeros(len(src), bool)
        keep = _misfit(h, src, dst) < cfg.inlier_px
        if keep.sum() >= 4:
            h_ls = cv2.findHomography(src[keep], dst[keep], 0)[0]
            if h_ls is not None:
                h = h_ls
                keep = _misfit(h, src, dst) < cfg.inlier_px
    return h, keep


def _matched(ref: Reference, pts: np.ndarray, desc: np.ndarray, cfg: RegisterConfig
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """(pairs, reference pixels, frame pixels) of the matches, or None when too few."""
    pairs = match(desc, ref.descriptors, cfg.ratio)
    if len(pairs) < cfg.min_inliers:
        return None
    return pairs, ref.points[pairs[:, 1]].astype(np.float64), pts[pairs[:, 0]].astype(np.float64)


def _fitted(ref: Reference, matched, h_ground_prev: np.ndarray | None, cfg: RegisterConfig) -> Registration | None:
    pairs, src, dst = matched
    h0 = None if h_ground_prev is None else h_ground_prev @ ref.ground_h_inv
    h, keep = fit_homography(src, dst, h0, cfg)
    if h is None or keep.sum() < cfg.min_inliers:
        return None
    err = _misfit(h, src[keep], dst[keep])
    h = orient(h, ref.points)
    hg = orient(h @ ref.ground_h, ref.region_w[:, :2])
    return Registration(ref.index, h, hg, int(keep.sum()), len(pairs), float(np.sqrt(np.mean(err**2))))


def register_one(ref: Reference, pts: np.ndarray, desc: np.ndarray, h_ground_prev: np.ndarray | None,
                 cfg: RegisterConfig) -> Registration | None:
    matched = _matched(ref, pts, desc, cfg)
    return None if matched is None else _fitted(ref, matched, h_ground_prev, cfg)


def register(stack: ReferenceStack, best: int, pts: np.ndarray, desc: np.ndarray,
             h_ground_prev: np.ndarray | None, cfg: RegisterConfig = RegisterConfig()) -> Registration | None:
    """Best registration among the reference at ``best`` and the ``lookahead`` after it.

    The paper keeps the reference with the most matches.  Our references closer in hold
    more features (their runway is larger), which drove the index ahead of the aircraft;
    counting inliers as a fraction of the reference's features removes that bias.  Ties
    go to the earlier reference, so the result is deterministic.  (Choosing the reference
    before fitting, by the matches where the warm start expects them, saved two of three
    fits but far out let the index and the estimate run ahead together: x off by 100 m.)

    A reference whose matches, all inliers, could not beat the best score so far is not
    fitted (the fits were most of the time spent here); the most promising are fitted first,
    so the choice is the same as fitting all."""
    cands = []
    for i in range(best, min(best + cfg.lookahead + 1, len(stack))):
        matched = _matched(stack[i], pts, desc, cfg)
        if matched is not None:
            cands.append((len(matched[0]) / max(len(stack[i].points), 1), i, matched))
    found, score = None, -1.0
    for bound, i, matched in sorted(cands, key=lambda c: (-c[0], c[1])):
        if bound < score or (bound == score and found is not None and found.ref_index < i):
            continue
        reg = _fitted(stack[i], matched, h_ground_prev, cfg)
        if reg is None:
            continue
        sc = reg.inliers / max(len(stack[i].points), 1)
        if sc > score or (sc == score and i < found.ref_index):
            found, score = reg, sc
    return found


def refine_ecc(reg: Registration, ref: Reference, frame: np.ndarray | Frame, cfg: RegisterConfig) -> Registration:
    """Intensity refinement of ``reg`` (unchanged when ECC fails or does not converge)."""
    return ecc(reg, ref, frame, cfg)[0]


def track_ecc(stack: ReferenceStack, best: int, frame: np.ndarray | Frame, h_ground_prev: np.ndarray,
              cfg: RegisterConfig) -> Registration | None:
    """Registration by intensities alone, from the previous frame's homography: the fallback
    when too few SIFT features match (blur, fog, noise), where direct alignment still holds."""
    ref = stack[best]
    h0 = orient(h_ground_prev @ ref.ground_h_inv, ref.points if len(ref.points) else ref.region_w[:, :2])
    return align_from(ref, h0, frame, cfg)


def align_from(ref: Reference, h_frame_ref: np.ndarray, frame: np.ndarray | Frame, cfg: RegisterConfig
               ) -> Registration | None:
    """Registration by intensities alone from a predicted reference -> frame homography."""
    h0 = orient(h_frame_ref, ref.points if len(ref.points) else ref.region_w[:, :2])
    start = Registration(ref.index, h0, orient(h0 @ ref.ground_h, ref.region_w[:, :2]), 0, 0, float("nan"))
    reg, ok = ecc(start, ref, frame, cfg)
    return reg if ok else None


def ecc(reg: Registration, ref: Reference, frame: np.ndarray | Frame, cfg: RegisterConfig) -> tuple[Registration, bool]:
    x0, y0, x1, y1 = ref.template_roi
    tpl = ref.template
    if tpl.image.size == 0:
        return reg, False
    ts = ref.template_scale
    # only the part of the frame where the template lands (plus a margin) is read, at the
    # template's scale when that shrinks it (area-averaged as the template was), else at full
    # resolution (the warp interpolates once)
    corners = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], float)
    land = _transfer(reg.h_frame_ref, corners)
    if not np.all(np.isfinite(land)):
        return reg, False
    fh, fw = frame.shape[:2]
    bx0, by0 = np.maximum(np.floor(land.min(axis=0) - 16), 0).astype(int)
    bx1, by1 = np.minimum(np.ceil(land.max(axis=0) + 16), [fw, fh]).astype(int)
    if bx1 - bx0 < 8 or by1 - by0 < 8:
        return reg, False
    fs = min(ts, 1.0)
    img = resample(as_frame(frame).region((bx0, by0, bx1, by1)).astype(np.float32), fs)
    # template pixel -> full reference pixel; full frame pixel -> crop pixel
    c = np.array([[1 / ts, 0, 0.5 / ts - 0.5 + x0], [0, 1 / ts, 0.5 / ts - 0.5 + y0], [0, 0, 1]])
    f = np.array([[fs, 0, 0.5 * fs - 0.5 - fs * bx0], [0, fs, 0.5 * fs - 0.5 - fs * by0], [0, 0, 1]])
    w0 = f @ reg.h_frame_ref @ c
    found = align(tpl, img, w0 / w0[2, 2], cfg.ecc_iterations, cfg.ecc_eps_px)
    if found is None or not np.isfinite(found.correlation) or found.correlation < cfg.ecc_min_correlation:
        return reg, False
    h = orient(_inv_scaling(f) @ found.warp @ _inv_scaling(c), ref.points)
    moved = np.abs(_transfer(h, ref.landmarks_px) - _transfer(reg.h_frame_ref, ref.landmarks_px)).max()
    if moved > 4.0 * cfg.guide_px:  # the alignment ran off to a different one
        return reg, False
    hg = orient(h @ ref.ground_h, ref.region_w[:, :2])
    return Registration(reg.ref_index, h, hg, reg.inliers, reg.matches, reg.rms_px, found.correlation), True


def _inv_scaling(m: np.ndarray) -> np.ndarray:
    """Inverse of [[s, 0, a], [0, s, b], [0, 0, 1]], written out (np.linalg.inv is slower on 3 x 3)."""
    s = 1.0 / m[0, 0]
    return np.array([[s, 0.0, -m[0, 2] * s], [0.0, s, -m[1, 2] * s], [0.0, 0.0, 1.0]])


def landmarks_in_frame(reg: Registration, ref: Reference) -> np.ndarray:
    return _transfer(reg.h_frame_ref, ref.landmarks_px)
