"""Sagittal joint angles from marker positions (the definitions shared with the gait
pipeline; see ``docs/simulator.md``).

With ``e_fwd`` the horizontal direction of progression and ``e_up`` the floor normal,
and ``a_f = a . e_fwd``, ``a_u = a . e_up`` for a vector ``a``, per side:

* trunk lean ``phi = atan2((SHO-HIP)_f, (SHO-HIP)_u)``
* thigh ``th_thigh = atan2((KNEE-HIP)_f, -(KNEE-HIP)_u)``
* shank ``th_shank = atan2((ANKLE-KNEE)_f, -(ANKLE-KNEE)_u)``
* foot ``b_foot = atan2((TOE-HEEL)_u, (TOE-HEEL)_f)``
* hip flexion ``th_thigh + phi``, knee flexion ``th_thigh - th_shank``,
  ankle dorsiflexion ``b_foot - th_shank`` (all in degrees).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

ANGLE_NAMES = ("hip_flexion", "knee_flexion", "ankle_dorsiflexion")


def sagittal_angles(
    marker_xyz_mm: NDArray[np.float64],
    marker_names: tuple[str, ...],
    e_fwd: NDArray[np.float64],
    e_up: NDArray[np.float64],
) -> dict[str, NDArray[np.float64]]:
    """Hip, knee and ankle angles of both sides.

    Parameters
    ----------
    marker_xyz_mm : ndarray of shape (T, M, 3)
        Marker centres (any right-handed frame in which ``e_fwd``/``e_up`` are given).
    marker_names : tuple of str, length M
        Must contain ``{R,L}_{SHO,HIP,KNEE,ANKLE,HEEL,TOE}``.
    e_fwd : ndarray of shape (T, 3) or (3,)
        Unit direction of progression, perpendicular to ``e_up``.
    e_up : ndarray of shape (3,)
        Unit floor normal, up.

    Returns
    -------
    dict
        ``"R_hip_flexion"`` ... ``"L_ankle_dorsiflexion"`` -> ndarray of shape (T,), deg.
    """
    xyz = np.asarray(marker_xyz_mm, dtype=np.float64)
    if xyz.ndim != 3 or xyz.shape[1:] != (len(marker_names), 3):
        raise ValueError(
            f"marker_xyz_mm must have shape (T, {len(marker_names)}, 3), got {xyz.shape}"
        )
    fwd = np.broadcast_to(np.asarray(e_fwd, dtype=np.float64), (xyz.shape[0], 3))
    up = np.asarray(e_up, dtype=np.float64)

    def parts(a: str, b: str, side: str) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        v = xyz[:, marker_names.index(f"{side}_{a}")] - xyz[:, marker_names.index(f"{side}_{b}")]
        return np.einsum("tk,tk->t", v, fwd), v @ up

    out: dict[str, NDArray[np.float64]] = {}
    for side in ("R", "L"):
        f, u = parts("SHO", "HIP", side)
        trunk = np.arctan2(f, u)
        f, u = parts("KNEE", "HIP", side)
        thigh = np.arctan2(f, -u)
        f, u = parts("ANKLE", "KNEE", side)
        shank = np.arctan2(f, -u)
        f, u = parts("TOE", "HEEL", side)
        foot = np.arctan2(u, f)
        out[f"{side}_hip_flexion"] = np.degrees(thigh + trunk)
        out[f"{side}_knee_flexion"] = np.degrees(thigh - shank)
        out[f"{side}_ankle_dorsiflexion"] = np.degrees(foot - shank)
    return out
