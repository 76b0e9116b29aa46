"""Ingest: the resumable part-by-part upload of a ``.tgr`` recording, and recording reads.

Protocol (docs/service.md): start -> ask what the server has -> PUT each missing part with its
SHA-256 -> finish. A part is verified by :func:`telegait.recording.parse_part` when it
arrives; finish assembles every part with :func:`telegait.recording.assemble_parts`, which
writes the recording only if header, chunks and trailer all agree, so nothing half-uploaded is
ever analysed. The processing job is enqueued after the transaction commits.
"""

from __future__ import annotations

import datetime as dt
import tempfile
import uuid
from collections.abc import Iterator
from pathlib import Path

from sqlalchemy import func, select
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from telegait.recording import RecordingError, assemble_parts, parse_part
from telegait.server.audit import service as audit_service
from telegait.server.core.context import ServerContext
from telegait.server.core.db import after_commit, utcnow
from telegait.server.core.errors import Conflict, NotFound, PayloadTooLarge, UnprocessableContent
from telegait.server.core.security import DevicePrincipal, Principal
from telegait.server.jobs import service as jobs_service
from telegait.server.jobs.models import Job
from telegait.server.patients import service as patients_service
from telegait.server.recordings.models import Recording, RecordingPart, Scene

PROCESS_ACTOR = "recordings.process"


def _part_key(recording: Recording, kind: str, index: int) -> str:
    return f"recordings/{recording.id}/parts/{kind}-{index:06d}"


def _get_upload(*, session: Session, device: DevicePrincipal, uid: str) -> Recording:
    rec = session.scalar(
        select(Recording).where(Recording.device_id == device.device_id, Recording.uid == uid)
    )
    if rec is None:
        raise NotFound(f"no upload of recording {uid} from this device; start it first")
    return rec


def start_upload(
    *, session: Session, ctx: ServerContext, device: DevicePrincipal, uid: str, kind: str,
    recorded_at: dt.datetime | None, size_bytes: int | None,
) -> tuple[Recording, bool]:  # fmt: skip
    """Start (or resume) the upload of recording ``uid``; returns it and whether it is new."""
    limit = ctx.config.settings.max_recording_bytes
    if size_bytes is not None and size_bytes > limit:
        raise PayloadTooLarge(f"the recording is {size_bytes} bytes, over the limit of {limit}")
    existing = session.scalar(
        select(Recording).where(Recording.device_id == device.device_id, Recording.uid == uid)
    )
    if existing is not None:
        if existing.kind != kind:
            raise Conflict(f"recording {uid} was started as a {existing.kind}")
        return existing, False
    rec = Recording(patient_id=device.patient_id, device_id=device.device_id, uid=uid, kind=kind,
                    recorded_at=recorded_at or utcnow())  # fmt: skip
    try:
        with session.begin_nested():
            session.add(rec)
    except IntegrityError:  # started concurrently by a retry of the same request
        return _get_upload(session=session, device=device, uid=uid), False
    audit_service.record(session=session, actor=device, action="recording.start",
                         patient_id=device.patient_id, resource_type="recording",
                         resource_id=rec.id)  # fmt: skip
    return rec, True


def parts_of(*, session: Session, recording_id: uuid.UUID) -> list[RecordingPart]:
    order = {"header": 0, "chunk": 1, "trailer": 2}
    parts = session.scalars(select(RecordingPart).where(RecordingPart.recording_id == recording_id))
    return sorted(parts, key=lambda p: (order[p.kind], p.index))


def upload_status(
    *, session: Session, device: DevicePrincipal, uid: str
) -> tuple[Recording, list[RecordingPart], Job | None]:
    rec = _get_upload(session=session, device=device, uid=uid)
    return rec, parts_of(session=session, recording_id=rec.id), latest_job(session, rec.id)


def put_part(
    *, session: Session, ctx: ServerContext, device: DevicePrincipal, uid: str, kind: str,
    index: int, data: bytes, sha256: str,
) -> tuple[RecordingPart, bool]:  # fmt: skip
    """Store one verified part; the same part again is a no-op, a different one a conflict."""
    rec = _get_upload(session=session, device=device, uid=uid)
    existing = session.scalar(
        select(RecordingPart).where(RecordingPart.recording_id == rec.id,
                                    RecordingPart.kind == kind, RecordingPart.index == index)
    )  # fmt: skip
    if existing is not None:
        if existing.sha256 == sha256.lower():
            return existing, False
        raise Conflict(f"{kind} {index} was already received with another checksum")
    if rec.state != "uploading":
        raise Conflict("the recording is complete; it accepts no more parts")
    try:
        part = parse_part(data, f"{kind} {index}")
    except RecordingError as exc:
        raise UnprocessableContent(str(exc)) from None
    if part.sha256 != sha256.lower():
        raise UnprocessableContent(
            f"the part's checksum is {part.sha256}, the X-Content-SHA256 header says {sha256}"
        )
    if (part.kind, part.index, part.recording_id) != (kind, index, uid):
        raise UnprocessableContent(
            f"the body is {part.kind} {part.index} of recording {part.recording_id}, "
            f"not {kind} {index} of {uid}"
        )
    limit = ctx.config.settings.max_recording_bytes
    if rec.received_bytes + len(data) > limit:
        raise PayloadTooLarge(f"the recording would exceed the limit of {limit} bytes")
    key = _part_key(rec, kind, index)
    ctx.blobs.put_bytes(key, data)
    row = RecordingPart(recording_id=rec.id, kind=kind, index=index, sha256=part.sha256,
                        size_bytes=len(data), blob_key=key)  # fmt: skip
    try:
        with session.begin_nested():
            session.add(row)
    except IntegrityError:  # the same part arrived concurrently
        raise Conflict(f"{kind} {index} is being received by another request; retry") from None
    rec.received_bytes = rec.received_bytes + len(data)
    session.flush()
    return row, True


def _missing_parts(parts: list[RecordingPart]) -> list[str]:
    kinds = [(p.kind, p.index) for p in parts]
    missing = []
    if ("header", 0) not in kinds:
        missing.append("header 0")
    chunks = sorted(i for k, i in kinds if k == "chunk")
    missing += [f"chunk {i}" for i in range(len(chunks)) if i not in chunks]
    if ("trailer", 0) not in kinds:
        missing.append("trailer 0")
    return missing


def finish_upload(
    *, session: Session, ctx: ServerContext, device: DevicePrincipal, uid: str
) -> tuple[Recording, Job]:
    """Assemble and verify the recording, store it, and queue its processing (idempotent)."""
    rec = _get_upload(session=session, device=device, uid=uid)
    if rec.state == "complete":
        job = latest_job(session, rec.id)
        if job is not None:
            return rec, job
    parts = parts_of(session=session, recording_id=rec.id)
    missing = _missing_parts(parts)
    if missing:
        raise Conflict({"message": "the upload is incomplete", "missing": missing})
    with tempfile.TemporaryDirectory(prefix="telegait-assemble-") as tmp:
        dest = Path(tmp) / "recording.tgr"

        def blobs() -> Iterator[bytes]:
            for p in parts:
                yield ctx.blobs.get_bytes(p.blob_key)

        try:
            assemble_parts(blobs(), dest)
        except RecordingError as exc:
            raise UnprocessableContent(f"the parts do not form a valid recording: {exc}") from None
        rec.blob_key = f"recordings/{rec.id}/recording.tgr"
        ctx.blobs.upload_file(rec.blob_key, dest)
        rec.size_bytes = dest.stat().st_size
    rec.state, rec.completed_at = "complete", utcnow()
    job = jobs_service.create_job(session=session, queue=ctx.queue, kind=PROCESS_ACTOR,
                                  recording_id=rec.id,
                                  max_attempts=ctx.config.settings.job_max_attempts)  # fmt: skip
    part_keys = [p.blob_key for p in parts]
    after_commit(session, lambda: [ctx.blobs.delete(k) for k in part_keys])
    audit_service.record(session=session, actor=device, action="recording.finish",
                         patient_id=rec.patient_id, resource_type="recording",
                         resource_id=rec.id)  # fmt: skip
    return rec, job


def latest_job(session: Session, recording_id: uuid.UUID) -> Job | None:
    return session.scalar(
        select(Job).where(Job.recording_id == recording_id).order_by(Job.created_at.desc())
    )


def list_sessions(
    *, session: Session, principal: Principal, patient_id: uuid.UUID, kind: str | None,
    since: dt.datetime | None, until: dt.datetime | None, limit: int, offset: int,
) -> tuple[list[Recording], int]:  # fmt: skip
    patients_service.get_patient(session=session, clinic_id=principal.clinic_id,
                                 patient_id=patient_id)  # fmt: skip
    where = [Recording.patient_id == patient_id]
    if kind:
        where.append(Recording.kind == kind)
    if since:
        where.append(Recording.recorded_at >= since)
    if until:
        where.append(Recording.recorded_at < until)
    total = session.scalar(select(func.count()).select_from(Recording).where(*where)) or 0
    rows = list(session.scalars(
        select(Recording).where(*where)
        .order_by(Recording.recorded_at.desc(), Recording.id).limit(limit).offset(offset)
    ))  # fmt: skip
    audit_service.record(session=session, actor=principal, action="recording.list",
                         patient_id=patient_id, detail={"n": len(rows)})  # fmt: skip
    return rows, total


def latest_scene(*, session: Session, patient_id: uuid.UUID) -> Scene | None:
    return session.scalar(
        select(Scene).where(Scene.patient_id == patient_id).order_by(Scene.created_at.desc())
    )


def read_scene(*, session: Session, principal: Principal, patient_id: uuid.UUID) -> Scene:
    patients_service.get_patient(session=session, clinic_id=principal.clinic_id,
                                 patient_id=patient_id)  # fmt: skip
    scene = latest_scene(session=session, patient_id=patient_id)
    if scene is None:
        raise NotFound("the patient has no calibrated scene yet")
    audit_service.record(
        session=session,
        actor=principal,
        action="scene.read",
        patient_id=patient_id,
        resource_type="scene",
        resource_id=scene.id,
    )
    return scene


def get_job(*, session: Session, principal: Principal, job_id: uuid.UUID) -> Job:
    job = session.get(Job, job_id)
    if job is None or job.recording_id is None:
        raise NotFound("no such job")
    rec = session.get(Recording, job.recording_id)
    patients_service.get_patient(session=session, clinic_id=principal.clinic_id,
                                 patient_id=rec.patient_id)  # fmt: skip
    return job
