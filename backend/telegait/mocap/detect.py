"""Paper Alg. 2: connected-component marker detection with IR-weighted centroids.

The frame is scanned once per frame at a *floor* threshold (the lowest threshold Alg. 1 may
try). The pixels above the floor are packed into a small **mosaic**: each candidate region
is copied into its own column strip, separated by a column of zeros, together with the
frame coordinates of every mosaic pixel. Every later threshold (Alg. 1 tries several per
frame) is applied to the mosaic only, which holds a few hundred pixels instead of 217 088.
Thresholding at ``e >= floor`` can only shrink or split a floor region, never join two, so
connected components on the mosaic are exactly those of the full frame.

Paper symbols: ``(p, q) = (u, v)`` centroid in pixels (see :mod:`telegait.mocap.camera`),
``r_m`` marker radius (``radius_px``), ``r_r`` region radius (``region_radius_px``),
``e_d`` the frame's threshold (``threshold_ir``).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

# The floor scan marks occupied 4x4 blocks; any 8-connected component of the frame lies in
# one 8-connected component of the block image, so block components bound the regions.
_BLOCK_SHIFT = 2


class InputFrameError(ValueError):
    """Raised when an IR or depth frame has the wrong type, shape or dtype."""


def check_frame(name: str, image: object, shape: tuple[int, int]) -> NDArray[np.uint16]:
    """Validate one sensor image: an ndarray of ``shape`` and dtype uint16.

    Raises
    ------
    InputFrameError
        Naming ``name`` and what is wrong.
    """
    if not isinstance(image, np.ndarray):
        raise InputFrameError(f"{name} must be a numpy array, got {type(image).__name__}")
    if image.shape != shape:
        raise InputFrameError(f"{name} must have shape {shape}, got {image.shape}")
    if image.dtype != np.uint16:
        raise InputFrameError(f"{name} must have dtype uint16, got {image.dtype}")
    return image


@dataclass(frozen=True)
class Candidates:
    """The frame's pixels above ``floor_ir``, packed into a mosaic.

    Attributes
    ----------
    floor_ir : float
        Pixels strictly above this IR value are candidates.
    ir : ndarray of shape (h, w), uint16
        Mosaic of candidate IR values; 0 where there is no candidate pixel.
    u_px, v_px : ndarray of shape (h, w), float64
        Frame column and row of each mosaic pixel.
    n_regions : int
        Number of 4x4-block regions packed (an upper bound on the blob count at any
        threshold is the number of pixels; this is the number of strips).
    """

    floor_ir: float
    ir: NDArray[np.uint16]
    u_px: NDArray[np.float64]
    v_px: NDArray[np.float64]
    n_regions: int

    @property
    def n_pixels(self) -> int:
        return int(np.count_nonzero(self.ir))


@dataclass(frozen=True)
class Blobs:
    """Alg. 2 output for one frame, K blobs in decreasing order of ``radius_px``.

    Attributes
    ----------
    uv_px : ndarray of shape (K, 2)
        IR-weighted centroid ``(p, q)`` in the distorted image, pixels.
    radius_px : ndarray of shape (K,)
        Marker radius ``r_m``: weighted mean pixel distance to the centroid.
    region_radius_px : ndarray of shape (K,)
        Region radius ``r_r``: largest pixel distance to the centroid.
    mean_ir : ndarray of shape (K,)
        Mean IR of the blob's pixels (Alg. 1's ``k_q``).
    n_pixels : ndarray of shape (K,), int
        Pixel count ``rho``.
    """

    uv_px: NDArray[np.float64]
    radius_px: NDArray[np.float64]
    region_radius_px: NDArray[np.float64]
    mean_ir: NDArray[np.float64]
    n_pixels: NDArray[np.int64]

    def __len__(self) -> int:
        return len(self.radius_px)

    @classmethod
    def empty(cls) -> Blobs:
        zeros = np.zeros(0)
        return cls(np.zeros((0, 2)), zeros, zeros, zeros, np.zeros(0, dtype=np.int64))

    def take(self, index: NDArray[np.intp]) -> Blobs:
        """The blobs at ``index``, in that order."""
        return Blobs(
            self.uv_px[index],
            self.radius_px[index],
            self.region_radius_px[index],
            self.mean_ir[index],
            self.n_pixels[index],
        )


def find_candidates(
    ir: NDArray[np.uint16],
    floor_ir: float,
    exclude_uv_px: NDArray[np.float64] | None = None,
    exclude_radius_px: NDArray[np.float64] | None = None,
    exclude_index: NDArray[np.int64] | None = None,
) -> Candidates:
    """Scan the frame once and pack the pixels above ``floor_ir`` into a mosaic.

    Parameters
    ----------
    ir : ndarray of shape (H, W), uint16
        Validated IR frame.
    floor_ir : float
        Candidate pixels are those with ``ir > floor_ir``.
    exclude_uv_px : ndarray of shape (T, 2), optional
        Centres of discs to leave out (tracked interferers, :mod:`telegait.mocap.cleaning`).
    exclude_radius_px : ndarray of shape (T,), optional
        Radii of those discs.
    exclude_index : ndarray of int, optional
        Flat indices ``v * W + u`` of single pixels to leave out (hot pixels).

    Returns
    -------
    Candidates
    """
    mask = cv2.threshold(ir, floor_ir, 1, cv2.THRESH_BINARY)[1].astype(np.uint8, copy=False)
    if exclude_index is not None and len(exclude_index):
        mask.ravel()[exclude_index] = 0
    points = cv2.findNonZero(mask)
    if points is None:
        return _empty_candidates(floor_ir)
    points = points.reshape(-1, 2)  # OpenCV 4 gives (N, 1, 2), OpenCV 5 (N, 2)
    u = points[:, 0].astype(np.intp)
    v = points[:, 1].astype(np.intp)
    if exclude_uv_px is not None and len(exclude_uv_px):
        d2 = (u[:, None] - exclude_uv_px[None, :, 0]) ** 2 + (
            v[:, None] - exclude_uv_px[None, :, 1]
        ) ** 2
        keep = np.all(d2 > np.asarray(exclude_radius_px)[None, :] ** 2, axis=1)
        u, v = u[keep], v[keep]
        if len(u) == 0:
            return _empty_candidates(floor_ir)
    bu, bv = u >> _BLOCK_SHIFT, v >> _BLOCK_SHIFT
    blocks = np.zeros((int(bv.max()) + 1, int(bu.max()) + 1), np.uint8)
    blocks[bv, bu] = 1
    n_regions, block_labels = cv2.connectedComponents(blocks, connectivity=8)
    region = block_labels[bv, bu] - 1
    n_regions -= 1
    u_min = np.full(n_regions, ir.shape[1], np.intp)
    v_min = np.full(n_regions, ir.shape[0], np.intp)
    u_max = np.zeros(n_regions, np.intp)
    v_max = np.zeros(n_regions, np.intp)
    np.minimum.at(u_min, region, u)
    np.minimum.at(v_min, region, v)
    np.maximum.at(u_max, region, u)
    np.maximum.at(v_max, region, v)
    widths = u_max - u_min + 1
    offsets = np.concatenate([[0], np.cumsum(widths + 1)[:-1]])
    height = int((v_max - v_min).max()) + 1
    width = int(offsets[-1] + widths[-1])
    mosaic_col = u - u_min[region] + offsets[region]
    mosaic_row = v - v_min[region]
    mosaic = np.zeros((height, width), np.uint16)
    u_px = np.zeros((height, width))
    v_px = np.zeros((height, width))
    mosaic[mosaic_row, mosaic_col] = ir[v, u]
    u_px[mosaic_row, mosaic_col] = u
    v_px[mosaic_row, mosaic_col] = v
    return Candidates(float(floor_ir), mosaic, u_px, v_px, n_regions)


def _empty_candidates(floor_ir: float) -> Candidates:
    return Candidates(
        float(floor_ir), np.zeros((1, 1), np.uint16), np.zeros((1, 1)), np.zeros((1, 1)), 0
    )


def label_blobs(candidates: Candidates, threshold_ir: float) -> tuple[int, NDArray[np.int32]]:
    """Connected components (8-connected) of the candidates above ``threshold_ir``.

    Returns
    -------
    n_blobs : int
    labels : ndarray of shape (h, w), int32
        0 for background, ``1..n_blobs`` for blob pixels, in mosaic coordinates.
    """
    binary = (candidates.ir > threshold_ir).view(np.uint8)
    n_labels, labels = cv2.connectedComponents(binary, connectivity=8)
    return n_labels - 1, labels


def count_blobs(candidates: Candidates, threshold_ir: float) -> int:
    """Number of blobs at ``threshold_ir`` (Alg. 1's ``f``)."""
    return label_blobs(candidates, threshold_ir)[0]


def detect_blobs(
    candidates: Candidates,
    threshold_ir: float,
    *,
    soft_edges: bool = False,
    plain_centroids: bool = False,
    split: SplitRule | None = None,
) -> Blobs:
    """Alg. 2: label the thresholded frame and measure each blob.

    Each pixel ``P`` of blob ``M_i`` is weighted by ``P - e_d`` normalised by
    ``v = g - rho * e_d`` (steps 3-5), so the weights of a blob sum to one:

    ``(p, q) = sum((u, v) * (P - e_d)) / v``,
    ``r_m = sum(|(u, v) - (p, q)| * (P - e_d)) / v``,
    ``r_r = max |(u, v) - (p, q)|`` (the region's extent; see docs/mocap.md).

    Parameters
    ----------
    candidates : Candidates
        From :func:`find_candidates` with ``floor_ir <= threshold_ir``.
    threshold_ir : float
        Alg. 1's ``e_d``.
    soft_edges : bool
        Our addition: a blob found at ``e_d`` keeps only its brightest pixels, while the
        partly covered pixels at its rim carry the sub-pixel position. If set, the centroid
        of each blob whose floor-level region holds no other blob is taken over that whole
        region with weights ``P - floor_ir``. Radii stay as Alg. 2 defines them.
    plain_centroids : bool
        Weight every pixel equally (the static-threshold baseline of the paper's [25]).
    split : SplitRule, optional
        Our addition: if fewer blobs than ``split.expected_blobs`` are found, blobs that look
        like two merged markers are cut in two first (:func:`split_merged`).

    Returns
    -------
    Blobs
        Sorted by decreasing ``radius_px`` (the order Alg. 1 step 4 needs).

    Examples
    --------
    >>> ir = np.zeros((424, 512), np.uint16); ir[100:103, 200:203] = 60000
    >>> blobs = detect_blobs(find_candidates(ir, 1000.0), 1000.0)
    >>> blobs.uv_px.tolist()
    [[201.0, 101.0]]
    """
    n_blobs, labels = label_blobs(candidates, threshold_ir)
    if n_blobs == 0:
        return Blobs.empty()
    flat = labels.ravel()
    inside = np.flatnonzero(flat)
    lab = flat[inside] - 1
    ir = candidates.ir.ravel()[inside].astype(np.float64)
    u = candidates.u_px.ravel()[inside]
    v = candidates.v_px.ravel()[inside]
    weight = np.ones_like(ir) if plain_centroids else ir - threshold_ir
    if split is not None and n_blobs < split.expected_blobs:
        lab, n_split = split_merged(lab, u, v, weight, n_blobs, split)
        if n_split > n_blobs:
            n_blobs = n_split
            labels = labels.copy()
            labels.ravel()[inside] = lab + 1
    total = np.bincount(lab, weight, n_blobs)
    n_pixels = np.bincount(lab, minlength=n_blobs)
    p = np.bincount(lab, weight * u, n_blobs) / total
    q = np.bincount(lab, weight * v, n_blobs) / total
    dist = np.hypot(u - p[lab], v - q[lab])
    radius = np.bincount(lab, weight * dist, n_blobs) / total
    region_radius = np.zeros(n_blobs)
    np.maximum.at(region_radius, lab, dist)
    mean_ir = np.bincount(lab, ir, n_blobs) / n_pixels
    uv = np.stack([p, q], axis=1)
    if soft_edges:
        uv = _soft_edge_centroids(candidates, labels, n_blobs, uv)
    order = np.argsort(-radius, kind="stable")
    return Blobs(uv, radius, region_radius, mean_ir, n_pixels).take(order)


@dataclass(frozen=True)
class SplitRule:
    """When a blob is taken for two merged markers (see :func:`split_merged`).

    Attributes
    ----------
    expected_blobs : int
        Alg. 1's ``n``: blobs are split only while the frame has fewer than this.
    min_area_ratio : float
        A blob's pixel count over the frame's median blob pixel count, at least.
    min_separation_px : float
        Separation of the two markers implied by the blob's elongation, at least:
        ``2 sqrt(lambda_1 - lambda_2)`` from the IR-weighted second moments (two equal
        spots ``s`` apart add ``s^2 / 4`` to the major-axis variance only).
    tracks : SplitTracks, optional
        The streaming API's marker tracks; ``None`` or no tracks: the shape alone decides.
    """

    expected_blobs: int
    min_area_ratio: float
    min_separation_px: float
    tracks: SplitTracks | None = None


@dataclass(frozen=True)
class SplitTracks:
    """Where the marker tracks expect a marker in this frame (:mod:`telegait.mocap.tracks`).

    A blob is split only if at least two predictions lie within ``gate_px`` of one of its
    pixels, or exactly one does, that track moves slower than ``blur_min_speed_px`` (a
    single marker elongated by motion blur carries one fast track) and another track lies
    within ``single_neighbour_px`` (a lone marker, the knee, has no marker near enough to
    merge with). If two of the tracks near it are steady (measured in the last two frames,
    speed above 0, and slower than ``blur_min_speed_px``), its area ratio needs only
    ``pair_min_area_ratio``.

    Attributes
    ----------
    predicted_uv_px : ndarray of shape (M, 2)
        Each track's predicted position, px.
    speed_px : ndarray of shape (M,)
        Each track's image speed, px per frame.
    gate_px : float
    blur_min_speed_px : float
        Px per frame.
    """

    predicted_uv_px: NDArray[np.float64]
    speed_px: NDArray[np.float64]
    gate_px: float
    blur_min_speed_px: float
    pair_min_area_ratio: float = np.inf
    """A blob two steady tracks lie near needs only this area ratio (if below
    ``SplitRule.min_area_ratio``): markers nearer the camera than most of the frame's are
    larger than the frame's median blob, so a pair of them may fall short of the ratio.
    Speed 0 marks a track started or unseen in the last frame (:func:`update_tracks
    <telegait.mocap.tracks.update_tracks>` gives those no velocity): not steady."""
    single_neighbour_px: float = np.inf
    """A blob only one (slow) track lies near is split only if another track lies within
    this distance of one of its pixels."""


def split_merged(
    lab: NDArray[np.intp],
    u: NDArray[np.float64],
    v: NDArray[np.float64],
    weight: NDArray[np.float64],
    n_blobs: int,
    rule: SplitRule,
) -> tuple[NDArray[np.intp], int]:
    """Cut blobs that hold two touching markers in two; our addition to Alg. 2.

    Markers a few pixels apart in the image (heel, ankle and toe of one foot; both heels as
    the feet pass) merge into one blob above the threshold. A blob is split if the frame
    has fewer than ``rule.expected_blobs`` blobs, its area is at least
    ``rule.min_area_ratio`` times the frame's median blob area and its elongation implies
    markers at least ``rule.min_separation_px`` apart (and, given the marker tracks'
    predictions ``rule.tracks``, two of them lie near its pixels, or one of a slow track:
    :class:`SplitTracks`); the most elongated go first, one
    split per missing blob. The cut is the IR-weighted two-means along the major axis
    (1D, exact: every cut between sorted projections is tried), in the blob's pixels only.

    Parameters
    ----------
    lab : ndarray of shape (N,), int
        Blob index (0-based) of each blob pixel.
    u, v, weight : ndarray of shape (N,)
        Frame column, row and Alg. 2 weight of each pixel.
    n_blobs : int
    rule : SplitRule

    Returns
    -------
    lab : ndarray of shape (N,)
        New blob indices; a split blob keeps its index for one half, the other half gets
        ``n_blobs, n_blobs + 1, ...``.
    n_blobs : int
        Blob count after splitting.
    """
    n_pixels = np.bincount(lab, minlength=n_blobs)
    if n_blobs < 3:
        return lab, n_blobs
    total = np.bincount(lab, weight, n_blobs)
    ok = total > 0
    safe = np.where(ok, total, 1.0)
    p = np.bincount(lab, weight * u, n_blobs) / safe
    q = np.bincount(lab, weight * v, n_blobs) / safe
    du, dv = u - p[lab], v - q[lab]
    suu = np.bincount(lab, weight * du * du, n_blobs) / safe
    svv = np.bincount(lab, weight * dv * dv, n_blobs) / safe
    suv = np.bincount(lab, weight * du * dv, n_blobs) / safe
    spread = np.sqrt(np.maximum((suu - svv) ** 2 / 4 + suv**2, 0.0))  # (l1 - l2) / 2
    separation = 2 * np.sqrt(2 * spread)
    area_ratio = n_pixels / np.median(n_pixels)
    tracks = rule.tracks
    tracked = tracks is not None and len(tracks.predicted_uv_px) > 0
    # Blobs two steady tracks expect pass from the pair ratio on; others need the full one.
    least_ratio = min(rule.min_area_ratio, tracks.pair_min_area_ratio) if tracked else np.inf
    chosen = np.flatnonzero(
        ok
        & (n_pixels >= 4)
        & (area_ratio >= min(rule.min_area_ratio, least_ratio))
        & (separation >= rule.min_separation_px)
    )
    if tracked:
        near = _predictions_near(lab, u, v, chosen, tracks.predicted_uv_px, tracks.gate_px)
        slow = near & (tracks.speed_px < tracks.blur_min_speed_px)
        n_near = near.sum(axis=1)
        big = area_ratio[chosen] >= rule.min_area_ratio
        steady = near & (tracks.speed_px > 0) & (tracks.speed_px < tracks.blur_min_speed_px)
        pair = (n_near >= 2) & (big | (steady.sum(axis=1) >= 2))
        single = big & (n_near == 1) & slow.any(axis=1)
        if single.any() and np.isfinite(tracks.single_neighbour_px):
            around = _predictions_near(
                lab, u, v, chosen, tracks.predicted_uv_px, tracks.single_neighbour_px
            )
            single &= around.sum(axis=1) >= 2
        chosen = chosen[pair | single]
    chosen = chosen[np.argsort(-separation[chosen], kind="stable")]
    chosen = chosen[: rule.expected_blobs - n_blobs]
    if len(chosen) == 0:
        return lab, n_blobs
    lab = lab.copy()
    new = n_blobs
    for b in chosen:
        idx = np.flatnonzero(lab == b)
        # Major axis of the 2x2 moment matrix.
        angle = 0.5 * np.arctan2(2 * suv[b], suu[b] - svv[b])
        proj = du[idx] * np.cos(angle) + dv[idx] * np.sin(angle)
        order = np.argsort(proj, kind="stable")
        w = weight[idx][order]
        x = proj[order]
        cw = np.cumsum(w)
        cwx = np.cumsum(w * x)
        cwxx = np.cumsum(w * x * x)
        w_all, wx_all, wxx_all = cw[-1], cwx[-1], cwxx[-1]
        left_w, right_w = cw[:-1], w_all - cw[:-1]
        valid = (left_w > 0) & (right_w > 0)
        # Weighted within-cluster sum of squares of each cut (between order[i], order[i+1]).
        ssw = (cwxx[:-1] - cwx[:-1] ** 2 / np.where(valid, left_w, 1.0)) + (
            (wxx_all - cwxx[:-1]) - (wx_all - cwx[:-1]) ** 2 / np.where(valid, right_w, 1.0)
        )
        ssw = np.where(valid & (np.diff(x) > 0), ssw, np.inf)
        if not np.isfinite(ssw).any():
            continue
        cut = int(np.argmin(ssw))
        lab[idx[order[cut + 1 :]]] = new
        new += 1
    return lab, new


def _predictions_near(
    lab: NDArray[np.intp],
    u: NDArray[np.float64],
    v: NDArray[np.float64],
    blobs: NDArray[np.intp],
    predicted_uv_px: NDArray[np.float64],
    gate_px: float,
) -> NDArray[np.bool_]:
    """Which predicted positions lie within ``gate_px`` of a pixel of each of ``blobs``.

    Returns
    -------
    ndarray of shape (len(blobs), M), bool
    """
    where = np.full(int(lab.max()) + 1, -1, np.intp)
    where[blobs] = np.arange(len(blobs))
    pixel = np.flatnonzero(where[lab] >= 0)
    d2 = (u[pixel, None] - predicted_uv_px[None, :, 0]) ** 2 + (
        v[pixel, None] - predicted_uv_px[None, :, 1]
    ) ** 2
    rows, cols = np.nonzero(d2 <= gate_px**2)
    near = np.zeros((len(blobs), len(predicted_uv_px)), bool)
    near[where[lab[pixel[rows]]], cols] = True
    return near


def _soft_edge_centroids(
    candidates: Candidates, labels: NDArray[np.int32], n_blobs: int, uv_px: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Replace each blob's centroid by its floor region's, where the region holds one blob."""
    n_regions, regions = label_blobs(candidates, candidates.floor_ir)
    flat = regions.ravel()
    inside = np.flatnonzero(flat)
    region = flat[inside] - 1
    weight = candidates.ir.ravel()[inside].astype(np.float64) - candidates.floor_ir
    total = np.bincount(region, weight, n_regions)
    p = np.bincount(region, weight * candidates.u_px.ravel()[inside], n_regions) / total
    q = np.bincount(region, weight * candidates.v_px.ravel()[inside], n_regions) / total
    blob = labels.ravel()[inside] - 1
    in_blob = blob >= 0
    region_of_blob = np.zeros(n_blobs, np.intp)
    region_of_blob[blob[in_blob]] = region[in_blob]
    blobs_per_region = np.bincount(region_of_blob, minlength=n_regions)
    alone = blobs_per_region[region_of_blob] == 1
    refined = uv_px.copy()
    refined[alone, 0] = p[region_of_blob[alone]]
    refined[alone, 1] = q[region_of_blob[alone]]
    return refined
