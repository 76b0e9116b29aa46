"""Audit events: every read or change of patient data."""

from __future__ import annotations

import uuid
from typing import Any

from sqlalchemy import String
from sqlalchemy.orm import Mapped, mapped_column

from telegait.server.core.db import Base, CreatedMixin, IdMixin


class AuditEvent(IdMixin, CreatedMixin, Base):
    __tablename__ = "audit_events"

    clinic_id: Mapped[uuid.UUID | None] = mapped_column(index=True)
    actor_type: Mapped[str] = mapped_column(String(20))  # user, api_key, device, system
    actor_id: Mapped[uuid.UUID | None]
    action: Mapped[str] = mapped_column(String(60))  # e.g. "patient.read"
    patient_id: Mapped[uuid.UUID | None] = mapped_column(index=True)
    resource_type: Mapped[str | None] = mapped_column(String(40))
    resource_id: Mapped[str | None] = mapped_column(String(64))
    detail: Mapped[dict[str, Any]] = mapped_column(default=dict)
