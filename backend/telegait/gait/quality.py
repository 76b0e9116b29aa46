"""Stride quality score and rejection reasons.

Three components, each in [0, 1] (1 = perfect), over the stride's samples (HS to next HS):

* ``occlusion``: 1 - f / 0.5 with f the fraction of the side's marker samples that were
  gap-filled rather than measured (0 at half filled);
* ``marker_fit``: 1 - cv / 0.10 with cv the largest coefficient of variation of the thigh
  (HIP-KNEE), shank (KNEE-ANKLE) and foot (HEEL-TOE) lengths; markers on a rigid segment keep
  their distance, so a varying length means a mislabelled or badly located marker;
* ``straightness``: 1 - a / 20 deg with a the angle between the stride's horizontal heel
  displacement and the pass's direction of progression.

The stride's score is the smallest component; the component(s) below the threshold are named in
the rejection reason.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from telegait.gait.trajectories import MarkerTrajectories, horizontal

_FILLED_ZERO = 0.5
_CV_ZERO = 0.10
_ANGLE_ZERO_DEG = 20.0
_SEGMENTS = (("HIP", "KNEE"), ("KNEE", "ANKLE"), ("HEEL", "TOE"))


def stride_quality(
    trajectories: MarkerTrajectories,
    side: str,
    hs_s: float,
    next_hs_s: float,
    e_fwd: NDArray[np.float64],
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

    Returns
    -------
    components : dict
        ``occlusion``, ``marker_fit``, ``straightness`` scores in [0, 1].
    problems : list of str
        One phrase per component (with its measured value), in the order above.
    """
    sel = (trajectories.t_s >= hs_s) & (trajectories.t_s <= next_hs_s)
    names = [f"{side}_{m}" for m in ("HIP", "KNEE", "ANKLE", "HEEL", "TOE")]
    cols = [trajectories.index(n) for n in names if trajectories.has(n)]
    filled = float(np.mean(trajectories.filled[np.ix_(sel, cols)])) if cols else 1.0
    cvs = {}
    for a, b in _SEGMENTS:
        na, nb = f"{side}_{a}", f"{side}_{b}"
        if trajectories.has(na) and trajectories.has(nb):
            d = np.linalg.norm(trajectories.marker(nb)[sel] - trajectories.marker(na)[sel], axis=1)
            cvs[f"{a}-{b}"] = float(np.nanstd(d) / np.nanmean(d))
    worst = max(cvs, key=cvs.__getitem__) if cvs else None
    heel = trajectories.marker(f"{side}_HEEL")
    h0 = np.array([np.interp(hs_s, trajectories.t_s, heel[:, k]) for k in range(3)])
    h1 = np.array([np.interp(next_hs_s, trajectories.t_s, heel[:, k]) for k in range(3)])
    d = horizontal(h1 - h0, trajectories.floor_normal)
    cos = float(d @ e_fwd / max(np.linalg.norm(d), 1e-9))
    angle_deg = float(np.rad2deg(np.arccos(np.clip(cos, -1.0, 1.0))))
    components = {
        "occlusion": float(np.clip(1.0 - filled / _FILLED_ZERO, 0.0, 1.0)),
        "marker_fit": float(np.clip(1.0 - cvs[worst] / _CV_ZERO, 0.0, 1.0)) if worst else 0.0,
        "straightness": float(np.clip(1.0 - angle_deg / _ANGLE_ZERO_DEG, 0.0, 1.0)),
    }
    problems = [
        f"occlusion: {100 * filled:.0f}% of marker samples gap-filled",
        f"marker fit: {worst} length varies by {100 * cvs[worst]:.1f}%"
        if worst
        else "marker fit: no segment markers",
        f"straightness: stride {angle_deg:.0f} deg off the direction of progression",
    ]
    return components, problems
