"""The resumable part-by-part upload: idempotent parts, checksums, limits, finish."""

from __future__ import annotations

from recordings_util import parts_of, upload, write_recording
from sqlalchemy import select

from telegait.server.jobs.models import Job


def _device(clinic):
    return {"Authorization": f"Bearer {clinic.pair(clinic.patient())}"}


def _put(client, auth, p, data=None, sha=None):
    return client.put(
        f"/api/v1/ingest/recordings/{p.recording_id}/parts/{p.kind}/{p.index}",
        content=p.data if data is None else data,
        headers={**auth, "X-Content-SHA256": sha or p.sha256},
    )


def test_upload_resumes_from_what_the_server_has_and_queues_one_job_after_commit(
    client, db, clinic, ctx, tmp_path
):
    auth = _device(clinic)
    parts = parts_of(write_recording(tmp_path / "r.tgr"))
    uid = parts[0].recording_id
    r = client.post("/api/v1/ingest/recordings", headers=auth,
                    json={"recording_uid": uid, "kind": "session"})  # fmt: skip
    assert r.status_code == 201
    for p in parts[:2]:
        assert _put(client, auth, p).status_code == 201
    assert _put(client, auth, parts[1]).status_code == 200  # the same part again: harmless
    status = client.get(f"/api/v1/ingest/recordings/{uid}", headers=auth).json()
    assert [(p["kind"], p["index"]) for p in status["parts"]] == [("header", 0), ("chunk", 0)]
    early = client.post(f"/api/v1/ingest/recordings/{uid}/finish", headers=auth)
    assert early.status_code == 409
    assert early.json()["detail"]["missing"] == ["trailer 0"]
    assert ctx.queue.pending_job_ids() == []
    for p in parts[2:]:
        assert _put(client, auth, p).status_code == 201
    done = client.post(f"/api/v1/ingest/recordings/{uid}/finish", headers=auth)
    assert done.status_code == 202 and done.json()["state"] == "complete"
    job_id = done.json()["job_id"]
    assert ctx.queue.pending_job_ids() == [job_id]
    again = client.post(f"/api/v1/ingest/recordings/{uid}/finish", headers=auth)
    assert again.json()["job_id"] == job_id
    assert len(list(db.scalars(select(Job)))) == 1
    rec_key = f"recordings/{done.json()['recording_id']}/recording.tgr"
    assert ctx.blobs.get_bytes(rec_key) == (tmp_path / "r.tgr").read_bytes()


def test_a_part_with_a_wrong_checksum_or_corrupt_bytes_is_refused(client, clinic, tmp_path):
    auth = _device(clinic)
    parts = parts_of(write_recording(tmp_path / "r.tgr"))
    client.post("/api/v1/ingest/recordings", headers=auth,
                json={"recording_uid": parts[0].recording_id, "kind": "session"})  # fmt: skip
    bad = bytearray(parts[1].data)
    bad[60] ^= 0xFF
    r = _put(client, auth, parts[1], data=bytes(bad))
    assert r.status_code == 422 and r.json()["error"] == "invalid_content"
    r = _put(client, auth, parts[1], sha="0" * 64)
    assert r.status_code == 422 and "checksum" in r.json()["detail"]
    r = _put(client, auth, parts[2], data=parts[1].data, sha=parts[1].sha256)
    assert r.status_code == 422  # chunk 0 sent as chunk 1


def test_a_different_part_under_a_stored_index_is_a_conflict(client, clinic, tmp_path):
    auth = _device(clinic)
    a = parts_of(write_recording(tmp_path / "a.tgr", seed=1))
    client.post("/api/v1/ingest/recordings", headers=auth,
                json={"recording_uid": a[0].recording_id, "kind": "session"})  # fmt: skip
    assert _put(client, auth, a[1]).status_code == 201
    r = client.put(f"/api/v1/ingest/recordings/{a[0].recording_id}/parts/chunk/0",
                   content=a[1].data, headers={**auth, "X-Content-SHA256": "ab" * 32})  # fmt: skip
    assert r.status_code == 409


def test_parts_over_the_size_limit_answer_413_before_upload(client, clinic, tmp_path, ctx):
    auth = _device(clinic)
    parts = parts_of(write_recording(tmp_path / "r.tgr"))
    client.post("/api/v1/ingest/recordings", headers=auth,
                json={"recording_uid": parts[0].recording_id, "kind": "session"})  # fmt: skip
    limit = ctx.config.settings.max_part_bytes
    r = _put(client, auth, parts[1], data=b"\0" * (limit + 1))
    assert r.status_code == 413 and r.json()["error"] == "payload_too_large"
    r = client.post("/api/v1/ingest/recordings", headers=auth,
                    json={"recording_uid": "f" * 32, "kind": "session",
                          "size_bytes": ctx.config.settings.max_recording_bytes + 1})  # fmt: skip
    assert r.status_code == 413


def test_the_recording_size_limit_counts_every_part(client, clinic, database_url, tmp_path):
    from telegait.server.core.context import ServerContext
    from tests.server.conftest import server_settings

    small = ServerContext.from_settings(
        server_settings(tmp_path, database_url=database_url, max_recording_bytes=2000)
    )
    client.app.state.ctx = small
    auth = _device(clinic)
    parts = parts_of(write_recording(tmp_path / "r.tgr"))
    client.post("/api/v1/ingest/recordings", headers=auth,
                json={"recording_uid": parts[0].recording_id, "kind": "session"})  # fmt: skip
    codes = [_put(client, auth, p).status_code for p in parts]
    assert 413 in codes and codes[0] == 201
    small.close()


def test_the_device_rate_limit_answers_429_with_retry_after(client, clinic, database_url, tmp_path):
    from telegait.server.core.limits import TokenBucket

    client.app.state.rate_limiter = TokenBucket(rate_per_s=0.01, burst=3)
    auth = _device(clinic)
    codes = [client.get("/api/v1/ingest/prescription", headers=auth).status_code for _ in range(5)]
    assert codes[:3] == [200, 200, 200] and codes[3:] == [429, 429]
    r = client.get("/api/v1/ingest/prescription", headers=auth)
    assert r.json()["error"] == "too_many_requests" and int(r.headers["Retry-After"]) >= 1


def test_a_device_cannot_see_another_devices_upload(client, clinic, tmp_path):
    a = _device(clinic)
    b = {"Authorization": f"Bearer {clinic.pair(clinic.patient('p-2'))}"}
    parts = upload(client, a["Authorization"][7:], write_recording(tmp_path / "r.tgr"),
                   finish=False)  # fmt: skip
    r = client.get(f"/api/v1/ingest/recordings/{parts[0].recording_id}", headers=b)
    assert r.status_code == 404
