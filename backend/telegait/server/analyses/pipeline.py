"""The calls into the core's analysis, resolved from ``TELEGAIT_SERVER__PIPELINE``.

Contract (docs/service.md): the module named by ``module:function`` has

- ``function(recording_path, scene, model)`` -> ``(report, model, trajectories)``: a
  :class:`telegait.gait.report.GaitReport`, the updated subject model as a JSON-able dict (or
  None) and the labelled :class:`telegait.gait.trajectories.MarkerTrajectories` (or None);
  ``scene`` is the stored result of ``calibrate_recording`` (or None: no calibration yet);
- ``calibrate_recording(calibration_path)`` -> the scene as a JSON-able dict, raising
  ``ValueError`` with a readable reason when the recording gives no calibration;
- optionally ``PIPELINE_VERSION`` (else ``telegait.gait.report.PIPELINE_VERSION``).
"""

from __future__ import annotations

import importlib
import io
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from telegait.gait.trajectories import MarkerTrajectories


class PipelineUnavailable(RuntimeError):
    """The configured analysis function cannot be imported."""


@dataclass(frozen=True)
class Pipeline:
    analyse: Callable[..., Any]
    calibrate: Callable[..., Any]
    version: str


def load_pipeline(spec: str) -> Pipeline:
    """The functions of the pipeline named ``module:function`` and the version it reports."""
    module_name, _, func_name = spec.partition(":")
    try:
        module = importlib.import_module(module_name)
        func = getattr(module, func_name)
        calibrate = module.calibrate_recording
    except (ImportError, AttributeError) as exc:
        raise PipelineUnavailable(
            f"the analysis pipeline {spec!r} is not available in this installation ({exc})"
        ) from None
    version = getattr(module, "PIPELINE_VERSION", None)
    if version is None:
        from telegait.gait.report import PIPELINE_VERSION as version
    return Pipeline(func, calibrate, str(version))


def trajectories_to_npz(tr: MarkerTrajectories) -> bytes:
    buf = io.BytesIO()
    np.savez_compressed(
        buf, t_s=tr.t_s, marker_names=np.array(tr.marker_names), xyz_mm=tr.xyz_mm,
        floor_normal=tr.floor_normal, floor_offset_mm=np.array(tr.floor_offset_mm),
        filled=tr.filled,
    )  # fmt: skip
    return buf.getvalue()


def trajectories_from_npz(data: bytes) -> MarkerTrajectories:
    with np.load(io.BytesIO(data), allow_pickle=False) as z:
        return MarkerTrajectories(
            z["t_s"], tuple(str(n) for n in z["marker_names"]), z["xyz_mm"], z["floor_normal"],
            float(z["floor_offset_mm"]), z["filled"],
        )  # fmt: skip
