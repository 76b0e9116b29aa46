from __future__ import annotations

import datetime as dt
import uuid
from typing import Any

from pydantic import BaseModel, ConfigDict


class AuditEventOut(BaseModel):
    model_config = ConfigDict(from_attributes=True)

    id: uuid.UUID
    created_at: dt.datetime
    actor_type: str
    actor_id: uuid.UUID | None
    action: str
    patient_id: uuid.UUID | None
    resource_type: str | None
    resource_id: str | None
    detail: dict[str, Any]
