"""Paper Alg. 5: naming the detected markers of each frame with the subject model.

Our reading (docs/labelling.md). Per frame, in the ground coordinates ``(a, d, h)`` of
:class:`telegait.gait.model.Ground`:

1. **Prediction** (step 1): every label has a constant-velocity Kalman filter
   (:mod:`telegait.gait.labelling_kalman`); a label hidden for more than
   ``max_predict_frames`` keeps no prediction and is re-acquired from the model alone.
2. **Model prior** (steps 4-10): the label's standing height (SHO, HIP, KNEE narrow bands; the
   foot markers below the knee), its side from depth (the near side, nearer the camera,
   follows from the facing: it changes at each turn) at the model's lateral offset from the
   tracked body midline, and its distance along the line from the body centre.
3. **Assignment**: the squared standardised distances to prediction and prior form a cost
   matrix solved by ``scipy.optimize.linear_sum_assignment``, a label left unassigned costing
   ``gate_sigma^2`` per term (the detection is further than ``gate_sigma`` SD on average).
4. **Geometry check** (steps 6, 8-10): every labelled pair of a segment whose distance
   disagrees with the model's (``segment_tolerance_mm`` / ``_frac``) loses the label that
   fitted worse; a foot whose heel is not behind its toe along the facing is dropped.
   A label is left missing rather than guessed.
5. The body midline, velocity and facing are updated from the labelled upper markers; the
   facing flips when the body walks the other way (> 0.25 m/s for 0.3 s).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from itertools import permutations

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import linear_sum_assignment

from telegait.gait import labelling_kalman as kf
from telegait.gait.model import (
    BASES,
    FOOT,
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
# Prior SDs (mm) per base: height, lateral (depth), along the line from the body centre.
_HEIGHT_SD = {"SHO": 45.0, "HIP": 45.0, "KNEE": 70.0}
_LATERAL_SD = {"SHO": 60.0, "HIP": 60.0, "KNEE": 60.0, "ANKLE": 50.0, "HEEL": 50.0, "TOE": 50.0}
_ALONG_SD = {"SHO": 150.0, "HIP": 150.0, "KNEE": 250.0, "ANKLE": 400.0, "HEEL": 400.0, "TOE": 450.0}
_FOOT_CEILING_BELOW_KNEE_MM = 150.0
_TURN_SPEED_MM_S = 250.0
_TURN_HOLD_S = 0.3
_PRIOR_WEIGHT_TRACKED = 0.25


@dataclass
class LabelState:
    """What one frame hands to the next (Kalman tracks, body midline and facing)."""

    pos: NDArray[np.float64]
    vel: NDArray[np.float64]
    cov: NDArray[np.float64]
    age: NDArray[np.int64]
    centre: NDArray[np.float64]  # (a, d) of the body midline
    centre_vel: NDArray[np.float64]
    facing: float
    t_s: float
    reverse_s: float = 0.0
    n_frames: int = 0
    history: list[int] = field(default_factory=list)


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
        self._knee_h = model.marker_height_mm["KNEE"]

    def start(self, xyz_mm: NDArray[np.float64], labels: StaticLabels, t_s: float) -> None:
        """Start the tracks from a frame labelled by :func:`label_static_frame`."""
        adh = self.ground.coordinates(np.asarray(xyz_mm, dtype=np.float64).reshape(-1, 3))
        pos = np.full((_N, 3), np.nan)
        age = np.full(_N, 10**6, np.int64)
        for m, name in enumerate(MARKER_NAMES):
            i = labels.index[name]
            if i >= 0:
                pos[m], age[m] = adh[i], 0
        near = labels.near_side
        upper = [m for m in range(_N) if _BASE[m] in ("SHO", "HIP") and age[m] == 0]
        centre = self._centre_from(pos, upper, near)
        self.state = LabelState(
            pos=np.nan_to_num(pos),
            vel=np.zeros((_N, 3)),
            cov=kf.initial_covariance(_N, self.params.measurement_sd_mm, 300.0),
            age=age,
            centre=centre,
            centre_vel=np.zeros(2),
            facing=labels.facing,
            t_s=t_s,
        )

    def _expected_depth_sign(self, facing: float) -> NDArray[np.float64]:
        near = near_side(self.ground, facing)
        return np.where(_SIDE == near, -1.0, 1.0)

    def _centre_from(
        self, adh: NDArray[np.float64], members: list[int], near: str
    ) -> NDArray[np.float64]:
        sign = np.where(_SIDE == near, -1.0, 1.0)
        est = [(adh[m, 0], adh[m, 1] - sign[m] * self._lateral[m]) for m in members]
        return np.median(np.array(est), axis=0) if est else np.full(2, np.nan)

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
        adh = self.ground.coordinates(xyz)
        valid = np.all(np.isfinite(adh), axis=1) & self.ground.in_corridor(adh)
        cand = np.flatnonzero(valid)
        dt = max(t_s - st.t_s, 1e-3)
        pos, vel, cov = kf.predict(st.pos, st.vel, st.cov, dt, p.acceleration_sd_mm_s2)
        centre = st.centre + st.centre_vel * dt
        sign = self._expected_depth_sign(st.facing)
        out = np.full(_N, -1, np.int64)
        cost_used = np.zeros(_N)
        if cand.size:
            q = adh[cand]  # (K, 3)
            cost, n_terms = self._costs(q, pos, cov, st.age, centre, sign)
            # A label without a prediction is re-acquired only on a close fit to the model.
            gate = np.where(st.age <= p.max_predict_frames, p.gate_sigma, 0.6 * p.gate_sigma)
            miss = gate**2 * n_terms
            big = np.concatenate([cost, np.where(np.eye(_N, dtype=bool), miss[:, None], 1e12)], 1)
            rows, cols = linear_sum_assignment(big)
            for r, c in zip(rows, cols, strict=True):
                if c < cand.size and cost[r, c] < miss[r]:
                    out[r] = cand[c]
            col_of = {int(k): j for j, k in enumerate(cand)}
            self._fix_feet(out, adh, cost, col_of, n_terms, st.facing)
            for r in np.flatnonzero(out >= 0):
                cost_used[r] = cost[r, col_of[int(out[r])]] / n_terms[r]
            self._check_geometry(out, adh, cost_used, st.facing)
        # Kalman update of the labelled markers, restart of re-acquired ones.
        seen = out >= 0
        z = adh[out[seen]] if seen.any() else np.zeros((0, 3))
        fresh = seen & (st.age <= p.max_predict_frames)
        new = seen & ~fresh
        if fresh.any():
            sel = np.flatnonzero(fresh)
            zi = adh[out[sel]]
            pos[sel], vel[sel], cov[sel] = kf.update(
                pos[sel], vel[sel], cov[sel], zi, p.measurement_sd_mm
            )
        if new.any():
            sel = np.flatnonzero(new)
            pos[sel] = adh[out[sel]]
            vel[sel] = 0.0
            vel[sel, 0] = st.centre_vel[0]
            cov[sel] = kf.initial_covariance(sel.size, p.measurement_sd_mm, 600.0)
        del z
        age = np.where(seen, 0, st.age + 1)
        near = near_side(self.ground, st.facing)
        upper = [m for m in range(_N) if seen[m] and _BASE[m] in ("SHO", "HIP")]
        measured = self._centre_from(adh[np.maximum(out, 0)], upper, near)
        if np.all(np.isfinite(measured)):
            new_vel = (measured - st.centre) / dt
            centre_vel = 0.8 * st.centre_vel + 0.2 * new_vel
            centre = 0.5 * centre + 0.5 * measured
        else:
            centre_vel = st.centre_vel
        facing, reverse_s = st.facing, st.reverse_s
        fwd = np.cos(facing)
        if centre_vel[0] * fwd < -_TURN_SPEED_MM_S:
            reverse_s += dt
            if reverse_s >= _TURN_HOLD_S:
                facing, reverse_s = (np.pi if fwd > 0 else 0.0), 0.0
        else:
            reverse_s = 0.0
        self.state = LabelState(
            pos=pos,
            vel=vel,
            cov=cov,
            age=age,
            centre=centre,
            centre_vel=centre_vel,
            facing=facing,
            t_s=t_s,
            reverse_s=reverse_s,
            n_frames=st.n_frames + 1,
        )
        return out

    def _costs(
        self,
        q: NDArray[np.float64],
        pos: NDArray[np.float64],
        cov: NDArray[np.float64],
        age: NDArray[np.int64],
        centre: NDArray[np.float64],
        sign: NDArray[np.float64],
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Cost (12, K) and the number of standardised terms per label."""
        p = self.params
        n_labels = _N
        cost = np.zeros((n_labels, q.shape[0]))
        n_terms = np.zeros(n_labels)
        tracked = age <= p.max_predict_frames
        for m in range(n_labels):
            b = _BASE[m]
            w = _PRIOR_WEIGHT_TRACKED if tracked[m] else 1.0
            if b in _HEIGHT_SD:
                prior = ((q[:, 2] - self._height[m]) / _HEIGHT_SD[b]) ** 2
            else:
                ceiling = self._knee_h - _FOOT_CEILING_BELOW_KNEE_MM
                prior = (np.maximum(q[:, 2] - ceiling, 0.0) / 30.0) ** 2
            exp_d = centre[1] + sign[m] * self._lateral[m]
            prior = prior + ((q[:, 1] - exp_d) / _LATERAL_SD[b]) ** 2
            prior = prior + ((q[:, 0] - centre[0]) / _ALONG_SD[b]) ** 2
            cost[m] = w * prior
            n_terms[m] = 3 * w
            if tracked[m]:
                var = cov[m, 0, 0] + p.measurement_sd_mm**2
                cost[m] += np.sum((q - pos[m]) ** 2, axis=1) / var
                n_terms[m] += 3
        return cost, n_terms

    def _fix_feet(
        self,
        out: NDArray[np.int64],
        adh: NDArray[np.float64],
        cost: NDArray[np.float64],
        col_of: dict[int, int],
        n_terms: NDArray[np.float64],
        facing: float,
    ) -> None:
        """Steps 8-10: re-name each foot's detections by the triangle foot model.

        The detections given to a foot's three labels are re-assigned by trying every
        naming: the cost is the squared segment-length errors (in tolerances), a penalty
        when the rear marker along the facing is not the heel (or, without the heel, the
        ankle), and a small share of the per-label assignment costs.
        """
        fwd = np.cos(facing)
        for side in ("R", "L"):
            idx = [MARKER_NAMES.index(f"{side}_{b}") for b in FOOT]
            dets = [int(out[m]) for m in idx if out[m] >= 0]
            if len(dets) < 2:
                continue
            best, best_cost = None, np.inf
            for perm in permutations([*dets, -1, -1, -1][:3] if len(dets) == 2 else dets, 3):
                names = dict(zip(FOOT, perm, strict=True))
                if sum(v >= 0 for v in names.values()) != len(dets):
                    continue
                c = 0.0
                for a, b in (("ANKLE", "HEEL"), ("ANKLE", "TOE"), ("HEEL", "TOE")):
                    ia, ib = names[a], names[b]
                    if ia < 0 or ib < 0:
                        continue
                    length = self.model.segment(a, b)
                    tol = max(
                        self.params.segment_tolerance_mm,
                        self.params.segment_tolerance_frac * length,
                    )
                    c += ((np.linalg.norm(adh[ia] - adh[ib]) - length) / tol) ** 2
                    if (adh[ib, 0] - adh[ia, 0]) * fwd < 0 and (a, b) != ("ANKLE", "HEEL"):
                        c += 25.0  # ANKLE behind TOE, HEEL behind TOE
                    if (a, b) == ("ANKLE", "HEEL") and (adh[ia, 0] - adh[ib, 0]) * fwd < 0:
                        c += 25.0  # HEEL behind ANKLE
                for m, b in zip(idx, FOOT, strict=True):
                    if names[b] >= 0:
                        c += 0.2 * cost[m, col_of[names[b]]] / n_terms[m]
                if c < best_cost:
                    best, best_cost = names, c
            if best is not None:
                for m, b in zip(idx, FOOT, strict=True):
                    out[m] = best[b]

    def _check_geometry(
        self,
        out: NDArray[np.int64],
        adh: NDArray[np.float64],
        cost: NDArray[np.float64],
        facing: float,
    ) -> None:
        p = self.params
        for side in ("R", "L"):
            idx = {b: MARKER_NAMES.index(f"{side}_{b}") for b in BASES}
            changed = True
            while changed:
                changed = False
                worst = None
                for a, b in SEGMENTS:
                    ia, ib = idx[a], idx[b]
                    if out[ia] < 0 or out[ib] < 0:
                        continue
                    length = self.model.segment(a, b)
                    tol = max(p.segment_tolerance_mm, p.segment_tolerance_frac * length)
                    err = abs(np.linalg.norm(adh[out[ia]] - adh[out[ib]]) - length)
                    if err > tol and (worst is None or err > worst[0]):
                        worst = (err, ia if cost[ia] >= cost[ib] else ib)
                if worst is not None:
                    out[worst[1]] = -1
                    changed = True
            ih, it = idx["HEEL"], idx["TOE"]
            if out[ih] >= 0 and out[it] >= 0:
                ahead = (adh[out[it], 0] - adh[out[ih], 0]) * np.cos(facing)
                if ahead < 0:
                    for b in FOOT:
                        out[idx[b]] = -1


def label_frames(
    frames_xyz_mm: list[NDArray[np.float64]],
    t_s: NDArray[np.float64],
    model: SubjectModel,
    ground: Ground,
    start: StaticLabels,
    params: LabellingParams | None = None,
) -> NDArray[np.float64]:
    """Batch Alg. 5: labelled positions (F, 12, 3) in camera space, NaN = not labelled.

    ``start`` labels ``frames_xyz_mm[0]`` (e.g. from :func:`label_static_frame`); the other
    frames are labelled with :class:`MarkerLabeller`.
    """
    lab = MarkerLabeller(model, ground, params)
    out = np.full((len(frames_xyz_mm), _N, 3), np.nan)
    for f, xyz in enumerate(frames_xyz_mm):
        xyz = np.asarray(xyz, dtype=np.float64).reshape(-1, 3)
        if f == 0:
            lab.start(xyz, start, float(t_s[0]))
            idx = np.array([start.index[n] for n in MARKER_NAMES])
        else:
            idx = lab.push(xyz, float(t_s[f]))
        ok = idx >= 0
        out[f, ok] = xyz[idx[ok]]
    return out
