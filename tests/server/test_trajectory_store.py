"""Stored trajectories keep whether their lateral coordinate came from the sagittal planes
(the events are timed in the sagittal plane then: telegait.gait.analyse.sagittal_mm) and which
feet circumducted."""

import io

import numpy as np
import pytest

from telegait.gait.trajectories import MarkerTrajectories
from telegait.server.analyses.pipeline import trajectories_from_npz, trajectories_to_npz


def _tr(from_planes, circumducting=()):
    rng = np.random.default_rng(0)
    return MarkerTrajectories(
        np.arange(5) / 30.0, ("R_HEEL", "R_TOE"), rng.normal(0, 100, (5, 2, 3)),
        np.array([0, -1.0, 0]), 800.0, lateral_from_planes=from_planes,
        circumducting_sides=circumducting,
    )  # fmt: skip


@pytest.mark.parametrize("from_planes", [True, False])
def test_round_trip_keeps_the_lateral_source(from_planes):
    back = trajectories_from_npz(trajectories_to_npz(_tr(from_planes)))
    assert back.lateral_from_planes is from_planes
    np.testing.assert_array_equal(back.xyz_mm, _tr(from_planes).xyz_mm)


def test_trajectories_stored_before_the_flag_are_the_pipeline_s_on_their_planes():
    tr = _tr(False)
    buf = io.BytesIO()
    np.savez_compressed(
        buf, t_s=tr.t_s, marker_names=np.array(tr.marker_names), xyz_mm=tr.xyz_mm,
        floor_normal=tr.floor_normal, floor_offset_mm=np.array(tr.floor_offset_mm),
        filled=tr.filled,
    )  # fmt: skip
    back = trajectories_from_npz(buf.getvalue())
    assert back.lateral_from_planes is True
    assert back.circumducting_sides == ()


@pytest.mark.parametrize("sides", [(), ("L",), ("R", "L")])
def test_round_trip_keeps_the_circumducting_feet(sides):
    # The paretic foot's marker strikes do not give the marker-to-rocker offset
    # (telegait.gait.events.marker_strike_offset_s): a re-analysis must know which it was.
    assert trajectories_from_npz(trajectories_to_npz(_tr(True, sides))).circumducting_sides == sides


def test_circumducting_sides_are_feet():
    with pytest.raises(ValueError, match="circumducting_sides"):
        _tr(True, ("X",))
