"""Patients and prescriptions, always within the caller's clinic.

An id of another clinic's patient answers 404, exactly like an unknown id, so a user learns
nothing about other clinics (docs/service.md, "Clinic isolation").
"""

from __future__ import annotations

import functools
import uuid
from typing import Any

from sqlalchemy import Integer, String, bindparam, func, literal_column, select, true
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from telegait.server.accounts.models import User
from telegait.server.analyses.models import Analysis
from telegait.server.audit import service as audit_service
from telegait.server.core.db import dict_rows, utcnow
from telegait.server.core.errors import Conflict, Forbidden, NotFound
from telegait.server.core.security import Principal
from telegait.server.patients.models import Patient, PatientNote, Prescription
from telegait.server.patients.schemas import PatientIn, PatientPatch, PrescriptionIn

DEFAULT_PRESCRIPTION = {"sessions_per_week": 3, "passes_per_session": 10}


def get_patient(*, session: Session, clinic_id: uuid.UUID, patient_id: uuid.UUID) -> Patient:
    """The patient if it belongs to ``clinic_id``; NotFound otherwise (never Forbidden)."""
    patient = session.get(Patient, patient_id)
    if patient is None or patient.clinic_id != clinic_id:
        raise NotFound("no such patient")
    return patient


_PATIENT_IN_CLINIC = select(Patient.id).where(
    Patient.id == bindparam("id"), Patient.clinic_id == bindparam("clinic_id")
)


def require_patient(*, session: Session, clinic_id: uuid.UUID, patient_id: uuid.UUID) -> None:
    """NotFound unless the patient belongs to ``clinic_id``: one primary-key probe, no object."""
    if session.scalar(_PATIENT_IN_CLINIC, {"id": patient_id, "clinic_id": clinic_id}) is None:
        raise NotFound("no such patient")


def read_patient(*, session: Session, principal: Principal, patient_id: uuid.UUID) -> Patient:
    patient = get_patient(session=session, clinic_id=principal.clinic_id, patient_id=patient_id)
    audit_service.record(
        session=session,
        actor=principal,
        action="patient.read",
        patient_id=patient.id,
        resource_type="patient",
        resource_id=patient.id,
    )
    return patient


def create_patient(*, session: Session, principal: Principal, data: PatientIn) -> Patient:
    patient = Patient(clinic_id=principal.clinic_id, **data.model_dump())
    try:
        with session.begin_nested():
            session.add(patient)
    except IntegrityError:
        raise Conflict(f"a patient with ref {data.ref!r} exists in this clinic") from None
    audit_service.record(
        session=session,
        actor=principal,
        action="patient.create",
        patient_id=patient.id,
        resource_type="patient",
        resource_id=patient.id,
    )
    return patient


def update_patient(
    *, session: Session, principal: Principal, patient_id: uuid.UUID, data: PatientPatch
) -> Patient:
    patient = get_patient(session=session, clinic_id=principal.clinic_id, patient_id=patient_id)
    changes = data.model_dump(exclude_unset=True)
    for name, value in changes.items():
        setattr(patient, name, value)
    session.flush()
    audit_service.record(session=session, actor=principal, action="patient.update",
                         patient_id=patient.id, resource_type="patient", resource_id=patient.id,
                         detail={"fields": sorted(changes)})  # fmt: skip
    return patient


# LIMIT 1 written as such, not as a bound parameter: a shorter statement (see caseload)
ONE = literal_column("1")

PATIENT_COLUMNS = (Patient.id, Patient.ref, Patient.display_name, Patient.height_mm,
                   Patient.birth_year, Patient.sex, Patient.created_at)  # fmt: skip


def page_subquery(*, search: bool, cte: bool = False) -> Any:
    """One page of the clinic's patients by name (PATIENT_COLUMNS) with ``total``, the number
    of the clinic's patients matching the search (a window over them, computed before the page
    is cut: no separate count query). A CTE with ``cte`` (for a query using it more than once).

    Built from bound parameters (:func:`page_params`), so a statement using it can be built
    once and reused: building a large statement costs more CPU than executing it.
    """
    where = [Patient.clinic_id == bindparam("clinic_id")]
    if search:
        pattern = bindparam("pattern", type_=String)
        where.append(func.lower(Patient.display_name).like(pattern)
                     | func.lower(Patient.ref).like(pattern))  # fmt: skip
    page = (
        select(*PATIENT_COLUMNS, func.count().over().label("total")).where(*where)
        .order_by(Patient.display_name, Patient.id)
        .limit(bindparam("limit", type_=Integer)).offset(bindparam("offset", type_=Integer))
    )  # fmt: skip
    return page.cte("page") if cte else page.subquery("page")


def page_params(*, clinic_id: uuid.UUID, q: str | None, limit: int, offset: int) -> dict:
    """The parameters of :func:`page_subquery` (``search=bool(q)``)."""
    params: dict[str, Any] = {"clinic_id": clinic_id, "limit": limit, "offset": offset}
    if q:
        params["pattern"] = f"%{q.lower()}%"
    return params


def latest_columns(page: Any) -> tuple[Any, ...]:
    """Per patient of ``page``: the number of current analyses, the last one's time and
    walking speed (``n_sessions``, ``last_session_at``, ``last_walking_speed_m_s``).

    Correlated subqueries answered by the (patient_id, current, recorded_at) index, evaluated
    for the page's rows only (the page is cut first): no list of ids sent back, no sort or
    window over all analyses. ``current = true`` (not ``IS TRUE``) lets the index answer it.
    """
    mine = (Analysis.patient_id == page.c.id, Analysis.current == true())
    last = select(Analysis.walking_speed_m_s).where(*mine)
    last = last.order_by(Analysis.recorded_at.desc(), Analysis.id).limit(ONE)
    return (
        select(func.count()).where(*mine).scalar_subquery().label("n_sessions"),
        select(func.max(Analysis.recorded_at)).where(*mine).scalar_subquery()
        .label("last_session_at"),
        last.scalar_subquery().label("last_walking_speed_m_s"),
    )  # fmt: skip


@functools.cache
def _total_statement(search: bool) -> Any:
    return select(page_subquery(search=search).c.total)


def page_total(session: Session, rows: list[dict[str, Any]], params: dict) -> int:
    """The ``total`` of a page's rows; counted apart only for a page past the end (no rows)."""
    if rows:
        return rows[0]["total"]
    if params["offset"] == 0:
        return 0
    counted = {**params, "limit": 1, "offset": 0}
    return session.scalar(_total_statement("pattern" in params), counted) or 0


@functools.cache
def _list_statement(search: bool) -> Any:
    page = page_subquery(search=search)
    return select(*page.c, *latest_columns(page)).order_by(page.c.display_name, page.c.id)


def list_patients(
    *, session: Session, principal: Principal, q: str | None, limit: int, offset: int
) -> tuple[list[dict[str, Any]], int]:
    """Patients with their session count, last session time and last walking speed, in one
    query (with the total), as dicts of PatientSummary's fields.

    A Core execution on the session's connection (no ORM result handling: nothing of this
    request is pending to be flushed first)."""
    params = page_params(clinic_id=principal.clinic_id, q=q, limit=limit, offset=offset)
    rows = dict_rows(session.connection().execute(_list_statement(bool(q)), params))
    total = page_total(session, rows, params)
    for row in rows:
        del row["total"]
    audit_service.record(session=session, actor=principal, action="patient.list",
                         detail={"n": len(rows), "offset": offset})  # fmt: skip
    return rows, total


def get_prescription(*, session: Session, patient_id: uuid.UUID) -> Prescription:
    """The patient's prescription (the default one until a clinician sets it)."""
    rx = session.scalar(select(Prescription).where(Prescription.patient_id == patient_id))
    if rx is None:
        rx = Prescription(patient_id=patient_id, updated_at=utcnow(), **DEFAULT_PRESCRIPTION)
    return rx


def set_prescription(
    *, session: Session, principal: Principal, patient_id: uuid.UUID, data: PrescriptionIn
) -> Prescription:
    get_patient(session=session, clinic_id=principal.clinic_id, patient_id=patient_id)
    rx = session.scalar(select(Prescription).where(Prescription.patient_id == patient_id))
    if rx is None:
        rx = Prescription(patient_id=patient_id, **data.model_dump())
        session.add(rx)
    else:
        rx.sessions_per_week, rx.passes_per_session = (
            data.sessions_per_week,
            data.passes_per_session,
        )
    rx.updated_by = principal.id if principal.kind == "user" else None
    rx.updated_at = utcnow()
    session.flush()
    audit_service.record(session=session, actor=principal, action="prescription.update",
                         patient_id=patient_id, resource_type="prescription",
                         detail=data.model_dump())  # fmt: skip
    return rx


def list_notes(
    *, session: Session, principal: Principal, patient_id: uuid.UUID, limit: int, offset: int
) -> list[Any]:
    """The patient's notes with their author's name, newest first, audited."""
    get_patient(session=session, clinic_id=principal.clinic_id, patient_id=patient_id)
    rows = session.execute(
        select(PatientNote.id, PatientNote.patient_id, PatientNote.author_id,
               User.name.label("author_name"), PatientNote.created_at, PatientNote.text)
        .join(User, User.id == PatientNote.author_id)
        .where(PatientNote.patient_id == patient_id)
        .order_by(PatientNote.created_at.desc(), PatientNote.id).limit(limit).offset(offset)
    ).all()  # fmt: skip
    audit_service.record(session=session, actor=principal, action="note.list",
                         patient_id=patient_id, detail={"n": len(rows)})  # fmt: skip
    return rows


def add_note(
    *, session: Session, principal: Principal, patient_id: uuid.UUID, text: str
) -> tuple[PatientNote, str]:
    """A clinician's note (an API key has no author: 403), audited; (note, author name)."""
    if principal.kind != "user":
        raise Forbidden("notes are written by a clinician, not an API key")
    get_patient(session=session, clinic_id=principal.clinic_id, patient_id=patient_id)
    note = PatientNote(patient_id=patient_id, author_id=principal.id, text=text)
    session.add(note)
    session.flush()
    audit_service.record(session=session, actor=principal, action="note.create",
                         patient_id=patient_id, resource_type="patient_note",
                         resource_id=note.id)  # fmt: skip
    return note, session.get_one(User, principal.id).name
