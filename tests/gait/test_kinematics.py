import numpy as np
import pytest

from telegait.gait.kinematics import sagittal_angles_deg
from telegait.gait.trajectories import MarkerTrajectories, TrajectoryError


def _leg(thigh, shank, foot, trunk, up, fwd):
    """Sagittal-12 markers of one side from segment angles (rad), embedded with up/fwd."""
    hip = np.zeros((thigh.size, 2))
    sho = hip + 500 * np.stack([np.sin(trunk), np.cos(trunk)], -1)
    knee = hip + 430 * np.stack([np.sin(thigh), -np.cos(thigh)], -1)
    ankle = knee + 410 * np.stack([np.sin(shank), -np.cos(shank)], -1)
    heel = ankle + np.array([-50.0, -60.0])
    toe = heel + 190 * np.stack([np.cos(foot), np.sin(foot)], -1)
    pts = [sho, hip, knee, ankle, heel, toe]
    return np.stack([p[:, :1] * fwd + p[:, 1:] * up + 900 * up for p in pts], axis=1)


def test_two_link_leg_angles_are_recovered_exactly_in_a_tilted_frame():
    up = np.array([0.1, -0.9, 0.3])
    up /= np.linalg.norm(up)
    fwd = np.cross(up, [1.0, 0, 0])
    fwd /= np.linalg.norm(fwd)
    s = np.linspace(0, 2 * np.pi, 50)
    thigh, shank = 0.4 * np.sin(s), 0.4 * np.sin(s) - 0.6 * (1 + np.sin(2 * s)) / 2
    foot, trunk = 0.2 * np.cos(s), 0.05 + 0.02 * s
    xyz = _leg(thigh, shank, foot, trunk, up, fwd)
    names = tuple(f"R_{m}" for m in ("SHO", "HIP", "KNEE", "ANKLE", "HEEL", "TOE"))
    tr = MarkerTrajectories(s, names, xyz, up, 17.0)
    a = sagittal_angles_deg(tr, "R", fwd)
    assert np.allclose(a["hip_flexion"], np.rad2deg(thigh + trunk))
    assert np.allclose(a["knee_flexion"], np.rad2deg(thigh - shank))
    assert np.allclose(a["ankle_dorsiflexion"], np.rad2deg(foot - shank))


def test_bad_direction_and_missing_marker_are_named():
    names = ("R_HEEL",)
    tr = MarkerTrajectories(np.arange(2.0), names, np.zeros((2, 1, 3)), np.array([0, 0, 1.0]), 0)
    with pytest.raises(ValueError, match="e_fwd"):
        sagittal_angles_deg(tr, "R", np.array([0, 0, 1.0]))
    with pytest.raises(TrajectoryError, match="R_SHO"):
        sagittal_angles_deg(tr, "R", np.array([1.0, 0, 0]))


def test_trajectories_validate_their_shapes():
    with pytest.raises(TrajectoryError, match="xyz_mm"):
        MarkerTrajectories(np.arange(3.0), ("A",), np.zeros((2, 1, 3)), np.array([0, 0, 1.0]), 0)
    with pytest.raises(TrajectoryError, match="increasing"):
        MarkerTrajectories(np.zeros(3), ("A",), np.zeros((3, 1, 3)), np.array([0, 0, 1.0]), 0)
