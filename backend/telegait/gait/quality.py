"""Stride quality score and rejection reasons.

Three components, each in [0, 1] (1 = perfect), over the stride's samples (HS to next HS):

* ``occlusion``: 1 - f / ``quality_filled_zero`` (0.5) with f the fraction of the side's marker
  samples that were gap-filled rather than measured (0 at half filled);
* ``marker_fit``: 1 - cv / ``quality_cv_zero`` (0.10) with cv the largest coefficient of
  variation of the thigh (HIP-KNEE), shank (KNEE-ANKLE) and foot (HEEL-TOE) lengths; markers on
  a rigid segment keep their distance, so a varying length means a mislabelled or badly located
  marker;
* ``straightness``: 1 - a / ``quality_angle_zero_deg`` (20 deg) with a the angle between the
  stride's horizontal heel displacement and the pass's direction of progression.

(The scales are :class:`telegait.params.GaitParams` fields.)

The stride's score is the smallest component; the component(s) below the threshold are named in
the rejection reason.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from telegait.gait.trajectories import MarkerTrajectories, horizontal
from telegait.params import GaitParams

_SEGMENTS = (("HIP", "KNEE"), ("KNEE", "ANKLE"), ("HEEL", "TOE"))


def stride_quality(
    trajectories: MarkerTrajectories,
    side: str,
    hs_s: float,
    next_hs_s: float,
    e_fwd: NDArray[np.float64],
    params: GaitParams | None = None,
) -> tuple[dict[str, float], list[str]]:
    """Quality components of one stride and the problems found.

    Parameters
    ----------
    trajectories : MarkerTrajectories
        Gap-filled, resampled trajectories (``filled`` marks interpolated samples).
    side : {"R", "L"}
    hs_s, next_hs_s : float
        The stride's heel strikes, s.
    e_fwd : ndarray of shape (3,)
    params : GaitParams, optional
        The scales ``quality_*`` (defaults if None).

    Returns
    -------
    components : dict
        ``occlusion``, ``marker_fit``, ``straightness`` scores in [0, 1]; a component that
        cannot be measured in the stride is left out.
    problems : dict
        One phrase per component (with its measured value), same keys.
    """
    params = params or GaitParams()
    sel = (trajectories.t_s >= hs_s) & (trajectories.t_s <= next_hs_s)
    names = [f"{side}_{m}" for m in ("HIP", "KNEE", "ANKLE", "HEEL", "TOE")]
    cols = [trajectories.index(n) for n in names if trajectories.has(n)]
    filled = float(np.mean(trajectories.filled[np.ix_(sel, cols)])) if cols and sel.any() else 1.0
    components = {"occlusion": float(np.clip(1.0 - filled / params.quality_filled_zero, 0.0, 1.0))}
    problems = {"occlusion": f"occlusion: {100 * filled:.0f}% of marker samples gap-filled"}
    # A component that cannot be measured in this stride (a segment or the heel unseen: the
    # far leg of a side view) is left out rather than NaN, which would reach the report as JSON
    # null and not be read back; markers missing from the set altogether score 0.
    cvs, has_segment = {}, False
    for a, b in _SEGMENTS:
        na, nb = f"{side}_{a}", f"{side}_{b}"
        if trajectories.has(na) and trajectories.has(nb):
            has_segment = True
            d = np.linalg.norm(trajectories.marker(nb)[sel] - trajectories.marker(na)[sel], axis=1)
            d = d[np.isfinite(d)]
            if d.size >= 2 and np.mean(d) > 0:
                cvs[f"{a}-{b}"] = float(np.std(d) / np.mean(d))
    if cvs:
        worst = max(cvs, key=cvs.__getitem__)
        components["marker_fit"] = float(
            np.clip(1.0 - cvs[worst] / params.quality_cv_zero, 0.0, 1.0)
        )
        problems["marker_fit"] = f"marker fit: {worst} length varies by {100 * cvs[worst]:.1f}%"
    elif not has_segment:
        components["marker_fit"] = 0.0
        problems["marker_fit"] = "marker fit: no segment markers"
    heel = trajectories.marker(f"{side}_HEEL")
    h0 = np.array([np.interp(hs_s, trajectories.t_s, heel[:, k]) for k in range(3)])
    h1 = np.array([np.interp(next_hs_s, trajectories.t_s, heel[:, k]) for k in range(3)])
    d = horizontal(h1 - h0, trajectories.floor_normal)
    cos = float(d @ e_fwd / max(np.linalg.norm(d), 1e-9))
    angle_deg = float(np.rad2deg(np.arccos(np.clip(cos, -1.0, 1.0))))
    if np.isfinite(angle_deg):
        components["straightness"] = float(
            np.clip(1.0 - angle_deg / params.quality_angle_zero_deg, 0.0, 1.0)
        )
        problems["straightness"] = (
            f"straightness: stride {angle_deg:.0f} deg off the direction of progression"
        )
    return components, problems
