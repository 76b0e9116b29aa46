"""The few service calls besides the upload: pairing, the prescription, the patient's results."""

from __future__ import annotations

import platform
from dataclasses import dataclass

import httpx

from telegait_agent.config import DeviceCredentials
from telegait_agent.errors import AgentError, TokenRevokedError


def _unreachable(server_url: str, exc: Exception) -> AgentError:
    return AgentError(
        f"Cannot reach the clinic's service at {server_url} ({type(exc).__name__}). Check that "
        "the computer is connected to the internet and try again."
    )


def pair(server_url: str, code: str, *, device_name: str | None = None,
         client: httpx.Client | None = None) -> DeviceCredentials:  # fmt: skip
    """Exchange a clinic's one-time pairing code for this device's token."""
    server_url = server_url.rstrip("/")
    own = client is None
    client = client or httpx.Client(base_url=server_url, timeout=30)
    try:
        r = client.post(
            "/api/v1/pairing/exchange",
            json={"code": code.strip(), "device_name": device_name or platform.node() or "home PC"},
        )
    except httpx.TransportError as exc:
        raise _unreachable(server_url, exc) from None
    finally:
        if own:
            client.close()
    if r.status_code == 429:
        raise AgentError("Too many pairing attempts. Wait a few minutes and try again.")
    if r.status_code in (401, 404, 422):
        raise AgentError(
            "The pairing code was not accepted: it may be mistyped, already used or expired. "
            "Check it, or ask your clinic for a new one."
        )
    if r.status_code != 201:
        raise AgentError(f"The clinic's service could not pair this computer ({r.status_code}).")
    body = r.json()
    return DeviceCredentials(server_url=server_url, token=body["token"],
                             device_id=str(body["device_id"]),
                             patient_id=str(body["patient_id"]))  # fmt: skip


@dataclass(frozen=True)
class Prescription:
    sessions_per_week: int
    passes_per_session: int


def _get(creds: DeviceCredentials, path: str, client: httpx.Client | None) -> httpx.Response:
    own = client is None
    client = client or httpx.Client(base_url=creds.server_url, timeout=30)
    try:
        r = client.get(path, headers={"Authorization": f"Bearer {creds.token}"})
    except httpx.TransportError as exc:
        raise _unreachable(creds.server_url, exc) from None
    finally:
        if own:
            client.close()
    if r.status_code == 401:
        raise TokenRevokedError()
    return r


def prescription(creds: DeviceCredentials, client: httpx.Client | None = None) -> Prescription:
    r = _get(creds, "/api/v1/ingest/prescription", client)
    if r.status_code != 200:
        raise AgentError(f"The clinic's service did not give your programme ({r.status_code}).")
    body = r.json()
    return Prescription(int(body["sessions_per_week"]), int(body["passes_per_session"]))


def results(creds: DeviceCredentials, client: httpx.Client | None = None) -> list[dict] | None:
    """The patient's recent analysed sessions, or None if the service does not offer them.

    Expects ``GET /api/v1/ingest/progress`` -> ``{"items": [{"recorded_at",
    "walking_speed_m_s", "step_length_m"}, ...]}`` (requested from the service).
    """
    r = _get(creds, "/api/v1/ingest/progress", client)
    if r.status_code in (404, 405):
        return None
    if r.status_code != 200:
        raise AgentError(f"The clinic's service did not give your results ({r.status_code}).")
    return list(r.json().get("items", []))
