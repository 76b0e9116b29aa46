"""The paper's comparison method: a static threshold with plain centroids.

Tables II and III compare Algs. 1-2 against the static-threshold detector of the paper's
[25]. Ours thresholds every frame at ``w`` (``ThresholdParams.initial_threshold_ir``),
takes each blob's unweighted pixel centroid and locates it with the same Alg. 3, without
interferer cleaning, so that a benchmark shows what Algs. 1-2 and the cleaning add.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from telegait.mocap.camera import CameraModel
from telegait.mocap.detect import check_frame, detect_blobs, find_candidates
from telegait.mocap.locate import ClusterMode
from telegait.mocap.pipeline import (
    FrameFlag,
    FrameMarkers,
    check_camera,
    empty_markers,
    locate_frame,
)
from telegait.params import PipelineParams


def static_threshold_frame(
    ir: NDArray[np.uint16],
    depth_mm: NDArray[np.uint16],
    camera: CameraModel,
    params: PipelineParams,
    *,
    modes: tuple[ClusterMode, ...] | ClusterMode = "normal",
    index: int = 0,
    timestamp_us: int = 0,
) -> FrameMarkers:
    """Detect and locate one frame's markers with the static-threshold baseline.

    Parameters and errors as :func:`telegait.mocap.pipeline.process_frame`; the baseline
    keeps no state between frames.
    """
    camera = check_camera(camera)
    shape = (camera.height, camera.width)
    ir = check_frame("ir", ir, shape)
    depth_mm = check_frame("depth_mm", depth_mm, shape)
    w = params.threshold.initial_threshold_ir
    candidates = find_candidates(ir, w)
    if candidates.n_regions > params.threshold.max_blobs:
        return empty_markers(index, timestamp_us, w, 0, FrameFlag.TOO_MANY_BLOBS)
    blobs = detect_blobs(candidates, w, plain_centroids=True)
    return locate_frame(
        blobs,
        depth_mm,
        camera,
        params,
        modes,
        FrameFlag(0),
        index=index,
        timestamp_us=timestamp_us,
        threshold_ir=w,
        n_iterations=0,
    )
