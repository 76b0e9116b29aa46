"""Synthetic Kinect v2 sessions and calibrations with exact ground truth.

See ``docs/simulator.md``. Entry points: :func:`simulate_session`,
:func:`simulate_calibration`, :func:`preview`.
"""

from telegait.simulate.calibration import SimulatedCalibration, simulate_calibration
from telegait.simulate.config import (
    CalibrationConfig,
    GaitConfig,
    MarkerConfig,
    RealismConfig,
    SceneConfig,
    SessionConfig,
    SubjectConfig,
)
from telegait.simulate.preview import preview
from telegait.simulate.session import SimulatedSession, simulate_session
from telegait.simulate.truth import CalibrationTruth, SessionTruth

__all__ = [
    "CalibrationConfig",
    "CalibrationTruth",
    "GaitConfig",
    "MarkerConfig",
    "RealismConfig",
    "SceneConfig",
    "SessionConfig",
    "SessionTruth",
    "SimulatedCalibration",
    "SimulatedSession",
    "SubjectConfig",
    "preview",
    "simulate_calibration",
    "simulate_session",
]
