from __future__ import annotations

import datetime as dt
import uuid
from typing import Annotated

from fastapi import APIRouter, Header, Path, Query, Request, Response

from telegait.server.core.deps import (
    Ctx,
    DbSession,
    Device,
    ReadPatients,
    ReadReports,
    TransactionRoute,
)
from telegait.server.core.errors import errors
from telegait.server.jobs.models import Job
from telegait.server.patients import service as patients_service
from telegait.server.recordings import service as recordings_service
from telegait.server.recordings.schemas import (
    JobOut,
    PartKindParam,
    PartOut,
    PartReceipt,
    PrescriptionForAgent,
    RecordingOut,
    SceneOut,
    SessionOut,
    SessionPage,
    UploadStartIn,
    UploadStatus,
)

ingest = APIRouter(prefix="/api/v1/ingest", tags=["ingest"], route_class=TransactionRoute)
router = APIRouter(prefix="/api/v1", tags=["recordings"], route_class=TransactionRoute)

Uid = Annotated[str, Path(pattern=r"^[0-9a-f]{32}$")]


def _status(rec, parts, job: Job | None) -> UploadStatus:
    return UploadStatus(
        recording_id=rec.id, recording_uid=rec.uid, kind=rec.kind, state=rec.state,
        received_bytes=rec.received_bytes, parts=[PartOut.model_validate(p) for p in parts],
        job_id=job.id if job else None,
    )  # fmt: skip


@ingest.post("/recordings", operation_id="ingest_start", response_model=UploadStatus,
             status_code=201, responses=errors(401, 409, 413, 422, 429))  # fmt: skip
def start_upload(body: UploadStartIn, device: Device, session: DbSession, ctx: Ctx,
                 response: Response) -> UploadStatus:  # fmt: skip
    """Start the upload of a recording, or resume it (200 with the parts already received)."""
    rec, created = recordings_service.start_upload(
        session=session, ctx=ctx, device=device, uid=body.recording_uid, kind=body.kind,
        recorded_at=body.recorded_at, size_bytes=body.size_bytes,
    )  # fmt: skip
    if not created:
        response.status_code = 200
    _, parts, job = recordings_service.upload_status(session=session, device=device, uid=rec.uid)
    return _status(rec, parts, job)


@ingest.get("/recordings/{uid}", operation_id="ingest_status", response_model=UploadStatus,
            responses=errors(401, 404, 422, 429))  # fmt: skip
def upload_status(uid: Uid, device: Device, session: DbSession) -> UploadStatus:
    """What the server already has of this recording (to resume an interrupted upload)."""
    return _status(*recordings_service.upload_status(session=session, device=device, uid=uid))


@ingest.put(
    "/recordings/{uid}/parts/{kind}/{index}", operation_id="ingest_put_part",
    response_model=PartReceipt, status_code=201, responses=errors(401, 404, 409, 413, 422, 429),
    openapi_extra={"requestBody": {"required": True, "content": {
        "application/octet-stream": {"schema": {"type": "string", "format": "binary"}}}}},
)  # fmt: skip
async def put_part(
    uid: Uid,
    kind: PartKindParam,
    index: Annotated[int, Path(ge=0, le=10_000_000)],
    request: Request,
    response: Response,
    device: Device,
    session: DbSession,
    ctx: Ctx,
    x_content_sha256: Annotated[str, Header(pattern=r"^[0-9a-fA-F]{64}$")],
) -> PartReceipt:
    """Upload one part (the exact bytes from the file); repeating it is harmless (200)."""
    data = await request.body()
    from starlette.concurrency import run_in_threadpool

    part, created = await run_in_threadpool(
        recordings_service.put_part, session=session, ctx=ctx, device=device, uid=uid, kind=kind,
        index=index, data=data, sha256=x_content_sha256,
    )  # fmt: skip
    if not created:
        response.status_code = 200
    return PartReceipt(kind=part.kind, index=part.index, sha256=part.sha256, created=created)


@ingest.post("/recordings/{uid}/finish", operation_id="ingest_finish", response_model=UploadStatus,
             status_code=202, responses=errors(401, 404, 409, 422, 429))  # fmt: skip
def finish_upload(uid: Uid, device: Device, session: DbSession, ctx: Ctx) -> UploadStatus:
    """Assemble and verify the recording and queue its analysis (idempotent)."""
    rec, job = recordings_service.finish_upload(session=session, ctx=ctx, device=device, uid=uid)
    parts = recordings_service.parts_of(session=session, recording_id=rec.id)
    return _status(rec, parts, job)


@ingest.get("/prescription", operation_id="ingest_prescription",
            response_model=PrescriptionForAgent, responses=errors(401, 429))  # fmt: skip
def agent_prescription(device: Device, session: DbSession) -> PrescriptionForAgent:
    """The prescription of the device's patient (sessions per week, passes per session)."""
    rx = patients_service.get_prescription(session=session, patient_id=device.patient_id)
    return PrescriptionForAgent(sessions_per_week=rx.sessions_per_week,
                                passes_per_session=rx.passes_per_session)  # fmt: skip


@router.get("/patients/{patient_id}/sessions", operation_id="sessions_list",
            response_model=SessionPage, responses=errors(401, 403, 404, 422))  # fmt: skip
def list_sessions(
    patient_id: uuid.UUID,
    principal: ReadPatients,
    session: DbSession,
    kind: Annotated[str | None, Query(pattern="^(session|calibration)$")] = None,
    since: dt.datetime | None = None,
    until: dt.datetime | None = None,
    limit: Annotated[int, Query(ge=1, le=500)] = 50,
    offset: Annotated[int, Query(ge=0, le=1_000_000)] = 0,
) -> SessionPage:
    """The patient's recordings, newest first, with their job and analysis state."""
    from telegait.server.analyses import service as analyses_service

    recs, total = recordings_service.list_sessions(
        session=session, principal=principal, patient_id=patient_id, kind=kind, since=since,
        until=until, limit=limit, offset=offset,
    )  # fmt: skip
    analyses = analyses_service.current_for_recordings(session=session, ids=[r.id for r in recs])
    items = []
    for r in recs:
        job = recordings_service.latest_job(session, r.id)
        a = analyses.get(r.id)
        items.append(SessionOut(
            **RecordingOut.model_validate(r).model_dump(),
            job=JobOut.model_validate(job) if job else None,
            analysis_id=a.id if a else None, analysis_status=a.status if a else None,
        ))  # fmt: skip
    return SessionPage(items=items, total=total, limit=limit, offset=offset)


@router.get("/patients/{patient_id}/scene", operation_id="scenes_get", response_model=SceneOut,
            responses=errors(401, 403, 404, 422))  # fmt: skip
def get_scene(patient_id: uuid.UUID, principal: ReadReports, session: DbSession) -> SceneOut:
    """The patient's latest calibrated scene."""
    scene = recordings_service.read_scene(
        session=session, principal=principal, patient_id=patient_id
    )
    return SceneOut.model_validate(scene)


@router.get("/jobs/{job_id}", operation_id="jobs_get", response_model=JobOut,
            responses=errors(401, 403, 404, 422))  # fmt: skip
def get_job(job_id: uuid.UUID, principal: ReadPatients, session: DbSession) -> JobOut:
    """A processing job: state, attempts and the reason of a failure."""
    return JobOut.model_validate(
        recordings_service.get_job(session=session, principal=principal, job_id=job_id)
    )
