"""The versioned gait report: every value computed, or None with the reason (issue #4).

All fields are JSON-schema friendly (``GaitReport.model_json_schema()``); the report carries the
pipeline version and the :class:`telegait.params.PipelineParams` it was computed with, so an
analysis can be reproduced or recomputed with other parameters.
"""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

from telegait.params import PipelineParams

# Bump when results change (new events, labelling, depth tracks): `telegait reprocess` re-runs
# the analyses of older versions.
PIPELINE_VERSION = "0.6.0"
REPORT_SCHEMA_VERSION = 1

Side = Literal["R", "L"]


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid")


class Statistic(_Model):
    """Mean, SD and CV of per-stride values; None with ``reason`` when not computable."""

    unit: str
    n: int = 0
    mean: float | None = None
    sd: float | None = None
    cv_pct: float | None = None
    values: list[float] = Field(default_factory=list, description="The per-stride values")
    reason: str | None = None


class StrideResult(_Model):
    side: Side
    pass_index: int
    heel_strike_s: float
    next_heel_strike_s: float
    toe_off_s: float | None
    opposite_toe_off_s: float | None
    opposite_heel_strike_s: float | None
    values: dict[str, float | None] = Field(
        description="stride_time_s, stance_s, swing_s, stance_pct, swing_pct, "
        "initial/terminal_double_support_s, double_support_s/pct, step_length_mm, step_time_s, "
        "stride_length_mm, speed_m_s"
    )
    phases_start_pct: dict[str, float] = Field(
        default_factory=dict, description="Start of LR, MSt, TSt, PSw, ISw, MSw, TSw, % cycle"
    )
    phase_notes: list[str] = Field(default_factory=list)
    rom_deg: dict[str, float | None] = Field(default_factory=dict)
    quality: float | None = None
    quality_components: dict[str, float] = Field(default_factory=dict)
    accepted: bool
    rejection_reasons: list[str] = Field(default_factory=list)


class CycleCurve(_Model):
    """Gait-cycle-normalised angle (0-100 % in 2 % steps): mean and SD over accepted strides."""

    n_strides: int
    mean_deg: list[float] | None = None
    sd_deg: list[float] | None = None
    reason: str | None = None


class SideReport(_Model):
    side: Side
    heel_strike_s: list[float]
    toe_off_s: list[float]
    n_strides_detected: int
    n_strides_used: int
    n_strides_rejected: int
    rejection_counts: dict[str, int] = Field(description="Rejected strides per reason")
    sufficient: bool = Field(description="At least min_strides_per_side strides used")
    statistics: dict[str, Statistic]
    curves: dict[str, CycleCurve]
    rom_deg: dict[str, Statistic]
    gvs_deg: dict[str, float | None]
    gps_deg: float | None
    gps_reason: str | None = None


class PassReport(_Model):
    index: int
    start_s: float
    end_s: float
    direction: list[float] = Field(description="Unit direction of progression (3,)")
    speed_m_s: float
    max_lateral_mm: float
    used: bool
    reason: str | None = None


class GapReport(_Model):
    marker: str
    start_s: float
    end_s: float
    n_frames: int
    filled: bool
    reason: str | None = None


class GaitReport(_Model):
    schema_version: Literal[1] = REPORT_SCHEMA_VERSION
    pipeline_version: str = PIPELINE_VERSION
    params: PipelineParams
    subject: str | None = None
    status: Literal["ok", "insufficient", "failed"]
    reasons: list[str] = Field(default_factory=list)
    event_method: str
    angle_definitions: str = "telegait.gait.kinematics; docs/gait.md"
    normative_reference: str | None = None
    cycle_pct: list[float] = Field(default_factory=list)
    passes: list[PassReport] = Field(default_factory=list)
    gaps: list[GapReport] = Field(default_factory=list)
    strides: list[StrideResult] = Field(default_factory=list)
    sides: dict[str, SideReport] = Field(default_factory=dict)
    cadence_steps_min: Statistic | None = None
    walking_speed_m_s: Statistic | None = None
    symmetry_index_pct: dict[str, float | None] = Field(
        default_factory=dict, description="SI = 2 |R - L| / (R + L) x 100 % of the side means"
    )
    gps_deg: float | None = None
    gps_reason: str | None = None
