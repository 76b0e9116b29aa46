"""Paper Alg. 5 offline: naming a whole walk's detections per pass, by tracklets.

Our reading (docs/labelling.md, third version). A recording is analysed after the fact, so the
labeller sees the whole walk:

1. **Image coordinates and tracklets.** Each detection's viewing ray meets a vertical reference
   plane through the walking line at ``(a, h)`` (mm): precise even where the measured depth is
   not (a far-side marker seen between the legs gets the near leg's depth). Detections are
   linked frame to frame there into conservative tracklets (:mod:`telegait.gait.tracklets`).
2. **Trunk, passes, facing.** Detections above the knee band (SHO, HIP: no other marker is that
   high) give the body's along-line position per frame; its velocity gives the passes and their
   direction. The facing (and so the near side: :func:`telegait.gait.model.near_side`) is the
   pass's direction, carried into the standing frames before and after it until the trunk
   rotates (the near shoulder leaves its depth plane). Frames of a turn keep no labels.
3. **Per-frame solution with the subject model.** The body's mid-plane depth comes from the near
   SHO/HIP; each detection's side is judged from its depth relative to it, taken as the median
   over its tracklet (robust to the occasional wrong depth). Heights above the floor give the
   SHO, HIP, KNEE bands and the foot; in each band at most one detection per side. Each foot's
   ANKLE/HEEL/TOE are chosen jointly over all side/label assignments by the rigid foot: the
   model's ANKLE-HEEL, ANKLE-TOE, HEEL-TOE distances (``W6*``-``W8*``, points placed on the
   label's sagittal plane) and their order along the direction of progression
   (HEEL behind ANKLE behind TOE). A detection may stay unlabelled (false blob) at a cost.
4. **Tracklet vote.** The per-frame labels of a tracklet vote; a second solution adds a cost for
   departing from the tracklet's label, which fills frames that alone are ambiguous (a single
   foot marker) and removes isolated mistakes.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from itertools import combinations, pairwise, permutations, product

import numpy as np
from numpy.typing import NDArray
from scipy.ndimage import median_filter, uniform_filter1d
from scipy.stats import theilslopes

from telegait.gait.model import MARKER_NAMES, Ground, SubjectModel, near_side
from telegait.gait.tracklets import link_tracklets
from telegait.params import LabellingParams
from telegait.protocols import load_protocol

_N = len(MARKER_NAMES)
_IDX = {n: i for i, n in enumerate(MARKER_NAMES)}
_UPPER = ("SHO", "HIP", "KNEE")
_FOOT = ("ANKLE", "HEEL", "TOE")
_FOOT_PAIRS = (("ANKLE", "HEEL"), ("ANKLE", "TOE"), ("HEEL", "TOE"))
# Along the direction of progression: HEEL behind ANKLE behind TOE (foot pitch -60..+30 deg).
_ORDER_UNUSED = (("HEEL", "ANKLE"), ("ANKLE", "TOE"), ("HEEL", "TOE"))
# The costs, distances and times of the labelling are LabellingParams (Table I's group).
# Lateral markers (protocol direction "lateral": HIP, KNEE, ANKLE, TOE) face outward: on the
# far side they face away from the camera (LabellingParams.far_lateral_cost).
_LATERAL = frozenset(
    m.name[2:] for m in load_protocol("sagittal-12").markers if m.direction == "lateral"
)


@dataclass(frozen=True)
class WalkLabels:
    """Offline labelling of a walk.

    Attributes
    ----------
    index : ndarray of shape (F, 12), int
        Detection index per label (``MARKER_NAMES`` order), -1 = not labelled.
    direction : ndarray of shape (F,), int
        Walking direction along ``Ground.line_direction`` (+1 / -1) of the frames labelled with
        a facing, 0 in turns (no labels).
    tracklet : list of ndarray
        Tracklet id of every detection.
    mid_depth_mm : ndarray of shape (F,)
        Depth (``Ground.coordinates``' ``d``) of the body's mid-plane per frame, swaying with
        the trunk.
    lateral_offset_mm : dict label -> mm
        Each label's lateral offset from the mid-plane (``"R_HEEL"``: the right heel's),
        re-measured on the walk (:func:`_recentre`): a paretic foot may land wider.
    trunk_sway_mm : ndarray of shape (F,)
        The trunk's departure from the pass's straight line, included in ``mid_depth_mm``.
    """

    index: NDArray[np.int64]
    direction: NDArray[np.int64]
    tracklet: list[NDArray[np.int64]]
    mid_depth_mm: NDArray[np.float64]
    lateral_offset_mm: dict[str, float]
    trunk_sway_mm: NDArray[np.float64]

    def plane_depth_mm(self, ground: Ground) -> NDArray[np.float64]:
        """Depth of each label's sagittal plane per frame, (F, 12) (NaN in turns).

        The mid-plane minus (near side) or plus (far side) the label's lateral offset; SHO,
        HIP and KNEE sway with the trunk, the feet keep to the pass's line (the stance foot
        stays put while the trunk sways over it; with the sway on the feet too, the bench
        walks' heel-strike median error was 32 ms against 9-11 ms).
        """
        out = np.full((len(self.direction), _N), np.nan)
        lat = np.array([self.lateral_offset_mm[n] for n in MARKER_NAMES])
        side = np.array([n[0] for n in MARKER_NAMES])
        trunk = np.array([n[2:] in _UPPER for n in MARKER_NAMES])
        line = self.mid_depth_mm - self.trunk_sway_mm
        for sign in (1, -1):
            rows = self.direction == sign
            near = near_side(ground, 0.0 if sign > 0 else np.pi)
            base = np.where(trunk, self.mid_depth_mm[rows, None], line[rows, None])
            out[rows] = base + np.where(side == near, -lat, lat)
        return out


def _runs(mask: NDArray[np.bool_]) -> list[tuple[int, int]]:
    """(start, end-exclusive) of the True runs."""
    m = np.concatenate([[False], mask, [False]]).astype(np.int8)
    d = np.diff(m)
    return list(zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1), strict=True))


def _facing_runs(direction: NDArray[np.int64]) -> list[tuple[int, int]]:
    """(start, end-exclusive) of the runs of one non-zero direction.

    A pass may follow the previous one without turn frames between them (the trunk's speed
    never drops): the runs are split where the direction changes sign.
    """
    d = np.asarray(direction)
    cut = np.flatnonzero(d[1:] != d[:-1]) + 1
    edges = np.concatenate([[0], cut, [len(d)]])
    return [(int(a), int(b)) for a, b in pairwise(edges) if d[a] != 0]


def _mid_plane(
    mid_raw: NDArray[np.float64],
    along_mm: NDArray[np.float64],
    direction: NDArray[np.int64],
    sway_frames: int,
    default_mm: float,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The body's mid-plane depth per frame: a straight line per pass, and the trunk's sway.

    A pass is walked along a straight line, so each facing run's per-frame estimates
    ``mid_raw`` are fitted by a robust (Theil-Sen) line in ``along_mm``: the frames where the
    trunk is still rotating out of the turn (near markers in front of their plane, up to
    ~80 mm, for the first half second) do not pull it, as they pulled a 1 s running median.
    The trunk's side-to-side sway over the stance foot (~10 mm) is the running median of the
    residuals over ``sway_frames``, residuals beyond 3 robust SDs left out. Runs with fewer
    than 3 estimates take their median; turns are interpolated.

    Parameters
    ----------
    mid_raw : ndarray of shape (F,)
        Per-frame mid-plane depth estimates (NaN = none, e.g. in turns).
    along_mm : ndarray of shape (F,)
        Trunk position along the walking line.
    direction : ndarray of shape (F,), int
        Facing per frame (+1 / -1; 0 in turns).
    sway_frames : int
        Window of the residuals' running median (odd).
    default_mm : float
        Depth used where no run has an estimate.

    Returns
    -------
    line_mm, sway_mm : ndarray of shape (F,)
        The pass's line, and the trunk's departure from it (0 where unknown).
    """
    line = np.full(len(mid_raw), np.nan)
    for s0, s1 in _facing_runs(direction):
        raw, a = mid_raw[s0:s1], along_mm[s0:s1]
        ok = np.isfinite(raw)
        if ok.sum() >= 3 and np.ptp(a[ok]) > 0:
            slope, intercept, _, _ = theilslopes(raw[ok], a[ok])
            line[s0:s1] = intercept + slope * a
        elif ok.any():
            line[s0:s1] = np.median(raw[ok])
    line = _fill(line, default_mm)
    resid = mid_raw - line
    if not np.isfinite(resid).any():
        return line, np.zeros_like(line)
    robust_sd = 1.4826 * float(np.nanmedian(np.abs(resid)))
    with np.errstate(invalid="ignore"):
        resid[np.abs(resid) > 3.0 * robust_sd] = np.nan
    return line, median_filter(_fill(resid, 0.0), sway_frames, mode="nearest")


def _fill(x: NDArray[np.float64], default: float) -> NDArray[np.float64]:
    ok = np.isfinite(x)
    if not ok.any():
        return np.full_like(x, default)
    return np.interp(np.arange(len(x)), np.flatnonzero(ok), x[ok])


class _Frame:
    """One frame's detections in the coordinates the solver needs."""

    def __init__(self, xyz: NDArray[np.float64], ground: Ground, d_ref: float) -> None:
        self.xyz = xyz
        self.adh = ground.coordinates(xyz)
        self.depth = self.adh[:, 1]
        self.valid = np.all(np.isfinite(xyz), axis=1) & ground.in_corridor(self.adh)
        with np.errstate(invalid="ignore", divide="ignore"):
            on_plane = xyz * (d_ref / (xyz @ ground.depth_direction))[:, None]
        self.ah = ground.coordinates(on_plane)[:, [0, 2]]
        self.ah[~self.valid] = np.nan


def label_walk(
    frames_xyz_mm: list[NDArray[np.float64]],
    t_s: NDArray[np.float64],
    model: SubjectModel,
    ground: Ground,
    params: LabellingParams | None = None,
    *,
    first_direction: int | None = None,
) -> WalkLabels:
    """Offline Alg. 5: detection index per label of every frame of a walk.

    Parameters
    ----------
    frames_xyz_mm : list of ndarray of shape (K_f, 3)
        Each frame's unlabelled detections in camera space (depth-corrected).
    t_s : ndarray of shape (F,)
    model : SubjectModel
    ground : Ground
    params : LabellingParams, optional
    first_direction : int, optional
        Facing (+1 / -1 along the line) of the frames before the first pass (the static trial's);
        by default that of the first pass.

    Returns
    -------
    WalkLabels

    Examples
    --------
    See ``tests/gait/test_labelling.py``.
    """
    t_s = np.asarray(t_s, dtype=np.float64)
    if len(frames_xyz_mm) != len(t_s):
        raise ValueError(
            f"frames_xyz_mm has {len(frames_xyz_mm)} frames but t_s has {len(t_s)} samples"
        )
    params = params or LabellingParams()
    n_f = len(t_s)
    height = model.marker_height_mm
    lateral = model.lateral_offset_mm
    d_ref = (
        float(ground.line_point_mm @ ground.depth_direction)
        if ground.line_point_mm is not None
        else 3000.0
    )
    frames = [
        _Frame(np.asarray(x, dtype=np.float64).reshape(-1, 3), ground, d_ref) for x in frames_xyz_mm
    ]
    tracks = link_tracklets([f.ah for f in frames])
    thr_sho = 0.5 * (height["SHO"] + height["HIP"])
    thr_hip = 0.5 * (height["HIP"] + height["KNEE"])
    foot_top = max(height[b] for b in _FOOT)
    thr_knee = foot_top + 0.65 * (height["KNEE"] - foot_top)

    # -- trunk: along-line position, near-side depth, mid-plane -------------------------------
    trunk_a = np.full(n_f, np.nan)
    near_sho = np.full(n_f, np.nan)
    near_upper = {b: np.full(n_f, np.nan) for b in _UPPER}  # nearest depth per band
    mid_raw = np.full(n_f, np.nan)
    for i, fr in enumerate(frames):
        h = fr.adh[:, 2]
        up = fr.valid & (h > thr_hip)
        if not up.any():
            continue
        trunk_a[i] = np.median(fr.adh[up, 0])
        sho = fr.valid & (h > thr_sho)
        hip = up & ~sho
        knee = fr.valid & (h > thr_knee) & (h <= thr_hip)
        knee &= np.abs(fr.adh[:, 0] - trunk_a[i]) < params.knee_along_mm
        est = []
        for base, band in (("SHO", sho), ("HIP", hip), ("KNEE", knee)):
            if band.any():
                near_upper[base][i] = fr.depth[band].min()
                est.append(near_upper[base][i] + lateral[base])
        near_sho[i] = near_upper["SHO"][i]
        # The median of the near SHO, HIP and KNEE estimates: one marker read on the wrong
        # depth layer (the HIP under the hand, a SHO read behind the shoulder) does not move it.
        mid_raw[i] = np.median(est)
    # A frame without a SHO or HIP detection (a missed shoulder, the hand over the hip) takes
    # the trunk's position between its neighbours', so its legs are still labelled.
    trunk_a = _fill(trunk_a, np.nan)
    a_s = uniform_filter1d(_fill(trunk_a, 0.0), 9, mode="nearest")
    v = np.gradient(a_s, t_s) if n_f > 1 else np.zeros(n_f)
    direction, core = _directions(v, near_sho, t_s, first_direction, params)
    mid_raw[direction == 0] = np.nan  # turning: the near shoulder is not on its plane
    rate_hz = (n_f - 1) / (t_s[-1] - t_s[0]) if n_f > 1 and t_s[-1] > t_s[0] else 0.0
    sway_frames = 2 * round(params.sway_s * rate_hz / 2) + 1
    line_d, sway = _mid_plane(mid_raw, a_s, direction, sway_frames, d_ref)
    mid_d = line_d + sway
    # The static stand is short and its depths can be off (the hanging arm, a shoulder marker
    # read on the background): SHO, HIP and KNEE offsets are re-measured on the walk, as the
    # median depth of each band's nearest detection from the mid-plane (>= 1 s of frames).
    lateral = dict(lateral)
    for base, d in near_upper.items():
        rel = (d - mid_d)[(direction != 0) & np.isfinite(d)]
        if len(rel) and len(rel) >= params.min_pass_s * rate_hz:
            lateral[base] = float(-np.median(rel))
    model = model.model_copy(update={"lateral_offset_mm": lateral})

    # -- per facing segment: two solutions (per frame, then with the tracklet vote) -------------
    index = np.full((n_f, _N), -1, np.int64)
    for s0, s1 in _facing_runs(direction):
        sign = int(direction[s0])
        near = near_side(ground, 0.0 if sign > 0 else np.pi)
        seg = range(s0, s1)
        rel: dict[int, list[float]] = {}
        for i in seg:
            fr = frames[i]
            for k in np.flatnonzero(fr.valid):
                rel.setdefault(int(tracks[i][k]), []).append(fr.depth[k] - mid_d[i])
        track_rel = {t: (float(np.median(r)), len(r)) for t, r in rel.items()}
        solver = _FrameSolver(model, ground, sign, near, (thr_sho, thr_hip, thr_knee), params)
        prior: dict[int, tuple[str, float]] = {}
        core_votes: dict[int, dict[str, int]] = {}
        core_label: dict[int, str] = {}
        for round_ in range(2):
            votes: dict[int, dict[str, int]] = {}
            for i in seg:
                lab = solver.solve(frames[i], tracks[i], mid_d[i], trunk_a[i], track_rel, prior)
                if round_ == 1:
                    if not core[i]:
                        # Standing before or after the pass (the feet may be stepping round):
                        # a foot tracklet seen while walking keeps its walking label.
                        keep = {}
                        for k, tid in enumerate(tracks[i]):
                            name = core_label.get(int(tid))
                            if name and name not in keep:
                                keep[name] = k
                        lab = {
                            n: k for n, k in lab.items() if n not in keep and k not in keep.values()
                        }
                        lab.update(keep)
                    for name, k in lab.items():
                        index[i, _IDX[name]] = k
                else:
                    for name, k in lab.items():
                        tv = votes.setdefault(int(tracks[i][k]), {})
                        tv[name] = tv.get(name, 0) + 1
                        if core[i]:
                            cv = core_votes.setdefault(int(tracks[i][k]), {})
                            cv[name] = cv.get(name, 0) + 1
            if round_ == 0:
                for tid, cv in core_votes.items():
                    name, c = max(cv.items(), key=lambda x: x[1])
                    if name[2:] in _FOOT and c >= 0.8 * sum(cv.values()):
                        core_label[tid] = name
                for t, tv in votes.items():
                    name, c = max(tv.items(), key=lambda x: x[1])
                    n = track_rel.get(t, (0.0, 1))[1]
                    w = params.tracklet_vote_cost * (c / n) * min(1.0, (n - 1) / 4.0)
                    if w > 0:
                        prior[t] = (name, w)
    mid_d, lateral = _recentre(frames, index, np.where(core, direction, 0), mid_d, lateral, ground,
                               max(3, round(params.min_pass_s * rate_hz)))  # fmt: skip
    return WalkLabels(index, direction, tracks, mid_d, lateral, sway)


def _recentre(
    frames: list[_Frame],
    index: NDArray[np.int64],
    direction: NDArray[np.int64],
    mid_d: NDArray[np.float64],
    lateral: dict[str, float],
    ground: Ground,
    min_n: int,
) -> tuple[NDArray[np.float64], dict[str, float]]:
    """The mid-plane and each label's lateral offset re-measured from the labelled walk.

    The mid-plane comes from the near side's markers and the lateral offsets, which the
    static trial measured against the heels' midpoint (the far heel's depth read once, or
    anthropometry): a bias there moves every far-side plane by twice as much (80-90 mm seen
    on a bench walk). Walking, the far foot is seen between the legs on its own skin; for
    each foot marker labelled on both sides in ``min_n`` frames or more, the midpoint of the
    median near and far depths is a measurement of the mid-plane. Their median corrects
    ``mid_d``. Each label's lateral offset is then the median depth of that marker, labelled
    on the near side, from the corrected mid-plane (the two sides apart: a hemiparetic walk's
    paretic foot landed 14 mm wider than the other), else its base's over both sides, else
    the model's.

    Parameters
    ----------
    frames : list of _Frame
    index : ndarray of shape (F, 12), int
        Labels (detection index, -1 = none).
    direction : ndarray of shape (F,), int
        Facing of the walking frames, 0 elsewhere.
    mid_d : ndarray of shape (F,)
    lateral : dict base -> mm
        The model's offsets.
    ground : Ground
    min_n : int

    Returns
    -------
    mid_d : ndarray of shape (F,)
    lateral : dict label -> mm
    """
    rel: dict[tuple[str, str], list[float]] = {}
    for i in np.flatnonzero(direction):
        near = near_side(ground, 0.0 if direction[i] > 0 else np.pi)
        for name, j in _IDX.items():
            k = index[i, j]
            if k >= 0 and frames[i].valid[k]:
                key = ("near" if name[0] == near else "far", name)
                rel.setdefault(key, []).append(float(frames[i].depth[k] - mid_d[i]))
    by_base: dict[tuple[str, str], list[float]] = {}
    for (side, name), v in rel.items():
        by_base.setdefault((side, name[2:]), []).extend(v)
    med = {key: float(np.median(v)) for key, v in by_base.items() if len(v) >= min_n}
    centres = [
        0.5 * (med["near", b] + med["far", b])
        for b in _FOOT
        if ("near", b) in med and ("far", b) in med
    ]
    shift = float(np.median(centres)) if centres else 0.0
    out: dict[str, float] = {}
    for name in MARKER_NAMES:
        own = rel.get(("near", name), [])
        if len(own) >= min_n:
            out[name] = shift - float(np.median(own))
        elif ("near", name[2:]) in med:
            out[name] = shift - med["near", name[2:]]
        else:
            out[name] = lateral[name[2:]]
    return mid_d + shift, out


def _directions(
    v: NDArray[np.float64],
    near_sho: NDArray[np.float64],
    t_s: NDArray[np.float64],
    first_direction: int | None,
    params: LabellingParams,
) -> tuple[NDArray[np.int64], NDArray[np.bool_]]:
    """Walking direction of each frame (0 = turning) and which frames are walking.

    The passes are the runs of steady motion; their direction is carried into the standing
    frames before and after them until the near shoulder leaves its depth plane (rotation).
    """
    n_f = len(v)
    out = np.zeros(n_f, np.int64)
    core = np.zeros(n_f, bool)
    if n_f < 2:
        return out, core
    top = float(np.percentile(np.abs(v), 90))
    moving = np.abs(v) > max(params.moving_share * top, 150.0)
    runs = []
    for sgn in (1, -1):
        runs += [(a, b, sgn) for a, b in _runs(moving & (np.sign(v) == sgn))]
    runs.sort()
    # The near shoulder's depth, robust to a frame where it is missed (the far one is then
    # the nearest).
    near_sho = median_filter(_fill(near_sho, float(np.nanmedian(near_sho))), 7, mode="nearest")
    # Runs of one sign merge into a pass; a short one (the trunk swinging round in a turn) is not.
    joined: list[list[int]] = []
    for a, b, sgn in runs:
        if joined and joined[-1][2] == sgn:
            joined[-1][1] = b
        else:
            joined.append([a, b, sgn])
    merged: list[list[int]] = []
    for a, b, sgn in joined:
        if t_s[b - 1] - t_s[a] < params.min_pass_s:
            continue
        if merged and merged[-1][2] == sgn:
            merged[-1][1] = b
        else:
            merged.append([a, b, sgn])
    if not merged:
        return out, core
    if first_direction is not None and first_direction != merged[0][2]:
        merged.insert(0, [0, 0, int(first_direction)])
    claim = np.zeros((n_f, 2), np.int64)  # direction claimed by the previous / next pass
    for j, (a, b, sgn) in enumerate(merged):
        claim[a:b] = sgn
        core[a:b] = True
        lo = merged[j - 1][1] if j > 0 else 0
        hi = merged[j + 1][0] if j + 1 < len(merged) else n_f
        ref_end = np.nanmedian(near_sho[max(a, b - 10) : b]) if b > a else near_sho[0]
        f = b
        while f < hi and not _rotated(near_sho[f] - ref_end, t_s[f] - t_s[max(b - 1, 0)], params):
            claim[f, 0] = sgn
            f += 1
        ref_start = np.nanmedian(near_sho[a : min(b, a + 10)]) if b > a else near_sho[0]
        f = a - 1
        while f >= lo and not _rotated(
            near_sho[f] - ref_start, t_s[min(a, n_f - 1)] - t_s[f], params
        ):
            claim[f, 1] = sgn
            f -= 1
    for f in range(n_f):
        c = {int(x) for x in claim[f] if x != 0}
        if len(c) == 1:
            out[f] = c.pop()
    # Frames both neighbouring passes claim (no rotation seen between them): the closing step
    # of the pass before (up to closing_step_s), else the first step of the next (as long).
    for (_, b, sgn), (a2, _, sgn2) in pairwise(merged):
        if b == 0 or a2 >= n_f:
            continue
        both = (claim[b:a2, 0] == sgn) & (claim[b:a2, 1] == sgn2) & (out[b:a2] == 0)
        f = b + np.flatnonzero(both)
        closing = t_s[f] - t_s[b - 1] <= params.closing_step_s
        opening = t_s[a2] - t_s[f] <= params.closing_step_s
        out[f] = np.where(closing, sgn, np.where(opening, sgn2, 0))
    return out, core & (out != 0)


def _rotated(change_mm: float, after_s: float, params: LabellingParams) -> bool:
    """Whether the trunk has turned: the near shoulder's depth changed by >= ``rotation_mm``.

    A jump of >= ``shoulder_lost_mm`` is the near shoulder lost (the far one is then the
    nearest, ~450 mm behind), not a rotation, which passes through the values between: the
    facing is kept for up to ``closing_step_s`` (the closing step after a pass, the first
    step of the next).
    """
    d = abs(change_mm)
    return bool(
        d >= params.rotation_mm and (d < params.shoulder_lost_mm or after_s > params.closing_step_s)
    )


_BASE_ORDERS = list(permutations(range(3)))


@cache
def _foot_subsets(k: int) -> tuple[list[tuple[int, ...]], NDArray[np.int64]]:
    """The sets of at most three of ``k`` foot candidates (by size, then ``combinations``
    order), as tuples and as rows of 3 indices padded with ``k`` (an empty slot), (S, 3)."""
    subsets = [js for n in range(min(3, k) + 1) for js in combinations(range(k), n)]
    rows = np.array([js + (k,) * (3 - len(js)) for js in subsets], np.int64).reshape(-1, 3)
    return subsets, rows


@cache
def _foot_assignments(
    k: int,
    none_cost: float,
) -> tuple[list[tuple[tuple[int, ...], tuple[int, ...]]], NDArray[np.float64], NDArray[np.int64]]:
    """Each assignment of ``k`` foot candidates to no label, the near or the far foot, at most
    three per foot, in ``product`` order (the solver keeps the first of equal costs).

    Returns
    -------
    feet : list of A (near candidates, far candidates)
    costs : ndarray of shape (A,)
        ``none_cost`` times the number left unlabelled.
    sets : ndarray of shape (A, 2), int
        The near and the far set's index in :func:`_foot_subsets`.
    """
    position = {js: i for i, js in enumerate(_foot_subsets(k)[0])}
    feet, costs, sets = [], [], []
    for a in product((0, 1, 2), repeat=k):
        if a.count(1) <= 3 and a.count(2) <= 3:
            jn = tuple(j for j in range(k) if a[j] == 1)
            jf = tuple(j for j in range(k) if a[j] == 2)
            feet.append((jn, jf))
            costs.append(none_cost * a.count(0))
            sets.append((position[jn], position[jf]))
    return feet, np.array(costs), np.array(sets, np.int64).reshape(-1, 2)


@cache
def _near_counts(k: int) -> NDArray[np.float64]:
    """How many near-foot labels each of :func:`_foot_assignments`' assignments names, (A,)."""
    return np.array([len(jn) for jn, _ in _foot_assignments(k, 0.0)[0]], np.float64)


def _foot_pair_terms(pair: NDArray[np.float64]) -> list[NDArray[np.float64]]:
    """The pair costs of :func:`_best_foot_bases`' sums, gathered once per frame.

    ``pair`` (2, K, 3, K, 3) is the cost of two candidates as two bases, per foot. Returns, for
    the slot pairs (0, 1), (0, 2), (1, 2) of the sets of :func:`_foot_subsets` and each order of
    ``_BASE_ORDERS``, the cost of the two slots' candidates as their bases, (2, S, 6) each (an
    empty slot costs exact zeros).
    """
    n_side, k = pair.shape[:2]
    rows = _foot_subsets(k)[1]
    pc = np.zeros((n_side, k + 1, 3, k + 1, 3))
    pc[:, :k, :, :k] = pair
    side = np.arange(n_side)[:, None, None]
    bases = np.array(_BASE_ORDERS, np.int64)
    return [
        pc[side, rows[None, :, x, None], bases[None, None, :, x], rows[None, :, y, None],
           bases[None, None, :, y]]
        for x, y in ((0, 1), (0, 2), (1, 2))
    ]  # fmt: skip


def _best_foot_bases(
    unary: NDArray[np.float64], pair_terms: list[NDArray[np.float64]]
) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Each foot's best labelling of every set of at most three of its K candidates.

    ``unary`` (2, K, 3) is each candidate's cost as each foot base, ``pair_terms`` the pair
    costs of :func:`_foot_pair_terms`. For each foot and each set of :func:`_foot_subsets` the
    least total cost of the bases, one per candidate in the set's order, summed as unary of the
    first, its pairs with the later ones, unary of the second, ... (an empty slot adds exact
    zeros), and the index in ``_BASE_ORDERS`` of its bases (the first of equal costs; its first
    ``len(set)`` entries). Costs that are NaN count as inf.

    Returns
    -------
    cost : ndarray of shape (2, S)
    best : ndarray of shape (2, S), int
    """
    n_side, k = unary.shape[:2]
    rows = _foot_subsets(k)[1]
    u = np.zeros((n_side, k + 1, 3))
    u[:, :k] = unary
    side = np.arange(n_side)[:, None, None]
    bases = np.array(_BASE_ORDERS, np.int64)
    p01, p02, p12 = pair_terms
    u0, u1, u2 = (u[side, rows[None, :, x, None], bases[None, None, :, x]] for x in range(3))
    cost = np.zeros((n_side, len(rows), len(bases)))
    cost = cost + u0 + p01 + p02 + u1 + p12 + u2
    cost = np.where(np.isnan(cost), np.inf, cost)
    best = np.argmin(cost, axis=2)
    return np.take_along_axis(cost, best[..., None], axis=2)[..., 0], best


class _FrameSolver:
    """Labels of one frame given the facing, the mid-plane and the tracklets' evidence."""

    def __init__(
        self,
        model: SubjectModel,
        ground: Ground,
        sign: int,
        near: str,
        thresholds: tuple[float, float, float],
        params: LabellingParams,
    ) -> None:
        self.model = model
        self.params = params
        # How far from the trunk along the line each upper band's candidates may lie.
        self.along_mm = {
            "SHO": params.upper_along_mm,
            "HIP": params.upper_along_mm,
            "KNEE": params.knee_along_mm,
        }
        self.ground = ground
        self.sign = sign
        self.near = near
        self.far = "L" if near == "R" else "R"
        self.thr_sho, self.thr_hip, self.thr_knee = thresholds
        # Per frame (by identity; both rounds solve the same frames), the foot costs that do
        # not depend on the tracklet prior.
        self._foot_terms: dict[int, tuple[NDArray[np.float64], list[NDArray[np.float64]]]] = {}

    def _side_cost(self, r: float, sd: float, base: str, is_near: bool) -> float:
        e = (-1.0 if is_near else 1.0) * self.model.lateral_offset_mm[base]
        c = ((r - e) / sd) ** 2
        if not is_near and r < e:
            # A far-side marker seen past the near body takes the nearer surface's depth
            # (Alg. 3), up to the whole body width: nearer than its plane is weak evidence.
            return min(c, self.params.far_near_cap)
        if is_near and r > e:
            # A near marker on the silhouette (SHO on top of the shoulder) can be read on the
            # layer behind it: farther than its plane is weaker evidence than nearer. A near
            # heel's depth track can follow the floor behind it for a second or more.
            cap = self.params.near_far_foot_cap if base in _FOOT else self.params.near_far_cap
            return min(c, cap)
        if not is_near and base in _FOOT:
            # A far foot marker's depth track can follow the floor behind it in swing.
            return min(c, self.params.far_far_foot_cap)
        return min(c, self.params.side_cap)

    def _foot_geometry(
        self, fr: _Frame, cands: list[int], mid_d: float
    ) -> tuple[NDArray[np.float64], list[NDArray[np.float64]]]:
        """The foot candidates' height-order costs (K, 2, 3) and rigid-foot pair terms
        (:func:`_foot_pair_terms`) on each side's planes."""
        kc = np.array(cands)
        g = self.ground
        lat = np.array([self.model.lateral_offset_mm[b] for b in _FOOT])
        plane = mid_d + np.array([-1.0, 1.0])[:, None] * lat[None, :]  # (2 sides, 3 bases)
        scale = plane[None, :, :] / fr.depth[kc][:, None, None]  # (K, 2, 3)
        a0 = fr.xyz[kc] @ g.line_direction
        h0 = fr.xyz[kc] @ g.floor_normal
        pa = a0[:, None, None] * scale
        ph = h0[:, None, None] * scale + g.floor_offset_mm
        pd = np.broadcast_to(plane[None], scale.shape)
        pts = np.stack([pa, pd, ph], axis=-1)  # (K, 2, 3, 3)
        p = self.params
        unary = np.zeros((len(kc), 2, 3))
        standing = np.array([self.model.marker_height_mm[b] for b in _FOOT])
        unary += np.where(ph > (standing + p.foot_rise_mm)[None, None, :], p.foot_order_cost, 0.0)
        # The ankle never goes below its standing height (the heel dips ~15 mm at heel
        # strike): a lone far-foot marker at heel height is not the ANKLE.
        sunk = ph[:, :, 0] < standing[0] - p.ankle_sink_mm
        unary[:, :, 0] += np.where(sunk, p.foot_order_cost, 0.0)
        seg = np.zeros((3, 3))
        for i in range(3):
            for j in range(3):
                if i != j:
                    seg[i, j] = self.model.segment(_FOOT[i], _FOOT[j])
        # Pair costs of every (detection, base) pair on each side's planes, (2, K, 3, K, 3):
        # the rigid foot's distances and the order along the progression, HEEL (1) < ANKLE (0)
        # < TOE (2) (an ``ahead`` of the higher-ranked base below -margin costs the order cost).
        p_s = pts.transpose(1, 0, 2, 3)  # (2, K, 3, 3)
        diff = p_s[:, :, :, None, None, :] - p_s[:, None, None, :, :, :]  # (2, K, 3, K, 3, 3)
        dist = np.sqrt(np.sum(diff**2, axis=-1))
        pair = ((dist - seg[None, None, :, None, :]) / p.foot_pair_sd_mm) ** 2
        rank = np.array([1, 0, 2])
        along = p_s[..., 0]  # (2, K, 3)
        ahead = self.sign * (along[:, None, None, :, :] - along[:, :, :, None, None])
        later = rank[None, None, :, None, None] < rank[None, None, None, None, :]
        ahead = np.where(later, ahead, -ahead)  # y ahead of x when y ranks higher
        pair += np.where(ahead < -p.foot_order_margin_mm, p.foot_order_cost, 0.0)
        return unary, _foot_pair_terms(pair)

    def solve(
        self,
        fr: _Frame,
        tids: NDArray[np.int64],
        mid_d: float,
        trunk_a: float,
        track_rel: dict[int, tuple[float, int]],
        prior: dict[int, tuple[str, float]],
    ) -> dict[str, int]:
        out: dict[str, int] = {}
        if not fr.valid.any() or not np.isfinite(trunk_a):
            return out
        p = self.params
        h = fr.adh[:, 2]
        along = fr.adh[:, 0]

        def evidence(k: int) -> tuple[float, float, float]:
            t = int(tids[k])
            r, n = track_rel.get(t, (fr.depth[k] - mid_d, 1))
            if n >= 3:
                return r, p.side_sd_track_mm, 0.0
            return fr.depth[k] - mid_d, p.side_sd_frame_mm, p.short_track_cost * (n == 1)

        def prior_cost(k: int, name: str) -> float:
            voted = prior.get(int(tids[k]))
            return voted[1] if voted is not None and voted[0] != name else 0.0

        ev = {int(k): evidence(int(k)) for k in np.flatnonzero(fr.valid)}
        # Upper bands: at most one detection per side.
        for base in _UPPER:
            if base == "SHO":
                band = h > self.thr_sho
            elif base == "HIP":
                band = (h > self.thr_hip) & (h <= self.thr_sho)
            else:
                band = (h > self.thr_knee) & (h <= self.thr_hip)
            cands = [
                int(k)
                for k in np.flatnonzero(fr.valid & band)
                if abs(along[k] - trunk_a) < self.along_mm[base]
            ]
            best, best_c = (None, None), len(cands) * p.none_cost
            for kn in [None, *cands]:
                for kf in [None, *cands]:
                    if kn is not None and kn == kf:
                        continue
                    c = p.none_cost * (len(cands) - (kn is not None) - (kf is not None))
                    if kn is None and kf is not None:
                        c += p.far_alone_cost
                    for k, is_near in ((kn, True), (kf, False)):
                        if k is None:
                            continue
                        r, sd, short = ev[k]
                        side = self.near if is_near else self.far
                        c += self._side_cost(r, sd, base, is_near) + p.upper_short_factor * short
                        c += 0.0 if is_near or base not in _LATERAL else p.far_lateral_cost
                        c += prior_cost(k, f"{side}_{base}")
                    if c < best_c:
                        best, best_c = (kn, kf), c
            for k, side in zip(best, (self.near, self.far), strict=True):
                if k is not None:
                    out[f"{side}_{base}"] = k
        # Feet: joint side/label assignment with the rigid foot.
        cands = [
            int(k)
            for k in np.flatnonzero(fr.valid & (h <= self.thr_knee))
            if abs(along[k] - trunk_a) < p.foot_along_mm
        ]
        if not cands:
            return out
        cands = cands[:8]
        if id(fr) not in self._foot_terms:
            self._foot_terms[id(fr)] = self._foot_geometry(fr, cands, mid_d)
        order_unary, pair_terms = self._foot_terms[id(fr)]
        unary = order_unary + [
            [
                [
                    self._side_cost(ev[k][0], ev[k][1], b, is_near)
                    + ev[k][2]
                    + prior_cost(k, f"{side}_{b}")
                    for b in _FOOT
                ]
                for is_near, side in ((True, self.near), (False, self.far))
            ]
            for k in cands
        ]
        unary[:, 1] += [p.far_lateral_cost if b in _LATERAL else 0.0 for b in _FOOT]
        least, best = _best_foot_bases(unary.transpose(1, 0, 2), pair_terms)
        feet, none_cost, sets = _foot_assignments(len(cands), p.none_cost)
        # The first assignment of least cost, summed as (unlabelled + near) + far. (All costs
        # are >= 0: this is the choice the sequential search with pruning made.)
        total = none_cost + least[0, sets[:, 0]] + least[1, sets[:, 1]]
        # A near foot shows all three markers: each left unnamed costs, which only tells apart
        # choices where a detection could have been it (a near heel read behind its plane was
        # named the far heel and the near foot left without one).
        total = total + p.near_foot_missing_cost * (3 - _near_counts(len(cands)))
        a = int(np.argmin(total))
        if total[a] < np.inf:
            (jn, jf), (gn, gf) = feet[a], sets[a]
            bn, bf = _BASE_ORDERS[best[0, gn]], _BASE_ORDERS[best[1, gf]]
            out.update({f"{self.near}_{_FOOT[bn[x]]}": cands[j] for x, j in enumerate(jn)})
            out.update({f"{self.far}_{_FOOT[bf[x]]}": cands[j] for x, j in enumerate(jf)})
        return out
