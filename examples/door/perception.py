"""Image-based detection of the door handle: colour segmentation of the rendered camera image.

The perception path sees only pixels: the lever is painted a saturated orange, so a
pixel is a candidate when red dominates strongly over blue and green sits in between, by
ratios to the red channel (so the test holds under the lighting and exposure variation
of the camera model, :mod:`models.sensors`). The scene holds distractors
(``models.params.DISTRACTORS``): a red extinguisher and a yellow strip fail the colour
test, but a sign of the handle's own orange passes it, so the candidates are split into
4-connected blobs and the handle is the largest blob that is elongated sideways (a
lever: its bounding box at least ``MIN_ELONGATION`` times as wide as high), blobs cut by
the image border counting only when no other qualifies. The detection is that blob's
centroid, pixel count and bounding box; :func:`image_error` turns it into the image-
space error a visual servo drives to zero, and :func:`depth_from_width` estimates its
distance from its apparent length (a pinhole camera and the lever's known length, a
prior of the door model). Ground truth (MuJoCo's segmentation, projected sites) appears
only in the tests. """

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

ImageArray = npt.NDArray[np.uint8]

#: Fewest handle pixels that count as a detection (below: noise or a sliver at the border).
MIN_PIXELS = 12
#: The handle's blob is at least this many times as wide as it is high (a sideways lever).
MIN_ELONGATION = 2.0
#: Blobs smaller than this are sensor noise, never considered.
_MIN_BLOB = 3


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
    rgb = image[..., :3].astype(np.float32)
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    return (r > 90) & (r - b > 0.55 * r) & (g - b > 0.12 * r) & (r - g > 0.3 * r)


def blobs(mask: npt.NDArray[np.bool_]) -> list[tuple[npt.NDArray[np.intp], npt.NDArray[np.intp]]]:
    """The 4-connected components of ``mask`` as (rows, columns) index arrays."""
    vs, us = np.nonzero(mask)
    todo = set(zip(vs.tolist(), us.tolist(), strict=True))
    out = []
    while todo:
        seed = todo.pop()
        stack, comp = [seed], [seed]
        while stack:
            v, u = stack.pop()
            for n in ((v - 1, u), (v + 1, u), (v, u - 1), (v, u + 1)):
                if n in todo:
                    todo.remove(n)
                    stack.append(n)
                    comp.append(n)
        arr = np.array(comp)
        out.append((arr[:, 0], arr[:, 1]))
    return out


def detect_handle(image: ImageArray, min_pixels: int = MIN_PIXELS) -> HandleDetection | None:
    """The handle blob (see the module docs), or ``None`` when no elongated blob of at
    least ``min_pixels`` pixels is in the image."""
    mask = handle_mask(image)
    h, w = mask.shape
    best: tuple[bool, int, npt.NDArray[np.intp], npt.NDArray[np.intp]] | None = None
    for vs, us in blobs(mask):
        if us.size < max(min_pixels, _MIN_BLOB):
            continue
        bw, bh = int(us.max() - us.min()) + 1, int(vs.max() - vs.min()) + 1
        if bw < MIN_ELONGATION * bh:
            continue
        inside = bool(us.min() > 0 and vs.min() > 0 and us.max() < w - 1 and vs.max() < h - 1)
        key = (inside, int(us.size))
        if best is None or key > best[:2]:
            best = (inside, int(us.size), vs, us)
    if best is None:
        return None
    _, _, vs, us = best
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
