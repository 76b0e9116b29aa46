"""Pairing codes are one-time; device tokens are stored hashed and can be revoked."""

from __future__ import annotations

from sqlalchemy import select

from telegait.server.devices.models import Device


def test_a_pairing_code_gives_one_device_token_and_is_spent(client, clinic):
    pid = clinic.patient()
    code = client.post(f"/api/v1/patients/{pid}/pairing-codes", headers=clinic.clinician).json()
    r = client.post("/api/v1/pairing/exchange", json={"code": code["code"], "device_name": "pc"})
    assert r.status_code == 201 and r.json()["patient_id"] == pid
    again = client.post("/api/v1/pairing/exchange",
                        json={"code": code["code"], "device_name": "pc2"})  # fmt: skip
    assert again.status_code == 401


def test_device_tokens_are_stored_hashed(client, db, clinic):
    token = clinic.pair(clinic.patient())
    device = db.scalar(select(Device))
    assert token not in device.token_hash and len(device.token_hash) == 64


def test_a_revoked_device_can_no_longer_upload(client, clinic):
    pid = clinic.patient()
    token = clinic.pair(pid)
    auth = {"Authorization": f"Bearer {token}"}
    assert client.get("/api/v1/ingest/prescription", headers=auth).status_code == 200
    device_id = client.get(f"/api/v1/patients/{pid}/devices", headers=clinic.clinician).json()[0][
        "id"]  # fmt: skip
    assert client.post(f"/api/v1/devices/{device_id}/revoke",
                       headers=clinic.clinician).status_code == 200  # fmt: skip
    assert client.get("/api/v1/ingest/prescription", headers=auth).status_code == 401


def test_the_agent_reads_the_prescription_the_clinician_set(client, clinic):
    pid = clinic.patient()
    auth = {"Authorization": f"Bearer {clinic.pair(pid)}"}
    client.put(f"/api/v1/patients/{pid}/prescription", headers=clinic.clinician,
               json={"sessions_per_week": 5, "passes_per_session": 12})  # fmt: skip
    assert client.get("/api/v1/ingest/prescription", headers=auth).json() == {
        "sessions_per_week": 5, "passes_per_session": 12}  # fmt: skip


def test_a_clinician_cannot_pair_or_revoke_for_another_clinic(client, clinic, other_clinic):
    theirs = other_clinic.patient("b-9")
    r = client.post(f"/api/v1/patients/{theirs}/pairing-codes", headers=clinic.clinician)
    assert r.status_code == 404
    other_clinic.pair(theirs)
    device_id = client.get(f"/api/v1/patients/{theirs}/devices",
                           headers=other_clinic.clinician).json()[0]["id"]  # fmt: skip
    assert client.post(f"/api/v1/devices/{device_id}/revoke",
                       headers=clinic.clinician).status_code == 404  # fmt: skip
