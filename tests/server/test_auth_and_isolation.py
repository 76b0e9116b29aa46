"""Login, roles, API key scopes, clinic isolation (404 for another clinic's ids), audit."""

from __future__ import annotations

import uuid

from sqlalchemy import select

from telegait.server.audit.models import AuditEvent


def test_login_with_wrong_password_is_refused_with_a_json_error(client, clinic):
    r = client.post("/api/v1/auth/login",
                    json={"email": clinic.clinician_email, "password": "wrong"})  # fmt: skip
    assert r.status_code == 401
    assert r.json()["error"] == "unauthorized"


def test_requests_without_credentials_answer_401(client):
    r = client.get("/api/v1/patients")
    assert r.status_code == 401 and r.json()["error"] == "unauthorized"


def test_logout_revokes_the_token(client, clinic):
    headers = clinic.login(clinic.clinician_email, "doc-password-1")
    assert client.get("/api/v1/auth/me", headers=headers).status_code == 200
    assert client.post("/api/v1/auth/logout", headers=headers).status_code == 204
    assert client.get("/api/v1/auth/me", headers=headers).status_code == 401


def test_passwords_are_stored_as_argon2_hashes(db, clinic):
    from telegait.server.accounts.models import User

    user = db.scalar(select(User).where(User.email == clinic.clinician_email))
    assert user.password_hash.startswith("$argon2id$")
    assert "doc-password-1" not in user.password_hash


def test_a_user_sees_only_the_patients_of_their_clinic(client, clinic, other_clinic):
    mine = clinic.patient("a-1", "Ada")
    theirs = other_clinic.patient("b-1", "Bob")
    listed = client.get("/api/v1/patients", headers=clinic.clinician).json()
    assert [p["id"] for p in listed["items"]] == [mine] and listed["total"] == 1
    for path in ("", "/prescription", "/sessions", "/trends?parameter=gps_deg", "/devices"):
        r = client.get(f"/api/v1/patients/{theirs}{path}", headers=clinic.clinician)
        assert r.status_code == 404, (path, r.text)
        unknown = client.get(f"/api/v1/patients/{uuid.uuid4()}{path}", headers=clinic.clinician)
        assert unknown.status_code == 404 and unknown.json() == r.json()
    r = client.patch(f"/api/v1/patients/{theirs}", headers=clinic.clinician,
                     json={"display_name": "Mallory"})  # fmt: skip
    assert r.status_code == 404
    assert client.get(f"/api/v1/patients/{theirs}", headers=other_clinic.clinician).json()[
        "display_name"] == "Bob"  # fmt: skip


def test_clinicians_cannot_use_admin_routes(client, clinic):
    r = client.post("/api/v1/api-keys", headers=clinic.clinician,
                    json={"name": "ehr", "scopes": ["reports:read"]})  # fmt: skip
    assert r.status_code == 403 and r.json()["error"] == "forbidden"


def test_api_key_scopes_limit_what_an_integration_can_do(client, clinic):
    pid = clinic.patient()
    r = client.post("/api/v1/api-keys", headers=clinic.admin,
                    json={"name": "ehr", "scopes": ["patients:read"]})  # fmt: skip
    assert r.status_code == 201
    key = {"X-API-Key": r.json()["key"]}
    assert client.get(f"/api/v1/patients/{pid}", headers=key).status_code == 200
    assert client.get(f"/api/v1/patients/{pid}/analyses", headers=key).status_code == 403
    r = client.post("/api/v1/patients", headers=key, json={"ref": "x", "display_name": "X"})
    assert r.status_code == 403
    key_id = client.get("/api/v1/api-keys", headers=clinic.admin).json()[0]["id"]
    assert client.post(f"/api/v1/api-keys/{key_id}/revoke", headers=clinic.admin).status_code == 200
    assert client.get(f"/api/v1/patients/{pid}", headers=key).status_code == 401


def test_reads_and_changes_of_patient_data_are_audited(client, db, clinic):
    pid = clinic.patient()
    client.get(f"/api/v1/patients/{pid}", headers=clinic.clinician)
    client.put(f"/api/v1/patients/{pid}/prescription", headers=clinic.clinician,
               json={"sessions_per_week": 4, "passes_per_session": 8})  # fmt: skip
    actions = list(db.scalars(
        select(AuditEvent.action).where(AuditEvent.patient_id == uuid.UUID(pid))
        .order_by(AuditEvent.created_at)
    ))  # fmt: skip
    assert actions == ["patient.create", "patient.read", "prescription.update"]
    r = client.get("/api/v1/audit-events", headers=clinic.admin, params={"patient_id": pid})
    assert {e["action"] for e in r.json()} == set(actions)


def test_a_failed_request_leaves_no_audit_row(client, db, clinic):
    before = len(list(db.scalars(select(AuditEvent.id))))
    r = client.post("/api/v1/patients", headers=clinic.clinician,
                    json={"ref": "dup", "display_name": "A"})  # fmt: skip
    assert r.status_code == 201
    r = client.post("/api/v1/patients", headers=clinic.clinician,
                    json={"ref": "dup", "display_name": "B"})  # fmt: skip
    assert r.status_code == 409
    assert len(list(db.scalars(select(AuditEvent.id)))) == before + 1


def test_unknown_fields_and_wrong_types_answer_422_with_the_error_shape(client, clinic):
    r = client.post("/api/v1/patients", headers=clinic.clinician,
                    json={"ref": "a", "display_name": "A", "admin": True})  # fmt: skip
    assert r.status_code == 422 and r.json()["error"] == "validation_error"
    r = client.get("/api/v1/patients/not-a-uuid", headers=clinic.clinician)
    assert r.status_code == 422 and r.json()["error"] == "validation_error"


def test_an_oversized_json_body_answers_413(client, clinic):
    r = client.post("/api/v1/patients", headers=clinic.clinician,
                    content=b'{"ref": "' + b"x" * (2 << 20) + b'"}')  # fmt: skip
    assert r.status_code == 413 and r.json()["error"] == "payload_too_large"


def test_placeholder_secret_is_refused_in_production(tmp_path):
    import pytest

    from telegait.config import ServerSettings, Settings
    from telegait.server.core.config import ConfigurationError, resolve

    with pytest.raises(ConfigurationError):
        resolve(Settings(data_dir=tmp_path, server=ServerSettings(environment="production")))
    ok = ServerSettings(environment="production", secret_key="x" * 32)
    assert resolve(Settings(data_dir=tmp_path, server=ok)).secret_key == b"x" * 32


def test_text_with_nul_characters_is_refused_with_422_not_stored(client, clinic):
    # PostgreSQL refuses NUL in text: found by the OpenAPI fuzz test as a 500 on login.
    r = client.post("/api/v1/auth/login", json={"email": "a\x00b@e.test", "password": "x"})
    assert r.status_code == 422 and r.json()["error"] == "validation_error"
    assert "NUL" in str(r.json()["detail"])
    pid = clinic.patient("n-1", "Nul Free")
    r = client.post(f"/api/v1/patients/{pid}/notes", headers=clinic.clinician,
                    json={"text": "fine\x00not"})  # fmt: skip
    assert r.status_code == 422
    assert client.get(f"/api/v1/patients/{pid}/notes", headers=clinic.clinician).json() == []
    r = client.get("/api/v1/patients", headers=clinic.clinician, params={"q": "a\x00"})
    assert r.status_code == 422


def test_an_email_the_openapi_pattern_admits_is_one_the_server_takes(app, client, clinic):
    """The pattern a client checks and the one the server applies refuse the same addresses:
    every engine's ``\\s`` differs (U+0085 in Python's and Rust's, U+FEFF in ECMAScript's)."""
    import re

    schema = app.openapi()["components"]["schemas"]["UserIn"]["properties"]["email"]
    pattern = re.compile(schema["pattern"])
    for n, odd in enumerate(["\x00", "\x85", "\ufeff", "\t", "\x7f", "\u2028", "\u00a0"]):
        email = f"odd{n}{odd}name@clinic.test"
        body = {"email": email, "name": "Odd", "password": "odd-password-1"}
        r = client.post("/api/v1/users", headers=clinic.admin, json=body)
        assert r.status_code == 422 and r.json()["error"] == "validation_error", repr(odd)
        assert pattern.match(email) is None, repr(odd)
    body = {"email": "dóc.nüñez@clínica.test", "name": "Doc", "password": "doc-password-2"}
    assert pattern.match(body["email"])
    assert client.post("/api/v1/users", headers=clinic.admin, json=body).status_code == 201
