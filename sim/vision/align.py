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

The inverse-compositional iteration does not stop where the forward one does: it stops
where moving the *template* no longer raises the correlation, and whenever the frame is not
the template exactly warped (a frame between two references: another distance, another
blur; correlation below one) that is a different warp from the one that maximises the
correlation of the template with the *frame* warped (what ``findTransformECC`` finds).  On
our far references the difference was a roll bias (:func:`_forward_step`), so the iteration
ends with forward-compositional steps from where the inverse-compositional ones left it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def _gradients(image: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Central differences (the kernel findTransformECC uses), reflected at the border."""
    import cv2

    k = np.array([[-0.5, 0.0, 0.5]], np.float32)
    return cv2.filter2D(image, -1, k), cv2.filter2D(image, -1, k.T)


def _coordinates(shape: tuple[int, int], norm: np.ndarray) -> np.ndarray:
    """(2, N) normalised coordinates of the pixels, row by row."""
    h, w = shape
    xn = (np.arange(w, dtype=np.float32) * norm[0, 0] + norm[0, 2])[None, :].repeat(h, 0).ravel()
    yn = (np.arange(h, dtype=np.float32) * norm[1, 1] + norm[1, 2])[:, None].repeat(w, 1).ravel()
    return np.stack([xn, yn])


def _jacobian(gx: np.ndarray, gy: np.ndarray, xy: np.ndarray, norm: np.ndarray) -> np.ndarray:
    """(8, n) d(image)/d(parameters) from the pixel gradients at the normalised coordinates."""
    s = np.float32(1.0 / norm[0, 0])  # pixels per normalised unit
    xn, yn = xy
    gx = gx * s
    gy = gy * s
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
    monomials: np.ndarray  # (n, 6) float32 x, y, 1, x^2, xy, y^2 of the pixels on ``valid`` (normalised)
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
        x, y = _coordinates(image.shape, norm)
        gx, gy = _gradients(image)
        monomials = np.ascontiguousarray(np.stack([x, y, np.ones_like(x), x * x, x * y, y * y], axis=1))
        return cls._on(image, norm, None, image.ravel(), _jacobian(gx.ravel(), gy.ravel(), (x, y), norm), monomials)

    @classmethod
    def _on(cls, image, norm, valid, t, sd, monomials) -> "Template":
        # centring is blind to a constant: vectors centred on more pixels need only be
        # centred again on those kept
        zm = (t - t.mean()).astype(np.float32)
        sd = np.ascontiguousarray(sd - sd.mean(axis=1, keepdims=True), np.float32)
        # float32 sums: the Hessian sets the step, not where the iteration stops (G^T (l i - t) = 0)
        hess = (sd @ sd.T).astype(np.float64)
        hinv = np.linalg.inv(hess) if np.linalg.cond(hess) < 1e12 else np.linalg.pinv(hess)
        sd_t = (sd @ zm).astype(np.float64)
        t2 = float(zm @ zm)
        return cls(image, norm, valid, zm, sd, monomials, hinv, sd_t, t2 - float(sd_t @ hinv @ sd_t), float(np.sqrt(t2)))

    def masked(self, valid: np.ndarray) -> "Template":
        """The template on the pixels ``valid`` (flattened) only: where part of it lands
        outside the frame."""
        return self._on(self.image, self.norm, valid, self.zm[valid], self.sd[:, valid], self.monomials[valid])


_CROSS = np.array([[0, 1, 0], [1, 1, 1], [0, 1, 0]], np.uint8)

#: the steps end once one moves the template by less than this many ``eps_px`` (see align)
_SWITCH = 4.0


@dataclass(frozen=True)
class Alignment:
    warp: np.ndarray  # 3x3: template pixel -> image pixel
    correlation: float  # of the template with the image under ``warp``
    iterations: int


def align(tpl: Template, image: np.ndarray, warp0: np.ndarray, iterations: int = 30,
          eps_px: float = 2e-2) -> Alignment | None:
    """Refine ``warp0`` (template pixel -> ``image`` pixel); None when the correlation cannot
    be raised (a flat image, a template that lands outside ``image``).

    Inverse-compositional steps (cheap) until one moves the template by less than
    ``_SWITCH * eps_px``, then forward-compositional ones (:func:`_forward_step`, which set
    where the iteration ends) until one moves it by less than that as well.  Each forward
    step is a Gauss-Newton step on the correlation itself, so what the last one leaves is a
    few per cent of it (the template's Hessian standing in for the frame's), below
    ``eps_px``.  With ``eps_px`` itself as the threshold a call took 8.0 iterations against
    5.8, for the same estimates (bench/bench_vision.py's fixed frames: mean |roll error|
    0.109 deg either way; measured before the contrast scaling of the forward step, which
    brought 5.8 to 5.7)."""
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
    forward = False
    for it in range(1, iterations + 1):
        land = corners @ warp.T
        if np.any(land[:, 2] <= 0):
            return None
        land = land[:, :2] / land[:, 2:3]
        warped = cv2.warpPerspective(image, warp, (w, h), flags=flags, borderMode=cv2.BORDER_REPLICATE)
        inside = bool(np.all((land >= 0) & (land <= [iw - 1, ih - 1])))
        if not inside:  # part of the template falls outside the image: align on the rest
            ones = cv2.warpPerspective(np.ones_like(image), warp, (w, h), flags=flags, borderMode=cv2.BORDER_CONSTANT)
            # ... less a pixel round the edge, whose central differences reach outside (the
            # forward steps take the frame's gradients)
            seen = cv2.erode((ones > 0.999).astype(np.uint8), _CROSS).ravel() > 0
            if seen.sum() < 0.5 * seen.size:
                return None
            if mask is None or not np.array_equal(seen, mask):
                mask, masked = seen, full.masked(seen)
            tpl = masked
        else:
            tpl = full
        i = warped.ravel() if tpl.valid is None else warped.ravel()[tpl.valid]
        i = i - i.mean()
        it_ = float(tpl.zm @ i)
        inorm = float(np.sqrt(i @ i))
        if inorm <= 0 or tpl.t_norm <= 0:
            return None
        rho = it_ / (inorm * tpl.t_norm)
        if forward:
            dp = _forward_step(tpl, warped, i, it_, inorm)
            if dp is None:
                return None
            step = _homography(dp)
        else:
            sd_i = (tpl.sd @ i).astype(np.float64)
            den = it_ - float(sd_i @ tpl.hinv @ tpl.sd_t)
            if den <= 0:
                return None
            dp = tpl.hinv @ (tpl.lambda_num / den * sd_i - tpl.sd_t)
            step = np.linalg.inv(_homography(dp))
        warp = warp @ n_inv @ step @ tpl.norm
        warp = warp / warp[2, 2]
        if np.abs(dp).max() / tpl.norm[0, 0] < _SWITCH * eps_px:
            if forward:
                break
            forward = True
    return Alignment(warp, rho, it)


def _homography(dp: np.ndarray) -> np.ndarray:
    return np.array([[1.0 + dp[0], dp[1], dp[2]], [dp[3], 1.0 + dp[4], dp[5]], [dp[6], dp[7], 1.0]])


def _project(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """G^T v from a = (gx v) and b = (gy v) each against (x, y, 1, x^2, xy, y^2)."""
    return np.array([a[0], a[1], a[2], b[0], b[1], b[2], -(a[3] + b[4]), -(a[4] + b[5])])


def _forward_step(tpl: Template, warped: np.ndarray, i: np.ndarray, it_: float, inorm: float) -> np.ndarray | None:
    """The forward-compositional ECC update (the warp composed with ``dp``): the linearisation
    is the warped frame's, ``i + G_i dp``, so the iteration stops where the correlation of
    the template with the frame warped is stationary, ``G_i^T (t - (t.i / |i|^2) i) = 0``, the
    maximum OpenCV's ``findTransformECC`` finds.

    The inverse-compositional iteration stops where moving the template no longer raises
    the correlation, ``G_t^T (i - (t.i / |t|^2) t) = 0``; when the frame is not the
    template warped exactly (correlation below one: a frame between two references, at
    another distance and blur), moving the template also moves texture into and out of the
    window, and the two conditions part.  Measured on bench/bench_vision.py's fixed frames
    at 600-800 m, the mean roll error of the ideal, perturbed and off-path sets: -0.13,
    -0.13 and -0.13 deg with the inverse-compositional end; -0.03, -0.06 and -0.06 deg with
    this one (the estimator before the speed work, OpenCV's ECC: -0.01, -0.05, -0.09 deg).

    The Hessian is the template's (``G_t^T G_t``, computed once) scaled by the contrast: near
    the end G_i and G_t differ little, and the Hessian sets the step, not where the iteration
    stops."""
    gx, gy = _gradients(warped)
    gx, gy = gx.ravel(), gy.ravel()
    if tpl.valid is not None:
        gx, gy = gx[tpl.valid], gy[tpl.valid]
    # G_i^T v for v = i and t without forming G_i (8 x n): its rows are the two gradients
    # times 1, x, y and the radial terms, so the products are those of (gx v, gy v) with the
    # monomials x, y, 1, x^2, xy, y^2 of the coordinates (no centring: i and t are centred)
    prods = np.stack([gx * i, gy * i, gx * tpl.zm, gy * tpl.zm]) @ tpl.monomials  # (4, 6)
    prods = prods.astype(np.float64) / tpl.norm[0, 0]
    sd_i, sd_t = (_project(prods[0], prods[1]), _project(prods[2], prods[3]))
    # the frame's Hessian G_i^T G_i is the template's times the square of the frame's contrast
    # against the template (i ~ gain t, so G_i ~ gain G_t): without the gain a step is off by its
    # square and the iteration crawls or overshoots
    gain = it_ / (tpl.t_norm * tpl.t_norm)
    if gain <= 0:
        return None
    hinv = tpl.hinv / (gain * gain)
    hi_i = hinv @ sd_i
    den = it_ - float(sd_t @ hi_i)
    if den <= 0:
        return None
    lam = (inorm * inorm - float(sd_i @ hi_i)) / den
    return hinv @ (lam * sd_t - sd_i)
