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
distance from its apparent length when its length is known. The lever's geometry is not
known: :func:`spindle_end` tells which end of the blob is the spindle (a lever turns on
a rose, a disc wider than the lever and of a pale, unsaturated finish, on the door;
the tip end has the door's own colour around it), which gives the lever's direction and
so the hinge side, and :func:`lever_length` its length from the blob's width and a
measured depth. Ground truth (MuJoCo's segmentation, projected sites) appears only in
the tests. """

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
    """The 4-connected components of ``mask`` as (rows, columns) index arrays.

    Run-based: the horizontal runs of each row (found with numpy) are joined with the
    overlapping runs of the row above by union-find, so the Python work grows with the
    number of runs (a few per row), not of pixels.
    """
    h, w = mask.shape
    padded = np.zeros((h, w + 2), dtype=np.int8)
    padded[:, 1:-1] = mask
    edges = np.diff(padded, axis=1)
    starts_r, starts_c = np.nonzero(edges == 1)
    _, ends_c = np.nonzero(edges == -1)  # row-major order: pairs with the starts
    n = len(starts_c)
    parent = list(range(n))

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    rows, c0, c1 = starts_r.tolist(), starts_c.tolist(), ends_c.tolist()  # run: columns [c0, c1)
    first_of_row = np.searchsorted(starts_r, np.arange(h + 1)).tolist()
    for r in range(1, h):
        a, a_end = first_of_row[r - 1], first_of_row[r]
        for k in range(first_of_row[r], first_of_row[r + 1]):
            while a < a_end and c1[a] <= c0[k]:  # runs above that end before this one starts
                a += 1
            b = a
            while b < a_end and c0[b] < c1[k]:  # overlapping runs above
                ra, rk = find(b), find(k)
                if ra != rk:
                    parent[rk] = ra
                b += 1
    groups: dict[int, list[int]] = {}
    for k in range(n):
        groups.setdefault(find(k), []).append(k)
    out = []
    for runs in groups.values():
        vs = np.concatenate([np.full(c1[k] - c0[k], rows[k], dtype=np.intp) for k in runs])
        us = np.concatenate([np.arange(c0[k], c1[k], dtype=np.intp) for k in runs])
        out.append((vs, us))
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


def _pale(patch: ImageArray) -> float:
    """Fraction of pale (unsaturated and not dark) pixels in ``patch``."""
    if patch.size == 0:
        return 0.0
    rgb = patch[..., :3].astype(np.float32)
    hi, lo = rgb.max(axis=-1), rgb.min(axis=-1)
    return float(((hi > 60.0) & (hi - lo < 0.22 * hi)).mean())


def spindle_end(image: ImageArray, det: HandleDetection) -> int:
    """Which end of the lever blob is its spindle: -1 the left end (``u_min``), +1 the
    right end (``u_max``), 0 when the image cannot tell (the ends look alike).

    Looks for the rose: at each end, the windows just above and just below the blob
    (half a blob height tall, two wide, from the end inwards: the rose is on the door,
    behind the lever, so seen from aside it shifts along the lever) are scored by their
    fraction of pale pixels
    (colour ratios, so exposure and light do not matter); the spindle end's windows hold
    the rose, the tip's the door; the end decided must score clearly more. When the ends
    score alike, an end cut by the image border is the spindle end if the other end, in
    view, is a bare tip.
    """
    bh = det.v_max - det.v_min + 1
    h, w = image.shape[:2]
    half = max(1, bh // 2)
    rows = (slice(max(det.v_min - half, 0), det.v_min), slice(det.v_max + 1, min(det.v_max + 1 + half, h)))
    score = []
    for centre in (det.u_min + bh, det.u_max - bh):
        cols = slice(max(centre - bh, 0), min(centre + bh + 1, w))
        score.append(sum(_pale(image[r, cols]) for r in rows))
    if abs(score[0] - score[1]) >= 0.1:
        return -1 if score[0] > score[1] else 1
    cut_left, cut_right = det.u_min == 0, det.u_max == w - 1
    if cut_left != cut_right and min(score) < 0.05:  # one end in view, and it is the tip
        return -1 if cut_left else 1
    return 0


def lever_length(det: HandleDetection, focal_px: float, depth: float) -> float:
    """Spindle-to-tip length (m) of a lever seen face on at ``depth`` (m): the blob's width
    less one blob height (the lever's rounded ends, a radius each)."""
    return max(det.blob_width - (det.v_max - det.v_min + 1), 1) * depth / focal_px
