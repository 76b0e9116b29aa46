from __future__ import annotations

import datetime as dt
import uuid

from pydantic import BaseModel, ConfigDict, Field

from telegait.server.accounts.schemas import Strict


class PatientIn(Strict):
    ref: str = Field(min_length=1, max_length=64, description="The clinic's own reference")
    display_name: str = Field(min_length=1, max_length=200)
    height_mm: float | None = Field(None, gt=300, lt=3000)
    birth_year: int | None = Field(None, ge=1900, le=2100)


class PatientPatch(Strict):
    display_name: str | None = Field(None, min_length=1, max_length=200)
    height_mm: float | None = Field(None, gt=300, lt=3000)
    birth_year: int | None = Field(None, ge=1900, le=2100)


class PatientOut(BaseModel):
    model_config = ConfigDict(from_attributes=True)

    id: uuid.UUID
    ref: str
    display_name: str
    height_mm: float | None
    birth_year: int | None
    created_at: dt.datetime


class PatientSummary(PatientOut):
    n_sessions: int
    last_session_at: dt.datetime | None
    last_walking_speed_m_s: float | None


class PatientPage(BaseModel):
    items: list[PatientSummary]
    total: int
    limit: int
    offset: int


class PrescriptionIn(Strict):
    sessions_per_week: int = Field(ge=0, le=50)
    passes_per_session: int = Field(ge=1, le=100)


class PrescriptionOut(BaseModel):
    model_config = ConfigDict(from_attributes=True)

    sessions_per_week: int
    passes_per_session: int
    updated_at: dt.datetime
