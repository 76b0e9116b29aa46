from __future__ import annotations

import datetime as dt
import uuid

from pydantic import BaseModel, ConfigDict, Field

from telegait.server.accounts.schemas import Strict


class PairingCodeOut(BaseModel):
    code: str = Field(description="One-time code the patient types into the agent")
    expires_at: dt.datetime


class PairIn(Strict):
    code: str = Field(min_length=4, max_length=20)
    device_name: str = Field(min_length=1, max_length=200)


class PairOut(BaseModel):
    device_id: uuid.UUID
    patient_id: uuid.UUID
    token: str = Field(description="The device token; shown once, stored hashed")


class DeviceOut(BaseModel):
    model_config = ConfigDict(from_attributes=True)

    id: uuid.UUID
    patient_id: uuid.UUID
    name: str
    created_at: dt.datetime
    last_seen_at: dt.datetime | None
    revoked_at: dt.datetime | None
