"""The ``telegait markers`` output: one JSON object per frame (JSON lines).

Layout (``telegait-markers/1``; documented in docs/mocap.md)::

    {"format": "telegait-markers/1", "camera": {...}, "params": {...}}        first line
    {"index": 0, "timestamp_us": 0, "threshold_ir": 41210.5, "n_iterations": 2,
     "flags": 0, "interferers_uv_px": [[u, v], ...],
     "markers": [{"uv_px": [p, q], "radius_px": r_m, "region_radius_px": r_r,
                  "n_pixels": rho, "centre_xyz_mm": [x, y, z],
                  "surface_xyz_mm": [x, y, z], "flags": 0}, ...]}           one per frame

``centre_xyz_mm`` is the marker sphere's centre (radius corrected), ``surface_xyz_mm``
the raw skin estimate of Alg. 3; both ``null`` when the depth is unknown. Frame and
marker ``flags`` are the bits of :class:`telegait.mocap.pipeline.FrameFlag` and
:class:`telegait.mocap.locate.MarkerFlag`.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Iterator
from typing import IO, Any

import numpy as np

from telegait.mocap.camera import CameraModel
from telegait.mocap.pipeline import FrameFlag, FrameMarkers
from telegait.params import PipelineParams

FORMAT = "telegait-markers/1"


class MarkersFormatError(ValueError):
    """Raised when a markers file does not follow ``telegait-markers/1``."""


def _point(values: np.ndarray) -> list[float] | None:
    if not np.all(np.isfinite(values)):
        return None
    return [round(float(x), 4) for x in values]


def frame_to_json(markers: FrameMarkers) -> dict[str, Any]:
    """One frame as the JSON object of the layout above."""
    threshold = markers.threshold_ir
    return {
        "index": markers.index,
        "timestamp_us": markers.timestamp_us,
        "threshold_ir": None if math.isnan(threshold) else round(float(threshold), 3),
        "n_iterations": markers.n_iterations,
        "flags": int(markers.flags),
        "interferers_uv_px": [_point(uv) for uv in markers.interferer_uv_px],
        "markers": [
            {
                "uv_px": _point(markers.uv_px[k]),
                "radius_px": round(float(markers.radius_px[k]), 4),
                "region_radius_px": round(float(markers.region_radius_px[k]), 4),
                "n_pixels": int(markers.n_pixels[k]),
                "centre_xyz_mm": _point(markers.centre_xyz_mm[k]),
                "surface_xyz_mm": _point(markers.surface_xyz_mm[k]),
                "flags": int(markers.marker_flags[k]),
            }
            for k in range(len(markers))
        ],
    }


def write_markers(
    out: IO[str],
    frames: Iterable[FrameMarkers],
    camera: CameraModel,
    params: PipelineParams,
) -> int:
    """Write the header line and one line per frame; returns the number of frames."""
    header = {"format": FORMAT, "camera": camera.to_dict(), "params": params.model_dump()}
    out.write(json.dumps(header) + "\n")
    n = 0
    for markers in frames:
        out.write(json.dumps(frame_to_json(markers), separators=(",", ":")) + "\n")
        n += 1
    return n


def _array(rows: list[Any], width: int) -> np.ndarray:
    return np.array([[np.nan] * width if r is None else r for r in rows], dtype=np.float64).reshape(
        len(rows), width
    )


def read_markers(lines: Iterable[str]) -> tuple[dict[str, Any], Iterator[FrameMarkers]]:
    """Parse a markers file: its header and the frames, as :class:`FrameMarkers`."""
    it = iter(lines)
    try:
        header = json.loads(next(it))
    except (StopIteration, json.JSONDecodeError) as exc:
        raise MarkersFormatError(f"no header line: {exc}") from None
    if not isinstance(header, dict) or header.get("format") != FORMAT:
        raise MarkersFormatError(f"header must declare format {FORMAT!r}")

    def frames() -> Iterator[FrameMarkers]:
        for line in it:
            obj = json.loads(line)
            ms = obj["markers"]
            threshold = obj["threshold_ir"]
            yield FrameMarkers(
                index=obj["index"],
                timestamp_us=obj["timestamp_us"],
                threshold_ir=math.nan if threshold is None else threshold,
                n_iterations=obj["n_iterations"],
                flags=FrameFlag(obj["flags"]),
                uv_px=_array([m["uv_px"] for m in ms], 2),
                radius_px=np.array([m["radius_px"] for m in ms], dtype=np.float64),
                region_radius_px=np.array([m["region_radius_px"] for m in ms], dtype=np.float64),
                n_pixels=np.array([m["n_pixels"] for m in ms], dtype=np.int64),
                centre_xyz_mm=_array([m["centre_xyz_mm"] for m in ms], 3),
                surface_xyz_mm=_array([m["surface_xyz_mm"] for m in ms], 3),
                marker_flags=np.array([m["flags"] for m in ms], dtype=np.int64),
                interferer_uv_px=_array(obj["interferers_uv_px"], 2),
            )

    return header, frames()
