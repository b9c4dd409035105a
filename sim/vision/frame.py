"""What the estimator reads of a camera frame: regions of it, resampled.

A frame is either an image (a uint8 array) or a camera view that renders only the regions
read (:meth:`specmon.sim.camera.RunwayScene.view`): the estimator looks at the runway's
region and little else, so rendering the whole image would cost several times what is
used.  Both answer ``shape`` and ``region(roi, scale)``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from ..camera.scene import resample

Roi = tuple[int, int, int, int]


class Frame(Protocol):
    shape: tuple[int, ...]

    def region(self, roi: Roi, scale: float = 1.0) -> np.ndarray:
        """The pixels inside ``roi`` = (x0, y0, x1, y1), resampled by ``scale``."""


@dataclass(frozen=True)
class ImageFrame:
    """A frame already rendered (or recorded): regions are crops of the image."""

    image: np.ndarray

    @property
    def shape(self) -> tuple[int, ...]:
        return self.image.shape

    def region(self, roi: Roi, scale: float = 1.0) -> np.ndarray:
        h, w = self.image.shape[:2]
        x0, y0, x1, y1 = max(int(roi[0]), 0), max(int(roi[1]), 0), min(int(roi[2]), w), min(int(roi[3]), h)
        if x1 <= x0 or y1 <= y0:
            return np.zeros((0, 0), self.image.dtype)
        return resample(self.image[y0:y1, x0:x1], scale)


def as_frame(image: np.ndarray | Frame) -> Frame:
    return image if hasattr(image, "region") else ImageFrame(np.asarray(image))
