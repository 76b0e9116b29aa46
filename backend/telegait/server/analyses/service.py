"""Analyses: store a pipeline result (idempotent per recording and version), read reports."""

from __future__ import annotations

import functools
import uuid
from pathlib import Path
from typing import Any

import numpy as np
from sqlalchemy import (
    ColumnElement,
    Float,
    Text,
    and_,
    bindparam,
    case,
    cast,
    func,
    select,
    true,
    update,
)
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from telegait.server.accounts.models import User
from telegait.server.analyses import corrections
from telegait.server.analyses.gait_pipeline import failed_report
from telegait.server.analyses.models import Analysis, Correction, SubjectModel
from telegait.server.analyses.pipeline import (
    AnalysisResult,
    FrameDetections,
    Pipeline,
    detections_from_npz,
    detections_to_npz,
    load_pipeline,
    trajectories_from_npz,
    trajectories_to_npz,
)
from telegait.server.analyses.schemas import AnalysisSummary
from telegait.server.audit import service as audit_service
from telegait.server.core.context import ServerContext
from telegait.server.core.db import UTCDateTime, dict_rows
from telegait.server.core.errors import BadRequest, Conflict, Forbidden, NotFound
from telegait.server.core.security import DevicePrincipal, Principal
from telegait.server.patients import service as patients_service
from telegait.server.patients.models import Patient
from telegait.server.recordings.models import Recording, Scene

SUMMARY_FIELDS = tuple(AnalysisSummary.model_fields)
KEY_COLUMNS = (
    "walking_speed_m_s", "cadence_steps_min", "step_length_mm", "stride_length_mm",
    "double_support_pct", "step_length_si_pct", "gps_deg", "n_strides_used",
)  # fmt: skip


def _mean(stat: dict | None) -> float | None:
    return None if not stat else stat.get("mean")


def _side_mean(report: dict, name: str) -> float | None:
    values = [
        _mean(side.get("statistics", {}).get(name)) for side in report.get("sides", {}).values()
    ]
    values = [v for v in values if v is not None]
    return float(np.mean(values)) if values else None


def key_numbers(report: dict[str, Any]) -> dict[str, Any]:
    """The report's headline numbers, stored as columns for trends and filters."""
    return {
        "walking_speed_m_s": _mean(report.get("walking_speed_m_s")),
        "cadence_steps_min": _mean(report.get("cadence_steps_min")),
        "step_length_mm": _side_mean(report, "step_length_mm"),
        "stride_length_mm": _side_mean(report, "stride_length_mm"),
        "double_support_pct": _side_mean(report, "double_support_pct"),
        "step_length_si_pct": (report.get("symmetry_index_pct") or {}).get("step_length_mm"),
        "gps_deg": report.get("gps_deg"),
        "n_strides_used": sum(s.get("n_strides_used", 0) for s in report.get("sides", {}).values()),
    }


def latest_model(*, session: Session, patient_id: uuid.UUID) -> SubjectModel | None:
    return session.scalar(
        select(SubjectModel).where(SubjectModel.patient_id == patient_id)
        .order_by(SubjectModel.version.desc())
    )  # fmt: skip


def analyse(
    ctx: ServerContext, *, session: Session, recording: Recording, path: Path,
    pipeline: Pipeline, scene: Scene | None, force: bool = False,
) -> Analysis:  # fmt: skip
    """Run the pipeline on a recording unless its analysis for this version exists.

    A scene whose calibration failed gives a failed report with the calibration's reason.
    """
    version = pipeline.version
    existing = session.scalar(
        select(Analysis).where(Analysis.recording_id == recording.id,
                               Analysis.pipeline_version == version)
    )  # fmt: skip
    if existing is not None and not force:
        return existing
    model = latest_model(session=session, patient_id=recording.patient_id)
    if scene is not None and scene.calibration is None:
        reason = (f"the home's scene calibration failed ({scene.calibration_error}); "
                  "record the calibration again")  # fmt: skip
        result = AnalysisResult(failed_report(reason), None, None)
    else:
        result = AnalysisResult.of(pipeline.analyse(
            path, scene.calibration if scene else None, model.data if model else None
        ))  # fmt: skip
    report, new_model = result.report, result.model
    report_json = report.model_dump(mode="json")
    analysis = existing or Analysis(
        id=uuid.uuid4(),
        recording_id=recording.id,
        patient_id=recording.patient_id,
        pipeline_version=version,
    )
    analysis.recorded_at = recording.recorded_at or recording.created_at
    analysis.status = report.status
    analysis.report, analysis.original_report, analysis.revision = report_json, None, 0
    for name, value in key_numbers(report_json).items():
        setattr(analysis, name, value)
    if result.trajectories is not None:
        analysis.trajectories_blob_key = f"analyses/{analysis.id}/trajectories.npz"
        ctx.blobs.put_bytes(
            analysis.trajectories_blob_key, trajectories_to_npz(result.trajectories)
        )
    # A re-analysis without detections must not leave the previous run's in place.
    analysis.detections_blob_key = None
    if result.detections is not None:
        analysis.detections_blob_key = f"analyses/{analysis.id}/detections.npz"
        ctx.blobs.put_bytes(analysis.detections_blob_key, detections_to_npz(result.detections))
    # the patient's speed summary (caseload) follows these writes by trigger, in this transaction
    session.execute(
        update(Analysis).where(Analysis.recording_id == recording.id,
                               Analysis.pipeline_version != version).values(current=False)
    )  # fmt: skip
    analysis.current = True
    try:
        with session.begin_nested():
            session.add(analysis)
    except IntegrityError:  # another worker stored it first: keep that one
        return session.scalar(
            select(Analysis).where(
                Analysis.recording_id == recording.id, Analysis.pipeline_version == version
            )
        )
    if new_model is not None:
        _store_model(session, recording.patient_id, new_model, analysis.id)
    session.flush()
    return analysis


def _store_model(session: Session, patient_id: uuid.UUID, data: dict[str, Any],
                 analysis_id: uuid.UUID) -> None:  # fmt: skip
    """Add ``data`` as the patient's next subject model version unless it is the latest.

    Sessions of one patient may be analysed in parallel (an agent's backlog, several workers):
    each read the latest model when it started, so the version is taken after the patient's
    row is locked (released at commit) and the latest re-read, never from that first read; a
    model merged from an older version than the latest is still the session's, stored on top.
    """
    session.execute(select(Patient.id).where(Patient.id == patient_id)
                    .with_for_update(key_share=True))  # fmt: skip
    latest = latest_model(session=session, patient_id=patient_id)
    if latest is not None and latest.data == data:
        return
    session.add(SubjectModel(patient_id=patient_id, version=latest.version + 1 if latest else 1,
                             data=data, analysis_id=analysis_id))  # fmt: skip


def current_for_recordings(*, session: Session, ids: list[uuid.UUID]) -> dict[uuid.UUID, Analysis]:
    if not ids:
        return {}
    rows = session.scalars(
        select(Analysis).where(Analysis.recording_id.in_(ids), Analysis.current.is_(True))
    )
    return {a.recording_id: a for a in rows}


def _in_clinic(analysis: Analysis | None, *, session: Session, principal: Principal) -> Analysis:
    """The analysis if its patient is in the caller's clinic; else the NotFound of an unknown
    id, word for word (another clinic's analysis must not be told apart from none)."""
    if analysis is not None:
        try:
            patients_service.require_patient(session=session, clinic_id=principal.clinic_id,
                                             patient_id=analysis.patient_id)  # fmt: skip
            return analysis
        except NotFound:
            pass
    raise NotFound("no such analysis")


def read_analysis(
    *, session: Session, principal: Principal, analysis_id: uuid.UUID, action: str
) -> Analysis:
    """The analysis if its patient is in the caller's clinic (404 otherwise), audited."""
    analysis = _in_clinic(session.get(Analysis, analysis_id), session=session, principal=principal)
    audit_service.record(session=session, actor=principal, action=action,
                         patient_id=analysis.patient_id, resource_type="analysis",
                         resource_id=analysis.id)  # fmt: skip
    return analysis


_REPORT = (
    select(*(getattr(Analysis, name) for name in SUMMARY_FIELDS),
           (Analysis.revision > 0).label("corrected"), Analysis.revision,
           cast(Analysis.report, Text).label("report_json"))
    .join(Patient, Patient.id == Analysis.patient_id)
    .where(Analysis.id == bindparam("analysis_id"), Patient.clinic_id == bindparam("clinic_id"))
)  # fmt: skip


def read_report(
    *, session: Session, principal: Principal, analysis_id: uuid.UUID
) -> dict[str, Any]:
    """The analysis' AnalysisHead fields and its stored report as JSON text (``report_json``),
    in one query that also checks the clinic (404 otherwise), audited as ``analysis.read``.

    The report is served as the database holds it: it was validated as a GaitReport when it
    was stored, so it is neither parsed nor re-validated on every read.
    """
    rows = dict_rows(session.connection().execute(  # Core: no ORM result handling
        _REPORT, {"analysis_id": analysis_id, "clinic_id": principal.clinic_id}
    ))  # fmt: skip
    if not rows:
        raise NotFound("no such analysis")
    row = rows[0]
    audit_service.record(session=session, actor=principal, action="analysis.read",
                         patient_id=row["patient_id"], resource_type="analysis",
                         resource_id=row["id"])  # fmt: skip
    return row


def list_analyses(
    *, session: Session, principal: Principal, patient_id: uuid.UUID, status: str | None,
    limit: int, offset: int,
) -> list[Any]:  # fmt: skip
    patients_service.require_patient(session=session, clinic_id=principal.clinic_id,
                                     patient_id=patient_id)  # fmt: skip
    q = select(*(getattr(Analysis, name) for name in SUMMARY_FIELDS)).where(
        Analysis.patient_id == patient_id, Analysis.current.is_(True)
    )  # the summary columns only: a report is tens of kB
    if status:
        q = q.where(Analysis.status == status)
    q = q.order_by(Analysis.recorded_at.desc(), Analysis.id).limit(limit).offset(offset)
    rows = list(session.execute(q))
    audit_service.record(session=session, actor=principal, action="analysis.list",
                         patient_id=patient_id, detail={"n": len(rows)})  # fmt: skip
    return rows


def progress_for_device(*, session: Session, device: DevicePrincipal, limit: int) -> list[Analysis]:
    """The device's own patient's latest analyses (the agent's progress screen), audited."""
    rows = list(session.scalars(
        select(Analysis).where(Analysis.patient_id == device.patient_id,
                               Analysis.current.is_(True))
        .order_by(Analysis.recorded_at.desc(), Analysis.id).limit(limit)
    ))  # fmt: skip
    audit_service.record(session=session, actor=device, action="analysis.progress",
                         patient_id=device.patient_id, detail={"n": len(rows)})  # fmt: skip
    return rows


def _set_report(analysis: Analysis, report: dict[str, Any]) -> None:
    analysis.report, analysis.status = report, report["status"]
    for name, value in key_numbers(report).items():
        setattr(analysis, name, value)


def _with_angle_cycles(ctx: ServerContext, analysis: Analysis, report: dict[str, Any]) -> dict:
    """``report`` with its angle curves, ROM and GPS recomputed from its strides on the stored
    trajectories (loaded once); unchanged when the analysis has none."""
    if analysis.trajectories_blob_key is None:
        return report
    prepared = corrections.prepared_trajectories(load_trajectories(ctx, analysis), report)
    return corrections.recompute_angle_cycles(report, prepared)


def correct(
    ctx: ServerContext, *, session: Session, principal: Principal, analysis_id: uuid.UUID,
    action: str, payload: dict[str, Any],
) -> Analysis:  # fmt: skip
    """Apply a clinician's correction: the original report is kept, the corrected one becomes
    the next revision (its angle curves recomputed from the stored trajectories), the
    correction is recorded (who, when, what) and audited."""
    if principal.kind != "user":
        raise Forbidden("corrections are made by a clinician, not an API key")
    analysis = _in_clinic(session.get(Analysis, analysis_id, with_for_update=True),
                          session=session, principal=principal)  # fmt: skip
    try:
        report = corrections.apply(analysis.report, action, payload)
    except corrections.CorrectionError as exc:
        raise Conflict(str(exc)) from None
    report = _with_angle_cycles(ctx, analysis, report)
    if analysis.original_report is None:
        analysis.original_report = analysis.report
    _set_report(analysis, report)
    analysis.revision += 1
    session.add(Correction(analysis_id=analysis.id, user_id=principal.id, action=action,
                           payload=payload, revision=analysis.revision))  # fmt: skip
    audit_service.record(session=session, actor=principal, action=f"analysis.correct.{action}",
                         patient_id=analysis.patient_id, resource_type="analysis",
                         resource_id=analysis.id, detail=payload)  # fmt: skip
    session.flush()
    return analysis


def list_corrections(*, session: Session, analysis: Analysis) -> list[Any]:
    """The analysis's corrections, oldest first, each with its clinician's name."""
    return list(session.execute(
        select(Correction.id, Correction.analysis_id, Correction.user_id,
               User.name.label("user_name"), Correction.created_at, Correction.action,
               Correction.payload, Correction.revision)
        .join(User, User.id == Correction.user_id)
        .where(Correction.analysis_id == analysis.id).order_by(Correction.revision)
    ).all())  # fmt: skip


def report_at_revision(
    ctx: ServerContext, *, session: Session, analysis: Analysis, revision: int
) -> dict[str, Any]:
    """The report after the first ``revision`` corrections (0: the pipeline's), replayed; the
    angle curves depend on the strides alone, so they are recomputed once, at the end."""
    if not 0 <= revision <= analysis.revision:
        raise NotFound(f"no revision {revision}: the analysis has 0..{analysis.revision}")
    if revision == analysis.revision:
        return analysis.report
    report = analysis.original_report or analysis.report
    if revision == 0:
        return report
    for c in list_corrections(session=session, analysis=analysis)[:revision]:
        report = corrections.apply(report, c.action, c.payload)
    return _with_angle_cycles(ctx, analysis, report)


def _report_value(parameter: str, dialect: str) -> ColumnElement[Any]:
    """A dotted report path as a number in SQL (NULL when absent or not a number).

    The database extracts it (``#>`` on PostgreSQL, ``json_extract`` on SQLite), so a trend
    never loads whole reports into the API process.
    """
    keys = parameter.split(".")
    if dialect == "sqlite":
        path = "$" + "".join(f"[{k}]" if k.isdigit() else f".{k}" for k in keys)
        is_number = func.json_type(Analysis.report, path).in_(("integer", "real"))
        return case((is_number, func.json_extract(Analysis.report, path)), else_=None)
    node = Analysis.report[tuple(int(k) if k.isdigit() else k for k in keys)]
    is_number = func.json_typeof(node) == "number"
    return case((is_number, cast(node.as_string(), Float)), else_=None)


@functools.lru_cache(maxsize=256)  # bounded: report paths come from the request
def _trend_statement(parameter: str, dialect: str, since: bool, until: bool) -> Any:
    """The trend's one query: the patient, if in the clinic, outer-joined to its current
    analyses (so no row means no such patient, one row of nulls no analysis). Built once per
    parameter and bounds: building a statement costs more CPU than running it."""
    a = Analysis
    on = [a.patient_id == Patient.id, a.current == true()]
    if since:
        on.append(a.recorded_at >= bindparam("since", type_=UTCDateTime))
    if until:
        on.append(a.recorded_at < bindparam("until", type_=UTCDateTime))
    value = getattr(a, parameter) if parameter in KEY_COLUMNS else _report_value(parameter, dialect)
    return (
        select(a.id.label("analysis_id"), a.recorded_at, a.status, value.label("value"))
        .select_from(Patient).outerjoin(a, and_(*on))
        .where(Patient.id == bindparam("patient_id"), Patient.clinic_id == bindparam("clinic_id"))
        .order_by(a.recorded_at, a.id)
    )  # fmt: skip


def trend(
    *, session: Session, principal: Principal, patient_id: uuid.UUID, parameter: str,
    since: Any, until: Any,
) -> list[dict[str, Any]]:  # fmt: skip
    """Values of ``parameter`` over time: a key column, or a dotted path into the report; as
    TrendPoint dicts (``analysis_id``, ``recorded_at``, ``status``, ``value``), in one query
    that also checks the patient's clinic (404 otherwise)."""
    if parameter not in KEY_COLUMNS and not all(
        part.replace("_", "").isalnum() for part in parameter.split(".")
    ):
        raise BadRequest(f"parameter {parameter!r} is neither a key number nor a report path")
    connection = session.connection()  # Core: no ORM result handling
    statement = _trend_statement(parameter, connection.dialect.name, since is not None,
                                 until is not None)  # fmt: skip
    rows = dict_rows(connection.execute(statement, {
        "patient_id": patient_id, "clinic_id": principal.clinic_id, "since": since,
        "until": until,
    }))  # fmt: skip
    if not rows:
        raise NotFound("no such patient")
    if rows[0]["analysis_id"] is None:  # the patient's row alone: no analysis
        rows = []
    for row in rows:  # a number of any kind (an int column, SQLite's json_extract) as a float
        if row["value"] is not None:
            row["value"] = float(row["value"])
    audit_service.record(session=session, actor=principal, action="analysis.trend",
                         patient_id=patient_id, detail={"parameter": parameter})  # fmt: skip
    return rows


def load_trajectories(ctx: ServerContext, analysis: Analysis):
    if analysis.trajectories_blob_key is None:
        raise NotFound("this analysis has no stored trajectories")
    return trajectories_from_npz(ctx.blobs.get_bytes(analysis.trajectories_blob_key))


def load_detections(ctx: ServerContext, analysis: Analysis) -> FrameDetections | None:
    """Every frame's detections, None when the analysis has none stored (made before they
    were, or by a pipeline that does not give them)."""
    if analysis.detections_blob_key is None:
        return None
    return detections_from_npz(ctx.blobs.get_bytes(analysis.detections_blob_key))


def read_model(*, session: Session, principal: Principal, patient_id: uuid.UUID) -> SubjectModel:
    patients_service.get_patient(session=session, clinic_id=principal.clinic_id,
                                 patient_id=patient_id)  # fmt: skip
    model = latest_model(session=session, patient_id=patient_id)
    if model is None:
        raise NotFound("the patient has no subject model yet")
    audit_service.record(session=session, actor=principal, action="model.read",
                         patient_id=patient_id, resource_type="subject_model",
                         resource_id=model.id)  # fmt: skip
    return model


def reprocess(
    *, session: Session, ctx: ServerContext, clinic_id: uuid.UUID | None,
    patient_id: uuid.UUID | None, only_outdated: bool, actor: Principal | None,
) -> tuple[str, int]:  # fmt: skip
    """Queue ``recordings.process`` (forced) for sessions needing the installed pipeline."""
    from telegait.server.jobs import service as jobs_service

    version = load_pipeline(ctx.config.pipeline).version
    if patient_id is not None and clinic_id is not None:
        patients_service.get_patient(session=session, clinic_id=clinic_id, patient_id=patient_id)
    q = (
        select(Recording)
        .join(Patient, Patient.id == Recording.patient_id)
        .where(Recording.kind == "session", Recording.state == "complete")
    )
    if clinic_id is not None:
        q = q.where(Patient.clinic_id == clinic_id)
    if patient_id is not None:
        q = q.where(Recording.patient_id == patient_id)
    if only_outdated:
        done = select(Analysis.recording_id).where(Analysis.pipeline_version == version)
        q = q.where(Recording.id.not_in(done))
    n = 0
    for rec in session.scalars(q):
        jobs_service.create_job(session=session, queue=ctx.queue, kind="recordings.process",
                                recording_id=rec.id, args={"force": not only_outdated},
                                max_attempts=ctx.config.settings.job_max_attempts)  # fmt: skip
        n += 1
    audit_service.record(session=session, actor=actor, action="analysis.reprocess",
                         detail={"n": n, "version": version})  # fmt: skip
    return version, n
