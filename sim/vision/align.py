"""Direct alignment of a reference template onto a frame by its intensities: the enhanced
correlation coefficient (ECC: zero-mean normalised cross-correlation, blind to brightness
and contrast; Evangelidis & Psarakis, IEEE TPAMI 30(10), 2008) maximised over a
homography, in its inverse-compositional form.

OpenCV's ``cv2.findTransformECC`` is the forward-additive form: each iteration warps the
frame's gradients and rebuilds the 8 x 8 Hessian from them, and each call starts from the
images again.  On our templates it cost 3-6 ms a frame, a quarter of the estimator's time.
In the inverse-compositional form (Baker & Matthews, IJCV 56(3), 2004) the Jacobian is the
template's, so it and the Hessian are computed once per reference (:class:`Template`, when
the stack is built) and an iteration is one warp of the frame and one product with the
Jacobian.  OpenCV has no inverse-compositional ECC, hence this module.

The update maximises the correlation of the warped frame ``i`` with the template linearised
about the identity, ``t + G dp`` (zero-mean vectors): ``dp = H^-1 G^T (lambda i - t)`` with
``H = G^T G`` and ``lambda = (|t|^2 - t^T G H^-1 G^T t) / (i^T t - i^T G H^-1 G^T t)``
(the forward update of the paper, eq. 26, with the roles of image and template swapped),
and the warp is composed with the inverse of ``dp``.  The parameters are those of a
homography in template coordinates centred and scaled to about [-1, 1], for conditioning.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def _gradients(image: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Central differences (the kernel findTransformECC uses), reflected at the border."""
    import cv2

    k = np.array([[-0.5, 0.0, 0.5]], np.float32)
    return cv2.filter2D(image, -1, k), cv2.filter2D(image, -1, k.T)


def _steepest_descent(image: np.ndarray, norm: np.ndarray) -> np.ndarray:
    """(8, N) d(template)/d(parameters) per pixel, in normalised coordinates."""
    h, w = image.shape
    gx, gy = _gradients(image)
    s = 1.0 / norm[0, 0]  # pixels per normalised unit
    xn = (np.arange(w, dtype=np.float32) * norm[0, 0] + norm[0, 2])[None, :].repeat(h, 0).ravel()
    yn = (np.arange(h, dtype=np.float32) * norm[1, 1] + norm[1, 2])[:, None].repeat(w, 1).ravel()
    gx = gx.ravel() * np.float32(s)
    gy = gy.ravel() * np.float32(s)
    radial = gx * xn + gy * yn
    return np.stack([gx * xn, gx * yn, gx, gy * xn, gy * yn, gy, -xn * radial, -yn * radial])


@dataclass(frozen=True)
class Template:
    """What the alignment needs of a template, computed once: its pixels centred, their
    steepest-descent images and the Hessian."""

    image: np.ndarray  # (h, w) float32
    norm: np.ndarray  # 3x3: template pixel -> normalised coordinates
    valid: np.ndarray | None  # (h * w,) bool: the pixels aligned (None: all)
    zm: np.ndarray  # (n,) float32 centred template on ``valid``
    sd: np.ndarray  # (8, n) float32 centred steepest-descent images on ``valid``
    hinv: np.ndarray  # (8, 8) inverse Hessian
    sd_t: np.ndarray  # (8,) G^T t
    lambda_num: float  # |t|^2 - t^T G H^-1 G^T t
    t_norm: float  # |t|

    @classmethod
    def of(cls, image: np.ndarray) -> "Template":
        image = np.ascontiguousarray(image, np.float32)
        h, w = image.shape
        half = max(h, w) / 2.0
        norm = np.array([[1.0 / half, 0.0, -(w - 1) / 2.0 / half], [0.0, 1.0 / half, -(h - 1) / 2.0 / half],
                         [0.0, 0.0, 1.0]])
        return cls._on(image, norm, None, image.ravel(), _steepest_descent(image, norm))

    @classmethod
    def _on(cls, image, norm, valid, t, sd) -> "Template":
        # centring is blind to a constant: vectors centred on more pixels need only be
        # centred again on those kept
        zm = (t - t.mean()).astype(np.float32)
        sd = np.ascontiguousarray(sd - sd.mean(axis=1, keepdims=True), np.float32)
        # float32 sums: the Hessian sets the step, not where the iteration stops (G^T (l i - t) = 0)
        hess = (sd @ sd.T).astype(np.float64)
        hinv = np.linalg.inv(hess) if np.linalg.cond(hess) < 1e12 else np.linalg.pinv(hess)
        sd_t = (sd @ zm).astype(np.float64)
        t2 = float(zm @ zm)
        return cls(image, norm, valid, zm, sd, hinv, sd_t, t2 - float(sd_t @ hinv @ sd_t), float(np.sqrt(t2)))

    def masked(self, valid: np.ndarray) -> "Template":
        """The template on the pixels ``valid`` (flattened) only: where part of it lands
        outside the frame."""
        return self._on(self.image, self.norm, valid, self.zm[valid], self.sd[:, valid])


@dataclass(frozen=True)
class Alignment:
    warp: np.ndarray  # 3x3: template pixel -> image pixel
    correlation: float  # of the template with the image under ``warp``
    iterations: int


def align(tpl: Template, image: np.ndarray, warp0: np.ndarray, iterations: int = 30,
          eps_px: float = 2e-2) -> Alignment | None:
    """Refine ``warp0`` (template pixel -> ``image`` pixel) until an update moves the template
    by less than ``eps_px``; None when the correlation cannot be raised (a flat image, a
    template that lands outside ``image``)."""
    import cv2

    image = np.ascontiguousarray(image, np.float32)
    h, w = tpl.image.shape
    ih, iw = image.shape
    warp = np.asarray(warp0, np.float64)
    n_inv = np.linalg.inv(tpl.norm)
    full = tpl
    corners = np.array([[0.0, 0.0, 1.0], [w - 1.0, 0.0, 1.0], [w - 1.0, h - 1.0, 1.0], [0.0, h - 1.0, 1.0]])
    flags = cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP
    rho = float("nan")
    mask, masked = None, full
    for it in range(1, iterations + 1):
        land = corners @ warp.T
        if np.any(land[:, 2] <= 0):
            return None
        land = land[:, :2] / land[:, 2:3]
        warped = cv2.warpPerspective(image, warp, (w, h), flags=flags, borderMode=cv2.BORDER_REPLICATE)
        inside = bool(np.all((land >= 0) & (land <= [iw - 1, ih - 1])))
        if not inside:  # part of the template falls outside the image: align on the rest
            ones = cv2.warpPerspective(np.ones_like(image), warp, (w, h), flags=flags, borderMode=cv2.BORDER_CONSTANT)
            seen = ones.ravel() > 0.999
            if seen.sum() < 0.5 * seen.size:
                return None
            if mask is None or not np.array_equal(seen, mask):
                mask, masked = seen, full.masked(seen)
            tpl = masked
        else:
            tpl = full
        i = warped.ravel() if tpl.valid is None else warped.ravel()[tpl.valid]
        i = i - i.mean()
        sd_i = (tpl.sd @ i).astype(np.float64)
        it_ = float(tpl.zm @ i)
        inorm = float(np.sqrt(i @ i))
        if inorm <= 0 or tpl.t_norm <= 0:
            return None
        rho = it_ / (inorm * tpl.t_norm)
        den = it_ - float(sd_i @ tpl.hinv @ tpl.sd_t)
        if den <= 0:
            return None
        dp = tpl.hinv @ (tpl.lambda_num / den * sd_i - tpl.sd_t)
        step = np.array([[1.0 + dp[0], dp[1], dp[2]], [dp[3], 1.0 + dp[4], dp[5]], [dp[6], dp[7], 1.0]])
        warp = warp @ n_inv @ np.linalg.inv(step) @ tpl.norm
        warp = warp / warp[2, 2]
        if np.abs(dp).max() / tpl.norm[0, 0] < eps_px:
            break
    return Alignment(warp, rho, it)

