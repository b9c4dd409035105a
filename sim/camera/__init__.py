"""The synthetic camera of the bundled autoland: geometry, runway paint, rendering."""

from .geometry import Camera, Intrinsics, Mount, Pose
from .markings import RunwayGeometry, landmarks
from .scene import Disturbances, RunwayScene, visible_polygon

__all__ = ["Camera", "Intrinsics", "Mount", "Pose", "RunwayGeometry", "landmarks", "Disturbances",
           "RunwayScene", "visible_polygon"]
