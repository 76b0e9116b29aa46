"""The pelvis point stays between the hips when the far hip is hidden, in both directions."""

from __future__ import annotations

import numpy as np

from telegait.gait.passes import pelvis_mm
from telegait.gait.trajectories import MarkerTrajectories

HALF_WIDTH_MM = 80.0


def out_and_back(n: int = 120, fps: float = 30.0) -> tuple[MarkerTrajectories, np.ndarray]:
    """Camera-like frame (y down, floor normal -y): 2 m along +x, then back along -x.

    Walking toward +x the right hip is nearer the camera (smaller z); walking back the left one
    is. Both hips are seen only at the start; afterwards only the near hip is.
    """
    t = np.arange(2 * n) / fps
    x = np.r_[np.linspace(-1000, 1000, n), np.linspace(1000, -1000, n)]
    facing = np.r_[np.ones(n), -np.ones(n)]
    pelvis = np.stack([x, np.full(2 * n, -100.0), np.full(2 * n, 3000.0)], axis=1)
    right = pelvis + facing[:, None] * [0.0, 0.0, -HALF_WIDTH_MM]
    left = pelvis - facing[:, None] * [0.0, 0.0, -HALF_WIDTH_MM]
    left[10:n] = np.nan  # the far hip on the way out
    right[n:] = np.nan  # the far hip on the way back
    xyz = np.stack([right, left], axis=1)
    traj = MarkerTrajectories(
        t_s=t,
        marker_names=("R_HIP", "L_HIP"),
        xyz_mm=xyz,
        floor_normal=np.array([0.0, -1.0, 0.0]),
        floor_offset_mm=800.0,
    )
    return traj, pelvis


def test_a_hidden_far_hip_is_filled_with_the_offset_turned_round_with_the_subject() -> None:
    traj, pelvis = out_and_back()
    error_mm = np.linalg.norm(pelvis_mm(traj) - pelvis, axis=1)
    # Without turning the hip-to-hip offset round, the way back would be 2 x 80 mm off.
    assert np.nanmax(error_mm) < 1.0
