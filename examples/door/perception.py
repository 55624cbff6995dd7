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
the tests."""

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
    """Boolean mask of handle-coloured pixels in an (H, W, 3) uint8 RGB image: red over 90,
    r - b > 0.55 r, g - b > 0.12 r and r - g > 0.3 r.

    In integers (9 r > 20 b, 25 (g - b) > 3 r, 7 r > 10 g: the same tests multiplied out),
    which on 8-bit pixels agree with the tests in single precision for every one of the
    2^24 colours (``tests/door/test_door_sense.py``) at half their cost."""
    if image.ndim != 3 or image.shape[2] < 3:
        raise ValueError(f"handle_mask: need an (H, W, 3) RGB image, got shape {image.shape}")
    if image.dtype != np.uint8:
        raise ValueError(
            f"handle_mask: need 8-bit pixels (uint8), got {image.dtype}; convert with .astype(np.uint8)"
        )
    r = image[..., 0].astype(np.int16)
    g = image[..., 1].astype(np.int16)
    b = image[..., 2].astype(np.int16)
    return (r > 90) & (9 * r > 20 * b) & (25 * (g - b) > 3 * r) & (7 * r > 10 * g)


def _runs(
    mask: npt.NDArray[np.bool_],
) -> tuple[npt.NDArray[np.intp], npt.NDArray[np.intp], npt.NDArray[np.intp], list[int]]:
    """The horizontal runs of ``mask`` (row, first column, column past the last; row-major
    order) and each run's component: the index of its component's root run.

    The runs of each row (found with numpy) are joined with the overlapping runs of the row
    above by union-find, so the Python work grows with the number of runs (a few per row),
    not of pixels."""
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

    c0, c1 = starts_c.tolist(), ends_c.tolist()  # run: columns [c0, c1)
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
    return starts_r, starts_c, ends_c, [find(k) for k in range(n)]


def blobs(mask: npt.NDArray[np.bool_]) -> list[tuple[npt.NDArray[np.intp], npt.NDArray[np.intp]]]:
    """The 4-connected components of ``mask`` as (rows, columns) index arrays, in the order
    of their first pixel (row-major)."""
    rows, c0, c1, root = _runs(mask)
    groups: dict[int, list[int]] = {}
    for k, g in enumerate(root):
        groups.setdefault(g, []).append(k)
    out = []
    for runs in groups.values():
        vs = np.concatenate([np.full(c1[k] - c0[k], rows[k], dtype=np.intp) for k in runs])
        us = np.concatenate([np.arange(c0[k], c1[k], dtype=np.intp) for k in runs])
        out.append((vs, us))
    return out


def detect_handle(image: ImageArray, min_pixels: int = MIN_PIXELS) -> HandleDetection | None:
    """The handle blob (see the module docs), or ``None`` when no elongated blob of at
    least ``min_pixels`` pixels is in the image.

    Each blob's area, bounding box and centroid come from its runs (:func:`_runs`), a
    few numpy calls for all blobs together: a noisy frame has dozens of blobs of sensor
    noise, each a handful of pixels."""
    mask = handle_mask(image)
    h, w = mask.shape
    rows, c0, c1, root = _runs(mask)
    if not root:
        return None
    # Components in the order of their first run (the order blobs() gives them).
    _, first, comp = np.unique(np.asarray(root), return_index=True, return_inverse=True)
    rank = np.empty(len(first), dtype=np.intp)
    rank[np.argsort(first)] = np.arange(len(first))
    comp = rank[comp]
    order = np.argsort(comp, kind="stable")
    bounds = np.flatnonzero(np.r_[True, np.diff(comp[order]) > 0])
    r, a, e = rows[order], c0[order], c1[order]
    length = e - a
    size = np.add.reduceat(length, bounds)
    u_min, u_max = np.minimum.reduceat(a, bounds), np.maximum.reduceat(e - 1, bounds)
    v_min, v_max = np.minimum.reduceat(r, bounds), np.maximum.reduceat(r, bounds)
    u_sum = np.add.reduceat((a + e - 1) * length // 2, bounds)  # sum of the run's columns
    v_sum = np.add.reduceat(r * length, bounds)
    ok = (size >= max(min_pixels, _MIN_BLOB)) & (u_max - u_min + 1 >= MIN_ELONGATION * (v_max - v_min + 1))
    if not ok.any():
        return None
    inside = (u_min > 0) & (v_min > 0) & (u_max < w - 1) & (v_max < h - 1)
    # The first blob with the largest (inside, size), as a scan in blob order keeps it.
    key = np.where(ok, inside * (int(size.max()) + 1) + size, -1)
    i = int(np.argmax(key))
    n = int(size[i])
    return HandleDetection(
        float(u_sum[i]) / n,
        float(v_sum[i]) / n,
        n,
        int(u_min[i]),
        int(u_max[i]),
        int(v_min[i]),
        int(v_max[i]),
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
