"""Table I of Ye et al. (2016): every parameter of Algorithms 1-6, once.

Each field carries the paper's symbol, its unit, the algorithm that uses it and where its
value comes from. The algorithms take these models as arguments; nothing else in the code
base spells a Table I value. A ``GaitReport`` stores the :class:`PipelineParams` it was
computed with, so any analysis can be reproduced.

Where the paper is ambiguous the choice is stated in the field's ``source``.
"""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, ConfigDict, Field


def _param(
    default: Any, *, symbol: str, unit: str, algorithm: str, meaning: str, source: str, **kw: Any
) -> Any:
    return Field(
        default,
        description=meaning,
        json_schema_extra={"symbol": symbol, "unit": unit, "algorithm": algorithm, "source": source},
        **kw,
    )


class _Frozen(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


class ThresholdParams(_Frozen):
    """Alg. 1, adaptive blob detection threshold."""

    n_markers: int = _param(
        12, symbol="n", unit="markers", algorithm="1", ge=1, le=64,
        meaning="Number of markers worn by the subject",
        source="Table I: application specific (12 in the experiments; sagittal-12 protocol)",
    )
    scan_window_frames: int = _param(
        3, symbol="b", unit="frames", algorithm="1", ge=1, le=30,
        meaning="Scan window length of the previous frames",
        source="Table I: 3 frames (heuristically)",
    )
    initial_threshold_ir: float = _param(
        16384.0, symbol="w", unit="IR counts", algorithm="1, 4", gt=0, le=65535,
        meaning="Initial blob detection threshold; set by scene calibration (Alg. 4)",
        source="Alg. 4 step 9; this default (a quarter of full scale, above skin and "
        "clothing at 1e2-1e4 counts) applies only without a calibration",
    )
    base_radius_px: float = _param(
        2.0, symbol="r_b", unit="px", algorithm="1, 4", gt=0, le=50,
        meaning="Blob base radius; mean calibration marker radius from Alg. 4",
        source="Alg. 4 step 16; this default applies only without a calibration",
    )
    max_iterations: int = _param(
        8, symbol="-", unit="iterations", algorithm="1", ge=1, le=100,
        meaning="Upper bound on Alg. 1's re-thresholding loop (steps 12-13)",
        source="not in the paper: a bound so that a frame can never loop forever",
    )


class LocateParams(_Frozen):
    """Alg. 3, depth recovery around the marker's depth hole."""

    max_min_width_mm: float = _param(
        50.0, symbol="W", unit="mm", algorithm="3", gt=0,
        meaning="Max-Min width of a depth layer", source="Table I: 50 mm (heuristically)",
    )
    recovery_resolution_px: float = _param(
        2.0, symbol="D_0", unit="px", algorithm="3", gt=0,
        meaning="Recovery resolution: margin around the marker region",
        source="Table I: 2 pixels (heuristically)",
    )
    depth_resolution_mm: float = _param(
        5.0, symbol="D_1", unit="mm", algorithm="3", gt=0,
        meaning="Depth histogram bin width (sensor accuracy)",
        source="Table I: 5 mm (heuristically)",
    )
    distance_resolution_px: float = _param(
        0.5, symbol="D_2", unit="px", algorithm="3", gt=0,
        meaning="Bin width of the histogram of pixel distance to the centroid (p, q)",
        source="Table I prints 0.5 mm; Alg. 3 step 22 histograms the distance to the image "
        "centroid (p, q), which is in pixels",
    )


class CalibrationParams(_Frozen):
    """Alg. 4, scene calibration."""

    n_calibration_markers: int = _param(
        4, symbol="C", unit="markers", algorithm="4", ge=3, le=8,
        meaning="Number of floor calibration markers",
        source="Table I: application specific (4 in the paper, Fig. 3)",
    )


class EventParams(_Frozen):
    """Alg. 6, inflection-point search on the heel's vertical trajectory."""

    level_resolution: float = _param(
        0.05, symbol="gamma", unit="fraction of range", algorithm="6", gt=0, lt=1,
        meaning="Quantisation step of the normalised heel height",
        source="Table I and Sec. IV-C: 0.05",
    )
    left_clip_rate: float = _param(
        0.03, symbol="xi", unit="fraction", algorithm="6", gt=0, lt=1,
        meaning="Range left clip rate",
        source="Table I: 0.03; the text of Sec. IV-C says 0.33 (both are tested)",
    )
    right_clip_rate: float = _param(
        0.03, symbol="phi", unit="fraction", algorithm="6", gt=0, lt=1,
        meaning="Range right clip rate",
        source="Table I: 0.03; the text of Sec. IV-C says 0.33 (both are tested)",
    )
    local_range_length: int = _param(
        3, symbol="tau", unit="samples", algorithm="6", ge=1,
        meaning="Local range length boundary", source="Table I: 3 (heuristically)",
    )


class PipelineParams(_Frozen):
    """All parameters of the pipeline, grouped by algorithm."""

    threshold: ThresholdParams = ThresholdParams()
    locate: LocateParams = LocateParams()
    calibration: CalibrationParams = CalibrationParams()
    events: EventParams = EventParams()


def table_rows(params: PipelineParams | None = None) -> list[dict[str, Any]]:
    """Table I as rows (symbol, value, unit, algorithm, meaning, source), for docs and reports."""
    params = params or PipelineParams()
    rows = []
    for group_name in PipelineParams.model_fields:
        group = getattr(params, group_name)
        for name, field in type(group).model_fields.items():
            extra = field.json_schema_extra if isinstance(field.json_schema_extra, dict) else {}
            rows.append(
                {
                    "name": f"{group_name}.{name}",
                    "value": getattr(group, name),
                    "meaning": field.description,
                    **extra,
                }
            )
    return rows
