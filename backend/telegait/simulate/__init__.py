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

# What the same configuration renders: raised by any change to the frames or the truth a
# configuration gives (caches of rendered sessions key on it). 2: markers hide each other.
RENDER_VERSION = 2

__all__ = [
    "RENDER_VERSION",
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
