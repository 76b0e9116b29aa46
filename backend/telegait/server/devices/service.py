"""Pairing: one-time codes for a patient, exchanged by an agent for a revocable device token."""

from __future__ import annotations

import datetime as dt
import secrets
import uuid

from sqlalchemy import select, update
from sqlalchemy.orm import Session

from telegait.server.audit import service as audit_service
from telegait.server.core.db import utcnow
from telegait.server.core.errors import NotFound, Unauthorized
from telegait.server.core.security import DevicePrincipal, Principal, new_token, token_hash
from telegait.server.devices.models import Device, PairingCode
from telegait.server.patients import service as patients_service
from telegait.server.patients.models import Patient

_CODE_ALPHABET = "ABCDEFGHJKMNPQRSTUVWXYZ23456789"  # no 0/O, 1/I/L


def _normalise_code(code: str) -> str:
    return code.replace("-", "").replace(" ", "").upper()


def create_pairing_code(
    *, session: Session, secret_key: bytes, principal: Principal, patient_id: uuid.UUID,
    ttl_s: int,
) -> tuple[str, dt.datetime]:  # fmt: skip
    """A 10-character one-time code (about 50 bits) valid for ``ttl_s`` seconds."""
    patients_service.get_patient(session=session, clinic_id=principal.clinic_id,
                                 patient_id=patient_id)  # fmt: skip
    raw = "".join(secrets.choice(_CODE_ALPHABET) for _ in range(10))
    expires_at = utcnow() + dt.timedelta(seconds=ttl_s)
    session.add(PairingCode(patient_id=patient_id, code_hash=token_hash(secret_key, raw),
                            created_by=principal.id, expires_at=expires_at))  # fmt: skip
    audit_service.record(session=session, actor=principal, action="device.pairing_code",
                         patient_id=patient_id)  # fmt: skip
    session.flush()
    return f"{raw[:5]}-{raw[5:]}", expires_at


def pair(*, session: Session, secret_key: bytes, code: str, device_name: str) -> tuple[Device, str]:
    """Exchange a valid unused code for a device token (the code is spent atomically)."""
    code_hash = token_hash(secret_key, _normalise_code(code))
    now = utcnow()
    row = session.scalar(select(PairingCode).where(PairingCode.code_hash == code_hash))
    if row is None or row.used_at is not None or row.expires_at <= now:
        raise Unauthorized("the pairing code is unknown, used or expired; ask for a new one")
    spent = session.execute(
        update(PairingCode)
        .where(PairingCode.id == row.id, PairingCode.used_at.is_(None))
        .values(used_at=now)
    )
    if spent.rowcount != 1:
        raise Unauthorized("the pairing code is unknown, used or expired; ask for a new one")
    token = new_token("tgd")
    device = Device(patient_id=row.patient_id, name=device_name,
                    token_hash=token_hash(secret_key, token))  # fmt: skip
    session.add(device)
    session.flush()
    patient = session.get(Patient, row.patient_id)
    audit_service.record(
        session=session,
        actor=DevicePrincipal(device.id, row.patient_id, patient.clinic_id),
        action="device.pair", patient_id=row.patient_id, resource_type="device",
        resource_id=device.id,
    )  # fmt: skip
    return device, token


def device_for_token(*, session: Session, secret_key: bytes, token: str) -> DevicePrincipal | None:
    row = session.execute(
        select(Device, Patient.clinic_id)
        .join(Patient, Patient.id == Device.patient_id)
        .where(Device.token_hash == token_hash(secret_key, token))
    ).first()
    if row is None or row[0].revoked_at is not None:
        return None
    device, clinic_id = row
    now = utcnow()
    if device.last_seen_at is None or now - device.last_seen_at > dt.timedelta(seconds=60):
        device.last_seen_at = now
    return DevicePrincipal(device_id=device.id, patient_id=device.patient_id, clinic_id=clinic_id)


def list_devices(*, session: Session, principal: Principal, patient_id: uuid.UUID) -> list[Device]:
    patients_service.get_patient(session=session, clinic_id=principal.clinic_id,
                                 patient_id=patient_id)  # fmt: skip
    audit_service.record(session=session, actor=principal, action="device.list",
                         patient_id=patient_id)  # fmt: skip
    q = select(Device).where(Device.patient_id == patient_id).order_by(Device.created_at)
    return list(session.scalars(q))


def revoke(*, session: Session, principal: Principal, device_id: uuid.UUID) -> Device:
    device = session.get(Device, device_id)
    if device is None:
        raise NotFound("no such device")
    patients_service.get_patient(session=session, clinic_id=principal.clinic_id,
                                 patient_id=device.patient_id)  # fmt: skip
    if device.revoked_at is None:
        device.revoked_at = utcnow()
        session.flush()
    audit_service.record(session=session, actor=principal, action="device.revoke",
                         patient_id=device.patient_id, resource_type="device",
                         resource_id=device.id)  # fmt: skip
    return device
