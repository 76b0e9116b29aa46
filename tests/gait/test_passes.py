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


def test_shoulders_stand_in_when_the_near_hip_hides_and_the_far_hip_is_never_seen() -> None:
    # The rendered side view: the far hip is never seen, the near hip is hidden for 0.3 s by the
    # swinging arm, the shoulders stay seen. The pelvis must stay continuous through the gap
    # (a NaN pelvis cut the rendered passes ~1 s short); the one seen hip stands in for the
    # pelvis, so it is off by the half pelvis width at most.
    n, fps = 120, 30.0
    t = np.arange(n) / fps
    pelvis = np.stack([np.linspace(-1000, 1000, n), np.full(n, -100.0), np.full(n, 3000.0)], 1)
    to_near = np.array([0.0, 0.0, -HALF_WIDTH_MM])
    near = pelvis + to_near
    near[50:59] = np.nan
    far = np.full((n, 3), np.nan)
    sho = pelvis + np.array([0.0, -450.0, 0.0])
    half_sho = np.array([0.0, 0.0, 150.0])
    xyz = np.stack([near, far, sho - half_sho, sho + half_sho], axis=1)
    traj = MarkerTrajectories(
        t_s=t,
        marker_names=("R_HIP", "L_HIP", "R_SHO", "L_SHO"),
        xyz_mm=xyz,
        floor_normal=np.array([0.0, -1.0, 0.0]),
        floor_offset_mm=800.0,
    )
    got = pelvis_mm(traj)
    assert np.all(np.isfinite(got))
    assert np.max(np.linalg.norm(got - pelvis, axis=1)) <= HALF_WIDTH_MM + 1.0
    # through the gap the shoulders carry the seen hip's offset: where the near hip would be
    assert np.max(np.linalg.norm(got[50:59] - (pelvis[50:59] + to_near), axis=1)) < 1.0


def test_the_lateral_axis_inside_a_pass_is_across_its_direction_not_the_pelvis_sway() -> None:
    # A hemiparetic-like pelvis: 1 m/s along +x swaying +-40 mm sideways once a stride (1.1 s),
    # the far hip (filled in from the near one) 15 mm off for a few frames now and then. The
    # pelvis velocity swings by ~15 deg with the sway; across the pass it must not.
    from telegait.gait.passes import WalkingPass, lateral_axis

    traj, _ = out_and_back()
    t = traj.t_s
    sway_mm = 40.0 * np.sin(2 * np.pi * t / 1.1)
    xyz = traj.xyz_mm.copy()
    xyz[:, :, 2] += sway_mm[:, None]
    xyz[::17, 1, 2] += 15.0
    traj = MarkerTrajectories(t, traj.marker_names, xyz, traj.floor_normal, traj.floor_offset_mm)
    out = WalkingPass(0.3, 3.7, np.array([1.0, 0.0, 0.0]), 1.0, 40.0)
    back = WalkingPass(4.3, 7.7, np.array([-1.0, 0.0, 0.0]), 1.0, 40.0)

    def off_deg(lat: np.ndarray, sel: np.ndarray) -> np.ndarray:
        return np.degrees(np.arccos(np.clip(np.abs(lat[sel, 2]), 0.0, 1.0)))

    inside = ((t >= 0.3) & (t <= 3.7)) | ((t >= 4.3) & (t <= 7.7))
    assert off_deg(lateral_axis(traj), inside).max() > 5.0  # the velocity's axis sways
    across = lateral_axis(traj, [out, back])
    assert off_deg(across, inside).max() < 1e-6
    np.testing.assert_allclose(np.linalg.norm(across, axis=1), 1.0)
    np.testing.assert_array_equal(across[~inside], lateral_axis(traj)[~inside])  # the turns
