"""Sagittal joint angles (the definitions shared with the simulator's ground truth).

In the sagittal plane spanned by ``e_fwd`` (the pass's direction of progression, horizontal) and
``e_up`` (the floor normal), with ``a_f = a . e_fwd`` and ``a_u = a . e_up``:

* trunk lean  ``phi_trunk = atan2((SHO-HIP)_f, (SHO-HIP)_u)``      (+ = shoulder ahead of hip)
* thigh       ``th_thigh  = atan2((KNEE-HIP)_f, -(KNEE-HIP)_u)``   (+ = knee ahead of hip)
* shank       ``th_shank  = atan2((ANKLE-KNEE)_f, -(ANKLE-KNEE)_u)`` (+ = ankle ahead of knee)
* foot pitch  ``b_foot    = atan2((TOE-HEEL)_u, (TOE-HEEL)_f)``    (+ = toe above heel)
* ``hip_flexion = th_thigh + phi_trunk``, ``knee_flexion = th_thigh - th_shank``,
  ``ankle_dorsiflexion = b_foot - th_shank``, all in degrees.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from telegait.gait.trajectories import MarkerTrajectories

ANGLES = ("hip_flexion", "knee_flexion", "ankle_dorsiflexion")


def _angle(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.arctan2(a, b)


def segment_angles_rad(
    trajectories: MarkerTrajectories, side: str, e_fwd: NDArray[np.float64]
) -> dict[str, NDArray[np.float64]]:
    """Trunk, thigh, shank and foot angles of one side, each (F,) radians (NaN if missing)."""
    up = trajectories.floor_normal

    def vec(a: str, b: str) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        d = trajectories.marker(f"{side}_{b}") - trajectories.marker(f"{side}_{a}")
        return d @ e_fwd, d @ up

    sf, su = vec("HIP", "SHO")
    tf, tu = vec("HIP", "KNEE")
    kf, ku = vec("KNEE", "ANKLE")
    ff, fu = vec("HEEL", "TOE")
    return {
        "trunk": _angle(sf, su),
        "thigh": _angle(tf, -tu),
        "shank": _angle(kf, -ku),
        "foot": _angle(fu, ff),
    }


def sagittal_angles_deg(
    trajectories: MarkerTrajectories, side: str, e_fwd: NDArray[np.float64]
) -> dict[str, NDArray[np.float64]]:
    """Hip flexion, knee flexion and ankle dorsiflexion of one side, each (F,) degrees.

    Parameters
    ----------
    trajectories : MarkerTrajectories
        Must hold ``{side}_SHO, _HIP, _KNEE, _ANKLE, _HEEL, _TOE``.
    side : {"R", "L"}
    e_fwd : ndarray of shape (3,)
        Unit direction of progression in the floor plane.

    Returns
    -------
    dict
        ``"hip_flexion"``, ``"knee_flexion"``, ``"ankle_dorsiflexion"`` -> (F,) degrees.

    Examples
    --------
    >>> names = tuple(f"R_{m}" for m in ("SHO", "HIP", "KNEE", "ANKLE", "HEEL", "TOE"))
    >>> xyz = np.array([[[0, 0, 1500], [0, 0, 900], [0, 0, 500], [0, 0, 100], [0, 0, 50],
    ...                  [200, 0, 50]]], dtype=float)
    >>> tr = MarkerTrajectories(np.array([0.0, 0.1]), names, np.repeat(xyz, 2, 0),
    ...                         np.array([0, 0, 1.0]), 0.0)
    >>> a = sagittal_angles_deg(tr, "R", np.array([1.0, 0, 0]))
    >>> [round(float(a[k][0]), 6) for k in ANGLES]
    [0.0, 0.0, 0.0]
    """
    if side not in ("R", "L"):
        raise ValueError(f"side must be 'R' or 'L', got {side!r}")
    e = np.asarray(e_fwd, dtype=np.float64)
    if e.shape != (3,) or abs(float(e @ trajectories.floor_normal)) > 1e-6:
        raise ValueError("e_fwd must be a (3,) vector in the floor plane")
    s = segment_angles_rad(trajectories, side, e / np.linalg.norm(e))
    return {
        "hip_flexion": np.rad2deg(s["thigh"] + s["trunk"]),
        "knee_flexion": np.rad2deg(s["thigh"] - s["shank"]),
        "ankle_dorsiflexion": np.rad2deg(s["foot"] - s["shank"]),
    }
