"""Jobs run in-process against a real committed database: success, redelivery, retries,
failure reasons, lease takeover and reprocessing."""

from __future__ import annotations

import uuid

import pipeline_stub
from recordings_util import upload, write_recording
from sqlalchemy import func, select

from telegait.gait.report import PIPELINE_VERSION
from telegait.server.analyses.models import Analysis
from telegait.server.jobs import service as jobs_service
from telegait.server.jobs.models import Job
from telegait.server.jobs.worker import run_job, sweep_once


def _session_upload(client, clinic, tmp_path, **kw):
    pid = clinic.patient()
    token = clinic.pair(pid)
    done = upload(client, token, write_recording(tmp_path / "s.tgr", **kw))
    return pid, token, done


def _n_analyses(ctx) -> int:
    with ctx.sessionmaker() as s:
        return s.scalar(select(func.count()).select_from(Analysis))


def test_a_finished_upload_is_analysed_once_even_if_delivered_twice(
    live_client, live_clinic, live_ctx, tmp_path
):
    pid, _, done = _session_upload(live_client, live_clinic, tmp_path, n_frames=25)
    job_id = done["job_id"]
    assert live_ctx.queue.pending_job_ids() == [job_id]
    assert run_job(live_ctx, job_id) == "succeeded"
    assert run_job(live_ctx, job_id) is None  # redelivered message: state check first
    assert _n_analyses(live_ctx) == 1
    job = live_client.get(f"/api/v1/jobs/{job_id}", headers=live_clinic.clinician).json()
    assert job["state"] == "succeeded" and job["attempts"] == 1
    sessions = live_client.get(f"/api/v1/patients/{pid}/sessions",
                               headers=live_clinic.clinician).json()  # fmt: skip
    item = sessions["items"][0]
    assert item["n_frames"] == 25 and abs(item["duration_s"] - 24 * 0.033333) < 1e-6
    assert item["analysis_status"] == "ok"


def test_a_failing_job_is_retried_then_failed_with_a_readable_reason(
    live_client, live_clinic, live_ctx, tmp_path
):
    _, _, done = _session_upload(live_client, live_clinic, tmp_path,
                                 patient={"fail": "no walking pass found"})  # fmt: skip
    job_id = done["job_id"]
    assert run_job(live_ctx, job_id) == "queued"
    with live_ctx.sessionmaker() as s:
        job = s.get(Job, uuid.UUID(job_id))
        assert job.last_error == "ValueError: no walking pass found" and job.attempts == 1
    assert sweep_once(live_ctx) == [uuid.UUID(job_id)]  # the retry is due (backoff 0 s)
    assert run_job(live_ctx, job_id) == "failed"
    r = live_client.get(f"/api/v1/jobs/{job_id}", headers=live_clinic.clinician).json()
    assert r["state"] == "failed" and r["attempts"] == 2
    assert (
        r["last_error"] == "gave up after 2 attempts; last error: ValueError: no walking pass found"
    )
    assert _n_analyses(live_ctx) == 0


def test_a_job_whose_worker_died_is_taken_over_after_its_lease(
    live_client, live_clinic, live_ctx, tmp_path
):
    _, _, done = _session_upload(live_client, live_clinic, tmp_path)
    job_id = uuid.UUID(done["job_id"])
    with live_ctx.sessionmaker.begin() as s:
        assert jobs_service.claim(session=s, job_id=job_id, worker="dead", lease_s=-1.0)
    assert sweep_once(live_ctx) == [job_id]
    assert run_job(live_ctx, job_id) == "succeeded"
    with live_ctx.sessionmaker() as s:
        job = s.get(Job, job_id)
        assert job.attempts == 2 and job.worker != "dead"
    assert _n_analyses(live_ctx) == 1


def test_a_live_lease_is_not_taken_over(live_client, live_clinic, live_ctx, tmp_path):
    _, _, done = _session_upload(live_client, live_clinic, tmp_path)
    job_id = uuid.UUID(done["job_id"])
    with live_ctx.sessionmaker.begin() as s:
        assert jobs_service.claim(session=s, job_id=job_id, worker="alive", lease_s=60.0)
    assert sweep_once(live_ctx) == []
    assert run_job(live_ctx, job_id) is None


def test_reprocess_runs_again_only_when_the_pipeline_version_changes(
    live_client, live_clinic, live_ctx, tmp_path, monkeypatch
):
    pid, _, done = _session_upload(live_client, live_clinic, tmp_path)
    run_job(live_ctx, done["job_id"])
    r = live_client.post("/api/v1/admin/reprocess", headers=live_clinic.admin, json={})
    assert r.status_code == 202 and r.json()["n_jobs"] == 0
    monkeypatch.setattr(pipeline_stub, "PIPELINE_VERSION", "9.9.9")
    r = live_client.post("/api/v1/admin/reprocess", headers=live_clinic.admin, json={})
    assert r.json() == {"pipeline_version": "9.9.9", "n_jobs": 1}
    new_job = live_ctx.queue.pending_job_ids()[-1]
    assert run_job(live_ctx, new_job) == "succeeded"
    with live_ctx.sessionmaker() as s:
        rows = {a.pipeline_version: a.current for a in s.scalars(select(Analysis))}
    assert rows == {"9.9.9": True, PIPELINE_VERSION: False}
    listed = live_client.get(f"/api/v1/patients/{pid}/analyses",
                             headers=live_clinic.clinician).json()  # fmt: skip
    assert [a["pipeline_version"] for a in listed] == ["9.9.9"]


def test_reprocess_from_the_cli_queues_outdated_sessions(
    live_client, live_clinic, live_ctx, tmp_path, monkeypatch
):
    from typer.testing import CliRunner

    from telegait.server.cli import server_app

    _, _, done = _session_upload(live_client, live_clinic, tmp_path)
    run_job(live_ctx, done["job_id"])
    s = live_ctx.config.settings
    env = {"TELEGAIT_DATA_DIR": str(tmp_path), "TELEGAIT_SERVER__DATABASE_URL":
           live_ctx.config.database_url, "TELEGAIT_SERVER__QUEUE_URL": "memory://",
           "TELEGAIT_SERVER__PIPELINE": s.pipeline, "TELEGAIT_SERVER__BLOB_URL":
           live_ctx.config.blob_url}  # fmt: skip
    from telegait.config import get_settings

    get_settings.cache_clear()
    monkeypatch.setattr(pipeline_stub, "PIPELINE_VERSION", "2.0.0")
    result = CliRunner().invoke(server_app, ["reprocess"], env=env)
    get_settings.cache_clear()
    assert result.exit_code == 0, result.output
    assert "queued 1 sessions for pipeline 2.0.0" in result.output


def test_a_calibration_becomes_the_patients_scene_and_is_used_by_the_next_session(
    live_client, live_clinic, live_ctx, tmp_path
):
    pid = live_clinic.patient()
    token = live_clinic.pair(pid)
    cal = upload(live_client, token, write_recording(tmp_path / "c.tgr", kind="calibration"),
                 kind="calibration")  # fmt: skip
    assert run_job(live_ctx, cal["job_id"]) == "succeeded"
    scene = live_client.get(f"/api/v1/patients/{pid}/scene", headers=live_clinic.clinician)
    assert scene.status_code == 200 and scene.json()["data"]["n_frames"] == 25
    done = upload(live_client, token, write_recording(tmp_path / "s.tgr", seed=3))
    assert run_job(live_ctx, done["job_id"]) == "succeeded"
    model = live_client.get(f"/api/v1/patients/{pid}/model", headers=live_clinic.clinician)
    assert model.json()["data"] == {"version": 1, "calibrated": True}
