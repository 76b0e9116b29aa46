from __future__ import annotations

import uuid

from fastapi import APIRouter, Request

from telegait.server.core.deps import Ctx, DbSession, ReadPatients, TransactionRoute, WriteDevices
from telegait.server.core.errors import errors
from telegait.server.devices import service as devices_service
from telegait.server.devices.schemas import DeviceOut, PairIn, PairingCodeOut, PairOut

router = APIRouter(prefix="/api/v1", tags=["devices"], route_class=TransactionRoute)


@router.post("/patients/{patient_id}/pairing-codes", operation_id="pairing_codes_create",
             response_model=PairingCodeOut, status_code=201,
             responses=errors(401, 403, 404, 422))  # fmt: skip
def create_pairing_code(
    patient_id: uuid.UUID, principal: WriteDevices, session: DbSession, ctx: Ctx
) -> PairingCodeOut:
    """A one-time code that pairs one capture agent with this patient."""
    code, expires_at = devices_service.create_pairing_code(
        session=session, secret_key=ctx.config.secret_key, principal=principal,
        patient_id=patient_id, ttl_s=ctx.config.settings.pairing_code_ttl_s,
    )  # fmt: skip
    return PairingCodeOut(code=code, expires_at=expires_at)


@router.post("/pairing/exchange", operation_id="pairing_exchange", response_model=PairOut,
             status_code=201, responses=errors(401, 413, 422, 429))  # fmt: skip
def exchange_pairing_code(body: PairIn, session: DbSession, ctx: Ctx, request: Request) -> PairOut:
    """The agent exchanges the code for its device token (rate-limited per client address)."""
    client = request.client.host if request.client else "unknown"
    request.app.state.rate_limiter.check(f"pair:{client}")
    device, token = devices_service.pair(
        session=session, secret_key=ctx.config.secret_key, code=body.code,
        device_name=body.device_name,
    )  # fmt: skip
    return PairOut(device_id=device.id, patient_id=device.patient_id, token=token)


@router.get("/patients/{patient_id}/devices", operation_id="devices_list",
            response_model=list[DeviceOut], responses=errors(401, 403, 404, 422))  # fmt: skip
def list_devices(patient_id: uuid.UUID, principal: ReadPatients, session: DbSession):
    """The agents paired with this patient."""
    devices = devices_service.list_devices(
        session=session, principal=principal, patient_id=patient_id
    )
    return [DeviceOut.model_validate(d) for d in devices]


@router.post("/devices/{device_id}/revoke", operation_id="devices_revoke",
             response_model=DeviceOut, responses=errors(401, 403, 404, 422))  # fmt: skip
def revoke_device(device_id: uuid.UUID, principal: WriteDevices, session: DbSession) -> DeviceOut:
    """Revoke a device token: the agent's next request answers 401."""
    device = devices_service.revoke(session=session, principal=principal, device_id=device_id)
    return DeviceOut.model_validate(device)
