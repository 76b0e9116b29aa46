"""Recordings uploaded by agents, their parts (header, chunks, trailer) and scenes."""

from __future__ import annotations

import datetime as dt
import uuid
from typing import Any

from sqlalchemy import BigInteger, ForeignKey, Index, String, Text, UniqueConstraint
from sqlalchemy.orm import Mapped, mapped_column

from telegait.server.core.db import Base, CreatedMixin, IdMixin


class Recording(IdMixin, CreatedMixin, Base):
    __tablename__ = "recordings"
    __table_args__ = (
        UniqueConstraint("device_id", "uid"),
        # the caseload's last session and adherence: one patient's sessions by time
        Index("ix_recordings_patient_kind_recorded", "patient_id", "kind", "recorded_at"),
    )

    patient_id: Mapped[uuid.UUID] = mapped_column(ForeignKey("patients.id"), index=True)
    device_id: Mapped[uuid.UUID] = mapped_column(ForeignKey("devices.id"), index=True)
    uid: Mapped[str] = mapped_column(String(32), doc="Hex recording id carried by every part")
    kind: Mapped[str] = mapped_column(String(20))  # "session" or "calibration"
    state: Mapped[str] = mapped_column(String(20), default="uploading")  # uploading, complete
    received_bytes: Mapped[int] = mapped_column(BigInteger, default=0)
    size_bytes: Mapped[int | None] = mapped_column(BigInteger)
    blob_key: Mapped[str | None] = mapped_column(String(300))
    recorded_at: Mapped[dt.datetime | None]
    completed_at: Mapped[dt.datetime | None]
    n_frames: Mapped[int | None]
    duration_s: Mapped[float | None]


class RecordingPart(IdMixin, CreatedMixin, Base):
    __tablename__ = "recording_parts"
    __table_args__ = (UniqueConstraint("recording_id", "kind", "index"),)

    recording_id: Mapped[uuid.UUID] = mapped_column(ForeignKey("recordings.id"), index=True)
    kind: Mapped[str] = mapped_column(String(10))
    index: Mapped[int]
    sha256: Mapped[str] = mapped_column(String(64))
    size_bytes: Mapped[int] = mapped_column(BigInteger)
    blob_key: Mapped[str] = mapped_column(String(300))


class Scene(IdMixin, CreatedMixin, Base):
    """A calibration of a patient's home set-up (from a calibration recording)."""

    __tablename__ = "scenes"

    patient_id: Mapped[uuid.UUID] = mapped_column(ForeignKey("patients.id"), index=True)
    recording_id: Mapped[uuid.UUID] = mapped_column(ForeignKey("recordings.id"), unique=True)
    data: Mapped[dict[str, Any]]
    calibration: Mapped[dict[str, Any] | None] = mapped_column(
        doc="The pipeline's scene calibration (telegait-scene/1 JSON), computed once"
    )
    calibration_error: Mapped[str | None] = mapped_column(Text)
    calibration_version: Mapped[str | None] = mapped_column(
        String(40), doc="Pipeline version that computed calibration or calibration_error"
    )
