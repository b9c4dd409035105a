"""Rendering of the runway scene as the camera sees it.

The ground is a plane, so each texture maps to the image through one homography
(texture pixel -> ground point -> image pixel) and ``cv2.warpPerspective`` renders it
exactly; the sky is the half of the image whose rays point upwards.  A frame is a
:class:`View` that renders the regions the estimator reads, not the whole image (most of
which it never looks at).  Two textures:

* the runway texture (paved surface with its ICAO markings, asphalt blotches, skid marks
  in the touchdown zone, and a strip of fine grass around it) at 0.2 m per texel with a
  mip pyramid, so that the far runway is not aliased;
* the terrain, a tileable multi-scale noise texture of fields at 2 m per texel, repeated
  to the horizon (``BORDER_WRAP``).

Atmospheric haze (Koschmieder's law, contrast 2 %: extinction 3.912 / visibility) joins
ground and sky at the horizon, per pixel; fog is the same law with a short visibility.  The
image is grey-scale (one channel), as SIFT needs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from . import markings as mk
from .geometry import Camera, Pose

ASPHALT = 78.0
PAINT = 225.0
GRASS = 105.0
HAZE = 200.0
ZENITH = 150.0


@dataclass(frozen=True)
class Disturbances:
    """Image and camera disturbances (the falsifier's knobs); the defaults are a clean camera."""

    brightness: float = 0.0  # grey levels added
    contrast: float = 1.0  # gain about mid-grey
    blur_px: float = 0.0  # Gaussian sigma, pixels (defocus, motion)
    noise_std: float = 0.0  # sensor noise, grey levels
    visibility_m: float = 30000.0  # meteorological visibility: fog / haze
    glare: float = 0.0  # peak grey levels of a sun glare blob (plus a veil of a third of it)
    glare_xy: tuple[float, float] = (0.75, 0.2)  # its centre, fractions of width and height
    glare_radius: float = 0.2  # its radius, fraction of the image width
    misalignment_deg: tuple[float, float, float] = (0.0, 0.0, 0.0)  # mount roll, pitch, yaw error
    latency_s: float = 0.0  # age of the image when the estimator gets it
    drop_prob: float = 0.0  # probability that a frame is lost

    @property
    def image_only(self) -> bool:
        return self.misalignment_deg == (0.0, 0.0, 0.0)


def _spectral_noise(rng: np.random.Generator, shape: tuple[int, int], slope: float,
                    lo: float = 0.0) -> np.ndarray:
    """Periodic (tileable) noise with power ~ 1/f^slope, zero mean, unit std."""
    white = rng.standard_normal(shape)
    fy = np.fft.fftfreq(shape[0])[:, None]
    fx = np.fft.rfftfreq(shape[1])[None, :]
    f = np.sqrt(fx**2 + fy**2)
    f[0, 0] = 1.0
    amp = f ** (-slope / 2.0)
    amp[f < lo] = 0.0
    amp[0, 0] = 0.0
    out = np.fft.irfft2(np.fft.rfft2(white) * amp, s=shape)
    return (out - out.mean()) / (out.std() + 1e-12)


def _numerals(text: str, height_px: int, width_px: int) -> np.ndarray:
    import cv2

    canvas = np.zeros((64, 48 * max(1, len(text))), np.uint8)
    cv2.putText(canvas, text, (2, 56), cv2.FONT_HERSHEY_SIMPLEX, 2.0, 255, 7, cv2.LINE_AA)
    ys, xs = np.nonzero(canvas)
    if len(xs) == 0:
        return np.zeros((height_px, width_px), np.float32)
    glyph = canvas[ys.min():ys.max() + 1, xs.min():xs.max() + 1]
    return cv2.resize(glyph, (width_px, height_px), interpolation=cv2.INTER_AREA).astype(np.float32) / 255.0


@dataclass
class RunwayScene:
    """The world the camera looks at: one runway on flat terrain."""

    geometry: mk.RunwayGeometry
    seed: int = 0
    runway_res_m: float = 0.2
    terrain_res_m: float = 2.0
    margin_m: float = 25.0  # fine grass around the paved area, part of the runway texture
    mip_levels: int = 6

    @classmethod
    def of(cls, runway, seed: int = 0) -> "RunwayScene":
        return cls(mk.RunwayGeometry.of(runway), seed)

    # ---- textures -------------------------------------------------------------------
    @cached_property
    def runway_origin(self) -> tuple[float, float]:
        return -60.0, -(self.geometry.width_m / 2 + self.margin_m)

    @cached_property
    def runway_pyramid(self) -> list[np.ndarray]:
        """Mip levels of the runway texture: (rows along N, cols along E, 2 = grey, alpha)."""
        import cv2

        g, res = self.geometry, self.runway_res_m
        n0, e0 = self.runway_origin
        rows = int(math.ceil((g.length_m + 120.0) / res))
        cols = int(math.ceil(-2 * e0 / res))
        rng = np.random.default_rng(self.seed)
        n = n0 + res * np.arange(rows)[:, None]
        e = e0 + res * np.arange(cols)[None, :]
        paved = (n >= -0.0) & (n <= g.length_m) & (np.abs(e) <= g.width_m / 2)
        blotch = cv2.resize(_spectral_noise(rng, (rows // 8, max(8, cols // 8)), 2.2),
                            (cols, rows), interpolation=cv2.INTER_CUBIC)
        grain = cv2.GaussianBlur(rng.standard_normal((rows, cols)).astype(np.float32), (0, 0), 1.2)
        asphalt = ASPHALT + 9.0 * blotch + 5.0 * grain
        ap_start = mk.aiming_point(g.length_m)[0]
        for side in (-1.0, 1.0):  # tyre marks where wheels touch down
            lane = np.exp(-0.5 * ((e - side * 2.6) / 1.2) ** 2)
            along = ((n > ap_start - 60) & (n < ap_start + 300)) * np.exp(-((n - ap_start - 40) / 180.0) ** 2)
            streak = cv2.GaussianBlur(rng.standard_normal((rows, cols)).astype(np.float32), (1, 0), sigmaX=0.6,
                                      sigmaY=25.0)
            asphalt -= 28.0 * lane * along * np.clip(0.6 + streak, 0, None)
        paint = np.zeros((rows, cols), np.float32)
        for r0, r1, c0, c1 in mk.paint(g):
            i0, i1 = int(round((r0 - n0) / res)), int(round((r1 - n0) / res))
            j0, j1 = int(round((c0 - e0) / res)), int(round((c1 - e0) / res))
            paint[max(i0, 0):i1, max(j0, 0):j1] = 1.0
        h_px = int(round(9.0 / res))
        for ident, far in ((g.ident, False), (g.reciprocal_ident, True)):
            if not ident:
                continue
            w_px = int(round(min(3.5 * len(ident), g.width_m - 8.0) / res))
            glyph = np.flipud(_numerals(ident, h_px, w_px))  # read from the approach: top is far
            if far:
                glyph = glyph[::-1, ::-1]
            i0 = int(round((mk.DESIGNATION_N[0] - n0) / res)) if not far else \
                int(round((g.length_m - mk.DESIGNATION_N[1] - n0) / res))
            j0 = cols // 2 - w_px // 2
            sub = paint[i0:i0 + h_px, j0:j0 + w_px]
            np.maximum(sub, glyph[:sub.shape[0], :sub.shape[1]], out=sub)
        worn = 0.85 + 0.15 * np.clip(1 + 0.5 * blotch, 0, 1)
        surface = asphalt + paint * worn * (PAINT - asphalt)
        grass = GRASS + 10.0 * blotch + 9.0 * grain
        grey = np.where(paved, surface, grass).astype(np.float32)
        # fade into the terrain over the outer 8 m of the grass strip
        dist_out = np.minimum(np.minimum(n - n0, (n0 + rows * res) - n), np.minimum(e - e0, (e0 + cols * res) - e))
        alpha = np.clip(dist_out / 8.0, 0.0, 1.0).astype(np.float32)
        level = np.dstack([grey, alpha * 255.0])
        pyramid = [level]
        for _ in range(1, self.mip_levels):
            level = cv2.pyrDown(level)
            pyramid.append(level)
        # 8-bit texels: warpPerspective's fixed-point path on uint8 is several times faster
        # than on float32 (and the image is 8-bit in the end anyway)
        return [np.clip(lv + 0.5, 0, 255).astype(np.uint8) for lv in pyramid]

    @cached_property
    def terrain_pyramid(self) -> list[np.ndarray]:
        import cv2

        rng = np.random.default_rng(self.seed + 1)
        size = 1024
        fields = _spectral_noise(rng, (size, size), 3.0)
        patch = np.round(fields * 1.5) / 1.5  # a patchwork of fields
        detail = _spectral_noise(rng, (size, size), 1.4)
        level = (GRASS + 12.0 * patch + 9.0 * detail).astype(np.float32)
        pyramid = [level]
        for _ in range(1, self.mip_levels):
            level = cv2.resize(level, (level.shape[1] // 2, level.shape[0] // 2), interpolation=cv2.INTER_AREA)
            pyramid.append(level)
        return [np.clip(lv + 0.5, 0, 255).astype(np.uint8) for lv in pyramid]

    def textures(self) -> dict[str, list[np.ndarray]]:
        return {"runway": self.runway_pyramid, "terrain": self.terrain_pyramid}

    def adopt_textures(self, textures: dict[str, list[np.ndarray]]) -> None:
        """Take textures this code made before from the same geometry and seed (the stack
        store keeps them beside a stack: building them costs about a second a process)."""
        self.__dict__.setdefault("runway_pyramid", textures["runway"])
        self.__dict__.setdefault("terrain_pyramid", textures["terrain"])

    @cached_property
    def noise_field(self) -> np.ndarray:
        """A fixed field of white Gaussian noise (unit std), wider than any image: each frame's
        sensor noise is a window of it at a random offset (drawn from the run's stream), so that
        every pixel of one frame reads the same value wherever and however often it is rendered.
        Drawing a fresh 640x480 field per frame cost 3-8 ms, more than rendering the frame."""
        return np.random.default_rng(self.seed + 2).standard_normal(NOISE_FIELD, dtype=np.float32)

    # ---- rendering ------------------------------------------------------------------
    @staticmethod
    def _level(footprint_m: float, res_m: float, levels: int) -> int:
        if footprint_m <= res_m:
            return 0
        return int(min(levels - 1, math.floor(math.log2(footprint_m / res_m))))

    def view(self, camera: Camera, pose: Pose, disturbances: Disturbances | None = None,
             rng: np.random.Generator | None = None) -> "View":
        """The frame ``camera`` takes on ``pose``, rendered only where (and when) it is read."""
        return View(self, camera, pose, disturbances or Disturbances(), rng)

    def render(self, camera: Camera, pose: Pose, disturbances: Disturbances | None = None,
               rng: np.random.Generator | None = None) -> np.ndarray:
        """Grey-scale uint8 image (height, width) of the scene from ``camera`` on ``pose``."""
        return self.view(camera, pose, disturbances, rng).full()

    def runway_polygon(self, camera: Camera, pose: Pose) -> np.ndarray | None:
        """Image polygon of the paved runway (clipped to in front of the camera), or None."""
        return visible_polygon(camera, pose, mk.corners(self.geometry))


def visible_polygon(camera: Camera, pose: Pose, quad_w: np.ndarray, near: float = 0.5) -> np.ndarray | None:
    """Pixels of a world polygon after clipping it to the half-space in front of the camera."""
    r_cw, t = camera.extrinsics(pose)
    return _clip_project(camera.k, r_cw, t, quad_w, near)


def _clip_project(k: np.ndarray, r_cw: np.ndarray, t: np.ndarray, quad_w: np.ndarray, near: float) -> np.ndarray | None:
    pc = np.asarray(quad_w, float) @ r_cw.T + t
    out = []
    n = len(pc)
    for i in range(n):  # Sutherland-Hodgman against z = near
        a, b = pc[i], pc[(i + 1) % n]
        if a[2] >= near:
            out.append(a)
        if (a[2] >= near) != (b[2] >= near):
            s = (near - a[2]) / (b[2] - a[2])
            out.append(a + s * (b - a))
    if len(out) < 3:
        return None
    pts = np.array(out) @ k.T
    return pts[:, :2] / pts[:, 2:3]


NOISE_FIELD = (1024, 1024)
OPTICS_BLUR_PX = 0.5  # a camera never images a perfect step


def resample(image: np.ndarray, scale: float) -> np.ndarray:
    """``image`` resized by ``scale``: area averaging to shrink, bilinear to enlarge (pixel
    centres map as (p + 0.5) * scale - 0.5)."""
    import cv2

    if scale == 1.0:
        return image
    return cv2.resize(image, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA if scale < 1 else cv2.INTER_LINEAR)


def _blur_radius(sigma: float) -> int:
    """Half the kernel OpenCV's GaussianBlur takes for ``sigma`` on a float image (ksize 0)."""
    return (int(round(sigma * 8 + 1)) | 1) // 2 if sigma > 0 else 0


class View:
    """One frame of the scene: ``region(roi, scale)`` renders the pixels inside ``roi`` (and the
    few around it that the optics' blur reaches), so a frame costs what the estimator reads of it.

    Every pixel is a function of the frame and its own position only, so a region equals the
    same crop of :meth:`full` (tests/test_camera_render.py).  The ground is a plane: each texture
    maps to the image through one homography (texture pixel -> ground point -> image pixel),
    rendered exactly by ``cv2.warpPerspective`` at the mip level that matches the texel
    footprint at the runway's near end; the sky is where the rays point upwards; atmospheric
    haze (Koschmieder's law, contrast 2 %: extinction 3.912 / visibility) is computed per pixel."""

    def __init__(self, scene: RunwayScene, camera: Camera, pose: Pose, disturbances: Disturbances,
                 rng: np.random.Generator | None):
        self.scene, self.camera, self.pose, self.d = scene, camera, pose, disturbances
        k = camera.intrinsics
        self.shape = (k.height, k.width)
        r_cw, t = camera.extrinsics(pose)
        r_wc, centre = r_cw.T, -r_cw.T @ t
        self._hg = camera.k @ np.column_stack([r_cw[:, 0], r_cw[:, 1], t])  # Camera.ground_homography
        self._r_wc = r_wc
        self._h_cam = max(-centre[2], 0.05)
        # texel footprint: the distance to the runway's near end over the focal length
        dist = math.hypot(max(abs(centre[0]), self._h_cam), centre[1])
        sc = scene
        lt = sc._level(dist / k.f, sc.terrain_res_m, sc.mip_levels)
        tres = sc.terrain_res_m * 2**lt
        self._terrain = sc.terrain_pyramid[lt], np.array([[0.0, tres, -1000.0], [tres, 0.0, -1000.0], [0, 0, 1]])
        lr = sc._level(dist / k.f, sc.runway_res_m, sc.mip_levels)
        rres = sc.runway_res_m * 2**lr
        n0, e0 = sc.runway_origin
        off = 0.5 * (rres - sc.runway_res_m)  # pyrDown keeps texel centres at 2i + 0.5 of the finer level
        self._runway = sc.runway_pyramid[lr], np.array([[0.0, rres, n0 + off], [rres, 0.0, e0 + off], [0, 0, 1]])
        # the image box the runway texture can reach (its rectangle on the ground, clipped to
        # in front of the camera): elsewhere it is transparent, and warping there was the
        # slowest part of a frame (every pixel outside a texture takes OpenCV's border path)
        rows, cols = sc.runway_pyramid[0].shape[:2]
        n1, e1 = n0 + rows * sc.runway_res_m, e0 + cols * sc.runway_res_m
        quad = np.array([[n0, e0, 0.0], [n0, e1, 0.0], [n1, e1, 0.0], [n1, e0, 0.0]])
        poly = _clip_project(camera.k, r_cw, t, quad, near=0.05)
        self._runway_box = None
        if poly is not None and np.all(np.isfinite(poly)):
            lo, hi = np.floor(poly.min(axis=0)) - 1, np.ceil(poly.max(axis=0)) + 2
            box = (max(lo[0], 0), max(lo[1], 0), min(hi[0], k.width), min(hi[1], k.height))
            self._runway_box = tuple(int(v) for v in box) if box[2] > box[0] and box[3] > box[1] else None
        self._margin = _blur_radius(OPTICS_BLUR_PX) + _blur_radius(disturbances.blur_px)
        self._noise_at = None
        if disturbances.noise_std > 0:
            rng = rng if rng is not None else np.random.default_rng(0)
            self._noise_at = tuple(int(v) for v in rng.integers(0, NOISE_FIELD, 2))

    def full(self) -> np.ndarray:
        return self.region((0, 0, self.shape[1], self.shape[0]))

    def region(self, roi: tuple[int, int, int, int], scale: float = 1.0) -> np.ndarray:
        """The uint8 pixels of the frame inside ``roi`` = (x0, y0, x1, y1), resampled by ``scale``
        as ``cv2.resize`` does it (area averaging to shrink, bilinear to enlarge)."""
        import cv2

        h, w = self.shape
        x0, y0, x1, y1 = max(int(roi[0]), 0), max(int(roi[1]), 0), min(int(roi[2]), w), min(int(roi[3]), h)
        if x1 <= x0 or y1 <= y0:
            return np.zeros((0, 0), np.uint8)
        m = self._margin
        rx0, ry0, rx1, ry1 = max(x0 - m, 0), max(y0 - m, 0), min(x1 + m, w), min(y1 + m, h)
        img = self._linear(rx0, ry0, rx1, ry1)
        d = self.d
        img = cv2.GaussianBlur(img, (0, 0), OPTICS_BLUR_PX)
        if d.blur_px > 0:
            img = cv2.GaussianBlur(img, (0, 0), d.blur_px)
        img = img[y0 - ry0:y1 - ry0, x0 - rx0:x1 - rx0]
        if d.contrast != 1.0 or d.brightness != 0.0:
            img = (img - np.float32(128.0)) * np.float32(d.contrast) + np.float32(128.0 + d.brightness)
        if d.glare > 0:
            k = self.camera.intrinsics
            gx, gy = d.glare_xy[0] * k.width, d.glare_xy[1] * k.height
            r = d.glare_radius * k.width
            du = ((np.arange(x0, x1, dtype=np.float32) - np.float32(gx)) / np.float32(r)) ** 2
            dv = ((np.arange(y0, y1, dtype=np.float32) - np.float32(gy)) / np.float32(r)) ** 2
            img = img + np.float32(d.glare) * (np.exp(-0.5 * (dv[:, None] + du[None, :])) + np.float32(1.0 / 3.0))
        if self._noise_at is not None:
            field = self.scene.noise_field
            rows = np.arange(y0, y1) + self._noise_at[0]
            cols = np.arange(x0, x1) + self._noise_at[1]
            noise = field.take(rows, axis=0, mode="wrap").take(cols, axis=1, mode="wrap")
            img = img + noise * np.float32(d.noise_std)
        # to 8 bits, rounded and saturated (OpenCV's conversion: a third of numpy's clip and cast)
        return resample(cv2.convertScaleAbs(cv2.max(img, 0.0)), scale)

    def _linear(self, x0: int, y0: int, x1: int, y1: int) -> np.ndarray:
        """Float32 radiance of the pixels [y0:y1, x0:x1] before the optics: ground, sky, haze."""
        import cv2

        k = self.camera.intrinsics
        size = (x1 - x0, y1 - y0)
        f32 = np.float32
        u = (np.arange(x0, x1, dtype=f32) - f32(k.cx)) / f32(k.f)
        v = (np.arange(y0, y1, dtype=f32) - f32(k.cy)) / f32(k.f)
        r = self._r_wc
        # the ray's downward component is affine in (u, v): positive below the horizon
        down = (f32(r[2, 2]) + f32(r[2, 1]) * v)[:, None] + (f32(r[2, 0]) * u)[None, :]
        norm = (f32(1.0) + v * v)[:, None] + (u * u)[None, :]
        np.sqrt(norm, out=norm)
        lowest = float(down.min())
        if float(down.max()) <= 1e-6:  # all sky
            return self._sky(down, norm)
        # image pixel (x0 + j, y0 + i) is pixel (j, i) of this region
        shift = np.array([[1.0, 0.0, -x0], [0.0, 1.0, -y0], [0.0, 0.0, 1.0]])
        tex, t = self._terrain
        img = cv2.warpPerspective(tex, shift @ self._hg @ t, size, flags=cv2.INTER_LINEAR,
                                  borderMode=cv2.BORDER_WRAP).astype(f32)
        box = self._runway_box
        if box is not None:  # the runway texture, on the part of the region it can cover
            bx0, by0, bx1, by1 = max(box[0], x0), max(box[1], y0), min(box[2], x1), min(box[3], y1)
            if bx1 > bx0 and by1 > by0:
                tex, t = self._runway
                sub = np.array([[1.0, 0.0, -bx0], [0.0, 1.0, -by0], [0.0, 0.0, 1.0]])
                rw = cv2.warpPerspective(tex, sub @ self._hg @ t, (bx1 - bx0, by1 - by0), flags=cv2.INTER_LINEAR,
                                         borderMode=cv2.BORDER_CONSTANT, borderValue=(0, 0, 0, 0))
                alpha = rw[..., 1].astype(f32)
                alpha *= f32(1.0 / 255.0)
                runway = rw[..., 0].astype(f32)
                under = img[by0 - y0:by1 - y0, bx0 - x0:bx1 - x0]
                runway -= under
                runway *= alpha
                under += runway
        # haze along the slant range h |ray| / down
        fade = np.maximum(down, f32(1e-6))
        np.divide(norm, fade, out=fade)
        fade *= f32(-self._h_cam * 3.912 / max(self.d.visibility_m, 1.0))
        np.exp(fade, out=fade)  # the ground's remaining contrast
        img -= f32(HAZE)
        img *= fade
        img += f32(HAZE)
        if lowest <= 1e-6:
            np.copyto(img, self._sky(down, norm), where=down <= 1e-6)
        return img

    def _sky(self, down: np.ndarray, norm: np.ndarray) -> np.ndarray:
        sky_fog = 1.0 - math.exp(-3.912 * 3000.0 / max(self.d.visibility_m, 1.0))
        sin_el = np.clip(-down / norm, 0.0, 1.0)
        return (HAZE + (ZENITH - HAZE) * (1.0 - sky_fog) * np.sqrt(sin_el)).astype(np.float32)
