"""Real processes for the end-to-end tests: the API (uvicorn) and workers as subprocesses."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import httpx

REPO = Path(__file__).resolve().parents[2]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def server_env(tmp: Path, **settings: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith("TELEGAIT_")}
    env["PYTHONPATH"] = str(Path(__file__).resolve().parent)
    env["TELEGAIT_DATA_DIR"] = str(tmp)
    env["TELEGAIT_SERVER__ENVIRONMENT"] = "test"
    env["TELEGAIT_SERVER__PIPELINE"] = "pipeline_stub:analyse_recording"
    env["TELEGAIT_SERVER__JOB_LEASE_S"] = "3"
    env["TELEGAIT_SERVER__SWEEP_INTERVAL_S"] = "0.5"
    env.update({f"TELEGAIT_SERVER__{k.upper()}": v for k, v in settings.items()})
    return env


def start(args: list[str], env: dict[str, str], log: Path) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "telegait.server.cli", *args], env=env,
                            stdout=log.open("ab"), stderr=subprocess.STDOUT,
                            start_new_session=True)  # fmt: skip


def wait_healthy(base_url: str, proc: subprocess.Popen, log: Path, timeout_s: float = 30) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise RuntimeError(f"server exited: {log.read_text()[-3000:]}")
        try:
            if httpx.get(f"{base_url}/healthz", timeout=1).status_code == 200:
                return
        except httpx.HTTPError:
            pass
        time.sleep(0.2)
    raise TimeoutError(f"server not healthy: {log.read_text()[-3000:]}")


def wait_for(predicate, timeout_s: float, what: str, interval_s: float = 0.2):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(interval_s)
    raise TimeoutError(f"timed out waiting for {what}")


def stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(15)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def wait_job(client: httpx.Client, headers, job_id: str, timeout_s: float = 60) -> dict:
    def done():
        job = client.get(f"/api/v1/jobs/{job_id}", headers=headers).json()
        return job if job["state"] in ("succeeded", "failed") else None

    return wait_for(done, timeout_s, f"job {job_id}")


def bootstrap(client: httpx.Client, db_url: str) -> tuple[dict, str, str]:
    """A clinic with a clinician, one patient and one paired device, through the API."""
    from telegait.server.accounts import service as accounts_service
    from telegait.server.core.db import make_engine, make_sessionmaker, session_scope

    engine = make_engine(db_url)
    with session_scope(make_sessionmaker(engine)) as s:
        clinic = accounts_service.create_clinic(session=s, name="E2E")
        accounts_service.create_user(
            session=s,
            clinic_id=clinic.id,
            email="doc@e2e.test",
            name="Doc",
            role="clinician",
            password="doc-password-1",
        )
    engine.dispose()
    r = client.post("/api/v1/auth/login", json={"email": "doc@e2e.test",
                                                "password": "doc-password-1"})  # fmt: skip
    headers = {"Authorization": f"Bearer {r.json()['access_token']}"}
    r = client.post("/api/v1/patients", headers=headers,
                    json={"ref": "e2e-1", "display_name": "Eve"})  # fmt: skip
    assert r.status_code == 201, r.text
    pid = r.json()["id"]
    code = client.post(f"/api/v1/patients/{pid}/pairing-codes", headers=headers).json()["code"]
    token = client.post("/api/v1/pairing/exchange",
                        json={"code": code, "device_name": "home"}).json()["token"]  # fmt: skip
    return headers, pid, token
