from __future__ import annotations

import uuid
from typing import Annotated

from fastapi import APIRouter, Query, Response

from telegait.server.accounts.schemas import NO_NUL_PATTERN
from telegait.server.audit import service as audit_service
from telegait.server.core.deps import DbSession, ReadPatients, TransactionRoute, WritePatients
from telegait.server.core.errors import errors
from telegait.server.core.responses import json_response
from telegait.server.patients import caseload as caseload_service
from telegait.server.patients import service as patients_service
from telegait.server.patients.schemas import (
    CaseloadPage,
    NoteIn,
    NoteOut,
    PatientIn,
    PatientOut,
    PatientPage,
    PatientPatch,
    PrescriptionIn,
    PrescriptionOut,
)

router = APIRouter(prefix="/api/v1/patients", tags=["patients"], route_class=TransactionRoute)
# No NUL characters: no database stores them in text.
Search = Annotated[
    str | None, Query(max_length=100, pattern=NO_NUL_PATTERN, description="Name or ref contains")
]
TrendSessions = Annotated[int, Query(ge=2, le=caseload_service.TREND_MAX_N,
                                     description="Sessions in the speed slope")]  # fmt: skip


@router.get("", operation_id="patients_list", response_model=PatientPage,
            responses=errors(401, 403, 422))  # fmt: skip
def list_patients(
    principal: ReadPatients,
    session: DbSession,
    q: Search = None,
    limit: Annotated[int, Query(ge=1, le=500)] = 50,
    offset: Annotated[int, Query(ge=0, le=1_000_000)] = 0,
) -> Response:
    """The clinic's patients with their latest session, paginated."""
    rows, total = patients_service.list_patients(
        session=session, principal=principal, q=q, limit=limit, offset=offset
    )
    return json_response({"items": rows, "total": total, "limit": limit, "offset": offset})


@router.get("/summary", operation_id="patients_summary", response_model=CaseloadPage,
            responses=errors(401, 403, 422))  # fmt: skip
def caseload_summary(
    principal: ReadPatients,
    session: DbSession,
    q: Search = None,
    limit: Annotated[int, Query(ge=1, le=500)] = 50,
    offset: Annotated[int, Query(ge=0, le=1_000_000)] = 0,
    trend_sessions: TrendSessions = caseload_service.DEFAULT_TREND_N,
) -> Response:  # fmt: skip
    """The caseload in one request: per patient the last session (also a failed one), the last
    walking speed and its trend, sessions against the prescription, and the flags."""
    items, total = caseload_service.caseload(session=session, principal=principal, q=q,
                                             limit=limit, offset=offset,
                                             trend_sessions=trend_sessions)  # fmt: skip
    page = {"items": items, "total": total, "limit": limit, "offset": offset,
            "adherence_days": caseload_service.ADHERENCE_DAYS}  # fmt: skip
    return json_response(page)


@router.post("", operation_id="patients_create", response_model=PatientOut, status_code=201,
             responses=errors(401, 403, 409, 413, 422))  # fmt: skip
def create_patient(body: PatientIn, principal: WritePatients, session: DbSession) -> PatientOut:
    """Add a patient to the clinic."""
    patient = patients_service.create_patient(session=session, principal=principal, data=body)
    return PatientOut.model_validate(patient)


@router.get("/{patient_id}", operation_id="patients_get", response_model=PatientOut,
            responses=errors(401, 403, 404, 422))  # fmt: skip
def get_patient(patient_id: uuid.UUID, principal: ReadPatients, session: DbSession) -> PatientOut:
    """One patient."""
    patient = patients_service.read_patient(
        session=session, principal=principal, patient_id=patient_id
    )
    return PatientOut.model_validate(patient)


@router.patch("/{patient_id}", operation_id="patients_update", response_model=PatientOut,
              responses=errors(401, 403, 404, 413, 422))  # fmt: skip
def update_patient(
    patient_id: uuid.UUID, body: PatientPatch, principal: WritePatients, session: DbSession
) -> PatientOut:
    """Change a patient's details."""
    patient = patients_service.update_patient(
        session=session, principal=principal, patient_id=patient_id, data=body
    )
    return PatientOut.model_validate(patient)


@router.get("/{patient_id}/prescription", operation_id="prescriptions_get",
            response_model=PrescriptionOut, responses=errors(401, 403, 404, 422))  # fmt: skip
def get_prescription(
    patient_id: uuid.UUID, principal: ReadPatients, session: DbSession
) -> PrescriptionOut:
    """How many sessions per week and walking passes per session the patient is asked for."""
    patients_service.get_patient(session=session, clinic_id=principal.clinic_id,
                                 patient_id=patient_id)  # fmt: skip
    audit_service.record(session=session, actor=principal, action="prescription.read",
                         patient_id=patient_id)  # fmt: skip
    rx = patients_service.get_prescription(session=session, patient_id=patient_id)
    return PrescriptionOut.model_validate(rx)


@router.put("/{patient_id}/prescription", operation_id="prescriptions_set",
            response_model=PrescriptionOut, responses=errors(401, 403, 404, 413, 422))  # fmt: skip
def set_prescription(
    patient_id: uuid.UUID, body: PrescriptionIn, principal: WritePatients, session: DbSession
) -> PrescriptionOut:
    """Set the patient's prescription; the agent reads it at its next contact."""
    rx = patients_service.set_prescription(
        session=session, principal=principal, patient_id=patient_id, data=body
    )
    return PrescriptionOut.model_validate(rx)


@router.get("/{patient_id}/notes", operation_id="notes_list", response_model=list[NoteOut],
            responses=errors(401, 403, 404, 422))  # fmt: skip
def list_notes(
    patient_id: uuid.UUID,
    principal: ReadPatients,
    session: DbSession,
    limit: Annotated[int, Query(ge=1, le=500)] = 100,
    offset: Annotated[int, Query(ge=0, le=1_000_000)] = 0,
) -> list[NoteOut]:
    """The clinicians' notes on the patient, newest first."""
    rows = patients_service.list_notes(
        session=session, principal=principal, patient_id=patient_id, limit=limit, offset=offset
    )
    return [NoteOut.model_validate(r) for r in rows]


@router.post("/{patient_id}/notes", operation_id="notes_create", response_model=NoteOut,
             status_code=201, responses=errors(401, 403, 404, 413, 422))  # fmt: skip
def add_note(
    patient_id: uuid.UUID, body: NoteIn, principal: WritePatients, session: DbSession
) -> NoteOut:
    """Add a note (a clinician's, with their name and the time); notes are never edited."""
    note, author = patients_service.add_note(session=session, principal=principal,
                                             patient_id=patient_id, text=body.text)  # fmt: skip
    return NoteOut(id=note.id, patient_id=note.patient_id, author_id=note.author_id,
                   author_name=author, created_at=note.created_at, text=note.text)  # fmt: skip
