"""Paper Alg. 5: naming the detected markers of each frame with the subject model.

Our reading (docs/labelling.md). A detection's viewing ray is precise (the image centroid is
sub-pixel) while its depth is not: a far-side marker seen between the legs often gets the near
leg's depth (Alg. 3 takes the nearest surface around the marker's hole). So the labels are
tracked **in the image**: every detection is put on the ray's intersection with a vertical
reference plane through the walking line, giving image coordinates ``(a, h)`` in mm (along the
line, height), independent of the measured depth. Per frame:

1. **Prediction** (step 1): a constant-velocity Kalman filter per label in ``(a, h)``
   (:mod:`telegait.gait.labelling_kalman`), with a process noise per body part (the swing foot
   accelerates most). A label hidden longer than ``max_predict_frames`` loses its track.
2. **Assignment**: the tracked labels and the detections form a cost matrix of squared
   Mahalanobis distances (plus, for the near side, the measured depth against the model's:
   near-side depth is reliable), solved with ``scipy.optimize.linear_sum_assignment``, a label
   costing ``gate_sigma^2`` when left unassigned.
3. **Geometry check** (steps 6, 8-10): each side's labelled pairs are placed in 3D on the
   label's own sagittal plane (body midline depth +- the model's lateral offset) and checked
   against the model's segment lengths (``W3*``-``W9*``); the worse-fitting label of an
   inconsistent pair is dropped. Vertical order SHO > HIP > KNEE > foot. On each foot the TOE
   is ahead of the HEEL along the direction of progression: a swapped pair is renamed.
4. **Re-acquisition**: a label without a track is taken only from a detection consistent with
   the model: its standing height band (SHO, HIP), and its segment lengths to the labelled
   markers of its side (a far SHO/HIP is also checked against the near one's position, the
   pelvis and shoulders being rigid enough). A lone blob with no labelled neighbour is never
   taken; a label is left missing rather than guessed.
5. The body midline (along the line, and in depth from the near side's upper markers), its
   velocity and the facing are updated; the facing (and so the near side) flips when the
   body walks the other way for ``_TURN_HOLD_S`` (a turn).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import linear_sum_assignment

from telegait.gait import labelling_kalman as kf
from telegait.gait.model import (
    BASES,
    MARKER_NAMES,
    SEGMENTS,
    Ground,
    StaticLabels,
    SubjectModel,
    near_side,
)
from telegait.params import LabellingParams

_N = len(MARKER_NAMES)
_SIDE = np.array([n[0] for n in MARKER_NAMES])
_BASE = [n[2:] for n in MARKER_NAMES]
_IDX = {n: i for i, n in enumerate(MARKER_NAMES)}
# White-noise acceleration per body part, mm/s^2 (the swing foot: 20-60 m/s^2).
_ACCEL = {"SHO": 4000.0, "HIP": 4000.0, "KNEE": 12000.0, "ANKLE": 25000.0, "HEEL": 30000.0}
_ACCEL["TOE"] = 30000.0
_NEAR_DEPTH_SD_MM = 60.0
_NEAR_DEPTH_CAP = 9.0
_UPPER_HEIGHT_BAND_MM = 110.0
_UPPER_ALONG_MM = 180.0  # far SHO/HIP from the near one, along the line
_FOOT_CEILING_BELOW_KNEE_MM = 150.0
_TURN_HOLD_S = 0.3
_WALK_SPEED_MM_S = 250.0
_ROTATION_MM = 110.0


@dataclass
class LabelState:
    """What one frame hands to the next (Kalman tracks, body midline and facing)."""

    pos: NDArray[np.float64]  # (12, 2) image coordinates (a, h), mm
    vel: NDArray[np.float64]
    cov: NDArray[np.float64]  # (12, 2, 2)
    age: NDArray[np.int64]  # frames since last labelled
    centre_a: float
    centre_d: float
    centre_vel: float
    facing: float
    t_s: float
    turning: bool = False
    pass_speed: float = 0.0  # fastest body speed of the current pass, mm/s
    hold_s: float = 0.0
    reinit: bool = False
    n_frames: int = 0


class MarkerLabeller:
    """Streaming Alg. 5: ``push`` each frame's detections, get the detection index per label.

    Parameters
    ----------
    model : SubjectModel
    ground : Ground
    params : LabellingParams, optional

    Examples
    --------
    See ``tests/gait/test_labelling.py``; :func:`label_frames` is the batch form.
    """

    def __init__(
        self, model: SubjectModel, ground: Ground, params: LabellingParams | None = None
    ) -> None:
        self.model = model
        self.ground = ground
        self.params = params or LabellingParams()
        self.state: LabelState | None = None
        self._height = np.array([model.marker_height_mm[b] for b in _BASE])
        self._lateral = np.array([model.lateral_offset_mm[b] for b in _BASE])
        self._accel = np.array([_ACCEL[b] for b in _BASE])
        self._ref_d = 0.0

    # -- coordinates -------------------------------------------------------------------------
    def _rays(self, xyz: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Image coordinates (K, 2) on the reference plane and measured depth (K,)."""
        g = self.ground
        depth = xyz @ g.depth_direction
        with np.errstate(invalid="ignore", divide="ignore"):
            on_plane = xyz * (self._ref_d / depth)[:, None]
        ah = np.column_stack(
            [on_plane @ g.line_direction, on_plane @ g.floor_normal + g.floor_offset_mm]
        )
        return ah, depth

    def _plane_points(
        self, xyz: NDArray[np.float64], depth: NDArray[np.float64], plane_d: float
    ) -> NDArray[np.float64]:
        """Ground coordinates (K, 3) of the detections moved along their rays to depth plane_d."""
        with np.errstate(invalid="ignore", divide="ignore"):
            p = xyz * (plane_d / depth)[:, None]
        return self.ground.coordinates(p)

    def _label_depth(self, centre_d: float, facing: float) -> NDArray[np.float64]:
        near = near_side(self.ground, facing)
        return centre_d + np.where(_SIDE == near, -1.0, 1.0) * self._lateral

    # -- start -------------------------------------------------------------------------------
    def start(self, xyz_mm: NDArray[np.float64], labels: StaticLabels, t_s: float) -> None:
        """Start the tracks from a frame labelled by :func:`label_static_frame`."""
        xyz = np.asarray(xyz_mm, dtype=np.float64).reshape(-1, 3)
        g = self.ground
        near = labels.near_side
        idx = np.array([labels.index[n] for n in MARKER_NAMES])
        depth = xyz @ g.depth_direction
        est = [
            depth[idx[m]] + self._lateral[m]
            for m in range(_N)
            if idx[m] >= 0 and _SIDE[m] == near and _BASE[m] in ("SHO", "HIP", "KNEE")
        ]
        centre_d = float(np.median(est)) if est else float(np.nanmedian(depth))
        self._ref_d = (
            float(g.line_point_mm @ g.depth_direction) if g.line_point_mm is not None else centre_d
        )
        ah, _ = self._rays(xyz)
        pos = np.zeros((_N, 2))
        age = np.full(_N, 10**6, np.int64)
        ok = idx >= 0
        pos[ok] = ah[idx[ok]]
        age[ok] = 0
        upper = [m for m in range(_N) if ok[m] and _BASE[m] in ("SHO", "HIP")]
        centre_a = float(np.median(pos[upper, 0])) if upper else float(np.median(pos[ok, 0]))
        self.state = LabelState(
            pos=pos,
            vel=np.zeros((_N, 2)),
            cov=kf.initial_covariance(_N, self.params.image_sd_mm, 100.0),
            age=age,
            centre_a=centre_a,
            centre_d=centre_d,
            centre_vel=0.0,
            facing=labels.facing,
            t_s=t_s,
        )

    # -- one frame ---------------------------------------------------------------------------
    def push(self, xyz_mm: NDArray[np.float64], t_s: float) -> NDArray[np.int64]:
        """Label one frame.

        Parameters
        ----------
        xyz_mm : ndarray of shape (K, 3)
            Detected marker centres, camera space (NaN rows ignored).
        t_s : float
            Frame time.

        Returns
        -------
        ndarray of shape (12,), int
            Detection index of each label of ``MARKER_NAMES`` (-1 = not labelled).
        """
        st = self.state
        if st is None:
            raise RuntimeError("MarkerLabeller.start must be called with a labelled frame first")
        p = self.params
        xyz = np.asarray(xyz_mm, dtype=np.float64).reshape(-1, 3)
        ah, depth = self._rays(xyz)
        adh = self.ground.coordinates(xyz)
        valid = np.all(np.isfinite(ah), axis=1) & np.isfinite(depth) & (depth > 0)
        valid &= self.ground.in_corridor(adh) | ~np.isfinite(adh[:, 1])
        dt = max(t_s - st.t_s, 1e-3)
        pos, vel, cov = st.pos.copy(), st.vel.copy(), st.cov.copy()
        for m in range(_N):
            pos[m : m + 1], vel[m : m + 1], cov[m : m + 1] = kf.predict(
                pos[m : m + 1], vel[m : m + 1], cov[m : m + 1], dt, self._accel[m]
            )
        turning = st.turning
        near = near_side(self.ground, st.facing)
        label_d = self._label_depth(st.centre_d, st.facing)
        fwd = np.sign(np.cos(st.facing))
        out = np.full(_N, -1, np.int64)
        cand = np.flatnonzero(valid)
        tracked = st.age <= p.max_predict_frames
        cost = np.full((_N, len(xyz)), np.inf)
        if cand.size:
            q = ah[cand]
            for m in np.flatnonzero(tracked):
                var = cov[m, 0, 0] + p.image_sd_mm**2
                c = np.sum((q - pos[m]) ** 2, axis=1) / var
                if not turning and (_SIDE[m] == near or _BASE[m] in ("SHO", "HIP")):
                    dd = (depth[cand] - label_d[m]) / _NEAR_DEPTH_SD_MM
                    cap = np.inf if _BASE[m] in ("SHO", "HIP") else _NEAR_DEPTH_CAP
                    c = c + np.minimum(dd**2, cap)
                cost[m, cand] = c
            miss = p.gate_sigma**2
            sub = cost[:, cand]
            big = np.concatenate(
                [np.where(np.isfinite(sub), sub, 1e9), np.where(np.eye(_N) > 0, miss, 1e9)], 1
            )
            rows, cols = linear_sum_assignment(big)
            for r, c in zip(rows, cols, strict=True):
                if c < cand.size and sub[r, c] < miss:
                    out[r] = cand[c]
        if not turning:
            self._fix_upper_sides(out, depth, st.centre_d, near)
        pts = np.stack([self._plane_points(xyz, depth, float(d)) for d in label_d])
        self._repair_feet(out, pts, fwd, turning)
        self._check_geometry(out, pts, cost, fwd, turning)
        restart = np.zeros(_N, bool)
        if st.reinit:
            # A new pass: the tracks that came through the turn are dropped and every label
            # is named afresh from the model (near side first).
            fresh = np.full(_N, -1, np.int64)
            self._reacquire(fresh, pts, depth, valid, label_d, near, fwd, False, every=True)
            restart[:] = True
            out[:] = fresh
        self._reacquire(out, pts, depth, valid, label_d, near, fwd, turning)
        # Kalman update of the labelled markers, restart of re-acquired ones.
        seen = out >= 0
        for m in np.flatnonzero(seen):
            z = ah[out[m] : out[m] + 1]
            if st.age[m] <= p.max_predict_frames and not restart[m]:
                pos[m : m + 1], vel[m : m + 1], cov[m : m + 1] = kf.update(
                    pos[m : m + 1], vel[m : m + 1], cov[m : m + 1], z, p.image_sd_mm
                )
            else:
                pos[m] = z[0]
                vel[m] = (st.centre_vel, 0.0)
                cov[m] = kf.initial_covariance(1, p.image_sd_mm, 1500.0)[0]
        age = np.where(seen, 0, st.age + 1)
        self.state = self._update_body(st, out, ah, depth, pos, vel, cov, age, t_s, dt, near)
        return out

    def _update_body(
        self,
        st: LabelState,
        out: NDArray[np.int64],
        ah: NDArray[np.float64],
        depth: NDArray[np.float64],
        pos: NDArray[np.float64],
        vel: NDArray[np.float64],
        cov: NDArray[np.float64],
        age: NDArray[np.int64],
        t_s: float,
        dt: float,
        near: str,
    ) -> LabelState:
        upper = [m for m in range(_N) if out[m] >= 0 and _BASE[m] in ("SHO", "HIP")]
        centre_a, centre_vel = st.centre_a + st.centre_vel * dt, st.centre_vel
        if upper:
            measured = float(np.median(ah[out[upper], 0]))
            centre_vel = 0.85 * st.centre_vel + 0.15 * (measured - st.centre_a) / dt
            centre_a = measured
        near_upper = [m for m in upper if _SIDE[m] == near]
        centre_d = st.centre_d
        rotating = False
        if near_upper and not st.turning:
            dev = depth[out[near_upper]] + self._lateral[near_upper] - st.centre_d
            rotating = bool(np.median(np.abs(dev)) > _ROTATION_MM)
            if not rotating and abs(centre_vel) > _WALK_SPEED_MM_S:
                centre_d = 0.9 * st.centre_d + 0.1 * float(np.median(dev + st.centre_d))
        facing, turning, hold_s = st.facing, st.turning, st.hold_s
        pass_speed, reinit = st.pass_speed, False
        speed = abs(centre_vel)
        if not turning:
            pass_speed = max(pass_speed, speed)
            slow = pass_speed > 2 * _WALK_SPEED_MM_S and speed < 0.4 * pass_speed
            if slow or rotating:
                turning, hold_s = True, 0.0
        else:
            # Walking straight again once the body moves steadily for _TURN_HOLD_S.
            # hold_s is signed: time spent moving steadily in one direction along the line.
            if speed > max(_WALK_SPEED_MM_S, 0.5 * pass_speed):
                step = float(np.sign(centre_vel)) * dt
                hold_s = hold_s + step if hold_s * step >= 0 else step
            else:
                hold_s = 0.0
            if abs(hold_s) >= _TURN_HOLD_S:
                facing = 0.0 if hold_s > 0 else np.pi
                turning, pass_speed, reinit = False, speed, True
        return LabelState(
            pos=pos,
            vel=vel,
            cov=cov,
            age=age,
            centre_a=centre_a,
            centre_d=centre_d,
            centre_vel=centre_vel,
            facing=facing,
            t_s=t_s,
            turning=turning,
            pass_speed=pass_speed,
            hold_s=hold_s,
            reinit=reinit,
            n_frames=st.n_frames + 1,
        )

    # -- geometry ----------------------------------------------------------------------------
    def _tol(self, a: str, b: str) -> float:
        length = self.model.segment(a, b)
        return max(self.params.segment_tolerance_mm, self.params.segment_tolerance_frac * length)

    def _seg_err(self, pts: NDArray[np.float64], s: str, i: int, j: int, a: str, b: str) -> float:
        """Segment-length error of detections i, j as bases a, b of side s, in tolerances."""
        d = float(np.linalg.norm(pts[_IDX[f"{s}_{a}"], i] - pts[_IDX[f"{s}_{b}"], j]))
        return abs(d - self.model.segment(a, b)) / self._tol(a, b)

    def _fix_upper_sides(
        self, out: NDArray[np.int64], depth: NDArray[np.float64], centre_d: float, near: str
    ) -> None:
        """SHO and HIP: the near side's marker is nearer the camera than the midline (their
        lateral offsets, ~200 mm, exceed Alg. 3's depth errors); rename a pair that is not."""
        far = "L" if near == "R" else "R"
        for b in ("SHO", "HIP"):
            i_near, i_far = _IDX[f"{near}_{b}"], _IDX[f"{far}_{b}"]
            dets = [int(out[i]) for i in (i_near, i_far) if out[i] >= 0]
            if not dets:
                continue
            dets.sort(key=lambda k: depth[k])
            out[i_near] = out[i_far] = -1
            for k in dets:
                i = i_near if depth[k] < centre_d else i_far
                if out[i] < 0:
                    out[i] = k

    def _repair_feet(
        self,
        out: NDArray[np.int64],
        pts: NDArray[np.float64],
        fwd: float,
        turning: bool,
    ) -> None:
        """Steps 8-10: the TOE is ahead of the HEEL along the progression; swap a swapped pair."""
        if turning:
            return
        for s in "RL":
            ih, it = _IDX[f"{s}_HEEL"], _IDX[f"{s}_TOE"]
            if out[ih] >= 0 and out[it] >= 0:
                if (pts[it, out[it], 0] - pts[ih, out[ih], 0]) * fwd < 0:
                    out[ih], out[it] = out[it], out[ih]

    def _check_geometry(
        self,
        out: NDArray[np.int64],
        pts: NDArray[np.float64],
        cost: NDArray[np.float64],
        fwd: float,
        turning: bool,
    ) -> None:
        """Drop the worse label of each pair off its segment length or out of vertical order."""
        for s in "RL":
            idx = {b: _IDX[f"{s}_{b}"] for b in BASES}
            while True:
                worst = None
                for a, b in SEGMENTS:
                    ia, ib = idx[a], idx[b]
                    if out[ia] < 0 or out[ib] < 0:
                        continue
                    err = self._seg_err(pts, s, out[ia], out[ib], a, b)
                    if err > 1.0 and (worst is None or err > worst[0]):
                        ca, cb = cost[ia, out[ia]], cost[ib, out[ib]]
                        worst = (err, ia if ca >= cb else ib)
                for hi, lo in (("SHO", "HIP"), ("HIP", "KNEE"), ("KNEE", "ANKLE")):
                    ia, ib = idx[hi], idx[lo]
                    if out[ia] >= 0 and out[ib] >= 0:
                        if pts[ia, out[ia], 2] < pts[ib, out[ib], 2]:
                            ca, cb = cost[ia, out[ia]], cost[ib, out[ib]]
                            worst = (np.inf, ia if ca >= cb else ib)
                if worst is None:
                    break
                out[worst[1]] = -1
            ih, it = idx["HEEL"], idx["TOE"]
            if not turning and out[ih] >= 0 and out[it] >= 0:
                if (pts[it, out[it], 0] - pts[ih, out[ih], 0]) * fwd < 0:
                    out[ih] = out[it] = -1

    def _reacquire(
        self,
        out: NDArray[np.int64],
        pts: NDArray[np.float64],
        depth: NDArray[np.float64],
        valid: NDArray[np.bool_],
        label_d: NDArray[np.float64],
        near: str,
        fwd: float,
        turning: bool,
        every: bool = False,
    ) -> None:
        """Steps 4-10 for labels without a track: only detections that fit the model."""
        st = self.state
        assert st is not None
        far = "L" if near == "R" else "R"
        free = valid.copy()
        free[out[out >= 0]] = False
        knee_h = self.model.marker_height_mm["KNEE"]
        for s in (near, far):
            o_side = "L" if s == "R" else "R"
            for b in BASES:
                m = _IDX[f"{s}_{b}"]
                if out[m] >= 0 or (st.age[m] <= self.params.max_predict_frames and not every):
                    continue
                pool = free.copy()
                if s == near and not turning:
                    # A near-side marker is nearly always visible and its depth is reliable:
                    # it may take back a detection a far-side label holds.
                    held = [int(out[i]) for i in range(_N) if _SIDE[i] == far and out[i] >= 0]
                    pool[held] = True
                ks = np.flatnonzero(pool)
                if ks.size == 0:
                    continue
                p = pts[m, ks]
                score = np.zeros(ks.size)
                ok = np.ones(ks.size, bool)
                n_checks = 0
                if b in ("SHO", "HIP"):
                    dh = np.abs(p[:, 2] - self._height[m])
                    ok &= dh < _UPPER_HEIGHT_BAND_MM
                    score += (dh / _UPPER_HEIGHT_BAND_MM) ** 2
                    other = _IDX[f"{o_side}_{b}"]
                    if out[other] >= 0:
                        da = np.abs(p[:, 0] - pts[other, out[other], 0])
                        ok &= da < _UPPER_ALONG_MM
                        score += (da / _UPPER_ALONG_MM) ** 2
                        n_checks += 1
                    elif s == near and not turning:
                        # Near side: its depth is reliable, the body centre is known.
                        ok &= np.abs(p[:, 0] - st.centre_a) < 2 * _UPPER_ALONG_MM
                        n_checks += 1
                    if not turning:
                        # Far SHO/HIP lie behind the midline even with a 150 mm depth error.
                        behind = depth[ks] > st.centre_d
                        ok &= behind if s == far else ~behind
                elif b == "KNEE":
                    ok &= np.abs(p[:, 2] - self._height[m]) < 200.0
                    hip, o_hip = _IDX[f"{s}_HIP"], _IDX[f"{o_side}_HIP"]
                    if out[hip] < 0 and out[o_hip] >= 0:
                        # The pelvis is rigid: this side's hip at the other hip's (a, h).
                        virt = pts[o_hip, out[o_hip]].copy()
                        virt[1] = label_d[hip]
                        length = self.model.segment("HIP", "KNEE")
                        err = np.abs(np.linalg.norm(p - virt, axis=1) - length)
                        err /= 2.0 * self._tol("HIP", "KNEE")
                        ok &= err < 1.0
                        score += err**2
                        n_checks += 1
                else:
                    ok &= p[:, 2] < knee_h - _FOOT_CEILING_BELOW_KNEE_MM
                if s == near and not turning:
                    ok &= np.abs(depth[ks] - label_d[m]) < 2 * _NEAR_DEPTH_SD_MM
                for a2, b2 in SEGMENTS:
                    if b not in (a2, b2):
                        continue
                    nb_base = b2 if a2 == b else a2
                    nb = _IDX[f"{s}_{nb_base}"]
                    if out[nb] < 0:
                        continue
                    err = np.array([self._seg_err(pts, s, k, out[nb], b, nb_base) for k in ks])
                    ok &= err < 1.0
                    score += err**2
                    n_checks += 1
                if not turning and b in ("HEEL", "TOE"):
                    o = _IDX[f"{s}_{'TOE' if b == 'HEEL' else 'HEEL'}"]
                    if out[o] >= 0:
                        ahead = (pts[o, out[o], 0] - p[:, 0]) * fwd
                        ok &= ahead > 0 if b == "HEEL" else ahead < 0
                if n_checks == 0 or not ok.any():
                    continue
                k = int(ks[ok][np.argmin(score[ok])])
                out[out == k] = -1
                out[m] = k
                free[k] = False


def label_frames(
    frames_xyz_mm: list[NDArray[np.float64]],
    t_s: NDArray[np.float64],
    model: SubjectModel,
    ground: Ground,
    start: StaticLabels,
    params: LabellingParams | None = None,
) -> NDArray[np.int64]:
    """Batch Alg. 5: detection index (F, 12) per label, -1 = not labelled.

    ``start`` labels ``frames_xyz_mm[0]`` (e.g. from :func:`label_static_frame`); the other
    frames are labelled with :class:`MarkerLabeller`.
    """
    lab = MarkerLabeller(model, ground, params)
    out = np.full((len(frames_xyz_mm), _N), -1, np.int64)
    for f, xyz in enumerate(frames_xyz_mm):
        xyz = np.asarray(xyz, dtype=np.float64).reshape(-1, 3)
        if f == 0:
            lab.start(xyz, start, float(t_s[0]))
            out[f] = [start.index[n] for n in MARKER_NAMES]
        else:
            out[f] = lab.push(xyz, float(t_s[f]))
    return out
