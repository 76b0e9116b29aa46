"""Fixtures of the agent tests: the real service in a subprocess, an agent folder, recordings.

The service is started the way tests/server/test_end_to_end.py starts it (``telegait serve``
on 127.0.0.1, a random port, SQLite in a temporary folder, no workers: the agent's tests
need ingest only).
"""

from __future__ import annotations

import dataclasses
import io
import json
import shutil
import sys
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import httpx
import numpy as np
import pytest

SERVER_TESTS = Path(__file__).resolve().parents[1] / "server"
sys.path.insert(0, str(SERVER_TESTS))

from live import free_port, server_env, start, stop, wait_healthy  # noqa: E402

from telegait.recording import RecordingHeader, RecordingWriter, iter_parts  # noqa: E402
from telegait.recording.header import CameraParams  # noqa: E402
from telegait_agent.cli import main  # noqa: E402
from telegait_agent.ui import AgentEnv  # noqa: E402


@dataclass
class LiveService:
    tmp: Path
    port: int = field(default_factory=free_port)
    proc: object = None
    headers: dict = field(default_factory=dict)
    workers: int = 0

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}"

    @property
    def log(self) -> Path:
        return self.tmp / "serve.log"

    def start(self) -> None:
        env = server_env(self.tmp, device_rate_per_s="1000", device_burst="1000")
        args = ["serve", "--port", str(self.port), "--workers", str(self.workers)]
        self.proc = start(args, env, self.log)
        wait_healthy(self.url, self.proc, self.log)

    def bootstrap(self) -> None:
        """A clinic and a logged-in clinician (``headers``)."""
        from telegait.server.accounts import service as accounts_service
        from telegait.server.core.db import make_engine, make_sessionmaker, session_scope

        engine = make_engine(f"sqlite:///{self.tmp / 'server' / 'telegait.db'}")
        with session_scope(make_sessionmaker(engine)) as s:
            clinic = accounts_service.create_clinic(session=s, name="Agent tests")
            accounts_service.create_user(
                session=s,
                clinic_id=clinic.id,
                email="doc@agent.test",
                name="Doc",
                role="clinician",
                password="doc-password-1",
            )
        engine.dispose()
        with self.client() as c:
            r = c.post(
                "/api/v1/auth/login", json={"email": "doc@agent.test", "password": "doc-password-1"}
            )
            assert r.status_code == 200, r.text
        self.headers = {"Authorization": f"Bearer {r.json()['access_token']}"}

    def stop(self) -> None:
        stop(self.proc)

    def client(self) -> httpx.Client:
        return httpx.Client(base_url=self.url, timeout=30)

    def new_patient(self) -> str:
        with self.client() as c:
            r = c.post(
                "/api/v1/patients",
                headers=self.headers,
                json={"ref": f"agent-{free_port()}", "display_name": "Pat"},
            )
            assert r.status_code == 201, r.text
            return r.json()["id"]

    def pairing_code(self, patient_id: str) -> str:
        with self.client() as c:
            r = c.post(f"/api/v1/patients/{patient_id}/pairing-codes", headers=self.headers)
            assert r.status_code == 201, r.text
            return r.json()["code"]

    def sessions(self, patient_id: str) -> list[dict]:
        with self.client() as c:
            r = c.get(f"/api/v1/patients/{patient_id}/sessions", headers=self.headers)
            assert r.status_code == 200, r.text
            return r.json()["items"]

    def stored_recording(self, recording_id: str) -> bytes:
        return (self.tmp / "server" / "blobs" / "recordings" / recording_id /
                "recording.tgr").read_bytes()  # fmt: skip


@pytest.fixture(scope="module")
def service(tmp_path_factory) -> Iterator[LiveService]:
    svc = LiveService(tmp_path_factory.mktemp("service"))
    svc.start()
    try:
        svc.bootstrap()
        yield svc
    finally:
        svc.stop()


@pytest.fixture(scope="module")
def analysing_service(tmp_path_factory) -> Iterator[LiveService]:
    """The service with one worker process, which analyses what the agent uploads."""
    svc = LiveService(tmp_path_factory.mktemp("service"), workers=1)
    svc.start()
    try:
        svc.bootstrap()
        yield svc
    finally:
        svc.stop()


@dataclass
class Agent:
    """The agent's CLI run in-process against one agent folder."""

    home: Path
    patient_id: str = ""

    def run(self, *args: str, stdin: str = "") -> tuple[int, str, str]:
        out, err = io.StringIO(), io.StringIO()
        env = AgentEnv(home=self.home, stdout=out, stderr=err, stdin=io.StringIO(stdin),
                       interactive=bool(stdin))  # fmt: skip
        status = main(list(args), env=env)
        return status, out.getvalue(), err.getvalue()

    def json(self, *args: str) -> tuple[int, dict]:
        status, out, err = self.run("--json", *args)
        lines = [line for line in out.splitlines() if line.strip()]
        assert lines, f"no JSON output (status {status}): {err}"
        return status, json.loads(lines[-1])


@pytest.fixture
def agent(tmp_path) -> Agent:
    return Agent(tmp_path / "agent-home")


def pair_agent(agent: Agent, service: LiveService, server_url: str | None = None) -> Agent:
    agent.patient_id = service.new_patient()
    code = service.pairing_code(agent.patient_id)
    status, out, err = agent.run("pair", code, "--server", service.url)
    assert status == 0, out + err
    if server_url:  # later requests go through ``server_url`` (a proxy)
        from telegait_agent.config import AgentPaths, load_credentials, save_credentials

        paths = AgentPaths(agent.home)
        creds = load_credentials(paths)
        save_credentials(paths, dataclasses.replace(creds, server_url=server_url))
    return agent


@pytest.fixture
def paired_agent(agent, service) -> Agent:
    return pair_agent(agent, service)


def write_noise_recording(path: Path, *, n_frames: int = 20, height: int = 24, width: int = 32,
                          frames_per_chunk: int = 4, seed: int = 0,
                          kind: str = "session") -> Path:  # fmt: skip
    """A small recording of noise frames (noise does not compress: parts keep their size)."""
    camera = CameraParams(width=width, height=height, fx=30.0, fy=30.5, cx=width / 2 - 0.8,
                          cy=height / 2 - 0.3)  # fmt: skip
    rng = np.random.default_rng(seed)
    header = RecordingHeader(kind=kind, camera=camera)
    with RecordingWriter(path, header, frames_per_chunk=frames_per_chunk, fsync=False) as w:
        for i in range(n_frames):
            ir = rng.integers(0, 65535, (height, width), dtype=np.uint16)
            depth_mm = rng.integers(500, 4500, (height, width), dtype=np.uint16)
            w.write_frame(i * 33333, ir, depth_mm)
    return path


def spool_copy(agent: Agent, recording: Path) -> tuple[str, bytes]:
    """Queue ``recording`` in the agent's spool; returns its uid and its bytes."""
    from telegait_agent.config import AgentPaths
    from telegait_agent.spool import Spool

    data = recording.read_bytes()
    uid = next(iter_parts(recording)).recording_id
    copy = recording.with_name(recording.stem + ".queued.tgr")
    shutil.copyfile(recording, copy)
    Spool(AgentPaths(agent.home)).add(copy)
    return uid, data


@pytest.fixture(scope="session")
def simulated_session(tmp_path_factory) -> Path:
    """A short simulated session (static trial, one pass), rendered once."""
    from telegait.simulate import SessionConfig, simulate_session

    sim = simulate_session(SessionConfig(static_s=0.5, n_passes=1, end_stand_s=0))
    path = tmp_path_factory.mktemp("sim") / "session.tgr"
    with RecordingWriter(path, sim.header, fsync=False) as w:
        for f in sim.frames():
            w.write_frame(f.timestamp_us, f.ir, f.depth_mm)
    return path


@pytest.fixture(scope="session")
def simulated_calibration(tmp_path_factory) -> Path:
    """A short simulated calibration: empty scene, four markers placed, still."""
    from telegait.simulate import CalibrationConfig, simulate_calibration

    sim = simulate_calibration(CalibrationConfig(empty_s=0.3, placing_s=0.3, still_s=1.0))
    path = tmp_path_factory.mktemp("sim") / "calibration.tgr"
    with RecordingWriter(path, sim.header, fsync=False) as w:
        for f in sim.frames():
            w.write_frame(f.timestamp_us, f.ir, f.depth_mm)
    return path
