from __future__ import annotations

import datetime as dt
import uuid
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

from telegait.server.accounts.schemas import Strict

PartKindParam = Literal["header", "chunk", "trailer"]


class UploadStartIn(Strict):
    recording_uid: str = Field(pattern=r"^[0-9a-f]{32}$", description="Hex id in every part")
    kind: Literal["session", "calibration"]
    recorded_at: dt.datetime | None = Field(None, description="When the recording started")
    size_bytes: int | None = Field(None, ge=1, description="Expected size, checked at once")


class PartOut(BaseModel):
    model_config = ConfigDict(from_attributes=True)

    kind: PartKindParam
    index: int
    sha256: str
    size_bytes: int


class UploadStatus(BaseModel):
    recording_id: uuid.UUID
    recording_uid: str
    kind: str
    state: Literal["uploading", "complete"]
    received_bytes: int
    parts: list[PartOut]
    job_id: uuid.UUID | None = None


class PartReceipt(BaseModel):
    kind: PartKindParam
    index: int
    sha256: str
    created: bool = Field(description="False when the same part was already stored")


class JobOut(BaseModel):
    model_config = ConfigDict(from_attributes=True)

    id: uuid.UUID
    kind: str
    state: Literal["queued", "running", "succeeded", "failed"]
    attempts: int
    max_attempts: int
    last_error: str | None
    created_at: dt.datetime
    finished_at: dt.datetime | None


class RecordingOut(BaseModel):
    model_config = ConfigDict(from_attributes=True)

    id: uuid.UUID
    patient_id: uuid.UUID
    device_id: uuid.UUID
    kind: str
    state: str
    size_bytes: int | None
    recorded_at: dt.datetime | None
    completed_at: dt.datetime | None
    n_frames: int | None
    duration_s: float | None


class SessionOut(RecordingOut):
    job: JobOut | None
    analysis_id: uuid.UUID | None
    analysis_status: str | None


class SessionPage(BaseModel):
    items: list[SessionOut]
    total: int
    limit: int
    offset: int


class PrescriptionForAgent(BaseModel):
    sessions_per_week: int
    passes_per_session: int


class SceneOut(BaseModel):
    model_config = ConfigDict(from_attributes=True)

    id: uuid.UUID
    recording_id: uuid.UUID
    created_at: dt.datetime
    data: dict = Field(description="What the calibration recording says (header, frames)")
    calibration: dict | None = Field(
        description="The scene calibration (telegait-scene/1: floor plane, walking line, depth "
        "correction), None if it failed"
    )
    calibration_error: str | None = Field(description="Why the recording gave no calibration")
