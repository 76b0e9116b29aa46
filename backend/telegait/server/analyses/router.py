from __future__ import annotations

import datetime as dt
import hashlib
import json
import uuid
from typing import Annotated

import numpy as np
from fastapi import APIRouter, Header, Path, Query, Request, Response

from telegait.server.analyses import exports
from telegait.server.analyses import frames as frames_service
from telegait.server.analyses import service as analyses_service
from telegait.server.analyses.schemas import (
    AnalysisOut,
    AnalysisSummary,
    CorrectionIn,
    CorrectionOut,
    CurveOut,
    CurvesOut,
    ExportFormat,
    FramesMarkersOut,
    ProgressItem,
    ProgressOut,
    ReprocessIn,
    ReprocessOut,
    SubjectModelOut,
    TrajectoriesOut,
    TrendOut,
)
from telegait.server.core.deps import (
    Admin,
    Ctx,
    DbSession,
    Device,
    ReadReports,
    TransactionRoute,
    WriteReports,
)
from telegait.server.core.errors import errors
from telegait.server.core.responses import json_bytes, json_response
from telegait.server.patients import service as patients_service
from telegait.server.recordings.models import Recording

router = APIRouter(prefix="/api/v1", tags=["analyses"], route_class=TransactionRoute)
agent = APIRouter(prefix="/api/v1/ingest", tags=["ingest"], route_class=TransactionRoute)

_MEDIA = {"csv": "text/csv", "json": "application/json", "c3d": "application/octet-stream",
          "trc": "text/plain"}  # fmt: skip


def _out(a, report: dict | None = None, revision: int | None = None) -> AnalysisOut:
    return AnalysisOut(**AnalysisSummary.model_validate(a).model_dump(),
                       report=a.report if report is None else report, corrected=a.revision > 0,
                       revision=a.revision if revision is None else revision)  # fmt: skip


@router.get("/patients/{patient_id}/analyses", operation_id="analyses_list",
            response_model=list[AnalysisSummary], responses=errors(401, 403, 404, 422))  # fmt: skip
def list_analyses(
    patient_id: uuid.UUID,
    principal: ReadReports,
    session: DbSession,
    status: Annotated[str | None, Query(pattern="^(ok|insufficient|failed)$")] = None,
    limit: Annotated[int, Query(ge=1, le=500)] = 50,
    offset: Annotated[int, Query(ge=0, le=1_000_000)] = 0,
) -> list[AnalysisSummary]:
    """The patient's analyses (current pipeline version), newest first."""
    rows = analyses_service.list_analyses(session=session, principal=principal,
                                          patient_id=patient_id, status=status, limit=limit,
                                          offset=offset)  # fmt: skip
    return [AnalysisSummary.model_validate(a) for a in rows]


@router.get("/patients/{patient_id}/trends", operation_id="trends_get", response_model=TrendOut,
            responses=errors(400, 401, 403, 404, 422))  # fmt: skip
def get_trend(
    patient_id: uuid.UUID,
    principal: ReadReports,
    session: DbSession,
    parameter: Annotated[
        str,
        Query(
            min_length=1,
            max_length=200,
            description=(
                "A key number (walking_speed_m_s, cadence_steps_min, ...) or a dotted "
                "path into the report, e.g. sides.R.statistics.stance_pct.mean"
            ),
        ),
    ],
    since: Annotated[
        dt.datetime | None, Query(description="Recorded at or after (no time zone: UTC)")
    ] = None,
    until: Annotated[
        dt.datetime | None, Query(description="Recorded at or before (no time zone: UTC)")
    ] = None,
) -> Response:
    """One report parameter over time."""
    since, until = (
        t.replace(tzinfo=dt.UTC) if t and t.tzinfo is None else t for t in (since, until)
    )
    points = analyses_service.trend(session=session, principal=principal, patient_id=patient_id,
                                    parameter=parameter, since=since, until=until)  # fmt: skip
    return json_response({"parameter": parameter, "points": points})


_NOT_MODIFIED = {304: {"description": "Not modified: the If-None-Match ETag is current"}}


def _is_current(if_none_match: str | None, etag: str) -> bool:
    """The request's If-None-Match lists ``etag``."""
    return if_none_match is not None and etag in (t.strip() for t in if_none_match.split(","))


@router.get("/analyses/{analysis_id}", operation_id="analyses_get", response_model=AnalysisOut,
            responses={**errors(401, 403, 404, 422), **_NOT_MODIFIED})  # fmt: skip
def get_analysis(
    analysis_id: uuid.UUID,
    principal: ReadReports,
    session: DbSession,
    if_none_match: Annotated[str | None, Header(include_in_schema=False)] = None,
) -> Response:
    """One analysis with its full GaitReport. The answer has an ETag; with a matching
    If-None-Match it is 304 without a body (the read is audited either way)."""
    row = analyses_service.read_report(session=session, principal=principal,
                                       analysis_id=analysis_id)  # fmt: skip
    report = row.pop("report_json")
    body = b"".join((json_bytes(row)[:-1], b',"report":', report.encode(), b"}"))
    etag = f'"{hashlib.sha256(body).hexdigest()[:32]}"'
    headers = {"ETag": etag, "Cache-Control": "private, no-cache"}
    if _is_current(if_none_match, etag):
        return Response(status_code=304, headers=headers)
    return Response(body, media_type="application/json", headers=headers)


@router.post("/analyses/{analysis_id}/corrections", operation_id="analyses_correct",
             response_model=AnalysisOut, status_code=201,
             responses=errors(401, 403, 404, 409, 422))  # fmt: skip
def correct_analysis(
    analysis_id: uuid.UUID, body: CorrectionIn, principal: WriteReports, session: DbSession,
    ctx: Ctx,
) -> AnalysisOut:  # fmt: skip
    """Reject a stride, or move or delete a gait event: the report is recomputed from its
    strides (the angle curves from the stored trajectories) as a new revision; the original
    and every correction (who, when, what) are kept. 409 when the correction does not apply
    (no such stride or event, events out of order)."""
    payload = body.model_dump(exclude={"action"})
    return _out(analyses_service.correct(ctx, session=session, principal=principal,
                                         analysis_id=analysis_id, action=body.action,
                                         payload=payload))  # fmt: skip


@router.get("/analyses/{analysis_id}/corrections", operation_id="analyses_corrections",
            response_model=list[CorrectionOut], responses=errors(401, 403, 404, 422))  # fmt: skip
def list_corrections(
    analysis_id: uuid.UUID, principal: ReadReports, session: DbSession
) -> list[CorrectionOut]:
    """The clinicians' corrections of this analysis, oldest first."""
    a = analyses_service.read_analysis(
        session=session, principal=principal, analysis_id=analysis_id, action="analysis.corrections"
    )
    rows = analyses_service.list_corrections(session=session, analysis=a)
    return [CorrectionOut.model_validate(c) for c in rows]


@router.get("/analyses/{analysis_id}/revisions/{revision}", operation_id="analyses_revision",
            response_model=AnalysisOut, responses=errors(401, 403, 404, 422))  # fmt: skip
def get_revision(
    analysis_id: uuid.UUID, revision: Annotated[int, Path(ge=0, le=100_000)],
    principal: ReadReports, session: DbSession, ctx: Ctx,
) -> AnalysisOut:  # fmt: skip
    """The report at a revision: 0 is the pipeline's original, n after the first n corrections
    (the key numbers of the summary are the current revision's)."""
    a = analyses_service.read_analysis(
        session=session, principal=principal, analysis_id=analysis_id, action="analysis.revision"
    )
    report = analyses_service.report_at_revision(ctx, session=session, analysis=a,
                                                 revision=revision)  # fmt: skip
    return _out(a, report=report, revision=revision)


@router.get("/analyses/{analysis_id}/curves", operation_id="analyses_curves",
            response_model=CurvesOut, responses=errors(401, 403, 404, 422))  # fmt: skip
def get_curves(analysis_id: uuid.UUID, principal: ReadReports, session: DbSession) -> CurvesOut:
    """Mean and SD of each sagittal angle over the gait cycle (0-100 %), per side."""
    a = analyses_service.read_analysis(
        session=session, principal=principal, analysis_id=analysis_id, action="analysis.curves"
    )
    curves = [
        CurveOut(
            side=side,
            angle=angle,
            n_strides=c.get("n_strides", 0),
            mean_deg=c.get("mean_deg"),
            sd_deg=c.get("sd_deg"),
        )
        for side, s in a.report.get("sides", {}).items()
        for angle, c in s.get("curves", {}).items()
    ]
    return CurvesOut(cycle_pct=a.report.get("cycle_pct", []), curves=curves)


@router.get("/analyses/{analysis_id}/trajectories", operation_id="analyses_trajectories",
            response_model=TrajectoriesOut, responses=errors(401, 403, 404, 422))  # fmt: skip
def get_trajectories(
    analysis_id: uuid.UUID,
    principal: ReadReports,
    session: DbSession,
    ctx: Ctx,
    step: Annotated[int, Query(ge=1, le=100, description="Keep every step-th frame")] = 1,
) -> TrajectoriesOut:
    """The labelled 3D marker trajectories the analysis used (mm)."""
    a = analyses_service.read_analysis(
        session=session,
        principal=principal,
        analysis_id=analysis_id,
        action="analysis.trajectories",
    )
    tr = analyses_service.load_trajectories(ctx, a)
    xyz = tr.xyz_mm[::step]
    nested = np.where(np.isfinite(xyz), np.round(xyz, 2), np.nan).tolist()
    nested = [[[None if v != v else v for v in p] for p in f] for f in nested]
    return TrajectoriesOut(marker_names=list(tr.marker_names), t_s=tr.t_s[::step].tolist(),
                           xyz_mm=nested, floor_normal=tr.floor_normal.tolist(),
                           floor_offset_mm=tr.floor_offset_mm)  # fmt: skip


@router.get("/analyses/{analysis_id}/frames/markers", operation_id="analyses_frames_markers",
            response_model=FramesMarkersOut,
            responses={**errors(401, 403, 404, 422), **_NOT_MODIFIED})  # fmt: skip
def get_frames_markers(
    analysis_id: uuid.UUID, principal: ReadReports, session: DbSession, ctx: Ctx,
    if_none_match: Annotated[str | None, Header(include_in_schema=False)] = None,
) -> Response:  # fmt: skip
    """The labelled markers of every trajectory sample in image coordinates (the stored
    trajectories projected with the recording's camera) and the recording frame of each, and
    every recording frame's detected markers (null when not stored for this analysis). A
    reprocess rewrites them, so the answer has an ETag of the stored data and is revalidated;
    a matching If-None-Match is 304 without a body (audited either way)."""
    a = analyses_service.read_analysis(
        session=session,
        principal=principal,
        analysis_id=analysis_id,
        action="analysis.frames_markers",
    )
    recording = session.get_one(Recording, a.recording_id)
    stored = frames_service.stored_markers(ctx, a)
    etag = frames_service.markers_etag(recording.id, stored)
    headers = {"ETag": etag, "Cache-Control": "private, no-cache"}
    if _is_current(if_none_match, etag):
        return Response(status_code=304, headers=headers)
    m = frames_service.sample_markers(frames_service.recording_path(ctx, recording), stored)
    body = FramesMarkersOut(width=m.width, height=m.height, n_frames=m.n_frames,
                            marker_names=list(m.names), frames=m.frames, uv_px=m.uv_px,
                            detected_uv_px=m.detected_uv_px)  # fmt: skip
    return Response(body.model_dump_json(), media_type="application/json", headers=headers)


@router.get(
    "/analyses/{analysis_id}/frames/ir", operation_id="analyses_frames_ir",
    response_class=Response,
    responses={**errors(401, 403, 404, 422), **_NOT_MODIFIED, 200: {
        "content": {"image/png": {}},
        "description": "8-bit IR, log-scaled; the batch's frames stacked top to bottom"}},
)  # fmt: skip
def get_frames_ir(
    analysis_id: uuid.UUID, principal: ReadReports, session: DbSession, ctx: Ctx,
    start: Annotated[int, Query(ge=0, le=10_000_000, description="First frame, from 0")],
    count: Annotated[int, Query(ge=1, le=frames_service.MAX_BATCH_FRAMES)] = (
        frames_service.MAX_BATCH_FRAMES),
    if_none_match: Annotated[str | None, Header(include_in_schema=False)] = None,
) -> Response:  # fmt: skip
    """IR frames start..start+count-1 (fewer at the recording's end) as one PNG of height
    n x image height (8 bit, log1p of the 16-bit IR). A recording never changes, so the answer
    is cacheable and has a strong ETag; a matching If-None-Match is 304 (audited either way)."""
    a = analyses_service.read_analysis(
        session=session, principal=principal, analysis_id=analysis_id, action="analysis.frames_ir"
    )
    recording = session.get_one(Recording, a.recording_id)
    etag = frames_service.ir_batch_etag(recording.id, start, count)
    headers = {"ETag": etag, "Cache-Control": "private, max-age=86400"}
    if _is_current(if_none_match, etag):
        return Response(status_code=304, headers=headers)
    body = frames_service.ir_batch_png(frames_service.recording_path(ctx, recording), start, count)
    return Response(body, media_type="image/png", headers=headers)


@router.get(
    "/analyses/{analysis_id}/export/{fmt}", operation_id="analyses_export",
    responses={**errors(401, 403, 404, 422), 200: {"content": {
        "text/csv": {}, "application/octet-stream": {}, "text/plain": {}}}},
)  # fmt: skip
def export_analysis(
    analysis_id: uuid.UUID, fmt: ExportFormat, principal: ReadReports, session: DbSession,
    ctx: Ctx,
) -> Response:  # fmt: skip
    """Strides as CSV, the report as JSON, labelled trajectories as TRC (OpenSim) or C3D."""
    a = analyses_service.read_analysis(
        session=session,
        principal=principal,
        analysis_id=analysis_id,
        action=f"analysis.export.{fmt}",
    )
    if fmt == "csv":
        body: bytes | str = exports.strides_csv(a.report)
    elif fmt == "json":
        body = json.dumps(a.report)
    elif fmt == "trc":
        body = exports.trc(analyses_service.load_trajectories(ctx, a), f"{a.id}.trc")
    else:
        body = exports.c3d(analyses_service.load_trajectories(ctx, a), a.report)
    headers = {"Content-Disposition": f'attachment; filename="{a.id}.{fmt}"'}
    return Response(content=body, media_type=_MEDIA[fmt], headers=headers)


@router.get("/analyses/{analysis_id}/fhir", operation_id="analyses_fhir",
            responses=errors(401, 403, 404, 422))  # fmt: skip
def export_fhir(
    analysis_id: uuid.UUID, principal: ReadReports, session: DbSession, request: Request
) -> dict:
    """FHIR R4 Bundle of Observations: walking speed, step length, cadence, double support,
    step length asymmetry."""
    a = analyses_service.read_analysis(
        session=session, principal=principal, analysis_id=analysis_id, action="analysis.export.fhir"
    )
    patient = patients_service.get_patient(session=session, clinic_id=principal.clinic_id,
                                           patient_id=a.patient_id)  # fmt: skip
    return exports.fhir_bundle(a, patient, str(request.base_url).rstrip("/") + "/fhir")


@router.get("/patients/{patient_id}/model", operation_id="subject_models_get",
            response_model=SubjectModelOut, responses=errors(401, 403, 404, 422))  # fmt: skip
def get_model(patient_id: uuid.UUID, principal: ReadReports, session: DbSession):
    """The patient's latest subject model."""
    return SubjectModelOut.model_validate(
        analyses_service.read_model(session=session, principal=principal, patient_id=patient_id)
    )


@router.post("/admin/reprocess", operation_id="admin_reprocess", response_model=ReprocessOut,
             status_code=202, responses=errors(401, 403, 404, 413, 422))  # fmt: skip
def reprocess(body: ReprocessIn, principal: Admin, session: DbSession, ctx: Ctx) -> ReprocessOut:
    """Re-run the analysis of the clinic's sessions with the installed pipeline version."""
    version, n = analyses_service.reprocess(
        session=session, ctx=ctx, clinic_id=principal.clinic_id, patient_id=body.patient_id,
        only_outdated=body.only_outdated, actor=principal,
    )  # fmt: skip
    return ReprocessOut(pipeline_version=version, n_jobs=n)


@agent.get("/progress", operation_id="ingest_progress", response_model=ProgressOut,
           responses=errors(401, 422, 429))  # fmt: skip
def agent_progress(
    device: Device, session: DbSession, limit: Annotated[int, Query(ge=1, le=100)] = 20
) -> ProgressOut:
    """The device's patient's own recent results (walking speed, step length), newest first."""
    rows = analyses_service.progress_for_device(session=session, device=device, limit=limit)
    return ProgressOut(items=[
        ProgressItem(recorded_at=a.recorded_at, status=a.status,
                     walking_speed_m_s=a.walking_speed_m_s,
                     step_length_m=None if a.step_length_mm is None else a.step_length_mm / 1000)
        for a in rows
    ])  # fmt: skip
