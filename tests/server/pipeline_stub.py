"""A fast stand-in for the server's pipeline (telegait.server.analyses.gait_pipeline): the
recording is really read, the trajectories come from the kinematic walker of tests/gait (its
stride time set by the recording's frame count) and ``analyse_trajectories`` is the real gait
analysis. ``calibrate_recording`` counts the frames (a header ``patient={"fail": ...}`` makes
it refuse with that reason).

Test hooks through the environment: ``TELEGAIT_TEST_GATE_DIR`` makes the call write
``started-<pid>`` there and wait for a ``release`` file (for the kill -9 tests);
a recording whose header has ``patient={"fail": "reason"}`` raises ``ValueError(reason)``.
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

import numpy as np

from telegait.gait.analyse import analyse_trajectories
from telegait.gait.report import PIPELINE_VERSION
from telegait.recording import open_recording

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "gait"))
from walker import synthetic_walk

__all__ = ["PIPELINE_VERSION", "analyse_recording", "calibrate_recording", "stride_time_s_for"]


def stride_time_s_for(n_frames: int) -> float:
    """The stride time the stub walker uses for a recording of ``n_frames`` frames."""
    return 0.9 + 0.01 * (n_frames % 30)


def _gate() -> None:
    gate = os.environ.get("TELEGAIT_TEST_GATE_DIR")
    if not gate:
        return
    gate_dir = Path(gate)
    (gate_dir / f"started-{os.getpid()}").write_text(str(time.time()))
    while not (gate_dir / "release").exists():
        time.sleep(0.05)


def calibrate_recording(calibration_path):
    with open_recording(calibration_path) as rec:
        fail = rec.header.patient.get("fail")
        n_frames = rec.n_frames
    if fail:
        raise ValueError(fail)
    return {"stub_scene": True, "n_frames": n_frames}


def analyse_recording(recording_path, scene, model):
    with open_recording(recording_path) as rec:
        n_frames = rec.n_frames
        fail = rec.header.patient.get("fail")
    if fail:
        raise ValueError(fail)
    _gate()
    tr, _ = synthetic_walk(np.random.default_rng(n_frames), duration_s=8.0, noise_mm=1.0,
                           stride_time_s=stride_time_s_for(n_frames))  # fmt: skip
    report = analyse_trajectories(tr, subject="stub")
    version = (model or {}).get("version", 0)
    new_model = {"version": version + 1, "calibrated": scene is not None}
    return report, new_model, tr
