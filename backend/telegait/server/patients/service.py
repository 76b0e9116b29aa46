"""Patients and prescriptions, always within the caller's clinic.

An id of another clinic's patient answers 404, exactly like an unknown id, so a user learns
nothing about other clinics (docs/service.md, "Clinic isolation").
"""

from __future__ import annotations

import uuid

from sqlalchemy import func, select
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from telegait.server.analyses.models import Analysis
from telegait.server.audit import service as audit_service
from telegait.server.core.db import utcnow
from telegait.server.core.errors import Conflict, NotFound
from telegait.server.core.security import Principal
from telegait.server.patients.models import Patient, Prescription
from telegait.server.patients.schemas import PatientIn, PatientPatch, PrescriptionIn

DEFAULT_PRESCRIPTION = {"sessions_per_week": 3, "passes_per_session": 10}


def get_patient(*, session: Session, clinic_id: uuid.UUID, patient_id: uuid.UUID) -> Patient:
    """The patient if it belongs to ``clinic_id``; NotFound otherwise (never Forbidden)."""
    patient = session.get(Patient, patient_id)
    if patient is None or patient.clinic_id != clinic_id:
        raise NotFound("no such patient")
    return patient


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


def list_patients(
    *, session: Session, principal: Principal, q: str | None, limit: int, offset: int
) -> tuple[list[tuple[Patient, int, object, float | None]], int]:
    """Patients with their session count, last session time and last walking speed."""
    where = [Patient.clinic_id == principal.clinic_id]
    if q:
        pattern = f"%{q.lower()}%"
        where.append(func.lower(Patient.display_name).like(pattern)
                     | func.lower(Patient.ref).like(pattern))  # fmt: skip
    total = session.scalar(select(func.count()).select_from(Patient).where(*where)) or 0
    stats = (
        select(Analysis.patient_id, func.count().label("n"),
               func.max(Analysis.recorded_at).label("last"))
        .where(Analysis.current.is_(True))
        .group_by(Analysis.patient_id)
        .subquery()
    )  # fmt: skip
    rows = session.execute(
        select(Patient, stats.c.n, stats.c.last)
        .outerjoin(stats, stats.c.patient_id == Patient.id)
        .where(*where)
        .order_by(Patient.display_name, Patient.id)
        .limit(limit)
        .offset(offset)
    ).all()
    last_speed: dict[uuid.UUID, float | None] = {}
    wanted = [(p.id, last) for p, _, last in rows if last is not None]
    if wanted:
        ids = [pid for pid, _ in wanted]
        for pid, recorded_at, speed in session.execute(
            select(Analysis.patient_id, Analysis.recorded_at, Analysis.walking_speed_m_s).where(
                Analysis.patient_id.in_(ids),
                Analysis.current.is_(True),
                Analysis.recorded_at.in_([last for _, last in wanted]),
            )
        ):
            if dict(wanted).get(pid) == recorded_at:
                last_speed[pid] = speed
    audit_service.record(session=session, actor=principal, action="patient.list",
                         detail={"n": len(rows), "offset": offset})  # fmt: skip
    return [(p, n or 0, last, last_speed.get(p.id)) for p, n, last in rows], total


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
