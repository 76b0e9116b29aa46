from __future__ import annotations

import uuid
from typing import Annotated

from fastapi import APIRouter, Query

from telegait.server.audit import service as audit_service
from telegait.server.audit.schemas import AuditEventOut
from telegait.server.core.deps import Admin, DbSession, TransactionRoute
from telegait.server.core.errors import errors

router = APIRouter(prefix="/api/v1/audit-events", tags=["audit"], route_class=TransactionRoute)


@router.get("", operation_id="audit_list", response_model=list[AuditEventOut],
            responses=errors(401, 403, 422))  # fmt: skip
def list_audit_events(
    principal: Admin,
    session: DbSession,
    patient_id: uuid.UUID | None = None,
    limit: Annotated[int, Query(ge=1, le=500)] = 100,
    offset: Annotated[int, Query(ge=0, le=1_000_000)] = 0,
) -> list[AuditEventOut]:
    """The clinic's audit log, newest first (admins only)."""
    events = audit_service.list_events(
        session=session, clinic_id=principal.clinic_id, patient_id=patient_id, limit=limit,
        offset=offset,
    )  # fmt: skip
    return [AuditEventOut.model_validate(e) for e in events]
