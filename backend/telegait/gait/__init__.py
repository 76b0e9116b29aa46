"""Paper Sec. IV-C: gait analysis of labelled marker trajectories (docs/gait.md)."""

from telegait.gait.analyse import analyse_trajectories, prepare_trajectories
from telegait.gait.passes import Walkway
from telegait.gait.report import PIPELINE_VERSION, GaitReport
from telegait.gait.trajectories import MarkerTrajectories

__all__ = [
    "PIPELINE_VERSION",
    "GaitReport",
    "MarkerTrajectories",
    "Walkway",
    "analyse_trajectories",
    "prepare_trajectories",
]
