"""Image-based detection of the door handle: colour segmentation of the rendered camera image.

The perception path sees only pixels: the lever is painted a saturated orange (the only
saturated colour in the scene), so a pixel belongs to it when red dominates strongly
over blue and green sits in between. The detection is the blob's centroid, pixel count
and bounding box; :func:`image_error` turns it into the image-space error a visual servo
drives to zero, and :func:`depth_from_width` estimates its distance from its apparent
length (a pinhole camera and the lever's known length, a prior of the door model).
Ground truth (MuJoCo's segmentation, projected sites) appears only in the tests.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

ImageArray = npt.NDArray[np.uint8]

#: Fewest handle pixels that count as a detection (below: noise or a sliver at the border).
MIN_PIXELS = 12


@dataclass(frozen=True)
class HandleDetection:
    """The handle blob in one image (pixels: u right, v down)."""

    u: float  #: centroid column
    v: float  #: centroid row
    pixels: int  #: blob area
    u_min: int
    u_max: int
    v_min: int
    v_max: int
    width: int  #: image width
    height: int  #: image height

    @property
    def blob_width(self) -> int:
        return self.u_max - self.u_min + 1

    @property
    def touches_border(self) -> bool:
        return (
            self.u_min == 0
            or self.v_min == 0
            or self.u_max == self.width - 1
            or self.v_max == self.height - 1
        )


def handle_mask(image: ImageArray) -> npt.NDArray[np.bool_]:
    """Boolean mask of handle-coloured pixels in an (H, W, 3) uint8 RGB image."""
    if image.ndim != 3 or image.shape[2] < 3:
        raise ValueError(f"handle_mask: need an (H, W, 3) RGB image, got shape {image.shape}")
    rgb = image[..., :3].astype(np.int16)
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    return (r > 150) & (r - b > 120) & (g > b + 10) & (r - g > 60)


def detect_handle(image: ImageArray, min_pixels: int = MIN_PIXELS) -> HandleDetection | None:
    """The handle blob, or ``None`` when fewer than ``min_pixels`` pixels match."""
    mask = handle_mask(image)
    vs, us = np.nonzero(mask)
    if us.size < min_pixels:
        return None
    h, w = mask.shape
    return HandleDetection(
        float(us.mean()),
        float(vs.mean()),
        int(us.size),
        int(us.min()),
        int(us.max()),
        int(vs.min()),
        int(vs.max()),
        w,
        h,
    )


def depth_from_width(det: HandleDetection, focal_px: float, lever_length: float) -> float:
    """Distance (m) of a lever of ``lever_length`` seen ``det.blob_width`` pixels wide, face on."""
    return focal_px * lever_length / max(det.blob_width, 1)


def image_error(det: HandleDetection, target_u: float, target_v: float) -> tuple[float, float]:
    """(u - u*, v - v*) in pixels: what the visual servo drives to zero."""
    return det.u - target_u, det.v - target_v
