"""Uploads through real HTTP to the real service: normal, agent killed, server restarted,
flaky network, revoked token, rejected recording. In every case exactly one complete
recording arrives, byte for byte the one recorded, and the local copy goes only then."""

from __future__ import annotations

import json
import os
import signal
import stat
import subprocess
import sys
import threading
import time

import httpx
import pytest

from telegait_agent.config import AgentPaths, load_credentials
from telegait_agent.ui import ExitStatus
from tests.agent.conftest import (
    Agent,
    LiveService,
    pair_agent,
    spool_copy,
    write_noise_recording,
)
from tests.agent.proxy import FlakyProxy

pytestmark = pytest.mark.slow
FAST_RETRY = ["--backoff-base", "0.05", "--backoff-cap", "0.5"]


def assert_exactly_one(service: LiveService, agent: Agent, original: bytes) -> None:
    sessions = service.sessions(agent.patient_id)
    assert [s["state"] for s in sessions] == ["complete"]
    assert service.stored_recording(sessions[0]["id"]) == original
    paths = AgentPaths(agent.home)
    assert list(paths.spool.iterdir()) == []
    ledger = paths.uploaded.read_text().splitlines()
    assert [json.loads(line)["server_recording_id"] for line in ledger] == [sessions[0]["id"]]


def device_status(server_url: str, agent: Agent, uid: str) -> dict:
    creds = load_credentials(AgentPaths(agent.home))
    r = httpx.get(f"{server_url}/api/v1/ingest/recordings/{uid}",
                  headers={"Authorization": f"Bearer {creds.token}"})  # fmt: skip
    assert r.status_code == 200, r.text
    return r.json()


def test_pair_stores_the_token_owner_only_and_sync_uploads_once(service, agent, tmp_path):
    pair_agent(agent, service)
    device = AgentPaths(agent.home).device
    assert stat.S_IMODE(device.stat().st_mode) == 0o600
    uid, original = spool_copy(agent, write_noise_recording(tmp_path / "a.tgr"))
    status, data = agent.json("status")
    assert [w["uid"] for w in data["waiting"]] == [uid]
    status, out, err = agent.run("sync")
    assert status == ExitStatus.OK, out + err
    assert "Sent 1 recording" in out
    assert_exactly_one(service, agent, original)
    assert agent.run("sync")[0] == ExitStatus.OK  # nothing left: nothing sent twice
    assert len(service.sessions(agent.patient_id)) == 1


def test_a_wrong_pairing_code_is_explained_and_nothing_is_stored(service, agent):
    status, _out, err = agent.run("pair", "WRONG-CODE", "--server", service.url)
    assert status == ExitStatus.FAILURE
    assert "pairing code was not accepted" in err
    assert not AgentPaths(agent.home).device.exists()


def test_upload_survives_the_agent_killed_mid_chunk(service, agent, tmp_path):
    recording = write_noise_recording(tmp_path / "big.tgr", n_frames=40, height=64, width=64)
    with FlakyProxy(service.port, rate_bytes_s=120_000) as proxy:
        pair_agent(agent, service, proxy.url)
        uid, original = spool_copy(agent, recording)
        env = {**os.environ, "PYTHONUNBUFFERED": "1"}
        proc = subprocess.Popen([sys.executable, "-m", "telegait_agent", "--home",
                                 str(agent.home), "sync"], env=env,
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)  # fmt: skip
        deadline = time.monotonic() + 30
        while proxy.stats.upstream_bytes < len(original) * 0.4 and time.monotonic() < deadline:
            assert proc.poll() is None, "the agent finished before it could be killed"
            time.sleep(0.01)
        proc.send_signal(signal.SIGKILL)
        proc.wait(10)
        partial = device_status(service.url, agent, uid)
        n_parts = len(partial["parts"])
        assert partial["state"] == "uploading" and 0 < n_parts < 12, partial
        assert AgentPaths(agent.home).spool.joinpath(uid, "recording.tgr").read_bytes() == original
        status, out, err = agent.run("sync", *FAST_RETRY)
    assert status == ExitStatus.OK, out + err
    assert_exactly_one(service, agent, original)


def test_upload_survives_a_server_restart_mid_upload(agent, tmp_path):
    service = LiveService(tmp_path / "svc")
    service.tmp.mkdir()
    service.start()
    try:
        service.bootstrap()
        recording = write_noise_recording(tmp_path / "big.tgr", n_frames=40, height=64, width=64)
        with FlakyProxy(service.port, rate_bytes_s=120_000) as proxy:
            pair_agent(agent, service, proxy.url)
            _uid, original = spool_copy(agent, recording)
            result = {}
            worker = threading.Thread(target=lambda: result.setdefault(
                "run", agent.run("sync", "--deadline", "60", *FAST_RETRY)))  # fmt: skip
            worker.start()
            deadline = time.monotonic() + 30
            while proxy.stats.upstream_bytes < len(original) * 0.4 and time.monotonic() < deadline:
                time.sleep(0.01)
            service.proc.kill()  # an abrupt restart: in-flight requests are lost
            service.proc.wait(10)
            time.sleep(1.0)
            service.start()
            worker.join(90)
        assert not worker.is_alive()
        status, out, err = result["run"]
        assert status == ExitStatus.OK, out + err
        assert "interrupted" in AgentPaths(agent.home).log.read_text()
        assert_exactly_one(service, agent, original)
    finally:
        service.stop()


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_upload_through_a_flaky_proxy_arrives_exactly_once(service, agent, tmp_path, seed):
    recording = write_noise_recording(tmp_path / "r.tgr", n_frames=24, seed=seed)
    with FlakyProxy(service.port, seed=seed, fault_rate=0.3, max_faults=8,
                    fault_window_s=20) as proxy:  # fmt: skip
        pair_agent(agent, service, proxy.url)
        _uid, original = spool_copy(agent, recording)
        status, out, err = agent.run("sync", "--deadline", "60", *FAST_RETRY)
        faults = list(proxy.stats.faults)
    assert status == ExitStatus.OK, out + err
    assert len(faults) >= 3, faults  # the network really misbehaved
    assert_exactly_one(service, agent, original)


def test_a_revoked_token_stops_sync_with_a_clear_message_and_keeps_the_recording(
    service, paired_agent, tmp_path
):
    agent = paired_agent
    creds = load_credentials(AgentPaths(agent.home))
    with service.client() as c:
        r = c.post(f"/api/v1/devices/{creds.device_id}/revoke", headers=service.headers)
        assert r.status_code == 200, r.text
    uid, original = spool_copy(agent, write_noise_recording(tmp_path / "a.tgr"))
    status, _out, err = agent.run("sync", *FAST_RETRY)
    assert status == ExitStatus.TOKEN_REVOKED
    assert "new pairing code" in err
    assert AgentPaths(agent.home).spool.joinpath(uid, "recording.tgr").read_bytes() == original
    assert service.sessions(agent.patient_id) == []


def test_a_recording_the_service_rejects_is_kept_for_support(service, paired_agent, tmp_path):
    agent = paired_agent
    recording = write_noise_recording(tmp_path / "a.tgr")
    uid, original = spool_copy(agent, recording)
    creds = load_credentials(AgentPaths(agent.home))
    # The service already holds this uid as another kind of recording: it must refuse.
    r = httpx.post(f"{service.url}/api/v1/ingest/recordings",
                   headers={"Authorization": f"Bearer {creds.token}"},
                   json={"recording_uid": uid, "kind": "calibration"})  # fmt: skip
    assert r.status_code == 201, r.text
    status, out, _err = agent.run("sync", *FAST_RETRY)
    assert status == ExitStatus.REJECTED
    assert "could not accept" in out and "kept on this computer" in out
    kept = AgentPaths(agent.home).rejected / uid / "recording.tgr"
    assert kept.read_bytes() == original
    status, data = agent.json("status")
    assert data["waiting"] == [] and [x["uid"] for x in data["rejected"]] == [uid]
    assert "started as a calibration" in data["rejected"][0]["reason"]
